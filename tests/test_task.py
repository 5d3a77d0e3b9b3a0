"""Task weights: scalar, diagonal and full precision (minimal intervention); drift terms J'v."""

import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import ComTask, RobotState, weight_sqrt


def test_weight_sqrt_factors():
    rng = np.random.default_rng(8)
    L = rng.standard_normal((3, 3))
    for w in (2.0, np.array([1.0, 4.0, 0.0]), L @ L.T, np.diag([1.0, 0.0, 0.0])):
        S = weight_sqrt(w, 3, "t")
        W = np.diag(w) if np.ndim(w) == 1 else (w * np.eye(3) if np.ndim(w) == 0 else w)
        np.testing.assert_allclose(S.T @ S, W, atol=1e-12)
    for bad in (-1.0, np.ones((2, 2)), np.array([[1.0, 2.0, 0], [0, 1, 0], [0, 0, 1]]), -np.eye(3)):
        with pytest.raises(InputError):
            weight_sqrt(bad, 3, "t")


def test_full_precision_weights_rows():
    # a Reference's precision Q_t as task weight: rows S J with S^T S = Q (zero = free)
    robot = oc.robots.load("talos")
    Q = np.array([[4.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    task = ComTask(robot, target=robot.com(robot.q0) + 0.01, weight=Q, gain=0.5)
    st = RobotState(robot)
    st.update(robot.q0)
    A, b = task.rows(st)
    J, e = task.compute_jacobian(st), task.compute_error(st)
    np.testing.assert_allclose(A.T @ A, J.T @ Q @ J, atol=1e-12)
    np.testing.assert_allclose(A.T @ b, -0.5 * J.T @ Q @ e, atol=1e-14)
    with pytest.raises(InputError):
        ComTask(robot, gain=0.0)


@pytest.mark.parametrize("make", [
    lambda r: oc.ik.FrameTask(r, "right_hand"),
    lambda r: oc.ik.FrameTask(r, "left_foot", mask=(1, 0, 1, 0, 1, 1)),
    lambda r: oc.ik.FrameOrientationTask(r, "right_hand", target=np.eye(3)),
    lambda r: oc.ik.FramePositionTask(r, "left_hand", target=np.zeros(3)),
    lambda r: oc.ik.RelativeFrameTask(r, "left_hand", "right_hand"),
    lambda r: oc.ik.ComTask(r, target=np.zeros(3)),
    lambda r: oc.ik.SupportPolygonTask(r),
    lambda r: oc.ik.PostureTask(r),
    lambda r: oc.ik.ContactTask(r, "right_foot"),
], ids=["pose", "masked", "orientation", "position", "relative", "com", "polygon", "posture", "contact"])  # fmt: skip
def test_drift_matches_finite_differences(make):
    """J'(q, v) v, for acceleration-level use (whole-body dynamics), equals the central
    difference of J(q(t)) v along q(t) = q (+) t v, at random configurations and velocities
    of a free-flyer humanoid (targets away from the pose, so the orientation error's
    second-order term Hlog3 matters)."""
    from ik_support import fd_drift, random_configuration

    robot = oc.robots.load("talos")
    rng = np.random.default_rng(21)
    for _ in range(3):
        task = make(robot)
        q = random_configuration(robot, rng)
        v = rng.standard_normal(robot.nv)
        if isinstance(task, oc.ik.FrameTask) and task.R_target is None:
            st = RobotState(robot)
            st.update(pin.integrate(robot.model, q, 0.3 * rng.standard_normal(robot.nv)))
            task.prepare(st)  # a target pose away from the current one
        drift, fd = fd_drift(task, robot, q, v)
        np.testing.assert_allclose(drift, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))


def test_drift_of_a_held_pose_is_finite_and_exact():
    """At the target (a held foot: R_err = I) pinocchio's Hlog3 is NaN; the drift is not."""
    from ik_support import fd_drift, random_configuration

    robot = oc.robots.load("talos")
    rng = np.random.default_rng(22)
    for scale in (0.0, 1e-3):
        q = random_configuration(robot, rng)
        task = oc.ik.FrameTask(robot, "left_foot")
        st = RobotState(robot)
        st.update(pin.integrate(robot.model, q, scale * rng.standard_normal(robot.nv)))
        task.prepare(st)
        drift, fd = fd_drift(task, robot, q, rng.standard_normal(robot.nv))
        assert np.all(np.isfinite(drift))
        np.testing.assert_allclose(drift, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))


def test_drift_needs_a_velocity():
    robot = oc.robots.load("talos")
    st = RobotState(robot)
    st.update(robot.q0)
    with pytest.raises(InputError, match="velocity"):
        oc.ik.FrameTask(robot, "right_hand").compute_drift(st)


def test_gain_damping_and_weight_are_checked_at_construction():
    # issue 15 (catalogue): gain=None / "abc" a raw float() error, a NaN weight accepted
    # until the first IK step
    import numpy as np
    import pytest

    import occtrl as oc
    from occtrl.exceptions import InputError

    robot = oc.robots.planar_arm(3)
    for kw, match in ((dict(gain=None), "gain"), (dict(gain="abc"), "gain"), (dict(gain=1.5), "gain"), (dict(gain=np.nan), "gain"),
                      (dict(weight=np.nan), "weight"), (dict(weight=[1.0, np.inf, 1.0]), "weight"), (dict(weight="abc"), "weight"),
                      (dict(lm_damping=-1.0), "lm_damping")):
        with pytest.raises(InputError, match=match):
            oc.ik.FrameTask(robot, "tool", mask="position", **kw)
