"""Whole-body inverse dynamics on Talos, checked on the FINAL solution of each step against
independent references: the equations of motion recomputed by Pinocchio's own algorithms,
the contact wrench cones, the torque limits, three formulations (nullspace / reduced /
full) and the closed form against the QPs, strict priorities (a lower level never changes
a higher level's residual; an SLSQP certificate; a brute-force lexicographic solve)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from ik_support import lexicographic_gaps

import occtrl as oc
from occtrl.exceptions import InputError, UnknownNameError
from occtrl.ik import ComTask, FrameTask, PostureTask
from occtrl.inverse_dynamics import AccelerationTask, InverseDynamics, SoleContact
from occtrl.qp import HardConstraints, LevelRows, QPProblem, solve_qp

#: damping small enough that the damped levels are the lexicographic ones to the oracles' accuracy
EXACT = {"damping": 1e-10, "wrench_damping": 1e-10}
#: Talos's sole rectangles (occtrl.sim measures them from the collision meshes)
SOLE_CENTER, SOLE_HALF = np.array([-0.0054, 0.0, -0.0004]), np.array([0.1056, 0.0621])


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def soles(**kw):
    return [SoleContact(f, SOLE_CENTER, SOLE_HALF, name=f, **kw) for f in ("left_foot", "right_foot")]


def make(robot, formulation="reduced", com_offset=(0.0, 0.0, 0.0), com_stiffness=100.0, levels=3, **kw):
    com = AccelerationTask(ComTask(robot, target=robot.com(robot.q0) + np.asarray(com_offset)), stiffness=com_stiffness)
    torso = AccelerationTask(FrameTask(robot, "torso_2_link", mask="orientation"), stiffness=100.0)
    hand = AccelerationTask(FrameTask(robot, "right_hand", mask="position"), stiffness=100.0)
    hand.task.set_target(robot.frame_placement(robot.q0, "right_hand").translation + [0.1, -0.05, 0.1])
    posture = AccelerationTask(PostureTask(robot), stiffness=100.0)
    all_levels = [[com, torso], [hand], [posture]][:levels]
    return InverseDynamics(robot, kw.pop("contacts", soles()), all_levels, formulation=formulation, **kw)


def states(robot, n, seed=0, scale=1.0):
    """Random states about half_sitting: joints within 0.05 rad, velocities of 0.05 rad/s
    (times ``scale``): demanding, the CoM level is often relaxed by the cones."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.array(robot.q0)
        q[7:] += 0.05 * scale * rng.standard_normal(robot.nq - 7)
        q = robot.clamp(q)
        v = 0.05 * scale * rng.standard_normal(robot.nv)
        yield q, v


#: a CoM target 11 cm away at K_p = 200: ~20 m/s² asked, beyond the friction cones
RELAXED = {"com_offset": (0.1, 0.05, 0.0), "com_stiffness": 200.0}


def relaxed_case(robot):
    """The first random state (seeds in order) whose CoM level the cones relax and whose
    cascade solves every level (the QP engine's cascade degrades a lower level on ~5 % of
    such states: pins at a degenerate vertex)."""
    for seed in range(20):
        q, v = next(states(robot, 1, seed=seed))
        info = make(robot, **RELAXED, **EXACT).step(q, v)[1]
        if info.status == "solved" and info.route == "cascade" and info.relaxed[0]:
            return q, v
    raise AssertionError("no relaxed case found")


def equations_of_motion(robot, q, v, info, frames=("left_foot", "right_foot")):
    """Residuals of M v̇ + h - Sᵀτ - J_cᵀ f and J_c v̇ + J̇_c v, by crba / rnea / forwardKinematics."""
    model, data = robot.model, robot.model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, data, q, v, np.zeros(robot.nv))
    F = np.minimum(model.friction[6:], 0.5 * model.effortLimit[6:])
    h[6:] += model.damping[6:] * v[6:] + F * np.tanh(v[6:] / 0.1)  # the URDF's joint friction
    pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    on = [f for f, a in zip(frames, info.active) if a]
    Jc = np.vstack([pin.getFrameJacobian(model, data, robot.frame_id(f), pin.LOCAL) for f in on] or [np.zeros((0, robot.nv))])
    drift = np.concatenate([pin.getFrameAcceleration(model, data, robot.frame_id(f), pin.LOCAL).vector for f in on] or [np.zeros(0)])
    f = np.concatenate([info.local_wrenches[i] for i, a in enumerate(info.active) if a] or [np.zeros(0)])
    tau_full = np.r_[np.zeros(6), info.tau]
    return M @ info.dv + h - tau_full - Jc.T @ f, Jc @ info.dv + drift


def check_physics(robot, wbc, q, v, info):
    dyn, contact = equations_of_motion(robot, q, v, info)
    assert np.abs(dyn).max() < 1e-8 * (1 + np.abs(info.tau).max())
    assert info.dynamics_residual < 1e-8 * (1 + np.abs(info.tau).max())
    assert np.abs(contact).max() < 1e-8
    assert np.all(np.abs(info.tau) <= wbc.effort_limit * (1 + 1e-9))
    for c, w, a in zip(wbc.contacts, info.local_wrenches, info.active):
        if a:
            assert w[2] >= c.min_normal_force - 1e-6  # N (the QPs' tolerance is 1e-8)
            assert (c.cone @ w).max() < 1e-7 * (1 + abs(w[2]))
        else:
            assert np.all(w == 0)


def test_every_answer_satisfies_the_equations_of_motion_and_the_hard_rows(robot):
    wbc = make(robot, contacts=soles(min_normal_force=20.0))
    for q, v in states(robot, 5):
        tau, info = wbc.step(q, v)
        assert info.status in ("solved", "inaccurate")  # (inaccurate: a lower level degraded, every row here holds)
        check_physics(robot, wbc, q, v, info)
        # world wrenches are the local ones rotated
        for i, f in enumerate(("left_foot", "right_foot")):
            R = robot.frame_placement(q, f).rotation
            np.testing.assert_allclose(info.wrenches[i], np.r_[R @ info.local_wrenches[i, :3], R @ info.local_wrenches[i, 3:]], atol=1e-9)
        assert not tau.flags.writeable and not info.dv.flags.writeable


@pytest.mark.parametrize("case", ["free", "cop_limited", "one_foot"])
def test_formulations_and_routes_agree(robot, case):
    """nullspace (closed form and QPs), reduced and full: the same v̇, f, τ (damping 1e-10 on
    v̇: the routes differ by O(damping), the pinned ones holding the higher levels exactly,
    the cascade damping every level; the internal wrenches keep their default weight, which
    alone determines them)."""
    offset, kp = ((0.3, 0.0, 0.0), 2000.0) if case == "cop_limited" else ((0.0, 0.0, 0.0), 100.0)
    variants = [("nullspace", True), ("nullspace", False), ("reduced", False), ("full", False), ("reduced", True)]
    wbcs = [make(robot, f, com_offset=offset, com_stiffness=kp, fast_path=fp, damping=1e-10) for f, fp in variants]
    if case == "one_foot":
        for w in wbcs:
            w.set_contact("left_foot", False)
    for q, v in states(robot, 3, seed=1):
        infos = [w.step(q, v)[1] for w in wbcs]
        for w, info in zip(wbcs, infos):
            assert info.ok
            check_physics(robot, w, q, v, info)
        ref = infos[0]
        for (name, fp), info in zip(variants[1:], infos[1:]):
            msg = f"{name} fast_path={fp}"
            np.testing.assert_allclose(info.residuals[:-1], ref.residuals[:-1], rtol=1e-4, atol=1e-6, err_msg=msg)  # (v̇, f, τ): 1e-5
            # at a degenerate vertex (a relaxed level's optimum on many active rows) the last
            # level's freedom hangs on the higher levels' pins to their tolerance (1e-7 here)
            np.testing.assert_allclose(info.residuals[-1], ref.residuals[-1], rtol=1e-2, err_msg=msg)
            if abs(info.residuals[-1] - ref.residuals[-1]) > 1e-4 * ref.residuals[-1]:
                continue
            # the directions the levels leave free are fixed by the 1e-10 damping alone, below
            # the QPs' tolerance: the answers agree to 1e-3 there
            scale = 1 + np.abs(ref.tau).max()
            np.testing.assert_allclose(info.tau, ref.tau, atol=1e-3 * scale, err_msg=msg)
            np.testing.assert_allclose(info.dv, ref.dv, atol=1e-3 * (1 + np.abs(ref.dv).max()), err_msg=msg)
            np.testing.assert_allclose(info.local_wrenches, ref.local_wrenches, atol=1e-3 * scale, err_msg=msg)
        if case == "cop_limited":
            assert ref.relaxed[0] and ref.route != "closed_form"  # the CoM level cannot hold under the cones
        if case == "one_foot":
            assert np.all(ref.local_wrenches[0] == 0) and ref.local_wrenches[1, 2] > 0


def test_lower_levels_never_change_higher_residuals(robot):
    """CoM level relaxed by the cones: adding the hand, then the posture below it leaves
    every higher level's residual as it was (on the final answers)."""
    q, v = relaxed_case(robot)
    res = [make(robot, levels=k, **RELAXED, **EXACT).step(q, v)[1].residuals for k in (1, 2, 3)]
    assert res[0][0] > 1.0  # relaxed for real
    assert res[1][0] == pytest.approx(res[0][0], rel=1e-7)
    assert res[2][0] == pytest.approx(res[0][0], rel=1e-7)
    assert res[2][1] == pytest.approx(res[1][1], rel=1e-6, abs=1e-8)


def test_final_solution_is_lexicographic(robot):
    """SLSQP certificate (another algorithm) on the nullspace formulation's hierarchy (32
    variables, the cones, torque and joint limits as 98 rows), at the answer of the QPs on
    (v̇, f): no point keeps every higher level as good and does better at a lower one; CoM
    level relaxed by the cones."""
    wbc = make(robot, **RELAXED, **EXACT)
    q, v = relaxed_case(robot)
    info = wbc.step(q, v)[1]
    assert info.status == "solved" and info.route != "closed_form"
    form = next(iter(wbc.workspace.steps.values()))[1]  # the nullspace formulation of this step
    h = form.hard
    hard = HardConstraints(h.n, C=h.C.copy(), l=h.l.copy(), u=h.u.copy())
    levels = [LevelRows(lv.A.copy(), lv.b.copy(), lv.G.copy(), lv.h.copy()) for lv in form.levels]
    u = form.N.T @ (info.dv - form.vp)  # our answer in the formulation's variables (N orthonormal)
    Fu, Fy = form.Zf[:, : form.nu], form.Zf[:, form.nu :]
    z = np.r_[u, np.linalg.lstsq(Fy, info.local_wrenches.ravel() - form.f0 - Fu @ u, rcond=None)[0]]
    np.testing.assert_allclose(form.recover(z)[2], info.tau, atol=1e-6 * np.abs(info.tau).max())
    assert hard.violation(z) < 1e-7 and info.residuals[0] > 1.0
    gaps = lexicographic_gaps(levels, hard, z, starts=1)
    costs = np.array([0.5 * lv.residual(z) ** 2 for lv in levels])
    # bar: the certificate may exploit the rows' tolerance (1e-8, unit rows) times the
    # sensitivity of a lower cost to it, large at the last level (a degenerate vertex)
    assert np.all(gaps[:-1] < 1e-5 * (1 + costs[:-1])), (gaps, costs)
    assert gaps[-1] < 1e-4 * (1 + costs[-1]), (gaps, costs)


def test_brute_force_lexicographic_solve(robot):
    """Level by level with another QP solver (qpOASES) on (v̇, f, τ), every equation of motion
    explicit, each level pinned at the row values its optimum has (unique: the cost is
    strictly convex in them; within 1e-9, then 1e-7: pins exactly at a relaxed level's
    optimum are degenerate for an active-set solver): the same per-level residuals as ours."""
    wbc = make(robot, "full", **RELAXED, **EXACT)
    q, v = relaxed_case(robot)
    info = make(robot, **RELAXED, **EXACT).step(q, v)[1]
    wbc.step(q, v)
    form = next(iter(wbc.workspace.steps.values()))[2]
    h = form.hard
    C, l, u = h.C, h.l, h.u
    for k, lv in enumerate(form.levels):
        P = lv.A.T @ lv.A + 1e-12 * np.eye(h.n)
        res = solve_qp(QPProblem(P, -lv.A.T @ lv.b, h.A, h.b, C, l, u, h.lb, h.ub), "qpoases")
        assert res.status == "solved" and h.violation(res.x) < 1e-7
        best = lv.residual(res.x)
        assert info.residuals[k] == pytest.approx(best, rel=1e-6, abs=1e-6), k
        pin_at, slack = lv.A @ res.x, (1e-9, 1e-7)[min(k, 1)]
        C, l, u = np.vstack([C, lv.A]), np.r_[l, pin_at - slack], np.r_[u, pin_at + slack]
    assert info.residuals[0] > 1.0


def test_infeasible_hard_constraints_are_relaxed_and_reported(robot):
    """A knee 0.05 rad past its limit and moving on at 5 rad/s must brake at 100 rad/s² or
    more, which the torque limits (20 % of the URDF's) cannot do with the foot held: the
    joint limits are minimised above every level instead, the torques stay within their
    limits, nothing is NaN."""
    effort = 0.2 * np.array(robot.model.effortLimit[6:])
    wbc = make(robot, effort_limit=effort)
    j = robot.model.getJointId("leg_right_4_joint")
    q, v = np.array(robot.q0), np.zeros(robot.nv)
    q[robot.model.idx_qs[j]] = robot.model.upperPositionLimit[robot.model.idx_qs[j]] + 0.05
    v[robot.model.idx_vs[j]] = 5.0
    tau, info = wbc.step(q, v)
    assert info.status == "relaxed_hard" and info.hard_relaxed == ("joint_limits",)
    assert np.isfinite(tau).all() and np.all(np.abs(tau) <= effort + 1e-12)
    assert info.dynamics_residual < 1e-8 * (1 + np.abs(tau).max())
    assert np.isfinite(info.residuals).all()


def test_a_step_without_answer_returns_the_last_torques(robot):
    """Two contacts on the same foot: rank-deficient contact rows, no answer; the step says
    so and returns the previous torques (zero at the start), never NaN."""
    c = SoleContact("left_foot", SOLE_CENTER, SOLE_HALF)
    wbc = InverseDynamics(robot, [c, SoleContact("left_foot", SOLE_CENTER, SOLE_HALF, name="again")],
                          [[AccelerationTask(PostureTask(robot))]])  # fmt: skip
    tau, info = wbc.step(robot.q0, np.zeros(robot.nv))
    assert info.status == "failed" and not info.ok and np.all(tau == 0)


def test_contacts_switch(robot):
    wbc = make(robot)
    q, v = next(states(robot, 1, scale=0.1))
    wbc.set_contact("right_foot", False)
    info = wbc.step(q, v)[1]
    assert info.active == (True, False) and np.all(info.wrenches[1] == 0)
    check_physics(robot, wbc, q, v, info)
    wbc.set_contact("right_foot", True)
    info = wbc.step(q, v)[1]
    assert info.active == (True, True) and info.local_wrenches[1, 2] > 0
    with pytest.raises(UnknownNameError):
        wbc.set_contact("left_hand", False)


def test_bad_input(robot):
    with pytest.raises(InputError, match="free-flyer"):
        InverseDynamics(oc.robots.load("panda"), [], [[AccelerationTask(PostureTask(oc.robots.load("panda")))]])
    with pytest.raises(InputError, match="AccelerationTask"):
        InverseDynamics(robot, soles(), [[ComTask(robot)]])
    with pytest.raises(UnknownNameError):
        make(robot, formulation="dense")
    wbc = make(robot)
    with pytest.raises(InputError, match="shapes"):
        wbc.step(robot.q0, np.zeros(3))
    v = np.zeros(robot.nv)
    v[4] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        wbc.step(robot.q0, v)


def test_knows_robots_tasks_and_qp_only():
    """The package imports occtrl.robots, occtrl.ik and occtrl.qp, never the simulator, the
    models or the controllers (the sole geometry arrives as data)."""
    import ast
    from pathlib import Path

    import occtrl.inverse_dynamics as pkg

    for path in Path(pkg.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 2 and node.module:
                assert node.module.split(".")[0] in ("ik", "qp", "robots", "exceptions", "_validation"), (path.name, node.module)
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert not any(n.startswith(("occtrl.sim", "occtrl.models", "occtrl.control", "mujoco")) for n in names), path.name
