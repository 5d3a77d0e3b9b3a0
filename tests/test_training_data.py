import warnings

import numpy as np
import pytest

import occtrl as oc
from occtrl.data import Demo, Demos
from occtrl.ds import GMRDS, training_data
from occtrl.exceptions import DegenerateDataWarning, InputError


def _demos(ends):
    t = np.linspace(0, 1, 50)
    out = []
    for i, e in enumerate(ends):
        x = np.column_stack([np.cos(t * 2) * (1 - t) * 10, (1 - t) * (5 + i)]) + np.asarray(e) * t[:, None]
        out.append(Demo(t, x, index=i))
    return Demos(out)


def test_stacks_lasa_with_given_velocities_and_subsampling():
    d = oc.data.lasa("Angle")[:2]
    data = training_data(d, subsample=10)
    assert data.x.shape == (2 * 101, 2) and data.xdot.shape == (2 * 101, 2)
    np.testing.assert_allclose(data.xdot[:100], d[0].derivative(1)[::10])
    np.testing.assert_allclose(data.target, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(data.trajectories[1][-1], d[1].x[-1])


def test_demos_not_ending_together_say_by_how_much_and_offer_shift():
    d = _demos([(0, 0), (0, 0), (3.0, 4.0)])
    with pytest.raises(InputError, match=r"demo 2 ends .* away.*shift=True"):
        training_data(d)
    with pytest.warns(DegenerateDataWarning, match="translated"):
        data = training_data(d, shift=True)
    for x in data.trajectories:
        np.testing.assert_allclose(x[-1], data.target, atol=1e-12)
    with pytest.warns(DegenerateDataWarning):
        model = GMRDS(n_components=2, subsample=1).fit(d, shift=True)
    np.testing.assert_allclose(model.attractor, data.target)


def test_target_outside_the_data_is_an_error():
    d = _demos([(0, 0), (0, 0)])
    with pytest.raises(InputError, match="outside the bounding box"):
        training_data(d, target=np.array([100.0, 0.0]))
    with pytest.raises(InputError, match="shape"):
        training_data(d, target=np.zeros(3))
    with pytest.raises(InputError, match="non-finite"):
        training_data(d, target=np.array([np.nan, 0.0]))


def test_nan_in_demo_is_named():
    t = np.linspace(0, 1, 10)
    x = np.zeros((10, 2))
    x[4, 1] = np.nan
    with pytest.raises(InputError, match="sample 4"):
        Demo(t, x, index=3)
    with pytest.raises(InputError, match="expected an occtrl.data.Demo"):
        training_data([np.zeros((5, 2))])


def test_input_demos_not_modified():
    d = _demos([(0, 0), (0, 0), (3.0, 4.0)])
    before = [x.x.copy() for x in d]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        training_data(d, shift=True)
    for x, b in zip(d, before):
        np.testing.assert_array_equal(x.x, b)


def test_demos_that_do_not_move_are_a_clear_error():
    # issue 15 item 13: identical points gave ZeroDivisionError / zero-size reductions
    from occtrl.ds import GMRDS, SEDS, DiffeomorphicDS

    still = [Demo(np.linspace(0, 1, 50), np.full((50, 2), 3.0)) for _ in range(3)]
    for cls in (SEDS, GMRDS, DiffeomorphicDS):
        with pytest.raises(InputError, match="do not move"):
            cls().fit(still)


def test_normalized_units_overflow_free():
    big = [Demo(d.t, d.x * 1e160) for d in oc.data.lasa("Angle")[:2]]
    data = training_data(big)
    norm, s = data.normalized()
    assert np.isfinite(s) and 1e159 < s < 1e162
    np.testing.assert_allclose(np.sqrt(np.mean(norm.x**2)), 1.0, rtol=1e-12)  # RMS distance to the target is 1
    np.testing.assert_allclose(norm.x * s + data.target, data.x, rtol=1e-12)
    np.testing.assert_allclose(norm.xdot * s, data.xdot, rtol=1e-12)


def test_not_demos_subsample_and_sub_1e150_spread_are_named():
    # issue 15 (catalogue): demos=None "not iterable", subsample="abc" int(), positions at
    # 1e-160 an OverflowError inside the DS fits
    for demos in (None, 3.0):
        with pytest.raises(InputError, match="training_data"):
            training_data(demos)
    demos = oc.data.lasa("Angle")[:2]
    with pytest.raises(InputError, match="subsample"):
        training_data(demos, subsample="abc")
    tiny = [Demo(d.t, d.x * 1e-160) for d in demos]
    with pytest.raises(InputError, match="below 1e-150"):
        training_data(tiny)
    with pytest.raises(InputError, match="below 1e-150"):
        GMRDS(n_components=2).fit(tiny)
