"""Training data of an autonomous DS: positions and velocities of demos that share a target.

Every method of :mod:`occtrl.ds` is fitted on pairs ``(x_n, xdot_n)`` stacked over the
demonstrations, all ending at one attractor ``x*``. This module is the one place where that
assumption is checked (demos ending apart, a target outside the data, non-finite values).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import SPREAD_RANGE, as_array, check_count, check_finite
from ..data import Demo, Demos
from ..exceptions import DegenerateDataWarning, InputError
from ._norms import norms


@dataclass(frozen=True)
class TrainingData:
    """Stacked training pairs.

    Attributes:
        x: positions, shape (N, D).
        xdot: velocities, shape (N, D) (per second).
        target: the attractor ``x*``, shape (D,).
        trajectories: per-demo positions (subsampled), list of (T_m, D).
        velocities: per-demo velocities (subsampled), list of (T_m, D).
        dt: mean time step of the (not subsampled) demos in s.
    """

    x: np.ndarray
    xdot: np.ndarray
    target: np.ndarray
    trajectories: list[np.ndarray]
    velocities: list[np.ndarray]
    dt: float

    @property
    def D(self) -> int:
        return int(self.x.shape[1])

    @property
    def scale(self) -> float:
        """Diagonal of the bounding box of the positions (with the target), in state units."""
        pts = np.vstack([self.x, self.target[None]])
        return float(norms(pts.max(0) - pts.min(0)))

    def normalized(self) -> tuple[TrainingData, float]:
        """The same data in units of ``s``, the RMS distance of the positions to the target:
        positions ``(x - x*) / s`` (target at 0), velocities ``xdot / s`` (in 1/s). A DS
        ``zdot = g(z)`` fitted on them is ``xdot = s g((x - x*) / s)`` in data units, so every
        computation stays near 1 whatever the data's scale (1e-12 or 1e160 alike).

        Returns:
            ``(normalized data, s)``.
        """
        tgt = self.target
        # the RMS distance, computed on values divided by their largest magnitude (no overflow)
        d = self.x - tgt
        m = float(np.abs(d).max())
        s = m * float(np.sqrt(np.mean((d / m) ** 2)))
        return TrainingData((self.x - tgt) / s, self.xdot / s, np.zeros_like(tgt), [(x - tgt) / s for x in self.trajectories],
                            [v / s for v in self.velocities], self.dt), s


def _check_motion(x: np.ndarray, target: np.ndarray) -> None:
    spread = float(np.abs(x - target).max())
    if not spread > 0:
        raise InputError(
            f"training_data: the demonstrations do not move: every position equals the target {target.tolist()} "
            "(a dynamical system needs motion towards the target to learn from)"
        )
    # the models normalize by the data's extent (scale-equivariant up to 1e160); below
    # SPREAD_RANGE's low end, 1 / extent overflows
    if spread < SPREAD_RANGE[0]:
        raise InputError(f"training_data: the demonstrations span {spread:.3g} (state units), below {SPREAD_RANGE[0]:g}: rescale the data")


def _demo_list(demos: Demos | Sequence[Demo]) -> list[Demo]:
    if isinstance(demos, Demo):
        demos = [demos]
    if isinstance(demos, (str, bytes)) or not hasattr(demos, "__iter__"):
        raise InputError(f"training_data: expected demonstrations (Demos or a list of Demo), got {type(demos).__name__}")
    demos = list(demos)
    if not demos:
        raise InputError("training_data: no demonstration given")
    return demos


def training_data(
    demos: Demos | Sequence[Demo],
    target: np.ndarray | None = None,
    subsample: int = 1,
    shift: bool = False,
    end_tol: float = 0.01,
) -> TrainingData:
    """Stack positions and velocities of demos that end at a common target.

    Args:
        demos: demonstrations (given velocities are used when present, finite differences
            otherwise).
        target: the attractor, shape (D,); default: mean of the demos' end points.
        subsample: keep every ``subsample``-th sample (the last one always kept).
        shift: translate each demo so that it ends exactly at the target, instead of raising
            when the ends are apart (a :class:`DegenerateDataWarning` says by how much).
        end_tol: tolerance on the distance of an end point to the target, as a fraction of
            the bounding-box diagonal of the data.

    Raises:
        InputError: no demos, non-finite values (naming demo and sample), a demo that does
            not end at the target (naming the demo and the distance, offering ``shift=True``),
            or a target outside the bounding box of the data.
    """
    demos = _demo_list(demos)
    subsample = check_count(subsample, "training_data: subsample")
    xs, vs, dts = [], [], []
    for i, d in enumerate(demos):
        if not isinstance(d, Demo):
            raise InputError(f"demo {i}: expected an occtrl.data.Demo, got {type(d).__name__}")
        x, v = d.derivative(0), d.derivative(1)
        check_finite(x, f"demo {i} positions")
        check_finite(v, f"demo {i} velocities")
        xs.append(x)
        vs.append(v)
        dts.append(d.duration / (d.T - 1))
    D = xs[0].shape[1]
    if any(x.shape[1] != D for x in xs):
        raise InputError(f"training_data: demos of different dimensions {[x.shape[1] for x in xs]}")
    allx = np.vstack(xs)
    lo, hi = allx.min(0), allx.max(0)
    diag = float(norms(hi - lo)) or 1.0
    ends = np.array([x[-1] for x in xs])
    if target is None:
        tgt = ends.mean(0)
    else:
        tgt = as_array(target, "target", ndim=1)
        if tgt.shape != (D,):
            raise InputError(f"target: expected shape ({D},), got {tgt.shape}")
        check_finite(tgt, "target")
        margin = end_tol * diag
        if (tgt < lo - margin).any() or (tgt > hi + margin).any():
            k = int(np.argmax(np.maximum(lo - margin - tgt, tgt - hi - margin)))
            raise InputError(
                f"target {tgt.tolist()} is outside the bounding box of the data "
                f"[{lo.tolist()}, {hi.tolist()}] (dimension {k})"
            )
    _check_motion(allx, tgt)
    gaps = norms(ends - tgt, axis=1)
    worst = int(np.argmax(gaps))
    if gaps[worst] > end_tol * diag:
        msg = (
            f"demos do not end at a common target: demo {worst} ends {gaps[worst]:.4g} away from "
            f"{tgt.tolist()} (tolerance {end_tol * diag:.4g} = {end_tol:g} x bbox diagonal; "
            f"distances {np.round(gaps, 4).tolist()})"
        )
        if not shift:
            raise InputError(msg + "; pass shift=True to translate each demo onto the target")
        warnings.warn(msg + "; each demo was translated to end at the target", DegenerateDataWarning, stacklevel=2)
    if shift:
        xs = [x - (x[-1] - tgt) for x in xs]
    keep = [np.unique(np.r_[np.arange(0, x.shape[0], subsample), x.shape[0] - 1]) for x in xs]
    xs = [x[k] for x, k in zip(xs, keep)]
    vs = [v[k] for v, k in zip(vs, keep)]
    return TrainingData(np.vstack(xs), np.vstack(vs), tgt, xs, vs, float(np.mean(dts)))
