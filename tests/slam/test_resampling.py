"""The low-variance resampler (Algorithm 2)."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from mbot_lab.slam.resampling import low_variance_indices, low_variance_resample


@given(st.lists(st.floats(0.0, 10.0), min_size=1, max_size=200), st.integers(0, 2 ** 32 - 1))
def test_each_particle_is_copied_floor_or_ceil_of_n_times_its_weight(weights, seed):
    w = np.asarray(weights)
    if w.sum() <= 0:
        return
    idx = low_variance_indices(w, np.random.default_rng(seed))
    counts = np.bincount(idx, minlength=len(w))
    expected = len(w) * w / w.sum()
    assert len(idx) == len(w)
    assert np.all(counts >= np.floor(expected - 1e-9)) and np.all(counts <= np.ceil(expected + 1e-9))
    assert np.all(counts[w == 0] == 0)


def test_uniform_weights_keep_every_particle_once():
    particles = np.arange(30.0).reshape(10, 3)
    out = low_variance_resample(particles, np.full(10, 0.1), np.random.default_rng(0))
    assert np.array_equal(np.sort(out[:, 0]), particles[:, 0])


@pytest.mark.parametrize("bad", [[0.0, 0.0], [np.nan, 1.0], [-1.0, 2.0]])
def test_bad_weights_are_refused(bad):
    with pytest.raises(ValueError):
        low_variance_indices(np.array(bad), np.random.default_rng(0))
