"""The hue histogram's peak finder against scipy.signal.find_peaks (as the fit used it)."""

import numpy as np
import pytest
from scipy.signal import find_peaks as scipy_find_peaks

from trinodes.method.peaks import find_peaks


def _scipy(x):
    idx, props = scipy_find_peaks(x, prominence=0.0)
    return idx, props["prominences"]


def _signals():
    rng = np.random.default_rng(7)
    yield np.zeros(10)
    yield np.array([0.0, 1.0])
    yield np.array([0.0, 2.0, 1.0, 3.0, 3.0, 0.0, 1.0, 0.0])
    yield np.array([1.0, 1.0, 2.0, 2.0, 2.0, 2.0, 1.0, 5.0, 5.0])   # plateaus, even and at an end
    yield np.array([3.0, 1.0, 3.0, 1.0, 3.0])
    for _ in range(20):
        yield rng.random(rng.integers(3, 300))
        yield np.round(rng.random(200) * 4)                           # many flat tops
    # smoothed circular hue histograms, tiled three times as the fit does
    for seed in range(10):
        r = np.random.default_rng(seed)
        raw = np.bincount(r.integers(0, 720, 50), weights=r.random(50), minlength=720)
        kernel = np.exp(-0.5 * (np.minimum(np.arange(720), 720 - np.arange(720)) / 4.0) ** 2)
        smooth = np.fft.irfft(np.fft.rfft(raw) * np.fft.rfft(kernel / kernel.sum()), 720)
        yield np.tile(np.clip(smooth, 0.0, None), 3)


@pytest.mark.parametrize("x", list(_signals()))
def test_find_peaks_matches_scipy(x):
    idx, prom = find_peaks(x)
    ref_idx, ref_prom = _scipy(x)
    assert idx.tolist() == ref_idx.tolist()
    np.testing.assert_array_equal(prom, ref_prom)


def test_find_peaks_of_a_short_signal_is_empty():
    idx, prom = find_peaks([1.0, 2.0])
    assert idx.size == 0 and prom.size == 0
