"""centroidal_path: on a robot standing still the ground wrench balances gravity, so the CoP
is under the CoM (statics) and the CoM velocity is nil; the CoP is NaN without contact."""

import numpy as np

from occtrl.loops import ComPDBalance, centroidal_path
from occtrl.sim import MujocoPlant, run


def test_standing_cop_is_under_the_com():
    plant = MujocoPlant("talos")
    plant.reset()
    tr = run(plant, ComPDBalance(plant, 200.0), 0.3, record_every=10)
    com, vcom, cop = centroidal_path(plant, tr)
    assert com.shape == vcom.shape == (len(tr.t), 3) and cop.shape == (len(tr.t), 2)
    late = slice(len(tr.t) // 2, None)
    np.testing.assert_allclose(cop[late], com[late, :2], atol=2e-3)  # static: moment balance about the CoM
    assert np.abs(vcom[late]).max() < 0.01
    np.testing.assert_allclose(tr.contact_forces[late][..., 2].sum(axis=1), plant.mass * 9.81, rtol=0.02)
    tr.contact_forces[:] = 0.0  # no contact force: no CoP
    assert np.isnan(centroidal_path(plant, tr)[2]).all()
