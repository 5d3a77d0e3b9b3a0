"""The cases of ``scripts/input_catalogue.py``: the public API's entry points, each with a
valid call and the kind of each of its arguments (the variants of each kind are in
``_catalogue_variants.py``, the valid data in ``_catalogue_data.py``).

A case is ``(api, slot, variant)``: the entry point's valid arguments with the one argument
``slot`` replaced by ``variant`` of it (``slot = variant = "valid"``: the valid call). The
cases are generated combinatorially from :data:`APIS` and :data:`VARIANTS`, so every worker
process rebuilds the same list.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from _catalogue_data import _arm, _as_demos, _blobs, _curve, _ds_demos, _fitted, _frames, _reference, _saved, _system, _t, _tx
from _catalogue_variants import VARIANTS

import occtrl as oc

Args = dict[str, Any]


@dataclass(frozen=True)
class Api:
    """One entry point: ``call(**base())`` is valid; ``slots`` maps argument -> kind."""

    name: str
    base: Callable[[], Args]
    call: Callable[..., Any]
    slots: dict[str, str]
    timeout: float = 20.0
    skip: frozenset[tuple[str, str]] = field(default_factory=frozenset)


# ---------------------------------------------------------------- calls
def _gmm_fit(n_components, covariance_type, reg, max_iter, init, X):
    return oc.models.GMM(n_components, covariance_type, reg=reg, init=init, max_iter=max_iter, random_state=0).fit(X)


def _hmm_fit(n_states, covariance_type, topology, sequences):
    return oc.models.HMM(n_states, covariance_type, topology=topology, max_iter=20, random_state=0).fit(sequences)


def _hsmm_fit(n_states, max_duration, duration, sequences):
    return oc.models.HSMM(n_states, duration=duration, max_duration=max_duration, max_iter=20, random_state=0).fit(sequences)


def _ik_step(q, dt, target, damping):
    robot = _arm()
    hand = oc.ik.FrameTask(robot, "tool", mask="position")
    hand.set_target(target)
    ik = oc.ik.IK(robot, levels=[[hand], [oc.ik.PostureTask(robot)]], damping=damping)
    return ik.step(q, dt)


def _mpc_solve(horizon, R, u_min, u_max, x_min, solver, x):
    mpc = oc.control.MPC(_system(), horizon, R, u_min=u_min, u_max=u_max, x_min=x_min, solver=solver)
    return mpc.solve(0, x, _reference(30))


def _optimizer_step(mean, cov, n_samples, costs):
    opt = oc.refine.PIBB(mean, cov, n_samples=n_samples, random_state=0)
    samples = opt.ask()
    opt.tell(samples, costs)
    return opt.mean, opt.cov


def _balance(height, points, x, horizon):
    lipm = oc.control.LIPM(height)
    poly = oc.control.SupportPolygon(points)
    return oc.control.BalanceMPC(lipm, poly, horizon=horizon, dt=0.05).solve(0.0, x)


def _seds(n_components, max_iter, demos):
    return oc.ds.SEDS(n_components=n_components, subsample=4, max_iter=max_iter, jit=False).fit(_as_demos(demos))


def _clfdm(n_components, n_asym, demos):
    return oc.ds.CLFDM(n_components=n_components, n_asym=n_asym, subsample=4, max_iter=30, lyapunov_subsample=2).fit(_as_demos(demos))


def _diffeo(n_iter, beta, demos):
    return oc.ds.DiffeomorphicDS(n_iter=n_iter, beta=beta, n_points=30).fit(_as_demos(demos))


def _lqt(R, x0, method, mu, Q):
    return oc.control.lqt(_system(), oc.Reference(mu, Q), R, x0, method=method)


def _lqr(Q, R, method, A, B):
    return oc.control.lqr(oc.control.LinearSystem(A, B), Q, R, method=method)


m_, c_, d_, r_, ds_ = oc.models, oc.control, oc.data, oc.refine, oc.ds
_eye4 = np.eye(4)

APIS: list[Api] = [
    # ---- mixture models and regression
    Api("GMM.fit", lambda: dict(n_components=2, covariance_type="full", reg=1e-6, max_iter=50, init="kmeans++", X=_blobs()),
        _gmm_fit, dict(n_components="count", covariance_type="choice", reg="real", max_iter="count", init="choice", X="data")),
    Api("GMM.fit[diag]", lambda: dict(n_components=3, covariance_type="diag", reg=1e-6, max_iter=50, init="random", X=_blobs()),
        _gmm_fit, dict(X="data")),
    Api("GMM.regress", lambda: dict(model=_fitted("gmm"), x_in=_t(10), in_dims=[0]),
        lambda model, x_in, in_dims: model.regress(x_in, in_dims), dict(x_in="vector", in_dims="dims")),
    Api("GMM.score", lambda: dict(model=_fitted("gmm"), X=_tx(0)), lambda model, X: model.score(X), dict(X="data")),
    Api("GMM.sample", lambda: dict(model=_fitted("gmm"), n=5), lambda model, n: model.sample(n, random_state=0), dict(n="count")),
    Api("GMM.reference", lambda: dict(model=_fitted("gmm"), T=10, dt=0.1),
        lambda model, T, dt: model.reference(T, dt=dt), dict(T="count", dt="real")),
    Api("GMM.from_params", lambda: dict(weights=np.array([0.4, 0.6]), means=np.zeros((2, 2)), covariances=np.stack([np.eye(2)] * 2)),
        m_.GMM.from_params, dict(weights="vector", means="array", covariances="cov")),
    Api("gmr", lambda: dict(priors=np.array([0.5, 0.5]), means=np.array([[0.0, 0.0], [1.0, 2.0]]),
                            covariances=np.stack([np.eye(2) + 0.5 * (1 - np.eye(2))] * 2), x_in=_t(7), in_dims=[0], out_dims=[1]),
        m_.gmr, dict(priors="vector", means="array", covariances="cov", x_in="vector", in_dims="dims", out_dims="dims")),
    Api("kbins", lambda: dict(sequences=[_curve(0), _curve(1)], K=3), lambda sequences, K: m_.kbins(sequences, K),
        dict(sequences="seqs", K="count")),
    Api("kmeans_plus_plus", lambda: dict(X=_blobs(), K=2), lambda X, K: m_.kmeans_plus_plus(X, K, random_state=0),
        dict(X="data", K="count")),
    Api("TPGMM.fit", lambda: dict(n_components=2, demos=[_tx(0), _tx(1)], frames=[_frames(0), _frames(1)]),
        lambda n_components, demos, frames: m_.TPGMM(n_components, random_state=0).fit(demos, frames),
        dict(n_components="count", demos="seqs")),
    Api("TPGMM.reference", lambda: dict(model=_fitted("tpgmm"), T=10, A=np.stack([np.eye(3)] * 2), b=np.zeros((2, 3))),
        lambda model, T, A, b: model.reference(T, frames=m_.Frames(A, b)), dict(T="count", A="array", b="array")),
    Api("Frames", lambda: dict(A=np.stack([np.eye(2)] * 2), b=np.zeros((2, 2))), m_.Frames, dict(A="array", b="array")),
    # ---- Markov models
    Api("HMM.fit", lambda: dict(n_states=3, covariance_type="full", topology="ergodic", sequences=[_curve(0), _curve(1)]),
        _hmm_fit, dict(n_states="count", covariance_type="choice", topology="choice", sequences="seqs")),
    Api("HMM.predict", lambda: dict(model=_fitted("hmm"), sequence=_curve(2)), lambda model, sequence: model.predict(sequence),
        dict(sequence="data")),
    Api("HMM.score", lambda: dict(model=_fitted("hmm"), sequences=[_curve(2)]), lambda model, sequences: model.score(sequences),
        dict(sequences="seqs")),
    Api("HMM.sample", lambda: dict(model=_fitted("hmm"), T=10), lambda model, T: model.sample(T, random_state=0), dict(T="count")),
    Api("HSMM.fit", lambda: dict(n_states=3, max_duration=None, duration="gaussian", sequences=[_curve(0), _curve(1)]),
        _hsmm_fit, dict(n_states="count", max_duration="count", duration="choice", sequences="seqs"), timeout=30),
    Api("HSMM.reference", lambda: dict(model=_fitted("hsmm"), T=30, dt=0.1), lambda model, T, dt: model.reference(T, dt=dt),
        dict(T="count", dt="real")),
    Api("HSMM.sample", lambda: dict(model=_fitted("hsmm"), T=10), lambda model, T: model.sample(T, random_state=0), dict(T="count")),
    # ---- movement primitives
    Api("ProMP.fit", lambda: dict(n_basis=8, ridge=1e-8, demos=[_curve(0), _curve(1), _curve(2)]),
        lambda n_basis, ridge, demos: m_.ProMP(n_basis, ridge=ridge).fit(demos), dict(n_basis="count", ridge="real", demos="seqs")),
    Api("ProMP.reference", lambda: dict(model=_fitted("promp"), T=20), lambda model, T: model.reference(T), dict(T="count")),
    Api("ProMP.condition", lambda: dict(model=_fitted("promp"), phase=0.5, x=np.array([1.0, 0.0]), cov=np.eye(2) * 1e-4),
        lambda model, phase, x, cov: model.condition(phase, x, cov=cov), dict(phase="real", x="vector", cov="cov")),
    Api("DMP.fit", lambda: dict(n_basis=10, stiffness=156.25, t=_t(), x=_curve(0)),
        lambda n_basis, stiffness, t, x: m_.DMP(n_basis, stiffness).fit([(t, x)]),
        dict(n_basis="count", stiffness="real", t="time", x="data")),
    Api("DMP.rollout", lambda: dict(model=_fitted("dmp"), T=50, goal=np.array([1.0, -1.0]), start=np.array([0.0, 1.0]), tau=1.0),
        lambda model, T, goal, start, tau: model.rollout(T, goal=goal, start=start, tau=tau),
        dict(T="count", goal="vector", start="vector", tau="real")),
    Api("DMP.reference", lambda: dict(model=_fitted("dmp"), T=30, dt=0.05), lambda model, T, dt: model.reference(T, dt=dt),
        dict(T="count", dt="real")),
    Api("PeriodicDMP.fit", lambda: dict(n_basis=10, period=1.0, x=np.column_stack([np.sin(2 * np.pi * _t())] * 2)),
        lambda n_basis, period, x: m_.PeriodicDMP(n_basis).fit([(_t(), x)], period=period),
        dict(n_basis="count", period="real", x="data")),
    Api("PeriodicDMP.rollout", lambda: dict(model=_fitted("pdmp"), T=40, period=1.0),
        lambda model, T, period: model.rollout(T, period=period), dict(T="count", period="real")),
    Api("estimate_period", lambda: dict(t=_t(), x=np.sin(6 * np.pi * _t())[:, None]), m_.estimate_period, dict(t="time", x="data")),
    Api("TrajectoryGMM.fit", lambda: dict(n_components=3, n_derivatives=2, dt=1 / 39, demos=[_curve(0), _curve(1)]),
        lambda n_components, n_derivatives, dt, demos: m_.TrajectoryGMM(n_components, n_derivatives, dt).fit(demos),
        dict(n_components="count", n_derivatives="count", dt="real", demos="seqs")),
    Api("TrajectoryGMM.reference", lambda: dict(model=_fitted("tgmm"), states=np.repeat([0, 1, 2], 7), scale=1.0),
        lambda model, states, scale: model.reference(states=states, scale=scale), dict(states="states", scale="real")),
    Api("TrajectoryGaussian.fit", lambda: dict(min_eigenvalue=1e-6, demos=[_curve(0), _curve(1), _curve(2)]),
        lambda min_eigenvalue, demos: m_.TrajectoryGaussian(min_eigenvalue).fit(demos), dict(min_eigenvalue="real", demos="seqs")),
    Api("TrajectoryGaussian.condition", lambda: dict(model=_fitted("tgauss"), point=np.array([0.5, 0.5])),
        lambda model, point: model.condition({10: point}), dict(point="vector")),
    Api("dynamic_features", lambda: dict(x=_curve(0), C=3, dt=0.025), m_.dynamic_features, dict(x="data", C="count", dt="real")),
    # ---- regression
    Api("GPR.fit", lambda: dict(noise=1e-2, X=_t()[:, None], Y=_curve(0)),
        lambda noise, X, Y: m_.GPR(noise=noise, optimize=True, max_iter=200).fit(X, Y), dict(noise="real", X="data", Y="data")),
    Api("GPR.predict", lambda: dict(model=_fitted("gpr"), Xs=_t(7)[:, None]), lambda model, Xs: model.predict(Xs, return_std=True),
        dict(Xs="data")),
    Api("LWR.fit", lambda: dict(n_basis=5, ridge=1e-9, x=_t(), y=_curve(0)),
        lambda n_basis, ridge, x, y: m_.LWR(n_basis, ridge=ridge).fit(x, y), dict(n_basis="count", ridge="real", x="vector", y="data")),
    Api("LWR.predict", lambda: dict(model=_fitted("lwr"), x=_t(9)), lambda model, x: model.predict(x), dict(x="vector")),
    Api("LeastSquares.fit", lambda: dict(degree=2, ridge=0.0, x=_t(), y=_curve(0)),
        lambda degree, ridge, x, y: m_.LeastSquares(degree, ridge).fit(x, y), dict(degree="count", ridge="real", x="vector", y="data")),
    Api("weighted_least_squares", lambda: dict(X=np.column_stack([np.ones(40), _t()]), Y=_curve(0), weights=np.ones(40)),
        m_.weighted_least_squares, dict(X="data", Y="data", weights="vector")),
    # ---- dynamical systems
    Api("SEDS.fit", lambda: dict(n_components=2, max_iter=20, demos=_ds_demos()), _seds,
        dict(n_components="count", max_iter="count", demos="dsdemos"), timeout=40),
    Api("CLFDM.fit", lambda: dict(n_components=2, n_asym=1, demos=_ds_demos()), _clfdm,
        dict(n_components="count", n_asym="count", demos="dsdemos"), timeout=40),
    Api("GMRDS.fit", lambda: dict(n_components=2, subsample=2, demos=_ds_demos()),
        lambda n_components, subsample, demos: ds_.GMRDS(n_components=n_components, subsample=subsample).fit(_as_demos(demos)),
        dict(n_components="count", subsample="count", demos="dsdemos")),
    Api("DiffeomorphicDS.fit", lambda: dict(n_iter=20, beta=0.5, demos=_ds_demos()), _diffeo,
        dict(n_iter="count", beta="real", demos="dsdemos"), timeout=40),
    Api("Policy.rollout", lambda: dict(model=_fitted("gmrds"), x0=np.array([[-3.0, 2.0]]), dt=0.01, T=50),
        lambda model, x0, dt, T: model.rollout(x0, dt=dt, T=T), dict(x0="data", dt="real", T="count")),
    Api("training_data", lambda: dict(demos=_ds_demos(), subsample=1), lambda demos, subsample: ds_.training_data(_as_demos(demos), subsample=subsample),
        dict(demos="dsdemos", subsample="count")),
    Api("dtw", lambda: dict(a=_curve(0), b=_curve(1)), ds_.dtw, dict(a="data", b="data")),
    Api("cosine_error", lambda: dict(pred=_curve(0), true=_curve(1)), ds_.cosine_error, dict(pred="data", true="data")),
    Api("swept_error_area", lambda: dict(a=_curve(0), b=_curve(1)), ds_.swept_error_area, dict(a="data", b="data")),
    # ---- reference and control
    Api("Reference", lambda: dict(mu=np.zeros((5, 2)), Q=np.stack([np.eye(2)] * 5), cov=None, dt=0.1), oc.Reference,
        dict(mu="data", Q="cov", dt="real")),
    Api("Reference.from_covariances", lambda: dict(mu=np.zeros((5, 2)), cov=np.stack([np.eye(2)] * 5), reg=1e-6),
        lambda mu, cov, reg: oc.Reference.from_covariances(mu, cov, reg=reg), dict(mu="data", cov="cov", reg="real")),
    Api("Reference[]", lambda: dict(ref=_reference(), index=3), lambda ref, index: ref[index], dict(index="index")),
    Api("LinearSystem", lambda: dict(A=np.eye(2), B=np.ones((2, 1)), dt=0.1), c_.LinearSystem, dict(A="square", B="array", dt="real")),
    Api("Integrator", lambda: dict(dim=2, order=2, dt=0.01), c_.Integrator, dict(dim="count", order="count", dt="real")),
    Api("lqt", lambda: dict(R=1e-2 * np.eye(2), x0=np.zeros(4), method="recursive", mu=_reference().mu, Q=_reference().Q),
        _lqt, dict(R="cov", x0="vector", method="choice", mu="data", Q="cov")),
    Api("lqt[batch]", lambda: dict(R=1e-2 * np.eye(2), x0=np.zeros(4), method="batch", mu=_reference().mu, Q=_reference().Q),
        _lqt, dict(R="cov", x0="vector", Q="cov")),
    Api("lqr", lambda: dict(Q=np.eye(2), R=np.eye(1), method="doubling", A=np.array([[1.0, 0.1], [0.0, 1.0]]), B=np.array([[0.0], [0.1]])),
        _lqr, dict(Q="cov", R="cov", method="choice", A="square", B="array")),
    Api("solve_care", lambda: dict(A=np.array([[0.0, 1.0], [0.0, 0.0]]), B=np.array([[0.0], [1.0]]), Q=np.eye(2), R=np.eye(1)),
        c_.solve_care, dict(A="square", B="array", Q="cov", R="cov")),
    Api("finite_horizon_lqr", lambda: dict(system=_system(), Q=_eye4, R=np.eye(2), T=10),
        c_.finite_horizon_lqr, dict(Q="cov", R="cov", T="count")),
    Api("MPC.solve", lambda: dict(horizon=10, R=1e-2, u_min=-5.0, u_max=5.0, x_min=None, solver="osqp", x=np.zeros(4)),
        _mpc_solve, dict(horizon="count", R="real", u_min="bound", u_max="bound", x_min="bound", solver="choice", x="vector"),
        timeout=30),
    Api("MPC.solve[daqp]", lambda: dict(horizon=10, R=1e-2, u_min=-5.0, u_max=5.0, x_min=None, solver="daqp", x=np.zeros(4)),
        _mpc_solve, dict(u_min="bound", u_max="bound", x_min="bound", x="vector"), timeout=30),
    Api("BalanceMPC.solve", lambda: dict(height=0.8, points=np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]),
                                         x=np.zeros(4), horizon=0.5),
        _balance, dict(height="real", points="data", x="vector", horizon="real"), timeout=30),
    Api("ioc_variability", lambda: dict(X=np.stack([_curve(0), _curve(1), _curve(2)]), reg=1e-6),
        lambda X, reg: c_.ioc_variability(X, reg=reg), dict(X="array", reg="real")),
    Api("simulate", lambda: dict(x0=np.zeros(4), steps=15), lambda x0, steps: c_.simulate(
        _system(), c_.lqt(_system(), _reference(), 1e-2 * np.eye(2), np.zeros(4)), x0, steps), dict(x0="vector", steps="count")),
    Api("simulate[effects]", lambda: dict(lower=-1.0, upper=1.0, std=0.01, factor=1.0),
        lambda lower, upper, std, factor: c_.simulate(c_.Plant(_system(), [c_.ActuatorLimits(lower, upper), c_.MeasurementNoise(std),
                                                                           c_.ProcessNoise(std), c_.MassScale(factor)]),
                                                      _fitted("lqt"), np.zeros(4), 10),
        dict(lower="bound", upper="bound", std="real", factor="real")),
    Api("MPCController", lambda: dict(t=0, x=np.zeros(4)),
        lambda t, x: c_.MPCController(c_.MPC(_system(), 10, 1e-2, solver="osqp"), _reference(30))(t, x), dict(t="index", x="vector")),
    Api("ioc_bilevel", lambda: dict(X=np.stack([np.column_stack([np.linspace(0, 1, 20), np.zeros(20), np.full(20, 1.0), np.zeros(20)])] * 2),
                                    mu=np.column_stack([np.linspace(0, 1, 20), np.zeros(20), np.full(20, 1.0), np.zeros(20)]), max_iter=5),
        lambda X, mu, max_iter: c_.ioc_bilevel(_system(), X, mu, max_iter=max_iter), dict(X="array", mu="data", max_iter="count"),
        timeout=40),
    # ---- inverse kinematics
    Api("IK.step", lambda: dict(q=np.array([0.1, 0.2, 0.3]), dt=0.01, target=np.array([0.8, 0.5, 0.0]), damping=1e-6),
        _ik_step, dict(q="vector", dt="real", target="vector", damping="real")),
    Api("FrameTask", lambda: dict(frame="tool", mask="position", weight=1.0, gain=1.0),
        lambda frame, mask, weight, gain: oc.ik.FrameTask(_arm(), frame, mask=mask, weight=weight, gain=gain).weight,
        dict(frame="choice", mask="choice", weight="real", gain="real")),
    Api("PostureTask", lambda: dict(target=np.array([0.1, 0.2, 0.3]), weight=np.ones(3)),
        lambda target, weight: oc.ik.PostureTask(_arm(), target=target, weight=weight).weight, dict(target="vector", weight="vector")),
    Api("JointVelocityLimit", lambda: dict(velocity_limit=np.ones(3), scale=1.0),
        lambda velocity_limit, scale: oc.ik.JointVelocityLimit(_arm(), velocity_limit, scale=scale),
        dict(velocity_limit="vector", scale="real")),
    Api("IK.step[velocity limit]", lambda: dict(q=np.array([0.1, 0.2, 0.3]), dt=0.01),
        lambda q, dt: oc.ik.IK(_arm(), levels=[[oc.ik.PostureTask(_arm())]], limits=[oc.ik.JointVelocityLimit(_arm())]).step(q, dt),
        dict(q="vector", dt="real")),
    Api("robots.load", lambda: dict(name="talos"), lambda name: oc.robots.load(name).nq,
        dict(name="choice"), timeout=60),
    Api("planar_arm", lambda: dict(n_links=3, length=0.5), lambda n_links, length: oc.robots.planar_arm(n_links, length).nq,
        dict(n_links="count", length="real")),
    Api("convex_hull_2d", lambda: dict(points=_blobs()), oc.ik.convex_hull_2d, dict(points="data")),
    Api("damped_pinv_svd", lambda: dict(M=np.arange(6.0).reshape(2, 3) + np.eye(2, 3), damping=1e-6), oc.ik.damped_pinv_svd,
        dict(M="array", damping="real")),
    # ---- data
    Api("Demo", lambda: dict(t=_t(), x=_curve(0)), d_.Demo, dict(t="time", x="data")),
    Api("Demos", lambda: dict(demos=[(_t(), _curve(0)), (_t(), _curve(1))]), d_.Demos, dict(demos="dsdemos")),
    Api("finite_difference", lambda: dict(t=_t(), y=_curve(0), order=1), d_.finite_difference, dict(t="time", y="data", order="count")),
    Api("lasa", lambda: dict(name="Angle"), d_.lasa, dict(name="choice")),
    Api("Reference.load", lambda: dict(path=_saved("reference")), oc.Reference.load, dict(path="path")),
    Api("Demos.load", lambda: dict(path=_saved("demos")), d_.Demos.load, dict(path="path")),
    Api("Demos.from_csv", lambda: dict(paths=_saved("csv")), d_.Demos.from_csv, dict(paths="csv")),
    Api("GMM.load", lambda: dict(path=_saved("gmm")), m_.GMM.load, dict(path="path")),
    Api("HMM.load", lambda: dict(path=_saved("hmm")), m_.HMM.load, dict(path="path")),
    Api("DMP.load", lambda: dict(path=_saved("dmp")), m_.DMP.load, dict(path="path")),
    Api("GPR.load", lambda: dict(path=_saved("gpr")), m_.GPR.load, dict(path="path")),
    Api("LQTSolution.rollout", lambda: dict(model=_fitted("lqt"), x0=np.zeros(4)), lambda model, x0: model.rollout(x0),
        dict(x0="vector")),
    Api("LQTSolution()", lambda: dict(model=_fitted("lqt"), t=3, x=np.zeros(4)), lambda model, t, x: model(t, x),
        dict(t="index", x="vector")),
    Api("lqr_continuous", lambda: dict(A=np.array([[0.0, 1.0], [0.0, 0.0]]), B=np.array([[0.0], [1.0]]), Q=np.eye(2), R=np.eye(1)),
        c_.lqr_continuous, dict(A="square", B="array", Q="cov", R="cov")),
    Api("solve_dare", lambda: dict(A=np.array([[1.0, 0.1], [0.0, 1.0]]), B=np.array([[0.0], [0.1]]), Q=np.eye(2), R=np.eye(1),
                                   method="doubling"),
        c_.solve_dare, dict(A="square", B="array", Q="cov", R="cov", method="choice")),
    Api("ioc_kkt", lambda: dict(X=np.stack([np.column_stack([np.linspace(0, 1, 20), np.zeros(20), np.full(20, 1.0), np.zeros(20)])] * 2)),
        lambda X: c_.ioc_kkt(_system(), X), dict(X="array")),
    Api("LinearConstraint", lambda: dict(G=np.array([[1.0, 0.0, 0.0, 0.0]]), upper=np.array([1.0]), lower=np.array([-1.0])),
        lambda G, upper, lower: c_.LinearConstraint(G=G, upper=upper, lower=lower), dict(G="array", upper="bound", lower="bound")),
    Api("SupportPolygon", lambda: dict(points=np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])),
        c_.SupportPolygon, dict(points="data")),
    Api("Reference.via_points", lambda: dict(T=20, point=np.array([1.0, 0.0]), precision=np.eye(2) * 1e3, n=2),
        lambda T, point, precision, n: oc.Reference.via_points(T, {10: (point, precision), -1: (point, precision)}, n=n),
        dict(T="count", point="vector", precision="cov", n="count")),
    Api("Reference.select/embed", lambda: dict(ref=_reference(), dims=[0, 1], n=6),
        lambda ref, dims, n: ref.select(dims).embed(n, [0, 1]), dict(dims="dims", n="count")),
    # ---- more models
    Api("TPHSMM.fit", lambda: dict(n_states=3, demos=[_tx(0), _tx(1)], frames=[_frames(0), _frames(1)]),
        lambda n_states, demos, frames: m_.TPHSMM(n_states, max_iter=10, random_state=0).fit(demos, frames),
        dict(n_states="count", demos="seqs"), timeout=30),
    Api("TPHSMM.reference", lambda: dict(model=_fitted("tphsmm"), T=30, A=np.stack([np.eye(3)] * 2), b=np.zeros((2, 3))),
        lambda model, T, A, b: model.reference(T, frames=m_.Frames(A, b)), dict(T="count", A="array", b="array")),
    Api("HSMM.predict", lambda: dict(model=_fitted("hsmm"), sequence=_curve(2)), lambda model, sequence: model.predict(sequence),
        dict(sequence="data")),
    Api("ProMP.sample", lambda: dict(model=_fitted("promp"), n=3, phase=20), lambda model, n, phase: model.sample(n, phase, random_state=0),
        dict(n="count", phase="count")),
    Api("GMM.fit[lengths]", lambda: dict(X=np.vstack([_tx(0), _tx(1)]), lengths=[40, 40]),
        lambda X, lengths: m_.GMM(2, init="kbins", random_state=0).fit(X, lengths=lengths), dict(X="data", lengths="vector")),
    Api("Policy.f", lambda: dict(model=_fitted("gmrds"), x=np.array([[-3.0, 2.0], [0.5, 0.1]])), lambda model, x: model.f(x),
        dict(x="data")),
    Api("RadialBasis.cover", lambda: dict(n_basis=6, low=0.0, high=1.0, x=_t(9)),
        lambda n_basis, low, high, x: m_.RadialBasis.cover(n_basis, low, high)(x), dict(n_basis="count", low="real", high="real", x="vector")),
    Api("polynomial_features", lambda: dict(x=_t(9), degree=3), m_.polynomial_features, dict(x="vector", degree="count")),
    Api("RBF kernel", lambda: dict(length_scale=0.3, X=_t(9)[:, None]), lambda length_scale, X: m_.RBF(length_scale)(X),
        dict(length_scale="real", X="data")),
    Api("product_of_frames", lambda: dict(means=np.zeros((2, 2, 3)), covariances=np.broadcast_to(np.eye(3), (2, 2, 3, 3)).copy()),
        lambda means, covariances: m_.product_of_frames(means, covariances, _frames(0)), dict(means="array", covariances="cov")),
    Api("velocity_rmse", lambda: dict(pred=_curve(0), true=_curve(1)), ds_.velocity_rmse, dict(pred="data", true="data")),
    Api("perturbed_starts", lambda: dict(starts=_curve(0)[:3], n=5, scale=1.0),
        lambda starts, n, scale: ds_.perturbed_starts(starts, n, 0.1, 0.3, scale), dict(starts="data", n="count", scale="real")),
    # ---- refinement
    Api("optimize", lambda: dict(n_updates=3, mean=np.zeros(3)),
        lambda n_updates, mean: r_.optimize(r_.PIBB(mean, 0.5, n_samples=6, random_state=0), lambda th: float(th @ th), n_updates,
                                            executor=None, progress=False), dict(n_updates="count", mean="vector")),
    Api("CMAES", lambda: dict(mean=np.zeros(3), cov=0.5 * np.eye(3)), lambda mean, cov: r_.CMAES(mean, cov, random_state=0).ask(),
        dict(mean="vector", cov="cov")),
    Api("PoWER", lambda: dict(mean=np.zeros(3), cov=0.5 * np.eye(3), n_best=4),
        lambda mean, cov, n_best: r_.PoWER(mean, cov, n_best=n_best, n_samples=6, random_state=0).ask(),
        dict(mean="vector", cov="cov", n_best="count")),
    Api("recognize_priorities", lambda: dict(dq=np.tile([0.1, 0.2, 0.0], (5, 1)), A1=np.tile([[[1.0, 0.0, 0.0]]], (5, 1, 1)),
                                             b1=np.full((5, 1), 0.1)),
        lambda dq, A1, b1: r_.recognize_priorities(dq, [A1, np.tile([[[0.0, 1.0, 0.0]]], (5, 1, 1))], [b1, np.full((5, 1), 0.2)]).order,
        dict(dq="vector", A1="array", b1="vector")),
    Api("PIBB.ask/tell", lambda: dict(mean=np.zeros(3), cov=0.5, n_samples=6, costs=np.arange(6.0)), _optimizer_step,
        dict(mean="vector", cov="real", n_samples="count", costs="vector")),
    Api("CEM", lambda: dict(mean=np.zeros(3), cov=np.eye(3), n_elite=3),
        lambda mean, cov, n_elite: r_.CEM(mean, cov, n_elite=n_elite, n_samples=6, random_state=0).ask(),
        dict(mean="vector", cov="cov", n_elite="count")),
    Api("cem_weights", lambda: dict(costs=np.arange(8.0), n_elite=3), r_.cem_weights, dict(costs="vector", n_elite="count")),
    Api("pibb_weights", lambda: dict(costs=np.arange(8.0), eliteness=10.0), r_.pibb_weights, dict(costs="vector", eliteness="real")),
    Api("power_weights", lambda: dict(costs=np.arange(8.0), eliteness=10.0), r_.power_weights, dict(costs="vector", eliteness="real")),
    Api("time_weights", lambda: dict(T=10), r_.time_weights, dict(T="count")),
    Api("cost_to_go", lambda: dict(step_costs=np.ones((4, 10))), r_.cost_to_go, dict(step_costs="data")),
    Api("floor_eigenvalues", lambda: dict(cov=np.diag([1.0, 1e-9]), floor=1e-6), r_.floor_eigenvalues, dict(cov="cov", floor="real")),
    Api("ViapointTask", lambda: dict(n_dims=1, n_basis=5, theta=np.zeros(5)),
        lambda n_dims, n_basis, theta: r_.ViapointTask(n_dims, n_basis)(theta), dict(n_dims="count", n_basis="count", theta="vector")),
]


def cases() -> list[tuple[str, str, str]]:
    """Every case ``(api, slot, variant)`` in a fixed order."""
    out = []
    for api in APIS:
        out.append((api.name, "valid", "valid"))
        for slot, kind in api.slots.items():
            out.extend((api.name, slot, v) for v in VARIANTS[kind] if (slot, v) not in api.skip)
    return out


#: Two probes of the runner itself (not in :func:`cases`): a call that kills its process
#: and one that never returns.
PROBES = [
    Api("_probe_crash", lambda: {}, lambda: os._exit(3), {}),
    Api("_probe_hang", lambda: {}, lambda: time.sleep(3600), {}, timeout=2.0),
]
API_BY_NAME = {a.name: a for a in APIS + PROBES}


def build(case: tuple[str, str, str]) -> tuple[Api, Args]:
    """The entry point and the arguments of a case (fresh arrays each call)."""
    name, slot, variant = case
    api = API_BY_NAME[name]
    args = api.base()
    if slot != "valid":
        args[slot] = VARIANTS[api.slots[slot]][variant](args[slot])
    return api, args
