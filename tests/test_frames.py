"""Task frames and the product of frame-local Gaussians (occtrl/models/frames.py)."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models import Frames, product_of_frames


def test_product_of_frames_of_one_identity_frame_is_the_local_gaussian_and_bad_input_is_named():
    # issue 15 (catalogue): a (K, D) mean gave "not enough values to unpack", an indefinite
    # covariance a raw LinAlgError
    frames = Frames(np.eye(2)[None], np.array([[1.0, -2.0]]))
    means = np.array([[[0.5, 0.5]]])
    cov = np.array([[[[2.0, 0.3], [0.3, 1.0]]]])
    mu, sigma = product_of_frames(means, cov, frames)
    np.testing.assert_allclose(mu, [[1.5, -1.5]], rtol=1e-12)  # A mu + b
    np.testing.assert_allclose(sigma, cov[:, 0], rtol=1e-12)
    for m, c in ((np.zeros((1, 2)), cov), (means, -cov), (np.full_like(means, np.nan), cov), ("abc", cov)):
        with pytest.raises(InputError, match="product_of_frames"):
            product_of_frames(m, c, frames)
    with pytest.raises(InputError, match="frames"):
        product_of_frames(means, cov, None)
