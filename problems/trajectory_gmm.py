"""Fig. 9: trajectory-GMM, a GMM on [x, dx, ddx] learned from piecewise demonstrations,
retrieving a smooth trajectory distribution from a step-wise state sequence (eq. 32-36)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import scipy.sparse as sp

import occtrl as oc
from occtrl.models import TrajectoryGMM, dynamic_operator, trajectory_from_states
from occtrl.options import Range
from occtrl.viz.plots import plot_band, plot_gaussians, plot_matrix, plt, save_figure

from ._domains import N_LASA_DEMOS, SEED, SHAPE

NAME = "trajectory_gmm"
DESCRIPTION = "Fig. 9: trajectory-GMM from piecewise demos; step-wise states vs C = 3 retrieval with covariance"


def _figure(
    out_dir: Path, *, Phi_s: sp.csr_matrix, Sig_s: np.ndarray, T: int, Ws: np.ndarray, c3: np.ndarray, demos: oc.data.Demos, dt: float, full: np.ndarray,
    m3: TrajectoryGMM, n_demos: int, n_states: int, pieces: list[np.ndarray], shape: str, ss: np.ndarray, step: np.ndarray, x3: np.ndarray,
) -> None:
    """Fig. 9: the piecewise demos and GMM states, step-wise against C = 3 retrieval with its covariance, and the operators involved."""
    fig = plt.figure(figsize=(15, 9))
    gs = fig.add_gridspec(2, 4, height_ratios=[1.25, 1.0], wspace=0.3, hspace=0.3)
    ax = fig.add_subplot(gs[0, 0:2])
    for d in demos:
        ax.plot(d.x[:, 0], d.x[:, 1], color="0.85", lw=1)
    for i, p in enumerate(pieces):
        ax.plot(p[:, 0], p[:, 1], color="0.35", lw=1.4, label="demo pieces (used)" if i == 0 else None)
    plot_gaussians(ax, m3.gmm_.means_[:, :2], m3.gmm_.covariances_[:, :2, :2], color="tab:blue", alpha=0.25, label="states (x part, 1 s.d.)")
    ax.plot(step[:, 0], step[:, 1], "k.", ms=5, label="step-wise state means")
    for t in range(0, T, 8):
        plot_gaussians(ax, x3[t : t + 1], c3[t : t + 1] * 25.0, color="tab:red", alpha=0.12)
    ax.plot(x3[:, 0], x3[:, 1], color="tab:red", lw=2, label="C = 3 retrieval (ellipses: 5 s.d.)")
    ax.set_xlabel("x1 [mm]")
    ax.set_ylabel("x2 [mm]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="best")
    ax.set_title(f"LASA {shape}: {n_demos} partial, unaligned demos, K = {n_states}", fontsize=10)
    tt = np.arange(T) * dt
    for j in range(2):
        ax = fig.add_subplot(gs[0, 2 + j])
        ax.plot(tt, full[:, j], color="0.6", lw=1, label="demo 1 (complete)")
        ax.step(tt, step[:, j], where="post", color="k", lw=1.2, label="step-wise (C = 1)")
        plot_band(ax, tt, x3[:, j], 3.0 * np.sqrt(c3[:, j, j]), color="tab:red", label="C = 3 retrieval (3 s.d.)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"x{j + 1} [mm]")
        ax.grid(alpha=0.3)
        if j == 0:
            ax.legend(fontsize=8)
    mats = [(Phi_s, r"$\Phi$ (dynamic features)"), (Ws, r"$\Sigma_s^{-1}$ (state precisions)"),
            (Phi_s.T @ Ws @ Phi_s, r"$\Phi^T\Sigma_s^{-1}\Phi$ (banded)"), (Sig_s[0::2, 0::2], r"$\Sigma_x$, x1 entries (full)")]
    for j, (M, title) in enumerate(mats):
        plot_matrix(fig.add_subplot(gs[1, j]), M, f"{title}\n{M.shape[0]} x {M.shape[1]} (T = {len(ss)}, D = 2, C = 3)")
    fig.suptitle("Trajectory-GMM: GMM with dynamic features retrieves a trajectory distribution (eq. 36)", fontsize=12)
    save_figure(fig, out_dir / "trajectory_gmm.png")


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    n_demos: Annotated[int, N_LASA_DEMOS] = 5,
    n_states: Annotated[int, Range(2, 30)] = 8,
    T: Annotated[int, Range(20, 400)] = 200,
    seed: Annotated[int, SEED] = 0,
) -> dict[str, Any]:
    """Each of the ``n_demos`` LASA demos (resampled to ``T`` steps) is cut to a random piece
    covering 45-80 % of it, so the pieces are neither complete nor time-aligned. A GMM with
    ``n_states`` states on ``[x, dx, ddx]`` (C = 3) and one on ``x`` only (C = 1) are fitted
    on the pieces; the state sequence read from the first (complete) demo is turned into a
    trajectory by eq. 36.

    Args:
        shape: LASA shape.
        n_demos: number of LASA demonstrations used.
        n_states: states of the trajectory-GMM (at least 2: one state has no steps to smooth).
        T: steps per demo (the dense check solves a 6T x 6T system).
        seed: random seed.
    """
    rng = np.random.default_rng(seed)
    demos = oc.data.lasa(shape)[:n_demos].resample(T)
    dt = float(demos[0].t[1] - demos[0].t[0])
    pieces = []
    for d in demos:
        n = int(rng.uniform(0.45, 0.8) * T)
        a = int(rng.integers(0, T - n + 1))
        pieces.append(d.x[a : a + n])
    models = {C: TrajectoryGMM(n_states, n_derivatives=C, dt=dt, init="kmeans++", random_state=seed, reg=1e-4, max_iter=300).fit(pieces) for C in (1, 3)}
    m3 = models[3]
    full = demos[0].x
    states = m3.states_from_demo(full)
    step = m3.gmm_.means_[states, :2]  # step-wise reference: the states' position means
    x3, c3 = m3.trajectory(states)
    s1 = models[1].states_from_demo(full)
    x1, _ = models[1].trajectory(s1)

    # metrics: C = 1 gives the step-wise means (Phi = I); eq. 36 by banded Cholesky against a
    # dense solve with explicitly inverted covariances; smoothness; distance to the demo
    c1_err = float(np.max(np.abs(x1 - models[1].gmm_.means_[s1])))
    Phi = dynamic_operator(T, 2, 3, dt).toarray()
    P = np.linalg.inv(m3.gmm_.covariances_)[states]
    W = np.zeros((6 * T, 6 * T))
    for t in range(T):
        W[6 * t : 6 * t + 6, 6 * t : 6 * t + 6] = P[t]
    mu = m3.gmm_.means_[states].reshape(-1)
    x_dense = np.linalg.solve(Phi.T @ W @ Phi, Phi.T @ W @ mu).reshape(T, 2)
    dense_err = float(np.max(np.abs(x_dense - x3)))
    jump3 = float(np.max(np.linalg.norm(np.diff(x3, axis=0), axis=1)))
    jump_step = float(np.max(np.linalg.norm(np.diff(step, axis=0), axis=1)))
    rmse = float(np.sqrt(np.mean(np.sum((x3 - full) ** 2, axis=1))))

    # the involved matrices for a short trajectory (every 20th state of the sequence)
    Ts = 10
    ss = states[:: max(1, T // Ts)][:Ts]
    Phi_s = dynamic_operator(len(ss), 2, 3, dt)
    Ws = np.zeros((6 * len(ss), 6 * len(ss)))
    Ps = np.linalg.inv(m3.gmm_.covariances_)[ss]
    for t in range(len(ss)):
        Ws[6 * t : 6 * t + 6, 6 * t : 6 * t + 6] = Ps[t]
    _, _, Sig_s = trajectory_from_states(m3.gmm_.means_, m3.gmm_.covariances_, ss, dt, 3, full_covariance=True)
    density = float(np.mean(np.abs(Sig_s) > 1e-12 * np.abs(Sig_s).max()))

    _figure(
        out_dir, Phi_s=Phi_s, Sig_s=Sig_s, T=T, Ws=Ws, c3=c3, demos=demos, dt=dt, full=full, m3=m3, n_demos=n_demos, n_states=n_states, pieces=pieces,
        shape=shape, ss=ss, step=step, x3=x3,
    )
    np.savez(out_dir / "trajectory_gmm.npz", mean=x3, cov=c3, states=states)
    return {
        "c1_vs_stepwise_max_mm": c1_err,
        "eq36_vs_dense_max_mm": dense_err,
        "max_step_stepwise_mm": jump_step,
        "max_step_c3_mm": jump3,
        "smoothing_ratio": jump3 / jump_step,
        "retrieval_rmse_mm": rmse,
        "sigma_x_density": density,
    }
