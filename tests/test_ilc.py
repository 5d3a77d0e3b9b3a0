import numpy as np
import pytest

from occtrl.control import LinearSystem
from occtrl.exceptions import InputError
from occtrl.refine.ilc import ILC, lifted_markov

A = np.array([[0.9, 0.1], [0.0, 0.8]])
B = np.array([[0.0], [0.5]])
C = np.array([[1.0, 0.0]])
T = 60
YD = np.sin(np.linspace(0, 2 * np.pi, T))[:, None]


def plant(u):
    x = LinearSystem(A, B).simulate(np.zeros(2), u[:-1])
    return x @ C.T  # y(t), t = 0..T-1


def test_lifted_matrix_matches_simulation():
    u = np.random.default_rng(0).normal(size=(T, 1))
    G = lifted_markov(A, B, C, T - 1, shift=1)
    np.testing.assert_allclose(plant(u)[1:, 0], G @ u[:-1, 0], atol=1e-12)


def test_monotone_when_lifted_contraction_holds():
    # a plant whose impulse response decays fast: ||I - L G|| < 1, so the P-type ILC
    # error contracts in norm at every trial (eq. 69 holds too: |1 - L C B| < 1)
    A2 = np.array([[0.2, 0.05], [0.0, 0.1]])
    B2 = np.array([[1.0], [0.5]])
    G = lifted_markov(A2, B2, C, T - 1, shift=1)
    L = 0.5
    assert np.linalg.norm(np.eye(T - 1) - L * G, 2) < 1
    ilc = ILC(T, 1, gain_p=L, shift=1)
    assert ilc.convergence_factor(C @ B2) == pytest.approx(0.5)
    norms = []
    for _ in range(25):
        x = LinearSystem(A2, B2).simulate(np.zeros(2), ilc.u[:-1])
        e = YD - x @ C.T
        norms.append(np.linalg.norm(e[1:]))
        ilc.update(e)
    assert np.all(np.diff(norms) < 0) and norms[-1] < 1e-4 * norms[0]


def test_broken_condition_warns_and_forgetting_enters():
    ilc = ILC(T, 1, gain_p=5.0, forgetting=0.9, shift=1)
    with pytest.warns(RuntimeWarning, match="eq. 69"):
        rho = ilc.convergence_factor(0.5)
    assert rho == pytest.approx(abs(0.9 - 5.0 * 0.5))


def test_update_is_eq_68_and_inputs_untouched():
    u0 = np.linspace(0, 1, T)[:, None]
    ilc = ILC(T, 1, gain_p=0.3, gain_d=0.1, forgetting=0.8, shift=0, u0=u0)
    e = np.random.default_rng(1).normal(size=(T, 1))
    e_copy = e.copy()
    u1 = ilc.update(e)
    de = np.diff(np.vstack([[[0.0]], e]), axis=0)
    np.testing.assert_allclose(u1, u0 + 0.8 * (u0 - u0) + 0.3 * e + 0.1 * de)
    np.testing.assert_array_equal(e, e_copy)
    with pytest.raises(InputError, match="non-finite"):
        ilc.update(np.full((T, 1), np.nan))
    with pytest.raises(InputError, match="forgetting"):
        ILC(T, 1, forgetting=1.5)
