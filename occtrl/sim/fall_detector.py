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

    def check(self, m: mujoco.MjModel, d: mujoco.MjData, base_height: float, standing_height: float, is_sole: np.ndarray, ground: int) -> str | None:
        """Why the robot has fallen, or None.

        Args:
            m, d: MuJoCo model and data (contacts of the last step).
            base_height: current base height, metres.
            standing_height: base height in the standing pose, metres.
            is_sole: (ngeom,) True for the geoms allowed to touch the ground.
            ground: the ground's geom id.
        """
        if not np.isfinite(base_height):
            return "non-finite state"
        if base_height < self.height_ratio * standing_height:
            return f"base at {base_height:.3f} m, below {self.height_ratio:g} x {standing_height:.3f} m"
        if self.other_contacts and d.ncon:
            geom = d.contact.geom  # (ncon, 2)
            bad = (geom == ground).any(axis=1) & ~(is_sole[geom] | (geom == ground)).all(axis=1)
            if bad.any():
                g = geom[np.argmax(bad)]
                return f"{m.body(m.geom_bodyid[g[0] if g[1] == ground else g[1]]).name} touches the ground"
        return None
