"""The LASA benchmark of autonomous dynamical systems, as a sweep on any
``concurrent.futures.Executor`` (a process pool by default; ``dask.distributed``'s
``client.get_executor()`` to spread it over machines).

Protocol (per shape): demos 1-4 train, demos 5-7 test. Every rollout is explicit Euler at a
fixed step (``max_substeps=1``: what a fixed-rate controller does).

- velocity RMSE (mean over points of ``sqrt(mean over dimensions of squared error)``, mm/s)
  and cosine error on every sample of the test demos (``rmse``, ``cos``); the same on every
  second sample with ds-opt's zero-velocity rule (``rmse_pub``, ``cos_pub``: the published
  protocol, below);
- ``dtw`` (ours): DTW between each test demo and the reproduction from its start,
  integrated with the demo's time step until it enters the ``tol`` ball (at most ``horizon``
  times the demo's length) and resampled uniformly in time to the demo's number of samples
  (DTW compares shapes; a slow start must not count as a different shape); a reproduction
  that diverges (an unstable GMR-DS) is cut where it leaves the ball of 10 bounding-box
  diagonals around the target. Unit: mm, summed over the warping path (about 1000 pairs);
- ``dtw_pub``: ds-opt's DTWD (``evaluation-scripts/evaluate_SEDS.m``, the protocol of MATLAB
  SEDS's published 3954): demos subsampled by 2, reproductions from the 20th subsampled
  sample of each test demo, Euler with dt = 0.01 s until every velocity component of the
  three rollouts stays below 0.1 mm/s for 4 steps (at most 3000 steps), DTW (Quan Wang's,
  no window) against the whole subsampled test demo. Unit: mm summed over the warping path;
- swept error area between each test demo and the reproduction over the demo's duration
  (time-aligned samples, as the definition requires), mm^2;
- convergence: a rollout has converged when it has settled: inside the ``tol`` (1 mm) ball
  at the end of ``horizon`` times the demos' length and slower than ``speed_tol``
  (1 mm/s) there, integrated without freezing; from 12 starts offset 1-2 % of the
  bounding-box diagonal from the 7 demo starts and 36 starts at 5-6.25 % (``conv``), and
  from the 7 demo starts (``conv_demo``);
- fit time (wall clock of ``fit`` in the worker).
"""

from __future__ import annotations

import concurrent.futures as cf
import time
import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from ..data import lasa, lasa_names, multi_model_names
from ..exceptions import InputError
from ..progress import stage
from .clf_dm import CLFDM
from .diffeomorphic import DiffeomorphicDS
from .gmr_ds import GMRDS
from .metrics import cosine_error, dtw, perturbed_starts, swept_error_area, velocity_rmse
from .policy import Policy
from .seds import SEDS

#: name -> (class, default keyword arguments, label in tables)
METHODS: dict[str, tuple[type[Policy], dict[str, Any], str]] = {
    "gmr_ds": (GMRDS, {"n_components": 8, "reg": 1.0}, "GMR-DS"),
    "seds": (SEDS, {"n_components": "bic", "objective": "mse", "subsample": 4, "n_init": 5}, "SEDS"),
    "seds_ll": (SEDS, {"n_components": "bic", "objective": "likelihood", "subsample": 4, "n_init": 5}, "SEDS-lik"),
    "clf_dm": (CLFDM, {"n_components": 8, "reg": 10.0}, "CLF-DM"),
    "diffeo": (DiffeomorphicDS, {}, "Diffeo"),
}
DEFAULT_METHODS = ("gmr_ds", "seds", "clf_dm", "diffeo")
METRICS = ("rmse", "cos", "dtw", "dtw_pub", "sea", "conv", "conv_demo", "fit_s")


def single_pattern_names() -> list[str]:
    """The 26 single-pattern LASA shapes."""
    multi = set(multi_model_names())
    return [n for n in lasa_names() if n not in multi]


def make_policy(method: str, params: dict[str, Any] | None = None) -> Policy:
    """A fresh, unfitted policy of ``method`` with its benchmark defaults updated by ``params``."""
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; choose from {sorted(METHODS)}")
    cls, kw, _ = METHODS[method]
    return cls(**{**kw, **(params or {})})


EULER = {"method": "euler", "max_substeps": 1}


def evaluate(
    shape: str,
    method: str,
    params: dict[str, Any] | None = None,
    n_train: int = 4,
    horizon: float = 30.0,
    tol: float = 1.0,
    speed_tol: float = 1.0,
    seed: int = 0,
) -> dict[str, Any]:
    """Fit one method on one shape and compute the benchmark's metrics (one sweep task).

    Args:
        shape: LASA shape name.
        method: a key of :data:`METHODS`.
        params: keyword arguments overriding the method's defaults.
        n_train: the first ``n_train`` demos train, the next 3 test.
        horizon: convergence rollouts last ``horizon`` times the demos' number of samples.
        tol: convergence radius in mm.
        speed_tol: a settled rollout is slower than this at the end, mm/s.
        seed: seed of the perturbed starts.

    Returns:
        ``{"shape", "method", "rmse", "cos", "rmse_pub", "cos_pub", "dtw", "dtw_pub", "sea",
        "conv", "conv_demo", "n_conv", "n_starts", "fit_s", "K", "warnings"}`` (DTW and SEA
        are means over the test demos; K: the components used, when the method has them).
    """
    demos = lasa(shape)
    train, test = demos[:n_train], demos[n_train : n_train + 3]
    policy = make_policy(method, params)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        policy.fit(train)
        fit_s = time.perf_counter() - t0
    X, V = np.vstack([d.x for d in test]), np.vstack([d.derivative(1) for d in test])
    F = policy.f(X)
    Xp, Vp = np.vstack([d.x[::2] for d in test]), np.vstack([d.derivative(1)[::2] for d in test])
    Fp = policy.f(Xp)
    allx = np.vstack([d.x for d in demos])
    diag = float(np.linalg.norm(allx.max(0) - allx.min(0)))
    dtws, seas = zip(*(_reproduction_errors(policy, d, horizon, tol, diag) for d in test))
    starts = np.array([d.x[0] for d in demos])
    x0 = np.vstack([
        perturbed_starts(starts, 12, 0.01, 0.02, diag, seed),
        perturbed_starts(starts, 36, 0.05, 0.0625, diag, seed + 1),
        starts,
    ])
    dt = float(np.mean([d.duration / (d.T - 1) for d in demos]))
    conv = policy.settle(x0, dt, int(horizon * demos[0].T), tol=tol, speed_tol=speed_tol)[0]
    return {
        "shape": shape,
        "method": method,
        "rmse": velocity_rmse(F, V),
        "cos": cosine_error(F, V),
        "rmse_pub": velocity_rmse(Fp, Vp),
        "cos_pub": cosine_error(Fp, Vp, zero="agreeing"),
        "dtw": float(np.mean(dtws)),
        "dtw_pub": dtwd_published(policy, test),
        "sea": float(np.mean(seas)),
        "conv": float(conv[:48].mean()),
        "conv_demo": float(conv[48:].mean()),
        "n_conv": int(conv[:48].sum()),
        "n_starts": 48,
        "fit_s": fit_s,
        "K": int(getattr(policy, "n_components_", getattr(policy, "n_components", 0)) or 0),
        "warnings": sorted({f"{w.category.__name__}: {str(w.message)[:120]}" for w in caught}),
    }


def _reproduction_errors(policy: Policy, d: Any, horizon: float, tol: float, diag: float) -> tuple[float, float]:
    """Our DTW (uniformly resampled reproduction vs demo) and the swept error area of one test demo."""
    dt = d.duration / (d.T - 1)
    run = policy.rollout(d.x[0], dt, int(horizon * d.T), tol=tol, **EULER)
    path = run.path(0)
    far = np.flatnonzero(np.linalg.norm(path - policy.attractor, axis=1) > 10.0 * diag)
    if far.size:
        path = path[: max(int(far[0]), 2)]
    if len(path) >= d.T:
        rep_sea = path[: d.T]
    else:  # reached the target before the demo's end: it stays there
        rep_sea = np.vstack([path, np.repeat(path[-1:], d.T - len(path), axis=0)])
    s_old, s_new = np.linspace(0.0, 1.0, len(path)), np.linspace(0.0, 1.0, d.T)
    rep = np.column_stack([np.interp(s_new, s_old, path[:, k]) for k in range(path.shape[1])])
    return dtw(rep, d.x), swept_error_area(rep_sea, d.x)


def simulate_until_still(
    policy: Policy, x0: np.ndarray, dt: float = 0.01, i_max: int = 3000, tol: float = 0.1, radius: float = np.inf
) -> np.ndarray:
    """ds-opt's ``Simulation``: explicit Euler from all starts together, until every velocity
    component of every start has stayed below ``tol`` for 4 steps, or ``i_max - 2`` steps.

    A start farther than ``radius`` from the target (a diverging system) stops there (ds-opt
    would go on to infinity).

    Returns:
        positions (S, N0, D), all starts of the same length S.
    """
    xs, vs = [np.array(x0, dtype=float)], []
    i = 1
    while True:
        x = xs[-1]
        v = np.zeros_like(x)
        live = np.linalg.norm(x - policy.attractor, axis=1) <= radius
        if live.any():
            v[live] = policy.f(x[live])
        vs.append(v)
        xs.append(x + dt * v)
        if i > 3 and (np.all(np.abs(np.array(vs[-4:])) < tol) or i > i_max - 2):
            break
        i += 1
    return np.array(xs[:-1])  # ds-opt drops the last integrated point


def dtwd_published(policy: Policy, test: Sequence[Any]) -> float:
    """ds-opt's DTWD of MATLAB SEDS's published statistics (module docstring), mean over the
    test demos, in mm summed over the warping path."""
    sub = [d.x[::2] for d in test]
    allx = np.vstack(sub)
    sim = simulate_until_still(policy, np.array([x[19] for x in sub]), radius=10.0 * float(np.linalg.norm(allx.max(0) - allx.min(0))))
    return float(np.mean([dtw(sim[:, n], x) for n, x in enumerate(sub)]))


def _evaluate_task(args: tuple[str, str, dict[str, Any] | None, dict[str, Any]]) -> dict[str, Any]:
    shape, method, params, kw = args
    try:
        return evaluate(shape, method, params, **kw)
    except Exception as exc:  # a failing shape is reported, not fatal for the sweep
        return {"shape": shape, "method": method, "error": f"{type(exc).__name__}: {exc}"}


def run_benchmark(
    shapes: Sequence[str] | None = None,
    methods: Iterable[str] = DEFAULT_METHODS,
    params: dict[str, dict[str, Any]] | None = None,
    executor: cf.Executor | None = None,
    max_workers: int = 2,
    progress: bool = True,
    **kw: Any,
) -> list[dict[str, Any]]:
    """Run :func:`evaluate` for every (shape, method) on an executor.

    Args:
        shapes: LASA shapes (default: the 26 single-pattern ones and the 4 multi-model ones).
        methods: keys of :data:`METHODS`.
        params: per-method keyword overrides, e.g. ``{"seds": {"n_components": 6}}``.
        executor: any ``concurrent.futures.Executor`` (e.g. ``client.get_executor()``); by
            default a ``ProcessPoolExecutor(max_workers)`` created and shut down here.
        max_workers: size of the default process pool.
        progress: one line per finished task on stderr.
        **kw: passed to :func:`evaluate` (``horizon``, ``tol``, ``seed``, ``n_train``).

    Returns:
        One result dict per task, in (shape, method) order.
    """
    shapes = list(shapes) if shapes is not None else single_pattern_names() + multi_model_names()
    methods = list(methods)
    for m in methods:
        if m not in METHODS:
            raise InputError(f"unknown method {m!r}; choose from {sorted(METHODS)}")
    tasks = [(s, m, (params or {}).get(m), kw) for s in shapes for m in methods]
    own = executor is None
    ex = cf.ProcessPoolExecutor(max_workers=max_workers) if own else executor
    try:
        futures = {ex.submit(_evaluate_task, t): i for i, t in enumerate(tasks)}
        results: list[dict[str, Any] | None] = [None] * len(tasks)
        t0 = time.perf_counter()
        for n, fut in enumerate(cf.as_completed(futures), 1):
            r = fut.result()
            results[futures[fut]] = r
            what = f"error: {r['error'][:80]}" if "error" in r else f"RMSE {r['rmse']:.2f} mm/s, settled {r['n_conv']}/48"
            stage(f"LASA DS benchmark {n}/{len(tasks)} ({time.perf_counter() - t0:.0f} s): {r['shape']} {METHODS[r['method']][2]}: {what}",
                  progress)
    finally:
        if own:
            ex.shutdown()
    return [r for r in results if r is not None]


TITLES = {
    "rmse": "velocity RMSE [mm/s] (test)",
    "cos": "cosine error [-] (test)",
    "dtw": "DTW, ours [mm summed over the warping path, ~1000 pairs] (test, mean of 3)",
    "dtw_pub": "DTWD, ds-opt protocol of the published SEDS 3954 [mm summed over the warping path] (test, mean of 3)",
    "sea": "swept error area [mm^2] (test, mean of 3)",
    "conv": "settled: fraction of 48 perturbed starts inside 1 mm and slower than 1 mm/s at the end",
    "conv_demo": "settled from the 7 demo starts",
    "fit_s": "fit time [s]",
}
FORMATS = {"rmse": "{:9.2f}", "cos": "{:9.3f}", "dtw": "{:9.0f}", "dtw_pub": "{:9.0f}", "sea": "{:9.0f}", "conv": "{:9.3f}",
           "conv_demo": "{:9.3f}", "fit_s": "{:9.2f}"}


def format_tables(results: list[dict[str, Any]], methods: Sequence[str] | None = None) -> str:
    """Per-metric tables (rows: shapes and their mean; columns: methods), single-pattern
    shapes and multi-model shapes apart; the group titles count the shapes that ran."""
    methods = list(methods) if methods is not None else list(dict.fromkeys(r["method"] for r in results))
    by = {(r["shape"], r["method"]): r for r in results}
    multi = set(multi_model_names())
    ran = list(dict.fromkeys(r["shape"] for r in results))
    single = [s for s in ran if s not in multi]
    groups = [(f"{len(single)} single-pattern shape{'s' * (len(single) != 1)}", single),
              (f"{len(ran) - len(single)} multi-model shapes (reported apart)", [s for s in ran if s in multi])]
    out = []
    for gname, shapes in groups:
        if not shapes:
            continue
        for key in METRICS:
            out.append(f"\n{TITLES[key]} -- {gname}")
            out.append(f"{'shape':18s}" + "".join(f"{METHODS[m][2]:>10s}" for m in methods))
            cols: dict[str, list[float]] = {m: [] for m in methods}
            for s in shapes:
                row = f"{s:18s}"
                for m in methods:
                    r = by.get((s, m))
                    if r is None or "error" in r:
                        row += f"{'err':>10s}"
                    else:
                        row += " " + FORMATS[key].format(r[key])
                        cols[m].append(r[key])
                out.append(row)
            out.append(f"{'mean':18s}" + "".join(" " + FORMATS[key].format(np.mean(cols[m])) if cols[m] else f"{'-':>10s}" for m in methods))
    errors = [r for r in results if "error" in r]
    for r in errors:
        out.append(f"ERROR {r['shape']} {r['method']}: {r['error']}")
    return "\n".join(out)
