"""The rectangular contact wrench cone (face form) against its span: the wrenches of
friction-pyramid forces at the four corners (a linear program, scipy's HiGHS)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from occtrl.exceptions import InputError
from occtrl.inverse_dynamics import SoleContact, contact_wrench_cone


def corner_generators(half_size, mu, center):
    """(6, 16) wrenches about the origin of the edges of the corner pyramids."""
    X, Y = half_size
    corners = center + np.array([[X, Y, 0.0], [-X, Y, 0.0], [-X, -Y, 0.0], [X, -Y, 0.0]])
    edges = np.array([[mu, mu, 1.0], [-mu, mu, 1.0], [mu, -mu, 1.0], [-mu, -mu, 1.0]])
    return np.array([np.r_[e, np.cross(p, e)] for p in corners for e in edges]).T


@pytest.mark.parametrize("seed", range(3))
def test_face_form_equals_the_corner_span(seed):
    rng = np.random.default_rng(seed)
    half, mu = rng.uniform(0.03, 0.15, 2), rng.uniform(0.3, 1.2)
    center = rng.uniform(-0.05, 0.05, 3)
    C = contact_wrench_cone(half, mu, center)
    G = corner_generators(half, mu, center)
    # every combination of corner forces is inside
    lam = rng.uniform(0, 1, (16, 500)) * (rng.uniform(size=(16, 500)) < 0.4)
    assert (C @ (G @ lam)).max() < 1e-12
    # and every wrench inside is such a combination (and none outside): 200 random wrenches
    # about the boundary, both sides
    inside = 0
    for _ in range(200):
        w = np.r_[rng.normal(0, mu * 0.6, 2), 1.0, rng.normal(0, 0.6 * half.max(), 3)]
        w[3:] += np.cross(center, w[:3])
        lp = linprog(np.zeros(16), A_eq=G, b_eq=w, bounds=[(0, None)] * 16, method="highs")
        margin = (C @ w).max()
        if abs(margin) > 1e-9:  # (on the boundary itself both answers are right)
            assert (margin < 0) == (lp.status == 0)
            inside += margin < 0
    assert 20 < inside < 180  # both sides were tested


def test_rows_are_friction_pressure_and_yaw():
    C = contact_wrench_cone([0.1, 0.05], 0.5)
    fz = 100.0
    assert (C @ [50, 0, fz, 0, 0, 0]).max() == pytest.approx(0.0)  # |fx| = mu fz
    assert (C @ [0, 0, fz, 5, 0, 0]).max() == pytest.approx(0.0)  # CoP at y = -Y (tau_x = Y fz)
    assert (C @ [0, 0, fz, 0, 10, 0]).max() == pytest.approx(0.0)  # CoP at x = X ... (tau_y = X fz)
    assert (C @ [0, 0, fz, 0, 0, 0.5 * 0.15 * fz]).max() == pytest.approx(0.0)  # yaw: mu (X + Y) fz
    assert (C @ [0, 0, -1.0, 0, 0, 0]).max() > 0  # pulling is outside


def test_bad_geometry_is_refused():
    with pytest.raises(InputError, match="half_size"):
        contact_wrench_cone([0.1, -0.05], 0.5)
    with pytest.raises(InputError, match="friction"):
        contact_wrench_cone([0.1, 0.05], 0.0)
    with pytest.raises(InputError, match="center"):
        contact_wrench_cone([0.1, 0.05], 0.5, [0.0, 0.0])
    with pytest.raises(InputError, match="stiffness"):
        SoleContact("left_foot", np.zeros(3), [0.1, 0.05], stiffness=-1.0)
    c = SoleContact("left_foot", np.zeros(3), [0.1, 0.05])
    assert c.name == "left_foot" and not c.cone.flags.writeable
