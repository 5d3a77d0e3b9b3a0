"""The MPC's numpy QP data against its symbolic CasADi definition, over step sequences that
take every path of the update (next step: shifted window; same step; jump; new reference;
past the end of the reference)."""

from __future__ import annotations

import numpy as np
import pytest

import occtrl as oc
from occtrl.control import Integrator, LinearConstraint
from occtrl.control.mpc_data import QPData
from occtrl.control.mpc_qp import MPCQP


def reference(T, seed):
    rng = np.random.default_rng(seed)
    L = rng.standard_normal((T, 4, 4))
    Q = L @ np.swapaxes(L, 1, 2) + 0.1 * np.eye(4)
    Q[::5] = 0.0  # free steps
    return oc.Reference(rng.standard_normal((T, 4)), Q)


CONFIGS = {
    "condensed, box": dict(condensed=True, constraints=[]),
    "sparse, box": dict(condensed=False, constraints=[]),
    "condensed, soft and mixed rows, per-step R": dict(condensed=True, per_step_R=True, constraints=[
        LinearConstraint.state_box(4, [2, 3], -0.4, 0.4, soft=(10.0, 100.0), name="velocity"),
        LinearConstraint(G=np.array([[0.0, 0.0, 1.0, 0.0]]), H=np.array([[0.1, 0.0]]), upper=0.35, lower=-0.35, name="mixed")]),
    "condensed, hard rows, per-step R": dict(condensed=True, per_step_R=True, constraints=[
        LinearConstraint(G=np.array([[1.0, 1.0, 0.0, 0.0]]), upper=0.5, name="workspace")]),
    "sparse, soft and mixed rows, per-step R": dict(condensed=False, per_step_R=True, constraints=[
        LinearConstraint.state_box(4, [0], -1.0, 1.0, soft=5.0, name="position"),
        LinearConstraint(H=np.array([[1.0, -1.0]]), upper=0.5, name="command difference")]),
}  # fmt: skip


@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("dense", [True, False])
def test_update_equals_the_symbolic_definition(name, dense):
    cfg = CONFIGS[name]
    system = Integrator(dim=2, order=2, dt=0.1)
    T = 8
    rng = np.random.default_rng(0)
    R = 1e-2 * np.eye(2)
    if cfg.get("per_step_R"):
        M = rng.standard_normal((T - 1, 2, 2))
        R = M @ np.swapaxes(M, 1, 2) + 0.05 * np.eye(2)
    qp = MPCQP(system.A, system.B, T, R, -np.ones(2), np.ones(2), cfg["constraints"], cfg["condensed"])
    data = QPData(qp, system, dense=dense)
    ref_a, ref_b = reference(20, 1), reference(20, 2)
    # next steps (shift), the same step again, a jump back, another reference, past the end
    steps = [(ref_a, 0), (ref_a, 1), (ref_a, 2), (ref_a, 2), (ref_a, 7), (ref_a, 8), (ref_b, 9), (ref_b, 10)]
    steps += [(ref_b, t) for t in range(14, 24)]
    rows, cols = np.triu_indices(qp.nw)
    mask = qp.P_pattern.toarray() != 0
    for ref, t in steps:
        x0 = rng.standard_normal(4)
        data.update(x0, ref, t)
        idx = np.minimum(np.arange(t, t + T), ref.T - 1)
        P, q, off = qp.evaluate(x0, ref.mu[idx], ref.Q[idx])
        tol = 1e-11 * np.abs(P).max()
        if dense:
            np.testing.assert_allclose(data.P, P, rtol=1e-11, atol=tol, err_msg=f"P at t={t}")
        else:
            U = qp.P_pattern.copy()
            U.data = data.Px.copy()  # the values in the pattern's CSC order
            np.testing.assert_allclose(U.toarray(), np.triu(P), rtol=1e-11, atol=tol, err_msg=f"Px at t={t}")
            assert np.abs(P[rows, cols][~mask[rows, cols]]).max(initial=0.0) == 0.0  # nothing outside the pattern
        np.testing.assert_allclose(data.q, q, rtol=1e-11, atol=1e-11 * max(1.0, np.abs(q).max()), err_msg=f"q at t={t}")
        np.testing.assert_allclose(data.offset, off, rtol=1e-12, atol=1e-12, err_msg=f"offset at t={t}")
