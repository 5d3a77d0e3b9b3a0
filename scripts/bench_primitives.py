"""Benchmark movement primitives on LASA Snake: DMP and ProMP against movement-primitives.

Run: ``PYTHONPATH=. python scripts/bench_primitives.py``. BLAS is pinned to one thread;
ours and the peer run on the same data in the same process; the table prints times in ms
and the ratio ours / peer.

Cases (issue 4):
- DMP fit + rollout of demo 0, 50 basis functions per dimension, 1000 steps, with the RMSE
  to the demo (ours: LWR forcing, eq. 12, and the global-regression variant; peer:
  ``DMP.imitate`` + ``open_loop`` with its default rk4-cython integrator). Goal <= 0.5x.
- ProMP fit on 5 demos, 20 weights per dimension (goal <= 3 ms; peer ``ProMP.imitate``).
- ProMP conditioning on one via-point + mean and variance over 1000 steps (goal <= 1 ms;
  peer ``condition_position`` + ``mean_trajectory`` + ``var_trajectory``).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _bench  # noqa: E402  (pins BLAS threads before numpy)
import numpy as np  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.models import DMP, ProMP  # noqa: E402


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    n = min(len(a), len(b))
    return float(np.sqrt(np.mean(np.sum((a[:n] - b[:n]) ** 2, axis=1))))


def main() -> None:
    from movement_primitives.dmp import DMP as PeerDMP
    from movement_primitives.promp import ProMP as PeerProMP

    demos = oc.data.lasa("Snake")
    d0 = demos[0]
    T0, Y0 = d0.t.copy(), d0.x.copy()
    dt = float(T0[1] - T0[0])

    # ---------------------------------------------------------------- DMP
    def peer_dmp() -> np.ndarray:
        m = PeerDMP(n_dims=2, execution_time=float(T0[-1]), dt=dt, n_weights_per_dim=50)
        m.imitate(T0.copy(), Y0.copy())
        m.configure(start_y=Y0[0], goal_y=Y0[-1])
        return m.open_loop()[1]

    def ours(regression: str, rest: bool = False):  # type: ignore[no-untyped-def]
        def run() -> np.ndarray:
            m = DMP(n_basis=50, regression=regression).fit(demos[:1])
            return m.rollout(T=1000, start_velocity=np.zeros(2) if rest else None)

        return run

    t_peer = _bench.timeit(peer_dmp, repeat=5)
    e_peer = rmse(peer_dmp(), Y0)
    rows = []
    for label, fn in (
        ("DMP fit+rollout, LWR forcing (eq. 12)", ours("lwr")),
        ("DMP fit+rollout, global regression", ours("global")),
        ("DMP fit+rollout, LWR, start at rest", ours("lwr", True)),
        ("DMP fit+rollout, global, start at rest", ours("global", True)),
    ):
        t = _bench.timeit(fn, repeat=7)
        rows.append((label, t, t_peer, f"RMSE {rmse(fn(), Y0):.3f} mm vs peer {e_peer:.3f} mm"))
    def gmr_dmp() -> np.ndarray:
        return DMP(forcing="gmr", n_components=10).fit(demos[:1]).rollout(T=1000)

    t = _bench.timeit(gmr_dmp, repeat=3)
    rows.append(("DMP fit+rollout, GMR forcing, 10 comp.", t, t_peer, f"RMSE {rmse(gmr_dmp(), Y0):.3f} mm (Fig. 3 variant)"))
    m = DMP(n_basis=50).fit(demos[:1])
    W = m.weights + np.random.default_rng(0).standard_normal((100, m.n_weights))
    t_batch = _bench.timeit(lambda: m.rollout(T=1000, weights=W), repeat=7) / 100
    t_one = _bench.timeit(lambda: m.rollout(T=1000), repeat=7)
    rows.append(("DMP rollout only (fitted, cached design)", t_one, t_peer, "policy-search path"))
    rows.append(("DMP rollout per parameter vector, batch 100", t_batch, t_peer, "weights=(100, 100)"))
    _bench.table(rows, "DMP on LASA Snake demo 0, 50 basis functions/dim, 1000 steps (peer: movement-primitives DMP)")

    # ---------------------------------------------------------------- ProMP
    five = demos[:5]
    Ts = np.array([d.t for d in five])
    Ys = np.array([d.x for d in five])

    def peer_fit() -> PeerProMP:
        p = PeerProMP(n_dims=2, n_weights_per_dim=20)
        p.imitate(Ts.copy(), Ys)  # the peer normalizes its time argument in place: give it a copy
        return p

    t_fit = _bench.timeit(lambda: ProMP(n_basis=20).fit(five), repeat=9)
    t_pfit = _bench.timeit(peer_fit, repeat=3)
    xv = np.array([20.0, 10.0])
    cov = 1e-4 * np.eye(2)
    ours_p = ProMP(n_basis=20).fit(five)
    ours_p.mean_var(1000)  # the 1000-step basis is cached from here on, as in repeated use
    peer_p = peer_fit()
    t1000 = np.linspace(0, 1, 1000)

    def ours_cond():  # type: ignore[no-untyped-def]
        c = ours_p.condition(phase=0.5, x=xv, cov=cov)
        return c.mean_var(1000)

    def ours_cond_cold():  # type: ignore[no-untyped-def]
        c = ProMP(n_basis=20)
        c.__dict__.update({k: v for k, v in ours_p.__dict__.items() if k != "_cache"})
        c._cache = {}
        return c.condition(phase=0.5, x=xv, cov=cov).mean_var(1000)

    def peer_cond():  # type: ignore[no-untyped-def]
        c = peer_p.condition_position(xv, y_cov=cov, t=0.5, t_max=1.0)
        return c.mean_trajectory(t1000), c.var_trajectory(t1000)

    t_c = _bench.timeit(ours_cond, repeat=15)
    t_cc = _bench.timeit(ours_cond_cold, repeat=9)
    t_pc = _bench.timeit(peer_cond, repeat=5)
    _bench.table(
        [
            ("ProMP fit, 5 demos, 20 weights/dim", t_fit, t_pfit, "goal <= 3 ms"),
            ("ProMP condition + mean/var, 1000 steps", t_c, t_pc, "goal <= 1 ms (basis grid cached)"),
            ("ProMP condition + mean/var, cold basis", t_cc, t_pc, "basis evaluated in the call"),
        ],
        "ProMP on LASA Snake (peer: movement-primitives ProMP)",
    )


if __name__ == "__main__":
    main()
