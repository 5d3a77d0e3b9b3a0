"""Valid data, fitted models and saved files of the input catalogue's cases
(``scripts/_catalogue_cases.py``): small, fixed, rebuilt fresh for every case (the fitted
models once per worker process)."""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Callable
from typing import Any

import numpy as np

import occtrl as oc


def _t(T: int = 40) -> np.ndarray:
    return np.linspace(0.0, 1.0, T)


def _curve(m: int = 0, T: int = 40) -> np.ndarray:
    """A smooth 2-D demonstration (T, 2), demo ``m`` slightly shifted."""
    t = _t(T)
    return np.column_stack([np.sin(np.pi * t / 2) + 0.05 * m, np.cos(np.pi * t) * (1 + 0.1 * m)])


def _blobs() -> np.ndarray:
    """Two separated clusters (60, 2)."""
    rng = np.random.default_rng(0)
    return np.vstack([rng.normal(0, 0.3, (30, 2)), rng.normal(3, 0.3, (30, 2))])


def _tx(m: int = 0) -> np.ndarray:
    """[t, x1, x2] rows (40, 3) of a demo."""
    return np.column_stack([_t(), _curve(m)])


def _ds_demos(M: int = 3, T: int = 60) -> list[tuple[np.ndarray, np.ndarray]]:
    """Demonstrations of a point reaching the origin (t, x) pairs, x (T, 2)."""
    out = []
    t = np.linspace(0.0, 2.0, T)
    for m in range(M):
        x0 = np.array([-3.0 + 0.5 * m, 2.0 - 0.3 * m])
        s = np.exp(-3 * t)[:, None]
        out.append((t, x0 * s + 0.1 * np.column_stack([np.sin(3 * t), np.zeros(T)]) * s * (1 - s)))
    return out


def _as_demos(demos: Any) -> Any:
    """(t, x) pairs as :class:`~occtrl.data.Demos` (what the DS models take); anything
    else as it is."""
    if isinstance(demos, list) and demos and all(isinstance(d, tuple) for d in demos):
        return oc.data.Demos(demos)
    return demos


@functools.cache
def _fitted(kind: str) -> Any:
    """Fitted models shared by the cases of one worker (each call of the entry points
    under test must leave them as they are: they are compared too)."""
    m = oc.models
    fits: dict[str, Callable[[], Any]] = {
        "gmm": lambda: m.GMM(2, random_state=0).fit(np.vstack([_tx(0), _tx(1)])),
        "hmm": lambda: m.HMM(3, random_state=0).fit([_curve(0), _curve(1)]),
        "hsmm": lambda: m.HSMM(3, random_state=0).fit([_curve(0), _curve(1)]),
        "promp": lambda: m.ProMP(8).fit([_curve(0), _curve(1), _curve(2)]),
        "dmp": lambda: m.DMP(10).fit([(_t(), _curve(0))]),
        "pdmp": lambda: m.PeriodicDMP(10).fit([(_t(), np.column_stack([np.sin(2 * np.pi * _t())] * 2))], period=1.0),
        "gpr": lambda: m.GPR(optimize=False, noise=1e-2).fit(_t()[:, None], _curve(0)),
        "tgmm": lambda: m.TrajectoryGMM(3, n_derivatives=2, dt=1 / 39).fit([_curve(0), _curve(1)]),
        "tgauss": lambda: m.TrajectoryGaussian().fit([_curve(0), _curve(1), _curve(2)]),
        "tpgmm": lambda: m.TPGMM(2, random_state=0).fit([_tx(0), _tx(1)], [_frames(0), _frames(1)]),
        "gmrds": lambda: oc.ds.GMRDS(n_components=2, subsample=2).fit(_as_demos(_ds_demos())),
        "lwr": lambda: m.LWR(5).fit(_t(), _curve(0)),
        "tphsmm": lambda: m.TPHSMM(3, max_iter=10, random_state=0).fit([_tx(0), _tx(1)], [_frames(0), _frames(1)]),
        "lqt": lambda: oc.control.lqt(_system(), _reference(), 1e-2 * np.eye(2), np.zeros(4)),
    }
    return fits[kind]()


def _frames(m: int = 0) -> Any:
    A = np.stack([np.eye(3), np.eye(3)])
    b = np.array([[0.0, 0.0, 0.0], [0.0, 1.0 + 0.1 * m, -1.0]])
    return oc.models.Frames(A, b)


def _system() -> Any:
    return oc.control.Integrator(2, order=2, dt=0.05)


def _reference(T: int = 20, n: int = 4) -> Any:
    mu = np.zeros((T, n))
    mu[:, 0] = np.linspace(0, 1, T)
    Q = np.zeros((T, n, n))
    Q[:, 0, 0] = Q[:, 1, 1] = 1.0
    Q[-1] = np.eye(n) * 10
    return oc.Reference(mu, Q)


@functools.cache
def _arm() -> Any:
    return oc.robots.planar_arm(3)


@functools.cache
def _folder() -> str:
    """A temporary folder of this worker for the saved files of the loader cases."""
    return tempfile.mkdtemp(prefix="worker-", dir=os.environ.get("OCCTRL_CATALOGUE_TMP"))


def _saved(kind: str) -> str:
    """A valid file of ``kind`` (a fresh path per call: cases may rewrite it)."""
    path = tempfile.mktemp(dir=_folder(), suffix=".csv" if kind == "csv" else ".npz")
    if kind == "reference":
        _reference().save(path)
    elif kind == "demos":
        oc.data.Demos([(_t(), _curve(0)), (_t(), _curve(1))]).save(path)
    elif kind == "csv":
        np.savetxt(path, np.column_stack([_t(), _curve(0)]), delimiter=",", header="t,x,y", comments="")
    else:
        _fitted(kind).save(path)
    return path


def _write(path: str, data: bytes) -> str:
    with open(path, "wb") as fh:
        fh.write(data)
    return path


def _sibling(path: str, suffix: str) -> str:
    return tempfile.mktemp(dir=os.path.dirname(path) or _folder(), suffix=suffix)
