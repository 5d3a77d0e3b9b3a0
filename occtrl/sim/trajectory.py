"""What a run on the plant records, saved as ``trajectory.npz``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validation import check_finite
from ..exceptions import DataFileError, InputError

_ARRAYS = ("t", "q", "v", "tau", "contact_forces")


@dataclass
class Trajectory:
    """A recorded run, in Pinocchio's conventions.

    Row k holds the state at ``t[k]``, the torques applied from it and the contact
    wrenches of that step.

    Attributes:
        t: times (T,), seconds.
        q: configurations (T, nq).
        v: velocities (T, nv), base linear velocity in the base frame.
        tau: applied joint torques (T, na), N·m (after clamping to the effort limits).
        contact_forces: ground wrench on each sole (T, n_soles, 6): force (N) then torque
            (N·m) about the sole frame's origin, world frame.
        soles: sole names (n_soles,), e.g. ``("left_foot", "right_foot")``.
        dt: time between rows, seconds.
        robot: robot name.
        fall_time: time of the fall in seconds, NaN if none.
        fall_reason: why it fell, ``""`` if it did not.
        realtime_factor: simulated seconds per wall-clock second of the run (controller included).
        extra: more named arrays saved with it (a controller's diagnostics, one row per step).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    contact_forces: np.ndarray
    soles: tuple[str, ...]
    dt: float
    robot: str
    fall_time: float = float("nan")
    fall_reason: str = ""
    realtime_factor: float = float("nan")
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def fell(self) -> bool:
        """Whether the run ended in a fall."""
        return bool(np.isfinite(self.fall_time))

    @property
    def duration(self) -> float:
        """Recorded time span, seconds (rows times dt)."""
        return len(self.t) * self.dt

    def frames(self, fps: float = 25.0) -> tuple[np.ndarray, float]:
        """Configurations subsampled for a viewer and their time step:
        ``viewer.save_html(path, *trajectory.frames())``.

        Args:
            fps: frames per second wanted (> 0); the step is a whole number of rows.
        """
        if not (np.isfinite(fps) and fps > 0):
            raise InputError(f"fps: expected a positive number, got {fps!r}")
        k = max(1, int(round(1.0 / (fps * self.dt))))
        return self.q[::k].copy(), k * self.dt

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (``.npz``): the arrays, the sole names and the scalars."""
        path = Path(path)
        extra = {f"extra_{k}": v for k, v in self.extra.items()}
        np.savez_compressed(
            path, **{k: getattr(self, k) for k in _ARRAYS}, soles=np.array(self.soles), dt=self.dt, robot=self.robot,
            fall_time=self.fall_time, fall_reason=self.fall_reason, realtime_factor=self.realtime_factor, **extra,
        )  # fmt: skip
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`save`."""
        try:
            with np.load(Path(path), allow_pickle=False) as z:
                arrays = {k: np.array(z[k]) for k in _ARRAYS}
                extra = {k[len("extra_") :]: np.array(z[k]) for k in z.files if k.startswith("extra_")}
                meta = dict(soles=tuple(str(s) for s in z["soles"]), dt=float(z["dt"]), robot=str(z["robot"]),
                            fall_time=float(z["fall_time"]), fall_reason=str(z["fall_reason"]), realtime_factor=float(z["realtime_factor"]))  # fmt: skip
        except (OSError, KeyError, ValueError) as exc:
            raise DataFileError(f"{path}: not a trajectory file ({exc})") from None
        out = cls(**arrays, **meta, extra=extra)
        for k in _ARRAYS:
            check_finite(getattr(out, k), f"{path}: {k}")
        return out
