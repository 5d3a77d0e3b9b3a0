"""A sole in rigid contact with flat ground: its frame, rectangle, friction and stabilization."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import finite_array
from ..exceptions import InputError
from .wrench_cone import contact_wrench_cone


@dataclass(frozen=True)
class SoleContact:
    """A flat sole: a rectangle in a foot frame, held fixed while the contact is active.

    The contact wrench ``f = [force; torque]`` (6,) is taken about the foot frame's origin
    in the foot frame's axes (the frame's LOCAL coordinates, so that ``J_cᵀ f`` with the
    LOCAL frame Jacobian is its generalized force). It must lie in the sole's contact
    wrench cone (:func:`~occtrl.inverse_dynamics.contact_wrench_cone`: friction pyramid,
    centre of pressure inside the rectangle, yaw torque), with a normal force of at least
    ``min_normal_force``.

    Rigid contact: the foot's spatial acceleration (LOCAL) is
    ``J_c v̇ + J̇_c v = -damping * V_c - stiffness * e_c``, with ``V_c`` its twist (LOCAL)
    and ``e_c = log6(M_0⁻¹ M)`` its displacement from the pose ``M_0`` it had when the
    contact was activated. The stabilization (Baumgarte) keeps a simulated foot, whose
    contact is not exactly rigid, from drifting; zero gains give the ideal rigid contact.

    Args:
        frame: the foot frame (common name ``"left_foot"`` or URDF frame name).
        center: (3,) the rectangle's centre in the foot frame, metres.
        half_size: (2,) half length (along the frame's x) and half width (y), metres.
        friction: friction coefficient of the pyramid ``|f_x|, |f_y| <= mu f_z`` (for
            MuJoCo's pyramidal cone of coefficient mu', give mu'/2 or less).
        min_normal_force: lower bound on ``f_z`` (N, >= 0).
        stiffness, damping: stabilization gains (1/s², 1/s, >= 0).
        name: label (default the frame's).

    Attributes:
        cone: (16, 6) face form ``cone @ f <= 0`` of the wrench cone about the frame origin.
    """

    frame: str
    center: np.ndarray
    half_size: np.ndarray
    friction: float = 0.5
    min_normal_force: float = 0.0
    stiffness: float = 0.0
    damping: float = 0.0
    name: str = ""
    cone: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        label = self.name or self.frame
        center = finite_array(self.center, f"SoleContact {label!r} center", ndim=1)
        if center.shape != (3,):
            raise InputError(f"SoleContact {label!r}: center must be a (3,) point in metres, got shape {center.shape}")
        half = finite_array(self.half_size, f"SoleContact {label!r} half_size", ndim=1)
        if half.shape != (2,) or not (half > 0).all():
            raise InputError(f"SoleContact {label!r}: half_size must be two positive lengths (m), got {self.half_size!r}")
        for key in ("min_normal_force", "stiffness", "damping"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"SoleContact {label!r}: {key} must be >= 0, got {value!r}")
        center.setflags(write=False)
        half.setflags(write=False)
        cone = contact_wrench_cone(half, self.friction, center)
        cone.setflags(write=False)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "half_size", half)
        object.__setattr__(self, "name", label)
        object.__setattr__(self, "cone", cone)

    @classmethod
    def from_sole(cls, sole: Any, **kwargs: Any) -> SoleContact:
        """From any object with ``name``, ``frame``, ``center``, ``half_size`` attributes (e.g.
        a plant's ``SoleGeometry``); ``kwargs`` as the constructor's (friction, gains ...)."""
        return cls(frame=sole.frame, center=sole.center, half_size=sole.half_size, name=sole.name, **kwargs)
