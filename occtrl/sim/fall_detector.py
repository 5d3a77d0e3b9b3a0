"""Decide that a humanoid has fallen: its base too low, or the ground touched by anything
but a sole."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..exceptions import InputError


@dataclass(frozen=True)
class FallDetector:
    """Fall criteria of the plant.

    Args:
        height_ratio: a fall when the base height drops below this fraction of its height
            in the standing pose (0 < ratio < 1).
        other_contacts: a fall when any robot geom but the soles' touches the ground.
    """

    height_ratio: float = 0.6
    other_contacts: bool = True

    def __post_init__(self) -> None:
        if not (0.0 < self.height_ratio < 1.0):
            raise InputError(f"FallDetector height_ratio: expected a fraction in (0, 1), got {self.height_ratio!r}")

    def check(self, m: mujoco.MjModel, d: mujoco.MjData, base_height: float, standing_height: float, forbidden: np.ndarray) -> str | None:
        """Why the robot has fallen, or None.

        Args:
            m, d: MuJoCo model and data (contacts of the last step).
            base_height: current base height, metres.
            standing_height: base height in the standing pose, metres.
            forbidden: (ngeom, ngeom) True for the geom pairs whose contact is a fall
                (the ground and any robot geom but the soles').
        """
        if not np.isfinite(base_height):
            return "non-finite state"
        if base_height < self.height_ratio * standing_height:
            return f"base at {base_height:.3f} m, below {self.height_ratio:g} x {standing_height:.3f} m"
        if self.other_contacts and d.ncon:
            geom = d.contact.geom  # (ncon, 2)
            bad = forbidden[geom[:, 0], geom[:, 1]]
            if bad.any():
                a, b = geom[np.argmax(bad)]
                g = b if m.geom_bodyid[a] == 0 else a  # the one that is not the ground's (world body)
                return f"{m.body(m.geom_bodyid[g]).name} touches the ground"
        return None
