"""Whole-body IK on Talos: strict priorities, limits, modes and solvers agreeing, bad input."""

import warnings

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

import occtrl as oc
from occtrl.exceptions import InputError, JointLimitWarning, UnknownNameError
from occtrl.ik import (
    IK,
    ComTask,
    FrameTask,
    JointPositionLimit,
    PostureTask,
    RobotState,
    SupportPolygonTask,
    Task,
)


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def feet_and_hand(robot):
    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]
    hand = FrameTask(robot, "right_hand", mask="position")
    return feet, hand


def foot_positions(robot, q):
    return np.array([robot.frame_placement(q, f).translation for f in ("left_foot", "right_foot")])


def test_lead_path_feet_polygon_hand_posture(robot):
    """The main job's call: feet + support polygon > hand (moving target) > posture."""
    feet, hand = feet_and_hand(robot)
    poly = SupportPolygonTask(robot)
    ik = IK(robot, levels=[feet + [poly], [hand], [PostureTask(robot)]], mode="strict")
    q = robot.q0.copy()
    q_in = q.copy()
    p0 = robot.frame_placement(q, "right_hand").translation.copy()
    f0 = foot_positions(robot, q)
    for k in range(200):
        target = p0 + np.array([0.15, -0.1, 0.1]) * min(1.0, k / 100) + 0.03 * np.array([0, np.sin(k / 10), 0])
        hand.set_target(target)
        q, info = ik.step(q, 0.01)
        assert info.ok and np.all(np.isfinite(q))
        assert poly.inside(robot.com(q), tol=1e-6)
    np.testing.assert_array_equal(q_in, robot.q0)  # the caller's array is untouched
    assert np.abs(foot_positions(robot, q) - f0).max() < 1e-6
    assert np.linalg.norm(robot.frame_placement(q, "right_hand").translation - target) < 5e-3  # lag of one step
    assert len(info.residuals) == 3 and info.solve_time > 0


def test_strictness_unreachable_hand(robot):
    """Hand target 2 m away: the feet do not move (< 1e-6 m per step) and the hand ends as
    close as the body allows (SLSQP from the final pose cannot improve it).

    The hand task has Levenberg-Marquardt damping, the IK's remedy for targets out of reach:
    without it the full Gauss-Newton step enters a period-2 cycle at the workspace boundary
    (dq flips sign at the velocity limits) wherever the trajectory first reaches it, which
    rounding decides (measured: 0.493 m from the target with LAPACK's Cholesky in the QP,
    0.518 m with the compiled kernel's; SLSQP's local optimum 0.492 m)."""
    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]
    hand = FrameTask(robot, "right_hand", mask="position", lm_damping=0.1)
    ik = IK(robot, levels=[feet, [hand], [PostureTask(robot)]], mode="strict")
    q = robot.q0.copy()
    target = robot.frame_placement(q, "right_hand").translation + np.array([1.5, -1.0, 0.5])
    hand.set_target(target)
    f_prev = foot_positions(robot, q)
    dist = []
    for _ in range(300):  # 5 ms steps: the velocity limits keep each linearised step small
        q, info = ik.step(q, 0.005)
        f = foot_positions(robot, q)
        assert np.abs(f - f_prev).max() < 1e-6
        f_prev = f
        dist.append(np.linalg.norm(robot.frame_placement(q, "right_hand").translation - target))
    assert dist[-1] < dist[0] - 0.5
    assert np.ptp(dist[-50:]) < 2e-3  # converged (up to chattering at the workspace boundary)
    # independent check: local optimum of the hand distance with feet fixed, within limits
    st = RobotState(robot)
    hand_fid = robot.frame_id("right_hand")
    foot_tasks = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]
    st.update(q)
    for t in foot_tasks:
        t.prepare(st)
    lim = JointPositionLimit(robot)
    lo, hi = lim.compute_bounds(st, 1.0)

    def at(dq):
        st.update(pin.integrate(robot.model, q, dq))
        return st

    def cost(dq):
        s = at(dq)
        r = s.placement(hand_fid).translation - target
        return r @ r

    def feet_err(dq):
        s = at(dq)
        return np.concatenate([t.compute_error(s) for t in foot_tasks])

    bounds = [(a if np.isfinite(a) else None, b if np.isfinite(b) else None) for a, b in zip(lo, hi)]
    sol = minimize(cost, np.zeros(robot.nv), method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": feet_err}], options={"maxiter": 200, "ftol": 1e-12})
    assert np.sqrt(sol.fun) > dist[-1] - 5e-3


def test_lower_levels_do_not_change_higher_residuals(robot):
    feet, hand = feet_and_hand(robot)
    com = ComTask(robot, mask=(1, 1, 0))
    posture = PostureTask(robot)
    q = robot.q0.copy()
    hand.set_target(robot.frame_placement(q, "right_hand").translation + np.array([0.9, -0.5, 0.3]))  # unreachable
    stacks = [
        [feet, [hand]],
        [feet, [hand], [com]],
        [feet, [hand], [com], [posture]],
        [feet, [hand], [posture], [com]],
    ]
    for solver, box in (("daqp", False), ("proxqp", False), ("daqp", True)):
        res = []
        for levels in stacks:
            ik = IK(robot, levels=levels, mode="strict", solver=solver, box_first=box)
            _, info = ik.step(q, 0.05)
            res.append(info.residuals[:2])
        res = np.array(res)
        assert res[0, 1] > 1e-3  # the hand level is not satisfiable in one step
        np.testing.assert_allclose(res, np.broadcast_to(res[0], res.shape), atol=1e-7)


def test_never_leaves_joint_limits(robot):
    feet, hand = feet_and_hand(robot)
    ik = IK(robot, levels=[feet, [hand], [PostureTask(robot, weight=1e-2)]], mode="strict")
    rng = np.random.default_rng(20)
    q = robot.q0.copy()
    center = robot.frame_placement(q, "right_hand").translation
    for k in range(1000):
        hand.set_target(center + rng.uniform(-1.0, 1.0, 3))  # 1000 random targets, many out of reach
        q, info = ik.step(q, 0.05)
        assert robot.within_limits(q), f"step {k} left the limits"
        assert np.all(np.isfinite(q))


def test_nullspace_and_strict_agree_without_active_limits(robot):
    feet, hand = feet_and_hand(robot)
    com = ComTask(robot, mask=(1, 1, 0))
    posture = PostureTask(robot)
    q = robot.q0.copy()
    hand.set_target(robot.frame_placement(q, "right_hand").translation + np.array([0.02, -0.01, 0.01]))
    com.set_target(robot.com(q) + np.array([0.005, 0.0, 0.0]))
    levels = [feet, [hand], [com], [posture]]
    limits = []  # no limits: none can be active
    dqs = {}
    for mode in ("strict", "nullspace"):
        ik = IK(robot, levels=levels, mode=mode, damping=1e-10, limits=limits)
        _, info = ik.step(q, 0.01)
        assert info.active_bounds == ()
        dqs[mode] = info.dq
    np.testing.assert_allclose(dqs["nullspace"], dqs["strict"], atol=1e-6)


def test_continuous_priority_has_no_velocity_jump(robot):
    """Feet > hand > CoM, the priority of the hand over the CoM ramped from 0 to 1 while the
    robot moves: the joint velocity changes little per step; switching it at once jumps."""
    def run(alphas):
        feet, hand = feet_and_hand(robot)
        com = ComTask(robot, mask=(1, 1, 0))
        q = robot.q0.copy()
        hand.set_target(robot.frame_placement(q, "right_hand").translation + np.array([0.25, -0.25, 0.1]))
        com.set_target(robot.com(q) + np.array([0.03, 0.03, 0.0]))
        ik = IK(robot, levels=[feet, [hand], [com], [PostureTask(robot, weight=1e-2)]], mode="nullspace", limits=[])
        vs = []
        for a in alphas:
            ik.set_priority(1, 2, a)
            q, info = ik.step(q, 0.01)
            vs.append(info.dq / 0.01)
        return np.array(vs)

    n = 60
    ramp = run(np.clip(np.linspace(-0.5, 1.5, n), 0, 1))
    switch = run(np.r_[np.zeros(n // 2), np.ones(n - n // 2)])
    # after the first steps (the initial errors decay with gain 1 whatever the priority)
    jump_ramp = np.linalg.norm(np.diff(ramp[5:], axis=0), axis=1).max()
    jump_switch = np.linalg.norm(np.diff(switch[5:], axis=0), axis=1).max()
    assert jump_switch > 5 * jump_ramp
    assert jump_ramp < 0.1 * np.linalg.norm(ramp, axis=1).max()


def test_solvers_and_daqp_hierarchical_agree(robot):
    q = robot.q0.copy()
    dqs = {}
    for solver, hierarchy, box in (("daqp", "cascade", False), ("proxqp", "cascade", False), ("osqp", "cascade", False),
                                   ("daqp", "daqp", False), ("daqp", "cascade", True)):  # fmt: skip
        feet, hand = feet_and_hand(robot)
        hand.set_target(robot.frame_placement(q, "right_hand").translation + np.array([0.05, -0.03, 0.02]))
        poly = SupportPolygonTask(robot)
        ik = IK(robot, levels=[feet + [poly], [hand, ComTask(robot, mask=(1, 1, 0))], [PostureTask(robot)]],
                mode="strict", solver=solver, hierarchy=hierarchy, damping=1e-8, box_first=box)
        _, info = ik.step(q, 0.01)
        assert info.ok
        dqs["box" if box else solver if hierarchy == "cascade" else "daqp_hierarchical"] = info.dq
    for b in ("proxqp", "osqp", "box"):  # every solver itself (box_first=False), and the box route
        np.testing.assert_allclose(dqs[b], dqs["daqp"], atol=1e-5)
    np.testing.assert_allclose(dqs["daqp_hierarchical"], dqs["daqp"], atol=1e-3)  # implicit damping 1e-8 of DAQP's HQP


def test_rows_follow_weight_changes_between_steps(robot):
    """The step writes unit-weight frame rows inline; a weight set later must reach the rows
    (the general path), and back: each step's rows equal the task's own ``rows``."""
    feet, hand = feet_and_hand(robot)
    posture = PostureTask(robot)
    ik = IK(robot, levels=[feet, [hand], [posture]], mode="strict")
    q = robot.q0.copy()
    hand.set_target(robot.frame_placement(q, "right_hand").translation + np.array([0.05, -0.02, 0.03]))
    for k, w in enumerate((1.0, 4.0, np.array([1.0, 2.0, 3.0]), 1.0)):
        hand.weight = w
        feet[0].weight = 1.0 if k % 2 == 0 else 9.0
        q, _ = ik.step(q, 0.01)
        st = ik.workspace.state
        st.update(q)
        ik._rows()
        for lv, tasks in zip(ik.workspace.rows, ik.levels):
            A = np.vstack([t.rows(st)[0] for t in tasks])
            b = np.concatenate([t.rows(st)[1] for t in tasks])
            np.testing.assert_allclose(lv.A, A, atol=1e-12)
            np.testing.assert_allclose(lv.b, b, atol=1e-12)


def test_a_configuration_edited_in_place_is_seen(robot):
    """The caller edits the returned q in place and steps from it: the step linearises at the
    edited configuration (the kinematics cache holds its own copy, not the caller's array)."""
    feet, hand = feet_and_hand(robot)
    ik = IK(robot, levels=[feet, [hand], [PostureTask(robot)]])
    q, _ = ik.step(robot.q0.copy(), 0.01)
    q[20] += 0.3
    _, info = ik.step(q, 0.01)
    true = np.linalg.norm(robot.frame_placement(q, "right_hand").translation - hand.p_target)
    assert true > 0.05
    assert info.task_errors[1][0] == pytest.approx(true, rel=1e-9)


def test_a_level_whose_size_changes_between_steps(robot):
    """The support polygon's row count follows its contacts (double -> single support and
    back): the rows are re-laid and the feet (equalities of the same level) stay held."""
    feet, hand = feet_and_hand(robot)
    poly = SupportPolygonTask(robot)
    ik = IK(robot, levels=[feet + [poly], [hand], [PostureTask(robot)]], mode="strict")
    q = robot.q0.copy()
    hand.set_target(robot.frame_placement(q, "right_hand").translation + np.array([0.05, -0.05, 0.0]))
    sizes = []
    # a hand "in contact" (a frame ahead of the feet) makes a hull with more edges
    for contacts in (["left_foot", "right_foot"], ["left_foot", "right_foot", "right_hand"], ["left_foot", "right_foot"]):
        poly.set_contacts(contacts)
        for _ in range(3):
            f0 = foot_positions(robot, q)
            q, info = ik.step(q, 0.01)
            assert info.ok and np.abs(foot_positions(robot, q) - f0).max() < 1e-6
        sizes.append(ik.workspace.rows[0].n_in)
        assert ik.workspace.rows[0].n_in == poly.dim
    assert sizes[0] != sizes[1] and sizes[0] == sizes[2]


def test_weighted_mode_tracks_and_respects_limits(robot):
    feet, hand = feet_and_hand(robot)
    ik = IK(robot, levels=[feet, [hand], [PostureTask(robot)]], mode="weighted")
    q = robot.q0.copy()
    target = robot.frame_placement(q, "right_hand").translation + np.array([0.1, -0.05, 0.05])
    hand.set_target(target)
    for _ in range(30):
        q, info = ik.step(q, 0.02)
    err_weighted = np.linalg.norm(robot.frame_placement(q, "right_hand").translation - target)
    assert err_weighted < 1e-2 and robot.within_limits(q)
    # soft priorities trade the hand against the posture (Fig. 16); strict ones do not
    ik = IK(robot, levels=[feet, [hand], [PostureTask(robot)]], mode="strict")
    q = robot.q0.copy()
    for _ in range(30):
        q, info = ik.step(q, 0.02)
    assert np.linalg.norm(robot.frame_placement(q, "right_hand").translation - target) < 0.1 * err_weighted


def test_infeasible_level_is_relaxed_not_nan(robot):
    class ComXBound(Task):
        """com_x <= c (sign=+1) or com_x >= c (sign=-1)."""

        equality = False

        def __init__(self, c, sign):
            super().__init__()
            self.c, self.sign = c, sign

        @property
        def dim(self):
            return 1

        def compute_error(self, state):
            return np.array([self.sign * (state.com()[0] - self.c)])

        def compute_jacobian(self, state):
            return self.sign * state.com_jacobian()[:1]

    c = robot.com(robot.q0)[0]
    feet, hand = feet_and_hand(robot)
    hand.set_target(robot.frame_placement(robot.q0, "right_hand").translation + 0.02)
    contradict = [ComXBound(c - 0.05, 1), ComXBound(c + 0.05, -1)]  # com_x <= c - 5 cm and >= c + 5 cm
    ik = IK(robot, levels=[feet, contradict, [hand]], mode="strict")
    q, info = ik.step(robot.q0, 0.01)
    assert np.all(np.isfinite(q)) and info.ok
    assert info.relaxed == (False, True, False)
    assert info.residuals[0] < 1e-8
    # relaxed in least squares: the two violations are balanced
    st = RobotState(robot)
    st.update(q)
    v = [t.compute_error(st)[0] for t in contradict]
    assert abs(v[0] - v[1]) < 2e-3


def test_bad_input(robot):
    with pytest.raises(UnknownNameError, match="right_hand"):
        FrameTask(robot, "rigth_hand")
    feet, hand = feet_and_hand(robot)
    with pytest.raises(InputError):
        hand.set_target([np.nan, 0.0, 1.0])
    with pytest.raises(UnknownNameError):
        IK(robot, levels=[feet], mode="fastest")
    with pytest.raises(UnknownNameError):
        IK(robot, levels=[feet], solver="gurobi")
    with pytest.raises(InputError, match="equality"):
        IK(robot, levels=[[SupportPolygonTask(robot)]], mode="nullspace")
    ik = IK(robot, levels=[feet, [hand]])
    with pytest.raises(InputError):
        ik.step(np.zeros(3), 0.01)
    with pytest.raises(InputError):
        ik.step(robot.q0, -1.0)
    bad = robot.q0.copy()
    bad[7 + 3] = robot.upper[7 + 3] + 0.3  # a leg joint past its upper limit
    with pytest.warns(JointLimitWarning, match="clamped"):
        q, info = ik.step(bad, 0.01)
    assert info.clamped and robot.within_limits(q)
    assert bad[10] == robot.upper[10] + 0.3  # caller's array untouched
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ik.step(q, 0.01)  # inside the limits: no warning


def test_q_damping_and_targets_are_named_errors():
    # issue 15 (catalogue): q="abc" a raw float() error, damping=None a raw TypeError, a
    # ragged target a numpy error, a target at 1e160 non-finite residuals
    robot = oc.robots.planar_arm(3)
    hand = FrameTask(robot, "tool", mask="position")
    for target in ([[1.0, 2.0], [3.0]], np.array([1e160, 0.0, 0.0]), [1e160, 0.0, 0.0], "abc", np.array([1 + 1j, 0.0, 0.0])):
        with pytest.raises(InputError, match="target"):
            hand.set_target(target)
    with pytest.raises(InputError, match="damping"):
        IK(robot, levels=[[hand]], damping=None)
    hand.set_target(np.array([0.8, 0.5, 0.0]))
    ik = IK(robot, levels=[[hand]])
    for q in ("abc", [[1.0, 2.0], [3.0]], {"a": 1}):
        with pytest.raises(InputError, match="q"):
            ik.step(q, 0.01)
