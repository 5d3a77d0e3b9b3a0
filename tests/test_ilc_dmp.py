import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models import DMP
from occtrl.refine.ilc_dmp import ILCDMP
from problems.ilc_dmp import demo, track


def _model(**kw):
    t, x = demo(200)
    return ILCDMP(DMP(n_basis=30).fit([(t, x)]), 200, gain_p=300.0, gain_d=3000.0, shift=12, **kw)


def test_error_falls_over_trials():
    m = _model()
    nominal = m.nominal().x
    rms = []
    for _ in range(11):
        r = m.rollout()
        e = nominal - track(r.x, r.dx, 1.0 / 199)
        rms.append(np.sqrt(np.mean(e**2)))
        m.update(e)
    assert np.all(np.diff(rms) < 0) and rms[0] / rms[-1] > 10.0
    assert m.ilc.errors[0] == pytest.approx(np.sqrt(200 * 2) * rms[0])


def test_zero_error_leaves_the_dmp_unchanged():
    m = _model()
    before = m.rollout().x
    for _ in range(3):
        m.update(np.zeros((200, 2)))
    np.testing.assert_array_equal(m.coupling, 0.0)
    np.testing.assert_allclose(m.rollout().x, before, atol=0.0)
    np.testing.assert_allclose(before, m.dmp.rollout(200), atol=1e-15)


def test_constant_coupling_shifts_the_attractor_by_c_over_kp():
    # closed form: once the forcing has vanished, kp (g - x) + c = 0 -> x = g + c / kp
    t, x = demo(200)
    dmp = DMP(n_basis=20).fit([(t, x)])
    c = np.array([3.0, -2.0])
    y = dmp.rollout(1200, duration=8.0, coupling=np.tile(c, (1200, 1)))
    np.testing.assert_allclose(y[-1], dmp.goal_ + c / dmp.stiffness, atol=1e-6)
    # the batch path gets the same coupling
    yb = dmp.rollout(1200, duration=8.0, weights=np.stack([dmp.weights] * 2), coupling=np.tile(c, (1200, 1)))
    np.testing.assert_allclose(yb[1], y, atol=1e-12)


def test_forgetting_decays_the_coupling_without_error():
    m = _model(forgetting=0.5)
    m.update(np.ones((200, 2)) * 1e-3)
    c1 = m.coupling
    m.update(np.zeros((200, 2)))
    np.testing.assert_allclose(m.coupling, 0.5 * c1)


def test_bad_coupling_shape():
    t, x = demo(50)
    dmp = DMP(n_basis=10).fit([(t, x)])
    with pytest.raises(InputError, match="coupling"):
        dmp.rollout(50, coupling=np.zeros((49, 2)))
    with pytest.raises(InputError):
        ILCDMP(dmp, 50, coupling=np.zeros((50, 2)))
