"""FrameRows: the compiled rows of plain frame and CoM tasks against the tasks' own numpy rows,
finite differences of the errors, and Pinocchio's log3 / Jlog3 near pi."""

from __future__ import annotations

import shutil

import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.ik import ComTask, FrameTask, RobotState
from occtrl.ik import _frame_rows_kernel as _k
from occtrl.ik.frame_rows import COM, POSE, POSITION, FrameRows, _kernel_lib, error_numpy, miss_measure

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def scene(robot, rng):
    """Talos away from its reference pose, targets away from the frames (one rotation near pi)."""
    q = np.array(robot.q0)
    q[7:] += rng.uniform(-0.2, 0.2, robot.nq - 7)
    st = RobotState(robot)
    st.update(q)
    tasks = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot", gain=0.3), FrameTask(robot, "left_hand", mask="position"),
             FrameTask(robot, "right_hand", mask=(0, 1, 1, 0, 0, 0)), ComTask(robot, mask=(1, 1, 0), gain=0.5)]  # fmt: skip
    kinds = [POSE, POSE, POSITION, POSITION, COM]
    for t in tasks:
        t.prepare(st)
    M = st.placement(tasks[0].frame_id)
    tasks[0].set_target(pin.SE3(M.rotation @ pin.exp3(np.array([0.0, np.pi - 1e-4, 0.0])), M.translation + 0.1))
    tasks[1].set_target(pin.exp3(rng.standard_normal(3)))
    tasks[2].set_target(rng.standard_normal(3))
    tasks[4].set_target(rng.standard_normal(3))
    return st, tasks, kinds


def buffers(st, tasks, kinds, kernel: bool):
    m = [t.dim for t in tasks]
    off = np.r_[0, np.cumsum(m)]
    A, b, e, e0 = np.zeros((off[-1], st.nv)), np.zeros(off[-1]), np.zeros(off[-1]), np.full(off[-1], 1e-3)
    sl = [slice(off[i], off[i + 1]) for i in range(len(tasks))]
    fr = FrameRows(st, [(k, t, A[s], b[s], e[s], e0[s]) for k, t, s in zip(kinds, tasks, sl)], kernel=kernel)
    return fr, A, b, e, e0, sl


def test_the_kernel_is_built_and_used():
    assert _kernel_lib() is not None  # a C compiler is here: the self-test must pass


def test_rows_equal_the_tasks_rows_and_finite_differences(robot):
    """Kernel rows = each task's own rows (pose_error_jacobian, gains applied) = numpy rows,
    and A = -gain J with J the finite-difference Jacobian of the error."""
    st, tasks, kinds = scene(robot, np.random.default_rng(1))
    fr, A, b, _, _, sl = buffers(st, tasks, kinds, kernel=True)
    assert fr._lib is not None
    fr.write()
    ref, A2, b2, *_ = buffers(st, tasks, kinds, kernel=False)
    ref.write()
    np.testing.assert_allclose(A, A2, atol=1e-12)
    np.testing.assert_allclose(b, b2, atol=1e-12)
    q, eps = st.q.copy(), 1e-7
    for t, s in zip(tasks, sl):
        At, bt = t.rows(st)
        np.testing.assert_allclose(A[s], At, atol=1e-12)
        np.testing.assert_allclose(b[s], bt, atol=1e-12)
        e_at = lambda dq, t=t: (st.update(pin.integrate(robot.model, q, dq)), t.compute_error(st))[1]  # noqa: E731
        J = np.column_stack([(e_at(eps * d) - e_at(-eps * d)) / (2 * eps) for d in np.eye(robot.nv)])
        np.testing.assert_allclose(A[s], J, atol=2e-6)  # A = J (unit weight)
        st.update(q)


def test_errors_and_worst_miss(robot):
    """Errors at the state = compute_error; the worst miss of the aim (1 - gain) e0 = the
    numpy measure; a NaN error is reported as NaN (the IK then projects)."""
    st, tasks, kinds = scene(robot, np.random.default_rng(2))
    fr, _, _, e, e0, sl = buffers(st, tasks, kinds, kernel=True)
    fr.write()
    worst = fr.errors()
    for t, s in zip(tasks, sl):
        np.testing.assert_allclose(e[s], t.compute_error(st), atol=1e-12)
    expect = max(miss_measure(k, e[s] - (1 - t.gain) * e0[s]) for k, t, s in zip(kinds, tasks, sl))
    assert worst == pytest.approx(expect, rel=1e-12)
    e_ref = np.zeros_like(e)
    for k, t, s in zip(kinds, tasks, sl):
        error_numpy(k, t, st, e_ref[s])
    np.testing.assert_allclose(e, e_ref, atol=1e-12)
    e0[0] = np.nan
    assert np.isnan(fr.errors())


def test_a_new_target_array_is_copied_and_targets_are_read_only(robot):
    st, tasks, kinds = scene(robot, np.random.default_rng(3))
    fr, _, b, *_ = buffers(st, tasks, kinds, kernel=True)
    fr.write()
    with pytest.raises(ValueError):
        tasks[2].p_target[0] = 1.0  # read-only: set a new target instead
    p = st.placement(tasks[2].frame_id).translation
    tasks[2].set_target(p + np.array([0.1, 0.0, 0.0]))
    fr.write()
    np.testing.assert_allclose(b[12:15], [0.1, 0.0, 0.0], atol=1e-15)


def test_log3_jlog3_match_pinocchio_near_zero_and_pi():
    lib = _kernel_lib()
    w, J = np.zeros(3), np.zeros((3, 3))
    for R in _k.rotations(np.random.default_rng(4)):
        R = np.ascontiguousarray(R)
        lib.occtrl_log3_jlog3(R.ctypes.data, w.ctypes.data, J.ctypes.data)
        np.testing.assert_allclose(w, pin.log3(R), atol=1e-12)
        np.testing.assert_allclose(J, pin.Jlog3(R), atol=1e-10)
