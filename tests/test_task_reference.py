"""TaskReference: the zero-order hold of a double integrator (eq. 46 with the Integrator's
A, B), the PD command, shifting, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.loops import TaskReference


def test_at_is_the_exact_discretization():
    rng = np.random.default_rng(0)
    p, v, a = rng.normal(size=(3, 3))
    for h in (1e-3, 0.02, 0.37):
        sys = oc.control.Integrator(dim=3, order=2, dt=h)
        ref = TaskReference(1.0, 1.0 + h, p, v, a)
        x1 = sys.A @ np.r_[p, v] + sys.B @ a
        pe, ve, ae = ref.at(1.0 + h)
        np.testing.assert_allclose(np.r_[pe, ve], x1, atol=1e-14)
        np.testing.assert_array_equal(ae, a)
    np.testing.assert_allclose(ref.at(1.0)[0], p)


def test_command_and_gain_forms():
    K = np.array([[4.0, 1.0], [0.0, 9.0]])
    ref = TaskReference(0.0, 1.0, [1.0, 2.0], [0.5, 0.0], [0.1, -0.1], stiffness=K, damping=3.0)
    np.testing.assert_array_equal(ref.damping, 3.0 * np.eye(2))
    x, xd = np.array([0.8, 2.5]), np.array([0.0, 0.3])
    p, v, a = ref.at(0.2)
    np.testing.assert_allclose(ref.command(0.2, x, xd), a + 3.0 * (v - xd) + K @ (p - x))
    with pytest.raises(InputError, match="no gains"):
        TaskReference(0.0, 1.0, [0.0]).command(0.0, [0.0], [0.0])
    diag = TaskReference(0.0, 1.0, [0.0, 0.0], stiffness=[1.0, 4.0])
    np.testing.assert_array_equal(diag.stiffness, np.diag([1.0, 4.0]))


def test_shifted_keeps_the_motion():
    ref = TaskReference(0.0, 0.5, [0.0], [1.0], [2.0])
    s = ref.shifted(3.0, t1=3.2)
    assert (s.t0, s.t1) == (3.0, 3.2)
    np.testing.assert_allclose(s.at(3.1)[0], ref.at(0.1)[0])


def test_bad_input_names_the_field():
    with pytest.raises(InputError, match="t0 < t1"):
        TaskReference(1.0, 1.0, [0.0])
    with pytest.raises(InputError, match="velocity"):
        TaskReference(0.0, 1.0, [0.0, 0.0], [1.0])
    with pytest.raises(InputError, match="stiffness"):
        TaskReference(0.0, 1.0, [0.0, 0.0], stiffness=np.ones((3, 3)))
    with pytest.raises(InputError, match="position"):
        TaskReference(0.0, 1.0, [np.nan])
    user = np.array([1.0, 2.0])
    ref = TaskReference(0.0, 1.0, user)
    user[0] = 5.0  # the caller's array is copied
    assert ref.position[0] == 1.0 and not ref.position.flags.writeable
