"""Closed-loop harness: exact model reproduces the LQT prediction, pushes are rejected,
plant effects do what they say, runs are reproducible, metrics are right."""

from __future__ import annotations

import numpy as np
import pytest

import occtrl as oc
from occtrl.control import (
    MPC,
    ActuatorLimits,
    Controller,
    Delay,
    Integrator,
    LinearConstraint,
    LQTController,
    MassScale,
    MeasurementNoise,
    MPCController,
    Plant,
    ProcessNoise,
    Push,
    metrics,
    simulate,
)
from occtrl.exceptions import InputError


@pytest.fixture(scope="module")
def system():
    return Integrator(dim=2, order=2, dt=0.01)


@pytest.fixture(scope="module")
def reference():
    T = 200
    s = np.linspace(0, np.pi, T)
    mu = np.zeros((T, 4))
    mu[:, 0], mu[:, 1] = 0.3 * np.sin(s), 0.2 * (1 - np.cos(s))
    Q = np.zeros((T, 4, 4))
    Q[:, 0, 0] = Q[:, 1, 1] = 1e2
    Q[-1] = np.diag([1e3, 1e3, 1e1, 1e1])
    return oc.Reference(mu, Q, dt=0.01)


class Constant(Controller):
    def __init__(self, u):
        self.u = np.asarray(u, float)

    def __call__(self, t, x):
        return self.u + 0.0 * t


def test_exact_model_tracks_as_lqt_predicts(system, reference):
    R = 1e-4
    x0 = np.array([0.05, -0.05, 0.0, 0.0])
    sol = oc.control.lqt(system, reference, R, x0)
    log = simulate(system, LQTController(sol), x0, steps=reference.T - 1)
    np.testing.assert_allclose(log.x, sol.x, atol=1e-10)
    np.testing.assert_allclose(log.u, sol.u, atol=1e-10)
    m = metrics(log, reference, R=R)
    np.testing.assert_allclose(m["cost"], sol.cost(), rtol=1e-10)  # eq. (47) computed twice
    assert m["failures"] == 0 and m["u_violation"] == 0.0


def test_push_is_rejected_by_lqt_and_mpc(system, reference):
    """A velocity push at step 80: the error jumps, then decays back to the unpushed level."""
    R, x0, steps = 1e-4, np.zeros(4), reference.T - 1
    sol = oc.control.lqt(system, reference, R, x0)
    push = Push(step=80, dx=[0.0, 0.0, 0.5, -0.3])
    free = simulate(system, LQTController(sol), x0, steps)
    pushed = simulate(Plant(system, [push]), LQTController(sol), x0, steps)
    dev = np.linalg.norm(pushed.x[:, :2] - free.x[:, :2], axis=1)
    assert dev[:81].max() == 0.0 and dev[81:110].max() > 5e-3
    assert dev[-1] < 0.02 * dev[81:110].max()  # recovered
    mpc = MPC(system, 40, R, u_min=-3, u_max=3, solver="daqp")
    steps = reference.T + 60  # past the end the MPC holds the final target
    run = simulate(Plant(system, [push]), MPCController(mpc, reference), x0, steps)
    m = metrics(run, reference, u_min=-3, u_max=3, dims=[0, 1])
    assert m["failures"] == 0 and m["u_violation"] <= 1e-7
    assert np.abs(run.u).max() > 2.99  # the bounds were active after the push
    calm = simulate(system, MPCController(mpc, reference), x0, steps)
    dev = np.linalg.norm(run.x[:, :2] - calm.x[:, :2], axis=1)
    assert dev[:81].max() < 1e-9 and dev[81:110].max() > 5e-3
    assert dev[-1] < 0.02 * dev[81:110].max()
    assert m["final_error"] < 1e-3


def test_delay_limits_and_mass_scale(system):
    x0 = np.zeros(4)
    ctrl = Constant([2.0, -0.5])
    log = simulate(Plant(system, [Delay(3)]), ctrl, x0, steps=10)
    np.testing.assert_array_equal(log.u_applied[:3], 0.0)
    np.testing.assert_array_equal(log.u_applied[3:], log.u[:-3])
    log = simulate(Plant(system, [ActuatorLimits(-1, 1)]), ctrl, x0, steps=5)
    np.testing.assert_array_equal(log.u_applied, np.tile([1.0, -0.5], (5, 1)))
    log = simulate(Plant(system, [MassScale(2.0)]), ctrl, x0, steps=20)
    heavy = oc.control.LinearSystem(system.A, system.B / 2.0, system.dt)
    np.testing.assert_allclose(log.x, heavy.simulate(x0, np.tile([2.0, -0.5], (20, 1))), atol=1e-14)
    # effects compose in the given order: saturation then the heavier mass
    log = simulate(Plant(system, [ActuatorLimits(-1, 1), MassScale(2.0)]), ctrl, x0, steps=4)
    np.testing.assert_allclose(log.u_applied, np.tile([0.5, -0.25], (4, 1)))


def test_noise_is_reproducible_with_a_seed(system, reference):
    sol = oc.control.lqt(system, reference, 1e-4, np.zeros(4))
    plant = Plant(system, [ProcessNoise(1e-3), MeasurementNoise(1e-3)])
    a = simulate(plant, LQTController(sol), np.zeros(4), 50, seed=3)
    b = simulate(plant, LQTController(sol), np.zeros(4), 50, seed=3)
    c = simulate(plant, LQTController(sol), np.zeros(4), 50, seed=4)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
    assert np.abs(a.x - c.x).max() > 1e-5
    assert np.abs(a.y - a.x[:-1]).max() > 1e-4  # the controller saw noisy states


def test_metrics_against_hand_computation(system):
    ref = oc.Reference(np.zeros((4, 4)), np.stack([np.zeros((4, 4)), np.eye(4), np.zeros((4, 4)), 4 * np.eye(4)]))
    log = simulate(system, Constant([100.0, 0.0]), np.array([0.0, 0.0, 1.0, 0.0]), steps=3)
    m = metrics(
        log, ref, u_min=-1, u_max=50, x_max=[np.inf, np.inf, 2.0, np.inf],
        constraints=[LinearConstraint(H=np.array([[1.0, 1.0]]), upper=60.0)],
    )  # fmt: skip
    w1 = log.x[1] @ log.x[1]
    w3 = 4 * log.x[3] @ log.x[3]
    np.testing.assert_allclose(m["cost"], w1 + w3)
    np.testing.assert_allclose(m["tracking_rms"], np.sqrt((w1 + w3) / 2))
    np.testing.assert_allclose(m["u_violation"], 50.0)
    np.testing.assert_allclose(m["x_violation"], log.x[1:, 2].max() - 2.0)
    np.testing.assert_allclose(m["constraint_violation"], 40.0)
    np.testing.assert_allclose(m["final_error"], np.linalg.norm(log.x[3]))


def test_constrained_mpc_in_the_loop_respects_limits(system, reference):
    """Velocity and acceleration limits hold on the real run with an exact model."""
    vmax = 0.25
    mpc = MPC(system, 30, 1e-4, u_min=-2, u_max=2, x_min=[-np.inf, -np.inf, -vmax, -vmax], x_max=[np.inf, np.inf, vmax, vmax], solver="osqp")
    log = simulate(system, MPCController(mpc, reference), np.zeros(4), reference.T - 1)
    m = metrics(log, reference, u_min=-2, u_max=2, x_min=[-np.inf, -np.inf, -vmax, -vmax], x_max=[np.inf, np.inf, vmax, vmax])
    assert m["failures"] == 0
    assert m["u_violation"] <= 1e-5 and m["x_violation"] <= 1e-5
    assert np.abs(log.x[:, 2:]).max() > vmax - 1e-3  # the velocity limit was reached
    assert m["solve_time_max_ms"] >= m["solve_time_median_ms"] > 0


def test_figure_draws_the_optimal_push_response(tmp_path, system, reference):
    """The figure's curves are the logged run, and the logged response to the push is the
    optimum from the pushed state: a batch re-solve (banded KKT, a second algorithm) of the
    rest of the horizon from there gives the same states (Bellman: the LQT policy is
    optimal from every state)."""
    from occtrl.viz.plots import plot_closed_loop, save_figure

    sol = oc.control.lqt(system, reference, 1e-4, np.zeros(4))
    steps, push = reference.T - 1, 50
    log = simulate(Plant(system, [Push(push, [0, 0, 0.3, 0])]), LQTController(sol), np.zeros(4), steps)
    rest = oc.control.lqt(system, reference[push:], 1e-4, log.x[push], method="batch")
    np.testing.assert_allclose(log.x[push:], rest.x, atol=1e-9)
    np.testing.assert_allclose(log.u[push:], rest.u, atol=1e-7)
    np.testing.assert_allclose(log.x[: push + 1] - [0, 0, 0.3, 0] * (np.arange(push + 1) == push)[:, None], sol.x[: push + 1], atol=1e-12)
    active = np.abs(reference.Q).max(axis=(1, 2)) > 0
    fig = plot_closed_loop(log.x, log.u, reference.mu, active, dt=0.01, solve_time=log.solve_time, events={"push": push})
    path, pos, cmd, timing = fig.axes
    np.testing.assert_array_equal(path.lines[1].get_xydata(), log.x[:, :2])  # the closed-loop path
    np.testing.assert_array_equal(pos.lines[0].get_ydata(), log.x[:, 0])
    np.testing.assert_allclose(pos.lines[0].get_xdata(), 0.01 * np.arange(steps + 1))
    for k in range(2):
        np.testing.assert_array_equal(cmd.lines[k].get_ydata(), log.u[:, k])
    np.testing.assert_allclose(timing.lines[0].get_ydata(), 1e3 * log.solve_time)
    assert any(np.allclose(line.get_xdata(), push * 0.01) for line in pos.lines[2:])  # the push is marked
    assert save_figure(fig, tmp_path / "loop.png").exists()


def test_bad_input(system, reference):
    with pytest.raises(InputError, match="shape"):
        simulate(system, Constant([0.0, 0.0]), np.zeros(3), 5)
    with pytest.raises(InputError, match="non-finite"):
        simulate(system, Constant([0.0, 0.0]), np.array([0.0, np.nan, 0, 0]), 5)
    with pytest.raises(InputError, match="Push.dx"):
        simulate(Plant(system, [Push(2, [1.0, 0.0])]), Constant([0.0, 0.0]), np.zeros(4), 5)
    with pytest.raises(InputError, match="gains"):
        LQTController(oc.control.lqt(system, reference, 1e-4, np.zeros(4), method="batch"))
    with pytest.raises(InputError, match="returned shape"):
        simulate(system, Constant([0.0]), np.zeros(4), 5)


def test_step_counts_are_checked():
    # issue 15 (catalogue): steps=None / "abc" / 2.5 reached int() (raw TypeError/ValueError)
    system = Integrator(1, order=1, dt=0.1)
    for steps in (None, "abc", 2.5, float("inf"), 10**9):
        with pytest.raises(InputError, match="steps"):
            simulate(system, lambda t, x: np.zeros(1), np.zeros(1), steps)
    for bad in (None, "abc", 1.5):
        with pytest.raises(InputError, match="Delay: steps"):
            Delay(bad)
        with pytest.raises(InputError, match="Push: step"):
            Push(bad, np.zeros(1))


def test_effect_settings_are_checked():
    # issue 15 (catalogue): string bounds / std a raw float() error, bounds or std of the
    # wrong size a broadcast error in the first step, factor=None a ufunc TypeError
    system = Integrator(2, order=2, dt=0.05)
    ctrl = lambda t, x: np.zeros(2)  # noqa: E731
    for make, match in ((lambda: ActuatorLimits("abc", 1.0), "ActuatorLimits: lower"), (lambda: ActuatorLimits(-1.0, np.nan), "NaN"),
                        (lambda: ProcessNoise("abc"), "ProcessNoise: std"), (lambda: MeasurementNoise(np.full(4, np.inf)), "std"),
                        (lambda: MassScale(None), "MassScale: factor"), (lambda: MassScale(np.ones(2)), "factor")):
        with pytest.raises(InputError, match=match):
            make()
    for effect, match in ((ActuatorLimits(-np.ones(7), 1.0), "7 values for 2 commands"), (ProcessNoise(np.ones(2)), "2 values for 4 states"),
                          (MeasurementNoise(np.ones(3)), "3 values for 4 states")):
        with pytest.raises(InputError, match=match):
            simulate(Plant(system, [effect]), ctrl, np.zeros(4), 5)
    log = simulate(Plant(system, [ActuatorLimits(-np.ones(2), 1.0), ProcessNoise(np.zeros(4))]), ctrl, np.zeros(4), 5)
    assert np.all(log.x == 0.0)
