"""
Gamut reprojection
==================

Bring colours that an edit pushed outside the gamut (the unit cube of the working space) back
inside (METHOD.md, "Gamut reprojection").

Public API: :func:`gamut_reproject`, :func:`gamut_reproject_reference`, :func:`in_gamut`,
:func:`register_gamut_method`, :data:`GAMUT_METHODS`.

Methods (registry :data:`GAMUT_METHODS`, name -> function; the node layer adds ``aces_rgc``,
which goes through OCIO, with :func:`register_gamut_method`):

- ``"clip"``: per-channel clamp to ``[0, 1]`` (``hdr``: only negatives are clamped to 0).
- ``"preserve_hue"`` (default): move ``c`` towards the axis point ``g = b + clamp(h, 0, L) a``
  (``hdr``: ``g = b + max(h, 0) a``) to the last point of the segment ``g -> c`` inside the gamut,
  in closed form: ``g + s (c - g)`` with ``s = min(1, min_k s_k)`` over the channels that are
  out, ``s_k = (1 - g_k) / (c_k - g_k)`` above 1 and ``s_k = g_k / (g_k - c_k)`` below 0. When
  black or white lie outside the cube the axis point can too; it is clamped into the cube first
  (a decision of this project: METHOD.md assumes an axis inside the gamut).

The ``preserve_hue`` kernel copies blocks of pixels that are all inside, computes the others in
float32 (SIMD), and redoes in float64 the few pixels where that is ill-conditioned (the limiting
channel's ``c_k - g_k`` small while another channel's is not, e.g. near white, where float32
alone would be off by 1e-4). It agrees with :func:`gamut_reproject_reference` to 1e-5.

Guarantees and policy
---------------------
- Colours already inside the gamut (``0 <= c_k <= 1``; ``hdr``: ``c_k >= 0``) are returned bit for
  bit, by every method.
- Without ``hdr`` every output without NaN is inside the cube (the result of ``preserve_hue`` is
  clamped to absorb rounding); with ``hdr`` values above 1 are left alone.
- ``preserve_hue`` keeps ``theta`` and ``h`` of colours with ``0 <= h <= L`` (up to that rounding);
  brighter or darker colours also get ``h`` clamped to the axis.
- NaN: a pixel with a NaN component passes through unchanged. A pixel with an infinite component
  (and no NaN) is clamped channel-wise, as ``clip`` does.
"""

from __future__ import annotations

import numpy as np

from trinodes.method._kernels import (
    BLOCK,
    F0,
    F1,
    F32,
    JIT,
    as_pixels,
    block_kernel,
    njit,  # numba loads when a kernel first runs
)
from trinodes.method.frame import Frame

__all__ = [
    "gamut_reproject",
    "gamut_reproject_reference",
    "in_gamut",
    "register_gamut_method",
    "GAMUT_METHODS",
]


def in_gamut(rgb, hdr: bool = False) -> np.ndarray:
    """Boolean mask ``(...)``: inside the unit cube (``hdr``: no negative component).

    NaN components count as outside.

    Examples
    --------
    >>> in_gamut([[0.5, 0.5, 0.5], [1.2, 0.5, 0.0]]).tolist()
    [True, False]
    >>> in_gamut([[1.2, 0.5, 0.0]], hdr=True).tolist()
    [True]
    """
    c = np.asarray(rgb)
    inside = c >= 0
    if not hdr:
        inside &= c <= 1
    return inside.all(axis=-1)


# --------------------------------------------------------------------------------------------
# clip
# --------------------------------------------------------------------------------------------

def _clip(px, black, white, hdr):
    """Per-channel clamp; NaN stays NaN (numpy's ``clip`` semantics)."""
    return np.maximum(px, np.float32(0)) if hdr else np.clip(px, np.float32(0), np.float32(1))


# --------------------------------------------------------------------------------------------
# preserve_hue (numba)
# --------------------------------------------------------------------------------------------

@njit(inline="always", **JIT)
def _tighter(N, D, n, d):
    """The smaller of the fractions ``N/D`` and ``n/d`` (all >= 0, denominators > 0).

    Compared by cross-multiplication, so the kernel needs one division per pixel, not three.
    """
    take = n * D < N * d
    return (n if take else N), (d if take else D)


@njit(inline="always", **JIT)
def _preserve_pixel(c0, c1, c2, b0, b1, b2, a0, a1, a2, h_max, hi, zero, one, tiny):
    """``preserve_hue`` of one colour in the precision of its arguments.

    ``g = b + clamp(h, 0, h_max) a`` is clamped into ``[0, hi]`` (it is already inside unless black
    or white are outside the cube); ``hi`` is 1, or ``inf`` with ``hdr``. Returns the moved colour,
    whether it moved (out of gamut and no NaN), the limiting denominator ``|c_k - g_k|`` and the
    largest ``|c_k - g_k|`` (their ratio is the condition number of the result). In-gamut and
    NaN colours are not moved.
    """
    h = min(max((c0 - b0) * a0 + (c1 - b1) * a1 + (c2 - b2) * a2, zero), h_max)
    g0 = min(max(b0 + h * a0, zero), hi)
    g1 = min(max(b1 + h * a1, zero), hi)
    g2 = min(max(b2 + h * a2, zero), hi)
    # s = min(1, s_k), s_k = n_k / |c_k - g_k| with n_k = hi - g_k where channel k rises from g
    # to c and g_k where it falls; with g in the cube, channels of c inside [0, hi] have s_k >= 1
    # and do not tighten s
    e0 = abs(c0 - g0)
    e1 = abs(c1 - g1)
    e2 = abs(c2 - g2)
    N = one
    D = one
    N, D = _tighter(N, D, (hi - g0) if c0 > g0 else g0, max(e0, tiny))
    N, D = _tighter(N, D, (hi - g1) if c1 > g1 else g1, max(e1, tiny))
    N, D = _tighter(N, D, (hi - g2) if c2 > g2 else g2, max(e2, tiny))
    s = N / D
    m0 = min(max(g0 + s * (c0 - g0), zero), hi)
    m1 = min(max(g1 + s * (c1 - g1), zero), hi)
    m2 = min(max(g2 + s * (c2 - g2), zero), hi)
    # an infinite component: clamp channel-wise instead
    finite = (abs(c0) < np.inf) & (abs(c1) < np.inf) & (abs(c2) < np.inf)
    m0 = m0 if finite else min(max(c0, zero), hi)
    m1 = m1 if finite else min(max(c1, zero), hi)
    m2 = m2 if finite else min(max(c2, zero), hi)
    outside = (c0 < zero) | (c1 < zero) | (c2 < zero) | (c0 > hi) | (c1 > hi) | (c2 > hi)
    moved = outside & (c0 == c0) & (c1 == c1) & (c2 == c2)     # out of gamut, and no NaN
    return m0, m1, m2, moved, (D if finite else one), max(max(e0, e1), e2)


#: The float32 pass is redone in float64 where ``max_k |c_k - g_k| > _COND * |c_l - g_l|`` (``l``
#: the limiting channel): its error is about ``4e-7 (1 + 2 ratio)``, here below 4e-6.
_COND = 4.0


@njit(**JIT)
def _count_outside(px, hi):
    """Number of pixels of a block outside ``[0, hi]^3`` (NaN counts as inside: it is kept)."""
    count = 0
    for n in range(px.shape[0] // 3):
        c0 = px[3 * n]
        c1 = px[3 * n + 1]
        c2 = px[3 * n + 2]
        out = (c0 < F0) | (c1 < F0) | (c2 < F0) | (c0 > hi) | (c1 > hi) | (c2 > hi)
        count += 1 if out else 0
    return count


@block_kernel(scratch=BLOCK, scratch_dtype=np.uint8)
@njit(**JIT)
def _preserve_kernel(px, out, flags, b, a, h_max, hi):
    """``preserve_hue`` on one block of flat float32 pixels.

    A block wholly inside the gamut (the common case) is copied.
    A float32 pass (SIMD) does every pixel; the few whose result is ill-conditioned (the limiting
    channel's ``c_k - g_k`` small while another's is not, e.g. near white, where float32 would be
    off by 1e-4) are flagged and redone in float64. ``flags`` is uint8 scratch.
    """
    if _count_outside(px, F32(hi)) == 0:
        for n in range(px.shape[0]):
            out[n] = px[n]
        return
    m = px.shape[0] // 3
    b0, b1, b2, a0, a1, a2 = F32(b[0]), F32(b[1]), F32(b[2]), F32(a[0]), F32(a[1]), F32(a[2])
    h32, hi32, cond = F32(h_max), F32(hi), F32(_COND)
    for n in range(m):
        c0 = px[3 * n]
        c1 = px[3 * n + 1]
        c2 = px[3 * n + 2]
        m0, m1, m2, moved, D, e = _preserve_pixel(c0, c1, c2, b0, b1, b2, a0, a1, a2, h32,
                                                  hi32, F0, F1, F32(1e-30))
        out[3 * n] = m0 if moved else c0             # kept pixels are stored bit for bit
        out[3 * n + 1] = m1 if moved else c1
        out[3 * n + 2] = m2 if moved else c2
        flags[n] = np.uint8(moved & (e > cond * D))    # (a conditional here stops SIMD)
    for n in range(m):                               # rare, so the branch is predictable
        if flags[n]:
            m0, m1, m2, _, _, _ = _preserve_pixel(
                np.float64(px[3 * n]), np.float64(px[3 * n + 1]), np.float64(px[3 * n + 2]),
                b[0], b[1], b[2], a[0], a[1], a[2], h_max, hi, 0.0, 1.0, 1e-300)
            out[3 * n] = m0
            out[3 * n + 1] = m1
            out[3 * n + 2] = m2


def _preserve_hue(px, black, white, hdr):
    fr = Frame.from_axis(black, white)
    out = np.empty_like(px)
    if px.shape[0]:
        h_max, hi = (np.inf, np.inf) if hdr else (fr.L, 1.0)
        _preserve_kernel(px.reshape(-1), out.reshape(-1), tuple(map(float, fr.black)),
                         tuple(map(float, fr.a)), h_max, hi)
    return out


# --------------------------------------------------------------------------------------------
# Registry and public API
# --------------------------------------------------------------------------------------------

#: Gamut methods, name -> ``fn(px (N,3) float32 C-contiguous, black (3,), white (3,), hdr) ->
#: (N,3) float32``. A method must return in-gamut pixels unchanged.
GAMUT_METHODS = {"clip": _clip, "preserve_hue": _preserve_hue}


def register_gamut_method(name: str, fn) -> None:
    """Add (or replace) a gamut method, e.g. the node layer's OCIO ``aces_rgc``.

    Examples
    --------
    >>> register_gamut_method("identity_demo", lambda px, b, w, hdr: px.copy())
    >>> "identity_demo" in GAMUT_METHODS
    True
    >>> del GAMUT_METHODS["identity_demo"]
    """
    if not callable(fn):
        raise TypeError(f"gamut method {name!r} must be callable")
    GAMUT_METHODS[str(name)] = fn


def _axis(black, white):
    b = np.asarray(black, dtype=np.float64).reshape(3)
    w = np.asarray(white, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(w))):
        raise ValueError("black, white: expected finite numbers")
    return b, w


def gamut_reproject(rgb, black=(0.0, 0.0, 0.0), white=(1.0, 1.0, 1.0), method="preserve_hue",
                    hdr=False) -> np.ndarray:
    """Bring out-of-gamut colours back into the unit cube (METHOD.md, Gamut reprojection).

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Linear RGB colours; not modified.
    black, white : array_like, shape (3,)
        The illuminant axis of ``preserve_hue`` (usually the target structure's).
    method : str
        A key of :data:`GAMUT_METHODS` (``"clip"``, ``"preserve_hue"``, and what the node layer
        registers).
    hdr : bool
        Scene-referred: only negative components are out of gamut.

    Returns
    -------
    numpy.ndarray
        float32 array of the shape of ``rgb``; in-gamut colours are unchanged bit for bit.

    Examples
    --------
    >>> c = np.array([[1.5, 0.5, 0.5], [0.25, 0.5, 0.75]], np.float32)
    >>> gamut_reproject(c).round(6).tolist()
    [[1.0, 0.75, 0.75], [0.25, 0.5, 0.75]]
    """
    if method not in GAMUT_METHODS:
        raise ValueError(f"method: expected one of {sorted(GAMUT_METHODS)}, got {method!r}")
    b, w = _axis(black, white)
    Frame.from_axis(b, w)  # raises on a degenerate axis
    px, shape = as_pixels(rgb)
    return np.asarray(GAMUT_METHODS[method](px, b, w, bool(hdr)),
                      dtype=np.float32).reshape(shape)


# --------------------------------------------------------------------------------------------
# Reference implementation (float64 numpy)
# --------------------------------------------------------------------------------------------

def _ref_preserve_hue(c, b, w, hdr):
    fr = Frame.from_axis(b, w)
    with np.errstate(invalid="ignore"):
        h = (c - fr.black) @ fr.a
    h = np.maximum(h, 0.0) if hdr else np.clip(h, 0.0, fr.L)
    g = np.clip(fr.black + h[:, None] * fr.a, 0.0, np.inf if hdr else 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = c - g
        s_low = np.where(c < 0, g / (g - c), np.inf)
        s_high = np.where(c > 1, (1.0 - g) / (c - g), np.inf)
        lims = s_low if hdr else np.minimum(s_low, s_high)
        s = np.clip(np.minimum(lims.min(axis=1), 1.0), 0.0, None)
        out = np.clip(g + s[:, None] * d, 0.0, np.inf if hdr else 1.0)
    infinite = np.isinf(c).any(axis=1) & ~np.isnan(c).any(axis=1)
    out[infinite] = np.clip(c[infinite], 0.0, np.inf if hdr else 1.0)
    keep = in_gamut(c, hdr) | np.isnan(c).any(axis=1)
    out[keep] = c[keep]
    return out


def _ref_clip(c, b, w, hdr):
    return np.maximum(c, 0.0) if hdr else np.clip(c, 0.0, 1.0)


_REFERENCE_METHODS = {"clip": _ref_clip, "preserve_hue": _ref_preserve_hue}


def gamut_reproject_reference(rgb, black=(0.0, 0.0, 0.0), white=(1.0, 1.0, 1.0),
                              method="preserve_hue", hdr=False) -> np.ndarray:
    """float64 numpy reference of :func:`gamut_reproject` (``clip`` and ``preserve_hue``).

    Examples
    --------
    >>> gamut_reproject_reference([[1.5, 0.5, 0.5]]).round(4).tolist()
    [[1.0, 0.75, 0.75]]
    """
    if method not in _REFERENCE_METHODS:
        raise ValueError(f"method: expected one of {sorted(_REFERENCE_METHODS)}, got {method!r}")
    b, w = _axis(black, white)
    arr = np.asarray(rgb, dtype=np.float64)
    return _REFERENCE_METHODS[method](arr.reshape(-1, 3), b, w, bool(hdr)).reshape(arr.shape)
