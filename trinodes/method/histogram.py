"""
Weighted colour histograms
==========================

The compact weighted point cloud the binned fit runs on (METHOD.md, "Fitting": a histogram bin
counts as its pixel count), and its pooled form for fits over strips (streaming) or over several
frames (shot modes).

Public API: :func:`color_histogram`, :class:`PooledHistogram`, :class:`Cloud`,
:data:`DEFAULT_BINS`, :data:`MAX_POOLED_POINTS`.

A pixel's weight is ``mask * min(1, r / (min_chroma L))``; pixels with a non-finite channel or
mask value, or a mask ``<= 0``, weigh nothing. The histogram's cells are those of a cylindrical
grid in the axis frame, hue x radius x height (default 720 x 32 x 32: hue cells of 0.5°; radius
and height cells even in ``sqrt(r)`` and ``sign(h) sqrt(|h|)``, so finer near the axis and in the
darks, over the ranges of a sample of at most 2**21 pixels, pixels outside falling in the edge
cells): each occupied cell sits at the weighted mean colour of its pixels and weighs the sum of
their weights. Two numba passes (plus the range sample) build it: the cell and weight of every
pixel (float32, branch-free, SIMD: a few ns a pixel), then the float64 sums of every cell in
pixel order, the cells split between threads (balanced on a sample); so the histogram is
bitwise the same whatever the thread count.
"""

from __future__ import annotations

import math

import numpy as np

from trinodes.errors import StructureError
from trinodes.method._kernels import (  # numba loads when a kernel first runs
    BLOCK,
    F0,
    F1,
    F32,
    JIT,
    JIT_EXACT,
    TWO_PI,
    const_tuple,
    frame_consts,
    frame_coords,
    njit,
    num_threads,
    point_coords,
    prange,
)
from trinodes.method.frame import Frame

__all__ = ["color_histogram", "PooledHistogram", "Cloud", "DEFAULT_BINS", "MAX_POOLED_POINTS"]

_RANGE_SAMPLES = 1 << 21  # pixels sampled for the histogram's radius and height range

#: Default detail of the binned fit's histogram: ``bins=n`` means ``n * 45 // 4`` hue cells and
#: ``n // 2`` radius and height cells, so 64 gives ``(720, 32, 32)`` (hue cells of 0.5°).
DEFAULT_BINS = 64

_MAX_CELLS = 1 << 24
_BALANCE_SAMPLES = 1 << 18  # pixels sampled to split the histogram's cells between threads

_JIT = JIT_EXACT

# --------------------------------------------------------------------------------------------
# numba kernels: per-pixel weights, data range, weighted colour histogram


# Kernels take the frame as one flat float64 array ``fp`` (black, u, v, a, L) and never slice
# arrays inside their parallel loops: each array view made there costs atomic reference counts.


@njit(inline="always", **_JIT)
def _cylinder(px, n, fp):
    """``(x, y, r, h)`` of pixel ``n`` in the frame ``fp`` (``x, y`` along ``u, v``)."""
    x, y, h = point_coords(px, n, fp)
    return x, y, np.sqrt(x * x + y * y), h


@njit(inline="always", **_JIT)
def _weight(m, r, h, inv_rmin):
    """``m * min(1, r / r_min)``; 0 for a non-finite pixel or mask (``inv_rmin=0``: no ramp).

    A non-finite channel always makes ``r`` or ``h`` non-finite (the frame is orthonormal).
    """
    if not (np.isfinite(r) and np.isfinite(h) and np.isfinite(m)) or m <= 0.0:
        return 0.0
    return m if inv_rmin == 0.0 else m * min(1.0, r * inv_rmin)


@njit(parallel=True, **_JIT)
def _weights_kernel(px, mask, has_mask, fp, inv_rmin, out):
    for n in prange(px.shape[0]):
        _, _, r, h = _cylinder(px, n, fp)
        out[n] = _weight(float(mask[n]) if has_mask else 1.0, r, h, inv_rmin)


@njit(parallel=True, **_JIT)
def _range_kernel(px, mask, has_mask, fp, inv_rmin, nchunks, stride):
    """Per-chunk largest ``r`` and range of ``h`` of every ``stride``-th pixel that weighs."""
    n_px = (px.shape[0] + stride - 1) // stride
    out = np.empty((nchunks, 3))  # r max, h min, h max
    step = (n_px + nchunks - 1) // nchunks
    for c in prange(nchunks):
        r_hi, h_lo, h_hi = 0.0, np.inf, -np.inf
        for m in range(c * step, min(n_px, (c + 1) * step)):
            n = m * stride
            _, _, r, h = _cylinder(px, n, fp)
            if _weight(float(mask[n]) if has_mask else 1.0, r, h, inv_rmin) > 0.0:
                r_hi = max(r_hi, r)
                h_lo = min(h_lo, h)
                h_hi = max(h_hi, h)
        out[c, 0] = r_hi
        out[c, 1] = h_lo
        out[c, 2] = h_hi
    return out


@njit(inline="always", **JIT)
def _cell_angle(x, y):
    """``atan2(y, x) mod 2 pi`` within 0.22°, monotonic (octant reduction, quadratic atan):
    where the hue cells are cut, branch-free float32."""
    ax = abs(x)
    ay = abs(y)
    hi = max(ax, ay)
    z = min(ax, ay) / max(hi, F32(1e-30))
    t = z * (F32(0.25 * np.pi) + F32(0.273) * (F1 - z))   # atan(z) on [0, 1], increasing
    t = F32(0.5 * np.pi) - t if ay > ax else t
    t = F32(np.pi) - t if x < F0 else t
    t = F32(TWO_PI) - t if y < F0 else t
    return t if hi > F0 else F0


@njit(inline="always", **JIT)
def _cell_one(c0, c1, c2, m, fs, g):
    """``(cell, weight)`` of one pixel, float32 and branch-free; ``(-1, 0)`` if it weighs
    nothing (non-finite, masked out, or on the axis with the chroma ramp)."""
    inv32, hue_scale, r_scale, h_lo, h_scale, n_hue, n_r, n_h, ir, ih = g
    x, y, h, _, _, _ = frame_coords(c0, c1, c2, fs)
    r = np.sqrt(x * x + y * y)
    w = m * min(F1, r * inv32) if inv32 > F0 else m
    ok = (r - r == F0) & (h - h == F0) & (m - m == F0) & (w > F0)   # finite, weighs
    ang = _cell_angle(x, y)
    i = min(max(ang * hue_scale, F0), n_hue - F1)
    j = min(np.sqrt(r) * r_scale, n_r - F1)
    sh = np.sqrt(abs(h))
    sh = -sh if h < F0 else sh
    k = min(max((sh - h_lo) * h_scale, F0), n_h - F1)
    i = i if ok else F0
    j = j if ok else F0
    k = k if ok else F0
    code = (np.int32(i) * ir + np.int32(j)) * ih + np.int32(k)
    return (code if ok else np.int32(-1)), (w if ok else F0)


@njit(**JIT)
def _cell_block(px, mask, has_mask, fs, inv_rmin, grid, cid, wts):
    """Cell and weight of a block of pixels (flat float32 ``px``), SIMD (the loops count from 0,
    so that no index can be negative)."""
    g = (F32(inv_rmin), F32(grid[0] / TWO_PI), F32(grid[3]), F32(grid[4]), F32(grid[5]),
         F32(grid[0]), F32(grid[1]), F32(grid[2]), np.int32(grid[1]), np.int32(grid[2]))
    if has_mask:            # two loops, so that neither has a branch
        for n in range(cid.shape[0]):
            cid[n], wts[n] = _cell_one(px[3 * n], px[3 * n + 1], px[3 * n + 2], mask[n], fs, g)
    else:
        for n in range(cid.shape[0]):
            cid[n], wts[n] = _cell_one(px[3 * n], px[3 * n + 1], px[3 * n + 2], F1, fs, g)


@njit(parallel=True, **JIT)
def _cell_kernel(px, mask, has_mask, fs, inv_rmin, grid, cid, wts):
    """Cell (-1: the pixel weighs nothing) and weight of every pixel into ``cid`` and ``wts``.

    ``grid`` is ``(n_hue, n_r, n_h, r_scale, h_lo, h_scale)``; radius and height cells are even
    in ``sqrt(r)`` and ``sign(h) sqrt(|h|)`` (finer in the darks and near the axis).
    """
    n_px = px.shape[0] // 3
    for b in prange((n_px + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        hi = min(n_px, lo + BLOCK)
        _cell_block(px[3 * lo:3 * hi], mask[lo:hi] if has_mask else mask, has_mask, fs,
                    inv_rmin, grid, cid[lo:hi], wts[lo:hi])


@njit(parallel=True, **_JIT)
def _sum_kernel(px, mask, has_mask, fp, inv_rmin, wts, cid, bounds, n_cells):
    """``sum w c`` and ``sum w`` of every cell, in pixel order: the same for any ``bounds``.

    Part ``p`` owns the cells ``[bounds[p], bounds[p + 1])`` (cut so that the parts hold about as
    many pixels of a sample) and scans every pixel in order, adding those of its cells; so each
    cell's sum is the same sequence of floating-point additions as a serial pass, whatever the
    thread count. A weight is the mask value, or, where the chroma ramp acts (the float32 weight
    differs from it), the ramp recomputed in float64.
    """
    acc = np.zeros((n_cells, 4))
    for p in prange(bounds.shape[0] - 1):
        lo, hi = bounds[p], bounds[p + 1]
        for n in range(cid.shape[0]):
            cell = cid[n]
            if cell >= lo and cell < hi:
                m = float(mask[n]) if has_mask else 1.0
                w = float(wts[n])
                if w != m:
                    _, _, r, h = _cylinder(px, n, fp)
                    w = _weight(m, r, h, inv_rmin)
                acc[cell, 0] += w * float(px[n, 0])
                acc[cell, 1] += w * float(px[n, 1])
                acc[cell, 2] += w * float(px[n, 2])
                acc[cell, 3] += w
    return acc


# --------------------------------------------------------------------------------------------
# inputs


class Cloud:
    """Weighted colours the fit runs on: ``points`` (M, 3) and ``weights`` (M,) > 0."""

    def __init__(self, points, weights):
        self.points = points
        self.weights = weights
        self._cylindrical = None

    @property
    def total(self):
        return float(self.weights.sum())

    def cylindrical(self, frame):
        """``(theta, r, h)`` of the points in ``frame`` (kept: the fit asks for them often)."""
        if self._cylindrical is None or self._cylindrical[0] is not frame:
            self._cylindrical = (frame, frame.to_cylindrical(self.points))
        return self._cylindrical[1]


def _flatten(colors, weights):
    """Pixels as a contiguous float32 ``(N, 3)`` array and the mask as float32 or None."""
    px = np.asarray(colors)
    if px.shape[-1:] != (3,) or px.ndim not in (2, 3):
        raise StructureError(f"colors: expected an (N, 3) or (H, W, 3) array, got shape {px.shape}")
    # float32 throughout (sums are float64): one compiled variant of every kernel
    px = np.ascontiguousarray(px.reshape(-1, 3), dtype=np.float32)
    if px.shape[0] == 0:
        raise StructureError("colors: image is empty, nothing to fit")
    if weights is None:
        return px, None
    mask = np.ascontiguousarray(np.asarray(weights, dtype=np.float32).reshape(-1))
    if mask.shape[0] != px.shape[0]:
        raise StructureError(f"weights: expected {px.shape[0]} values (one per pixel), "
                             f"got {mask.shape[0]}")
    return px, mask


def _kernel_args(px, mask, frame, min_chroma):
    r_min = min_chroma * frame.L
    inv_rmin = 1.0 / r_min if r_min > 0 else 0.0
    has_mask = mask is not None
    mask = mask if has_mask else np.zeros(1, np.float32)
    fp = np.concatenate([frame.black, frame.u, frame.v, frame.a, [frame.L]])
    return px, mask, has_mask, fp, inv_rmin


def _pixel_cloud(px, mask, frame, min_chroma):
    """Every pixel that weighs something."""
    args = _kernel_args(px, mask, frame, min_chroma)
    w = np.empty(px.shape[0])
    _weights_kernel(*args, w)
    keep = np.flatnonzero(w > 0)
    return Cloud(px[keep], w[keep])


def _bin_shape(bins):
    """``(hue, radius, height)`` cell counts from an int ``n`` (see DEFAULT_BINS) or a 3-tuple."""
    try:
        if np.ndim(bins) == 0:
            n = int(bins)
            shape = np.array([n * 45 // 4, n // 2, n // 2], dtype=np.int64)
        else:
            shape = np.array([int(b) for b in bins], dtype=np.int64).reshape(3)
    except (TypeError, ValueError):
        raise StructureError(f"bins: expected an int or 3 ints, got {bins!r}") from None
    if np.any(shape < 1):
        raise StructureError(f"bins: expected positive cell counts, got {bins!r}")
    if np.prod(shape) > _MAX_CELLS:
        raise StructureError(f"bins: {bins!r} gives {int(np.prod(shape))} cells, "
                             f"more than {_MAX_CELLS}")
    return shape


def _histogram_cloud(px, mask, frame, min_chroma, bins):
    """Weighted mean colour and total weight of every occupied cell of a cylindrical grid."""
    args = _kernel_args(px, mask, frame, min_chroma)
    shape = _bin_shape(bins)
    n_cells = int(np.prod(shape))
    # the thread count only splits the work: no sum depends on it (see _sum_kernel)
    nchunks = max(1, min(num_threads(), px.shape[0]))
    # the grid spans a sample of the pixels; the few outside fall in the edge cells
    stride = max(1, px.shape[0] // _RANGE_SAMPLES)
    rng = _range_kernel(*args, nchunks, stride)
    if stride > 1 and not rng[:, 2].max() >= rng[:, 1].min():
        rng = _range_kernel(*args, nchunks, 1)  # the sample missed every weighted pixel
    r_hi, h_lo, h_hi = rng[:, 0].max(), rng[:, 1].min(), rng[:, 2].max()
    if not h_hi >= h_lo:
        return Cloud(np.zeros((0, 3)), np.zeros(0))
    r_scale = shape[1] / math.sqrt(r_hi) if r_hi > 0 else 0.0
    h_lo, h_hi = (math.copysign(math.sqrt(abs(x)), x) for x in (h_lo, h_hi))
    h_scale = shape[2] / (h_hi - h_lo) if h_hi > h_lo else 0.0
    grid = np.array([shape[0], shape[1], shape[2], r_scale, h_lo, h_scale], dtype=np.float64)
    cid = np.empty(px.shape[0], dtype=np.int32)
    wts = np.empty(px.shape[0], dtype=np.float32)
    flat, mask32, has_mask, _, inv_rmin = args
    _cell_kernel(flat.reshape(-1), mask32, has_mask, const_tuple(frame_consts(frame)),
                 inv_rmin, const_tuple(grid), cid, wts)
    sample = cid[::max(1, px.shape[0] // _BALANCE_SAMPLES)]
    cum = np.cumsum(np.bincount(sample[sample >= 0], minlength=n_cells))
    cuts = np.searchsorted(cum, cum[-1] * np.arange(1, nchunks) / nchunks, side="right")
    bounds = np.concatenate([[0], cuts, [n_cells]]).astype(np.int64)
    acc = _sum_kernel(*args, wts, cid, bounds, n_cells)
    occupied = np.flatnonzero(acc[:, 3] > 0)
    cells = acc[occupied]
    means = np.ascontiguousarray(cells[:, :3] / cells[:, 3:], dtype=np.float32)
    return Cloud(means, cells[:, 3].copy())


def color_histogram(colors, black=(0.0, 0.0, 0.0), white=(1.0, 1.0, 1.0), weights=None,
                    min_chroma=0.02, bins=DEFAULT_BINS):
    """The weighted colour histogram the binned fit runs on.

    Parameters
    ----------
    colors : array_like, shape (N, 3) or (H, W, 3)
        Linear RGB; non-finite pixels are ignored.
    black, white
        The illuminant axis (for the chroma weight).
    weights : array_like, optional
        Mask, one value per pixel.
    min_chroma : float
        ``r_min / L`` of the chroma weight ``min(1, r / r_min)``.
    bins : int
        Cells per channel over the range of the weighted pixels.

    Returns
    -------
    means : ndarray of float32, shape (M, 3)
        Weighted mean colour of each occupied cell.
    weights : ndarray, shape (M,)
        Total pixel weight of each cell.

    Examples
    --------
    >>> means, w = color_histogram(np.array([[1, 0, 0], [1, 0, 0], [0, 0, 1]], np.float32))
    >>> means.tolist(), w.tolist()
    ([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [2.0, 1.0])
    """
    px, mask = _flatten(colors, weights)
    cloud = _histogram_cloud(px, mask, Frame.from_axis(black, white), min_chroma, bins)
    return cloud.points, cloud.weights



#: Histogram cells a :class:`PooledHistogram` holds before it re-bins them (bounded memory).
MAX_POOLED_POINTS = 2_000_000


class PooledHistogram:
    """The weighted colour histograms of several images (strips, frames), pooled.

    Each :meth:`add` applies the chroma weight once, per pixel, and bins the image; the pooled
    cells are re-binned (same grid size, no weight applied again) when they pass
    ``max_points``, which keeps memory bounded. ``binned=False`` (the exact fit) keeps every
    pixel instead. :meth:`cloud` gives what the fit runs on and the ``min_chroma`` to fit it
    with (0 for cells: their weight is already applied).

    Examples
    --------
    >>> pool = PooledHistogram(min_chroma=0.02)
    >>> pool.add(np.array([[1, 0, 0], [0, 0, 1]], np.float32))
    >>> pool.add(np.array([[1, 0, 0]], np.float32))
    >>> points, weights, min_chroma = pool.cloud()
    >>> points.tolist(), weights.tolist(), min_chroma
    ([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], [1.0, 1.0, 1.0], 0.0)
    """

    def __init__(self, black=(0.0, 0.0, 0.0), white=(1.0, 1.0, 1.0), min_chroma=0.02,
                 bins=DEFAULT_BINS, binned=True, max_points=MAX_POOLED_POINTS):
        self.black, self.white, self.min_chroma, self.bins = black, white, min_chroma, bins
        self.binned, self.max_points = binned, max_points
        self.points, self.weights, self.count = [], [], 0

    @property
    def empty(self) -> bool:
        """Whether nothing was added."""
        return not self.points

    def add(self, rgb, weights=None) -> None:
        """Pool the colours ``rgb`` (``(..., 3)``) with an optional mask (one value a pixel)."""
        rgb = np.asarray(rgb).reshape(-1, 3)
        flat = None if weights is None else np.asarray(weights, np.float32).reshape(-1)
        if not self.binned:  # the exact fit needs every pixel
            self.points.append(rgb)
            self.weights.append(flat)
            return
        points, w = color_histogram(rgb, self.black, self.white, weights=flat,
                                    min_chroma=self.min_chroma, bins=self.bins)
        self.points.append(points)
        self.weights.append(w)
        self.count += len(w)
        if self.count > self.max_points:
            points, w, _ = self.cloud()
            points, w = color_histogram(points, self.black, self.white, weights=w,
                                        min_chroma=0.0, bins=self.bins)
            self.points, self.weights, self.count = [points], [w], len(w)

    def cloud(self):
        """``(points, weights or None, min_chroma)``: the pooled colours, to fit with that
        ``min_chroma``."""
        if not self.points:
            return np.zeros((0, 3), np.float32), np.zeros(0), 0.0
        points = np.concatenate(self.points)
        if all(w is None for w in self.weights):
            return points, None, self.min_chroma
        weights = np.concatenate([np.ones(len(p), np.float32) if w is None else w
                                  for p, w in zip(self.points, self.weights, strict=False)])
        return points, weights, (0.0 if self.binned else self.min_chroma)
