"""standing_wbc and sole_polygon: the levels each top level gives, the polygon of the plant's
soles holding the standing CoM and every sole corner, bad input named."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.inverse_dynamics import CentroidalMomentumTask
from occtrl.loops import sole_polygon, standing_wbc
from occtrl.sim import MujocoPlant


@pytest.fixture(scope="module")
def plant():
    return MujocoPlant("talos")


def test_levels(plant):
    wbc, com, momentum = standing_wbc(plant, 200.0)
    assert momentum is None and len(wbc.levels) == 2 and wbc.levels[0][0] is com
    assert "torso_2_link" in wbc.levels[0][1].name
    np.testing.assert_allclose(com.stiffness, 200.0)
    np.testing.assert_allclose(com.damping, 2 * np.sqrt(200.0))
    wbc, com, momentum = standing_wbc(plant, 100.0, momentum_damping=5.0)
    assert isinstance(momentum, CentroidalMomentumTask) and wbc.levels[0] == [com, momentum]
    np.testing.assert_allclose(momentum.damping, 5.0)
    with pytest.raises(InputError, match="com_stiffness"):
        standing_wbc(plant, -1.0)
    with pytest.raises(InputError, match="momentum_damping"):
        standing_wbc(plant, 1.0, momentum_damping=float("nan"))


def test_sole_polygon_holds_the_soles_and_the_standing_com(plant):
    poly = sole_polygon(plant)
    robot = plant.robot
    assert poly.contains(robot.com(plant.q0)[:2], margin=0.05)
    for s in plant.plant_model.soles:  # every sole corner on or inside the hull
        X = robot.frame_placement(plant.q0, s.frame)
        for sx in (-1, 1):
            for sy in (-1, 1):
                corner = X.act(s.center + np.array([sx * s.half_size[0], sy * s.half_size[1], 0.0]))
                assert poly.distance(corner[:2]) <= 1e-9
    assert poly.n_edges == 4  # two parallel feet: a rectangle
