"""
Non-finite pixels
=================

NaN and infinite values in images: found, counted, replaced (``read``'s ``nonfinite`` choice,
after ``oiiotool --fixnan``) or passed through a pixel function unchanged.

Public API: :data:`POLICIES`, :func:`has_nonfinite`, :func:`nonfinite_pixels`,
:func:`fix_nonfinite`, :func:`keep_nonfinite`.

Examples
--------
>>> import numpy as np
>>> rgb = np.array([[0.5, 0.5, 0.5], [np.inf, 0.0, 0.0]], np.float32)
>>> int(nonfinite_pixels(rgb).sum())
1
>>> keep_nonfinite(rgb, lambda x: x * 2).tolist()
[[1.0, 1.0, 1.0], [inf, 0.0, 0.0]]
"""

from __future__ import annotations

import numpy as np

__all__ = ["POLICIES", "fix_nonfinite", "has_nonfinite", "keep_nonfinite", "nonfinite_pixels"]

#: ``keep``: as stored; ``black``: every non-finite value becomes 0; ``error``: refuse the file.
POLICIES = ("keep", "black", "error")


def has_nonfinite(px: np.ndarray) -> bool:
    """Whether ``px`` holds a NaN or infinite value (two fast reductions: a NaN anywhere makes
    the minimum NaN, an infinity is the minimum or the maximum)."""
    return px.size > 0 and not (np.isfinite(px.min()) and np.isfinite(px.max()))


def nonfinite_pixels(px: np.ndarray) -> np.ndarray:
    """``(...)`` bool: the pixels of ``px`` ``(..., C)`` with a NaN or infinite channel."""
    if not has_nonfinite(px):
        return np.zeros(px.shape[:-1], bool)
    return ~np.isfinite(px).all(axis=-1)


def fix_nonfinite(px: np.ndarray) -> np.ndarray:
    """``px`` with NaN and infinite values set to 0 (oiiotool ``--fixnan black``); a new array."""
    return np.where(np.isfinite(px), px, np.float32(0)).astype(np.float32)


def keep_nonfinite(rgb: np.ndarray, function) -> np.ndarray:
    """``function(rgb)`` with the non-finite pixels left exactly as they are (bit for bit).

    ``function`` maps ``(..., 3)`` colour pixel by pixel; it sees those pixels as black, so that
    they cannot disturb it, and its results for them are replaced by the input pixels.
    """
    if not has_nonfinite(rgb):
        return function(rgb)
    bad = nonfinite_pixels(rgb)
    out = np.array(function(np.where(bad[..., None], np.float32(0), rgb)), np.float32)
    out[bad] = rgb[bad]
    return out
