"""
Recoloring
==========

Edit the colours of an image by moving the coloured vertices of its triangular structure
(METHOD.md, "Recoloring"; paper, "Image Editing").

Public API: :func:`recolor`, :func:`recolor_reference`, :func:`recolor_warnings`,
:func:`vertex_rotations`, :func:`bracket`, :data:`TURNS_TOL`.

A colour with cylindrical coordinates ``(theta, r, h)`` in the frame of the source structure is
bracketed by the two vertices around its hue angle, projected cylindrically on both triangles,
carried along with their target vertices (barycentric coordinates in each half-plane), and the two
edited projections are blended in cylindrical coordinates.

Two implementations, which agree to 1e-5 (tested):

- :func:`recolor_reference`: float64 numpy, METHOD.md step by step;
- :func:`recolor` (the default): a fused numba kernel, ``prange`` over blocks of pixels, float32
  arithmetic (SIMD), one ``atan2`` and one ``sin``/``cos`` pair per pixel as branch-free
  polynomials (about 1e-7). Inside a sector the three outputs are affine in ``theta``, so the
  per-structure constants are six coefficients per sector (:func:`_sector_coefs`), picked by
  selects over at most :data:`KMAX` sectors (more use a generic, scalar kernel).

Decisions where METHOD.md is open
---------------------------------
- ``turns_deg`` rule (the project's reading of METHOD.md step 4): the turns are taken *relative
  to the source*, ``dturns_j = turns'_j - turns_j`` (a source without ``turns_deg`` counts as all
  zeros). When ``theta_j + dturns_j`` agrees with the target vertex's angle to within
  :data:`TURNS_TOL` radians (modulo 2 pi), ``rho_j`` is the wrapped angle change moved onto the
  branch that ``dturns_j`` names (so it equals ``dturns_j`` up to that tolerance, and the target
  vertex is hit exactly); otherwise, or when the target has no ``turns_deg``, ``rho_j`` is the
  wrapped change. METHOD.md compares ``theta_j + turns'_j`` with the target angle; the two
  readings coincide for a source without turns (every structure that is not itself an edit), and
  only the relative one keeps "``S' = S`` is the identity" true for *every* ``S``: a structure
  whose turns are whole turns (``rotate_deg: 360``, or an edited structure file reused as a
  source) would otherwise rotate a vertex by 360 degrees against itself. It also makes chained
  edits compose: ``edit(S1, rotate 10)`` against ``S1`` rotates by 10 degrees whatever ``S1``'s
  turns.
- Accuracy of the fast kernel: inside a sector ``theta' = P + Q theta`` in float32 with the
  sector amplification ``Q = 1 + (rho_i1 - rho_i0) / delta``, so the float32 error of ``theta``
  (its ``atan2`` and the cancellation in ``P + Q theta``, worst near ``theta = +-pi``) is
  amplified by ``|Q|``: the output error is about ``2e-7 |Q| r``. The 1e-5 agreement with
  :func:`recolor_reference` therefore holds for ``|Q|`` up to about 50 (e.g. a 1 degree sector
  whose two vertices are rotated 49 degrees apart; tested), which covers ordinary edits
  (``|Q|`` stays near 1 unless a vertex is turned by many times the width of its sectors);
  beyond that the error grows in proportion to ``|Q|`` (about 1e-5 at ``|Q| = 100``, 5e-5 at
  500 for ``r = 0.5``).
- A target vertex counts as on the axis when its radius is at most ``AXIS_EPS * L'``.
- Non-finite input pixels give non-finite (NaN) output; nothing is raised.
- Different ``working_space`` names are not checked here (the node layer resolves spaces).

The kernel plumbing (JIT options, fast trigonometry, the block driver) is in
:mod:`trinodes.method._kernels`.
"""

from __future__ import annotations

import math

import numpy as np

from trinodes.errors import StructureError
from trinodes.method._kernels import (
    F32,
    JIT,
    TWO_PI,
    as_pixels,
    block_kernel,
    const_tuple,
    fast_atan2,
    fast_sincos,
    frame_consts,
    frame_coords,
    njit,  # numba loads when a kernel first runs
)
from trinodes.method.frame import AXIS_EPS

__all__ = [
    "recolor",
    "recolor_reference",
    "recolor_warnings",
    "vertex_rotations",
    "bracket",
    "TURNS_TOL",
]

#: Radians within which ``theta_j + turns_j`` must match the target angle for ``turns_deg`` to
#: count.
TURNS_TOL = 1e-4


# --------------------------------------------------------------------------------------------
# Bracketing and vertex rotations
# --------------------------------------------------------------------------------------------

def bracket(theta, vertex_theta):
    """Bracketing of hue angles by vertex angles (METHOD.md, Recoloring step 1).

    Parameters
    ----------
    theta : array_like
        Hue angles (radians), any shape ``S``.
    vertex_theta : array_like
        ``(k,)`` vertex angles (radians), pairwise distinct modulo 2 pi.

    Returns
    -------
    i0, i1 : int arrays of shape ``S``
        The vertex at or below ``theta`` (going round) and the one that follows it.
    alpha : float64 array of shape ``S``
        Position in the sector, in ``[0, 1)``.
    delta : float64 array of shape ``S``
        Angular width of the sector (``2 pi`` when ``k = 1``).

    Examples
    --------
    >>> i0, i1, alpha, delta = bracket([0.5, -3.0], [0.0, 1.0])
    >>> i0.tolist(), i1.tolist(), np.round(alpha, 3).tolist()
    ([0, 1], [1, 0], [0.5, 0.432])
    """
    theta = np.asarray(theta, dtype=np.float64)
    vt = np.asarray(vertex_theta, dtype=np.float64).reshape(-1)
    k = vt.size
    diff = np.mod(theta[..., None] - vt, TWO_PI)
    i0 = np.argmin(diff, axis=-1)
    order = np.argsort(vt, kind="stable")
    successor = np.empty(k, dtype=np.intp)
    successor[order] = np.roll(order, -1)
    i1 = successor[i0]
    widths = np.mod(vt[successor] - vt, TWO_PI) if k > 1 else np.full(1, TWO_PI)
    delta = widths[i0]
    alpha = np.take_along_axis(diff, i0[..., None], axis=-1)[..., 0] / delta
    return i0, i1, alpha, delta


def _wrap(x):
    """Wrap angles into ``(-pi, pi]``."""
    y = np.mod(np.asarray(x, dtype=np.float64) + math.pi, TWO_PI) - math.pi
    return np.where(y <= -math.pi, y + TWO_PI, y)


def vertex_rotations(source, target) -> np.ndarray:
    """Rotation ``rho_j`` (radians) of every vertex from ``source`` to ``target`` (step 4).

    ``rho_j = wrap(theta'(t'_j) - theta_j)`` in ``(-pi, pi]``, 0 for a target vertex on the axis,
    and the branch named by the turns of ``target`` relative to ``source``,
    ``dturns_j = target.turns_deg[j] - source.turns_deg[j]`` (source turns 0 when absent), when
    ``theta_j + dturns_j`` matches the target angle (within :data:`TURNS_TOL`), so that 190
    degrees differs from -170 degrees and ``vertex_rotations(s, s)`` is 0 for every ``s``.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure(black=[0, 0, 0], white=[1, 1, 1], vertices=[[0.9, 0.2, 0.2]])
    >>> f = s.frame
    >>> th, r, h = f.to_cylindrical(s.vertices)
    >>> t = Structure(black=[0, 0, 0], white=[1, 1, 1],
    ...               vertices=f.from_cylindrical(th + np.radians(190), r, h),
    ...               turns_deg=[190.0])
    >>> round(float(np.degrees(vertex_rotations(s, t)[0])), 6)
    190.0
    """
    th = np.asarray(source.angles(), dtype=np.float64)
    fr_t = target.frame
    th_t, r_t, _ = fr_t.to_cylindrical(np.asarray(target.vertices, dtype=np.float64))
    rho = _wrap(th_t - th)
    turns = getattr(target, "turns_deg", None)
    if turns is not None:
        turns = np.radians(np.asarray(turns, dtype=np.float64).reshape(-1))
        src_turns = getattr(source, "turns_deg", None)
        if src_turns is not None:                    # relative to the source's own turns
            turns = turns - np.radians(np.asarray(src_turns, dtype=np.float64).reshape(-1))
        agrees = np.abs(_wrap(th + turns - th_t)) <= TURNS_TOL
        branch = rho + TWO_PI * np.round((turns - rho) / TWO_PI)
        rho = np.where(agrees, branch, rho)
    return np.where(r_t <= AXIS_EPS * fr_t.L, 0.0, rho)


def _check_pair(source, target) -> None:
    """Raise :class:`StructureError` unless ``source -> target`` is a valid recolor."""
    source.validate(role="source")
    target.validate(role="target")
    if target.k != source.k:
        raise StructureError(
            f"target.vertices: expected {source.k} vertices like the source, got {target.k}")


# --------------------------------------------------------------------------------------------
# Warnings
# --------------------------------------------------------------------------------------------

def _label(structure, i: int) -> str:
    names = getattr(structure, "names", None)
    return f"vertex {i} ({names[i]!r})" if names else f"vertex {i}"


def recolor_warnings(source, target) -> list[str]:
    """Plain-text warnings about a recolor ``source -> target`` (empty when all is well).

    A sector whose edited angular width ``delta + rho_i1 - rho_i0`` is negative means a vertex was
    rotated past its neighbour: the hue order of that sector folds (the result stays continuous).
    A width of zero collapses the sector to a single hue. Both are reported. Structures must
    already be a valid pair (see :func:`recolor`).

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure(black=[0, 0, 0], white=[1, 1, 1],
    ...               vertices=[[0.9, 0.2, 0.2], [0.2, 0.9, 0.2], [0.2, 0.2, 0.9]])
    >>> recolor_warnings(s, s)
    []
    """
    _check_pair(source, target)
    th = np.asarray(source.angles(), dtype=np.float64)
    rho = vertex_rotations(source, target)
    k = th.size
    if k < 2:
        return []
    out = []
    order = np.argsort(th, kind="stable")
    for pos in range(k):
        i0, i1 = int(order[pos]), int(order[(pos + 1) % k])
        width = np.mod(th[i1] - th[i0], TWO_PI) + rho[i1] - rho[i0]
        if width < -1e-12:
            out.append(f"{_label(source, i0)} and {_label(source, i1)} swap order "
                       f"(one was rotated past the other by {np.degrees(-width):.3g} deg): "
                       "the hue order of the sector between them folds")
        elif abs(width) <= 1e-12:
            out.append(f"{_label(source, i0)} and {_label(source, i1)} meet: the sector "
                       "between them collapses to a single hue")
    return out


# --------------------------------------------------------------------------------------------
# Reference implementation (float64 numpy, METHOD.md step by step)
# --------------------------------------------------------------------------------------------

def recolor_reference(rgb, source, target) -> np.ndarray:
    """Recolor ``rgb`` from ``source`` to ``target``: float64 numpy reference of METHOD.md.

    Same contract as :func:`recolor` but returns float64.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure(black=[0, 0, 0], white=[1, 1, 1],
    ...               vertices=[[0.9, 0.2, 0.2], [0.2, 0.9, 0.2], [0.2, 0.2, 0.9]])
    >>> c = np.array([[0.3, 0.5, 0.1]])
    >>> bool(np.allclose(recolor_reference(c, s, s), c))
    True
    """
    _check_pair(source, target)
    c = np.asarray(rgb, dtype=np.float64)
    fs, ft = source.frame, target.frame
    theta, r, h = fs.to_cylindrical(c)
    th_v, r_v, h_v = fs.to_cylindrical(np.asarray(source.vertices, dtype=np.float64))
    _, r_tv, h_tv = ft.to_cylindrical(np.asarray(target.vertices, dtype=np.float64))
    rho = vertex_rotations(source, target)

    i0, i1, alpha, delta = bracket(theta, th_v)                              # step 1

    def edited_projection(j):                                                # steps 2-3
        lam_t = r / r_v[j]
        lam_w = (h - lam_t * h_v[j]) / fs.L
        return lam_t * r_tv[j], lam_w * ft.L + lam_t * h_tv[j]

    r0, h0 = edited_projection(i0)
    r1, h1 = edited_projection(i1)
    theta_out = th_v[i0] + rho[i0] + alpha * (delta + rho[i1] - rho[i0])     # steps 4-5
    r_out = (1.0 - alpha) * r0 + alpha * r1
    h_out = (1.0 - alpha) * h0 + alpha * h1
    return ft.from_cylindrical(theta_out, r_out, h_out)


# --------------------------------------------------------------------------------------------
# Fused numba kernel
# --------------------------------------------------------------------------------------------

def _sector_coefs(source, target) -> np.ndarray:
    """Per-sector coefficients for the kernel, ``(k + 1) * 7`` float64, row-major.

    For a hue ``theta`` in a sector the output is ``theta' = P + Q theta``,
    ``r' = r (A + B theta)`` and ``h' = h L'/L + r (C + D theta)``: METHOD.md steps 2-5 with
    ``alpha`` and ``lambda_t = r / r_j`` expanded (all three are affine in ``theta`` inside a
    sector). Row ``j`` is ``[theta_start, P, Q, A, B, C, D]``; row 0 is the wrap-around sector
    (from the last vertex, shifted by -2 pi, to the first) with ``theta_start = -inf``, row
    ``j >= 1`` the sector that starts at the ``j``-th vertex in increasing angle.
    """
    fs, ft = source.frame, target.frame
    th_v, r_v, h_v = fs.to_cylindrical(np.asarray(source.vertices, dtype=np.float64))
    _, r_tv, h_tv = ft.to_cylindrical(np.asarray(target.vertices, dtype=np.float64))
    rho = vertex_rotations(source, target)
    k = th_v.size
    order = np.argsort(th_v, kind="stable")
    nxt = np.roll(order, -1)
    theta0 = th_v[order]
    delta = np.mod(th_v[nxt] - theta0, TWO_PI) if k > 1 else np.full(1, TWO_PI)
    scale_l = ft.L / fs.L
    r_scale = r_tv / r_v                                  # r'_j / r
    h_coef = (h_tv - h_v * scale_l) / r_v                 # (h'_j - h L'/L) / r

    def row(start, j, label):
        i0, i1 = order[j], nxt[j]
        # theta' = start + rho0 + (1 + q) (theta - start)
        q = (rho[i1] - rho[i0]) / delta[j]
        b = (r_scale[i1] - r_scale[i0]) / delta[j]
        d = (h_coef[i1] - h_coef[i0]) / delta[j]
        return (label, start + rho[i0] - (1.0 + q) * start, 1.0 + q,
                r_scale[i0] - b * start, b, h_coef[i0] - d * start, d)

    rows = [row(theta0[-1] - TWO_PI, k - 1, -np.inf)]
    rows += [row(theta0[j], j, theta0[j]) for j in range(k)]
    return np.array(rows, dtype=np.float64).reshape(-1)


#: Vertices the fast (fully unrolled, SIMD) kernel handles; structures with more use the generic
#: one. The sector table is padded to ``KSMALL`` or ``KMAX`` vertices: two compiled kernels, and
#: few wasted selects for the usual small ``k``.
KMAX = 8
KSMALL = 4


@njit(inline="always", **JIT)
def _sector_of(theta, co, k_rows):
    """Coefficients ``(P, Q, A, B, C, D)`` of the sector of ``theta`` (rows of ``co``).

    Scans ``k_rows`` rows (a compile-time constant in the fast kernel, so the loop unrolls into
    selects kept in registers); rows start at increasing angles, padding rows at ``+inf``.
    """
    P, Q, A, B, C, D = F32(co[1]), F32(co[2]), F32(co[3]), F32(co[4]), F32(co[5]), F32(co[6])
    for j in range(1, k_rows):
        take = F32(co[7 * j]) <= theta
        P = F32(co[7 * j + 1]) if take else P
        Q = F32(co[7 * j + 2]) if take else Q
        A = F32(co[7 * j + 3]) if take else A
        B = F32(co[7 * j + 4]) if take else B
        C = F32(co[7 * j + 5]) if take else C
        D = F32(co[7 * j + 6]) if take else D
    return P, Q, A, B, C, D


@njit(inline="always", **JIT)
def _recolor_pixel(c0, c1, c2, fs, ft, co, scale_l, k_rows):
    """The edited colour of one pixel (float32 arithmetic; constants converted on use)."""
    x, y, h, _, _, _ = frame_coords(c0, c1, c2, fs)
    r = np.sqrt(x * x + y * y)
    th = fast_atan2(y, x)
    P, Q, A, B, C, D = _sector_of(th, co, k_rows)
    r_o = r * (A + B * th)
    h_o = h * scale_l + r * (C + D * th)
    sn, cs = fast_sincos(P + Q * th)
    cx = r_o * cs
    cy = r_o * sn
    return (F32(ft[0]) + h_o * F32(ft[9]) + cx * F32(ft[3]) + cy * F32(ft[6]),
            F32(ft[1]) + h_o * F32(ft[10]) + cx * F32(ft[4]) + cy * F32(ft[7]),
            F32(ft[2]) + h_o * F32(ft[11]) + cx * F32(ft[5]) + cy * F32(ft[8]))


@block_kernel()
@njit(**JIT)
def _recolor_kernel(px, out, scratch, fs, ft, co, scale_l):
    """Fast path, one block of pixels (flat float32 ``px``/``out``): ``co`` is a tuple of
    ``7 (KSMALL + 1)`` or ``7 (KMAX + 1)`` numbers (sector rows).

    ``fs``, ``ft`` (frame constants) and ``co`` (sector rows) are tuples: values, which LLVM keeps
    in registers, where loads from arrays that might alias ``out`` would stop it vectorising.
    """
    for n in range(px.shape[0] // 3):
        c0, c1, c2 = _recolor_pixel(px[3 * n], px[3 * n + 1], px[3 * n + 2], fs, ft, co,
                                    scale_l, len(co) // 7)
        out[3 * n] = c0
        out[3 * n + 1] = c1
        out[3 * n + 2] = c2


@block_kernel()
@njit(**JIT)
def _recolor_kernel_any(px, out, scratch, fs, ft, co, scale_l):
    """Generic path, one block: ``co`` is an array of any number of rows (the scan does not
    unroll)."""
    k_rows = co.shape[0] // 7
    for n in range(px.shape[0] // 3):
        c0, c1, c2 = _recolor_pixel(px[3 * n], px[3 * n + 1], px[3 * n + 2], fs, ft, co,
                                    scale_l, k_rows)
        out[3 * n] = c0
        out[3 * n + 1] = c1
        out[3 * n + 2] = c2


def _run_recolor(px, out, source, target):
    fs, ft = source.frame, target.frame
    co = _sector_coefs(source, target)
    args = (const_tuple(frame_consts(fs)), const_tuple(frame_consts(ft)))
    if source.k <= KMAX:
        pad = np.zeros(7 * ((KSMALL if source.k <= KSMALL else KMAX) - source.k))
        pad[::7] = np.inf                                # padding sectors never start
        _recolor_kernel(px, out, *args, const_tuple(np.concatenate([co, pad])),
                        F32(ft.L / fs.L))
    else:
        _recolor_kernel_any(px, out, *args, co, F32(ft.L / fs.L))


def recolor(rgb, source, target) -> np.ndarray:
    """Recolor an image by moving the vertices of its structure (METHOD.md, Recoloring).

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Linear RGB colours in the working space of the structures; not modified.
    source : Structure
        The structure of the image (every vertex off the axis, angles at least 0.1 deg apart).
    target : Structure
        The edited structure, same ``k``; vertex ``i`` matches source vertex ``i``.

    Returns
    -------
    numpy.ndarray
        float32 array of the shape of ``rgb``.

    Raises
    ------
    StructureError
        If ``source`` is not a valid source, ``target`` not a valid target, or ``k`` differs.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure(black=[0, 0, 0], white=[1, 1, 1],
    ...               vertices=[[0.9, 0.2, 0.2], [0.2, 0.9, 0.2], [0.2, 0.2, 0.9]])
    >>> c = np.array([[0.3, 0.5, 0.1]], np.float32)
    >>> float(np.abs(recolor(c, s, s) - c).max()) < 1e-6
    True
    """
    _check_pair(source, target)
    px, shape = as_pixels(rgb)
    out = np.empty_like(px)
    if px.shape[0]:
        _run_recolor(px.reshape(-1), out.reshape(-1), source, target)
    return out.reshape(shape)
