"""A push delivers its impulse exactly, over whole steps."""

from __future__ import annotations

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.sim import Push


@pytest.mark.parametrize("duration, dt", [(0.1, 1e-3), (0.0104, 1e-3), (0.0003, 1e-3), (0.05, 2e-3)])
def test_impulse_exact_over_whole_steps(duration, dt):
    J, L = np.array([30.0, -4.0, 2.0]), np.array([0.0, 1.5, 0.0])
    push = Push("torso", J, duration, start=0.2, angular_impulse=L)
    k0, n = push.steps(dt)
    assert k0 == round(0.2 / dt) and n == max(1, round(duration / dt))
    active = [k for k in range(k0 + n + 10) if push.active(k, dt)]
    assert active == list(range(k0, k0 + n))
    np.testing.assert_allclose(len(active) * dt * push.wrench(dt), np.concatenate([J, L]), rtol=1e-12)


def test_inputs_copied_and_checked():
    J = np.array([1.0, 2.0, 3.0])
    push = Push("torso", J, 0.1, 0.0)
    J[0] = 99.0
    assert push.impulse[0] == 1.0
    for kw in ({"duration": 0.0}, {"duration": np.nan}, {"start": -1.0}):
        with pytest.raises(InputError):
            Push("torso", [1.0, 0.0, 0.0], **{"duration": 0.1, "start": 0.0, **kw})
    with pytest.raises(InputError, match="impulse"):
        Push("torso", [1.0, 0.0], 0.1, 0.0)
