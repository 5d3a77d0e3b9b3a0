"""The IK's strict mode, checked on the FINAL step against every higher level (issue 16):
Talos steps certified by SLSQP on the linearised levels, and a cascade whose pins are
dropped (a planted bug) caught by the same oracle."""

import numpy as np
import pytest
from ik_support import lexicographic_gaps

import occtrl as oc
from occtrl.ik import IK, ComTask, FrameTask, PostureTask, SupportPolygonTask, solve_strict
from occtrl.qp import HardConstraints, HierarchyWorkspace


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def talos_step(robot, offset, seed):
    """One strict IK step of the main job's hierarchy (feet + support polygon > hand + CoM >
    posture) towards a hand target ``offset`` away, from a perturbed stance; returns the IK
    (its workspace holds the linearised rows and bounds of the step) and the step's info."""
    rng = np.random.default_rng(seed)
    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]
    hand = FrameTask(robot, "right_hand", mask="position")
    levels = [feet + [SupportPolygonTask(robot)], [hand, ComTask(robot, mask=(1, 1, 0))], [PostureTask(robot)]]
    ik = IK(robot, levels=levels, mode="strict", damping=1e-12, correct_top_level=False)
    q = robot.q0.copy()
    q[7:] += 0.05 * rng.uniform(-1, 1, robot.nv - 6)
    q = robot.clamp(q)
    hand.set_target(robot.frame_placement(q, "right_hand").translation + np.asarray(offset))
    _, info = ik.step(q, 0.01)
    return ik, info


@pytest.mark.parametrize("offset,seed", [((0.02, -0.01, 0.01), 0), ((0.6, -0.4, 0.3), 1), ((0.05, 0.05, -0.05), 2)])
def test_talos_step_is_lexicographic_on_the_final_solution(robot, offset, seed):
    """Reachable and unreachable hand targets (the second level infeasible in one step, the
    velocity limits active): no dq keeps the feet and polygon as well and does better for
    the hand + CoM, and none keeps both and does better for the posture."""
    ik, info = talos_step(robot, offset, seed)
    ws = ik.workspace
    hard = HardConstraints.bounds(ws.hard.lb.copy(), ws.hard.ub.copy())
    gaps = lexicographic_gaps(ws.rows, hard, np.array(info.dq), starts=1)
    # bar in each level's cost (1/2 squared error, m^2 and rad^2): SLSQP exploits the higher
    # levels' cost slack (1e-12 relative) by up to 1e-7 here; a dropped pin costs 1e-3 to 1e-1
    assert np.all(gaps < 1e-6), gaps
    assert info.residuals[0] < 1e-9  # the feet are held (feasible top level)


def test_dropped_pins_are_caught(robot):
    """A cascade that forgets the higher levels' pins (level k solved with the bounds only)
    breaks level 0: the final-solution oracle flags it, level by level residuals would not."""
    ik, info = talos_step(robot, (0.3, -0.2, 0.2), 3)
    ws = ik.workspace
    hard = HardConstraints.bounds(ws.hard.lb.copy(), ws.hard.ub.copy())
    # the planted bug: every level solved alone; its last answer kept
    broken = solve_strict(ws.rows[-1:], hard, HierarchyWorkspace("daqp"), 1e-12, np.eye(robot.nv)).x
    gaps = lexicographic_gaps(ws.rows, hard, np.array(broken), starts=1)
    assert max(gaps[0], gaps[1]) > 1e-4
    assert np.all(lexicographic_gaps(ws.rows, hard, np.array(info.dq), starts=1) < 1e-6)
