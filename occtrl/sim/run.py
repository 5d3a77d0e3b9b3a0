"""Close a loop on the plant: ``tau = controller(t, x)`` at every step, recorded."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from ..exceptions import InputError
from ..progress import Progress
from .plant import MujocoPlant
from .push import Push
from .trajectory import Trajectory

Controller = Callable[[float, np.ndarray], np.ndarray]


def run(
    plant: MujocoPlant,
    controller: Controller,
    duration: float,
    pushes: Iterable[Push] = (),
    record_every: int = 1,
    progress: bool = False,
) -> Trajectory:
    """Run ``controller`` on ``plant`` from its current state for ``duration`` seconds.

    At each step the controller gets the plant time (s) and the state ``x = [q, v]``
    (nq + nv,) and returns joint torques (na,); the plant clamps them to the effort limits.
    A fall (see :class:`FallDetector`) or a diverging simulation ends the run cleanly:
    the trajectory stops at the last finite state and records ``fall_time`` and
    ``fall_reason``. The simulation waits while the controller computes; the realtime
    factor is the simulated time over the wall-clock time, controller included.

    Args:
        plant: the plant (not reset here: ``plant.reset()`` first for a fresh run).
        controller: ``tau = controller(t, x)``.
        duration: seconds to simulate (> 0).
        pushes: pushes to schedule (their ``start`` is plant time).
        record_every: record one step in this many (>= 1).
        progress: print progress on stderr.

    Returns:
        the recorded :class:`Trajectory`.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration: expected a positive number of seconds, got {duration!r}")
    if int(record_every) != record_every or record_every < 1:
        raise InputError(f"record_every: expected a positive integer, got {record_every!r}")
    for p in pushes:
        plant.push(p)
    n = int(round(duration / plant.dt))
    rows = (n + record_every - 1) // record_every
    nq, nv, na, ns = plant.robot.nq, plant.robot.nv, plant.robot.nv - 6, len(plant.soles)
    t, X = np.empty(rows), np.empty((rows, nq + nv))
    tau, forces = np.empty((rows, na)), np.empty((rows, ns, 6))
    r, k0 = 0, plant.step_index
    steps = Progress(range(n), f"{plant.robot.name} on MuJoCo", enabled=progress)
    start = time.perf_counter()
    for k in steps:
        tk, x = plant.t, plant.x
        plant.step(controller(tk, x))
        if k % record_every == 0:
            t[r], X[r], tau[r], forces[r] = tk, x, plant.tau, plant.sole_wrenches()
            r += 1
        if plant.fallen:
            break
    wall = time.perf_counter() - start
    simulated = (plant.step_index - k0) * plant.dt
    return Trajectory(
        t[:r].copy(), X[:r, :nq].copy(), X[:r, nq:].copy(), tau[:r].copy(), forces[:r].copy(), plant.soles, plant.dt * record_every,
        plant.robot.name, fall_time=plant.fall_time if plant.fallen else float("nan"), fall_reason=plant.fall_reason or "",
        realtime_factor=simulated / wall if wall > 0 else float("nan"),
    )  # fmt: skip
