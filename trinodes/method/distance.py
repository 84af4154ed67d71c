"""
Distance to a triangle
======================

Exact Euclidean distance from colours to the closed triangles ``(black, white, t_i)`` of a
structure, and the closest point on them (METHOD.md, "Distance to a triangle").

Public API: :func:`triangle_distance`, :func:`nearest_triangle`, :func:`triangle_distances`,
:func:`structure_params`, :func:`assign_accumulate`, :func:`nearest_margins`.

The closest point follows Ericson's region method (*Real-Time Collision Detection*, 5.1.5): the
Voronoi region of the point (a vertex, an edge or the face) is found from six dot products and the
point is projected on that feature. Degenerate triangles (collinear or coincident corners, e.g. a
vertex on the illuminant axis) have no face, so the closest of their three edges is used instead.

:func:`triangle_distance` works on any triangle in 3-D. The structure kernels
(:func:`nearest_triangle`, :func:`assign_accumulate`) use that every triangle of a structure
contains the axis: in the axis frame, triangle ``i`` lies in the half-plane at ``theta_i``, so
``d_i^2`` is the squared distance normal to that plane plus a 2-D point-triangle distance inside
it, and the normal part alone lets most triangles be skipped. Both give the same distances
(to rounding). All kernels are numba ``prange`` loops computing in float64 whatever the input
dtype.

Ties (METHOD.md: ``argmin_i d_i``, ties to the lowest index) are exact: where the closest point
lies on the axis segment, which every triangle shares (colours behind several triangles, below
black, above white), the structure kernels compute ``d^2`` canonically from quantities that do not
depend on the triangle (the squared distance across the axis plus the height past the clamp), so
equal distances are equal floats and a strict ``<`` keeps the lowest index. (For a non-flat
triangle the 3-D :func:`triangle_distance` computes a closest point on the shared edge from the
shared corners and the colour only, so its exact ties are exact as well.) The fit's sums
(:func:`assign_accumulate`) are bitwise the same whatever the thread count: chunks fixed by the
number of points, added in chunk order.
"""

from __future__ import annotations

import functools

import numpy as np

from trinodes.errors import StructureError
from trinodes.method._kernels import (  # numba loads when a kernel first runs
    JIT_EXACT,
    njit,
    point_coords,
    prange,
)
from trinodes.method.frame import Frame

__all__ = ["triangle_distance", "nearest_triangle", "triangle_distances", "structure_params",
           "assign_accumulate", "nearest_margins"]

#: ``|ab x ac|^2 <= _DEGENERATE_EPS * |ab|^2 |ac|^2`` (sine squared of the corner) counts as flat.
_DEGENERATE_EPS = 1e-20

#: A vertex with ``r <= _FLAT_VERTEX_EPS * L`` is on the axis: its triangle is a segment.
_FLAT_VERTEX_EPS = 1e-12

_JIT = JIT_EXACT

#: :func:`assign_accumulate` sums over fixed chunks of at least ``_ASSIGN_CHUNK_MIN`` points, at
#: most ``_ASSIGN_CHUNKS`` of them, reduced in chunk order: the chunking depends on the number of
#: points only, so the sums (and the fit) are bitwise the same whatever the thread count.
_ASSIGN_CHUNKS = 64
_ASSIGN_BLOCK = 256   # points: a chunk is every ``nchunks``-th block of them

#: A point whose squared distance from the axis line is at most ``_AXIS_SNAP * |c - b|^2`` (8
#: float64 ulps of ``|c - b|``, several times the rounding error of its frame coordinates) is on
#: the axis: the structure kernels take ``x = y = 0`` for it, so a grey is exactly on every
#: triangle (an exact tie, index 0) whatever way its rounding error points.
_AXIS_SNAP = (8.0 * 2.0 ** -53) ** 2
_ASSIGN_CHUNK_MIN = 1024


# --------------------------------------------------------------------------------------------
# scalar kernels


@njit(inline="always", **_JIT)
def _segment(px, py, pz, ax, ay, az, bx, by, bz):
    """Closest point to ``p`` on the segment ``a b`` (a point if ``a == b``)."""
    ex, ey, ez = bx - ax, by - ay, bz - az
    ee = ex * ex + ey * ey + ez * ez
    t = 0.0
    if ee > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey + (pz - az) * ez) / ee
        t = min(max(t, 0.0), 1.0)
    return ax + t * ex, ay + t * ey, az + t * ez


@njit(inline="always", **_JIT)
def _dist2(px, py, pz, qx, qy, qz):
    return (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2


@njit(inline="always", **_JIT)
def _closest_degenerate(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of the three edges of a flat triangle; ties to the first edge."""
    q0 = _segment(px, py, pz, ax, ay, az, bx, by, bz)
    q1 = _segment(px, py, pz, bx, by, bz, cx, cy, cz)
    q2 = _segment(px, py, pz, cx, cy, cz, ax, ay, az)
    d0 = _dist2(px, py, pz, q0[0], q0[1], q0[2])
    d1 = _dist2(px, py, pz, q1[0], q1[1], q1[2])
    d2 = _dist2(px, py, pz, q2[0], q2[1], q2[2])
    if d0 <= d1 and d0 <= d2:
        return q0
    return q1 if d1 <= d2 else q2


@njit(inline="always", **_JIT)
def _closest(px, py, pz, tris, i, degenerate):
    """Closest point to ``p`` on the closed triangle ``tris[i]`` (rows ``a, b, c``).

    Corners are read as scalars: taking ``tris[i]`` views inside a parallel loop costs an atomic
    reference count per call.
    """
    ax, ay, az = tris[i, 0, 0], tris[i, 0, 1], tris[i, 0, 2]
    bx, by, bz = tris[i, 1, 0], tris[i, 1, 1], tris[i, 1, 2]
    cx, cy, cz = tris[i, 2, 0], tris[i, 2, 1], tris[i, 2, 2]
    if degenerate:
        return _closest_degenerate(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz)
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return ax + t * abx, ay + t * aby, az + t * abz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return ax + t * acx, ay + t * acy, az + t * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz)
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return (ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w)


# --------------------------------------------------------------------------------------------
# array kernels


@njit(parallel=True, **_JIT)
def _triangle_kernel(points, tris, degenerate, d_out, p_out):
    for n in prange(points.shape[0]):
        px, py, pz = float(points[n, 0]), float(points[n, 1]), float(points[n, 2])
        qx, qy, qz = _closest(px, py, pz, tris, 0, degenerate)
        d_out[n] = np.sqrt(_dist2(px, py, pz, qx, qy, qz))
        p_out[n, 0] = qx
        p_out[n, 1] = qy
        p_out[n, 2] = qz


@njit(inline="always", **_JIT)
def _closest_in_plane(x, h, L, rt, ht, cc, degenerate):
    """Closest point ``(x, h)`` of the 2-D triangle ``(0,0), (0,L), (rt,ht)``; ``cc = rt^2+ht^2``.

    Ericson's regions with the six dot products written out for a triangle whose first edge is
    the axis ``x = 0``. A flat triangle (``rt ~ 0``) is the axis segment spanning all corners.
    The axis edge's region test uses ``vc = d1 d4 - d3 d2`` in its closed form ``L^2 rt x``,
    whose sign is exact: a point with ``x <= 0`` at a height on the axis segment is always
    given the axis (where its squared distance is computed canonically by the caller).
    """
    if degenerate:
        return 0.0, min(max(h, min(0.0, ht)), max(L, ht))
    if x > 0.0 and rt * (h - L) <= (ht - L) * x and ht * x <= rt * h:
        return x, h   # inside (most colours): the point itself, no division (x = 0, the axis
                      # edge: below, so that its closest point is the same for every triangle)
    d1 = L * h
    d2 = rt * x + ht * h
    if d1 <= 0.0 and d2 <= 0.0:
        return 0.0, 0.0
    d3 = L * (h - L)
    d4 = d2 - ht * L
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, L
    vc = L * L * rt * x  # = d1 d4 - d3 d2, without the cancellation
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return 0.0, L * (d1 / (d1 - d3))
    d5 = L * (h - ht)
    d6 = d2 - cc
    if d6 >= 0.0 and d5 <= d6:
        return rt, ht
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return t * rt, t * ht
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return t * rt, L + t * (ht - L)
    denom = 1.0 / (va + vb + vc)
    w = vc * denom
    return rt * w, L * (vb * denom) + ht * w


@njit(inline="always", **_JIT)
def _axis_coords(points, n, fp):
    """``(x, y, h, x^2 + y^2)`` of point ``n`` in the axis frame, ``x = y = 0`` on the axis to
    float64 precision."""
    x, y, h = point_coords(points, n, fp)
    rr = x * x + y * y
    if rr <= _AXIS_SNAP * (rr + h * h):
        x = y = rr = 0.0
    return x, y, h, rr


@njit(inline="always", **_JIT)
def _plane_coords(x, y, tp, i):
    """``(xr, z, bound)``: the point along and across triangle ``i``'s half-plane, and the lower
    bound of its ``d^2`` (the part normal to the plane, plus the in-plane part behind the axis)."""
    xr = x * tp[i, 0] + y * tp[i, 1]
    z = y * tp[i, 0] - x * tp[i, 1]
    return xr, z, (z * z + xr * xr if xr < 0.0 else z * z)


@njit(inline="always", **_JIT)
def _plane_dist2(xr, z, h, rr, L, tp, i):
    """``(d^2, x_P, h_P)`` to triangle ``i`` of the point at ``(xr, z, h)`` in its frame, ``d^2``
    canonical (``(h - h_P)^2 + x^2 + y^2``) where the closest point is on the axis."""
    qx, qh = _closest_in_plane(xr, h, L, tp[i, 2], tp[i, 3], tp[i, 4], tp[i, 5] != 0.0)
    dh2 = (h - qh) ** 2
    return (dh2 + rr if qx == 0.0 else z * z + (xr - qx) ** 2 + dh2), qx, qh


@njit(inline="always", **_JIT)
def _nearest_one(points, n, fp, tp):
    """Nearest triangle of point ``n``: ``(index, d^2, x_P, h_P)``, ties to the lowest index.

    In the frame of the axis each triangle lies in the half-plane at ``theta_i``; the distance
    splits into the part normal to that plane and a 2-D distance inside it. The normal part
    (plus the in-plane part on the far side of the axis) bounds ``d^2`` from below and lets most
    triangles be skipped. When the closest point is on the axis (``x_P == 0``) the squared
    distance is computed canonically, ``(h - h_P)^2 + (x^2 + y^2)``, from quantities that do not
    depend on the triangle, so exact ties (colours behind several triangles, below black, above
    white) are equal floats and the strict ``<`` gives the lowest index.
    """
    x, y, h, rr = _axis_coords(points, n, fp)
    best, bi, bqx, bqh = np.inf, 0, 0.0, 0.0
    for i in range(tp.shape[0]):
        xr, z, bound = _plane_coords(x, y, tp, i)
        if bound >= best:  # d^2 >= bound (to rounding where d^2 is canonical: then a skipped
            continue       # triangle is at most a rounding-level tie, never an exact one)
        dd, qx, qh = _plane_dist2(xr, z, h, rr, fp[12], tp, i)
        if dd < best:  # strict: ties go to the lowest index
            best, bi, bqx, bqh = dd, i, qx, qh
    return bi, best, bqx, bqh


@njit(parallel=True, **_JIT)
def _nearest_kernel(points, fp, tp, idx_out, d_out, p_out, want_point):
    for n in prange(points.shape[0]):
        i, dd, qx, qh = _nearest_one(points, n, fp, tp)
        if dd == np.inf:  # a non-finite point: no distance, no closest point
            dd = qx = qh = np.nan
        idx_out[n] = i
        d_out[n] = np.sqrt(dd)
        if want_point:
            for j in range(3):  # P = b + h_P a + x_P (cos theta_i u + sin theta_i v)
                p_out[n, j] = (fp[j] + qh * fp[9 + j]
                               + qx * (tp[i, 0] * fp[3 + j] + tp[i, 1] * fp[6 + j]))


@njit(inline="always", **_JIT)
def _nearest_two(points, n, fp, tp, slack):
    """``(index, d^2)`` of point ``n``'s nearest triangle (as :func:`_nearest_one`, except where
    two distances tie to rounding) and its angular margin: ``(d_2 - d_1 - slack) / rho``, where
    ``d_2`` is the distance to the next triangle and ``rho`` the point's distance to the axis
    (0 where ``d_2 - d_1 <= slack``, as for every colour on the axis segment; ``inf`` beyond the
    slack on the axis, where a turn changes no distance, or with one triangle)."""
    x, y, h, rr = _axis_coords(points, n, fp)
    best, second, bi = np.inf, np.inf, 0
    for i in range(tp.shape[0]):
        xr, z, bound = _plane_coords(x, y, tp, i)
        if bound >= second:
            continue
        dd, _, _ = _plane_dist2(xr, z, h, rr, fp[12], tp, i)
        if dd < best:
            best, second, bi = dd, best, i
        elif dd < second:
            second = dd
    margin = np.sqrt(second) - np.sqrt(best) - slack
    if not margin > 0.0:
        return bi, best, 0.0
    return bi, best, margin / np.sqrt(rr) if rr > 0.0 else np.inf


@njit(inline="always", **_JIT)
def _assign_one(points, weights, fp, tp, labels, want_d, sums, c, n):
    """Point ``n`` of :func:`_assign_kernel`, into the sums of chunk ``c``."""
    w = float(weights[n])
    if w == 0.0:   # (skipped: no triangle)
        labels[n] = -1
        return
    i, dd, _, _ = _nearest_one(points, n, fp, tp)
    labels[n] = i
    sums[c, i, 0] += w * float(points[n, 0])
    sums[c, i, 1] += w * float(points[n, 1])
    sums[c, i, 2] += w * float(points[n, 2])
    sums[c, i, 3] += w
    if want_d:
        sums[c, i, 4] += w * np.sqrt(dd)


@njit(parallel=True, **_JIT)
def _assign_kernel(points, weights, fp, tp, nchunks, labels, want_d):
    """Nearest triangle of every point and the per-triangle weighted sums (those of the
    distances only if ``want_d``): summed per chunk, the chunks added in chunk order."""
    n_pts, k = points.shape[0], tp.shape[0]
    # per chunk and triangle: sum w*c (3), sum w, sum w*d; rows of 8 doubles (a cache line)
    # plus a spare row per chunk, so that two threads never write to one cache line
    sums = np.zeros((nchunks, k + 1, 8))
    n_blocks = (n_pts + _ASSIGN_BLOCK - 1) // _ASSIGN_BLOCK
    for c in prange(nchunks):
        # chunk c: every nchunks-th block, so that the threads' shares of the chunks spread over
        # all the points (the points of weight 0, skipped, may sit together)
        for b in range(c, n_blocks, nchunks):
            for n in range(b * _ASSIGN_BLOCK, min(n_pts, (b + 1) * _ASSIGN_BLOCK)):
                _assign_one(points, weights, fp, tp, labels, want_d, sums, c, n)
    out = np.zeros((k + 1, 8))
    for c in range(nchunks):   # in chunk order (here: no Python loop over the chunks)
        for i in range(k + 1):
            for j in range(8):
                out[i, j] += sums[c, i, j]
    return out


@njit(parallel=True, **_JIT)
def _margin_kernel(points, fp, tp, slack, labels, margins):
    """Nearest triangle and angular margin of every point (see :func:`_nearest_two`); a kernel
    of its own, compiled only where it is used."""
    for n in prange(points.shape[0]):
        labels[n], _, margins[n] = _nearest_two(points, n, fp, tp, slack)


# --------------------------------------------------------------------------------------------
# Python API


def _points(points):
    """``points`` as a C-contiguous float32/float64 ``(N, 3)`` array, and the leading shape."""
    arr = np.asarray(points)
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    if arr.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {arr.shape}")
    return np.ascontiguousarray(arr.reshape(-1, 3)), arr.shape[:-1], arr.dtype


def _triangle(b, w, t):
    """Corners as a ``(1, 3, 3)`` float64 array and whether the triangle is flat."""
    tri = np.array([b, w, t], dtype=np.float64).reshape(1, 3, 3)
    ab, ac = tri[0, 1] - tri[0, 0], tri[0, 2] - tri[0, 0]
    cross = np.cross(ab, ac)
    flat = (cross.dot(cross) <= _DEGENERATE_EPS * ab.dot(ab) * ac.dot(ac)
            or not np.all(np.isfinite(tri)))
    return tri, bool(flat)


@functools.lru_cache(maxsize=16)
def _axis_frame(black, white):
    """The frame of an axis (kept: the fit asks for the same one at every iteration)."""
    return Frame.from_axis(black, white)


def structure_params(black, white, vertices):
    """Frame and per-triangle constants the structure kernels take.

    Raises
    ------
    StructureError
        When ``black`` and ``white`` coincide.

    Returns
    -------
    fp : ndarray, shape (13,)
        ``black, u, v, a`` (3 each) and ``L`` of the axis frame.
    tp : ndarray, shape (k, 6)
        Per triangle: ``cos theta_i, sin theta_i, r_i, h_i, r_i^2 + h_i^2`` and 1.0 where the
        vertex is on the axis (the triangle is a segment), else 0.0.

    Examples
    --------
    >>> fp, tp = structure_params((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0.5, 0.5, 0.5]])
    >>> fp.shape, tp.shape, tp[:, 5].tolist()
    ((13,), (2, 6), [0.0, 1.0])
    """
    try:
        frame = _axis_frame(tuple(np.asarray(black, np.float64).reshape(3).tolist()),
                            tuple(np.asarray(white, np.float64).reshape(3).tolist()))
    except ValueError as exc:
        raise StructureError(f"white: {exc}") from None
    theta, r, h = frame.to_cylindrical(np.asarray(vertices, dtype=np.float64).reshape(-1, 3))
    flat = r <= _FLAT_VERTEX_EPS * frame.L
    fp = np.concatenate([frame.black, frame.u, frame.v, frame.a, [frame.L]])
    tp = np.stack([np.cos(theta), np.sin(theta), np.where(flat, 0.0, r), h, r * r + h * h,
                   flat.astype(np.float64)], axis=1)
    return np.ascontiguousarray(fp), np.ascontiguousarray(tp)


def triangle_distance(points, b, w, t):
    """Distance from each point to the closed triangle ``(b, w, t)`` and the closest point.

    Parameters
    ----------
    points : array_like, shape (N, 3) or (..., 3)
        Colours; float32 input gives float32 results, anything else float64. The arithmetic is
        float64 either way.
    b, w, t : array_like, shape (3,)
        Corners of the triangle (any triangle: flat or single-point ones are handled).

    Returns
    -------
    d : ndarray, shape (N,)
        Euclidean distance ``|c - P(c)|``.
    P : ndarray, shape (N, 3)
        Closest point of the triangle (interior, edge or corner).

    Examples
    --------
    >>> d, P = triangle_distance([[1.0, 0.0, 1.0]], (0, 0, 0), (1, 1, 1), (1, 0, 0))
    >>> round(float(d[0]), 6), np.round(P[0], 6).tolist()
    (0.707107, [1.0, 0.5, 0.5])
    """
    pts, lead, dtype = _points(points)
    tri, flat = _triangle(b, w, t)
    d = np.empty(pts.shape[0], dtype=dtype)
    P = np.empty((pts.shape[0], 3), dtype=dtype)
    _triangle_kernel(pts, tri, flat, d, P)
    return d.reshape(lead), P.reshape(lead + (3,))


def nearest_triangle(points, structure, return_point=False):
    """Index of the nearest triangle of a structure for each point, and the distance to it.

    Parameters
    ----------
    points : array_like, shape (N, 3) or (..., 3)
        Colours (float32 gives float32 distances and points).
    structure : Structure
        Its triangles ``(black, white, vertices[i])``; the axis must not be degenerate.
    return_point : bool
        Also return the closest point ``P_i(c)`` on the nearest triangle.

    Returns
    -------
    index : ndarray of intp, shape (N,)
        ``argmin_i d_i(c)``; exact ties go to the lowest index (0 for a non-finite point).
    d : ndarray, shape (N,)
        The distance to that triangle (NaN, and NaN ``P``, for a non-finite point).
    P : ndarray, shape (N, 3)
        Only with ``return_point``: the closest point on it.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> idx, d = nearest_triangle([[0.9, 0.1, 0.1], [0.1, 0.1, 0.8]], s)
    >>> idx.tolist()
    [0, 2]
    """
    pts, lead, dtype = _points(points)
    fp, tp = structure_params(structure.black, structure.white, structure.vertices)
    n = pts.shape[0]
    idx = np.empty(n, dtype=np.intp)
    d = np.empty(n, dtype=dtype)
    P = np.empty((n if return_point else 1, 3), dtype=dtype)
    _nearest_kernel(pts, fp, tp, idx, d, P, bool(return_point))
    if return_point:
        return idx.reshape(lead), d.reshape(lead), P.reshape(lead + (3,))
    return idx.reshape(lead), d.reshape(lead)


def _segment_dist2(px, py, ax, ay, bx, by):
    """Squared 2-D distance from the points ``(px, py)`` to the segment ``a b`` (numpy)."""
    ex, ey = bx - ax, by - ay
    ee = ex * ex + ey * ey
    t = np.clip(((px - ax) * ex + (py - ay) * ey) / ee, 0.0, 1.0) if ee > 0 else 0.0
    return (px - ax - t * ex) ** 2 + (py - ay - t * ey) ** 2


def triangle_distances(points, black, white, vertices):
    """Distance from each point to every triangle of a structure, ``(k, N)`` float64.

    Vectorised numpy (no compiled kernel): in the axis frame, the squared distance normal to the
    triangle's half-plane plus the 2-D distance inside it (0 inside the triangle, else the
    nearest of its edges). Equal to :func:`triangle_distance` to rounding.

    Examples
    --------
    >>> d = triangle_distances([[0.9, 0.1, 0.1]], (0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 0, 1]])
    >>> d.shape, bool(d[0, 0] < d[1, 0])
    ((2, 1), True)
    """
    fp, tp = structure_params(black, white, vertices)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - fp[0:3]
    x, y, h, L = p @ fp[3:6], p @ fp[6:9], p @ fp[9:12], fp[12]
    out = np.empty((tp.shape[0], p.shape[0]))
    for i, (c, s, rt, ht) in enumerate(tp[:, :4]):
        xr, z = x * c + y * s, y * c - x * s
        d2 = np.minimum(np.minimum(_segment_dist2(xr, h, 0.0, 0.0, 0.0, L),
                                   _segment_dist2(xr, h, 0.0, L, rt, ht)),
                        _segment_dist2(xr, h, rt, ht, 0.0, 0.0))
        if rt > 0:   # inside: on the inner side of all three edges
            inside = ((xr >= 0) & (rt * (h - L) - (ht - L) * xr <= 0)
                      & (ht * xr - rt * h <= 0))
            d2 = np.where(inside, 0.0, d2)
        out[i] = np.sqrt(z * z + d2)
    return out


def assign_chunks(n: int) -> int:
    """Number of chunks :func:`assign_accumulate` splits ``n`` points into (from ``n`` only).

    Examples
    --------
    >>> assign_chunks(10), assign_chunks(10_000), assign_chunks(10 ** 7)
    (1, 10, 64)
    """
    return max(1, min(_ASSIGN_CHUNKS, -(-n // _ASSIGN_CHUNK_MIN)))


def assign_accumulate(points, weights, black, white, vertices, distances=True):
    """Nearest-triangle labels and per-triangle weighted sums in one pass (used by the fit).

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        float32 or float64, finite.
    weights : ndarray, shape (N,)
        Non-negative; a point of weight 0 is skipped (label -1, in no sum).
    black, white, vertices
        The structure.
    distances : bool
        Whether to sum the distances (``wsum_d`` is 0 otherwise: a little faster).

    Returns
    -------
    labels : ndarray of int32, shape (N,)
    wsum_c : ndarray, shape (k, 3)
        ``sum w c`` over the points of each triangle.
    wsum : ndarray, shape (k,)
        ``sum w``.
    wsum_d : ndarray, shape (k,)
        ``sum w d``.

    The sums are bitwise reproducible: the points are split into :func:`assign_chunks` ``(N)``
    chunks (independent of the thread count; chunk ``c`` is every ``nchunks``-th block of 256
    points from block ``c``), each summed in point order, and the chunks are added in chunk
    order.

    Examples
    --------
    >>> out = assign_accumulate(np.array([[0.8, 0.1, 0.1]]), np.ones(1), (0, 0, 0), (1, 1, 1),
    ...                         [[1, 0, 0], [0, 0, 1]])
    >>> out[0].tolist(), out[2].tolist()
    ([0], [1.0, 0.0])
    """
    pts, _, _ = _points(points)
    fp, tp = structure_params(black, white, vertices)
    n = pts.shape[0]
    labels = np.empty(n, dtype=np.int32)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    sums = _assign_kernel(pts, weights, fp, tp, assign_chunks(n), labels, bool(distances))[:-1]
    return labels, sums[:, :3], sums[:, 3], sums[:, 4]


def nearest_margins(points, black, white, vertices, slack=0.0):
    """Nearest-triangle labels and *angular margins* (used by the fit).

    The angular margin of a point is ``(d_2 - d_1 - slack) / rho``: how much nearer its nearest
    triangle is than the next (``d_2``), less ``slack``, over the point's distance ``rho`` to
    the axis; 0 where that is not positive (as on the axis segment, which every triangle holds),
    ``inf`` with one triangle or, beyond the slack, on the axis. Turning a triangle by ``D``
    radians about the axis changes a point's distance to it by at most ``rho D``, so a point
    keeps its nearest triangle while no vertex turns by half its angular margin. Where
    ``d_2 - d_1 <= slack`` the label may differ from :func:`assign_accumulate`'s (a tie to
    rounding); elsewhere it is the same.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        float32 or float64, finite.
    black, white, vertices
        The structure.
    slack : float
        A number >= 0 (else ValueError).

    Returns
    -------
    labels : ndarray of int32, shape (N,)
    margins : ndarray, shape (N,)

    Examples
    --------
    >>> labels, margins = nearest_margins([[0.8, 0.1, 0.1]], (0, 0, 0), (1, 1, 1),
    ...                                   [[1, 0, 0], [0, 0, 1]])
    >>> labels.tolist(), bool(margins[0] > 0)
    ([0], True)
    """
    if not slack >= 0:
        raise ValueError(f"slack must be a number >= 0, got {slack!r}")
    pts, _, _ = _points(points)
    fp, tp = structure_params(black, white, vertices)
    labels = np.empty(pts.shape[0], dtype=np.int32)
    margins = np.empty(pts.shape[0])
    _margin_kernel(pts, fp, tp, float(slack), labels, margins)
    return labels, margins
