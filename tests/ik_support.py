"""Helpers shared by the IK tests: random configurations and finite-difference Jacobians."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from occtrl.ik import RobotState


def random_configuration(robot, rng: np.random.Generator, shrink: float = 0.9) -> np.ndarray:
    """Random q: free-flyer pose near the origin, joints uniform inside (shrunk) limits."""
    q = np.array(robot.q0, dtype=float)
    start = 0
    if robot.floating_base:
        q[:3] = rng.uniform(-0.5, 0.5, 3)
        quat = rng.standard_normal(4)
        q[3:7] = quat / np.linalg.norm(quat)
        start = 7
    lo, hi = robot.lower[start:], robot.upper[start:]
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * shrink
    q[start:] = mid + half * rng.uniform(-1, 1, lo.shape)
    return q


def fd_jacobian(task, robot, q: np.ndarray, h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(analytic J, central finite differences of compute_error) at q, both (dim, nv)."""
    st = RobotState(robot)
    st.update(q)
    task.prepare(st)
    J = np.array(task.compute_jacobian(st))
    e0 = np.array(task.compute_error(st))
    Jfd = np.zeros((e0.shape[0], robot.nv))
    for i in range(robot.nv):
        d = np.zeros(robot.nv)
        d[i] = h
        st.update(pin.integrate(robot.model, q, d))
        ep = np.array(task.compute_error(st))
        st.update(pin.integrate(robot.model, q, -d))
        em = np.array(task.compute_error(st))
        Jfd[:, i] = (ep - em) / (2 * h)
    return J, Jfd


def lexicographic_reference(As, bs, n):
    """Exact lexicographic least squares without bounds (nested nullspace bases, SVD),
    minimum-norm at the end: the reference for equality-only hierarchies."""
    import scipy.linalg as sl

    x = np.zeros(n)
    Z = np.eye(n)
    for A, b in zip(As, bs):
        if Z.shape[1] == 0:
            break
        M = A @ Z
        z = np.linalg.lstsq(M, b - A @ x, rcond=1e-12)[0]
        x = x + Z @ z
        N = sl.null_space(M, rcond=1e-12)
        Z = Z @ N
    return x
