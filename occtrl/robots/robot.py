"""A Pinocchio robot model with a reference pose and named frames common to all humanoids."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import InputError, UnknownNameError

#: Names every humanoid maps to its own URDF frames.
COMMON_FRAMES = ("left_hand", "right_hand", "left_foot", "right_foot", "head", "base")


class Robot:
    """A kinematic tree loaded from URDF, with its reference configuration.

    Args:
        name: short name (``"talos"``).
        model: the Pinocchio model (a free-flyer root for floating-base robots).
        q0: reference configuration (nq,), e.g. the SRDF's ``half_sitting``.
        frames: common frame names mapped to the model's frame names.
        urdf: path of the URDF file (for the geometry models, built on first use).
        package_dirs: folders that resolve ``package://`` URIs.

    Attributes:
        model, data: Pinocchio model and a data buffer for it.
        q0: read-only reference configuration.
        frames: ``{common name: URDF frame name}``.
    """

    def __init__(
        self,
        name: str,
        model: pin.Model,
        q0: np.ndarray,
        frames: Mapping[str, str],
        urdf: Path | None = None,
        package_dirs: list[str] | None = None,
    ) -> None:
        self.name = name
        self.model = model
        self.data = model.createData()
        q0 = np.array(q0, dtype=float)
        if q0.shape != (model.nq,):
            raise InputError(f"{name}: q0 has shape {q0.shape}, model has nq={model.nq}")
        q0.setflags(write=False)
        self.q0 = q0
        for common, urdf_name in frames.items():
            if not model.existFrame(urdf_name):
                raise InputError(f"{name}: frame {urdf_name!r} (for {common!r}) not in the model")
        self.frames = dict(frames)
        self.urdf = urdf
        self.package_dirs = list(package_dirs or [])

    # ------------------------------------------------------------------ geometry (lazy)
    @functools.cached_property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry (meshes), loaded on first use."""
        return self._geometry(pin.GeometryType.VISUAL)

    @functools.cached_property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry, loaded on first use."""
        return self._geometry(pin.GeometryType.COLLISION)

    def _geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        if self.urdf is None:
            return pin.GeometryModel()
        return pin.buildGeomFromUrdf(self.model, str(self.urdf), kind, package_dirs=self.package_dirs)

    # ------------------------------------------------------------------ properties
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def floating_base(self) -> bool:
        """True when the root joint is a free-flyer."""
        return self.model.njoints > 1 and self.model.joints[1].shortname() == "JointModelFreeFlyer"

    @property
    def lower(self) -> np.ndarray:
        """Lower joint-position limits (nq,), ``-inf`` where unbounded (free-flyer)."""
        return self._limits()[0]

    @property
    def upper(self) -> np.ndarray:
        """Upper joint-position limits (nq,), ``+inf`` where unbounded."""
        return self._limits()[1]

    @functools.lru_cache(maxsize=1)  # noqa: B019  (one robot, one cache entry)
    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array(self.model.lowerPositionLimit, dtype=float)
        hi = np.array(self.model.upperPositionLimit, dtype=float)
        big = 1e300
        lo[lo < -big] = -np.inf
        hi[hi > big] = np.inf
        if self.floating_base:
            lo[:7], hi[:7] = -np.inf, np.inf
        lo.setflags(write=False)
        hi.setflags(write=False)
        return lo, hi

    @property
    def velocity_limit(self) -> np.ndarray:
        """Joint-velocity limits (nv,) in rad/s or m/s, ``inf`` where none is given."""
        v = np.array(self.model.velocityLimit, dtype=float)
        v[(v <= 0) | (v > 1e300)] = np.inf
        if self.floating_base:
            v[:6] = np.inf
        return v

    # ------------------------------------------------------------------ frames
    def frame_name(self, name: str) -> str:
        """Resolve a common name (``"right_hand"``) or a URDF frame name to the URDF name."""
        if not isinstance(name, str):
            raise InputError(f"{self.name}: a frame name must be a string, got {type(name).__name__} {name!r}"[:200])
        if name in self.frames:
            return self.frames[name]
        if self.model.existFrame(name):
            return name
        raise UnknownNameError(f"frame of {self.name}", name, [*self.frames, *(f.name for f in self.model.frames)])

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of a common or URDF frame name."""
        return self.model.getFrameId(self.frame_name(name))

    def frame_placement(self, q: np.ndarray, name: str) -> pin.SE3:
        """World placement of a frame at configuration ``q`` (runs forward kinematics)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.frame_id(name)].copy()

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass (3,) in metres at configuration ``q``."""
        return pin.centerOfMass(self.model, self.data, np.asarray(q, dtype=float)).copy()

    def clamp(self, q: np.ndarray) -> np.ndarray:
        """A copy of ``q`` clipped to the joint-position limits."""
        return np.clip(np.asarray(q, dtype=float), self.lower, self.upper)

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> bool:
        """True when every bounded joint of ``q`` is within its limits (± ``tol``)."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, floating_base={self.floating_base})"
