"""Benchmark: LQT recursive and batch against straightforward reference implementations.

pbdlib (the chapter's code) is not on PyPI, so the peers are the textbook forms run in the
same process on the same data, labelled as such:

* peer recursive: the chapter's eq. (53)-(57) as written, a numpy loop with ``np.linalg.inv``;
* peer batch: eq. (48)-(50) with dense lifted matrices and an explicit dense inverse.

Ours: the recursive and augmented passes in square-root information form (C kernel, two
Householder reductions per step: more arithmetic than eq. 53 as written, accurate on stiff
problems where that form is not), the batch as a banded LU with iterative refinement.

Problem: 2-D double integrator (state 4, control 2), dt = 0.01, random full 4 x 4 precisions
at every step, R = 1e-3 I. Run: ``python scripts/bench_lqt.py``.
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _bench  # noqa: E402,F401  (pins BLAS threads before numpy)

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from occtrl.control import (  # noqa: E402
    Integrator,
    Reference,
    _riccati,  # noqa: E402
    lqt,
)


def problem(T: int, seed: int = 0) -> tuple[Integrator, Reference, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    L = rng.normal(size=(T, 4, 4))
    ref = Reference(rng.normal(size=(T, 4)), L @ np.swapaxes(L, 1, 2) + 1e-2 * np.eye(4))
    return Integrator(dim=2, order=2, dt=0.01), ref, 1e-3 * np.eye(2), rng.normal(size=4)


def peer_recursive(system: Integrator, ref: Reference, R: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Eq. (53)-(57) as printed, with explicit inverses (what a textbook port does)."""
    A, B, T = system.A, system.B, ref.T
    mu, Q = ref.mu, ref.Q
    P = [None] * T
    d = [None] * T
    P[-1], d[-1] = Q[-1], np.zeros(4)
    for t in range(T - 2, -1, -1):
        inv = np.linalg.inv(B.T @ P[t + 1] @ B + R)
        P[t] = Q[t] - A.T @ (P[t + 1] @ B @ inv @ B.T @ P[t + 1] - P[t + 1]) @ A
        d[t] = (A.T - A.T @ P[t + 1] @ B @ inv @ B.T) @ (P[t + 1] @ (A @ mu[t] - mu[t + 1]) + d[t + 1])
    x = np.empty((T, 4))
    x[0] = x0
    for t in range(T - 1):
        inv = np.linalg.inv(B.T @ P[t + 1] @ B + R)
        K = inv @ B.T @ P[t + 1] @ A
        f = -inv @ B.T @ (P[t + 1] @ (A @ mu[t] - mu[t + 1]) + d[t + 1])
        u = K @ (mu[t] - x[t]) + f
        x[t + 1] = A @ x[t] + B @ u
    return x


def peer_batch(system: Integrator, ref: Reference, R: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Eq. (48)-(50) with dense S^x, S^u and a dense inverse."""
    A, B, T, n, m = system.A, system.B, ref.T, 4, 2
    Sx = np.zeros((T * n, n))
    Su = np.zeros((T * n, (T - 1) * m))
    Sx[:n] = np.eye(n)
    for t in range(1, T):
        Sx[t * n : (t + 1) * n] = A @ Sx[(t - 1) * n : t * n]
        Su[t * n : (t + 1) * n] = A @ Su[(t - 1) * n : t * n]
        Su[t * n : (t + 1) * n, (t - 1) * m : t * m] = B
    Qs = np.zeros((T * n, T * n))
    for t in range(T):
        Qs[t * n : (t + 1) * n, t * n : (t + 1) * n] = ref.Q[t]
    Rs = np.kron(np.eye(T - 1), R)
    u = np.linalg.inv(Su.T @ Qs @ Su + Rs) @ Su.T @ Qs @ (ref.mu.reshape(-1) - Sx @ x0)
    return (Sx @ x0 + Su @ u).reshape(T, n)


def measure(ours, peer, repeat: int = 15, peer_repeat: int = 5, number: int = 1) -> tuple[float, float, str]:
    """Median times (the table) and the minima (the least disturbed run on a shared machine)."""
    t_ours, m_ours = _stats(ours, repeat, number)
    if peer is None:
        return t_ours, float("nan"), f"min {1e3 * m_ours:.3f} ms"
    t_peer, m_peer = _stats(peer, peer_repeat, 1)
    return t_ours, t_peer, f"min {1e3 * m_ours:.3f} / {1e3 * m_peer:.3f} ms"


def _stats(fn, repeat: int, number: int) -> tuple[float, float]:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times), min(times)


def main() -> None:
    print(f"Riccati kernel: {'compiled C' if _riccati.kernel_available() else 'numpy fallback'}")
    system, ref, R, x0 = problem(200)
    ours_r = lqt(system, ref, R=R, x0=x0, method="recursive")
    ours_b = lqt(system, ref, R=R, x0=x0, method="batch")
    err = max(
        np.abs(peer_recursive(system, ref, R, x0) - ours_r.x).max(), np.abs(peer_batch(system, ref, R, x0) - ours_b.x).max()
    )
    print(f"T=200: max |ours - peer| on states = {err:.2e}")
    run = lambda method, backend="auto": lambda: lqt(system, ref, R=R, x0=x0, method=method, backend=backend)  # noqa: E731
    p_rec = lambda: peer_recursive(system, ref, R, x0)  # noqa: E731
    p_bat = lambda: peer_batch(system, ref, R, x0)  # noqa: E731
    rows = []
    for case, ours, peer, rep, num, label in (
        ("recursive T=200 (goal <= 0.3 ms)", run("recursive"), p_rec, 201, 1, "peer: eq. 53-57, numpy + inv"),
        ("recursive T=200, numpy loop (our fallback)", run("recursive", "numpy"), p_rec, 7, 1, "peer: eq. 53-57, numpy + inv"),
        ("augmented T=200", run("augmented"), p_rec, 201, 1, "peer: eq. 53-57, numpy + inv"),
        ("batch T=200 (goal <= 3 ms)", run("batch"), p_bat, 101, 1, "peer: eq. 50, dense inverse"),
    ):
        t, tp, note = measure(ours, peer, rep, 5, num)
        rows.append((case, t, tp, f"{label}; {note}"))
    _bench.table(rows, "LQT, 2-D double integrator, full precisions (BLAS 1 thread); median, then min ours / peer")
    rows = []
    for T in (100, 300, 1000, 3000, 10000):  # the dense peer batch only up to T = 300
        print(f"  T = {T} ...", flush=True)
        system, ref, R, x0 = problem(T)
        rep = 31 if T <= 1000 else 7
        peer = lambda: peer_recursive(system, ref, R, x0)  # noqa: E731
        for method in ("recursive", "augmented"):
            t, tp, note = measure(run(method), peer, rep, 3)
            rows.append((f"{method} T={T}", t, tp, f"peer: eq. 53-57 numpy + inv; {note}"))
        t, tp, note = measure(run("batch"), (lambda: peer_batch(system, ref, R, x0)) if T <= 300 else None, rep, 3)
        rows.append((f"batch T={T}", t, tp, f"{'peer: dense eq. 50' if T <= 300 else 'no peer: dense O(T^2)'}; {note}"))
    _bench.table(rows, "Scaling with the horizon T (all of ours are O(T); medians of repeats, same run)")


if __name__ == "__main__":
    main()
