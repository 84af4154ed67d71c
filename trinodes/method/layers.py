"""
Layers
======

Masks from a structure: the membership of every colour in its triangles (METHOD.md, "Layers";
the paper's future work), to weight other operators.

Public API: :func:`structure_layers`, :func:`all_layers`, :func:`structure_layers_reference`,
:data:`LAYER_MODES`.

Modes (registry :data:`LAYER_MODES`):

- ``"soft"``: with the bracketing of recoloring, ``layer_i0 = 1 - alpha``, ``layer_i1 = alpha``
  and 0 for the other triangles (``layer_0 = 1`` when ``k = 1``), so the layers of a colour sum
  to 1. Continuous; needs a structure valid as a recolor source.
- ``"nearest"``: the hard assignment ``argmin_i d_i`` as 0/1 (ties as in the ``nearest`` filter:
  exact ties, colours whose closest points lie on the shared axis, go to the lowest index).

``chroma_ramp`` multiplies by ``min(1, r / r_min)``, ``r_min = min_chroma * L``, for masks that
spare greys (then the layers no longer sum to 1). NaN colours give NaN in ``soft`` mode.

Accuracy: the ``soft`` kernel computes the hue in float32 (``fast_atan2``) and the membership as
``E + F theta`` per sector, ``F = (sel_i1 - sel_i0) / delta``; like recoloring's sector
amplification ``|Q| = |1 + drho / delta|`` (see :mod:`trinodes.method.recolor`), the slope
``1 / delta`` amplifies the float32 error of ``theta``. For colours at least ``0.02 L`` from the
axis the error against :func:`structure_layers_reference` is about ``1.6e-6 / delta`` (``delta``
in radians): within 1e-5 for sectors of 10 degrees or more (slope up to about 6 per radian;
tested at 15 degrees), about 1e-4 for a 1 degree sector. Closer to the axis the hue itself is
less defined in float32 (error about ``1e-7 |c - b| / r`` radians). ``nearest`` mode is exact
(0/1, ties as in the ``nearest`` filter: exact ties to the lowest index).
"""

from __future__ import annotations

import math

import numpy as np

from trinodes.method._kernels import (
    F1,
    F32,
    JIT,
    TWO_PI,
    as_pixels,
    block_kernel,
    const_tuple,
    fast_atan2,
    frame_consts,
    frame_coords,
    njit,  # numba loads when a kernel first runs
)
from trinodes.method.edit import resolve_triangle
from trinodes.method.filter import nearest_index, nearest_index_reference
from trinodes.method.recolor import KMAX, bracket

__all__ = ["structure_layers", "all_layers", "structure_layers_reference", "LAYER_MODES"]


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------

def _selection(structure, triangles) -> np.ndarray:
    """``(k,)`` 0/1 float64 weights of the selected triangles (None: all)."""
    sel = np.zeros(structure.k)
    if triangles is None:
        sel[:] = 1.0
        return sel
    keys = [triangles] if isinstance(triangles, (int, np.integer, str)) else list(triangles)
    for i, key in enumerate(keys):
        sel[resolve_triangle(structure, key, f"triangles[{i}]")] = 1.0
    return sel


def _r_min(structure, min_chroma) -> float:
    m = float(min_chroma)
    if not (math.isfinite(m) and m > 0.0):
        raise ValueError(f"min_chroma: expected a positive number, got {min_chroma!r}")
    return m * structure.frame.L


# --------------------------------------------------------------------------------------------
# Soft mode kernel
# --------------------------------------------------------------------------------------------

def _membership_rows(structure, sel) -> np.ndarray:
    """Sector rows ``[theta_start, E, F]``: the membership is ``E + F theta`` in the sector.

    In a sector from vertex ``i0`` to ``i1`` the membership of the selection is
    ``sel_i0 (1 - alpha) + sel_i1 alpha``, affine in ``theta``. Row 0 is the wrap-around sector
    (``theta_start = -inf``), row ``j`` the sector starting at the ``j``-th vertex by angle.
    """
    th = structure.angles()
    k = th.size
    order = np.argsort(th, kind="stable")
    nxt = np.roll(order, -1)
    theta0 = th[order]
    delta = np.mod(th[nxt] - theta0, TWO_PI) if k > 1 else np.full(1, TWO_PI)

    def row(start, j, label):
        s0, s1 = sel[order[j]], sel[nxt[j]]
        f = (s1 - s0) / delta[j]
        return (label, s0 - f * start, f)

    rows = [row(theta0[-1] - TWO_PI, k - 1, -np.inf)]
    rows += [row(theta0[j], j, theta0[j]) for j in range(k)]
    return np.array(rows, dtype=np.float64).reshape(-1)


@block_kernel(out_width=1)
@njit(**JIT)
def _soft_kernel(px, out, scratch, fs, rows, inv_rmin):
    """Soft membership of one block; ``inv_rmin`` 0 disables the chroma ramp."""
    for n in range(px.shape[0] // 3):
        x, y, _, _, _, _ = frame_coords(px[3 * n], px[3 * n + 1], px[3 * n + 2], fs)
        th = fast_atan2(y, x)
        E, F = F32(rows[1]), F32(rows[2])
        for j in range(1, len(rows) // 3):
            take = F32(rows[3 * j]) <= th
            E = F32(rows[3 * j + 1]) if take else E
            F = F32(rows[3 * j + 2]) if take else F
        ramp = min(np.sqrt(x * x + y * y) * inv_rmin, F1) if inv_rmin > 0 else F1
        out[n] = (E + F * th) * ramp


def _soft(px, structure, sel, inv_rmin):
    structure.validate(role="source")
    out = np.empty(px.shape[0], dtype=np.float32)
    if px.shape[0]:
        rows = _membership_rows(structure, sel)
        if structure.k <= KMAX:                      # one compiled kernel for every small k:
            pad = np.zeros(3 * (KMAX - structure.k))  # padding sectors start at +inf
            pad[::3] = np.inf
            rows = const_tuple(np.concatenate([rows, pad]))
        _soft_kernel(px.reshape(-1), out, const_tuple(frame_consts(structure.frame)), rows,
                     F32(inv_rmin))
    return out


def _chroma(px, structure) -> np.ndarray:
    """Distance of every colour from the axis (float32)."""
    fr = structure.frame
    d = px - fr.black.astype(np.float32)
    h = d @ fr.a.astype(np.float32)
    return np.linalg.norm(d - h[:, None] * fr.a.astype(np.float32), axis=1)


def _nearest(px, structure, sel, inv_rmin):
    out = sel.astype(np.float32)[nearest_index(px, structure)]
    if inv_rmin > 0:
        out *= np.minimum(_chroma(px, structure) * np.float32(inv_rmin), np.float32(1.0))
    return out


#: Layer modes, name -> ``fn(px (N,3) float32, structure, selection (k,), 1/r_min or 0) -> (N,)``.
LAYER_MODES = {"soft": _soft, "nearest": _nearest}


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------

def _mode(mode, modes):
    if mode not in modes:
        raise ValueError(f"mode: expected one of {sorted(modes)}, got {mode!r}")
    return modes[mode]


def structure_layers(rgb, structure, triangles=None, mode="soft", chroma_ramp=False,
                     min_chroma=0.02) -> np.ndarray:
    """Mask of the colours belonging to the selected triangles (sum of their memberships).

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Linear RGB colours; not modified.
    structure : Structure
        A structure valid as a recolor source for ``soft`` mode (any target for ``nearest``).
    triangles : int, str or sequence of them, optional
        Indices or names of the triangles; all when None.
    mode : str
        A key of :data:`LAYER_MODES`: ``"soft"`` or ``"nearest"``.
    chroma_ramp : bool
        Multiply by ``min(1, r / (min_chroma L))`` to spare greys.
    min_chroma : float
        Chroma, relative to the axis length ``L``, where the ramp reaches 1.

    Returns
    -------
    numpy.ndarray
        float32 mask of shape ``rgb.shape[:-1]``, values in ``[0, 1]``.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...               names=["red", "green", "blue"])
    >>> c = np.array([[0.9, 0.1, 0.1], [0.9, 0.9, 0.1]], np.float32)
    >>> structure_layers(c, s, "red").round(3).tolist()
    [1.0, 0.5]
    """
    fn = _mode(mode, LAYER_MODES)
    structure.validate(role="target")
    sel = _selection(structure, triangles)
    inv_rmin = 1.0 / _r_min(structure, min_chroma) if chroma_ramp else 0.0
    px, shape = as_pixels(rgb)
    return fn(px, structure, sel, inv_rmin).reshape(shape[:-1])


def all_layers(rgb, structure, mode="soft", chroma_ramp=False, min_chroma=0.02) -> np.ndarray:
    """The layer of every triangle, stacked on a last axis of length ``k``.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> all_layers(np.array([[0.9, 0.9, 0.1]], np.float32), s).round(3).tolist()
    [[0.5, 0.5, 0.0]]
    """
    fn = _mode(mode, LAYER_MODES)
    structure.validate(role="target")
    inv_rmin = 1.0 / _r_min(structure, min_chroma) if chroma_ramp else 0.0
    px, shape = as_pixels(rgb)
    out = np.empty((px.shape[0], structure.k), dtype=np.float32)
    for i in range(structure.k):
        out[:, i] = fn(px, structure, np.eye(structure.k)[i], inv_rmin)
    return out.reshape(shape[:-1] + (structure.k,))


# --------------------------------------------------------------------------------------------
# Reference implementation (float64 numpy)
# --------------------------------------------------------------------------------------------

def _ref_soft(c, structure, sel):
    structure.validate(role="source")
    theta, _, _ = structure.frame.to_cylindrical(c)
    i0, i1, alpha, _ = bracket(theta, structure.angles())
    return sel[i0] * (1.0 - alpha) + sel[i1] * alpha


def _ref_nearest(c, structure, sel):
    return sel[nearest_index_reference(c, structure)]


_REFERENCE_MODES = {"soft": _ref_soft, "nearest": _ref_nearest}


def structure_layers_reference(rgb, structure, triangles=None, mode="soft", chroma_ramp=False,
                               min_chroma=0.02) -> np.ndarray:
    """float64 numpy reference of :func:`structure_layers`.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> structure_layers_reference([[0.9, 0.9, 0.1]], s, 0).round(3).tolist()
    [0.5]
    """
    fn = _mode(mode, _REFERENCE_MODES)
    structure.validate(role="target")
    sel = _selection(structure, triangles)
    arr = np.asarray(rgb, dtype=np.float64)
    c = arr.reshape(-1, 3)
    out = fn(c, structure, sel)
    if chroma_ramp:
        _, r, _ = structure.frame.to_cylindrical(c)
        out = out * np.minimum(r / _r_min(structure, min_chroma), 1.0)
    return out.reshape(arr.shape[:-1])
