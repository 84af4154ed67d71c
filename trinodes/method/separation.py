"""
Near-coincident triangles
=========================

A fit asked for more triangles than the image has colour populations splits one population
between two vertices a few degrees apart: nearly the same triangle twice, which an edit of one of
them then tears apart. This module finds such pairs and merges them.

Two vertices are *coincident* when they are closer in hue than ``min_separation_deg`` (default
5°) **and** their triangles' colours overlap: the colours' chroma-weighted hue histogram (0.5°
bins as the fit's, smoothed by a circular Gaussian of 1°, half the fit's) has no valley
between the two hues, that is its lowest value on the arc between them is at least ``valley``
(default 0.5) times the lower of its values at the two hues. Two close vertices with a valley
between them (two narrow populations of nearly the same hue) are kept.

Merging drops, of the closest coincident pair, the vertex holding the smaller share of the
colours, refits from the remaining vertices (their radii and heights kept) and repeats until no
coincident pair is left.

Public API: :func:`coincident_pairs`, :func:`merge_coincident`, :data:`MIN_SEPARATION_DEG`.

Examples
--------
>>> import numpy as np
>>> from trinodes.method.fit import fit_structure
>>> rng = np.random.default_rng(0)
>>> hue = np.radians(rng.normal(20.0, 4.0, 4000))            # one orange population
>>> frame_u, frame_v = np.array([2, -1, -1]) / 6 ** 0.5, np.array([0, 1, -1]) / 2 ** 0.5
>>> rgb = 0.4 + 0.2 * (np.cos(hue)[:, None] * frame_u + np.sin(hue)[:, None] * frame_v)
>>> s = fit_structure(rgb.astype(np.float32), k=3)           # three vertices for one population
>>> [round(float(a), 1) for a in np.degrees(s.angles())]
[15.1, 19.9, 24.9]
>>> [p["pair"] for p in coincident_pairs(rgb, s)]
[[0, 1], [1, 2]]
>>> merged = merge_coincident(rgb, s)
>>> merged.k, [round(float(a), 1) for a in np.degrees(merged.angles())]
(2, [16.8, 23.3])
"""

from __future__ import annotations

import numpy as np

from .fit import _HUE_BINS, _smoothed_hue_histogram, _wrap, fit_structure
from .frame import AXIS_EPS
from .structure import Structure

__all__ = ["coincident_pairs", "merge_coincident", "MIN_SEPARATION_DEG"]

#: Default hue separation below which two vertices may be the same population.
MIN_SEPARATION_DEG = 5.0

_SIGMA_DEG = 1.0
_VALLEY = 0.5
_SAMPLES = 1 << 20  # pixels (taken at a fixed stride) enough for the hue histogram


def _hue_density(colors, weights, frame, min_chroma) -> np.ndarray:
    """The smoothed, chroma-weighted circular hue histogram of the colours (``_HUE_BINS`` bins)."""
    px = np.asarray(colors, dtype=np.float32).reshape(-1, 3)
    w = np.ones(len(px)) if weights is None else np.asarray(weights, np.float64).reshape(-1)
    stride = max(1, len(px) // _SAMPLES)
    px, w = px[::stride].astype(np.float64), w[::stride]
    ok = np.all(np.isfinite(px), axis=1) & np.isfinite(w) & (w > 0)
    theta, r, _ = frame.to_cylindrical(px[ok])
    rmin = max(min_chroma * frame.L, AXIS_EPS * frame.L)
    return _smoothed_hue_histogram(theta, w[ok] * np.minimum(1.0, r / rmin) * r, _SIGMA_DEG)


def _valley_ratio(density, a, b) -> float:
    """Lowest density on the shorter arc from hue ``a`` to ``b`` over the lower end value."""
    width = 2 * np.pi / _HUE_BINS
    ia, ib = (int(np.floor((x % (2 * np.pi)) / width)) % _HUE_BINS for x in (a, b))
    if _wrap(b - a) < 0:
        ia, ib = ib, ia
    arc = np.arange(ia, ia + (ib - ia) % _HUE_BINS + 1) % _HUE_BINS
    ends = min(density[ia], density[ib])
    return float(density[arc].min() / ends) if ends > 0 else 1.0


def coincident_pairs(colors, structure: Structure, weights=None,
                     min_separation_deg: float = MIN_SEPARATION_DEG, min_chroma: float = 0.02,
                     valley: float = _VALLEY) -> list:
    """The pairs of vertices of ``structure`` that describe one population of ``colors``.

    Parameters
    ----------
    colors : array_like, shape (N, 3) or (H, W, 3)
        The colours the structure was fitted to (linear RGB of its working space).
    structure : Structure
    weights : array_like, optional
        One weight per colour (a mask, or the cell weights of a histogram).
    min_separation_deg : float
        Only vertices closer in hue than this are candidates.
    min_chroma : float
        As for :func:`~trinodes.method.fit.fit_structure`: the chroma ramp of the weights.
    valley : float
        A pair is kept apart when the hue histogram dips below this fraction between them.

    Returns
    -------
    list of dict
        ``{"pair": [i, j], "separation_deg": float, "valley": float}``, closest pair first;
        empty when no two vertices are that close (the colours are then not read at all).
    """
    theta = structure.angles()
    gaps = np.degrees(np.abs(_wrap(theta[:, None] - theta[None, :])))
    close = [(float(gaps[i, j]), i, j) for i in range(structure.k)
             for j in range(i + 1, structure.k) if gaps[i, j] < min_separation_deg]
    if not close:
        return []
    density = _hue_density(colors, weights, structure.frame, min_chroma)
    pairs = []
    for gap, i, j in sorted(close):
        ratio = _valley_ratio(density, theta[i], theta[j])
        if ratio >= valley:
            pairs.append({"pair": [i, j], "separation_deg": round(gap, 3),
                          "valley": round(ratio, 3)})
    return pairs


def merge_coincident(colors, structure: Structure, weights=None,
                     min_separation_deg: float = MIN_SEPARATION_DEG, min_chroma: float = 0.02,
                     **fit_options) -> Structure:
    """``structure`` with its coincident vertices merged (see the module docstring).

    ``fit_options`` go to :func:`~trinodes.method.fit.fit_structure` for each refit. The result's
    ``meta["fit"]["coincident_merged"]`` lists what was merged: ``{"dropped", "kept",
    "separation_deg"}`` per step, in the indices of the structure at that step.
    """
    merged = []
    while structure.k > 1:
        pairs = coincident_pairs(colors, structure, weights, min_separation_deg, min_chroma)
        if not pairs:
            break
        i, j = pairs[0]["pair"]
        share = structure.meta.get("fit", {}).get("share") or [1.0] * structure.k
        drop, keep = (j, i) if share[j] <= share[i] else (i, j)
        merged.append({"dropped": drop, "kept": keep,
                       "separation_deg": pairs[0]["separation_deg"]})
        names = None if structure.names is None else \
            [n for m, n in enumerate(structure.names) if m != drop]
        init = Structure(structure.black, structure.white,
                         np.delete(structure.vertices, drop, axis=0), names=names,
                         meta={k: v for k, v in structure.meta.items() if k != "fit"},
                         working_space=structure.working_space)
        structure = fit_structure(colors, init=init, weights=weights, min_chroma=min_chroma,
                                  **fit_options)
    if merged:
        meta = dict(structure.meta)
        meta["fit"] = {**meta.get("fit", {}), "coincident_merged": merged}
        structure = structure.replace(meta=meta)
    return structure
