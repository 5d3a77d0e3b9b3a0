"""Figures drawn only by problems (ILC-DMP, priority weights and recognition): they compose
the problems' own results, so they live here rather than in :mod:`occtrl.viz.plots`."""

from __future__ import annotations

from typing import Any

import numpy as np

from occtrl.viz.plots import plt


def plot_ilc_dmp(t: np.ndarray, nominal: np.ndarray, paths: list[np.ndarray], rms: list[float],
                 coupling: np.ndarray) -> Any:
    """Figure of an ILC-modulated DMP: 2-D paths of the trials against the demonstrated one,
    RMS error per trial, learned coupling term over time.

    Args:
        t: time (T,) s; nominal: demonstrated path (T, 2); paths: executed path per trial
            (T, 2) each; rms: RMS error per trial (same units as the paths); coupling (T, D).
    """
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    ax = axes[0]
    ax.plot(*nominal.T, "k--", lw=2, label="demonstrated")
    n = len(paths)
    for i in sorted({0, 1, n // 3, n - 1}):
        ax.plot(*paths[i].T, color=plt.cm.viridis(i / max(n - 1, 1)), label=f"trial {i}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", "datalim")
    ax.legend(fontsize=8)
    ax.set_title("executed paths under an unknown repeating force")
    ax = axes[1]
    ax.semilogy(range(n), rms, "o-")
    ax.set_xlabel("trial")
    ax.set_ylabel("RMS position error [m]")
    ax.set_title(f"{rms[0] / rms[-1]:.1f}x lower after {n - 1} trials")
    ax.grid(alpha=0.3, which="both")
    ax = axes[2]
    for d in range(coupling.shape[1]):
        ax.plot(t, coupling[:, d], label=f"c on {'xy'[d] if d < 2 else d}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"coupling term c(t) [m] (enters as $\tau^2\ddot{x}$)")
    ax.set_title("learned DMP coupling")
    ax.legend(fontsize=8)
    return fig


def plot_priority_weights(learned: dict[str, np.ndarray], constants: dict[str, dict[str, np.ndarray]], ideal: np.ndarray, rollouts: list[int],
                          cost_of_mean: list[float], weights_a: np.ndarray, weights_b: np.ndarray) -> Any:
    """Figure of a learned priority profile: alpha(t) against the ideal switch, task errors
    over time (learned vs constant priorities), learning curve.

    Args:
        learned: rollout dict with ``alpha``, ``e_a``, ``e_b`` (T,); constants: label -> such a
            dict; ideal: ideal priority (T,); rollouts, cost_of_mean: the learning curve;
            weights_a, weights_b: (T,) when each task's error is scored.
    """
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    T = ideal.size
    k = np.arange(T)
    ax = axes[0]
    ax.step(k, ideal, "k--", where="mid", label="ideal switch")
    ax.plot(k, learned["alpha"], "tab:red", lw=2, label="learned alpha(t)")
    ax.fill_between(k, 0, 1, where=weights_a > 0, color="tab:blue", alpha=0.15, label="A scored")
    ax.fill_between(k, 0, 1, where=weights_b > 0, color="tab:green", alpha=0.15, label="B scored")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("step")
    ax.set_ylabel("priority of A over B")
    ax.legend(fontsize=8)
    ax.set_title("priority profile")
    ax = axes[1]
    ax.semilogy(k, learned["e_a"], "tab:blue", lw=2, label="A, learned")
    ax.semilogy(k, learned["e_b"], "tab:green", lw=2, label="B, learned")
    for (name, r), ls in zip(constants.items(), (":", "-.", "--")):
        ax.semilogy(k, r["e_a"], "tab:blue", ls=ls, lw=1, label=f"A, {name}")
        ax.semilogy(k, r["e_b"], "tab:green", ls=ls, lw=1, label=f"B, {name}")
    ax.set_xlabel("step")
    ax.set_ylabel("task error [m]")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("task errors")
    ax = axes[2]
    ax.semilogy(rollouts, cost_of_mean, "o-")
    ax.set_xlabel("rollouts")
    ax.set_ylabel("cost of the mean")
    ax.set_title("CMA-ES learning curve")
    for a in axes[1:]:
        a.grid(alpha=0.3, which="both")
    return fig


def plot_ilc_dmp_wall(t: np.ndarray, nominal: np.ndarray, commanded: list[np.ndarray], executed: list[np.ndarray],
                      force: list[np.ndarray], rms: list[float], wall_y: float, wall_force: float,
                      contact: np.ndarray) -> Any:
    """Figure of a force-coupled ILC-DMP against a wall: commanded and executed paths of the
    first and last trials, wall force over time against the desired one, RMS force error.

    Args:
        t: time (T,) s; nominal: demonstrated path (T, 2); commanded, executed: per trial (T, 2);
        force: wall force per trial (T,) N; rms: RMS force error per trial (N); wall_y: wall
        height; wall_force: desired force (N); contact: (T,) mask of the contact phase.
    """
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    ax = axes[0]
    ax.plot(*nominal.T, "k--", lw=1.5, label="demonstrated (= trial 0 command)")
    ax.axhline(wall_y, color="tab:brown", lw=3, alpha=0.6, label="wall")
    n = len(commanded)
    ax.plot(*executed[0].T, color="tab:blue", label="executed, trial 0")
    ax.plot(*commanded[-1].T, color="tab:red", ls=":", label=f"commanded, trial {n - 1}")
    ax.plot(*executed[-1].T, color="tab:red", label=f"executed, trial {n - 1}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7)
    ax.set_title("the primitive bends along the wall")
    ax = axes[1]
    ax.axhline(wall_force, color="k", ls="--", lw=1, label="desired")
    for i in sorted({0, 1, n - 1}):
        ax.plot(t, force[i], color=plt.cm.viridis(i / max(n - 1, 1)), label=f"trial {i}")
    ax.fill_between(t, ax.get_ylim()[0], 0, where=contact, color="tab:gray", alpha=0.1, label="contact phase")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("wall force on y [N]")
    ax.legend(fontsize=7)
    ax.set_title("contact force")
    ax = axes[2]
    ax.semilogy(range(n), rms, "o-")
    ax.set_xlabel("trial")
    ax.set_ylabel("RMS force error [N]")
    ax.set_title(f"{rms[0] / rms[-1]:.1f}x lower after {n - 1} trials")
    ax.grid(alpha=0.3, which="both")
    return fig


def plot_priority_recognition(names: list[str], true_order: list[int], results: dict, known: list[int] = ()) -> Any:
    """True and recovered hierarchies side by side, and the residual after each level.

    Args:
        names: candidate names; true_order: true levels (candidate indices), highest first;
        results: label (e.g. noise level) -> :class:`~occtrl.refine.PriorityRecognition`;
        known: candidates given as known top levels.
    """
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    ax = axes[0]
    cols = [("true", true_order, None)] + [(f"recovered\n(noise {k:g})", list(known) + r.order, r) for k, r in results.items()]
    for j, (_label, order, r) in enumerate(cols):
        for lvl, k in enumerate(order):
            color = "tab:gray" if k in known else plt.cm.tab10(k % 10)
            ax.add_patch(plt.Rectangle((j - 0.4, -lvl - 0.4), 0.8, 0.8, color=color, alpha=0.6))
            ax.text(j, -lvl, names[k], ha="center", va="center", fontsize=8)
            lk = lvl - len(known)
            if r is not None and 0 <= lk < len(r.tied) and r.tied[lk]:
                ax.text(j, -lvl - 0.3, "tied: " + ", ".join(names[t] for t in r.tied[lk]), ha="center",
                        va="center", fontsize=6, style="italic")
        if r is not None:
            rej = "\n".join(names[k] for k in r.rejected) or "-"
            ax.text(j, -len(order) - 0.2, f"rejected:\n{rej}", ha="center", va="top", fontsize=7, color="tab:red")
    ax.set_xticks(range(len(cols)), [c[0] for c in cols], fontsize=8)
    ax.set_yticks([-i for i in range(len(names))], [f"level {i}" for i in range(len(names))], fontsize=8)
    ax.set_xlim(-0.6, len(cols) - 0.4)
    ax.set_ylim(-len(names) - 0.6, 0.6)
    ax.set_title("task hierarchy: true and recovered")
    ax = axes[1]
    for k, r in results.items():
        ax.semilogy(range(len(r.residual)), np.maximum(r.residual, 1e-32), "o-", label=f"noise {k:g}")
    ax.set_xlabel("recognized levels (after the known ones)")
    ax.set_xticks(range(max(len(r.residual) for r in results.values())))
    ax.set_ylabel("unexplained motion energy")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("residual after cancelling each level")
    return fig
