"""The push test every balance controller of occtrl (and its peers) is measured with."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InputError
from ..progress import stage
from .plant import MujocoPlant
from .push import Push
from .run import Controller, run
from .trajectory import Trajectory


@dataclass(frozen=True)
class PushProtocol:
    """A torso push of given impulse, fixed duration and fixed direction.

    One trial: the plant is reset to its standing pose at rest; the controller holds it
    for ``settle`` s; a constant force along ``direction`` (world frame) acts at the
    origin of ``frame`` for ``duration`` s, delivering ``impulse`` N·s; the run goes on
    for ``observe`` s. The push is recovered when the plant's fall detector never fires and,
    with ``upright_tilt`` set, the pushed frame ends the trial back within ``upright_tilt`` rad
    of its standing orientation: a robot that stays folded at the hips has not fallen, but it
    has not recovered its stance either.

    The largest recovered impulse: impulses ``step``, ``2 step``, ... up to ``max_impulse``
    until the first fall, then bisection between the last recovered and the first fallen
    impulse down to ``resolution`` N·s (recovery is taken as monotone in the impulse).

    Args:
        frame: where the force acts (common frame name, ``"torso"``: Talos's ``torso_2_link``).
        direction: unit vector (3,) in the world frame; default +x, forward (a push in the back).
        duration: seconds the force lasts.
        settle: seconds of standing before the push.
        observe: seconds after the push ends.
        step: impulse increment (N·s) of the increasing sequence.
        resolution: final bisection width (N·s).
        max_impulse: largest impulse tried (N·s).
        upright_tilt: largest tilt (rad) of ``frame`` from its standing orientation at the
            end of a recovered trial; None: any posture that did not fall counts.
    """

    frame: str = "torso"
    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    duration: float = 0.1
    settle: float = 0.5
    observe: float = 2.5
    step: float = 10.0
    resolution: float = 1.0
    max_impulse: float = 300.0
    upright_tilt: float | None = None

    def __post_init__(self) -> None:
        d = np.asarray(self.direction, dtype=float)
        if d.shape != (3,) or not np.isclose(np.linalg.norm(d), 1.0):
            raise InputError(f"PushProtocol direction: expected a unit vector (3,), got {self.direction!r}")
        for name in ("duration", "step", "resolution", "max_impulse"):
            if not getattr(self, name) > 0:
                raise InputError(f"PushProtocol {name}: expected > 0, got {getattr(self, name)!r}")
        if not (self.settle >= 0 and self.observe >= 0):
            raise InputError("PushProtocol settle and observe: expected >= 0 s")
        if self.upright_tilt is not None and not 0 < self.upright_tilt <= np.pi:
            raise InputError(f"PushProtocol upright_tilt: expected in (0, pi] rad or None, got {self.upright_tilt!r}")

    @property
    def horizon(self) -> float:
        """Length of one trial, seconds."""
        return self.settle + self.duration + self.observe

    def push(self, impulse: float) -> Push:
        """The push of a trial of ``impulse`` N·s."""
        return Push(self.frame, float(impulse) * np.asarray(self.direction, dtype=float), self.duration, self.settle)

    def trial(self, plant: MujocoPlant, controller: Controller, impulse: float, record_every: int = 10) -> Trajectory:
        """Run one trial on ``plant`` (reset first) with ``controller`` (give each trial a
        fresh one: a warm start or an integrator state is the caller's to reset)."""
        plant.reset()
        return run(plant, controller, self.horizon, [self.push(impulse)], record_every=record_every)

    def final_tilt(self, plant: MujocoPlant, trajectory: Trajectory) -> float:
        """Angle (rad) between the pushed frame's orientation at the end of ``trajectory``
        and at the plant's standing configuration."""
        R0 = plant.robot.frame_placement(plant.q0, self.frame).rotation
        R = plant.robot.frame_placement(trajectory.q[-1], self.frame).rotation
        return float(np.linalg.norm(pin.log3(R @ R0.T)))

    def recovered(self, plant: MujocoPlant, trajectory: Trajectory) -> bool:
        """Whether a trial on ``plant`` recovered: no fall, and upright at the end when
        ``upright_tilt`` is set."""
        if trajectory.fell:
            return False
        return self.upright_tilt is None or self.final_tilt(plant, trajectory) <= self.upright_tilt

    def largest_recovered(self, recovers: Callable[[float], bool], progress: bool = False) -> tuple[float, list[tuple[float, bool]]]:
        """Search the largest recovered impulse.

        Args:
            recovers: ``recovers(impulse)`` runs a trial and tells whether the robot stood.
            progress: print each trial on stderr.

        Returns:
            the largest recovered impulse (N·s; 0 if the first step already falls) and
            the trials ``[(impulse, recovered), ...]`` in the order run.
        """
        trials: list[tuple[float, bool]] = []

        def attempt(impulse: float) -> bool:
            ok = bool(recovers(impulse))
            trials.append((impulse, ok))
            stage(f"push {impulse:.1f} N·s: {'recovered' if ok else 'not recovered'}", progress)
            return ok

        good, bad = 0.0, None
        impulse = self.step
        while impulse <= self.max_impulse + 1e-9:
            if not attempt(impulse):
                bad = impulse
                break
            good, impulse = impulse, impulse + self.step
        if bad is None:
            return good, trials
        while bad - good > self.resolution + 1e-9:
            mid = 0.5 * (good + bad)
            if attempt(mid):
                good = mid
            else:
                bad = mid
        return good, trials
