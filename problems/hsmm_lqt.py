"""Fig. 12 and 13: LQT with targets and full precisions from an HSMM on [x, dx] (the 2-D
part of the main job)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
from scipy.stats import spearmanr

import occtrl as oc
from occtrl.options import Range
from occtrl.viz.plots import (
    plot_activation,
    plot_durations,
    plot_hsmm_lqt,
    plot_stepwise_reference,
    plot_transition_graph,
    plt,
    save_figure,
    state_colors,
)

from ._domains import N_LASA_DEMOS, POSITIVE, SEED, SHAPE

NAME = "hsmm_lqt"
DESCRIPTION = "Fig. 12/13: HSMM on [x, dx] -> step-wise Reference with full precisions -> LQT from perturbed starts"


def _figure_12(out_dir: Path, demos: oc.data.Demos, hsmm: oc.models.HSMM, ref: oc.Reference, xs: np.ndarray, dt: float, title: str) -> None:
    """Fig. 12: demos, states and reproductions; transitions, durations, activation, and
    the step-wise reference over time."""
    n_states, T = len(hsmm.means_), len(ref.mu)
    colors = state_colors(n_states)
    t = np.arange(T) * dt
    act = hsmm.activation(T)
    fig = plt.figure(figsize=(14, 10))
    gs = fig.add_gridspec(3, 3, height_ratios=[1.6, 0.8, 0.8], hspace=0.45, wspace=0.3)
    ax = fig.add_subplot(gs[0, 0:2])
    plot_hsmm_lqt(ax, demos, hsmm, xs, colors=colors)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    sub = gs[0, 2].subgridspec(2, 1, hspace=0.35)
    plot_transition_graph(fig.add_subplot(sub[0]), hsmm.transmat_, colors)
    axd = fig.add_subplot(sub[1])
    plot_durations(axd, hsmm.duration_pmf_, dt, colors)
    axd.set_title("lognormal state durations", fontsize=9)
    axd.grid(alpha=0.3)
    axa = fig.add_subplot(gs[1, :])
    plot_activation(axa, t, act, colors)
    axa.set_title("state activation over the horizon (forward variable without observations)", fontsize=9)
    sub = gs[2, :].subgridspec(1, 2, wspace=0.2)
    cut = np.flatnonzero(np.diff(ref.states)) + 1
    for j in range(2):
        ax = fig.add_subplot(sub[j])
        plot_stepwise_reference(ax, t, ref.mu[:, j], np.zeros(T), ref.states, colors)
        for a, b in zip(np.r_[0, cut], np.r_[cut, T]):  # the colored blocks of the states
            ax.axvspan(t[a], t[b - 1] + dt, color=colors[ref.states[a]], alpha=0.25, lw=0)
        for d in demos:
            ax.plot(t, d.x[:, j], color="0.6", lw=1)
        for x in xs:
            ax.plot(t, x[:, j], color="tab:red", lw=1.2)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"x{j + 1} [mm]")
    fig.suptitle("LQT with the target sequence and precisions of an HSMM (step-wise states, smooth tracking)", fontsize=12, y=0.94)
    save_figure(fig, out_dir / "hsmm_lqt.png")



def _figure_13(
    out_dir: Path, ref: oc.Reference, sol: oc.control.LQTSolution, mean_start: np.ndarray, dt: float, tight: int, loose: int, gain_ratio: float
) -> None:
    """Fig. 13: the precisions as shaded areas around the step-wise reference, LQT from two starts."""
    T = len(ref.mu)
    colors = state_colors(int(ref.states.max()) + 1)
    t = np.arange(T) * dt
    cov = ref.covariances()
    two = np.array([[*(mean_start + [6.0, -6.0]), 0.0, 0.0], [*(mean_start + [-6.0, 6.0]), 0.0, 0.0]])
    x2, _ = sol.rollout(two)
    fig, axes = plt.subplots(2, 1, figsize=(12, 6.5), sharex=True)
    for j, ax in enumerate(axes):
        plot_stepwise_reference(ax, t, ref.mu[:, j], np.sqrt(cov[:, j, j]), ref.states, colors, n_std=1.0)
        for x, c in zip(x2, ("tab:red", "tab:green")):
            ax.plot(t, x[:, j], color=c, lw=1.8)
            ax.plot(t[0], x[0, j], "o", color=c, ms=7)
        ax.set_ylabel(f"x{j + 1} [mm]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(
        f"step-wise HSMM reference (black), 1 s.d. of each state (shaded); LQT from two starts\n"
        f"position feedback gain in the tightest state ({tight + 1}) is {gain_ratio:.1f}x that of the loosest ({loose + 1})",
        fontsize=10,
    )
    save_figure(fig, out_dir / "hsmm_lqt_precision.png")


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    n_demos: Annotated[int, N_LASA_DEMOS] = 5,
    n_states: Annotated[int, Range(1, 30)] = 7,
    T: Annotated[int, Range(20, 2000)] = 200,
    R: Annotated[float, POSITIVE] = 1e-4,
    n_repro: Annotated[int, Range(1, 50)] = 5,
    perturbation_mm: Annotated[float, Range(0.0, 100.0)] = 3.0,
    seed: Annotated[int, SEED] = 0,
) -> dict[str, Any]:
    """HSMM (lognormal durations, left-right) on ``[x, dx]`` of ``n_demos`` LASA demos
    resampled to ``T`` steps; its most likely state at each step (activation) gives the
    Reference (targets ``mu_s``, precisions ``Sigma_s^-1`` on positions and velocities);
    a double integrator (acceleration commands, mm/s^2) tracks it by recursive LQT with
    control weight ``R`` (s^4 / mm^2 relative to the precisions), from ``n_repro``
    starts perturbed by up to ``perturbation_mm`` around the demos' mean start, at rest.

    Args:
        shape: LASA shape.
        n_demos: number of LASA demonstrations used.
        n_states: HSMM states.
        T: steps per demo.
        R: LQT control weight.
        n_repro: reproductions from perturbed starts.
        perturbation_mm: largest start perturbation [mm].
        seed: random seed.
    """
    rng = np.random.default_rng(seed)
    demos = oc.data.lasa(shape)[:n_demos].resample(T)
    dt = float(demos[0].t[1] - demos[0].t[0])
    hsmm = oc.models.HSMM(n_states, duration="lognormal", random_state=seed).fit(demos.features(order=1))
    ref = hsmm.reference(T, dt=dt)
    system = oc.control.Integrator(dim=2, order=2, dt=dt)
    mean_start = np.mean([d.x[0] for d in demos], axis=0)
    sol = oc.control.lqt(system, ref, R=R, x0=np.r_[mean_start, 0.0, 0.0], method="recursive")
    starts = np.column_stack([mean_start + rng.uniform(-perturbation_mm, perturbation_mm, (n_repro, 2)), np.zeros((n_repro, 2))])
    xs, _ = sol.rollout(starts)  # the same feedback policy from every start
    batch = oc.control.lqt(system, ref, R=R, x0=starts[0], method="batch")  # a second algorithm

    demo_mean = np.mean([d.x for d in demos], axis=0)
    rmse = float(np.sqrt(np.mean(np.sum((sol.x[:, :2] - demo_mean) ** 2, axis=1))))
    spread = float(np.sqrt(np.mean(np.sum((np.stack([d.x for d in demos]) - demo_mean) ** 2, axis=2))))
    final = float(np.max(np.linalg.norm(xs[:, -1, :2] - demo_mean[-1], axis=1)))
    batch_err = float(np.max(np.abs(batch.x - xs[0])))
    # minimal intervention: the feedback on positions is stiffer in the state with the least
    # positional variance than in the one with the most
    pos_var = np.trace(hsmm.full_covariances_[:, :2, :2], axis1=1, axis2=2)
    tight, loose = int(np.argmin(pos_var)), int(np.argmax(pos_var))
    gain = np.linalg.norm(sol.K[:, :, :2], axis=(1, 2))  # (T-1,)
    s = ref.states[:-1]
    # per step: rank correlation of the positional precision and the positional gain
    q_pos = np.trace(ref.Q[:-1, :2, :2], axis1=1, axis2=2)
    rank_corr = float(spearmanr(q_pos, gain).correlation)
    gain_ratio = float(gain[s == tight].mean() / gain[s == loose].mean()) if (s == tight).any() and (s == loose).any() else float("nan")

    title = f"LASA {shape}: {n_demos} demos, HSMM with {n_states} states (1 s.d.), {n_repro} LQT reproductions from perturbed starts"
    _figure_12(out_dir, demos, hsmm, ref, xs, dt, title)
    _figure_13(out_dir, ref, sol, mean_start, dt, tight, loose, gain_ratio)
    ref.save(out_dir / "reference.npz")
    return {
        "reproduction_rmse_mm": rmse,
        "demo_spread_rmse_mm": spread,
        "final_error_max_mm": final,
        "recursive_vs_batch_max": batch_err,
        "gain_ratio_tight_loose": gain_ratio,
        "gain_precision_rank_correlation": rank_corr,
        "hsmm_iterations": int(hsmm.n_iter_),
    }
