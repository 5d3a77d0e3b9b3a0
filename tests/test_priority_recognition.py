import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.ik import LevelRows, solve_nullspace
from occtrl.refine.priority_recognition import recognize_priorities

DAMP = 1e-8


def _chain_candidates(T=40, seed=0):
    """Kinematic-chain-like Jacobians on 8 joints: A on joints 0-3, B on 2-4, C on 4-6
    (3 rows each, so B conflicts with A and C with B), distractor D on all joints."""
    rng = np.random.default_rng(seed)
    cols = [range(0, 4), range(2, 5), range(4, 7), range(0, 8)]
    dims = [3, 3, 3, 2]
    A, b = [], []
    for c, m in zip(cols, dims):
        J = np.zeros((T, m, 8))
        base = rng.standard_normal((m, len(c)))
        drift = rng.standard_normal((m, len(c)))
        J[:, :, list(c)] = base + np.sin(np.linspace(0, 3, T))[:, None, None] * 0.3 * drift
        A.append(J)
        b.append(rng.standard_normal((T, m)))
    return A, b


def _demonstrate(A, b, order, damping=DAMP):
    T, _, n = A[0].shape
    dq = np.empty((T, n))
    for t in range(T):
        lv = [LevelRows(A[k][t], b[k][t], np.zeros((0, n)), np.zeros(0)) for k in order]
        dq[t], _ = solve_nullspace(lv, np.full(n, -np.inf), np.full(n, np.inf), damping, np.eye(n))
    return dq


@pytest.mark.parametrize("order", [[0, 1, 2], [2, 1, 0]])
def test_recovers_true_order_and_rejects_distractor(order):
    A, b = _chain_candidates()
    dq = _demonstrate(A, b, order)
    r = recognize_priorities(dq, A, b, damping=DAMP, names=list("ABCD"))
    assert r.order == order
    assert r.rejected == [3] and r.stopped == "residual"
    assert r.residual[-1] < 1e-12 and max(r.mismatch) < 1e-12
    # the conflicts make every level identifiable: the runner-up is far off
    assert min(r.runner_up) > 1e-3
    assert r.tied == [[], [], []] and r.consistent_with(order) and not r.consistent_with(order[::-1])
    # residual energy falls level after level
    assert np.all(np.diff(r.residual) < 0)


def test_tasks_that_never_conflict_show_a_tie():
    # B first takes joints 2-4: A (0-3) and C (4-6) are then left on disjoint joints and
    # never conflict, so their order cannot be told from motion; the report shows the tie
    A, b = _chain_candidates()
    dq = _demonstrate(A, b, [1, 0, 2])
    r = recognize_priorities(dq, A, b, damping=DAMP)
    assert r.order[0] == 1 and sorted(r.order[1:]) == [0, 2] and r.rejected == [3]
    assert r.runner_up[0] > 1e-3 and r.runner_up[1] < 1e-12
    assert r.tied == [[], [2 if r.order[1] == 0 else 0], []]
    assert r.consistent_with([1, 0, 2]) and r.consistent_with([1, 2, 0])
    assert not r.consistent_with([0, 1, 2]) and not r.consistent_with([1, 0])


def test_noisy_motion_still_recovered():
    A, b = _chain_candidates(T=60, seed=1)
    dq = _demonstrate(A, b, [0, 1, 2])
    rng = np.random.default_rng(3)
    noisy = dq + 0.02 * np.sqrt(np.mean(dq**2)) * rng.standard_normal(dq.shape)
    r = recognize_priorities(noisy, A, b, damping=DAMP, residual_tol=5e-3, mismatch_tol=0.05)
    assert r.order == [0, 1, 2] and 3 in r.rejected


def test_distractor_alone_explains_nothing():
    A, b = _chain_candidates()
    dq = _demonstrate(A, b, [0, 1, 2])
    r = recognize_priorities(dq, A[3:], b[3:], damping=DAMP)
    assert r.order == [] and r.stopped == "mismatch" and r.rejected == [0]


def test_known_top_level_is_cancelled_first():
    A, b = _chain_candidates()
    dq = _demonstrate(A, b, [1, 0, 2])
    r = recognize_priorities(dq, A, b, damping=DAMP, known=[1])
    assert r.order == [0, 2] and r.residual[-1] < 1e-12


def test_undamped_matches_closed_form_two_levels():
    # a demonstration from the textbook two-level formula with numpy's exact pinv (eq. 73):
    # dq = J1^+ b1 + (J2 N1)^+ (b2 - J2 J1^+ b1), N1 = I - J1^+ J1
    A, b = _chain_candidates(T=8)
    dq = np.empty((8, 8))
    for t in range(8):
        J1, J2 = A[1][t], A[0][t]
        p1 = np.linalg.pinv(J1)
        N1 = np.eye(8) - p1 @ J1
        dq[t] = p1 @ b[1][t] + np.linalg.pinv(J2 @ N1) @ (b[0][t] - J2 @ p1 @ b[1][t])
    r = recognize_priorities(dq, A, b, damping=0.0, mismatch_tol=1e-6)
    assert r.order == [1, 0] and r.stopped == "residual"
    assert max(r.mismatch) < 1e-20 and r.runner_up[0] > 1e-3


def test_bad_input_and_no_copy():
    A, b = _chain_candidates(T=5)
    dq = _demonstrate(A, b, [0, 1, 2])
    keep = dq.copy()
    recognize_priorities(dq, A, b, damping=DAMP)
    np.testing.assert_array_equal(dq, keep)
    with pytest.raises(InputError, match="candidate 1"):
        recognize_priorities(dq, [A[0], A[1][:, :, :3]], [b[0], b[1]])
    with pytest.raises(InputError, match="no motion"):
        recognize_priorities(np.zeros_like(dq), A, b)
    bad = dq.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError):
        recognize_priorities(bad, A, b)


def test_task_rows_along_matches_finite_differences():
    from occtrl.ik import FrameTask
    from occtrl.ik.robot_state import RobotState
    from occtrl.refine.priority_recognition import task_rows_along
    from occtrl.robots import planar_arm

    robot = planar_arm(3)
    task = FrameTask(robot, "tool", mask=(1, 1, 0, 0, 0, 0), gain=0.5, weight=4.0)
    qs = np.array([[0.1, 0.4, -0.3], [0.5, -0.2, 0.9]])
    targets = np.array([[0.8, 0.3, 0.0], [0.2, 0.9, 0.0]])
    A, b = task_rows_along(robot, [task], qs, [targets])
    assert A[0].shape == (2, 2, 3) and b[0].shape == (2, 2)
    st = RobotState(robot)
    for t in range(2):
        task.set_target(targets[t])
        st.update(qs[t])
        e0 = task.compute_error(st)
        np.testing.assert_allclose(b[0][t], -0.5 * 2.0 * e0, atol=1e-12)  # -gain S e, S = sqrt(4)
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = 1e-6
            st.update(qs[t] + dq)
            fd = (task.compute_error(st) - e0) / 1e-6
            np.testing.assert_allclose(A[0][t][:, j], 2.0 * fd, atol=1e-5)
    with pytest.raises(InputError, match="targets"):
        task_rows_along(robot, [task], qs, [targets[:1]])


def test_scores_and_residuals_match_an_independent_projection():
    # level 1 written with numpy's pseudo-inverse: the mismatch of candidate k is
    # sum_t || P_k dq_t - A_k^+ b_k ||^2 / sum_t ||dq_t||^2 with P_k = A_k^+ A_k, and once the
    # selected task is cancelled the residual is sum_t ||(I - P_sel) dq_t||^2 / sum ||dq||^2
    A, b = _chain_candidates()
    dq = _demonstrate(A, b, [0, 1, 2], damping=0.0)
    r = recognize_priorities(dq, A, b, damping=0.0)
    energy = np.sum(dq**2)
    for k in range(4):
        pinv = np.linalg.pinv(A[k])  # (T, nv, m)
        P = pinv @ A[k]
        d = np.einsum("tij,tj->ti", P, dq) - np.einsum("tij,tj->ti", pinv, b[k])
        assert r.scores[0, k] == pytest.approx(np.sum(d**2) / energy, rel=1e-8, abs=1e-14)
    assert r.order[0] == 0 and r.scores[0, 0] < 1e-20  # the top task is exactly explained
    P0 = np.linalg.pinv(A[0]) @ A[0]
    res1 = dq - np.einsum("tij,tj->ti", P0, dq)
    assert r.residual[1] == pytest.approx(np.sum(res1**2) / energy, rel=1e-10)
    # and the second level: candidates against the motion left in the top task's nullspace
    N = np.eye(8) - P0
    for k in (1, 2):
        M = A[k] @ N
        Mp = np.linalg.pinv(M)
        expl = np.einsum("tij,tj->ti", np.linalg.pinv(A[0]), b[0])  # dq_1: the top level's motion
        d = np.einsum("tij,tj->ti", Mp @ M, dq - expl) - np.einsum("tij,tjk,tk->ti", N, Mp, b[k] - np.einsum("tij,tj->ti", A[k], expl))
        assert r.scores[1, k] == pytest.approx(np.sum(d**2) / energy, rel=1e-6, abs=1e-14)
