"""Benchmark: one MPC step, 2-D double integrator (dt = 0.01), full 4x4 time-varying
precisions, |u| <= 1 with about a third of the bounds active, warm-started, the QP built once.

Tables, all in one run with BLAS pinned to one thread, medians over the steps of a
closed loop (and the median of repeats where noted):

1. every backend at horizon 50 against the peer: OSQP called directly on the sparse QP
   assembled with numpy/scipy by hand (no CasADi), warm-started by OSQP itself. All rows
   replay the same closed-loop states (recorded with DAQP), so they solve the same QPs.
2. the MPC's own cost: ``MPC.solve`` (DAQP, condensed) against the bare DAQP solve of the
   very same QPs (the matrices the MPC produced, handed to ``daqp.solve`` directly), cold
   and warm-started from the shifted previous working set as the MPC does. Goal (issue 14):
   ``MPC.solve <= 1.3 x`` the bare solve and 0.4 ms at horizon 50.
3. the same against the horizon, 10 ... 200.

    PYTHONPATH=$PWD python scripts/bench_mpc.py [--steps 200] [--horizon 50] [--repeats 5] [--skip-hands]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _bench  # noqa: E402  (pins BLAS threads before numpy)
import daqp  # noqa: E402
import numpy as np  # noqa: E402
import osqp  # noqa: E402
import scipy.sparse as sp  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.control import MPC, Integrator  # noqa: E402


def make_reference(T: int, seed: int = 0, omega: float = 1.1) -> oc.Reference:
    """A figure-eight (``omega`` rad/s, peak accelerations 0.48 and 0.73) with full 4x4
    precisions varying smoothly in time (position-velocity couplings included)."""
    rng = np.random.default_rng(seed)
    s = omega * 0.01 * np.arange(T)
    mu = np.zeros((T, 4))
    mu[:, 0], mu[:, 1] = 0.4 * np.sin(s), 0.15 * np.sin(2 * s)
    mu[:, 2], mu[:, 3] = np.gradient(mu[:, 0], 0.01), np.gradient(mu[:, 1], 0.01)
    L0, L1 = rng.standard_normal((2, 4, 4)) * np.array([1.0, 1.0, 0.1, 0.1])[:, None]
    L = L0[None] + np.sin(3 * s)[:, None, None] * L1[None]
    Q = 50.0 * (L @ np.swapaxes(L, 1, 2) + np.diag([1.0, 1.0, 0.01, 0.01]))
    return oc.Reference(mu, Q, dt=0.01)


class DirectOSQP:
    """The peer: the sparse MPC QP built by hand with scipy, solved by OSQP directly."""

    def __init__(self, system, T: int, R: float, u_max: float) -> None:
        A, B = np.asarray(system.A), np.asarray(system.B)
        n, m = B.shape
        N = T - 1
        self.n, self.m, self.N, self.T = n, m, N, T
        nu, nx = N * m, N * n
        # variables [u_0..u_{N-1}, x_1..x_N]; rows: dynamics (N n), u box (N m)
        Ax = sp.kron(sp.eye(N), -sp.eye(n)) + sp.kron(sp.eye(N, k=-1), A)
        Au = sp.kron(sp.eye(N), B)
        Aeq = sp.hstack([Au, Ax])
        Ain = sp.hstack([sp.eye(nu), sp.csc_matrix((nu, nx))])
        self.Acon = sp.vstack([Aeq, Ain], format="csc")
        self.l = np.concatenate([np.zeros(nx), -u_max * np.ones(nu)])
        self.u = np.concatenate([np.zeros(nx), u_max * np.ones(nu)])
        self.A = A
        blocks = [2 * R * sp.eye(nu)] + [sp.csc_matrix(np.ones((n, n))) for _ in range(N)]
        P = sp.triu(sp.block_diag(blocks), format="csc")
        P.sort_indices()
        self.P = P
        self.nu = nu
        # where the values of each Q_k's upper triangle land in P.data
        iu = np.triu_indices(n)
        self.q_rows, self.q_cols = iu
        coo = P.tocoo()
        pos = {(r, c): i for i, (r, c) in enumerate(zip(coo.row, coo.col))}
        # tocoo of a csc keeps data order
        self.idx = np.array([[pos[(nu + k * n + r, nu + k * n + c)] for r, c in zip(*iu)] for k in range(N)])
        self.Px = P.data.copy()
        self.solver = osqp.OSQP()
        self.solver.setup(P=P, q=np.zeros(P.shape[0]), A=self.Acon, l=self.l, u=self.u, verbose=False,
                          eps_abs=1e-6, eps_rel=1e-6, polishing=True, warm_starting=True)  # fmt: skip
        self.q = np.zeros(P.shape[0])

    def solve(self, x0, mu, Q) -> np.ndarray:
        n, nu = self.n, self.nu
        Qk = Q[1:]
        self.Px[self.idx] = 2 * Qk[:, self.q_rows, self.q_cols]
        self.q[nu:] = -2 * np.einsum("kij,kj->ki", Qk, mu[1:]).ravel()
        self.l[:n] = self.u[:n] = -self.A @ x0
        self.solver.update(Px=self.Px, q=self.q, l=self.l, u=self.u)
        res = self.solver.solve(raise_error=False)
        return res.x[: self.m]


def record(system, ref, T: int, R: float, umax: float, steps: int) -> tuple[np.ndarray, float]:
    """The closed loop's states with DAQP (every row replays them) and the share of active bounds."""
    rec = MPC(system, T, R, u_min=-umax, u_max=umax, solver="daqp")
    xs, active = np.zeros((steps, 4)), []
    x = np.zeros(4)
    for t in range(steps):
        xs[t] = x
        res = rec.solve(t, x, ref)
        active.append(np.mean(np.abs(np.abs(res.plan_u) - umax) < 1e-6))
        x = system.A @ x + system.B @ res.u
    return xs, float(np.mean(active))


def backends_table(system, ref, xs, T: int, R: float, umax: float) -> None:
    steps = len(xs)
    idx = [np.minimum(np.arange(t, t + T), ref.T - 1) for t in range(steps)]
    peer_u = np.zeros((steps, 2))
    for _rep in range(2):  # second pass timed (first warms caches)
        peer = DirectOSQP(system, T, R, umax)
        peer_times = []
        for t in range(steps):
            t0 = time.perf_counter()
            peer_u[t] = peer.solve(xs[t], ref.mu[idx[t]], ref.Q[idx[t]])
            peer_times.append(time.perf_counter() - t0)
    peer_med = float(np.median(peer_times))
    cases = [
        ("daqp", True), ("daqp", False), ("osqp", False), ("osqp", True),
        ("proxqp", True), ("proxqp", False), ("hpipm", False), ("qpoases", True), ("conic:osqp", False),
    ]  # fmt: skip
    rows, U_ref = [], None
    for solver, condensed in cases:
        t0 = time.perf_counter()
        mpc = MPC(system, T, R, u_min=-umax, u_max=umax, solver=solver, condensed=condensed)
        build = time.perf_counter() - t0
        for _rep in range(2):
            mpc.reset()
            res = [mpc.solve(t, xs[t], ref) for t in range(steps)]
        U = np.array([r.u for r in res])
        U_ref = U if U_ref is None else U_ref
        times = [r.solve_time for r in res]
        rows.append((f"{solver} {'condensed' if condensed else 'sparse'} (MPC.solve)", float(np.median(times)), peer_med,
                     f"QP only {1e3 * np.median([r.qp_time for r in res]):.3f} ms, max {1e3 * np.max(times):.2f} ms, "
                     f"iters {np.median([r.iterations for r in res]):.0f}, |u - daqp| {np.abs(U - U_ref).max():.1e}, build {build:.2f} s"))  # fmt: skip
    _bench.table(rows, f"MPC step, horizon {T}, 2-D double integrator, full 4x4 time-varying Q, |u| <= {umax}; "
                       f"median over {steps} warm-started steps; peer = direct OSQP on a scipy-built sparse QP")  # fmt: skip
    print(f"peer median {1e3 * peer_med:.3f} ms, |u_peer - u_daqp| {np.abs(peer_u - U_ref).max():.1e} (unscaled commands: worse conditioned)")


class BareDAQP:
    """The bare QP solve: ``daqp.solve`` on the matrices the MPC built, nothing else; warm:
    the working set of the previous solution shifted by one step (as the MPC does)."""

    def __init__(self, lw: np.ndarray, uw: np.ndarray, m: int) -> None:
        nu = lw.size
        self.n, self.A = nu, np.zeros((0, nu))
        self.bu, self.bl = np.clip(uw, -1e30, 1e30), np.clip(lw, -1e30, 1e30)
        step = np.minimum(np.arange(nu // m) + 1, nu // m - 1)  # command k <- k + 1, the last kept
        self.shift = (step[:, None] * m + np.arange(m)).ravel()
        self.lam = None

    def solve(self, P: np.ndarray, q: np.ndarray, warm: bool) -> np.ndarray:
        sense = np.zeros(self.n, dtype=np.int32)
        if warm and self.lam is not None:
            lam = self.lam[self.shift]
            sense[lam > 0] = 1
            sense[lam < 0] = 3  # active at the lower bound
        x, _, flag, info = daqp.solve(P, q, self.A, self.bu, self.bl, sense, primal_tol=1e-8)
        self.lam = np.asarray(info["lam"])
        return np.asarray(x)


def own_cost(system, ref, T: int, R: float, umax: float, steps: int, repeats: int) -> dict[str, float]:
    """Median over repeats of the per-step medians: MPC.solve, its QP call, bare DAQP cold and
    warm on the same QPs (``MPC.qp_matrices``: what the solver gets), interleaved against
    load changes."""
    mpc = MPC(system, T, R, u_min=-umax, u_max=umax, solver="daqp", condensed=True)
    xs, _ = record(system, ref, T, R, umax, steps)
    qps = [mpc.qp_matrices(t, xs[t], ref) for t in range(steps)]
    bare = BareDAQP(qps[0]["lw"], qps[0]["uw"], system.m)
    scale = qps[0]["u_scale"]
    out: dict[str, list[float]] = {"solve": [], "qp": [], "cold": [], "warm": []}
    err = 0.0
    for _rep in range(repeats):
        mpc.reset()
        res = [mpc.solve(t, xs[t], ref) for t in range(steps)]
        out["solve"].append(float(np.median([r.solve_time for r in res])))
        out["qp"].append(float(np.median([r.qp_time for r in res])))
        for mode in ("cold", "warm"):
            bare.lam, times = None, []
            for t, d in enumerate(qps):
                t0 = time.perf_counter()
                w = bare.solve(d["P"], d["q"], warm=mode == "warm")
                times.append(time.perf_counter() - t0)
                err = max(err, float(np.abs(w[: system.m] / scale - res[t].u).max()))
            out[mode].append(float(np.median(times)))
    med = {k: statistics.median(v) for k, v in out.items()}
    med["err"] = err
    return med


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--horizon", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-hands", action="store_true", help="skip the 6-D two-hand table")
    args = ap.parse_args()
    T, steps, R, umax = args.horizon, args.steps, 1e-3, 1.0
    system = Integrator(dim=2, order=2, dt=0.01)
    ref = make_reference(steps + 210)
    xs, active = record(system, ref, T, R, umax, steps)
    print(f"bounds active in the plans: {100 * active:.0f}% (mean over steps)", flush=True)
    backends_table(system, ref, xs, T, R, umax)

    rows = []
    horizons = sorted({10, 20, T, 100, 200})
    for H in horizons:
        print(f"  horizon {H} ...", flush=True)
        m = own_cost(system, ref, H, R, umax, steps if H <= 100 else steps // 2, args.repeats)
        data_share = (m["solve"] - m["qp"]) / m["qp"]
        note = (f"QP call {1e3 * m['qp']:.3f} ms (data, plan, checks +{100 * data_share:.0f} %), bare warm {1e3 * m['warm']:.3f} ms "
                f"({m['solve'] / m['warm']:.2f} x), |u - bare| {m['err']:.0e}")  # fmt: skip
        rows.append((f"horizon {H}: MPC.solve vs bare daqp.solve", m["solve"], m["cold"], note))
    _bench.table(rows, f"MPC.solve (DAQP condensed, warm) against the bare cold DAQP solve of the same QPs; median of "
                       f"{args.repeats} repeats of per-step medians (goal at horizon 50: ratio <= 1.3, 0.4 ms)")  # fmt: skip
    if not args.skip_hands:
        two_hands(args.horizon, dim=6)
        two_hands(args.horizon, dim=3)


def two_hands(T: int, steps: int = 40, dim: int = 6) -> None:
    """Hands in task space: a ``dim``-D double integrator (6: both hands in one QP, 3: one
    hand), full precision, |v| <= 0.3 and |a| <= 1, replanning every step. Reference row:
    our OSQP sparse."""
    system = Integrator(dim=dim, order=2, dt=0.01)
    n = 2 * dim
    rng = np.random.default_rng(1)
    Tr = steps + T + 10
    s = 1.1 * 0.01 * np.arange(Tr)
    mu = np.zeros((Tr, n))
    mu[:, :dim] = 0.3 * np.sin(s[:, None] + np.arange(dim))
    mu[:, dim:] = np.gradient(mu[:, :dim], 0.01, axis=0)
    L = rng.standard_normal((n, n)) * np.r_[np.ones(dim), 0.1 * np.ones(dim)][:, None]
    ref = oc.Reference(mu, 50 * (L @ L.T + np.diag(np.r_[np.ones(dim), 0.01 * np.ones(dim)])))
    lim = oc.control.integrator_limits(system, velocity=0.3, acceleration=1.0)
    results = {}
    for solver, condensed, opts in (("osqp", False, {}), ("osqp", False, {"eps_abs": 1e-4, "eps_rel": 1e-4, "polishing": False}),
                                    ("daqp", True, {}), ("proxqp", True, {}), ("hpipm", False, {})):  # fmt: skip
        t0 = time.perf_counter()
        mpc = MPC(system, T, 1e-3, solver=solver, condensed=condensed, solver_options=opts, **lim)
        build = time.perf_counter() - t0
        x = np.zeros(n)
        times, its = [], []
        for t in range(steps):
            res = mpc.solve(t, x, ref)
            times.append(res.solve_time)
            its.append(res.iterations)
            x = system.A @ x + system.B @ res.u
        label = f"{solver} {'condensed' if condensed else 'sparse'}" + (" eps 1e-4" if opts else "")
        results[label] = (float(np.median(times)), float(np.max(times)), float(np.median(its)), build, mpc.n_variables, mpc.n_rows)
    base = results["osqp sparse"][0]
    rows = [(k, v[0], base, f"max {1e3 * v[1]:.1f} ms, iters {v[2]:.0f}, build {v[3]:.1f} s, {v[4]} variables, {v[5]} rows")
            for k, v in results.items()]  # fmt: skip
    _bench.table(rows, f"Hands: {dim}-D double integrator, horizon {T}, full {n}x{n} Q, |v| <= 0.3, |a| <= 1; "
                       f"median over {steps} closed-loop steps; peer column = our osqp sparse")  # fmt: skip


if __name__ == "__main__":
    main()
