"""Benchmark: LQT recursive and batch against straightforward reference implementations.

pbdlib (the chapter's code) is not on PyPI, so the peers are the textbook forms run in the
same process on the same data, labelled as such:

* peer recursive: the chapter's eq. (53)-(57) as written, a numpy loop with ``np.linalg.inv``;
* peer batch: eq. (48)-(50) with dense lifted matrices and an explicit dense inverse.

Problem: 2-D double integrator (state 4, control 2), dt = 0.01, random full 4 x 4 precisions
at every step, R = 1e-3 I. Run: ``python scripts/bench_lqt.py``.
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _bench  # noqa: E402,F401  (pins BLAS threads before numpy)

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from occtrl.control import Integrator, Reference, lqt  # noqa: E402
from occtrl.control import _riccati  # noqa: E402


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


def main() -> None:
    print(f"Riccati kernel: {'compiled C' if _riccati.kernel_available() else 'numpy fallback'}")
    system, ref, R, x0 = problem(200)
    ours_r = lqt(system, ref, R=R, x0=x0, method="recursive")
    ours_b = lqt(system, ref, R=R, x0=x0, method="batch")
    err = max(np.abs(peer_recursive(system, ref, R, x0) - ours_r.x).max(), np.abs(peer_batch(system, ref, R, x0) - ours_b.x).max())
    print(f"T=200: max |ours - peer| on states = {err:.2e}")
    rows = [
        ("recursive T=200 (goal <= 0.3 ms)", _bench.timeit(lambda: lqt(system, ref, R=R, x0=x0, method="recursive"), repeat=31, number=10),
         _bench.timeit(lambda: peer_recursive(system, ref, R, x0), repeat=7), "peer: eq. 53-57 numpy + inv"),
        ("recursive T=200, numpy loop (our fallback)", _bench.timeit(lambda: lqt(system, ref, R=R, x0=x0, backend="numpy"), repeat=7),
         _bench.timeit(lambda: peer_recursive(system, ref, R, x0), repeat=7), "peer: eq. 53-57 numpy + inv"),
        ("augmented T=200", _bench.timeit(lambda: lqt(system, ref, R=R, x0=x0, method="augmented"), repeat=31, number=10),
         _bench.timeit(lambda: peer_recursive(system, ref, R, x0), repeat=7), "peer: eq. 53-57 numpy + inv"),
        ("batch T=200 (goal <= 3 ms)", _bench.timeit(lambda: lqt(system, ref, R=R, x0=x0, method="batch"), repeat=31, number=5),
         _bench.timeit(lambda: peer_batch(system, ref, R, x0), repeat=5), "peer: eq. 50 dense inverse"),
    ]  # fmt: skip
    _bench.table(rows, "LQT, 2-D double integrator, full precisions (BLAS 1 thread)")
    rows = []
    for T in (100, 300, 1000, 3000, 10000):  # dense peer batch only up to T = 300
        system, ref, R, x0 = problem(T)
        rep = 15 if T <= 1000 else 5
        rec = _bench.timeit(lambda: lqt(system, ref, R=R, x0=x0, method="recursive"), repeat=rep)
        rows.append((f"recursive T={T}", rec, _bench.timeit(lambda: peer_recursive(system, ref, R, x0), repeat=3), "peer: numpy + inv"))
        bat = _bench.timeit(lambda: lqt(system, ref, R=R, x0=x0, method="batch"), repeat=rep)
        peer = _bench.timeit(lambda: peer_batch(system, ref, R, x0), repeat=3) if T <= 300 else float("nan")
        rows.append((f"batch T={T}", bat, peer, "peer: dense eq. 50" if T <= 300 else "peer skipped: dense O(T^2) memory"))
    _bench.table(rows, "Scaling with the horizon T (ours is O(T) for both methods)")


if __name__ == "__main__":
    main()
