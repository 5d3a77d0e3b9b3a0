"""What a task-space policy hands to the whole-body layer: a reference and its impedance."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .._validation import finite_array
from ..exceptions import InputError


def _vector(value: Any, d: int | None, name: str) -> np.ndarray:
    v = finite_array(value, f"TaskReference {name}").reshape(-1)
    if d is not None and v.shape != (d,):
        raise InputError(f"TaskReference {name}: expected shape ({d},), got {np.shape(value)}")
    v.setflags(write=False)
    return v


def _matrix(value: Any, d: int, name: str) -> np.ndarray | None:
    if value is None:
        return None
    g = finite_array(value, f"TaskReference {name}")
    if g.ndim == 0:
        g = float(g) * np.eye(d)
    elif g.shape == (d,):
        g = np.diag(g)
    if g.shape != (d, d):
        raise InputError(f"TaskReference {name}: expected a scalar, ({d},) or ({d}, {d}), got shape {g.shape}")
    g.setflags(write=False)
    return g


@dataclass(frozen=True, eq=False)
class TaskReference:
    """A task-space reference over ``[t0, t1)`` with the impedance that tracks it.

    Over its interval the reference is the exact zero-order-hold trajectory of a double
    integrator (eq. 46 with ``A``, ``B`` of :class:`~occtrl.control.Integrator`), so a
    policy sampled at its own period and read at the plant's rate hands the whole-body
    layer what it planned::

        x_ref(t) = p + (t - t0) v + (t - t0)^2 / 2 a,   ẋ_ref(t) = v + (t - t0) a,   ẍ_ref = a

    and the whole-body task asks ``ẍ = ẍ_ref + K_d (ẋ_ref - ẋ) + K_p (x_ref - x)``.

    Args:
        t0: start of validity, seconds (the sample time of the policy).
        t1: end of validity, seconds (> t0; ``inf`` for a reference that holds).
        position: ``p`` (d,), task units (metres for frame positions).
        velocity: ``v`` (d,), per second (default zero).
        acceleration: ``a`` (d,), per second² (default zero): the feed-forward.
        stiffness: ``K_p`` (d, d) in 1/s² (scalar or (d,) diagonal accepted), or None to
            keep the task's own gains.
        damping: ``K_d`` (d, d) in 1/s, same forms, or None (the task's own, or critical
            damping of ``stiffness`` when the task applies it).

    Raises:
        InputError: wrong shapes, non-finite values, ``t1 <= t0``.
    """

    t0: float
    t1: float
    position: np.ndarray
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    stiffness: np.ndarray | None = None
    damping: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.t0) and self.t1 > self.t0):
            raise InputError(f"TaskReference: expected finite t0 < t1, got t0 = {self.t0!r}, t1 = {self.t1!r}")
        p = _vector(self.position, None, "position")
        d = p.size
        zero = np.zeros(d)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "velocity", _vector(zero if self.velocity is None else self.velocity, d, "velocity"))
        object.__setattr__(self, "acceleration", _vector(zero if self.acceleration is None else self.acceleration, d, "acceleration"))
        object.__setattr__(self, "stiffness", _matrix(self.stiffness, d, "stiffness"))
        object.__setattr__(self, "damping", _matrix(self.damping, d, "damping"))

    @property
    def dim(self) -> int:
        """Task dimension d."""
        return int(self.position.size)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_ref, ẋ_ref, ẍ_ref)`` (d,) each at time ``t`` (seconds, in ``[t0, t1]``)."""
        s = t - self.t0
        v = self.velocity + s * self.acceleration
        p = self.position + s * self.velocity + (0.5 * s * s) * self.acceleration
        return p, v, self.acceleration

    def command(self, t: float, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """The task acceleration asked for at ``t`` from the measured ``x``, ``ẋ`` (d,):
        ``ẍ_ref + K_d (ẋ_ref - ẋ) + K_p (x_ref - x)``.

        Raises:
            InputError: a reference without gains.
        """
        if self.stiffness is None:
            raise InputError("TaskReference.command: this reference carries no gains (stiffness is None)")
        p, v, a = self.at(t)
        kd = self.damping if self.damping is not None else np.zeros_like(self.stiffness)
        return a + kd @ (v - np.asarray(xdot, float)) + self.stiffness @ (p - np.asarray(x, float))

    def shifted(self, offset: float, t1: float | None = None) -> TaskReference:
        """The same reference ``offset`` seconds later (a policy run from a later start),
        its validity optionally cut at ``t1`` (absolute, seconds)."""
        end = self.t1 + offset if t1 is None else min(self.t1 + offset, t1)
        return replace(self, t0=self.t0 + offset, t1=end)
