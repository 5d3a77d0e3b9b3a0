"""Shared figure helpers: what they draw matches what they are given."""

import numpy as np

from occtrl.viz.plots import (
    ellipse_points,
    plot_activation,
    plot_band,
    plot_hsmm_lqt,
    plot_matrix,
    plot_stepwise_reference,
    plot_transition_graph,
    plt,
    state_colors,
)


def test_ellipse_points_lie_on_the_mahalanobis_contour():
    cov = np.array([[4.0, 1.2], [1.2, 1.0]])
    pts = ellipse_points(np.array([1.0, -2.0]), cov, n_std=2.0)
    d = pts - [1.0, -2.0]
    m = np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d)
    assert np.allclose(m, 4.0)


def test_state_colors_distinct():
    c = state_colors(7)
    assert c.shape == (7, 4) and len({tuple(r) for r in c}) == 7


def test_stepwise_reference_one_block_per_segment():
    fig, ax = plt.subplots()
    states = np.array([0, 0, 1, 1, 1, 0, 2])
    mean = np.array([1.0, 1.0, 2.0, 2.0, 2.0, 1.0, 3.0])
    plot_stepwise_reference(ax, np.arange(7) * 0.1, mean, np.full(7, 0.5), states)
    assert len(ax.collections) == 4  # four runs of states: 0, 1, 0, 2
    ys = sorted(line.get_ydata()[0] for line in ax.lines)
    assert ys == [1.0, 1.0, 2.0, 3.0]
    plt.close(fig)


def test_band_and_activation_and_matrix():
    fig, axes = plt.subplots(1, 3)
    x = np.linspace(0, 1, 5)
    plot_band(axes[0], x, x, np.full(5, 0.1))
    path = axes[0].collections[0].get_paths()[0].vertices
    assert np.isclose(path[:, 1].max(), 1.1) and np.isclose(path[:, 1].min(), -0.1)
    plot_activation(axes[1], x, np.tile([0.25, 0.75], (5, 1)))
    assert len(axes[1].lines) == 2
    M = np.array([[0.0, -2.0], [1.0, 0.0]])
    plot_matrix(axes[2], M)
    img = axes[2].images[0].get_array()
    assert np.allclose(img, [[0.0, 1.0], [0.5, 0.0]])  # |M| / max |M|: zeros stay white
    plt.close(fig)


def test_hsmm_lqt_draws_given_things():
    class Model:
        means_ = np.array([[0.0, 0.0], [1.0, 1.0]])
        full_covariances_ = np.stack([np.eye(2) * 0.1] * 2)

    fig, axes = plt.subplots(1, 2)
    demos = [np.random.default_rng(0).normal(size=(10, 2))] * 3
    plot_hsmm_lqt(axes[0], demos, Model(), [np.zeros((10, 4))] * 2)
    assert len(axes[0].patches) == 2  # one ellipse per state
    red = [ln for ln in axes[0].lines if isinstance(ln.get_color(), str) and ln.get_color() == "tab:red"]
    assert len(red) == 4  # 2 paths + 2 starts
    plot_transition_graph(axes[1], np.array([[0.0, 1.0], [0.0, 1.0]]))
    assert len(axes[1].patches) == 1  # one arrow 1 -> 2, self-transitions omitted
    plt.close(fig)
