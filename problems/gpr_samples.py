"""Gaussian process regression with an RBF and a periodic kernel (chapter Fig. 7):
prior samples, posterior samples given a few data points, posterior mean ± 1 s.d."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.models.kernels import RBF, Constant, Periodic
from occtrl.options import Range
from occtrl.viz.plots import plt, save_figure

from ._domains import SEED

NAME = "gpr_samples"
DESCRIPTION = "GPR with RBF and periodic kernels: prior/posterior samples and posterior (Fig. 7)"


def run(
    out_dir: Path,
    n_samples: Annotated[int, Range(1, 50)] = 5,
    seed: Annotated[int, SEED] = 0,
) -> dict[str, Any]:
    """Prior and posterior samples of a GPR with an RBF and a periodic kernel, on eight
    noisy points of a sine wave (the right part of the input range is extrapolated).

    Args:
        n_samples: samples drawn from the prior and from each posterior.
        seed: random seed.
    """
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0.05, 0.6, 8))  # the right part is extrapolated
    y = np.sin(4 * np.pi * x) + 0.05 * rng.standard_normal(x.size)  # two periods on [0, 1]
    xs = np.linspace(0.0, 1.0, 200)
    kernels = {
        "RBF": Constant(1.0) * RBF(0.1),
        "periodic": Constant(1.0) * Periodic(1.0, 0.4, length_scale_bounds=(0.1, 10.0), period_bounds=(0.1, 1.0)),
    }
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True, sharey=True)
    metrics: dict[str, Any] = {}
    for row, (name, kernel) in zip(axes, kernels.items()):
        gpr = oc.models.GPR(kernel, noise=1e-3, n_restarts=3, random_state=seed)
        prior = gpr.sample_prior(xs, n=n_samples, random_state=seed)
        gpr.fit(x, y)
        post = gpr.sample_posterior(xs, n=n_samples, random_state=seed)
        mean, std = gpr.predict(xs, return_std=True)
        row[0].plot(xs, prior.T, lw=1)
        row[1].plot(xs, post.T, lw=1)
        row[1].plot(x, y, "o", color="tab:red", ms=5)
        row[2].fill_between(xs, mean - std, mean + std, color="tab:blue", alpha=0.25, lw=0)
        row[2].plot(xs, mean, color="tab:blue", lw=2)
        row[2].plot(x, y, "o", color="tab:red", ms=5)
        row[0].set_ylabel(f"{name} kernel\n" + r"output $x^{\mathcal{O}}$")
        for ax in row:
            ax.set_ylim(-3, 3)
        metrics[f"{name}_kernel"] = repr(gpr.kernel_)
        metrics[f"{name}_noise"] = gpr.noise_
        metrics[f"{name}_log_marginal_likelihood"] = gpr.log_marginal_likelihood_value_
        metrics[f"{name}_max_std_at_data"] = float(gpr.predict(x, return_std=True)[1].max())
    for ax, title in zip(axes[0], ("prior samples", "posterior samples", r"posterior mean $\pm$ 1 s.d.")):
        ax.set_title(title)
    for ax in axes[1]:
        ax.set_xlabel(r"input $x^{\mathcal{I}}$")
    fig.suptitle("Gaussian process regression (eq. 20-24)")
    save_figure(fig, out_dir / "gpr_samples.png")
    return metrics
