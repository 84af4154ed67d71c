"""
Peaks of a 1-D signal
=====================

The local maxima of a short signal (the fit's hue histogram) and their topographic prominence,
as ``scipy.signal.find_peaks(x, prominence=0)`` finds them (tested against it), without importing
``scipy.signal`` (seconds at every process start).

Public API: :func:`find_peaks`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["find_peaks"]


def _local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``x``; a flat top counts once, at its middle (rounded
    down), and a maximum touching either end of ``x`` is not one."""
    starts = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))
    ends = np.concatenate([starts[1:], [x.size]]) - 1
    runs = x[starts]
    inner = np.arange(1, runs.size - 1)
    top = inner[(runs[inner - 1] < runs[inner]) & (runs[inner + 1] < runs[inner])]
    return (starts[top] + ends[top]) // 2


def find_peaks(x):
    """Local maxima of ``x`` and their prominences, in increasing index.

    The prominence of a peak is its height above the higher of the two lowest points between it
    and the nearest higher sample on either side (or the end of ``x``).

    Parameters
    ----------
    x : array_like, shape (n,)
        A finite signal.

    Returns
    -------
    peaks : ndarray of intp
        Indices of the peaks (a flat top at its middle), increasing.
    prominences : ndarray of float64
        The prominence of each peak.

    Examples
    --------
    >>> peaks, prom = find_peaks([0, 2, 1, 3, 3, 0, 1, 0])
    >>> peaks.tolist(), prom.tolist()
    ([1, 3, 6], [1.0, 3.0, 1.0])
    """
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    if x.size < 3:
        return np.zeros(0, np.intp), np.zeros(0)
    peaks = _local_maxima(x)
    prominences = np.empty(peaks.size)
    for n, p in enumerate(peaks):     # a few peaks of a short signal
        higher = np.flatnonzero(x[:p] > x[p])
        left = higher[-1] + 1 if higher.size else 0
        higher = np.flatnonzero(x[p + 1:] > x[p])
        right = p + 1 + higher[0] if higher.size else x.size
        prominences[n] = x[p] - max(x[left:p + 1].min(), x[p:right].min())
    return peaks.astype(np.intp), prominences
