"""
Weighted colour histograms
==========================

The compact weighted point cloud the binned fit runs on (METHOD.md, "Fitting": a histogram bin
counts as its pixel count), and its pooled form for fits over strips (streaming) or over several
frames (shot modes).

Public API: :func:`color_histogram`, :class:`PooledHistogram`, :class:`Cloud`, :class:`Binned`,
:data:`DEFAULT_BINS`, :data:`POOLED_BINS`, :data:`MAX_POOLED_POINTS`.

A pixel's weight is ``mask * min(1, r / (min_chroma L))``; pixels with a non-finite channel or
mask value, or a mask ``<= 0``, weigh nothing. The histogram's cells are those of a cylindrical
grid in the axis frame, hue x radius x height (by default, :data:`DEFAULT_BINS`, chosen from a
sample of at most 2**16 pixels: 360 x 16 x 8 cells if at least 40 % of the sampled colours have
a 720 x 32 x 32 cell of their own, else 720 x 32 x 32; radius and height cells even in
``sqrt(r)`` and ``sign(h) sqrt(|h|)``, so finer near the axis and in the darks), over the ranges
of a sample of at most 2**18 pixels: each
occupied cell sits at the weighted mean colour of its pixels and weighs the sum of their
weights. One numba pass builds it (after the range sample): per block of pixels, the cell of
every pixel (float32, branch-free, SIMD), then the float64 sums of its cell, in pixel order,
into the sums of its chunk of pixels; the chunks (at most 8) are fixed by the image and grid
sizes and added in chunk order, so the histogram is bitwise the same whatever the thread count.
The same pass links each cell's pixels into a list per chunk (one int32 per pixel:
:class:`Binned`), so that the fit can split chosen cells back into their pixels by walking
their lists, without another pass over the image; the few pixels outside the sampled range
are set apart (the fit takes them as pixels; :func:`color_histogram` counts them in the edge
cells they are clamped to).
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
    fast_atan2,
    frame_consts,
    frame_coords,
    njit,
    num_threads,
    point_coords,
    prange,
)
from trinodes.method.frame import Frame

__all__ = ["color_histogram", "PooledHistogram", "Cloud", "Binned", "DEFAULT_BINS", "SPREAD_BINS",
           "CONCENTRATED_BINS", "POOLED_BINS", "MAX_POOLED_POINTS"]

_RANGE_SAMPLES = 1 << 18  # pixels sampled for the histogram's radius and height range
_SPREAD_SAMPLES = 1 << 16  # pixels sampled to tell spread colours from concentrated ones

#: Default detail of the binned fit's histogram: None, chosen from a sample of the pixels: if most
#: sampled pixels have a fine cell of their own (spread colours: noise, grain) the ``(hue, radius,
#: height)`` cells of :data:`SPREAD_BINS`, else (concentrated colours: most photographs) those of
#: :data:`CONCENTRATED_BINS`. ``bins=n`` means ``n * 45 // 4`` hue cells and ``n // 2`` radius and
#: height cells, so 64 gives ``(720, 32, 32)``.
DEFAULT_BINS = None
SPREAD_BINS = (360, 16, 8)
CONCENTRATED_BINS = (720, 32, 32)
_SPREAD = 0.4   # spread: at least this share of the sampled pixels have a fine cell of their own

#: Default detail of a :class:`PooledHistogram` (whose fit has no pixels to split cells into).
POOLED_BINS = 64

_MAX_CELLS = 1 << 24
_BIN_CHUNKS = 8         # most chunks of pixels summed apart (each with its own cell sums)
_BIN_BYTES = 32 << 20   # most memory for those sums
_BIN_CHUNK_MIN = 1 << 16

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
def _cell_one(c0, c1, c2, m, fs, g):
    """``(code, weight)`` of one pixel, float32 and branch-free: ``code`` is its cell, ``-2 - cell``
    if it lies outside the grid's radius or height range (``cell`` is then the clamped edge
    cell), ``-1`` (weight 0) if it weighs nothing (non-finite, masked out, or on the axis with
    the chroma ramp)."""
    inv32, hue_scale, r_scale, h_lo, h_scale, n_hue, n_r, n_h, ir, ih = g
    x, y, h, _, _, _ = frame_coords(c0, c1, c2, fs)
    r = np.sqrt(x * x + y * y)
    w = m * min(F1, r * inv32) if inv32 > F0 else m
    ok = (r - r == F0) & (h - h == F0) & (m - m == F0) & (w > F0)   # finite, weighs
    ang = fast_atan2(y, x)
    ang = ang + F32(TWO_PI) if ang < F0 else ang
    i = min(max(ang * hue_scale, F0), n_hue - F1)
    j = np.sqrt(r) * r_scale
    sh = np.sqrt(abs(h))
    sh = -sh if h < F0 else sh
    k = (sh - h_lo) * h_scale
    inside = (j <= n_r) & (k >= F0) & (k <= n_h)   # (the range's ends: in the edge cells)
    j = min(j, n_r - F1)
    k = min(max(k, F0), n_h - F1)
    i = i if ok else F0
    j = j if ok else F0
    k = k if ok else F0
    code = (np.int32(i) * ir + np.int32(j)) * ih + np.int32(k)
    code = code if inside else np.int32(-2) - code
    return (code if ok else np.int32(-1)), (w if ok else F0)


@njit(inline="always", **JIT)
def _cell_consts(inv_rmin, grid):
    """The float32 constants :func:`_cell_one` takes, from the grid ``(n_hue, n_r, n_h,
    r_scale, h_lo, h_scale)``."""
    return (F32(inv_rmin), F32(grid[0] / TWO_PI), F32(grid[3]), F32(grid[4]), F32(grid[5]),
            F32(grid[0]), F32(grid[1]), F32(grid[2]), np.int32(grid[1]), np.int32(grid[2]))


@njit(**JIT)
def _cell_block(px, mask, has_mask, fs, inv_rmin, grid, cid, wts):
    """Codes and weights of a block of pixels (flat float32 ``px``), SIMD (the loops count from
    0, so that no index can be negative)."""
    g = _cell_consts(inv_rmin, grid)
    if has_mask:            # two loops, so that neither has a branch
        for n in range(cid.shape[0]):
            cid[n], wts[n] = _cell_one(px[3 * n], px[3 * n + 1], px[3 * n + 2], mask[n], fs, g)
    else:
        for n in range(cid.shape[0]):
            cid[n], wts[n] = _cell_one(px[3 * n], px[3 * n + 1], px[3 * n + 2], F1, fs, g)


@njit(parallel=True, **_JIT)
def _bin_kernel(px, flat, mask, has_mask, fs, fp, inv_rmin, grid, nxt, head, acc, count):
    """Per chunk ``c`` of pixels, ``sum w c`` and ``sum w`` of every cell into ``acc[c]``, its
    number of pixels into ``count[c]`` (pixels outside the grid's range into the last row), in
    pixel order, and its pixels as a list: ``head[c, cell]`` the last of them, ``nxt[n]`` the
    one before pixel ``n`` in its chunk and cell (-1: none).

    ``grid`` is ``(n_hue, n_r, n_h, r_scale, h_lo, h_scale)``. The chunks are fixed by the
    shape of ``acc`` (not by the thread count), so the sums are bitwise the same however many
    threads run them. A weight is the mask value, or, where the chroma ramp acts (the float32
    weight differs from it), the ramp recomputed in float64, as for the every-pixel fit.
    """
    n_px = nxt.shape[0]
    nchunks, n_cells = acc.shape[0], acc.shape[1] - 1
    n_blocks = (n_px + BLOCK - 1) // BLOCK
    step = (n_blocks + nchunks - 1) // nchunks
    for c in prange(nchunks):
        wts = np.empty(BLOCK, np.float32)
        codes = np.empty(BLOCK, np.int32)
        for b in range(c * step, min(n_blocks, (c + 1) * step)):
            lo = b * BLOCK
            hi = min(n_px, lo + BLOCK)
            _cell_block(flat[3 * lo:3 * hi], mask[lo:hi] if has_mask else mask, has_mask, fs,
                        inv_rmin, grid, codes[:hi - lo], wts)
            for n in range(lo, hi):
                code = codes[n - lo]
                if code == -1:
                    continue
                cell = code if code >= 0 else n_cells
                m = float(mask[n]) if has_mask else 1.0
                w = float(wts[n - lo])
                if w != m:
                    _, _, r, h = _cylinder(px, n, fp)
                    w = _weight(m, r, h, inv_rmin)
                acc[c, cell, 0] += w * float(px[n, 0])
                acc[c, cell, 1] += w * float(px[n, 1])
                acc[c, cell, 2] += w * float(px[n, 2])
                acc[c, cell, 3] += w
                count[c, cell] += 1
                nxt[n] = head[c, cell]
                head[c, cell] = n


@njit(parallel=True, **_JIT)
def _walk_kernel(head, nxt, cells, ends, pick):
    """The pixels of ``cells`` (cell numbers; the last row of ``head``: outside the grid) from
    their lists (see :func:`_bin_kernel`), cell by cell, chunk by chunk, in pixel order: those
    of cell ``i`` and chunk ``c`` end at ``ends[i, c]`` in ``pick``."""
    nchunks = head.shape[0]
    for i in prange(cells.shape[0]):
        # the chunks' lists walked side by side: their memory reads overlap (each is a miss)
        cursor = np.empty(nchunks, np.int64)
        at = np.empty(nchunks, np.int64)
        for c in range(nchunks):
            cursor[c] = head[c, cells[i]]
            at[c] = ends[i, c]
        live = True
        while live:
            live = False
            for c in range(nchunks):
                n = cursor[c]
                if n >= 0:
                    at[c] -= 1
                    pick[at[c]] = n
                    cursor[c] = nxt[n]
                    live = True


@njit(**JIT)
def _codes_kernel(flat, rows, mask, has_mask, fs, inv_rmin, grid, out):
    """The codes (see :func:`_cell_one`) of the pixels ``rows``, as :func:`_cell_block` makes
    them (the same options: the same rounding)."""
    g = _cell_consts(inv_rmin, grid)
    for i in range(rows.shape[0]):
        n = rows[i]
        m = mask[n] if has_mask else F1
        out[i] = _cell_one(flat[3 * n], flat[3 * n + 1], flat[3 * n + 2], m, fs, g)[0]


# --------------------------------------------------------------------------------------------
# inputs


class Cloud:
    """Weighted colours the fit runs on: ``points`` (M, 3) and ``weights`` (M,) >= 0 (0: a
    colour the assignment skips)."""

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


def _bin_chunks(n_px, n_cells):
    """Chunks of pixels the histogram is summed in (each with its own sums): from the sizes only,
    at most ``_BIN_CHUNKS`` and ``_BIN_BYTES`` of sums, at least ``_BIN_CHUNK_MIN`` pixels each."""
    by_memory = _BIN_BYTES // (32 * (n_cells + 1))
    return int(max(1, min(_BIN_CHUNKS, by_memory, n_px // _BIN_CHUNK_MIN)))


@njit(**_JIT)
def _spread_kernel(px, stride, fp, n_hue, n_r, n_h, occupied):
    """``(finite, occupied)``: of every ``stride``-th pixel, how many are finite, and how many
    cells they occupy (marked in ``occupied``) of an ``n_hue x n_r x n_h`` grid even in hue,
    ``sqrt(r)`` and ``sign(h) sqrt(|h|)`` over their range (see :func:`_spread`)."""
    ns = (px.shape[0] + stride - 1) // stride
    theta, sr, sh = np.empty(ns), np.empty(ns), np.empty(ns)
    count, sr_hi, sh_lo, sh_hi = 0, 0.0, np.inf, -np.inf
    for m in range(ns):
        x, y, h = point_coords(px, m * stride, fp)
        if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(h)):
            continue
        theta[count] = np.arctan2(y, x) % TWO_PI
        sr[count] = np.sqrt(np.sqrt(x * x + y * y))
        sh[count] = np.sqrt(abs(h)) if h >= 0.0 else -np.sqrt(abs(h))
        sr_hi = max(sr_hi, sr[count])
        sh_lo = min(sh_lo, sh[count])
        sh_hi = max(sh_hi, sh[count])
        count += 1
    r_scale = n_r / max(sr_hi, 1e-30)
    h_scale = n_h / max(sh_hi - sh_lo, 1e-30)
    cells = 0
    for m in range(count):
        i = min(int(theta[m] * (n_hue / TWO_PI)), n_hue - 1)
        j = min(int(sr[m] * r_scale), n_r - 1)
        k = min(int((sh[m] - sh_lo) * h_scale), n_h - 1)
        code = (i * n_r + j) * n_h + k
        if not occupied[code]:
            occupied[code] = True
            cells += 1
    return count, cells


def _spread(px, fp):
    """Whether at least ``_SPREAD`` of the finite colours of a sample of at most
    ``_SPREAD_SAMPLES`` pixels have a cell of their own in a ``CONCENTRATED_BINS`` grid over the
    sample's range (ranges as in :class:`Binned`); ``fp`` is the frame as the kernels take it."""
    n_hue, n_r, n_h = CONCENTRATED_BINS
    occupied = np.zeros(n_hue * n_r * n_h, np.bool_)
    count, cells = _spread_kernel(px, max(1, px.shape[0] // _SPREAD_SAMPLES), fp, n_hue, n_r,
                                  n_h, occupied)
    return count > 0 and cells >= _SPREAD * count


class Binned:
    """The cylindrical histogram of an image (see the module docstring), with the pixels of
    every cell kept as lists, so that chosen cells can be split back into their pixels (the
    refined fit).

    ``cells`` is the :class:`Cloud` of the occupied cells (mean colour, total weight), ``index``
    their cell numbers, ``sums`` their float64 ``sum w c, sum w``, ``counts`` their numbers of
    pixels; ``has_outside`` whether some
    pixel lies outside the grid's radius or height range (its weight is in no cell;
    :meth:`pixels` gives such pixels).
    """

    def __init__(self, px, mask, frame, min_chroma, bins):
        if px.shape[0] >= 1 << 31:   # (the lists of pixels hold int32 pixel numbers)
            raise StructureError(f"colors: {px.shape[0]} pixels, more than a histogram holds "
                                 f"(2**31 - 1)")
        args = _kernel_args(px, mask, frame, min_chroma)
        self._args, self.frame = args, frame
        _bin_shape(CONCENTRATED_BINS if bins is None else bins)   # bad bins: the error first
        # the grid spans a sample of the pixels (a little widened); the few outside are set apart
        nchunks = max(1, min(num_threads(), px.shape[0]))
        stride = max(1, px.shape[0] // _RANGE_SAMPLES)
        self.spread = _spread(px, args[3])
        if bins is None:
            bins = SPREAD_BINS if self.spread else CONCENTRATED_BINS
        self.shape = shape = _bin_shape(bins)
        n_cells = int(np.prod(shape))
        rng = _range_kernel(*args, nchunks, stride)
        if stride > 1 and not rng[:, 2].max() >= rng[:, 1].min():
            rng = _range_kernel(*args, nchunks, 1)  # the sample missed every weighted pixel
        r_hi, h_lo, h_hi = rng[:, 0].max(), rng[:, 1].min(), rng[:, 2].max()
        self.has_outside = False
        if not h_hi >= h_lo:  # nothing weighs
            self.nxt, self._head = np.zeros(0, np.int32), np.full((1, 1), -1, np.int32)
            self._count = np.zeros((1, 1), np.int64)
            self.index, self.sums = np.zeros(0, np.int64), np.zeros((0, 4))
            self.counts = np.zeros(0, np.int64)
            self.cells = Cloud(np.zeros((0, 3), np.float32), np.zeros(0))
            return
        r_scale = shape[1] / math.sqrt(r_hi) if r_hi > 0 else 0.0
        h_lo, h_hi = (math.copysign(math.sqrt(abs(x)), x) for x in (h_lo, h_hi))
        h_scale = shape[2] / (h_hi - h_lo) if h_hi > h_lo else 0.0
        self.grid = grid = np.array([shape[0], shape[1], shape[2], r_scale, h_lo, h_scale])
        px2, mask32, has_mask, fp, inv_rmin = args
        acc = np.zeros((_bin_chunks(px.shape[0], n_cells), n_cells + 1, 4))
        self._count = np.zeros(acc.shape[:2], np.int64)
        self.nxt = np.empty(px.shape[0], dtype=np.int32)   # (read only where a list leads)
        self._head = np.full(acc.shape[:2], -1, np.int32)
        self._consts = const_tuple(frame_consts(frame)), const_tuple(grid)
        _bin_kernel(px2, px2.reshape(-1), mask32, has_mask, self._consts[0], fp, inv_rmin,
                    self._consts[1], self.nxt, self._head, acc, self._count)
        sums = acc[0]
        for c in range(1, acc.shape[0]):  # a fixed order (numpy's own is not specified)
            sums += acc[c]
        self.has_outside = bool(sums[-1, 3] > 0)
        self.index = np.flatnonzero(sums[:-1, 3] > 0)
        self.counts = self._count.sum(axis=0)[self.index]
        self.sums = cells = sums[self.index]
        self.cells = Cloud(np.ascontiguousarray(cells[:, :3] / cells[:, 3:], dtype=np.float32),
                           cells[:, 3].copy())

    def whole(self):
        """:class:`Cloud` of the cells, those outside the grid's range counted in the edge cells
        they are clamped to."""
        if not self.has_outside:
            return self.cells
        px2, mask32, has_mask, fp, inv_rmin = self._args
        out, _ = self._walk(np.array([self._head.shape[1] - 1]))   # (in pixel order)
        w = np.empty(out.shape[0])
        _weights_kernel(np.take(px2, out, axis=0), mask32[out] if has_mask else mask32,
                        has_mask, fp, inv_rmin, w)
        codes = np.empty(out.shape[0], np.int32)
        _codes_kernel(px2.reshape(-1), out, mask32, has_mask, self._consts[0], inv_rmin,
                      self._consts[1], codes)
        cells = np.where(codes <= -2, -2 - codes, codes)   # (the edge cells they are clamped to)
        index = np.union1d(self.index, cells)
        sums = np.zeros((index.shape[0], 4))
        sums[np.searchsorted(index, self.index)] = self.sums
        at = np.searchsorted(index, cells)
        for col in range(3):  # np.add.at: in pixel order
            np.add.at(sums[:, col], at, w * px2[out, col])
        np.add.at(sums[:, 3], at, w)
        sums = sums[sums[:, 3] > 0]
        return Cloud(np.ascontiguousarray(sums[:, :3] / sums[:, 3:], dtype=np.float32),
                     sums[:, 3].copy())

    def pixels(self, split, outside):
        """The pixels of the occupied cells ``split`` (a boolean per cell of :attr:`cells`) and,
        if ``outside``, those outside the grid: a :class:`Cloud` (cell by cell, in pixel order
        within a cell) and the cell (row of :attr:`cells`, -1 outside the grid) of each, from
        the cells' lists of pixels (no pass over the image)."""
        rows = np.flatnonzero(split)
        if outside:
            rows = np.append(rows, self.index.shape[0])   # the last: outside the grid
        pick, count = self._walk(np.append(self.index, self._head.shape[1] - 1)[rows])
        px2, mask32, has_mask, fp, inv_rmin = self._args
        points = np.take(px2, pick, axis=0)   # (several times faster than px2[pick])
        weights = np.empty(pick.shape[0])
        _weights_kernel(points, mask32[pick] if has_mask else mask32, has_mask, fp, inv_rmin,
                        weights)
        owner = np.repeat(np.where(rows < self.index.shape[0], rows, -1), count)
        keep = np.flatnonzero(weights > 0)   # (where the float32 weight and the float64 differ)
        return Cloud(np.take(points, keep, axis=0), weights[keep]), owner[keep]

    def _walk(self, cells):
        """The pixels of the cells ``cells`` (cell numbers; ``n_cells``: outside the grid),
        cell by cell, chunk by chunk, in pixel order, and the number of each cell's."""
        count = self._count[:, cells].T   # (cells, chunks)
        ends = np.cumsum(count.ravel()).reshape(count.shape)
        pick = np.empty(int(count.sum()), np.int32)
        if pick.shape[0]:
            _walk_kernel(self._head, self.nxt, cells.astype(np.int64), ends, pick)
        return pick, count.sum(axis=1)

    def corners(self):
        """The corners of every occupied cell: ``(points, at)``, ``points`` (float32, ``(P, 3)``)
        the distinct corners in colour space and ``at`` (``(cells, 8)``) the rows of each cell's."""
        n_hue, n_r, n_h = (int(x) for x in self.shape)
        r_scale, h_lo, h_scale = self.grid[3:]
        cell = self.index
        i, rest = np.divmod(cell, n_r * n_h)
        j, k = np.divmod(rest, n_h)
        di, dj, dk = (np.array(x) for x in np.unravel_index(np.arange(8), (2, 2, 2)))
        nxt = np.where(i + 1 < n_hue, i + 1, 0)   # the next hue cell, round (no slow %)
        at = ((np.where(di == 0, i[:, None], nxt[:, None]) * (n_r + 1) + j[:, None] + dj)
              * (n_h + 1) + k[:, None] + dk)
        used = np.zeros(n_hue * (n_r + 1) * (n_h + 1), bool)
        used[at] = True
        where = np.flatnonzero(used)
        row = np.cumsum(used) - 1
        li, rest = np.divmod(where, (n_r + 1) * (n_h + 1))
        lj, lk = np.divmod(rest, n_h + 1)
        theta = li * (TWO_PI / n_hue)
        r = (lj / r_scale) ** 2
        sh = h_lo + (lk / h_scale if h_scale > 0 else 0.0)
        points = self.frame.from_cylindrical(theta, r, np.copysign(sh * sh, sh))
        return points.astype(np.float32), row[at]


def _histogram_cloud(px, mask, frame, min_chroma, bins):
    """Weighted mean colour and total weight of every occupied cell of a cylindrical grid (the
    pixels outside the grid's range counted in the edge cells they are clamped to)."""
    return Binned(px, mask, frame, min_chroma, bins).whole()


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
                 bins=POOLED_BINS, binned=True, max_points=MAX_POOLED_POINTS):
        # None: the pooled default (a pooled fit has no pixels to split cells into)
        bins = POOLED_BINS if bins is None else bins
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
