"""
Structural filtering
====================

Scale the distance between every colour and its triangle (METHOD.md, "Structural filtering";
paper, "Image Editing"): factor 0 puts every colour on its triangle, 1 is the identity and factors
above 1 spread colours away from the structure.

Public API: :func:`structural_filter`, :func:`structural_filter_reference`,
:func:`closest_on_triangles`, :func:`nearest_index`, :func:`nearest_index_reference`,
:data:`FILTER_MODES`, :data:`UNROLL`.

Modes (registry :data:`FILTER_MODES`, name -> function):

- ``"nearest"`` (the paper): ``c' = P_i(c) + f_i (c - P_i(c))`` with ``i`` the nearest triangle
  (ties to the lowest index); discontinuous where two triangles are equally near.
- ``"soft"``: ``c' = sum_j w_j [P_j(c) + f_j (c - P_j(c))]`` with ``w_j`` proportional to
  ``exp(-d_j^2 / sigma^2)``; continuous.

Both are evaluated as ``c + (1 - f) (P - c)``, so factor 1 returns the input bit for bit.

Kernels
-------
Every triangle ``(b, w, t_i)`` contains the axis, so it lies in the plane spanned by the axis ``a``
and the direction ``e_i`` of its vertex. The closest point is found in that plane, in 2-D
coordinates ``(h, x)`` with corners ``(0, 0)``, ``(L, 0)``, ``(h_i, r_i)``, by Ericson's region
method made branch-free (:func:`_closest2d`); the distance adds the component along the plane's
normal. A vertex on the axis makes a flat triangle: a segment of the axis. In float64 this agrees
with the exact 3-D :func:`trinodes.method.distance.triangle_distance` to about 1e-12
(:func:`closest_on_triangles`, tested).

- ``nearest``: float32 SIMD kernel for up to :data:`UNROLL` triangles (padded; larger ``k`` use a
  scalar loop). Ties are exact, as METHOD.md says (``argmin_i d_i``, ties to the lowest index, by
  a strict ``<``): the ties that occur are colours whose closest point on several triangles lies
  on the shared axis segment (colours behind them, below black, above white), and there the
  squared distance is computed *canonically*, from quantities that do not depend on the
  triangle, ``d^2 = (h - clamp(h))^2 + (X^2 + Y^2)`` (``X, Y`` the colour's coordinates across
  the axis, ``clamp`` to the triangle's axis extent, ``[0, L]`` unless its vertex is on the axis),
  so equal distances are equal floats (and a colour on the axis to float32 precision, a grey,
  is taken as exactly on it, so it ties with every triangle). No tolerance band: a colour on one
  triangle (``d = 0``) is never given to a nearer-indexed neighbour. Colours whose two smallest
  distances differ by a few rounding errors only (about 1e-7 ``|c - b|^2`` in float32) may go
  either way; there both choices are right to that precision. The reference applies the same
  canonical distance to the exact 3-D distances (:func:`nearest_index_reference`).
- ``soft``: float64 (the weights ``exp(-d^2/sigma^2)`` amplify errors in ``d^2`` by
  ``1/sigma^2``), weights normalised online, scalar (``exp`` is a libm call).

The kernels agree with :func:`structural_filter_reference` to 1e-5 (in ``nearest`` mode apart
from colours whose two nearest triangles are equally near to float32 rounding, where either
choice is right). NaN colours give NaN.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from trinodes.errors import StructureError
from trinodes.method._kernels import (
    BLOCK,
    F0,
    F1,
    F32,
    JIT,
    as_pixels,
    block_kernel,
    const_tuple,
    frame_consts,
    frame_coords,
    njit,  # numba loads when a kernel first runs
)
from trinodes.method.distance import triangle_distance
from trinodes.method.frame import AXIS_EPS

__all__ = [
    "structural_filter",
    "structural_filter_reference",
    "closest_on_triangles",
    "nearest_index",
    "nearest_index_reference",
    "FILTER_MODES",
    "UNROLL",
]

#: Numbers per triangle in the kernels' constant table (see :func:`_triangle_consts`).
_TC = 11

#: A colour whose squared radius is at most ``_AXIS_SNAP32 * |c - b|^2`` (a radius below 8 float32
#: ulps of ``|c - b|``, about 5x the rounding error of its float32 frame coordinates ``X, Y``) is
#: on the axis as far as float32 can tell: the nearest kernels take ``X = Y = 0`` for it, so a
#: grey is exactly on every triangle (an exact tie, index 0) instead of nearest to whichever
#: triangle its rounding error happens to point at. Its distances change by at most that radius.
_AXIS_SNAP32 = (8.0 * 2.0 ** -24) ** 2

#: The reference counts a closest point within ``_REF_AXIS_EPS * L`` of the axis as on the axis
#: (its distance is then computed canonically). Closest points on the axis segment come out of
#: the float64 3-D distance within about 1e-16 ``|c|`` of it; replacing the distance of a point
#: within ``eps`` of the axis by the canonical one changes it by at most ``eps``.
_REF_AXIS_EPS = 1e-12


_SNAP32 = F32(_AXIS_SNAP32)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------

def _factors(factor, k: int) -> np.ndarray:
    """``factor`` (a number or one per triangle) as a ``(k,)`` float64 array."""
    if isinstance(factor, numbers.Real) and not isinstance(factor, bool):
        f = np.full(k, float(factor))
    else:
        try:
            f = np.asarray(factor, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"factor: expected a number or a list of numbers, "
                             f"got {factor!r:.60}") from None
        if f.size != k:
            raise StructureError(f"factor: expected one number or {k} (one per triangle of "
                                 f"the structure), got {f.size}")
    if not np.all(np.isfinite(f)):
        raise ValueError("factor: expected finite numbers")
    return f


def _sigma(sigma) -> float:
    s = float(sigma)
    if not (math.isfinite(s) and s > 0.0):
        raise ValueError(f"sigma: expected a positive number, got {sigma!r}")
    return s


# --------------------------------------------------------------------------------------------
# Constants and the closest point (numba)
# --------------------------------------------------------------------------------------------

def _triangle_consts(structure) -> np.ndarray:
    """Flat float64 table, ``_TC`` numbers per triangle.

    ``[cos t, sin t, h_i, r_i, lo, 1/|T|^2, 1/|T-W|^2, e_x, e_y, e_z, hi]`` with ``t`` the vertex
    angle and ``e`` its unit direction in RGB. For a flat triangle (vertex on the axis) ``r_i`` is 0
    and ``[lo, hi]`` is its extent along the axis (``hi > 0``, the flag the kernel reads); for the
    others ``lo = hi = 0``.
    """
    fr = structure.frame
    th, r, h = fr.to_cylindrical(np.asarray(structure.vertices, dtype=np.float64))
    rows = np.zeros((th.size, _TC))
    for i in range(th.size):
        flat = r[i] <= AXIS_EPS * fr.L
        ri = 0.0 if flat else r[i]
        e = math.cos(th[i]) * fr.u + math.sin(th[i]) * fr.v
        len_bt = h[i] ** 2 + ri ** 2
        len_wt = (h[i] - fr.L) ** 2 + ri ** 2
        rows[i] = (math.cos(th[i]), math.sin(th[i]), h[i], ri,
                   min(0.0, h[i]) if flat else 0.0,
                   1.0 / len_bt if len_bt > 0 else 0.0, 1.0 / len_wt if len_wt > 0 else 0.0,
                   e[0], e[1], e[2], max(fr.L, h[i]) if flat else 0.0)
    return rows.reshape(-1)


@njit(inline="always", **JIT)
def _closest2d(ph, px, L, ht, rt, inv_bt, inv_wt, lo, hi, zero, one):
    """Closest point ``(qh, qx, on_axis)`` to ``(ph, px)`` on the 2-D triangle B=(0,0), W=(L,0),
    T=(ht, rt); ``on_axis`` tells that it is on the axis edge (B, W or between, or a flat one).

    Branch-free version of Ericson's region method (*Real-Time Collision Detection*, 5.1.5):
    the Voronoi region is told by signs of dot products (first-order quantities, so a float32
    result is accurate to rounding; comparing squared distances of candidates would not be) and
    the point is projected on that feature. The axis edge's ``vc = d1 d4 - d3 d2`` is computed
    in its closed form ``L^2 rt px`` (exact sign: a point on or behind the axis plane at a height
    within ``[0, L]`` always gets the axis). A flat triangle (``hi > 0``: vertex on the axis) is
    the axis segment ``[lo, hi]``. ``zero``, ``one`` fix the precision (float32 or float64).
    """
    d1 = L * ph                                     # ab.ap
    d2 = ht * ph + rt * px                          # ac.ap
    d3 = d1 - L * L                                 # ab.bp
    d4 = d2 - ht * L                                # ac.bp
    d5 = d1 - L * ht                                # ab.cp
    d6 = d2 - (ht * ht + rt * rt)                   # ac.cp
    vc = L * L * rt * px                            # = d1 d4 - d3 d2, sign exact (axis edge)
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    on_axis = (((d1 <= zero) & (d2 <= zero)) | ((d3 >= zero) & (d4 <= d3))
               | ((vc <= zero) & (d1 >= zero) & (d3 <= zero)))
    on_bt = ((d6 >= zero) & (d5 <= d6)) | ((vb <= zero) & (d2 >= zero) & (d6 <= zero))
    on_wt = (va <= zero) & (d4 - d3 >= zero) & (d5 - d6 >= zero)
    t_bt = min(max(d2 * inv_bt, zero), one)
    t_wt = min(max((d4 - d3) * inv_wt, zero), one)
    qh = ph                                          # inside
    qx = px
    qh = L + t_wt * (ht - L) if on_wt else qh
    qx = t_wt * rt if on_wt else qx
    qh = t_bt * ht if on_bt else qh
    qx = t_bt * rt if on_bt else qx
    qh = min(max(ph, zero), L) if on_axis else qh
    qx = zero if on_axis else qx
    flat = hi > zero
    qh = min(max(ph, lo), hi) if flat else qh
    qx = zero if flat else qx
    return qh, qx, on_axis | flat


@njit(inline="always", **JIT)
def _tri32(X, Y, h, rr, fs, L, t):
    """Closest point ``P - b`` (RGB) on a triangle and ``|c - P|^2``, float32.

    ``(X, Y, h)`` are the frame coordinates ``(c - b).u``, ``(c - b).v``, ``(c - b).a``,
    ``rr = X^2 + Y^2``; ``fs`` the frame constants, ``t`` the triangle's row of the table (see
    :func:`_triangle_consts`; a tuple, indexed by constants only: an index computed at run time
    would make numba select among every number of the tuple, which took seconds to compile).
    When the closest point is on the axis edge the squared distance is the canonical
    ``(h - qh)^2 + rr``, the same float for every triangle whose closest point it is (exact ties
    stay exact).
    """
    cos_t, sin_t = F32(t[0]), F32(t[1])
    xp = cos_t * X + sin_t * Y                      # in-plane, along the vertex direction
    yp = cos_t * Y - sin_t * X                      # along the plane's normal
    qh, qx, ax = _closest2d(h, xp, L, F32(t[2]), F32(t[3]), F32(t[5]), F32(t[6]), F32(t[4]),
                            F32(t[10]), F0, F1)
    e2 = (xp - qx) * (xp - qx) + yp * yp
    d2 = (h - qh) * (h - qh) + (rr if ax else e2)
    return (qh * F32(fs[9]) + qx * F32(t[7]), qh * F32(fs[10]) + qx * F32(t[8]),
            qh * F32(fs[11]) + qx * F32(t[9]), d2)


@njit(inline="always", **JIT)
def _tri64(X, Y, h, rr, fs, L, tc, j):
    """:func:`_tri32` in float64 (soft weights need accurate squared distances)."""
    o = _TC * j
    xp = tc[o] * X + tc[o + 1] * Y
    yp = tc[o] * Y - tc[o + 1] * X
    qh, qx, _ = _closest2d(h, xp, L, tc[o + 2], tc[o + 3], tc[o + 5], tc[o + 6], tc[o + 4],
                           tc[o + 10], 0.0, 1.0)
    dh2 = (h - qh) * (h - qh)
    d2 = dh2 + rr if qx == 0.0 else dh2 + (xp - qx) * (xp - qx) + yp * yp
    return (qh * fs[9] + qx * tc[o + 7], qh * fs[10] + qx * tc[o + 8],
            qh * fs[11] + qx * tc[o + 9], d2)


@njit(inline="always", **JIT)
def _coords64(c0, c1, c2, fs):
    """float64 frame coordinates ``(X, Y, h)`` of a pixel, and ``c - b``."""
    dx = np.float64(c0) - fs[0]
    dy = np.float64(c1) - fs[1]
    dz = np.float64(c2) - fs[2]
    return (dx * fs[3] + dy * fs[4] + dz * fs[5], dx * fs[6] + dy * fs[7] + dz * fs[8],
            dx * fs[9] + dy * fs[10] + dz * fs[11], dx, dy, dz)


@njit(inline="always", **JIT)
def _nearer(state, X, Y, h, fs, L, t, g, rr):
    """Fold the triangle of row ``t``, factor ``g``, into ``state = (best d^2, P - b, 1 - f)``
    (if strictly nearer)."""
    best, Px, Py, Pz, G = state
    qx, qy, qz, d2 = _tri32(X, Y, h, rr, fs, L, t)
    take = d2 < best                                # exact ties go to the lowest index
    return ((d2 if take else best), (qx if take else Px), (qy if take else Py),
            (qz if take else Pz), (F32(g) if take else G))


@njit(inline="always", **JIT)
def _nearest_start(px, n, fs):
    """Frame coordinates of pixel ``n``, ``X^2 + Y^2`` and the empty nearest-state.

    ``X = Y = 0`` for a colour on the axis to float32 precision (see ``_AXIS_SNAP32``).
    """
    X, Y, h, dx, dy, dz = frame_coords(px[3 * n], px[3 * n + 1], px[3 * n + 2], fs)
    rr = X * X + Y * Y
    grey = rr <= _SNAP32 * (rr + h * h)
    X = F0 if grey else X
    Y = F0 if grey else Y
    rr = F0 if grey else rr
    return X, Y, h, dx, dy, dz, rr, (F32(np.inf), F0, F0, F0, F0)


@njit(inline="always", **JIT)
def _nearest_store(px, out, n, st, dx, dy, dz):
    """``c' = c + (1 - f) (P - c)`` from the final nearest-state."""
    _, Px, Py, Pz, G = st
    out[3 * n] = px[3 * n] + G * (Px - dx)
    out[3 * n + 1] = px[3 * n + 1] + G * (Py - dy)
    out[3 * n + 2] = px[3 * n + 2] + G * (Pz - dz)


@block_kernel()
@njit(**JIT)
def _nearest4_kernel(px, out, scratch, fs, L, tc, g):
    """Nearest mode on one block of up to four triangles (tuples ``tc``, ``g``), state in registers.

    The four triangles are written out as calls (inlined by numba, so there is no loop for LLVM
    to fail to unroll) and the pixel loop vectorises.
    """
    t0, t1, t2, t3 = tc[0:11], tc[11:22], tc[22:33], tc[33:44]     # rows of _TC numbers
    for n in range(px.shape[0] // 3):
        X, Y, h, dx, dy, dz, rr, st = _nearest_start(px, n, fs)
        st = _nearer(st, X, Y, h, fs, L, t0, g[0], rr)
        st = _nearer(st, X, Y, h, fs, L, t1, g[1], rr)
        st = _nearer(st, X, Y, h, fs, L, t2, g[2], rr)
        st = _nearer(st, X, Y, h, fs, L, t3, g[3], rr)
        _nearest_store(px, out, n, st, dx, dy, dz)


@njit(**JIT)
def _nearest_group(px, src, dst, fs, L, tc, g):
    """Fold four triangles (tuples ``tc``, ``g``) into the nearest-state of every pixel.

    ``src``/``dst`` hold the state ``(best d^2, P - b, 1 - f)`` interleaved, 5 numbers per
    pixel. The four triangles are written out as calls (inlined by numba, so there is no loop for
    LLVM to fail to unroll) and the pixel loop vectorises.
    """
    t0, t1, t2, t3 = tc[0:11], tc[11:22], tc[22:33], tc[33:44]     # rows of _TC numbers
    for n in range(px.shape[0] // 3):
        X, Y, h, dx, dy, dz, rr, _ = _nearest_start(px, n, fs)
        st = (src[5 * n], src[5 * n + 1], src[5 * n + 2], src[5 * n + 3], src[5 * n + 4])
        st = _nearer(st, X, Y, h, fs, L, t0, g[0], rr)
        st = _nearer(st, X, Y, h, fs, L, t1, g[1], rr)
        st = _nearer(st, X, Y, h, fs, L, t2, g[2], rr)
        st = _nearer(st, X, Y, h, fs, L, t3, g[3], rr)
        dst[5 * n], dst[5 * n + 1], dst[5 * n + 2], dst[5 * n + 3], dst[5 * n + 4] = st


@block_kernel(scratch=10 * BLOCK)
@njit(**JIT)
def _nearest8_kernel(px, out, S, fs, L, tc0, g0, tc1, g1):
    """Nearest mode on one block of five to eight triangles, two groups of four.

    The state goes through ``S``, ``10 BLOCK`` float32 scratch (double-buffered: a select
    written back in place would become a masked store, slow on some CPUs).
    """
    m = px.shape[0] // 3
    A, B = S[:5 * BLOCK], S[5 * BLOCK:]
    for n in range(m):
        A[5 * n] = np.inf
        A[5 * n + 1] = F0
        A[5 * n + 2] = F0
        A[5 * n + 3] = F0
        A[5 * n + 4] = F0
    _nearest_group(px, A, B, fs, L, tc0, g0)
    _nearest_group(px, B, A, fs, L, tc1, g1)
    st = A
    for n in range(m):
        _nearest_store(px, out, n, (st[5 * n], st[5 * n + 1], st[5 * n + 2], st[5 * n + 3],
                                    st[5 * n + 4]),
                       px[3 * n] - F32(fs[0]), px[3 * n + 1] - F32(fs[1]),
                       px[3 * n + 2] - F32(fs[2]))


@block_kernel()
@njit(**JIT)
def _nearest_kernel_any(px, out, scratch, fs, L, tc, g):
    """Nearest mode on one block, any number of triangles (arrays; a plain, scalar loop)."""
    for n in range(px.shape[0] // 3):
        X, Y, h, dx, dy, dz, rr, st = _nearest_start(px, n, fs)
        for j in range(len(g)):
            st = _nearer(st, X, Y, h, fs, L, tc[_TC * j:_TC * (j + 1)], g[j], rr)
        _nearest_store(px, out, n, st, dx, dy, dz)


@block_kernel()
@njit(**JIT)
def _soft_kernel(px, out, scratch, fs, L, tc, g, inv_s2):
    """Soft mode on one block, float64, weights normalised online (``exp`` is a libm call)."""
    for n in range(px.shape[0] // 3):
        X, Y, h, dx, dy, dz = _coords64(px[3 * n], px[3 * n + 1], px[3 * n + 2], fs)
        rr = X * X + Y * Y
        low = np.inf
        wsum = Ax = Ay = Az = 0.0
        for j in range(len(g)):
            qx, qy, qz, d2 = _tri64(X, Y, h, rr, fs, L, tc, j)
            new_low = min(low, d2)
            keep = math.exp((new_low - low) * inv_s2) if wsum > 0.0 else 0.0
            w = math.exp((new_low - d2) * inv_s2)
            low = new_low
            gw = w * g[j]
            wsum = wsum * keep + w
            Ax = Ax * keep + gw * (qx - dx)
            Ay = Ay * keep + gw * (qy - dy)
            Az = Az * keep + gw * (qz - dz)
        inv = 1.0 / wsum
        out[3 * n] = px[3 * n] + Ax * inv
        out[3 * n + 1] = px[3 * n + 1] + Ay * inv
        out[3 * n + 2] = px[3 * n + 2] + Az * inv


@njit(**JIT)
def _closest_kernel(px, fs, L, tc, P, d):
    """``P[j, n]`` (RGB) and ``d[j, n]`` for every triangle ``j`` and point ``n`` (float64).

    Serial: a diagnostic (it checks the filter's geometry against the exact distance).
    """
    k = d.shape[0]
    for n in range(px.shape[0] // 3):
        X, Y, h, dx, dy, dz = _coords64(px[3 * n], px[3 * n + 1], px[3 * n + 2], fs)
        rr = X * X + Y * Y
        for j in range(k):
            qx, qy, qz, d2 = _tri64(X, Y, h, rr, fs, L, tc, j)
            P[j, n, 0] = fs[0] + qx
            P[j, n, 1] = fs[1] + qy
            P[j, n, 2] = fs[2] + qz
            d[j, n] = math.sqrt(d2)


@block_kernel(out_width=1)
@njit(**JIT)
def _index_kernel(px, idx, scratch, fs, L, tc, g):
    """Nearest triangle of every pixel of a block (``g[j] = j``; any ``k``, arrays)."""
    for n in range(px.shape[0] // 3):
        X, Y, h, dx, dy, dz, rr, st = _nearest_start(px, n, fs)
        for j in range(len(g)):
            st = _nearer(st, X, Y, h, fs, L, tc[_TC * j:_TC * (j + 1)], g[j], rr)
        idx[n] = np.int32(st[4])


#: Triangles the SIMD nearest kernel handles, in groups of four (padded); more use a scalar loop.
#: (One compiled kernel serves every k up to this; a wider one would cost seconds of compiling.)
UNROLL = 8


def _nearest_args(structure, g):
    """``(kernel, extra args)`` for the nearest mode.

    Up to :data:`UNROLL` triangles: the tables padded with copies of triangle 0 (which never
    win: a tie goes to the lowest index) to one group of four (``k <= 4``, the fused kernel) or
    two (tuples: parallel kernels take no nested tuples); each kernel is compiled only when a
    structure needs it. More: the flat arrays for the generic kernel.
    """
    tc = _triangle_consts(structure)
    k = structure.k
    if k > UNROLL:
        return _nearest_kernel_any, (tc, np.asarray(g, dtype=np.float64))
    pad = UNROLL - k
    tc = np.concatenate([tc, np.tile(tc[:_TC], pad)])
    g = np.concatenate([g, np.full(pad, g[0])])
    if k <= 4:
        return _nearest4_kernel, (const_tuple(tc[:4 * _TC]), const_tuple(g[:4]))
    return _nearest8_kernel, (const_tuple(tc[:4 * _TC]), const_tuple(g[:4]),
                              const_tuple(tc[4 * _TC:]), const_tuple(g[4:]))


def closest_on_triangles(points, structure):
    """Closest point on every triangle of ``structure`` and the distance, with the filter kernel.

    Parameters
    ----------
    points : array_like, shape (..., 3)
    structure : Structure

    Returns
    -------
    P : float64 array, shape (k, N, 3)
    d : float64 array, shape (k, N)

    ``points`` are taken as float32 (like the filter's input); the arithmetic is float64.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]])
    >>> P, d = closest_on_triangles([[1.0, 0.0, 1.0]], s)
    >>> np.round(P[0, 0], 6).tolist(), round(float(d[0, 0]), 6)
    ([1.0, 0.5, 0.5], 0.707107)
    """
    px, _ = as_pixels(points)
    fr = structure.frame
    P = np.empty((structure.k, px.shape[0], 3))
    d = np.empty((structure.k, px.shape[0]))
    _closest_kernel(px.reshape(-1), frame_consts(fr), fr.L, _triangle_consts(structure), P, d)
    return P, d


def nearest_index(points, structure) -> np.ndarray:
    """Index of the nearest triangle of every colour, as the ``nearest`` filter decides it.

    ``argmin_i d_i(c)``; exact ties (closest points on the shared axis, whose squared distances
    are computed canonically, see the module docstring) go to the lowest index.

    Parameters
    ----------
    points : array_like, shape (..., 3)
    structure : Structure

    Returns
    -------
    numpy.ndarray
        int32 array of shape ``points.shape[:-1]``.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> nearest_index([[0.9, 0.1, 0.1], [0.1, 0.1, 0.8]], s).tolist()
    [0, 2]
    """
    structure.validate(role="target")
    px, shape = as_pixels(points)
    idx = np.empty(px.shape[0], dtype=np.int32)
    if px.shape[0]:
        fr = structure.frame
        _index_kernel(px.reshape(-1), idx, frame_consts(fr), F32(fr.L),
                      _triangle_consts(structure), np.arange(structure.k, dtype=np.float64))
    return idx.reshape(shape[:-1])


def nearest_index_reference(points, structure) -> np.ndarray:
    """float64 reference of :func:`nearest_index` (exact 3-D distances, same tie rule).

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> nearest_index_reference([[0.9, 0.1, 0.1]], s).tolist()
    [0]
    """
    arr = np.asarray(points, dtype=np.float64)
    c = arr.reshape(-1, 3)
    d, P = zip(*(triangle_distance(c, structure.black, structure.white, t)
                 for t in structure.vertices), strict=False)
    return _ref_index(c, np.stack(P), np.stack(d), structure).reshape(arr.shape[:-1])


def _ref_index(c, P, d, structure):
    """``argmin_i d_i``, exact ties to the lowest index, with canonical on-axis distances.

    Where the closest point ``P_i`` lies on the axis (within ``_REF_AXIS_EPS L``), ``d_i^2`` is
    recomputed as ``r^2 + (h - clamp(h, lo_i, hi_i))^2`` (``[lo_i, hi_i]`` the triangle's extent
    along the axis), a value that does not depend on how triangle ``i`` was computed, so colours
    behind several triangles tie exactly; ``np.argmin`` takes the first of equal minima.
    """
    fr = structure.frame
    _, r, h = fr.to_cylindrical(c)
    _, r_p, _ = fr.to_cylindrical(P)                          # (k, N)
    _, r_t, h_t = fr.to_cylindrical(np.asarray(structure.vertices, dtype=np.float64))
    flat = r_t <= AXIS_EPS * fr.L
    lo = np.where(flat, np.minimum(0.0, h_t), 0.0)[:, None]
    hi = np.where(flat, np.maximum(fr.L, h_t), fr.L)[:, None]
    canonical = r * r + (h - np.clip(h, lo, hi)) ** 2
    d2 = np.where(r_p <= _REF_AXIS_EPS * fr.L, canonical, d ** 2)
    return np.argmin(d2, axis=0)                              # ties to the lowest index


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------

def _nearest(px, structure, f, sigma):
    out = np.empty_like(px)
    if px.shape[0]:
        fr = structure.frame
        kernel, args = _nearest_args(structure, 1.0 - f)
        kernel(px.reshape(-1), out.reshape(-1), const_tuple(frame_consts(fr)), F32(fr.L), *args)
    return out


def _soft(px, structure, f, sigma):
    out = np.empty_like(px)
    if px.shape[0]:
        fr = structure.frame
        _soft_kernel(px.reshape(-1), out.reshape(-1), frame_consts(fr), fr.L,
                     _triangle_consts(structure), 1.0 - f, 1.0 / sigma ** 2)
    return out


#: Filter modes, name -> ``fn(px (N,3) float32, structure, factors (k,), sigma) -> (N,3) float32``.
FILTER_MODES = {"nearest": _nearest, "soft": _soft}


def _check(structure, mode, modes):
    if mode not in modes:
        raise ValueError(f"mode: expected one of {sorted(modes)}, got {mode!r}")
    structure.validate(role="target")


def structural_filter(rgb, structure, factor=1.0, mode="nearest", sigma=0.05) -> np.ndarray:
    """Scale the distance of every colour to its triangle by ``factor`` (METHOD.md).

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Linear RGB colours; not modified.
    structure : Structure
        Its triangles ``(black, white, vertices[i])`` (a vertex may lie on the axis).
    factor : float or sequence of float
        One factor for all triangles or one per triangle (any finite number).
    mode : str
        A key of :data:`FILTER_MODES`: ``"nearest"`` or ``"soft"``.
    sigma : float
        Width of the soft weights in working-space RGB units (``soft`` mode only).

    Returns
    -------
    numpy.ndarray
        float32 array of the shape of ``rgb``.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]])
    >>> structural_filter(np.array([[1.0, 0.0, 1.0]], np.float32), s, 0.0).round(6).tolist()
    [[1.0, 0.5, 0.5]]
    """
    _check(structure, mode, FILTER_MODES)
    f = _factors(factor, structure.k)
    s = _sigma(sigma)
    px, shape = as_pixels(rgb)
    return FILTER_MODES[mode](px, structure, f, s).reshape(shape)


# --------------------------------------------------------------------------------------------
# Reference implementation (float64 numpy + the exact 3-D distance)
# --------------------------------------------------------------------------------------------

def _ref_nearest(c, P, d, f, sigma, structure):
    i = _ref_index(c, P, d, structure)
    Pi = np.take_along_axis(P, i[None, :, None], axis=0)[0]
    return c + (1.0 - f[i])[:, None] * (Pi - c)


def _ref_soft(c, P, d, f, sigma, structure):
    d2 = d ** 2
    w = np.exp(-(d2 - d2.min(axis=0)) / sigma ** 2)
    w /= w.sum(axis=0)
    return c + np.einsum("jn,jnc->nc", w * (1.0 - f)[:, None], P - c[None])


_REFERENCE_MODES = {"nearest": _ref_nearest, "soft": _ref_soft}


def structural_filter_reference(rgb, structure, factor=1.0, mode="nearest",
                                sigma=0.05) -> np.ndarray:
    """float64 numpy reference of :func:`structural_filter` (uses ``triangle_distance``).

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]])
    >>> structural_filter_reference([[1.0, 0.0, 1.0]], s, 0.0).round(6).tolist()
    [[1.0, 0.5, 0.5]]
    """
    _check(structure, mode, _REFERENCE_MODES)
    f = _factors(factor, structure.k)
    s = _sigma(sigma)
    arr = np.asarray(rgb, dtype=np.float64)
    c = arr.reshape(-1, 3)
    d, P = zip(*(triangle_distance(c, structure.black, structure.white, t)
                 for t in structure.vertices), strict=False)
    out = _REFERENCE_MODES[mode](c, np.stack(P), np.stack(d), f, s, structure)
    return out.reshape(arr.shape)
