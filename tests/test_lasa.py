import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import UnknownNameError


def test_thirty_shapes_seven_demos_thousand_samples():
    names = oc.data.lasa_names()
    assert len(names) == 30 and "Snake" in names
    assert len(oc.data.multi_model_names()) == 4
    for name in names:
        d = oc.data.lasa(name)
        assert len(d) == 7 and d.D == 2
        assert all(x.T == 1000 for x in d)
        # every demo ends at the origin (the attractor), positions in mm
        np.testing.assert_allclose([x.x[-1] for x in d], 0.0, atol=1e-6)


def test_given_velocity_matches_finite_differences():
    d = oc.data.lasa("Snake")[0]
    v_fd = d.derivative(1, given=False)
    v = d.derivative(1)
    assert np.sqrt(np.mean((v_fd - v) ** 2)) < 0.05 * np.sqrt(np.mean(v**2))


def test_unknown_shape_suggests_close_names():
    with pytest.raises(UnknownNameError, match="Snake"):
        oc.data.lasa("Snak")
    assert len(oc.data.lasa("snake")) == 7  # case-insensitive


def test_name_that_is_not_a_string_is_named():
    # issue 15 (catalogue): lasa(None) / lasa(3) gave "object has no attribute 'lower'"
    from occtrl.exceptions import InputError

    for bad in (None, 3, {"a": 1}):
        with pytest.raises(InputError, match="shape name must be a string"):
            oc.data.lasa(bad)
