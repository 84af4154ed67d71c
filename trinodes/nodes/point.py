"""
Point operators
===============

Ordinary grading operators, each the OCIO transform (or the ``oiiotool`` command) of the same
name: ``exposure``, ``cdl``, ``saturation``, ``contrast``, ``grade`` and ``clamp``. Every one is a
:class:`~trinodes.engine.node.ColorNode` whose :meth:`transform` returns a single OCIO transform,
so the engine can fuse a chain of them into one processor. At its default parameters each node is
exactly the identity: it hands its input image on untouched (bit for bit, NaN included).

They work on the pixels in whatever colour space the image is tagged with (a CDL is usually
applied after a ``colorspace`` node to ACEScct) and keep that tag; ``saturation`` takes its luma
weights from the graph's working space.

Public API (ops): ``exposure``, ``cdl``, ``saturation``, ``contrast``, ``grade``, ``clamp``;
:class:`TransformNode` (base class of transform-based point operators), :func:`luma_weights`,
:data:`CDL_STYLES`.

Formulas (``x`` one colour channel, float32)
--------------------------------------------
- ``exposure``: ``x * 2**stops`` (a scale ``MatrixTransform``; ``oiiotool --mulc``).
- ``cdl``: ASC CDL ``(x * slope + offset) ** power`` then saturation about Rec.709 luma (the ASC
  definition), through ``CDLTransform``; ``clamp: asc`` clamps to ``[0, 1]`` after the power and
  after the saturation (``CDL_ASC``), ``none`` (default, for scene-linear and log values) does not
  (``CDL_NO_CLAMP``: negatives pass the power unchanged).
- ``saturation``: ``Y + s (x - Y)`` with ``Y = w . rgb`` and ``w`` from :func:`luma_weights`
  (a ``MatrixTransform``; ``oiiotool --saturate`` for a Rec.709 working space).
- ``contrast``: ``sign(x) * pivot * (|x| / pivot) ** contrast`` (symmetric about 0, so negatives
  stay negative), through ``GradingPrimaryTransform`` (linear style). OCIO evaluates this power
  with its fast approximation: within about 2e-5 relative of the formula.
- ``grade``: ``y = (gain - lift) x + lift``, then ``y ** (1 / gamma)`` for ``y > 0`` (negative
  ``y`` pass through), per channel: Nuke's Grade with black point 0 and white point 1. A
  ``MatrixTransform`` and an ``ExponentTransform`` (``NEGATIVE_PASS_THRU``).
- ``clamp``: ``min(max(x, min), max)`` with either bound optional (a ``RangeTransform``;
  ``oiiotool --clamp``).

Examples
--------
>>> from trinodes.engine import Graph
>>> g = Graph()
>>> _ = g.add("src", "pattern", kind="constant", width=2, height=1, color=[0.1, 0.2, 0.4])
>>> _ = g.add("ev", "exposure", inputs={"image": "src"}, stops=1.0)
>>> g.evaluate("ev").rgb[0, 0].tolist()
[0.20000000298023224, 0.4000000059604645, 0.800000011920929]
"""

from __future__ import annotations

import os

import numpy as np
import PyOpenColorIO as ocio

from ..engine import Choice, ColorNode, FilePath, Float, JSONValue, String, Vector, register
from ..errors import ColorError, Issue
from ..files import file_identity

__all__ = ["TransformNode", "Exposure", "CDL", "Saturation", "Contrast", "Grade", "Clamp",
           "luma_weights", "CDL_STYLES"]

#: ``clamp`` parameter of ``cdl`` -> OCIO CDL style.
CDL_STYLES = {"none": ocio.CDL_NO_CLAMP, "asc": ocio.CDL_ASC}

# Names under which configs offer a CIE XYZ (D65) space, tried in order for luma weights.
_XYZ_SPACES = ("cie_xyz_d65_interchange", "CIE-XYZ-D65", "CIE XYZ-D65 - Display-referred",
               "lin_ciexyzd65_display", "XYZ")
_LUMA_CACHE: dict = {}


# -- luma weights ------------------------------------------------------------------------------

def _linear_response(color, src, dst):
    """The 3x3 matrix ``M`` with ``convert(c) = M @ c`` when ``src -> dst`` is linear, else None."""
    probe = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0], [0.3, 0.5, 0.2],
                      [2.0, 0.25, 4.0]], np.float32)
    try:
        out = color.convert(probe, src, dst).astype(np.float64)
    except ColorError:
        return None
    m = out[:3].T
    expected = probe[3:].astype(np.float64) @ m.T
    scale = np.abs(expected).max() + 1e-12
    if not np.all(np.isfinite(out)) or np.abs(out[3:] - expected).max() > 1e-5 * scale:
        return None
    return m


def luma_weights(color, space=None) -> np.ndarray:
    """Luma (relative luminance) weights ``w`` of a linear colour space, summing to 1.

    The Y row of the space's conversion to CIE XYZ in the config (the first of the
    ``cie_xyz_d65_interchange`` role and the usual XYZ space names), normalised so that white
    ``(1, 1, 1)`` has luma 1. When the config has no XYZ space, or the conversion is not linear
    (a tone-mapping default view transform, a data or log space), the config's default luma
    coefficients (``config.getDefaultLumaCoefs()``) are used instead.

    Parameters
    ----------
    color
        A :class:`~trinodes.color.config.ColorContext`.
    space
        Colour space (default: the working space).

    Returns
    -------
    numpy.ndarray
        ``(3,)`` float64 weights.

    Examples
    --------
    >>> from trinodes.color.config import ColorContext
    >>> ctx = ColorContext.from_sources(graph={"color": {"config": "trinodes://rec709"}}, env={})
    >>> luma_weights(ctx).round(4).tolist()
    [0.2126, 0.7152, 0.0722]
    """
    space = color.resolve_space(space) if space else color.working_space
    key = (color.cache_id, space)
    if key not in _LUMA_CACHE:
        _LUMA_CACHE[key] = _derive_luma(color, space)
    return _LUMA_CACHE[key].copy()


def _derive_luma(color, space):
    if not color.is_data(space):
        for name in _XYZ_SPACES:
            if color.has_space(name):
                m = _linear_response(color, space, name)
                if m is not None and m[1].sum() > 0:
                    return m[1] / m[1].sum()
    coefs = np.array(color.config.getDefaultLumaCoefs(), np.float64)
    return coefs / coefs.sum()


# -- base class --------------------------------------------------------------------------------

class TransformNode(ColorNode):
    """A point operator that is one OCIO transform: implement :meth:`transform`.

    The engine applies it through one processor (fused with its neighbours where it can); when
    OCIO finds the processor a no-op the input passes on unchanged, so neutral parameters are
    exactly the identity (alpha round trips and processor rounding included).
    """

    def transform(self, inputs, p, ctx):
        raise NotImplementedError


# -- exposure ----------------------------------------------------------------------------------

@register
class Exposure(TransformNode):
    """Exposure in stops: multiply colour by ``2 ** stops`` (``oiiotool --mulc``).

    Examples
    --------
    ``{"op": "exposure", "inputs": {"image": "src"}, "params": {"stops": -0.5}}``
    """

    op = "exposure"
    params = (Float("stops", 0.0, min=-64.0, max=64.0, doc="Exposure change in stops."),)

    def transform(self, inputs, p, ctx):
        gain = float(2.0 ** p.stops)
        return ocio.MatrixTransform.Scale([gain, gain, gain, 1.0])


# -- ASC CDL -----------------------------------------------------------------------------------

_CDL_VALUES = {"slope": [1.0, 1.0, 1.0], "offset": [0.0, 0.0, 0.0], "power": [1.0, 1.0, 1.0],
               "saturation": 1.0}


def _cdl_from_file(path, cccid):
    """Load a ``.cc``/``.ccc``/``.cdl`` file; ColorError names the file and the problem."""
    if not os.path.isfile(path):
        raise ColorError(f"CDL file '{path}' not found")
    try:
        return ocio.CDLTransform.CreateFromFile(path, cccid or "")
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ColorError(f"CDL file '{path}': {first}") from exc


@register
class CDL(TransformNode):
    """ASC CDL (slope, offset, power, saturation) through OCIO's CDLTransform.

    ``clamp: asc`` is the ASC's clamped CDL (values end in ``[0, 1]``); ``none`` (default) leaves
    values outside ``[0, 1]`` alone, for scene-linear and log images. ``file`` reads the values from
    a ``.cc``, ``.ccc`` or ``.cdl`` file (relative to the graph's folder; ``cccid`` picks a
    correction by id or index) instead of the parameters.

    Examples
    --------
    ``{"op": "cdl", "params": {"slope": [1.1, 1.0, 0.9], "power": [1.0, 1.0, 1.1],
    "clamp": "asc"}}``
    """

    op = "cdl"
    params = (
        Vector("slope", [1.0, 1.0, 1.0], min=0.0, doc="Per-channel slope (gain), >= 0."),
        Vector("offset", [0.0, 0.0, 0.0], doc="Per-channel offset."),
        Vector("power", [1.0, 1.0, 1.0], min=1e-6, doc="Per-channel power, > 0."),
        Float("saturation", 1.0, min=0.0, max=100.0, doc="ASC saturation (Rec.709 luma)."),
        Choice("clamp", "none", choices=tuple(CDL_STYLES), doc="none, or asc: clamp to [0, 1]."),
        FilePath("file", None, optional=True, must_exist=True, doc=".cc/.ccc/.cdl file with the "
                 "values (relative to the graph's folder)."),
        String("cccid", "", doc="Id (or index) of the correction in a .ccc/.cdl file."),
    )

    def check(self, params, where, ctx):
        if not params.get("file"):
            return [Issue(f"{where}/params/cccid", "cccid needs a file")] if params["cccid"] else []
        given = [k for k, v in _CDL_VALUES.items() if params[k] != v]
        if given:
            return [Issue(f"{where}/params/{given[0]}", "give the CDL values or a file, not both")]
        path = os.path.join(getattr(ctx, "base_dir", "."), params["file"])  # absolute stays
        try:
            _cdl_from_file(path, params["cccid"])
        except ColorError as exc:
            return [Issue(f"{where}/params/file", str(exc))]
        return []

    def key_extra(self, p, ctx):
        return file_identity(ctx.path(p.file)) if p.file else ""

    def transform(self, inputs, p, ctx):
        if p.file:
            cdl = _cdl_from_file(ctx.path(p.file), p.cccid)
        else:
            cdl = ocio.CDLTransform(slope=p.slope, offset=p.offset, power=p.power,
                                    sat=p.saturation)
        cdl.setStyle(CDL_STYLES[p.clamp])
        return cdl


# -- saturation --------------------------------------------------------------------------------

@register
class Saturation(TransformNode):
    """Saturation about luma: ``Y + saturation * (rgb - Y)``.

    ``Y`` uses the working space's luma weights (:func:`luma_weights`; not hard-coded Rec.709).
    0 gives greys, 1 the identity.

    Examples
    --------
    ``{"op": "saturation", "inputs": {"image": "src"}, "params": {"saturation": 1.3}}``
    """

    op = "saturation"
    params = (Float("saturation", 1.0, min=0.0, max=100.0, doc="Saturation factor."),)

    def transform(self, inputs, p, ctx):
        s = float(p.saturation)
        w = luma_weights(ctx.color)
        m = (1.0 - s) * np.outer(np.ones(3), w) + s * np.eye(3)
        m44 = np.eye(4)
        m44[:3, :3] = m
        return ocio.MatrixTransform(matrix=m44.reshape(-1).tolist())


# -- contrast ----------------------------------------------------------------------------------

@register
class Contrast(TransformNode):
    """Contrast about a pivot: ``sign(x) * pivot * (|x| / pivot) ** contrast``.

    Per channel, through OCIO's linear-style GradingPrimary contrast. The pivot is kept; 1 is the
    identity.

    Examples
    --------
    ``{"op": "contrast", "inputs": {"image": "src"}, "params": {"contrast": 1.2, "pivot": 0.18}}``
    """

    op = "contrast"
    params = (
        Float("contrast", 1.0, min=0.0, max=100.0, doc="Contrast exponent."),
        Float("pivot", 0.18, min=1e-6, max=1e6, doc="Value left unchanged (linear)."),
    )

    def transform(self, inputs, p, ctx):
        values = ocio.GradingPrimary(ocio.GRADING_LIN)
        c = float(p.contrast)
        values.contrast = ocio.GradingRGBM(c, c, c, 1.0)
        values.pivot = float(np.log2(p.pivot / 0.18))  # linear style: stops relative to 0.18
        return ocio.GradingPrimaryTransform(values, ocio.GRADING_LIN, False)


# -- grade -------------------------------------------------------------------------------------

@register
class Grade(TransformNode):
    """Lift, gamma and gain per channel, as Nuke's Grade.

    ``y = (gain - lift) * x + lift``, then ``y ** (1 / gamma)`` where ``y > 0`` (Nuke's Grade with
    black point 0 and white point 1).

    Examples
    --------
    ``{"op": "grade", "params": {"lift": [0.01, 0, 0], "gamma": [1, 1, 1.1],
    "gain": [1.2, 1.2, 1]}}``
    """

    op = "grade"
    params = (
        Vector("lift", [0.0, 0.0, 0.0], doc="Value that black goes to."),
        Vector("gamma", [1.0, 1.0, 1.0], min=1e-3, doc="Gamma (output ** (1 / gamma)), > 0."),
        Vector("gain", [1.0, 1.0, 1.0], doc="Value that white goes to."),
    )

    def transform(self, inputs, p, ctx):
        scale = np.asarray(p.gain, np.float64) - np.asarray(p.lift, np.float64)
        m44 = np.diag([*scale, 1.0])
        affine = ocio.MatrixTransform(matrix=m44.reshape(-1).tolist(),
                                      offset=[*map(float, p.lift), 0.0])
        gamma = ocio.ExponentTransform([*(1.0 / float(g) for g in p.gamma), 1.0],
                                       negativeStyle=ocio.NEGATIVE_PASS_THRU)
        return ocio.GroupTransform([affine, gamma])


# -- clamp -------------------------------------------------------------------------------------

def _bound_issues(value, where):
    if value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)
                         and np.isfinite(value)):
        return []
    return [Issue(where, f"expected a finite number or null, got {value!r}")]


_RANGE_SETTERS = {"min": ("setMinInValue", "setMinOutValue"),
                  "max": ("setMaxInValue", "setMaxOutValue")}


@register
class Clamp(TransformNode):
    """Clamp colour to ``[min, max]`` (``oiiotool --clamp``).

    Either bound may be null (no clamp on that side); both are by default.

    Examples
    --------
    ``{"op": "clamp", "inputs": {"image": "src"}, "params": {"min": 0.0, "max": 1.0}}``
    """

    op = "clamp"
    params = (
        JSONValue("min", None, validator=_bound_issues, doc="Lower bound, or null."),
        JSONValue("max", None, validator=_bound_issues, doc="Upper bound, or null."),
    )

    def check(self, params, where, ctx):
        lo, hi = params.get("min"), params.get("max")
        if lo is not None and hi is not None and lo > hi:
            return [Issue(f"{where}/params/min", f"min {lo!r} is above max {hi!r}")]
        return []

    def transform(self, inputs, p, ctx):
        bounds = {k: p[k] for k in _RANGE_SETTERS if p[k] is not None}
        if not bounds:
            return ocio.GroupTransform()
        rng = ocio.RangeTransform()
        for name, value in bounds.items():
            for setter in _RANGE_SETTERS[name]:
                getattr(rng, setter)(float(value))
        return rng
