"""The contact wrench cone of a rectangular sole (friction pyramid at every point of the sole)."""

from __future__ import annotations

import numpy as np

from .._validation import finite_array
from ..exceptions import InputError


def contact_wrench_cone(half_size: np.ndarray, friction: float, center: np.ndarray | None = None) -> np.ndarray:
    """Face form ``C w <= 0`` (16, 6) of the wrenches a flat rectangular sole can receive.

    Caron, Pham & Nakamura 2015, "Stability of surface contacts for humanoid robots:
    closed-form formulae of the contact wrench cone for rectangular support areas" (ICRA),
    Theorem 1: with the wrench ``[f; tau]`` taken at the rectangle's centre, in the sole
    frame (z the normal, x along the half length X, y along the half width Y),

    - friction pyramid: ``|f_x| <= mu f_z``, ``|f_y| <= mu f_z`` (and so ``f_z >= 0``);
    - centre of pressure inside the rectangle: ``|tau_x| <= Y f_z``, ``|tau_y| <= X f_z``;
    - yaw torque: ``tau_min <= tau_z <= tau_max`` with
      ``tau_min = -mu (X + Y) f_z + |Y f_x - mu tau_x| + |X f_y - mu tau_y|`` and
      ``tau_max = mu (X + Y) f_z - |Y f_x + mu tau_x| - |X f_y + mu tau_y|``
      (each absolute value gives two rows).

    These are exactly the wrenches of forces in the pyramid ``|f_x|, |f_y| <= mu f_z`` at
    the four corners (tested against that span). The pyramid circumscribes the circular
    cone of coefficient mu; MuJoCo's pyramidal cone (condim 3) is the diamond
    ``|f_x| + |f_y| <= mu f_z``, which contains this pyramid when given ``mu / 2``.

    Args:
        half_size: (2,) half length X and half width Y of the rectangle, metres (> 0).
        friction: Coulomb coefficient mu of the pyramid (> 0).
        center: (3,) the rectangle's centre in the frame the wrench is taken in (its origin
            and axes; default the origin): the rows then apply to ``[f; tau]`` about that
            frame's origin, ``tau_center = tau - center x f``.

    Returns:
        C (16, 6): rows 0-3 friction, 4-7 centre of pressure, 8-15 yaw.
    """
    hs = finite_array(half_size, "contact_wrench_cone half_size", ndim=1)
    if hs.shape != (2,) or not (hs > 0).all():
        raise InputError(f"contact_wrench_cone: half_size must be two positive lengths (m), got {half_size!r}")
    if not (np.isfinite(friction) and friction > 0):
        raise InputError(f"contact_wrench_cone: friction must be a positive coefficient, got {friction!r}")
    X, Y = hs
    mu = float(friction)
    C = np.zeros((16, 6))
    # columns: fx fy fz tx ty tz
    C[0, [0, 2]] = [1.0, -mu]
    C[1, [0, 2]] = [-1.0, -mu]
    C[2, [1, 2]] = [1.0, -mu]
    C[3, [1, 2]] = [-1.0, -mu]
    C[4, [3, 2]] = [1.0, -Y]
    C[5, [3, 2]] = [-1.0, -Y]
    C[6, [4, 2]] = [1.0, -X]
    C[7, [4, 2]] = [-1.0, -X]
    r = 8
    for s_tau in (-1.0, 1.0):  # -1: tau_min row (-tau_z ...), +1: tau_max row (+tau_z ...)
        for s1 in (-1.0, 1.0):
            for s2 in (-1.0, 1.0):
                # s1 (Y fx + s_tau mu tx) + s2 (X fy + s_tau mu ty) - mu (X + Y) fz + s_tau tz <= 0
                C[r] = [s1 * Y, s2 * X, -mu * (X + Y), s1 * s_tau * mu, s2 * s_tau * mu, s_tau]
                r += 1
    if center is None:
        return C
    c = finite_array(center, "contact_wrench_cone center", ndim=1)
    if c.shape != (3,):
        raise InputError(f"contact_wrench_cone: center must be a (3,) point (m), got shape {c.shape}")
    shift = np.eye(6)  # [f; tau_c] = shift @ [f; tau]: tau_c = tau - c x f = tau + [f]x c
    shift[3:, :3] = -np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
    return C @ shift
