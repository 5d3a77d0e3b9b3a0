"""Benchmark movement primitives on LASA: DMP and ProMP against movement-primitives.

Run: ``PYTHONPATH=. python scripts/bench_primitives.py [--shapes all|Snake,Sharpc,...]``.
BLAS is pinned to one thread; ours and the peer run on the same data in the same process;
the tables print times in ms and the ratio ours / peer.

Cases:
- DMP accuracy over LASA shapes (issue 15 item 18): demo 0 of each shape, 50 basis functions
  per dimension, rolled out for the demo's duration (its 1000 samples) from its start; RMSE
  to the demo, distance to the goal at t = tau, and to a goal moved by (5, -5) mm. Ours: the
  default DMP (global regression constrained to end at the goal, ``fit(end="goal")``) and the
  chapter's LWR (eq. 12); peer: ``DMP.imitate`` + ``open_loop`` (rk4-cython integrator), its
  sample at t = tau. Goal: ours <= peer on every shape, both errors.
- DMP fit + rollout time on Snake (goal <= 0.5x), the policy-search rollout paths.
- ProMP fit on 5 demos, 20 weights per dimension (goal <= 3 ms; peer ``ProMP.imitate``).
- ProMP conditioning on one via-point + mean and variance over 1000 steps (goal <= 1 ms;
  peer ``condition_position`` + ``mean_trajectory`` + ``var_trajectory``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _bench  # noqa: E402  (pins BLAS threads before numpy)
import numpy as np  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.models import DMP, ProMP  # noqa: E402

MOVE = np.array([5.0, -5.0])  # mm: the moved goal of issue 15 item 18


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    n = min(len(a), len(b))
    return float(np.sqrt(np.mean(np.sum((a[:n] - b[:n]) ** 2, axis=1))))


def peer_dmp(d: oc.data.Demo, goal: np.ndarray | None = None) -> np.ndarray:
    """movement-primitives' DMP fitted on demo d and rolled out to t = tau (d.T samples)."""
    from movement_primitives.dmp import DMP as PeerDMP

    m = PeerDMP(n_dims=d.D, execution_time=float(d.t[-1] - d.t[0]), dt=float(d.t[1] - d.t[0]), n_weights_per_dim=50)
    m.imitate(d.t - d.t[0], d.x.copy())
    m.configure(start_y=d.x[0], goal_y=d.x[-1] if goal is None else goal)
    return m.open_loop()[1][: d.T]  # its time grid can run one step past tau: sample T - 1 is tau


def accuracy(shapes: list[str]) -> None:
    """RMSE and end-point errors, ours and the peer's, per shape, with the worst ratios."""
    print("\nDMP accuracy on LASA demo 0, 50 basis functions/dim, rollout over the demo's duration (errors in mm)")
    print(f"{'shape':16s} {'RMSE ours':>10s} {'lwr':>7s} {'peer':>7s} {'ratio':>6s}   {'end ours':>9s} {'peer':>8s}   "
          f"{'moved ours':>10s} {'peer':>8s}")
    worst = {"rmse": 0.0, "end": 0.0, "moved": 0.0}
    for name in shapes:
        demos = oc.data.lasa(name)
        d = demos[0]
        g2 = d.x[-1] + MOVE
        m = DMP(n_basis=50).fit(demos[:1])
        y, y2 = m.rollout(T=d.T), m.rollout(T=d.T, goal=g2)
        y_lwr = DMP(n_basis=50, regression="lwr").fit(demos[:1]).rollout(T=d.T)
        yp, yp2 = peer_dmp(d), peer_dmp(d, g2)
        e = (rmse(y, d.x), rmse(yp, d.x))
        end = (float(np.linalg.norm(y[-1] - d.x[-1])), float(np.linalg.norm(yp[-1] - d.x[-1])))
        moved = (float(np.linalg.norm(y2[-1] - g2)), float(np.linalg.norm(yp2[-1] - g2)))
        for key, (o, p) in zip(worst, (e, end, moved)):
            worst[key] = max(worst[key], o / p)
        print(f"{name:16s} {e[0]:10.4f} {rmse(y_lwr, d.x):7.3f} {e[1]:7.3f} {e[0] / e[1]:6.3f}   {end[0]:9.1e} {end[1]:8.4f}   "
              f"{moved[0]:10.1e} {moved[1]:8.4f}")
    print(f"worst ratio ours / peer over {len(shapes)} shapes: RMSE {worst['rmse']:.3f}, end {worst['end']:.1e}, "
          f"moved goal {worst['moved']:.1e} (goal: <= 1)")
    sys.stdout.flush()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", default="all", help="'all' (the 30 LASA shapes) or a comma-separated list")
    args = ap.parse_args()
    shapes = oc.data.lasa_names() if args.shapes == "all" else args.shapes.split(",")
    accuracy(shapes)
    dmp_timing()
    promp_timing()


def dmp_timing() -> None:
    """DMP fit + rollout times on Snake demo 0, ours and the peer's."""
    demos = oc.data.lasa("Snake")
    d0 = demos[0]
    Y0 = d0.x.copy()

    def ours(regression: str, rest: bool = False):  # type: ignore[no-untyped-def]
        def run() -> np.ndarray:
            m = DMP(n_basis=50, regression=regression).fit(demos[:1])
            return m.rollout(T=1000, start_velocity=np.zeros(2) if rest else None)

        return run

    t_peer = _bench.timeit(lambda: peer_dmp(d0), repeat=5)
    e_peer = rmse(peer_dmp(d0), Y0)
    rows = []
    for label, fn in (
        ("DMP fit+rollout, global regression", ours("global")),
        ("DMP fit+rollout, LWR forcing (eq. 12)", ours("lwr")),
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
    _bench.table(rows, "DMP on LASA Snake demo 0, 50 basis functions/dim, 1000 steps (peer: movement-primitives DMP fit+rollout)")


def promp_timing() -> None:
    """ProMP fit and conditioning times on Snake, ours and the peer's."""
    from movement_primitives.promp import ProMP as PeerProMP

    demos = oc.data.lasa("Snake")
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
