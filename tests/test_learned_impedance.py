"""LearnedImpedance: the gains it hands to a task are the LQT's (recursive gains, the
chapter's eq. 55 feed-forward form, the batch optimum re-solved from a perturbed start), and
on a point mass the deviation under a known impulse is the closed-loop closed form."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import FrameTask
from occtrl.inverse_dynamics import AccelerationTask
from occtrl.loops import LearnedImpedance, TaskMap, TrajectoryPolicy

PLANE = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])  # x1 -> -y, x2 -> +z


def anisotropic_reference(T: int, dt: float, seed: int = 0) -> oc.Reference:
    """Step-wise 2-D targets with full precisions whose principal axes turn per segment
    (precisions 1 and 1/25: one direction 5x tighter in standard deviation)."""
    rng = np.random.default_rng(seed)
    mu, Q = np.zeros((T, 4)), np.zeros((T, 4, 4))
    for s, seg in enumerate(np.array_split(np.arange(T), 4)):
        a = 0.6 * s + 0.3
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        mu[seg, :2] = rng.uniform(-20, 20, 2)
        Q[seg, :2, :2] = R @ np.diag([1.0, 1 / 25]) @ R.T
    return oc.Reference(mu, Q, dt=dt)


@pytest.fixture(scope="module")
def lqt():
    dt = 0.02
    ref = anisotropic_reference(120, dt)
    system = oc.control.Integrator(dim=2, order=2, dt=dt)
    x0 = np.array([5.0, -3.0, 1.0, 0.5])
    return system, ref, x0, oc.control.lqt(system, ref, R=1e-3, x0=x0, method="recursive")


def plane_map():
    return TaskMap([0.3, -0.2, 1.1], PLANE, 0.004)  # mm -> m


def test_gains_are_the_lqt_feedback_gains_mapped(lqt):
    system, ref, x0, sol = lqt
    tm = plane_map()
    imp = LearnedImpedance(sol, tm, normal_stiffness=50.0, normal_damping=7.0)
    N = tm.complement @ tm.complement.T
    robot = oc.robots.load("talos")
    for j in (0, 17, 64, sol.T - 2):
        r = imp(j * sol.system.dt + 1e-4)
        np.testing.assert_allclose(r.stiffness, PLANE @ sol.K[j][:, :2] @ PLANE.T + 50.0 * N, atol=1e-12)
        np.testing.assert_allclose(r.damping, PLANE @ sol.K[j][:, 2:] @ PLANE.T + 7.0 * N, atol=1e-12)
        # what an acceleration task takes from it is those matrices, unchanged
        task = AccelerationTask(FrameTask(robot, "right_hand", mask="position"))
        task.set_gains(r.stiffness, r.damping)
        np.testing.assert_array_equal(task.stiffness, r.stiffness)
        np.testing.assert_array_equal(task.damping, r.damping)
    # after the horizon: the last state held at rest with the last gains
    last = imp(10.0)
    np.testing.assert_allclose(last.position, tm.position(sol.x[-1, :2]))
    assert not last.velocity.any() and np.isinf(last.t1)


def test_command_is_the_recursive_policy_and_eq_55(lqt):
    """At t = j dt the impedance's acceleration from any state of the plane is the LQT's
    u_j = k_j - K_j x mapped, which is also K_j (mu_j - x) + f_j (eq. 55)."""
    system, ref, x0, sol = lqt
    tm = plane_map()
    imp = LearnedImpedance(sol, tm)
    rng = np.random.default_rng(1)
    for j in rng.integers(0, sol.T - 1, 8):
        xc = sol.x[j] + rng.normal(scale=[5, 5, 20, 20])
        x_task = np.concatenate([tm.position(xc[:2]), tm.vector(xc[2:])])
        a = imp.command(j * system.dt, x_task)
        np.testing.assert_allclose(tm.inverse_vector(a), sol(int(j), xc), rtol=1e-9, atol=1e-9)
        eq55 = sol.K[j] @ (ref.mu[j] - xc) + sol.feedforward[j]
        np.testing.assert_allclose(tm.inverse_vector(a), eq55, rtol=1e-9, atol=1e-9)
        assert abs(a @ tm.complement[:, 0]) < 1e-12  # nothing across the plane on the plane


def point_mass(policy, x0, t_end, h, force=None, mass=1.0):
    """A point mass integrated exactly (zero-order hold of the force over h) under
    ``a = policy.command(t, x) + f(t) / m``."""
    n = int(round(t_end / h))
    d = len(x0) // 2
    X = np.empty((n + 1, 2 * d))
    X[0] = x0
    for k in range(n):
        t = k * h
        a = policy(t).command(t, X[k, :d], X[k, d:]) + (0 if force is None else force(t) / mass)
        X[k + 1, :d] = X[k, :d] + h * X[k, d:] + 0.5 * h * h * a
        X[k + 1, d:] = X[k, d:] + h * a
    return X


@pytest.mark.parametrize("method", ["recursive", "augmented"])
def test_closed_loop_from_a_perturbed_start_is_the_batch_optimum(lqt, method):
    """The impedance closed on a point mass at the LQT's own step, from a start it was not
    solved for, follows the batch solver's optimum re-solved from that start (banded KKT:
    another algorithm, no gains)."""
    system, ref, x0, _ = lqt
    sol = oc.control.lqt(system, ref, R=1e-3, x0=x0, method=method)
    batch = oc.control.lqt(system, ref, R=1e-3, x0=x0, method="batch")
    x1 = x0 + np.array([8.0, -6.0, 30.0, -10.0])
    tm = TaskMap.identity(2)
    X = point_mass(LearnedImpedance(sol, tm), x1, (sol.T - 1) * system.dt, system.dt)
    np.testing.assert_allclose(X, batch.rollout(x1)[0], atol=1e-6 * np.abs(X).max())


def closed_loop_impulse(imp, t_push, v_kick, t_end):
    """Closed form of the deviation after a velocity kick: over each LQT step the gains are
    constant, so δ(t) = expm(A_cl (t - t_j)) δ(t_j) with A_cl = [[0, I], [-K_p, -K_d]]."""
    D = len(v_kick)
    delta = np.concatenate([np.zeros(D), v_kick])
    out, t = [(t_push, delta)], t_push
    while t < t_end - 1e-12:
        r = imp(t)
        t_next = min(r.t1, t_end)
        A = np.block([[np.zeros((D, D)), np.eye(D)], [-r.stiffness, -r.damping]])
        delta = scipy.linalg.expm(A * (t_next - t)) @ delta
        t = t_next
        out.append((t, delta))
    return out


def test_point_mass_deviation_under_an_impulse_matches_the_closed_form(lqt):
    """A 2 kg point mass tracking the learned impedance at 1 kHz, pushed by 0.4 N·s over
    one step: its deviation from the unpushed run equals the closed-loop closed form
    (piecewise matrix exponentials of the LQT's gains) to the 1 kHz sampling."""
    system, ref, x0, sol = lqt
    tm = TaskMap.identity(2)
    imp = LearnedImpedance(sol, tm)
    h, mass, t_push, J = 1e-3, 2.0, 0.5, np.array([0.3, -0.2646])
    xs = np.concatenate([sol.x[0]])
    nominal = point_mass(imp, xs, 1.2, h)
    pushed = point_mass(imp, xs, 1.2, h, force=lambda t: J / h if abs(t - t_push) < h / 2 else 0.0 * J, mass=mass)
    k0 = int(round(t_push / h)) + 1  # the kick is complete after the push step
    for t, delta in closed_loop_impulse(imp, k0 * h, J / mass, 1.2):
        k = int(round(t / h))
        # first-order-hold of a sampled PD: error O(h * |A_cl|) relative
        np.testing.assert_allclose(pushed[k] - nominal[k], delta, atol=3e-3 * np.abs(J / mass).max())


def test_constant_gains_critically_damped_peak():
    """Fixed critically damped gains K_p = w², K_d = 2w: after a kick v the peak deviation
    is v / (w e) at t = 1 / w (closed form of the critically damped oscillator)."""
    w, v, h = 8.0, 0.25, 1e-4
    policy = TrajectoryPolicy(np.zeros((1, 1)), 0.01, stiffness=w * w)
    X = point_mass(policy, np.array([0.0, v]), 1.0, h)
    k = int(np.argmax(X[:, 0]))
    assert X[k, 0] == pytest.approx(v / (w * np.e), rel=1e-3)
    assert k * h == pytest.approx(1.0 / w, abs=2 * h)


def test_precision_directions_follow_the_reference(lqt):
    system, ref, x0, sol = lqt
    tm = plane_map()
    imp = LearnedImpedance(sol, tm)
    for j in (10, 50, 100):
        low, high, prec = imp.precision_directions(j)
        P = ref.Q[j, :2, :2]
        w, V = np.linalg.eigh(P)
        np.testing.assert_allclose(prec, [w[0], w[1]])
        np.testing.assert_allclose(abs(low @ (PLANE @ V[:, 0])), 1.0)
        np.testing.assert_allclose(abs(high @ (PLANE @ V[:, 1])), 1.0)
        # learned stiffness is larger along the precise direction (minimal intervention)
        K = imp(j * system.dt).stiffness
        assert high @ K @ high > low @ K @ low


def test_bad_input(lqt):
    system, ref, x0, sol = lqt
    with pytest.raises(InputError, match="batch"):
        LearnedImpedance(oc.control.lqt(system, ref, R=1e-3, x0=x0, method="batch"))
    with pytest.raises(InputError, match="double integrator"):
        s1 = oc.control.Integrator(dim=2, order=1, dt=0.02)
        LearnedImpedance(oc.control.lqt(s1, ref.select([0, 1]), R=1e-3, x0=x0[:2]))
    with pytest.raises(InputError, match="covers 3"):
        LearnedImpedance(sol, TaskMap.identity(3))
    with pytest.raises(InputError, match="time"):
        LearnedImpedance(sol)(-1.0)
    assert LearnedImpedance(sol)(-1e-10).t0 == 0.0  # rounding below a phase start stays on step 0
