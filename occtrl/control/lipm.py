"""The linear inverted pendulum model (LIPM) of a humanoid's centre of mass.

With the centre of mass (CoM) ``c`` at constant height ``z_c`` above flat ground and no
change of angular momentum about it, the ground reaction acting at the centre of pressure
(CoP) ``p`` gives, per horizontal axis (Kajita et al., IROS 2001; ICRA 2003)::

    c'' = omega^2 (c - p),        omega = sqrt(g / z_c)                       (LIPM)

The capture point ``xi = c + c' / omega`` (Pratt et al., Humanoids 2006; Englsberger et
al., IROS 2011) obeys the first-order unstable ``xi' = omega (xi - p)``: the CoM comes to
rest iff ``xi`` can be reached by the CoP, so with the CoP confined to the support polygon
a state is capturable without a step iff its capture point is inside the polygon.

State ``x = [c_x, c_y, c'_x, c'_y]`` (m, m/s), input ``p = [p_x, p_y]`` (m), both axes
decoupled. With ``p`` held constant over a step ``dt`` the discretization is exact.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_real
from ..exceptions import InputError
from .system import LinearSystem

#: Standard gravity, m/s^2.
GRAVITY = 9.81


class LIPM:
    """Linear inverted pendulum ``c'' = omega^2 (c - p)`` on both horizontal axes.

    Args:
        height: CoM height above the ground ``z_c`` (m, > 0).
        gravity: m/s^2 (> 0).

    Attributes:
        omega: natural frequency ``sqrt(g / z_c)`` (1/s).
    """

    n = 4  # state [c (2), c' (2)]
    m = 2  # input p (2)

    def __init__(self, height: float, gravity: float = GRAVITY) -> None:
        # below a millimetre the pendulum's rate sqrt(g / h) overflows its exponentials
        self.height = check_real(height, "LIPM height (CoM height)", minimum=1e-3, unit="m")
        self.gravity = check_real(gravity, "LIPM gravity", strict=True, unit="m/s^2")
        self.omega = math.sqrt(self.gravity / self.height)

    def matrices(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold discretization ``x_{k+1} = A x_k + B p_k`` over ``dt`` s.

        Per axis ``A = [[ch, sh / w], [w sh, ch]]``, ``B = [[1 - ch], [-w sh]]`` with
        ``ch = cosh(w dt)``, ``sh = sinh(w dt)``: the LIPM's flow with ``p`` constant.

        Returns:
            A (4, 4), B (4, 2).
        """
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"LIPM dt: expected a step > 0 s, got {dt!r}")
        w = self.omega
        ch, sh = math.cosh(w * dt), math.sinh(w * dt)
        I2 = np.eye(2)
        A = np.block([[ch * I2, sh / w * I2], [w * sh * I2, ch * I2]])
        B = np.vstack([(1.0 - ch) * I2, -w * sh * I2])
        return A, B

    def system(self, dt: float) -> LinearSystem:
        """The discretization as a :class:`~occtrl.control.system.LinearSystem`."""
        return LinearSystem(*self.matrices(dt), dt=dt)

    def capture_point(self, x: np.ndarray) -> np.ndarray:
        """``xi = c + c' / omega`` (..., 2) of states ``x`` (..., 4), metres."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1] != 4:
            raise InputError(f"LIPM state: expected (..., 4) = [c_x, c_y, c'_x, c'_y], got {x.shape}")
        return x[..., :2] + x[..., 2:] / self.omega

    def acceleration(self, c: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``c'' = omega^2 (c - p)`` (..., 2), m/s^2."""
        return self.omega**2 * (np.asarray(c, dtype=float) - np.asarray(p, dtype=float))

    def flow(self, x: np.ndarray, p: np.ndarray, tau: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity and acceleration ``tau`` seconds after state ``x`` (4,)
        with the CoP held at ``p`` (2,): ``c(tau) = p + (c0 - p) cosh(w tau) + c0' sinh(w tau) / w``.

        Args:
            x: state (4,). p: CoP (2,), m. tau: time(s) >= 0 (scalar or (K,)), s.

        Returns:
            c, c', c'' each (2,) for a scalar ``tau``, else (K, 2).
        """
        x = np.asarray(x, dtype=float)
        p = np.asarray(p, dtype=float)
        t = np.asarray(tau, dtype=float)
        w = self.omega
        ch, sh = np.cosh(w * t)[..., None], np.sinh(w * t)[..., None]
        d, v = x[:2] - p, x[2:]
        c = p + d * ch + v * sh / w
        cd = d * w * sh + v * ch
        return c, cd, w * w * (c - p)

    def __repr__(self) -> str:
        return f"LIPM(height={self.height:.4f} m, omega={self.omega:.4f} 1/s)"
