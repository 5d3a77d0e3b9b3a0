"""Persistence shared by the models (occtrl/models/base.py)."""

import numpy as np
import pytest

from occtrl.exceptions import DataFileError, InputError
from occtrl.models import DMP, GMM, HMM


def _fitted():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 30)
    return [GMM(2, random_state=0).fit(rng.normal(size=(40, 2))), HMM(2, random_state=0, max_iter=5).fit([rng.normal(size=(30, 2))]),
            DMP(8).fit([(t, np.column_stack([t, 1 - t**2]))])]


@pytest.mark.parametrize("model", _fitted(), ids=lambda m: type(m).__name__)
def test_load_rejects_non_finite_parameters_and_non_paths(model, tmp_path):
    # issue 15 (catalogue): a saved file whose parameters were NaN loaded as a model that
    # returned NaN everywhere; load(None) / load(3) gave numpy's "expected str, bytes or
    # os.PathLike"
    path = tmp_path / "m.npz"
    model.save(path)
    again = type(model).load(path)
    assert type(again) is type(model)
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    name = next(k for k, a in arrays.items() if k != "__meta__" and a.dtype.kind == "f" and a.size)
    arrays[name] = np.full_like(arrays[name], np.nan)
    np.savez(path, **arrays)
    with pytest.raises(DataFileError, match=f"non-finite values in '{name}'"):
        type(model).load(path)
    for bad in (None, 3, {"a": 1}):
        with pytest.raises(InputError, match="path: expected a file path"):
            type(model).load(bad)


def test_gmm_from_params_without_a_range_round_trips(tmp_path):
    # its NaN data range means "unknown" and is kept
    gmm = GMM.from_params(np.array([0.5, 0.5]), np.zeros((2, 2)), np.stack([np.eye(2)] * 2))
    gmm.save(tmp_path / "g.npz")
    back = GMM.load(tmp_path / "g.npz")
    assert np.isnan(back.data_min_).all() and np.allclose(back.means_, 0.0)
