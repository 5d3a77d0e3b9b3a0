"""PoWER's settings (occtrl/refine/power.py)."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.refine import PoWER


def test_settings_are_checked_without_int():
    # issue 15 (catalogue): n_best=None / "abc" / inf reached int()
    assert PoWER(np.zeros(2), 0.5, n_best=3.0, random_state=0).n_best == 3
    for kw in (dict(n_best=None), dict(n_best="abc"), dict(n_best=float("inf")), dict(n_best=0), dict(eliteness="abc")):
        with pytest.raises(InputError, match=next(iter(kw))):
            PoWER(np.zeros(2), 0.5, random_state=0, **kw)
