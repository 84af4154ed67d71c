"""
Fitting a structure to an image
===============================

The paper's "Structure Setup" as fixed by METHOD.md, "Fitting": a k-means on triangles that only
turns each coloured vertex about the illuminant axis.

Public API: :func:`fit_structure`, :func:`auto_k`, :data:`EXTENT_RULE`; :func:`color_histogram` and
:data:`DEFAULT_BINS` (from :mod:`trinodes.method.histogram`).

Pipeline
--------
1. The colours become a weighted point cloud. A pixel's weight is
   ``mask * min(1, r / (min_chroma L))``; pixels with a non-finite channel or mask value, or a
   mask ``<= 0``, weigh nothing (they are ignored, not an error). ``binned=False`` (the
   reference) fits every pixel. ``binned=True`` (the default) fits the occupied cells of a
   cylindrical grid in the axis frame (:mod:`trinodes.method.histogram`), each at the weighted
   mean colour of its pixels with the sum of their weights. By default the grid depends on the
   colours of a sample of the pixels: *concentrated* colours (most photographs) get 720 hue x
   32 radius x 32 height cells, taken whole (a cell's pixels are near-identical colours: on the
   6000 x 4000 benchmark photograph the fit is within 0.01° of the every-pixel one; 0.5°
   documented). *Spread* colours (noise, grain: at least 40 % of the sampled pixels in a fine
   cell of their own) get 360 x 16 x 8 cells (or the ``bins`` given), and they, like the cells
   of any image of at most 2**16 pixels, are taken whole except near the nearest-triangle
   boundaries once the vertices move little: at every iterate whose largest move (the last one,
   or this one on the cells) is at most 1°, a cell whose eight corners do not all have the same
   nearest triangle (at that iterate's vertices) is *ambiguous* and is replaced by its pixels
   (fetched from the image, through the histogram's lists, when first needed), as are the few
   pixels outside the grid's sampled range; a cell of more than 4096 pixels is always taken
   whole. Where no boundary crosses a cell without separating two of its corners (the cells are
   small next to the curvature of the boundaries), a cell taken whole has all its pixels in one
   triangle, so those iterates' per-triangle sums are the every-pixel fit's (to float64
   rounding), and the binned fit ends where the every-pixel one does: on the noisy benchmark
   frames (4K) within 0.005° of it. The histogram, the fetched pixels and the order of the
   cloud are bitwise the same whatever the thread count (as is the whole fit: the assignment
   sums use a chunking fixed by the number of points, see
   :func:`trinodes.method.distance.assign_accumulate`).
2. Initial vertices: the user's (``init``), or automatic (below).
3. Iterate: nearest triangle by true 3-D distance, weighted mean ``m_i`` per triangle,
   ``theta_i <- theta(m_i)`` keeping ``r_i, h_i``, until the largest move is below
   ``tolerance_deg`` or ``max_iterations`` updates were made. Empty triangles keep their vertex.
   Because ``r_i, h_i`` stay fixed, the nearest-triangle boundaries are not planes through the axis
   and the plain update can cycle; see :func:`_iterate` for the safeguard. The plain METHOD.md
   update runs unchanged until it converges, or until it is *seen* to cycle (an assignment of
   the colours to triangles repeats, so the plain iteration would repeat forever), or, failing
   both, for 50 updates; only then are the updates damped (halved while the largest move stops
   shrinking; same fixed points). A fit the plain iteration converges is therefore never
   changed by the safeguard, and a fit never stops before ``max_iterations`` unless converged.

Automatic initialisation
------------------------
Deterministic, always computed from the histogram (so binned and unbinned fits start from the same
vertices): a circular hue histogram of the cells (720 bins of 0.5°, each cell weighing
``weight * r``, so saturated colours count more) is smoothed with a circular Gaussian (sigma 2°);
its local maxima are ranked by *prominence*, those under 1% of the largest are dropped as noise,
and the ``k`` most prominent become the vertex angles. If there are fewer than ``k`` peaks, each
missing angle is put where ``histogram * (angular distance to the angles so far)^2`` is largest.
With ``k=None`` (``k: "auto"`` in a graph, ``trinodes fit`` by default) the number of peaks
whose prominence is at least 10% of the largest is used (at most 8); :func:`auto_k` gives the
peaks and their prominences, recorded as ``meta["fit"]["auto_k"]``. On synthetic scenes of 2 to 6
shaded spheres with hues at least 30° apart, random saturation and value and 2 % noise it finds
the number of materials in 46 of the 50 seeded scenes of ``tests/method/test_separation.py``
(40 px spheres; the misses: one 3-material scene and three 6-material ones, one short), and in
99 of 100 other seeds with 48 px spheres; a
forced ``k`` larger than the image's populations splits one of them, which
:mod:`trinodes.method.separation` detects. The colours nearest in angle to each angle give that
vertex's ``r`` and ``h`` by :data:`EXTENT_RULE` (pushed out along the ray from black to at
least ``0.05 L``). Vertices are ordered by angle from red (0°) upwards. If two vertices end
closer than 0.1°, the one with the smaller share is re-seeded as above and the fit continues (at
most ``k`` times); remaining merges, and all merges of a user initialisation, are reported in
``meta["fit"]["merged"]``.
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from trinodes.errors import StructureError
from trinodes.method.distance import assign_accumulate, nearest_margins
from trinodes.method.frame import AXIS_EPS
from trinodes.method.histogram import (
    DEFAULT_BINS,
    Binned,
    Cloud,
    _flatten,
    _pixel_cloud,
    color_histogram,
)
from trinodes.method.peaks import find_peaks
from trinodes.method.structure import MIN_SEPARATION_DEG, Structure

__all__ = ["fit_structure", "auto_k", "color_histogram", "EXTENT_RULE", "DEFAULT_BINS"]

#: How a vertex's ``r`` and ``h`` are set from the colours ``(r, h, weight)`` of its triangle
#: (automatic init, and ``fit_extent=True``): ``r`` is the weighted 95th percentile of their
#: radii, ``h`` the weighted median height of the most chromatic of them (radius at or above the
#: weighted 90th percentile). The triangle then reaches out to nearly all its colours at the
#: lightness they have there.
EXTENT_RULE = {"r_quantile": 0.95, "top_quantile": 0.90, "h_quantile": 0.5}

_HUE_BINS = 720
_HUE_SIGMA_DEG = 2.0
_PEAK_PROMINENCE = 0.01  # relative to the most prominent peak; smaller ones are noise
_AUTO_K_PROMINENCE = 0.10
_MIN_INIT_RADIUS = 0.05  # relative to L
_EXACT_ITERATIONS = 50  # undamped updates before damping may act without a detected cycle
_STALL = 2
_MIN_STEP = 1.0 / 32
_GREY_EPS = 1e-6  # relative to L: closer to the axis than this is grey (float32 rounding)
_AUTO_K_MAX = 8
_EXTENT_ROUNDS = 5
_EXTENT_TOL = 1e-4  # relative to L
_SPLIT_ALWAYS_PIXELS = 1 << 16  # the binned fit splits cells of images this small, spread or not
_SPLIT_MAX_PIXELS = 4096  # a cell of more pixels is always taken whole (see _Refined)
_SPLIT_START_DEG = 1.0  # the binned fit takes cells whole while a vertex moved more than this
_CORNER_SLACK = 1e-5  # relative to L: more than the float32 rounding of the corners' distances
_CORNER_RENEW = 0.5  # corners assigned again at most (share) before their reference is renewed


# --------------------------------------------------------------------------------------------
# inputs


def _has_chroma(cloud, frame):
    """Whether some colour with weight lies off the axis by more than float32 rounding."""
    if cloud.points.shape[0] == 0 or not cloud.total > 0:
        return False
    _, r, _ = cloud.cylindrical(frame)
    return bool(np.any(r > _GREY_EPS * frame.L))


# --------------------------------------------------------------------------------------------
# small numerical helpers


def _wrap(angle):
    """Angle(s) wrapped into ``[-pi, pi)``."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def _wquantile(values, weights, q):
    """Weighted quantile: smallest value whose cumulative weight reaches ``q`` of the total."""
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    return float(values[order[min(np.searchsorted(cum, q * cum[-1]), len(cum) - 1)]])


def _extent(r, h, w):
    """``(r_i, h_i)`` of a vertex spanning colours ``(r, h)`` with weights ``w`` (EXTENT_RULE)."""
    order = np.argsort(r)
    cum = np.cumsum(w[order])
    at = np.searchsorted(cum, np.array([EXTENT_RULE["r_quantile"], EXTENT_RULE["top_quantile"]])
                         * cum[-1])
    at = np.minimum(at, len(cum) - 1)
    top = order[at[1]:]  # the most chromatic colours
    return float(r[order[at[0]]]), _wquantile(h[top], w[top], EXTENT_RULE["h_quantile"])


def _extents(cloud, frame, labels, k, r, h):
    """New ``r, h`` per triangle from its colours; empty triangles keep theirs."""
    _, rc, hc = cloud.cylindrical(frame)
    r, h = r.copy(), h.copy()
    for i in range(k):  # k is small; every step inside is vectorised
        sel = labels == i
        if cloud.weights[sel].sum() > 0:
            r_i, h_i = _extent(rc[sel], hc[sel], cloud.weights[sel])
            if r_i > AXIS_EPS * frame.L:
                r[i], h[i] = r_i, h_i
    return r, h


def _merged_pairs(theta):
    sep = math.radians(MIN_SEPARATION_DEG)
    gaps = np.abs(_wrap(theta[:, None] - theta[None, :]))
    return [[int(j), int(i)] for i, j in zip(*np.nonzero(np.tril(gaps < sep, -1)), strict=False)]


# --------------------------------------------------------------------------------------------
# automatic initialisation


def _smoothed_hue_histogram(theta, weight, sigma_deg):
    """Circular histogram of the angles ``theta`` (``_HUE_BINS`` bins of ``weight``), smoothed by
    a circular Gaussian of ``sigma_deg`` and clipped at 0 (FFT rounding)."""
    width = 2 * np.pi / _HUE_BINS
    idx = np.floor((theta % (2 * np.pi)) / width).astype(np.intp) % _HUE_BINS
    raw = np.bincount(idx, weights=weight, minlength=_HUE_BINS)
    offsets = np.arange(_HUE_BINS)
    dist = np.minimum(offsets, _HUE_BINS - offsets) * width
    kernel = np.exp(-0.5 * (dist / math.radians(sigma_deg)) ** 2)
    smooth = np.fft.irfft(np.fft.rfft(raw) * np.fft.rfft(kernel / kernel.sum()), _HUE_BINS)
    return np.clip(smooth, 0.0, None)


class _HueHistogram:
    """Smoothed circular hue histogram (chroma-weighted) of a cloud."""

    def __init__(self, cloud, frame):
        theta, r, _ = cloud.cylindrical(frame)
        self.values = _smoothed_hue_histogram(theta, cloud.weights * r, _HUE_SIGMA_DEG)
        self.centres = (np.arange(_HUE_BINS) + 0.5) * (2 * np.pi / _HUE_BINS)

    def peaks(self):
        """Peak angles and prominences, most prominent first (ties: lower angle first)."""
        n = _HUE_BINS
        tiled = np.tile(self.values, 3)  # circular peaks via the middle copy
        idx, prom = find_peaks(tiled)
        middle = (idx >= n) & (idx < 2 * n)
        idx, prom = idx[middle] - n, prom[middle]
        keep = prom >= _PEAK_PROMINENCE * prom.max(initial=0.0)
        idx, prom = idx[keep & (prom > 0)], prom[keep & (prom > 0)]
        order = np.lexsort((idx, -prom))
        return self.centres[idx[order]], prom[order]

    def farthest_mass(self, chosen):
        """The angle maximising ``histogram * distance^2`` to the ``chosen`` angles."""
        if len(chosen) == 0:
            return float(self.centres[np.argmax(self.values)])
        dist = np.min(np.abs(_wrap(self.centres[:, None] - np.asarray(chosen)[None, :])), axis=1)
        score = self.values * dist ** 2
        best = np.argmax(score) if score.max() > 0 else np.argmax(dist)
        return float(self.centres[best])


def auto_k(hist) -> dict:
    """The automatic number of vertices and why: ``{"k", "threshold", "max_k", "peaks"}``,
    ``peaks`` being every hue peak (``hue_deg``, ``prominence`` relative to the largest), most
    prominent first; ``k`` counts those at or above ``threshold`` (at most ``max_k``, at least 1).
    """
    angles, prom = hist.peaks()
    k = 1 if len(prom) == 0 else int(np.sum(prom >= _AUTO_K_PROMINENCE * prom[0]))
    top = prom[0] if len(prom) else 1.0
    peaks = [{"hue_deg": round(float(np.degrees(_wrap(a))), 2),
              "prominence": round(float(p / top), 4)} for a, p in zip(angles, prom, strict=False)]
    return {"k": min(max(k, 1), _AUTO_K_MAX), "threshold": _AUTO_K_PROMINENCE,
            "max_k": _AUTO_K_MAX, "peaks": peaks}


def _auto_angles(hist, k):
    angles, _ = hist.peaks()
    if k is None:
        k = auto_k(hist)["k"]
    chosen = list(angles[:k])
    while len(chosen) < k:
        chosen.append(hist.farthest_mass(chosen))
    return np.sort(np.asarray(chosen) % (2 * np.pi))


def _auto_init(cloud, frame, k, hist):
    """Automatic vertices ``(theta, r, h)``: hue peaks, extents of the colours nearest in angle."""
    theta = _auto_angles(hist, k)
    tc, rc, hc = cloud.cylindrical(frame)
    labels = np.argmin(np.abs(_wrap(tc[:, None] - theta[None, :])), axis=1)
    r, h = _extents(cloud, frame, labels, len(theta), np.zeros(theta.shape), np.zeros(theta.shape))
    empty = r <= 0
    if np.any(empty):  # an angle with no colours nearby: the extent of all colours
        r[empty], h[empty] = _extent(rc, hc, cloud.weights)
    # a vertex nearly on the axis would only catch near-greys: push it out along its ray
    grow = np.maximum(1.0, _MIN_INIT_RADIUS * frame.L / np.maximum(r, AXIS_EPS * frame.L))
    return theta, r * grow, h * grow


def _user_init(init, k, frame):
    """``(theta, r, h)`` of user vertices (a Structure or a ``(k, 3)`` array)."""
    verts = init.vertices if isinstance(init, Structure) else init
    try:
        verts = np.array(verts, dtype=np.float64)
    except (TypeError, ValueError):
        raise StructureError("init: expected a Structure or a (k, 3) array of vertices") from None
    if verts.ndim != 2 or verts.shape[1] != 3 or verts.shape[0] < 1:
        raise StructureError(f"init: expected a (k, 3) array of vertices, got shape {verts.shape}")
    if k is not None and k != verts.shape[0]:
        raise StructureError(f"k: {k} does not match the {verts.shape[0]} vertices of init")
    bad = np.flatnonzero(~np.all(np.isfinite(verts), axis=1))
    if bad.size:
        raise StructureError(f"init.vertices[{bad[0]}]: non-finite number")
    theta, r, h = frame.to_cylindrical(verts)
    on_axis = np.flatnonzero(r <= AXIS_EPS * frame.L)
    if on_axis.size:
        raise StructureError(f"init.vertices[{on_axis[0]}]: vertex lies on the illuminant axis")
    return theta, r, h


# --------------------------------------------------------------------------------------------
# the iteration


class _State:
    """Vertices in cylindrical form plus the assignment statistics of the last pass."""

    def __init__(self, theta, r, h):
        self.theta, self.r, self.h = theta, r, h
        self.iterations = 0
        self.converged = False
        self.labels = self.wsum = self.dsum = None


def _assign(cloud, frame, state, distances=True):
    verts = frame.from_cylindrical(state.theta, state.r, state.h)
    return assign_accumulate(cloud.points, cloud.weights, frame.black, frame.white, verts,
                             distances=distances)


def _moves(cloud, frame, state):
    """The METHOD.md update of every vertex: ``wrap(theta(m_i) - theta_i)`` (0 if undefined).

    Also leaves the assignment it used in ``state.labels``.
    """
    state.labels, wsum_c, wsum, _ = _assign(cloud, frame, state, distances=False)
    moves = np.zeros_like(state.theta)
    has = np.flatnonzero(wsum > 0)
    theta_m, r_m, _ = frame.to_cylindrical(wsum_c[has] / wsum[has, None])
    off_axis = r_m > AXIS_EPS * frame.L  # a mean on the axis has no angle: keep the vertex
    moves[has[off_axis]] = _wrap(theta_m[off_axis] - state.theta[has[off_axis]])
    return moves


def _labels_key(labels):
    """A digest of an assignment (to recognise one seen before): 64 bits of two checksums, a few
    times faster than a cryptographic hash (a collision would only start the damping early)."""
    data = np.ascontiguousarray(labels.astype(np.uint8) if labels.max(initial=0) < 255 else labels)
    return labels.shape[0], zlib.crc32(data), zlib.adler32(data)


def _iterate(cloud, frame, state, tolerance, max_iterations, refine=None):
    """Turn the vertices to their triangles' weighted means until they stop moving.

    The update is METHOD.md's ``theta_i <- theta(m_i)``, run as it is until it converges (the
    largest move is below ``tolerance``) or ``max_iterations`` updates were made. Safeguard
    against cycles (the fixed ``r_i, h_i`` make the assignment boundaries non-radial, and the
    means jump as colours change triangle): the new angles depend only on the assignment, so
    when an assignment repeats one seen before, the plain iteration is in a cycle it will never
    leave. From then on (or, without a detected cycle, after ``_EXACT_ITERATIONS`` updates) the
    updates are damped: halved at once on a detected cycle, and halved again (down to
    ``_MIN_STEP``) each time the largest move fails to reach a new minimum for ``_STALL``
    updates running. Damping keeps the fixed points; converged still means the undamped move is
    below ``tolerance``. A fit that does not converge runs all ``max_iterations`` updates and
    ends at the vertices where the move was smallest.

    ``refine`` (the binned fit, :class:`_Refined`) gives the cloud of each iterate: the cells,
    those a boundary may cross split into their pixels (a function of the vertices, so a cycle
    of the iteration still repeats its assignments).
    """
    state.converged = False
    step, stall, best, best_theta = 1.0, 0, np.inf, state.theta
    damped, seen, move = False, set(), np.inf
    for done in range(max_iterations):
        cloud = cloud if refine is None else refine.cloud_at(frame, state, move)
        moves = _moves(cloud, frame, state)
        move = float(np.max(np.abs(moves), initial=0.0))
        if refine is not None and refine.coarse and move <= math.radians(_SPLIT_START_DEG):
            cloud = refine.cloud_at(frame, state, 0.0)   # small moves: this iterate exactly
            moves = _moves(cloud, frame, state)
            move = float(np.max(np.abs(moves), initial=0.0))
        if move < best:
            best, best_theta, stall = move, state.theta, 0
        else:
            stall += 1
        if move < tolerance:
            state.theta = state.theta + moves
            state.iterations += 1
            state.converged = True
            break
        if not damped:
            key = _labels_key(state.labels)
            if key in seen:                  # a genuine cycle of the plain iteration
                damped, step, stall = True, 0.5, 0
            elif done + 1 >= _EXACT_ITERATIONS:
                damped = True
            seen.add(key)
        elif stall >= _STALL:
            step, stall = max(step / 2, _MIN_STEP), 0
        state.theta = state.theta + step * moves
        state.iterations += 1
    if not state.converged:
        state.theta = best_theta
    state.theta = _wrap(state.theta)
    cloud = cloud if refine is None else refine.cloud_now(frame, state)
    state.labels, _, state.wsum, state.dsum = _assign(cloud, frame, state)
    return state


def _fit_extent(cloud, frame, state, tolerance, max_iterations, refine=None):
    """Angular fit, then alternate extents (EXTENT_RULE) and angular fits until they settle."""
    _iterate(cloud, frame, state, tolerance, max_iterations, refine)
    for _ in range(_EXTENT_ROUNDS):
        cloud = cloud if refine is None else refine.cloud
        r, h = _extents(cloud, frame, state.labels, len(state.theta), state.r, state.h)
        change = max(np.max(np.abs(r - state.r)), np.max(np.abs(h - state.h))) / frame.L
        state.r, state.h = r, h
        _iterate(cloud, frame, state, tolerance, max_iterations, refine)
        if change < _EXTENT_TOL:
            break
    return state


def _reseed_merged(state, hist, fit):
    """Auto init only: re-seed the weaker of two merged vertices elsewhere and refit."""
    for _ in range(len(state.theta)):
        merged = _merged_pairs(state.theta)
        if not merged:
            break
        i, j = merged[0]
        drop = j if state.wsum[j] <= state.wsum[i] else i
        others = np.delete(state.theta, drop)
        state.theta = state.theta.copy()
        state.theta[drop] = hist.farthest_mass(others)
        fit(state)
    return state


class _Refined:
    """The binned fit's cloud at given vertices: the histogram's cells, those a boundary may
    cross replaced by their pixels (see the module docstring, "Pipeline").

    While the vertices move by more than ``_SPLIT_START_DEG`` the cloud is the cells. At an
    iterate that moves less, a cell is *split* when it is ambiguous (the nearest triangles of its
    eight corners are not all one), unless it holds more than ``_SPLIT_MAX_PIXELS``: its pixels
    stand for it, as do the pixels outside the grid's range. Pixels are fetched from the image
    once, when first needed, and kept after the cells in grow-only buffers, in the order they
    were first needed (cell by cell, pixel order within a cell). The cloud is that whole
    buffer, each colour weighted as it is taken: a split cell and the pixels of a cell not split
    weigh 0 (the assignment skips them), so that a change of the cells split changes weights
    only.

    The corners' nearest triangles are kept up to date, not recomputed: only the angles change
    within an angular fit, and turning a triangle by ``D`` about the axis changes the distance
    to it of a colour at radius ``rho`` by at most ``rho D``. So a corner whose nearest
    triangle was nearer than the next by more than ``2 rho D`` (its *angular margin* at some
    reference angles is more than ``2 D``) keeps it while no vertex turned by ``D`` from them;
    only the others are assigned again (the reference is renewed when they are more than
    ``_CORNER_RENEW`` of the corners), and only the cells of corners that changed triangle are
    checked again.
    """

    def __init__(self, binned):
        self.binned = binned
        cells = binned.cells
        n = self._n = cells.points.shape[0]
        self.splittable = binned.counts <= _SPLIT_MAX_PIXELS
        self.cloud, self.coarse = cells, True
        self._corners = None      # the cells' distinct corners, each cell's eight, their cells
        self._corner_ref = None   # (theta, r, h, labels, angular margins) of the corners
        self._corner_now = None   # the corners' labels at the last iterate
        self._ambiguous = np.zeros(n, bool)
        self._fetched, self._outside = np.zeros(n, bool), False
        # the cells, then the fetched pixels (grow-only buffers): colour, weight, weight taken
        size = 2 * n + 4096
        self._points = np.empty((size, 3), np.float32)
        self._weights, self._taken = np.empty(size), np.empty(size)
        self._points[:n], self._weights[:n], self._taken[:n] = cells.points, cells.weights, cells.weights
        self._size, self._storage = n, None
        self._start, self._count = np.zeros(n, np.int64), np.zeros(n, np.int64)   # of the pixels
        self._split = np.zeros(n, bool)   # the cells split as the weights taken have them

    def cloud_at(self, frame, state, move):
        """The cloud to assign at the vertices of ``state`` (also kept as :attr:`cloud`), after
        a largest move of ``move`` (the cells alone while it is over ``_SPLIT_START_DEG``)."""
        self.coarse = move > math.radians(_SPLIT_START_DEG)
        if self.coarse:
            self.cloud = self.binned.cells
            return self.cloud
        size = self._size
        split = self._split_at(frame, state)
        changed = np.flatnonzero(split != self._split)
        if changed.shape[0]:
            now = split[changed]
            self._taken[changed] = np.where(now, 0.0, self._weights[changed])
            on, off = self._pixel_rows(changed[now]), self._pixel_rows(changed[~now])
            self._taken[on] = self._weights[on]
            self._taken[off] = 0.0
            self._split = split
        if self._storage is None or self._size != size:   # (the buffers may have been replaced)
            self._storage = Cloud(self._points[:self._size], self._taken[:self._size])
        self.cloud = self._storage
        return self.cloud

    def cloud_now(self, frame, state):
        """The colours :meth:`cloud_at` takes at the vertices of ``state`` after a small move, as
        a :class:`Cloud` of the colours taken only (also kept as :attr:`cloud`)."""
        cloud = self.cloud_at(frame, state, 0.0)
        take = np.flatnonzero(cloud.weights > 0)
        self.cloud = Cloud(np.take(cloud.points, take, axis=0), cloud.weights[take])
        return self.cloud

    def _pixel_rows(self, cells):
        """The rows of the pixels of the (fetched) cells ``cells``."""
        return _ranges(self._start[cells], self._count[cells])

    def _split_at(self, frame, state):
        """The ambiguous splittable cells at the vertices of ``state``; fetch the pixels of
        those split for the first time (and, once, the pixels outside the grid)."""
        self._update_ambiguous(frame, state)
        split = self._ambiguous & self.splittable
        missing = split & ~self._fetched
        outside = not self._outside and self.binned.has_outside
        if missing.any() or outside:
            self._fetch(missing, outside)
        return split

    def _update_ambiguous(self, frame, state):
        """Bring :attr:`_ambiguous` up to date at the vertices of ``state`` (only the cells of
        corners that changed triangle are checked again)."""
        if self._corners is None:
            points, at = self.binned.corners()
            at = np.ascontiguousarray(at.T)
            # the cells of each corner: rows of ``at``, grouped by corner (a radix sort)
            flat = at.ravel()
            order = np.argsort(flat.astype(np.uint16) if points.shape[0] < 1 << 16 else flat,
                               kind="stable")
            ptr = np.concatenate([[0], np.cumsum(np.bincount(flat, minlength=points.shape[0]))])
            self._corners = points, at, order % at.shape[1], ptr
        labels = self._corner_labels(frame, state)
        _, at, of, ptr = self._corners
        if self._corner_now is None:
            self._ambiguous = _disagree(labels, at)
        else:
            moved = np.flatnonzero(labels != self._corner_now)
            cells = np.unique(of[_ranges(ptr[moved], ptr[moved + 1] - ptr[moved])])
            self._ambiguous[cells] = _disagree(labels, at[:, cells])
        self._corner_now = labels

    def _corner_labels(self, frame, state):
        """Nearest triangle of every corner at the vertices of ``state``."""
        verts = frame.from_cylindrical(state.theta, state.r, state.h)
        points = self._corners[0]
        ref = self._corner_ref
        if ref is not None and np.array_equal(ref[1], state.r) and np.array_equal(ref[2], state.h):
            turn = float(np.max(np.abs(_wrap(state.theta - ref[0]))))
            again = np.flatnonzero(ref[4] <= 2.0 * turn)
            if again.shape[0] <= _CORNER_RENEW * points.shape[0]:
                return _assigned_again(ref[3], again, points, frame, verts)
        labels, margins = nearest_margins(points, frame.black, frame.white, verts,
                                          _CORNER_SLACK * frame.L)
        self._corner_ref = state.theta.copy(), state.r.copy(), state.h.copy(), labels, margins
        # (near ties: as assigned without margins)
        return _assigned_again(labels, np.flatnonzero(margins <= 0.0), points, frame, verts)

    def _fetch(self, cells, outside):
        """Fetch the pixels of the cells ``cells`` (a boolean per cell; taken with weight 0
        until they are split) and, if ``outside``, those outside the grid (always taken)."""
        pixels, owner = self.binned.pixels(cells, outside)
        size, more = self._size, owner.shape[0]
        if size + more > self._points.shape[0]:   # grow by doubling
            grow = max(2 * self._points.shape[0], size + more)
            for name in ("_points", "_weights", "_taken"):
                part = getattr(self, name)
                new = np.empty((grow,) + part.shape[1:], part.dtype)
                new[:size] = part[:size]
                setattr(self, name, new)
        self._points[size:size + more] = pixels.points
        self._weights[size:size + more] = pixels.weights
        self._taken[size:size + more] = np.where(owner < 0, pixels.weights, 0.0)
        rows = np.flatnonzero(cells)   # (the pixels come cell by cell, in this order)
        count = np.bincount(owner[owner >= 0], minlength=self._n)[rows]
        self._start[rows] = size + np.cumsum(count) - count
        self._count[rows] = count
        self._size = size + more
        self._fetched |= cells
        self._outside = self._outside or outside


def _ranges(lo, count):
    """The concatenated ranges ``lo[i], ..., lo[i] + count[i] - 1``."""
    return np.repeat(lo - np.cumsum(count) + count, count) + np.arange(count.sum())


def _disagree(labels, at):
    """Per column of ``at`` (8 corner rows per cell): whether its corners' ``labels`` differ."""
    first = labels[at[0]]
    out = np.zeros(at.shape[1], bool)
    for corner in at[1:]:
        out |= labels[corner] != first
    return out


def _assigned_again(labels, rows, points, frame, verts):
    """A copy of ``labels`` with those of ``rows`` (of ``points``) assigned at ``verts``."""
    labels = labels.copy()
    labels[rows] = assign_accumulate(np.take(points, rows, axis=0), np.ones(rows.shape[0]),
                                     frame.black, frame.white, verts, distances=False)[0]
    return labels


# --------------------------------------------------------------------------------------------
# public entry point


def _resolve_axis(black, white, init):
    if isinstance(init, Structure):
        black = init.black if black is None else black
        white = init.white if white is None else white
    black = (0.0, 0.0, 0.0) if black is None else black
    white = (1.0, 1.0, 1.0) if white is None else white
    try:
        probe = Structure(black, white, [[1.0, 0.0, 0.0]])
        probe.validate("target")
    except StructureError as exc:
        raise StructureError(f"axis: {exc}") from None
    return probe.frame


def _check_params(k, min_chroma, tolerance_deg, max_iterations):
    checks = {
        "k": k is None or (isinstance(k, (int, np.integer)) and not isinstance(k, bool) and k >= 1),
        "min_chroma": np.isfinite(min_chroma) and min_chroma >= 0,
        "tolerance_deg": np.isfinite(tolerance_deg) and tolerance_deg >= 0,
        "max_iterations": (isinstance(max_iterations, (int, np.integer))
                           and not isinstance(max_iterations, bool) and max_iterations >= 1),
    }
    values = {"k": k, "min_chroma": min_chroma, "tolerance_deg": tolerance_deg,
              "max_iterations": max_iterations}
    bad = [f"{name}: invalid value {values[name]!r}" for name, ok in checks.items() if not ok]
    if bad:
        raise StructureError("; ".join(bad))


def _fit_meta(state, init_kind, binned, shape, n_points):
    total = float(state.wsum.sum())
    share = state.wsum / total if total > 0 else np.zeros_like(state.wsum)
    mean_d = [float(d / w) if w > 0 else None for d, w in zip(state.dsum, state.wsum, strict=False)]
    return {"iterations": int(state.iterations), "converged": bool(state.converged),
            "share": [float(s) for s in share], "mean_distance": mean_d,
            "empty": [int(i) for i in np.flatnonzero(state.wsum <= 0)],
            "merged": _merged_pairs(state.theta), "init": init_kind,
            "binned": bool(binned), "bins": shape.tolist() if binned else None,
            "points": int(n_points)}


def fit_structure(colors, k=None, init=None, black=None, white=None, weights=None,
                  min_chroma=0.02, tolerance_deg=0.01, max_iterations=100, fit_extent=False,
                  working_space=None, binned=True, bins=DEFAULT_BINS) -> Structure:
    """Fit a triangular structure to the colours of an image (METHOD.md, "Fitting").

    Parameters
    ----------
    colors : array_like, shape (N, 3) or (H, W, 3)
        Linear RGB of the working space, read as float32 (used without a copy when float32 and
        C-contiguous; all sums are float64). Pixels with a non-finite channel are ignored.
    k : int, optional
        Number of vertices. Taken from ``init`` when given; with neither, the number of
        prominent hue peaks (see the module docstring).
    init : Structure or array_like of shape (k, 3), optional
        Initial vertices (``r`` and ``h`` are kept unless ``fit_extent``). A Structure also
        supplies the axis when ``black``/``white`` are None, and its names, meta and working space.
        None: automatic initialisation.
    black, white : array_like, shape (3,), optional
        The illuminant axis; default ``(0, 0, 0) -> (1, 1, 1)`` (or that of ``init``).
    weights : array_like, optional
        Mask, one value per pixel (shape ``(N,)``, ``(H, W)`` or ``(H, W, 1)``). Non-finite or
        negative values count as 0.
    min_chroma : float
        ``r_min / L`` of the chroma weight ``min(1, r / r_min)`` (0 disables it).
    tolerance_deg : float
        Stop when no vertex moved by this much (degrees) in one iteration.
    max_iterations : int
        Most vertex updates per angular fit (``fit_extent`` and re-seeding run several;
        ``meta["fit"]["iterations"]`` counts them all).
    fit_extent : bool
        Also set each vertex's ``r`` and ``h`` so its triangle spans its colours
        (:data:`EXTENT_RULE`), alternating with the angular fit until the extents settle.
    working_space : str, optional
        Resolved name of the colour space of ``colors``, recorded in the structure.
    binned : bool
        Fit on the weighted cylindrical colour histogram, its cells near the nearest-triangle
        boundaries split into their pixels (fast, and it follows the reference: the module
        docstring), instead of on every pixel (the reference).
    bins : None, int or (int, int, int)
        Histogram detail: None (chosen from the colours, see the module docstring), the three
        cell counts, or ``n``, giving ``n * 45 // 4`` hue cells and ``n // 2`` radius and height
        cells (64: 720 x 32 x 32). Also used by the automatic init.

    Returns
    -------
    Structure
        With ``meta["fit"]``: ``iterations``, ``converged``, ``share`` (weighted pixel share per
        triangle), ``mean_distance`` (weighted mean ``d_i``, None if empty), ``empty``,
        ``merged`` (pairs of vertices closer than 0.1°), ``init`` (``"auto"``/``"user"``),
        ``binned``, ``bins``, ``points`` (pixels or cells fitted).

    Raises
    ------
    StructureError
        Empty image, no pixel with weight (all black, grey or masked out), bad ``init``/``k``.

    Examples
    --------
    >>> rgb = np.array([[0.8, 0.2, 0.1], [0.4, 0.1, 0.05], [0.1, 0.3, 0.9]], np.float32)
    >>> s = fit_structure(rgb, k=2)
    >>> [round(float(a), 2) for a in np.degrees(s.angles())], s.meta["fit"]["converged"]
    ([7.59, -133.9], True)
    """
    _check_params(k, min_chroma, tolerance_deg, max_iterations)
    frame = _resolve_axis(black, white, init)
    px, mask = _flatten(colors, weights)
    histogram = Binned(px, mask, frame, min_chroma, bins)
    # spread colours, or few pixels: cells split near the boundaries; else cells whole
    split = histogram.spread or px.shape[0] <= _SPLIT_ALWAYS_PIXELS
    hist_cloud = histogram.cells if split else histogram.whole()
    if not _has_chroma(hist_cloud, frame):
        raise StructureError("colors: image has no chromatic pixels to fit "
                             "(all black or grey, non-finite or masked out)")
    tolerance = math.radians(tolerance_deg)
    refined = _Refined(histogram) if binned and split else None
    if refined is None:
        cloud = hist_cloud if binned else _pixel_cloud(px, mask, frame, min_chroma)
        del histogram.nxt  # the pixels' lists: not needed any more
    fit_one = _fit_extent if fit_extent else _iterate

    def fit(state):
        now = cloud if refined is None else refined.cloud
        return fit_one(now, frame, state, tolerance, max_iterations, refined)

    if init is None:
        hist = _HueHistogram(hist_cloud, frame)
        state = fit(_State(*_auto_init(hist_cloud, frame, k, hist)))
        _reseed_merged(state, hist, fit)
    else:
        state = fit(_State(*_user_init(init, k, frame)))
    if refined is not None:
        cloud = refined.cloud

    meta, names = {}, None
    if isinstance(init, Structure):
        meta, names = dict(init.meta), init.names
        working_space = working_space if working_space is not None else init.working_space
    meta["fit"] = _fit_meta(state, "auto" if init is None else "user", binned, histogram.shape,
                            cloud.points.shape[0])
    if init is None and k is None:
        meta["fit"]["auto_k"] = auto_k(hist)
    vertices = frame.from_cylindrical(state.theta, state.r, state.h)
    return Structure(frame.black, frame.white, vertices, names=names, meta=meta,
                     working_space=working_space)
