"""The rows of an IK's plain frame and centre-of-mass tasks, written in one pass."""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .. import _kernel
from . import _frame_rows_kernel as _k
from .robot_state import RobotState

#: slot kinds written here (see :func:`~occtrl.ik.ik_workspace.slot_kind`)
POSITION, POSE, COM = 1, 2, 3


def rows_numpy(kind: int, task, st: RobotState, A: np.ndarray, b: np.ndarray) -> None:
    """One plain task's rows ``A dq = b`` (gain applied) in numpy: the kernel's reference."""
    oMf = st.data.oMf
    if kind == COM:
        sel = task._sel
        A[...] = st.com_jacobian()[sel]
        np.subtract(task.target[sel], st.com()[sel], out=b)
    elif kind == POSITION:  # world-aligned Jacobian: its linear rows are R J_v
        rows = task._rows
        A[...] = pin.getFrameJacobian(st.model, st.data, task.frame_id, pin.LOCAL_WORLD_ALIGNED)[rows]
        b[...] = (task._p_target - oMf[task.frame_id].translation)[rows]
    else:  # pose_error_jacobian, written in place
        M = oMf[task.frame_id]
        J = st.local_jacobian(task.frame_id)
        np.matmul(M.rotation, J[:3], out=A[:3])
        R_err = task._target_se3().actInv(M).rotation  # R*' R
        np.matmul(pin.Jlog3(R_err), J[3:], out=A[3:])
        np.subtract(task._p_target, M.translation, out=b[:3])
        b[3:] = pin.log3(R_err)
        np.negative(b[3:], out=b[3:])
    if task.gain != 1.0:
        b *= task.gain


def error_numpy(kind: int, task, st: RobotState, e: np.ndarray) -> None:
    """One plain task's error e (its rows) in numpy: ``[p - p*, log3(R*' R)]`` or ``(p - p*)[rows]``."""
    if kind == COM:
        e[...] = (st.com() - task.target)[task._rows]
        return
    M = st.data.oMf[task.frame_id]
    if kind == POSE:
        np.subtract(M.translation, task._p_target, out=e[:3])
        e[3:] = pin.log3(task._target_se3().actInv(M).rotation)
    else:
        e[...] = (M.translation - task._p_target)[task._rows]


def miss_measure(kind: int, miss: np.ndarray) -> float:
    """How far a top-level task misses its aim: ``|position| + 0.1 m |orientation|`` for a
    pose (a point 10 cm from the frame), ``|miss|`` otherwise (task units)."""
    if kind == POSE:
        return math.sqrt(float(miss[:3] @ miss[:3])) + 0.1 * math.sqrt(float(miss[3:] @ miss[3:]))
    return math.sqrt(float(miss @ miss))


class FrameRows:
    """Writes the rows of every plain frame and centre-of-mass task of an IK in one pass.

    Plain: a :class:`~occtrl.ik.FrameTask` of unit weight on its full position or full pose,
    a :class:`~occtrl.ik.ComTask` of unit weight. With the compiled kernel
    (:mod:`occtrl.ik._frame_rows_kernel`) one call writes all their rows from Pinocchio's
    buffers; a step only copies the targets that changed (targets are read-only arrays: a
    new target is a new array) and the gains. Else the same rows by numpy, task by task.

    Args:
        state: the IK's kinematics (the kernel reads its ``data`` in place).
        slots: ``(kind, task, A, b, e, e0)`` per task: kind 1 (position), 2 (pose), 3 (CoM);
            A, b the views (rows, nv), (rows,) of the level's stacked rows it writes; e a
            (rows,) view where :meth:`errors` writes its error (level 0), e0 the view of the
            error at the step's start, or both None. The views must stay valid while this
            object is used (the IK rebuilds it with its rows).
        kernel: use the compiled kernel when it is available.
    """

    def __init__(self, state: RobotState, slots: Sequence[tuple], kernel: bool = True) -> None:
        self.state = state
        self.slots = list(slots)
        self._lib = _kernel_lib() if kernel and self.slots else None
        if self._lib is not None:
            self._bind()

    def _bind(self) -> None:
        """The kernel's argument block: addresses of Pinocchio's buffers and of the views."""
        st, n = self.state, len(self.slots)
        data, model = st.data, st.model
        st.com_jacobian()  # data.Jcom and data.com exist (their addresses are fixed)
        self._keep: list = [data.J]  # the arrays whose addresses the block holds
        self._pt, self._Rt = np.zeros((n, 3)), np.tile(np.eye(3), (n, 1, 1))
        self._cslots = (_k.FrameSlot * n)()
        self._items = [(i, kind, task, [None, None]) for i, (kind, task, *_) in enumerate(self.slots)]  # last copied targets
        self._gains = [task.gain for _, task, *_ in self.slots]
        for i, (kind, task, A, b, e, e0) in enumerate(self.slots):
            s = self._cslots[i]
            s.kind, s.nrows, s.gain = kind, b.shape[0], task.gain
            if kind == COM:
                p, R = data.com[0], data.Jcom
            else:
                M = data.oMf[task.frame_id]
                p, R = M.translation, M.rotation
                joint = model.joints[model.frames[task.frame_id].parentJoint]
                col, cols = joint.idx_v + joint.nv - 1, []
                while col >= 0:  # the columns of data.J that move the frame (getFrameJacobian's)
                    cols.append(col)
                    col = data.parents_fromRow[col]
                c = np.array(sorted(cols), dtype=np.intc)
                s.ncols, s.cols = c.size, c.ctypes.data
                self._keep.append(c)
            if kind != POSE:
                for r, i_row in enumerate(task._rows):
                    s.rows[r] = int(i_row)
            s.p, s.R = p.ctypes.data, R.ctypes.data
            s.pt, s.Rt = self._pt[i].ctypes.data, self._Rt[i].ctypes.data
            s.A, s.b = A.ctypes.data, b.ctypes.data
            if e is not None:
                s.e, s.e0 = e.ctypes.data, e0.ctypes.data
            self._keep += [p, R, A, b, e, e0]
        self._com = any(kind == COM for kind, *_ in self.slots)
        self._com_error = any(kind == COM and e is not None for kind, _, _, _, e, _ in self.slots)
        self._args = _k.FrameArgs(nv=model.nv, n=n, J=data.J.ctypes.data, slot=ctypes.addressof(self._cslots))
        self._address = ctypes.addressof(self._args)

    def _sync(self) -> None:
        """Copy the targets that are new arrays since the last step, and the gains."""
        pt, Rt, cs, gains = self._pt, self._Rt, self._cslots, self._gains
        for i, kind, task, last in self._items:
            p = task._target if kind == COM else task._p_target
            if p is not last[0]:
                pt[i] = last[0] = p
            if kind == POSE:
                R = task._R_target
                if R is not last[1]:
                    Rt[i] = last[1] = R
            g = task.gain
            if g != gains[i]:
                gains[i] = cs[i].gain = g

    def write(self) -> None:
        """Every slot's rows at the state's configuration (tasks prepared: targets set)."""
        if self._lib is None:
            st = self.state
            for kind, task, A, b, _, _ in self.slots:
                rows_numpy(kind, task, st, A, b)
            return
        self._sync()
        if self._com:
            self.state._ensure_com()
        self._lib.occtrl_frame_rows(self._address)

    def errors(self) -> float:
        """The errors of the slots with an error view at the state's configuration (for the
        targets and gains of the last :meth:`write`), and their largest :func:`miss_measure`
        of the step's aim ``(1 - gain) e0`` (NaN when an error is)."""
        if self._lib is not None:
            if self._com_error:
                self.state._ensure_com()
            return self._lib.occtrl_frame_errors(self._address)
        st, worst = self.state, 0.0
        for kind, task, _, _, e, e0 in self.slots:
            if e is not None:
                error_numpy(kind, task, st, e)
                w = miss_measure(kind, e - (1.0 - task.gain) * e0)
                if w > worst or w != w:
                    worst = w
        return worst


def _self_test_rows(lib: ctypes.CDLL, rng: np.random.Generator) -> bool:
    """The kernel's rows and errors against :func:`rows_numpy` / :func:`error_numpy` on
    Pinocchio's random humanoid: pose, position (all and some rows) and CoM slots, gains,
    targets near and far (the kernel's self-test)."""
    from ..robots.robot import Robot
    from .tasks import ComTask, FrameTask

    model = pin.buildSampleModelHumanoidRandom(int(rng.integers(1 << 30)))
    q0 = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    robot = Robot("sample", model, q0, {})
    st = RobotState(robot)
    names = [f.name for f in model.frames if f.parentJoint > 1][::7][:4]
    tasks = [FrameTask(robot, names[0]), FrameTask(robot, names[1], gain=0.5), FrameTask(robot, names[2], mask="position"),
             FrameTask(robot, names[3], mask=(1, 0, 1, 0, 0, 0)), ComTask(robot, mask=(1, 1, 0), gain=0.7)]  # fmt: skip
    kinds = [POSE, POSE, POSITION, POSITION, COM]
    m = [t.dim for t in tasks]
    off = np.r_[0, np.cumsum(m)]
    for trial in range(3):
        st.update(pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)))
        for t in tasks:
            t.prepare(st)
        if trial:  # targets away from the current pose; one near pi in rotation
            tasks[0].set_target(pin.SE3(st.data.oMf[tasks[0].frame_id].rotation @ pin.exp3(np.array([0.0, 0.0, np.pi - 1e-6])), rng.standard_normal(3)))
            tasks[1].set_target(pin.exp3(rng.standard_normal(3)))
            tasks[2].set_target(rng.standard_normal(3))
        A, b, e, e0 = np.zeros((off[-1], model.nv)), np.zeros(off[-1]), np.zeros(off[-1]), rng.standard_normal(off[-1]) * 1e-3
        slots = [(k, t, A[off[i] : off[i + 1]], b[off[i] : off[i + 1]], e[off[i] : off[i + 1]], e0[off[i] : off[i + 1]])
                 for i, (k, t) in enumerate(zip(kinds, tasks))]  # fmt: skip
        fr = FrameRows(st, slots, kernel=False)
        fr._lib = lib
        fr._bind()
        fr.write()
        worst = fr.errors()
        A2, b2, e2 = np.zeros_like(A), np.zeros_like(b), np.zeros_like(e)
        for i, (k, t) in enumerate(zip(kinds, tasks)):
            rows_numpy(k, t, st, A2[off[i] : off[i + 1]], b2[off[i] : off[i + 1]])
            error_numpy(k, t, st, e2[off[i] : off[i + 1]])
        worst2 = max(miss_measure(k, e2[off[i] : off[i + 1]] - (1.0 - t.gain) * e0[off[i] : off[i + 1]]) for i, (k, t) in enumerate(zip(kinds, tasks)))
        close = [np.allclose(x, y, rtol=1e-11, atol=1e-11) for x, y in ((A, A2), (b, b2), (e, e2), (worst, worst2))]
        if not all(close):
            return False
    return True


def _self_test(lib: ctypes.CDLL) -> bool:
    """log3/Jlog3 against Pinocchio's on delicate rotations, then every slot kind against the
    numpy rows of :mod:`occtrl.ik.frame_rows` on a random humanoid (a wrong or stale build fails)."""
    import pinocchio as pin

    rng = np.random.default_rng(11)
    w, J = np.zeros(3), np.zeros((3, 3))
    for R in _k.rotations(rng):
        R = np.ascontiguousarray(R)
        lib.occtrl_log3_jlog3(R.ctypes.data, w.ctypes.data, J.ctypes.data)
        if not (np.allclose(w, pin.log3(R), rtol=1e-12, atol=1e-12) and np.allclose(J, pin.Jlog3(R), rtol=1e-10, atol=1e-10)):
            return False
    return _self_test_rows(lib, rng)


def _kernel_lib() -> ctypes.CDLL | None:
    """The compiled kernel, or None (numpy then runs; see :mod:`occtrl._kernel`)."""
    return _kernel.load("frame_rows", _k.C_SOURCE, _k.declare, _self_test)
