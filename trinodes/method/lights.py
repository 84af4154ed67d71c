"""
Illuminant mixtures
===================

More than one light: ``K`` light colours ``L_j`` and per-pixel weights ``alpha_j(x)`` (the share of
light ``j`` in the irradiance at ``x``), so that the effective illuminant at ``x`` is
``L(x) = sum_j alpha_j(x) L_j`` (docs/METHOD-lights.md). Balancing divides it out per pixel (von
Kries), which puts the diffuse colours of every material back on a single-light triangle about the
black -> white axis, where the structure nodes work unchanged; relighting multiplies it back in,
with the lights as they were or edited.

Public API: :class:`Lights`, :class:`IlluminantFit`, :func:`fit_illuminants`,
:func:`illuminant_map`, :func:`balance`, :func:`relight`, :data:`LIGHTS_VERSION`,
:data:`REC709_LUMINANCE`, :data:`FIT_DEFAULTS`.

Errors a user can cause (a light with a component <= 0, a malformed ``trinodes_lights`` file,
weights that do not match the lights) raise :class:`trinodes.errors.ValidationError`, naming the
field (``lights[1][2]: component must be > 0``).

Estimation (what :func:`fit_illuminants` does, and why)
-------------------------------------------------------
docs/METHOD-lights.md fixes every step and parameter; in short. Under lights ``L_0, L_1`` a
diffuse pixel of reflectance ``rho`` is ``c = E_0 rho*L_0 + E_1 rho*L_1``: each material's colours
fill the 2-D wedge spanned by ``rho*L_0`` and ``rho*L_1``, and the pixel's position in that wedge
*is* its weight, ``alpha_0 = E_0 / (E_0 + E_1)``. In log-chromaticity
``chi(c) = (log R/G, log B/G)``, ``chi(c) = chi(rho) + chi(L(x))``: every material traces a
translated copy of one curve, the lights' own.

1. **Weights for given lights** (the setting of Hsu et al. 2008, "Light mixture estimation for
   spatially varying white balance", who also vote for reflectances along each pixel's possible
   balanced colours). Each pixel votes for its candidate balanced colours ``c / L(beta)``,
   ``beta in [0, 1]``, in a histogram of balanced log-chromaticity; all pixels of a material pass
   through its reflectance, so it is a peak. Peaks become materials greedily, each time the one
   whose wedge explains the most pixels not yet explained (which rejects the spurious peaks where
   two materials' curves cross), and each is moved along the curve until its pixels' mixtures are
   centred on [0, 1]. Each pixel is fitted by non-negative least squares to every wedge; the best
   fit gives its weight and a confidence. Specular highlights (pixels on a material's dichromatic
   plane ``span(rho*L_j, L_j)`` rather than on its wedge) get none. The weights are smoothed by a
   confidence-weighted Gaussian of ``smoothness`` pixels (the mixture varies slowly, as Hsu et al.
   assume; their matting-Laplacian solve is far too slow for 1 s at 1 Mpx), highlights are filled
   by a wider one, and unlit pixels take the weights of the nearest estimated pixel
   (``scipy.ndimage.distance_transform_edt``).
2. **The lights' ratio** ``L_0 / L_1`` (without ``given_lights``): each material's
   log-chromaticities lie on a translate of the lights' curve, so its principal line gives the
   curve's direction and its extent the curve's length (a material seen lit by each light alone
   spans all of it). First from regions of the image connected without a chromaticity jump, then
   from the materials of step 1 without their highlights. A local grey-world or grey-edge estimate
   would instead take every saturated material for a light.
3. **The lights' common colour**: a diagonal change of every light and every reflectance together
   gives the same image, so the diffuse structure cannot fix it. Highlights of dielectrics have
   the light's colour (the dichromatic model): balanced, each lies on a line of rg-chromaticity
   from its material's balanced colour towards the colour the lights still lack; the
   least-squares meeting point of those lines (reweighted against outliers) is divided out of both
   lights. Without such lines the grey-world mean of the balanced image is used instead, and
   ``meta["fit"]["white"]`` says ``"grey_world"``. Steps 1 to 3 alternate at most ``iterations``
   times on a strided copy of at most ``estimate_pixels`` pixels; step 1 then runs on the image.

The lights are sorted warmest first (largest ``log(R / B)``) when estimated, kept in order when
given. ``count`` may be 1 (one light: step 3 alone, weights all 1) or 2; with three or more lights
of different colours a pixel's colour no longer determines its mixture (three light directions
span every colour), so they are refused.

Stated limits: weights come from colour, so a material seen under one mixture only cannot tell its
reflectance from the mixture (its mixtures are centred on 0.5); specular highlights mix the lights
in their own ratios and keep a small error after balancing; two lights of the same colour have no
observable weights (given such lights, the weights are split equally, which balances exactly as
one light would); without highlights the lights' common colour is grey world's guess.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from trinodes.errors import Issue, ValidationError
from trinodes.method._kernels import njit, prange  # numba loads when a kernel first runs
from trinodes.method.structure import jsonable

__all__ = [
    "FIT_DEFAULTS",
    "LIGHTS_VERSION",
    "REC709_LUMINANCE",
    "IlluminantFit",
    "Lights",
    "balance",
    "fit_illuminants",
    "illuminant_map",
    "relight",
]

#: Value of the ``"trinodes_lights"`` key this version reads and writes.
LIGHTS_VERSION = 1

#: Rec.709 / sRGB relative luminance weights: the default when the caller gives none.
REC709_LUMINANCE = (0.2126, 0.7152, 0.0722)

#: Parameters of :func:`fit_illuminants` that are not in its signature (docs/METHOD-lights.md).
FIT_DEFAULTS = {
    "dark": 0.002,          # pixels darker than this times the 99th-percentile luminance: unlit
    "bright": 0.05,         # full confidence from this times the 99th-percentile luminance
    "ratio_bright": 0.1,    # the lights' ratio uses pixels above this times that luminance
    "residual_tol": 0.02,   # relative residual of a wedge fit that still explains a pixel
    "vote_samples": 16,     # mixtures beta voted per pixel
    "vote_bin": 0.01,       # log-chromaticity bin of the vote histogram
    "max_materials": 12,    # most materials taken from the votes
    "candidates": 24,       # highest vote peaks tried as materials
    "min_share": 0.03,      # a material must explain this share of all the pixel weight
    "sample": 8000,         # pixels used to find materials
    "estimate_pixels": 65536,   # lights are estimated on a strided copy of at most this size
    "edge": 0.1,            # log-chromaticity step between neighbours that counts as an edge
    "chord_blur": 1.5,      # pixels: Gaussian blur of the colours whose chords are measured
    "iterations": 4,        # most rounds of weights, ratio and common colour
}

_JSON_KEYS = ("trinodes_lights", "lights")
_OPTIONAL_KEYS = ("working_space", "meta")
_SAME_COLOUR_RAD = math.radians(0.01)


# --------------------------------------------------------------------------------------------
# the lights value


def _is_number(x):
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _type_name(x):
    return {dict: "object", list: "array", str: "string", bool: "boolean",
            type(None): "null"}.get(type(x), type(x).__name__)


def _parse_colors(value, issues, path="lights"):
    """``value`` as a ``(K, 3)`` float64 array of positive finite numbers, or None (issues)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or not value:
        issues.append(Issue(path, f"expected a non-empty array of [r, g, b] colours, got "
                                  f"{_type_name(value) if value != [] else 'an empty array'}"))
        return None
    rows, ok = [], True
    for j, rgb in enumerate(value):
        if isinstance(rgb, np.ndarray):
            rgb = rgb.tolist()
        if not isinstance(rgb, (list, tuple)) or len(rgb) != 3:
            issues.append(Issue(f"{path}[{j}]", "expected 3 numbers [r, g, b]"))
            ok = False
            continue
        for c, x in enumerate(rgb):
            where = f"{path}[{j}][{c}]"
            if not _is_number(x):
                issues.append(Issue(where, f"expected a number, got {_type_name(x)}"))
                ok = False
            elif not math.isfinite(float(x)):
                issues.append(Issue(where, "non-finite number"))
                ok = False
            elif float(x) <= 0.0:
                issues.append(Issue(where, f"component must be > 0 (got {float(x):g}): a light "
                                           f"has some of every primary"))
                ok = False
        rows.append(rgb)
    return np.array(rows, dtype=np.float64) if ok else None


def _luminance_weights(weights):
    w = np.asarray(weights, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(w)) or w.sum() <= 0:
        raise ValueError(f"luminance_weights must be 3 finite numbers with a positive sum, "
                         f"got {w.tolist()}")
    return w


@dataclass(eq=False)
class Lights:
    """``K`` light colours in the working space, each scaled to unit luminance.

    Parameters
    ----------
    colors : array_like, shape (K, 3)
        Linear RGB, every component > 0; stored divided by its luminance
        ``luminance_weights . colour``.
    working_space : str, optional
        Resolved name of the working space (None matches any).
    luminance_weights : array_like, shape (3,)
        Relative luminance weights of the working space (default Rec.709).
    meta : dict
        Free-form information (``fit_illuminants`` puts its statistics in ``meta["fit"]``).

    Raises
    ------
    ValidationError
        A component <= 0, a non-finite number or a malformed array, naming ``lights[j][c]``.

    Examples
    --------
    >>> lights = Lights([[2.0, 2.0, 2.0], [1.0, 0.8, 0.6]])
    >>> lights.k, lights.colors[0].round(6).tolist()
    (2, [1.0, 1.0, 1.0])
    >>> float(lights.colors[1] @ REC709_LUMINANCE)
    1.0
    >>> Lights.from_dict(lights.to_dict()) == lights
    True
    >>> Lights([[1.0, 0.0, 0.5]])
    Traceback (most recent call last):
    ...
    trinodes.errors.ValidationError: lights[0][1]: component must be > 0 (got 0): ...
    """

    colors: np.ndarray
    working_space: str | None = None
    luminance_weights: np.ndarray = REC709_LUMINANCE
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.luminance_weights = _luminance_weights(self.luminance_weights)
        issues = []
        colors = _parse_colors(self.colors, issues)
        if colors is not None:
            y = colors @ self.luminance_weights
            issues += [Issue(f"lights[{j}]", "luminance must be > 0") for j in np.flatnonzero(y <= 0)]
        if issues:
            raise ValidationError(issues)
        # colours already at unit luminance are kept as they are (white stays exactly white)
        self.colors = np.where(np.abs(y - 1.0) > 1e-12, 1.0 / y, 1.0)[:, None] * colors
        self.meta = dict(self.meta) if self.meta is not None else {}

    @property
    def k(self) -> int:
        """Number of lights."""
        return int(self.colors.shape[0])

    def __eq__(self, other):
        if not isinstance(other, Lights):
            return NotImplemented
        return (self.colors.shape == other.colors.shape
                and bool(np.allclose(self.colors, other.colors, rtol=1e-9, atol=1e-12))
                and self.working_space == other.working_space)

    def with_colors(self, colors) -> Lights:
        """A copy with some colours replaced: ``colors`` has ``K`` entries, each a colour or None
        (keep that light).

        Examples
        --------
        >>> Lights([[1, 1, 1], [1, 0.8, 0.6]]).with_colors([None, [3, 3, 3]]).colors.round(6).tolist()
        [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]
        """
        if isinstance(colors, Lights):
            colors = colors.colors
        if isinstance(colors, np.ndarray):
            colors = list(colors)
        if not isinstance(colors, (list, tuple)) or len(colors) != self.k:
            raise ValidationError([Issue("lights_override", f"expected {self.k} colours "
                                                            f"(or null to keep a light)")])
        merged = [self.colors[j] if c is None else c for j, c in enumerate(colors)]
        issues = []
        parsed = _parse_colors(merged, issues, "lights_override")
        if parsed is None:
            raise ValidationError(issues)
        return Lights(parsed, self.working_space, self.luminance_weights, dict(self.meta))

    # ---- JSON form ------------------------------------------------------------------------

    def to_dict(self) -> dict:
        """The ``trinodes_lights: 1`` JSON form (plain Python values)."""
        d = {"trinodes_lights": LIGHTS_VERSION, "working_space": self.working_space,
             "lights": self.colors.tolist()}
        if self.meta:
            d["meta"] = jsonable(self.meta)
        return d

    @classmethod
    def from_dict(cls, d, luminance_weights=REC709_LUMINANCE, source=None) -> Lights:
        """Parse and validate the JSON form, collecting every problem.

        Parameters
        ----------
        d : dict
            ``{"trinodes_lights": 1, "working_space": str or null, "lights": [[r, g, b], ...]}``,
            optionally ``"meta"`` (an object). Unknown keys are errors.
        luminance_weights : array_like, shape (3,)
            Of the working space the lights are used in (the colours are re-normalised with it).
        source : str, optional
            File name prefixed to the error message.

        Raises
        ------
        ValidationError

        Examples
        --------
        >>> Lights.from_dict({"trinodes_lights": 1, "lights": [[1, 1, -1]], "colour": 1})
        Traceback (most recent call last):
        ...
        trinodes.errors.ValidationError: colour: unknown key
        lights[0][2]: component must be > 0 (got -1): a light has some of every primary
        """
        if not isinstance(d, dict):
            raise ValidationError([Issue("", f"expected a JSON object, got {_type_name(d)}")],
                                  source)
        issues = [Issue(k, "missing required key") for k in _JSON_KEYS if k not in d]
        issues += [Issue(str(k)[:40], "unknown key") for k in d
                   if k not in _JSON_KEYS + _OPTIONAL_KEYS]
        version = d.get("trinodes_lights", LIGHTS_VERSION)
        if not (_is_number(version) and not isinstance(version, float)
                and version == LIGHTS_VERSION):
            issues.insert(0, Issue("trinodes_lights", f"unsupported version {version!r:.40} "
                                                      f"(expected {LIGHTS_VERSION})"))
        space = d.get("working_space")
        if space is not None and not isinstance(space, str):
            issues.append(Issue("working_space", f"expected a string, got {_type_name(space)}"))
        meta = d.get("meta") or {}
        if not isinstance(meta, dict):
            issues.append(Issue("meta", f"expected an object, got {_type_name(meta)}"))
        colors = _parse_colors(d["lights"], issues) if "lights" in d else None
        if issues:
            raise ValidationError(issues, source)
        try:
            return cls(colors, space, luminance_weights, meta)
        except ValidationError as exc:
            raise ValidationError(exc.issues, source) from None


def _as_lights(lights, luminance_weights=REC709_LUMINANCE) -> Lights:
    return lights if isinstance(lights, Lights) else Lights(lights, None, luminance_weights)


# --------------------------------------------------------------------------------------------
# balance and relight


def _check_weights(weights, k, shape):
    w = np.asarray(weights)
    if w.ndim == len(shape) and k == 1:
        w = w[..., None]
    if w.shape != tuple(shape) + (k,):
        raise ValidationError([Issue("weights", f"expected shape {tuple(shape) + (k,)} "
                                                f"(one channel per light), got {w.shape}")])
    return w


def illuminant_map(lights, weights) -> np.ndarray:
    """The effective illuminant ``L(x) = sum_j alpha_j(x) L_j / sum_j alpha_j(x)`` per pixel.

    Dividing by the weights' sum makes weights read back from a half-float file exact; a pixel
    whose weights are all zero, negative or non-finite is an error.

    Parameters
    ----------
    lights : Lights or array_like, shape (K, 3)
    weights : array_like, shape (..., K)

    Returns
    -------
    numpy.ndarray
        float64, shape ``(..., 3)``.

    Examples
    --------
    >>> L = illuminant_map([[1, 1, 1], [1, 0.8, 0.6]], np.array([[0.5, 0.5]]))
    >>> (L / L[0, 1]).round(4).tolist()
    [[1.1228, 1.0, 0.8772]]
    """
    lights = _as_lights(lights)
    w = np.asarray(weights, dtype=np.float64)
    if w.shape[-1:] != (lights.k,):
        raise ValidationError([Issue("weights", f"expected {lights.k} channels (one per light), "
                                                f"got shape {w.shape}")])
    total = w.sum(axis=-1)
    bad = ~(np.isfinite(total) & (total > 0)) | (w < 0).any(axis=-1)
    if bad.any():
        raise ValidationError([Issue("weights", f"{int(bad.sum())} pixels have weights that are "
                                                f"negative, non-finite or all zero")])
    return (w @ lights.colors) / total[..., None]


def balance(rgb, lights, weights) -> np.ndarray:
    """Per-pixel von Kries balance ``c_b(x) = c(x) / L(x)``.

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Linear RGB of the working space of ``lights``.
    lights : Lights or array_like, shape (K, 3)
    weights : array_like, shape (..., K)
        ``alpha_j(x)`` (as :func:`fit_illuminants` returns); with ``K = 1`` shape ``(...)`` too.

    Returns
    -------
    numpy.ndarray
        float32, the shape of ``rgb``.

    Examples
    --------
    >>> lights = Lights([[1, 0.8, 0.6], [0.6, 0.8, 1]])
    >>> w = np.array([[1.0, 0.0], [0.0, 1.0]])
    >>> balance(lights.colors * 0.5, lights, w).round(6).tolist()
    [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]]
    """
    c = np.asarray(rgb)
    lights = _as_lights(lights)
    w = _check_weights(weights, lights.k, c.shape[:-1])
    return (c / illuminant_map(lights, w)).astype(np.float32)


def relight(rgb, lights, weights, lights_override=None) -> np.ndarray:
    """Multiply the illuminant back in: ``c(x) = c_b(x) * L'(x)``, ``L'(x) = sum_j alpha_j L'_j``.

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        A balanced image.
    lights : Lights or array_like, shape (K, 3)
    weights : array_like, shape (..., K)
    lights_override : Lights or sequence of K colours (each None to keep that light), optional
        The lights ``L'_j`` (normalised to unit luminance: an override changes a light's colour,
        not its strength). None: the lights as they are, so ``relight(balance(c))`` is ``c``.

    Returns
    -------
    numpy.ndarray
        float32, the shape of ``rgb``.

    Examples
    --------
    >>> lights = Lights([[1, 0.8, 0.6], [0.6, 0.8, 1]])
    >>> w = np.array([[1.0, 0.0], [0.25, 0.75]])
    >>> c = np.array([[0.2, 0.3, 0.4], [0.5, 0.1, 0.2]], np.float32)
    >>> float(np.abs(relight(balance(c, lights, w), lights, w) - c).max()) < 1e-6
    True
    >>> relight(np.ones((1, 3)), lights, w[:1], [[1, 1, 1], None]).round(6).tolist()
    [[1.0, 1.0, 1.0]]
    """
    c = np.asarray(rgb)
    lights = _as_lights(lights)
    target = lights if lights_override is None else lights.with_colors(lights_override)
    w = _check_weights(weights, lights.k, c.shape[:-1])
    return (c * illuminant_map(target, w)).astype(np.float32)


# --------------------------------------------------------------------------------------------
# estimation: shared pieces


class IlluminantFit(NamedTuple):
    """What :func:`fit_illuminants` returns (unpacks as ``lights, weights``)."""

    lights: Lights
    weights: np.ndarray  #: (H, W, K) float32, >= 0, summing to 1


def _log_chroma(px):
    """``(log R/G, log B/G)`` of positive colours, shape ``(..., 2)``."""
    lg = np.log(px)
    return np.stack([lg[..., 0] - lg[..., 1], lg[..., 2] - lg[..., 1]], axis=-1)


def _from_log_chroma(x):
    """A colour (green = 1) of the log-chromaticity ``x``."""
    x = np.asarray(x, dtype=np.float64)
    return np.stack([np.exp(x[..., 0]), np.ones(x.shape[:-1]), np.exp(x[..., 1])], axis=-1)


def _angle(a, b):
    """Angles between RGB vectors (radians), broadcasting over leading axes."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    cos = (a * b).sum(-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def _same_colour(colors) -> bool:
    return bool(np.all(_angle(colors[:, None], colors[None, :]) < _SAME_COLOUR_RAD))


def _wedge_fit(px, sq, a_vec, b_vec):
    """Non-negative least squares of each colour on the wedge ``{a A + b B, a, b >= 0}``.

    Returns ``alpha = a / (a + b)`` (0.5 where ``A`` and ``B`` are parallel) and the relative
    residual ``|c - a A - b B| / |c|``.
    """
    ca, cb = px @ a_vec, px @ b_vec
    gaa, gbb, gab = float(a_vec @ a_vec), float(b_vec @ b_vec), float(a_vec @ b_vec)
    det = gaa * gbb - gab * gab
    ray_a = sq - np.maximum(ca, 0.0) * ca / gaa
    if det <= 1e-12 * gaa * gbb:
        return np.full(px.shape[0], 0.5, np.float32), np.sqrt(np.maximum(ray_a, 0.0) / sq)
    a = (gbb * ca - gab * cb) / det
    b = (gaa * cb - gab * ca) / det
    res2 = sq - (a * ca + b * cb)
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = a / (a + b)
    ray_b = sq - np.maximum(cb, 0.0) * cb / gbb
    alpha = np.where(a < 0, 0.0, np.where(b < 0, 1.0, alpha))
    res2 = np.where(a < 0, ray_b, np.where(b < 0, ray_a, res2))
    return alpha.astype(np.float32), np.sqrt(np.maximum(res2, 0.0) / sq)


class _Pixels(NamedTuple):
    """The colours an estimate works on: an image, its usable pixels and their confidence."""

    image: np.ndarray    # (H, W, 3) float32
    valid: np.ndarray    # (H, W) bool: finite, every channel > 0, not dark
    px: np.ndarray       # (n, 3) float32, the valid pixels in row order
    bright: np.ndarray   # (n,) in (0, 1]: min(1, Y / (bright * Y99))
    level: np.ndarray    # (n,) Y / Y99


@njit(parallel=True, cache=True)
def _luminance_kernel(px, w0, w1, w2, y):
    """Luminance of every pixel, NaN where a channel is not finite or not > 0."""
    for i in prange(px.shape[0]):
        r, g, b = px[i, 0], px[i, 1], px[i, 2]
        if r > 0.0 and g > 0.0 and b > 0.0 and r < np.inf and g < np.inf and b < np.inf:
            y[i] = w0 * r + w1 * g + w2 * b
        else:
            y[i] = np.nan


def _pixels(image, luminance_weights, p) -> _Pixels:
    flat = image.reshape(-1, 3)
    y = np.empty(flat.shape[0], np.float32)
    _luminance_kernel(flat, *(float(w) for w in luminance_weights), y)
    sample = y[:: max(1, y.size // 262144)]
    sample = sample[np.isfinite(sample)]
    if sample.size == 0:
        sample = y[np.isfinite(y)]
    if sample.size == 0:
        raise ValidationError([Issue("image", "no pixel has light in every channel: nothing "
                                              "to estimate lights from")])
    y99 = float(np.percentile(sample, 99.0))
    with np.errstate(invalid="ignore"):
        valid_flat = y > p["dark"] * y99  # False where NaN
    valid = valid_flat.reshape(image.shape[:2])
    px = flat[valid_flat]
    level = y[valid_flat] / y99
    bright = np.minimum(1.0, level / p["bright"])
    return _Pixels(image, valid, px, bright, level)


# --------------------------------------------------------------------------------------------
# step 1: materials and weights for given lights


def _mixtures(colors, n):
    """Colours of the mixtures ``beta L_0 + (1 - beta) L_1`` for ``n`` values of beta."""
    if colors.shape[0] == 1 or _same_colour(colors):
        return colors[:1]
    beta = np.linspace(0.0, 1.0, n)[:, None]
    return beta * colors[0] + (1.0 - beta) * colors[1]


def _vote_peaks(chi, weight, colors, p):
    """Balanced log-chromaticities where many pixels' candidate curves cross (vote peaks)."""
    from scipy import ndimage  # scipy only where the estimate needs it

    mix = _log_chroma(_mixtures(colors, p["vote_samples"]))
    votes = (chi[:, None, :] - mix[None, :, :]).reshape(-1, 2)
    vw = np.repeat(weight / mix.shape[0], mix.shape[0])
    lo = np.percentile(chi, 0.5, axis=0) - mix.max(axis=0) - 5 * p["vote_bin"]
    hi = np.percentile(chi, 99.5, axis=0) - mix.min(axis=0) + 5 * p["vote_bin"]
    nbins = np.clip(np.ceil((hi - lo) / p["vote_bin"]).astype(int), 8, 800)
    cell = np.floor((votes - lo) / (hi - lo) * nbins).astype(np.int64)
    inside = ((cell >= 0) & (cell < nbins)).all(axis=1)
    flat = cell[inside, 0] * nbins[1] + cell[inside, 1]
    hist = np.bincount(flat, weights=vw[inside], minlength=int(nbins[0] * nbins[1]))
    hist = hist.reshape(int(nbins[0]), int(nbins[1]))
    ex = lo[0] + (hi[0] - lo[0]) * np.arange(nbins[0] + 1) / nbins[0]
    ey = lo[1] + (hi[1] - lo[1]) * np.arange(nbins[1] + 1) / nbins[1]
    hist = ndimage.gaussian_filter(hist, 1.0)
    peak = (hist == ndimage.maximum_filter(hist, size=5)) & (hist > 0.01 * hist.max())
    i, j = np.nonzero(peak)
    order = np.argsort(-hist[i, j])[: p["candidates"]]
    cx, cy = 0.5 * (ex[:-1] + ex[1:]), 0.5 * (ey[:-1] + ey[1:])
    return np.stack([cx[i[order]], cy[j[order]]], axis=-1)


def _wedges(rho, colors):
    """The wedge edges ``rho * L_0`` and ``rho * L_-1`` of a reflectance."""
    return rho * colors[0], rho * colors[-1]


def _find_materials(pix: _Pixels, colors, p):
    """Reflectances (unit vectors, balanced by ``colors``) of the image's materials.

    Vote peaks become materials greedily, each time the one whose wedge explains the largest
    weight of pixels not yet explained; each is then refined to the mean balanced colour of the
    pixels it explains.
    """
    n = pix.px.shape[0]
    take = np.linspace(0, n - 1, min(n, p["sample"])).astype(np.int64)
    px, weight = pix.px[take].astype(np.float64), pix.bright[take]
    sq = (px ** 2).sum(-1)
    peaks = _vote_peaks(_log_chroma(px), weight, colors, p)
    rho = _from_log_chroma(peaks)
    rho /= np.linalg.norm(rho, axis=-1, keepdims=True)
    fits = [_wedge_fit(px, sq, *_wedges(r, colors)) for r in rho]
    explained = np.stack([res < p["residual_tol"] for _, res in fits], axis=1)
    remaining, total, chosen = weight.copy(), float(weight.sum()), []
    explained_f = explained.astype(np.float64)
    while len(chosen) < p["max_materials"]:
        gain = remaining @ explained_f
        best = int(np.argmax(gain))
        if gain[best] < p["min_share"] * total:
            break
        chosen.append(best)
        remaining[explained[:, best]] = 0.0
    if not chosen:
        raise ValidationError([Issue("image", "no material is seen under a mixture of these "
                                              "lights (every pixel leaves every wedge)")])
    return np.array([_refine(px, sq, weight, rho[m], colors, p) for m in chosen])


def _plane_fit(px, sq, a_vec, b_vec):
    """Unconstrained least squares on the plane of ``A, B``: ``a / (a + b)`` and the residual."""
    ca, cb = px @ a_vec, px @ b_vec
    gaa, gbb, gab = float(a_vec @ a_vec), float(b_vec @ b_vec), float(a_vec @ b_vec)
    det = gaa * gbb - gab * gab
    a = (gbb * ca - gab * cb) / det
    b = (gaa * cb - gab * ca) / det
    with np.errstate(invalid="ignore", divide="ignore"):
        return a / (a + b), np.sqrt(np.maximum(sq - (a * ca + b * cb), 0.0) / sq)


def _highlight(px, sq, rho, colors, p, wedge_res):
    """Pixels that lie on the dichromatic plane ``span(rho * L_j, L_j)`` of one light with a
    specular part of at least ``2 residual_tol`` of their colour, and fit it at least twice as
    well as their wedge (residual ``wedge_res``): specular highlights."""
    out = np.zeros(px.shape[0], bool)
    for light in colors:
        diffuse = rho * light
        ca, cs = px @ diffuse, px @ light
        gaa, gss, gas = float(diffuse @ diffuse), float(light @ light), float(diffuse @ light)
        det = gaa * gss - gas * gas
        if det <= 1e-12 * gaa * gss:
            continue
        a = (gss * ca - gas * cs) / det
        spec = (gaa * cs - gas * ca) / det
        res = np.sqrt(np.maximum(sq - (a * ca + spec * cs), 0.0) / sq)
        out |= ((res < p["residual_tol"]) & (res < 0.5 * wedge_res) & (a >= 0)
                & (spec * math.sqrt(gss) > 2 * p["residual_tol"] * np.sqrt(sq)))
    return out


def _refine(px, sq, weight, rho, colors, p, rounds=3):
    """Move a reflectance along the lights' curve until its pixels' mixtures are centred.

    With the reflectance shifted along the curve, every pixel's unconstrained mixture shifts by
    about the same ``s``; the shift is taken so that the 2nd and 98th percentiles of the
    material's mixtures are symmetric about 0.5 (so a material seen lit by each light alone spans
    exactly [0, 1]: the peak of the votes, found continuously).
    """
    if colors.shape[0] == 1 or _same_colour(colors):
        return rho
    for _ in range(rounds):
        alpha, res = _plane_fit(px, sq, *_wedges(rho, colors))
        sel = ((res < p["residual_tol"]) & (weight >= 0.5) & (alpha > -0.5) & (alpha < 1.5)
               & ~_highlight(px, sq, rho, colors, p, res))
        if sel.sum() < 10:
            break
        lo, hi = np.percentile(alpha[sel], [2.0, 98.0])
        shift = 0.5 * (lo + hi - 1.0)
        rho = rho * (_mixtures_at(colors, 0.5 + shift) / _mixtures_at(colors, 0.5))
        rho /= np.linalg.norm(rho)
        if abs(shift) < 1e-4:
            break
    return rho


def _mixtures_at(colors, beta):
    return beta * colors[0] + (1.0 - beta) * colors[1]


@njit(cache=True, inline="always")
def _wedge_one(c0, c1, c2, sq, w):
    """Squared residual (not relative) and ``alpha`` of one colour on one wedge (as
    :func:`_wedge_fit`); ``w`` holds ``A, B, gaa, gbb, gab, 1/det, 1/gaa, 1/gbb, degenerate``."""
    ca = c0 * w[0] + c1 * w[1] + c2 * w[2]
    cb = c0 * w[3] + c1 * w[4] + c2 * w[5]
    if w[12] != 0.0:
        return sq - max(ca, 0.0) * ca * w[10], 0.5
    a = (w[7] * ca - w[8] * cb) * w[9]
    b = (w[6] * cb - w[8] * ca) * w[9]
    if a < 0.0:
        return sq - max(cb, 0.0) * cb * w[11], 0.0
    if b < 0.0:
        return sq - max(ca, 0.0) * ca * w[10], 1.0
    return sq - (a * ca + b * cb), a / (a + b)


@njit(cache=True, inline="always")
def _highlight_one(c0, c1, c2, sq, h, tol2, wedge_r2):
    """Whether one colour lies on a dichromatic plane ``h`` (packed as for :func:`_wedge_one`,
    ``D, L``) with a specular part above ``2 tol``, fitting it twice as well as its wedge (whose
    squared residual is ``wedge_r2``; see :func:`_highlight`)."""
    if h[12] != 0.0:
        return False
    ca = c0 * h[0] + c1 * h[1] + c2 * h[2]
    cs = c0 * h[3] + c1 * h[4] + c2 * h[5]
    a = (h[7] * ca - h[8] * cs) * h[9]
    spec = (h[6] * cs - h[8] * ca) * h[9]
    r2 = sq - (a * ca + spec * cs)
    return (r2 < tol2 * sq and r2 < 0.25 * wedge_r2 and a >= 0.0 and spec > 0.0
            and spec * spec * h[7] > 4.0 * tol2 * sq)


@njit(parallel=True, cache=True)
def _fit_kernel(px, bright, wedges, planes, tol, alpha, label, conf, resid):
    tol2 = tol * tol
    for i in prange(px.shape[0]):
        c0, c1, c2 = np.float64(px[i, 0]), np.float64(px[i, 1]), np.float64(px[i, 2])
        sq = c0 * c0 + c1 * c1 + c2 * c2
        best, best_a, best_m = np.inf, 0.0, 0
        for m in range(wedges.shape[0]):
            r2, a = _wedge_one(c0, c1, c2, sq, wedges[m])
            if r2 < best:
                best, best_a, best_m = r2, a, m
        best = max(best, 0.0)
        rel = math.sqrt(best / sq)
        fit = rel / tol
        confidence = bright[i] * math.exp(-fit * fit) if fit < 2.0 else 0.0
        for m in range(planes.shape[0]):  # a highlight may fit another material's wedge best
            if _highlight_one(c0, c1, c2, sq, planes[m], tol2, best):
                confidence = -1.0  # marks a highlight
                break
        alpha[i], label[i], conf[i], resid[i] = best_a, best_m, confidence, rel


def _gram(a, b):
    gaa, gbb, gab = float(a @ a), float(b @ b), float(a @ b)
    det = gaa * gbb - gab * gab
    degenerate = det <= 1e-12 * gaa * gbb
    return np.concatenate([a, b, [gaa, gbb, gab, 0.0 if degenerate else 1.0 / det, 1.0 / gaa,
                                  1.0 / gbb, float(degenerate)]])


def _fit_pixels(pix: _Pixels, colors, materials, p):
    """Best wedge of every valid pixel: weight of light 0, material label, confidence (0 for
    highlights and for pixels no wedge explains), residual."""
    wedges = np.array([_gram(*_wedges(rho, colors)) for rho in materials])
    planes = np.array([_gram(rho * light, light) for rho in materials for light in colors])
    n = pix.px.shape[0]
    alpha, label = np.empty(n, np.float32), np.empty(n, np.int32)
    conf, resid = np.empty(n), np.empty(n)
    _fit_kernel(pix.px, pix.bright.astype(np.float64), wedges, planes,
                float(p["residual_tol"]), alpha, label, conf, resid)
    return alpha, label, conf, resid


def _to_image(valid, values, fill=0.0):
    out = np.full(valid.shape, fill, dtype=np.asarray(values).dtype)
    out[valid] = values
    return out


def _spread(valid, conf, values, smoothness):
    """Normalised convolution of ``values`` by ``conf`` (Gaussian, ``smoothness`` pixels); valid
    pixels left without a confident neighbour (highlights) by a box of half-width
    ``ceil(max(4, 4 smoothness))`` pixels; then every other pixel (unlit) takes the value of the
    nearest one so far."""
    from scipy import ndimage  # scipy only where the estimate needs it

    num, den = values * conf, conf
    if smoothness > 0:
        num = ndimage.gaussian_filter(num, smoothness, mode="nearest", truncate=3.0)
        den = ndimage.gaussian_filter(den, smoothness, mode="nearest", truncate=3.0)
    known = den > 1e-6
    out = np.where(known, num / np.where(known, den, 1.0), 0.0)
    if not known[valid].all():  # holes in lit parts (highlights): a wider, box filter
        wide = 2 * math.ceil(max(4.0, 4.0 * smoothness)) + 1
        num2 = ndimage.uniform_filter(values * conf, wide, mode="nearest")
        den2 = ndimage.uniform_filter(conf, wide, mode="nearest")
        fill = ~known & valid & (den2 > 1e-6)
        out[fill] = num2[fill] / den2[fill]
        known |= fill
    if not known.all():
        if not known.any():
            raise ValidationError([Issue("image", "no pixel fits a material under these lights")])
        _, (iy, ix) = ndimage.distance_transform_edt(~known, return_indices=True)
        out = out[iy, ix]
    return out


class _Estimate(NamedTuple):
    """One estimate of the weights, as images."""

    alpha: np.ndarray      # weight of light 0, smoothed and filled
    label: np.ndarray      # best material, -1 where not valid
    resid: np.ndarray      # relative residual of that wedge, inf where not valid
    conf: np.ndarray       # confidence, 0 where not valid or a highlight
    highlight: np.ndarray  # bool: on a dichromatic plane with a specular part


def _weights_image(pix: _Pixels, colors, materials, smoothness, p) -> _Estimate:
    alpha, label, conf, res = _fit_pixels(pix, colors, materials, p)
    from scipy import ndimage  # scipy only where the estimate needs it

    highlight = _to_image(pix.valid, conf < 0)
    conf_img = _to_image(pix.valid, np.maximum(conf, 0.0))
    # the rim of a highlight is still a little specular: it does not fill the highlight
    conf_img[ndimage.binary_dilation(highlight, iterations=2)] = 0.0
    alpha_img = _spread(pix.valid, conf_img, _to_image(pix.valid, alpha.astype(np.float64)),
                        smoothness)
    return _Estimate(alpha_img, _to_image(pix.valid, label, -1), _to_image(pix.valid, res, np.inf),
                     conf_img, highlight)


# --------------------------------------------------------------------------------------------
# step 2: the lights' ratio


def _light_ratio(pix: _Pixels, p):
    """``chi(L_0) - chi(L_1)``: the lights' curve in log-chromaticity, warmest first."""
    from scipy import ndimage  # scipy only where the estimate needs it

    # a light blur and bright pixels only: noise in dark pixels is large in log-chromaticity
    blurred = ndimage.gaussian_filter(pix.image, (1.0, 1.0, 0.0), mode="nearest")
    level = _to_image(pix.valid, pix.level)
    valid = pix.valid & (level >= p["ratio_bright"]) & (blurred > 0).all(axis=-1)
    chi = np.zeros(valid.shape + (2,))
    chi[valid] = _log_chroma(blurred[valid].astype(np.float64))

    # regions: valid pixels connected without a log-chromaticity jump (material edges, and the
    # fast change inside highlights, cut them)
    inner = valid.copy()
    for axis in (0, 1):
        jump = np.linalg.norm(np.diff(chi, axis=axis), axis=-1) > p["edge"]
        first = [slice(None)] * 2
        first[axis] = slice(0, -1)
        second = [slice(None)] * 2
        second[axis] = slice(1, None)
        inner[tuple(first)] &= ~jump
        inner[tuple(second)] &= ~jump
    lab, _ = ndimage.label(inner)
    sizes = np.bincount(lab.ravel())
    min_size = max(50, int(0.002 * valid.sum()))
    chords = []
    for i in np.flatnonzero(sizes[1:] >= min_size) + 1:
        x = chi[lab == i]
        _, vectors = np.linalg.eigh(np.cov(x.T))
        along = x @ vectors[:, -1]  # the region's main direction of change
        lo_t, hi_t = np.percentile(along, [2.0, 98.0])
        chord = x[along >= hi_t].mean(axis=0) - x[along <= lo_t].mean(axis=0)
        chords.append(chord if chord[0] - chord[1] >= 0 else -chord)
    if not chords:
        raise ValidationError([Issue("image", "no material region is large enough to estimate "
                                              "two lights (give given_lights)")])
    # regions seen lit by each light alone span the whole curve: the longer ones (refined later
    # from the materials, without highlights)
    chords = np.array(chords)
    extents = np.linalg.norm(chords, axis=-1)
    delta = np.median(chords[extents >= 0.5 * extents.max()], axis=0)
    return delta if delta[0] - delta[1] >= 0 else -delta


# --------------------------------------------------------------------------------------------
# step 3: the lights' common colour


def _rg(c):
    return c[..., :2] / c.sum(-1, keepdims=True)


def _white_error(pix: _Pixels, colors, materials, est: _Estimate, p):
    """The colour the lights still have in common with the truth, from balanced highlights.

    With current lights ``G_j`` and true ones ``W * G_j``, a highlight of light ``j`` balanced by
    ``G(x)`` is ``W * (E rho + S g)`` with ``g = G_j / G(x)``; divided by ``g`` it lies on the
    line from ``W * rho / g`` towards ``W``. The light of a highlight is the one with the larger
    weight there.
    """
    valid = pix.valid
    label = est.label[valid]
    use = (label >= 0) & est.highlight[valid]
    alpha = est.alpha[valid][use]
    if colors.shape[0] == 1:
        mix, own = np.broadcast_to(colors[0], (alpha.size, 3)), colors[0]
    else:
        mix = alpha[:, None] * colors[0] + (1.0 - alpha[:, None]) * colors[1]
        own = np.where(alpha[:, None] >= 0.5, colors[0], colors[1])
    g = own / mix
    x = _rg(pix.px[use] / mix / g)
    anchor = _rg(materials[label[use]] / g)
    e = x - anchor
    length = np.linalg.norm(e, axis=-1)
    keep = length > 0.01
    if keep.sum() >= 20:
        e, anchor = e[keep] / length[keep, None], anchor[keep]
        w0 = length[keep] * pix.bright[use][keep]
        proj = np.eye(2)[None] - e[:, :, None] * e[:, None, :]
        white, w = None, w0
        for _ in range(5):  # reweighted: lines that miss the meeting point count less
            a = np.einsum("n,nij->ij", w, proj)
            if np.linalg.eigvalsh(a / w.sum())[0] < 0.02:
                white = None
                break
            white = np.linalg.solve(a, np.einsum("n,nij,nj->i", w, proj, anchor))
            miss = np.linalg.norm(np.einsum("nij,nj->ni", proj, white - anchor), axis=-1)
            w = w0 / (1.0 + (miss / 0.01) ** 2)
        if white is not None and np.all(white > 0) and white.sum() < 1:
            return np.array([white[0], white[1], 1.0 - white.sum()]), "highlights"
    if colors.shape[0] == 1:
        mix = np.broadcast_to(colors[0], pix.px.shape)
    else:
        a0 = est.alpha[valid][:, None]
        mix = a0 * colors[0] + (1.0 - a0) * colors[1]
    grey = (pix.px / mix).mean(axis=0)
    return grey / grey.sum(), "grey_world"


# --------------------------------------------------------------------------------------------
# the estimate


def _unit(colors, lw):
    return colors / (colors @ lw)[:, None]


def _rechord(pix, colors, est, p, lw):
    """Lights whose log-chromaticity difference follows the materials' own lines.

    Each material's log-chromaticities lie on a translate of the lights' curve: its principal
    line (refitted once without pixels more than 3 robust deviations off it) gives a direction and
    its 2nd to 98th percentile range an extent. The direction is the pixel-weighted mean of the
    materials' directions, the extent the median of the wider half of their extents. Pixels used
    are those of each material (their best wedge) that are
    bright, fit it, and are neither a highlight nor within 3 pixels of one; the lights keep their
    geometric mean.
    """
    from scipy import ndimage  # scipy only where the estimate needs it

    valid = pix.valid
    near = ndimage.binary_dilation(est.highlight, iterations=3)[valid]
    label, conf = est.label[valid], np.where(near, 0.0, est.conf[valid])
    # blurred against noise, which lengthens the tails (a blur mixes a material's colours
    # within its wedge; pixels mixed across an edge leave the wedge and are not used)
    blurred = ndimage.gaussian_filter(pix.image, (p["chord_blur"], p["chord_blur"], 0.0),
                                      mode="nearest")[valid].astype(np.float64)
    positive = (blurred > 0).all(axis=-1)
    chi = _log_chroma(np.where(positive[:, None], blurred, 1.0))
    current = _log_chroma(colors[0]) - _log_chroma(colors[1])
    directions, extents, counts = [], [], []
    for m in range(int(label.max()) + 1):
        sel = (label == m) & (conf > 0.5) & (pix.level >= p["ratio_bright"]) & positive
        if sel.sum() < 50:
            continue
        x = chi[sel]
        for _ in range(2):  # principal line, then again without the pixels far off it
            centre = np.median(x, axis=0)
            _, vectors = np.linalg.eigh(np.cov((x - centre).T))
            e = vectors[:, -1] if vectors[:, -1] @ current >= 0 else -vectors[:, -1]
            off = np.abs((x - centre) @ np.array([-e[1], e[0]]))
            x = x[off <= 3.0 * 1.4826 * np.median(off) + 0.005]
        lo_t, hi_t = np.percentile(x @ e, [2.0, 98.0])
        directions.append(e)
        extents.append(hi_t - lo_t)
        counts.append(x.shape[0])
    if not extents:
        return colors
    directions, extents = np.array(directions), np.array(extents)
    angle = 0.5 * np.angle((np.array(counts) * np.exp(2j * np.arctan2(directions[:, 1],
                                                                        directions[:, 0]))).sum())
    d = np.array([math.cos(angle), math.sin(angle)])
    d = d if d @ current >= 0 else -d
    # materials seen lit by each light alone span the whole curve, the others less
    delta = d * float(np.median(extents[extents >= np.median(extents)]))
    mean = np.sqrt(colors[0] * colors[1])
    return _unit(np.stack([mean * _from_log_chroma(delta / 2),
                           mean * _from_log_chroma(-delta / 2)]), lw)


def _strided(image, most):
    step = max(1, math.ceil(math.sqrt(image.shape[0] * image.shape[1] / most)))
    return image[::step, ::step], step


def _estimate_lights(image, count, lw, smoothness, p):
    small, step = _strided(image, p["estimate_pixels"])
    pix = _pixels(np.ascontiguousarray(small), lw, p)
    if count == 2:
        delta = _light_ratio(pix, p)
        colors = _unit(_from_log_chroma(np.stack([delta / 2, -delta / 2])), lw)
    else:
        colors = np.ones((1, 3)) / lw.sum()
    source, iterations = "grey_world", 0
    for iterations in range(1, p["iterations"] + 1):  # noqa: B007 (the count is reported)
        materials = _find_materials(pix, colors, p)
        est = _weights_image(pix, colors, materials, smoothness / step, p)
        new = colors
        if count == 2:
            new = _rechord(pix, colors, est, p, lw)
        white, source = _white_error(pix, colors, materials, est, p)
        new = _unit(new * white, lw)
        moved = float(_angle(new, colors).max())
        colors = new
        if moved < math.radians(0.01):
            break
    if count == 2:
        warmth = np.log(colors[:, 0] / colors[:, 2])
        colors = colors[np.argsort(-warmth, kind="stable")]
    return colors, {"white": source, "iterations": iterations, "stride": step}


def fit_illuminants(rgb, count=2, given_lights=None, smoothness=1.0,
                    luminance_weights=REC709_LUMINANCE, working_space=None,
                    **params) -> IlluminantFit:
    """Estimate the lights of an image and each light's share of every pixel.

    Parameters
    ----------
    rgb : array_like, shape (H, W, 3)
        Linear RGB of the working space (float32 is used without a copy).
    count : int
        Number of lights to estimate, 1 or 2 (ignored when ``given_lights`` are given).
    given_lights : Lights or array_like, shape (K, 3), optional
        Known light colours (from a grey card or highlights): only the weights are estimated.
    smoothness : float
        Standard deviation, in pixels, of the Gaussian that smooths the weights (0: none).
    luminance_weights : array_like, shape (3,)
        Relative luminance weights of the working space (the lights get unit luminance).
    working_space : str, optional
        Recorded in the returned :class:`Lights`.
    **params
        Overrides of :data:`FIT_DEFAULTS`.

    Returns
    -------
    IlluminantFit
        ``lights`` (with ``meta["fit"]``: ``given``, ``materials``, and when estimated ``white``
        (``"highlights"`` or ``"grey_world"``), ``iterations``, ``stride``) and ``weights``,
        ``(H, W, K)`` float32, non-negative, summing to 1.

    Raises
    ------
    ValidationError
        Bad lights or ``count``, or an image with nothing to estimate from.

    Examples
    --------
    >>> lights = Lights([[1.0, 0.8, 0.6], [0.6, 0.8, 1.0]])
    >>> alpha = np.linspace(0, 1, 32)[None, :, None].repeat(8, 0)
    >>> rho = np.where(np.arange(8)[:, None, None] < 4, [0.7, 0.3, 0.2], [0.2, 0.4, 0.6])
    >>> rgb = (rho * (alpha * lights.colors[0] + (1 - alpha) * lights.colors[1])).astype(np.float32)
    >>> fit = fit_illuminants(rgb, given_lights=lights, smoothness=0)
    >>> fit.weights.shape, float(np.abs(fit.weights[..., 0] - alpha[..., 0]).max()) < 1e-3
    ((8, 32, 2), True)
    """
    unknown = set(params) - set(FIT_DEFAULTS)
    if unknown:
        raise TypeError(f"unknown parameters {sorted(unknown)}")
    p = {**FIT_DEFAULTS, **params}
    lw = _luminance_weights(luminance_weights)
    image = np.asarray(rgb, dtype=np.float32)
    if image.ndim != 3 or image.shape[-1] != 3:
        raise ValidationError([Issue("image", f"expected an (H, W, 3) image, got shape "
                                              f"{image.shape}")])
    if not (_is_number(smoothness) and math.isfinite(smoothness) and smoothness >= 0):
        raise ValidationError([Issue("smoothness", f"expected a number >= 0, got {smoothness!r}")])
    meta = {"given": given_lights is not None}
    if given_lights is not None:
        lights = _as_lights(given_lights, lw)
        colors = lights.colors
        working_space = working_space if working_space is not None else lights.working_space
    else:
        if count not in (1, 2) or isinstance(count, bool):
            raise ValidationError([Issue("count", f"expected 1 or 2 lights to estimate, got "
                                                  f"{count!r} (more lights need given_lights)")])
        colors, info = _estimate_lights(image, count, lw, smoothness, p)
        meta.update(info)
    k = colors.shape[0]
    if k == 1 or _same_colour(colors):
        weights = np.full(image.shape[:2] + (k,), 1.0 / k, np.float32)
    elif k > 2:
        raise ValidationError([Issue("given_lights", f"{k} lights of different colours: a "
                                                     f"pixel's colour fixes its mixture of at "
                                                     f"most 2")])
    else:
        pix = _pixels(image, lw, p)
        materials = _find_materials(pix, colors, p)
        alpha = _weights_image(pix, colors, materials, smoothness, p).alpha
        alpha = np.clip(alpha, 0.0, 1.0).astype(np.float32)
        weights = np.stack([alpha, 1.0 - alpha], axis=-1)
        meta["materials"] = int(materials.shape[0])
    return IlluminantFit(Lights(colors, working_space, lw, {"fit": meta}), weights)
