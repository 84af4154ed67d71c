"""
Mask sources and mask operations
================================

Nodes that make a one-channel :class:`~trinodes.color.image.Mask` to feed the ``mask`` input of
any image node (the engine blends the node's result over its input with it), and nodes that
combine and soften masks.

Public API (ops): ``channel``, ``luma_key``, ``hue_key``, ``structure_layer``, ``mask_math``,
``mask_blur``; :data:`MASK_OPS`, :data:`KEY_SCALES`, :func:`mask_values`, :func:`window`.

A matte painted in a file needs no node of its own: ``read`` it with ``colorspace`` set to the
config's data space (``"Raw"``, or the role ``"data"``) so that its values arrive unconverted,
and connect it to a ``mask`` input (its alpha, else its first channel, unless ``mask_channel``
says otherwise).

Keys (``luma_key``, ``hue_key``) measure unpremultiplied colour in the working space. Their soft
edges are ``smoothstep`` ramps outside the fully-selected range: a value ``d`` past the edge of
the range gets ``1 - smoothstep(d / softness)``; a softness of 0 gives a hard edge.

Examples
--------
>>> from trinodes.engine import Graph
>>> g = Graph()
>>> _ = g.add("src", "pattern", kind="ramp", width=5, height=1, color=[1, 1, 1])
>>> _ = g.add("key", "luma_key", inputs={"image": "src"}, low=0.4, high=1.0)
>>> g.evaluate("key").values.tolist()
[[0.0, 0.0, 1.0, 1.0, 1.0]]
"""

from __future__ import annotations

import numpy as np

from ..color.image import Mask
from ..engine import (
    IMAGE,
    MASK,
    Bool,
    Choice,
    Float,
    Input,
    JSONValue,
    Node,
    Output,
    String,
    Vector,
    register,
)
from ..engine.pixels import mask_weight
from ..errors import Issue, NodeError
from ..method._kernels import warm_up as warm_up_kernels
from ..method.frame import Frame
from .kinds import STRUCTURE
from .point import luma_weights
from .structure import check_structure_space, linear_rgb

__all__ = ["ChannelMask", "LumaKey", "HueKey", "StructureLayer", "MaskMath", "MaskBlur",
           "MASK_OPS", "KEY_SCALES", "mask_values", "window"]


# -- helpers -----------------------------------------------------------------------------------

def mask_values(value, channel: str, node: str) -> np.ndarray:
    """The ``(H, W)`` float32 values of a mask, or of one channel of an image.

    ``channel`` (an image's only) defaults to ``A`` when the image has alpha, else its first
    channel.

    Examples
    --------
    >>> mask_values(Mask(np.full((1, 2), 0.5)), "", "n").tolist()
    [[0.5, 0.5]]
    """
    if isinstance(value, Mask):
        return value.values
    return mask_weight(value, {"mask_channel": channel}, value.size, node)


def _smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _falloff(distance, softness):
    """1 inside (``distance <= 0``), smoothly down to 0 at ``distance = softness`` outside."""
    if softness <= 0:
        return (distance <= 0).astype(np.float32)
    with np.errstate(invalid="ignore"):
        return (1.0 - _smoothstep(distance / softness)).astype(np.float32)


def window(x, low, high, low_softness=0.0, high_softness=0.0) -> np.ndarray:
    """Soft range selection: 1 on ``[low, high]``, smooth ramps to 0 over the softness outside.

    NaN values give 0.

    Examples
    --------
    >>> window(np.array([0.0, 0.25, 0.5, 1.0, 2.0]), 0.5, 1.0, low_softness=0.5).tolist()
    [0.0, 0.5, 1.0, 1.0, 0.0]
    """
    x = np.asarray(x, np.float64)
    with np.errstate(invalid="ignore"):
        up = _falloff(low - x, low_softness)
        down = _falloff(x - high, high_softness)
    return np.nan_to_num(up * down, nan=0.0).astype(np.float32)


def _with_alpha(values, image, p) -> Mask:
    values = np.asarray(values, np.float32)
    if p.get("use_alpha", False) and image.alpha is not None:
        values = values * image.alpha
    return Mask(values)


_USE_ALPHA = Bool("use_alpha", False, doc="Multiply the mask by the image's alpha.")


# -- channel -----------------------------------------------------------------------------------

@register
class ChannelMask(Node):
    """One channel of an image as a mask.

    Alpha, a colour channel (as stored, in the image's colour space) or an extra channel such as
    a matte AOV. Default: ``A`` when the image has alpha, else the first channel.

    Examples
    --------
    ``{"op": "channel", "inputs": {"image": "plate"}, "params": {"channel": "A"}}``
    """

    op = "channel"
    category = "mask"
    inputs = (Input("image", IMAGE),)
    outputs = (Output("mask", MASK),)
    params = (String("channel", "", doc="Channel name (default: A, else the first)."),)

    def compute(self, inputs, p, ctx):
        return {"mask": Mask(np.array(mask_values(inputs["image"], p.channel, ctx.node)))}


# -- luma key ----------------------------------------------------------------------------------

def _stops(y):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log2(np.where(y > 0, y, 0.0) / 0.18)


#: ``scale`` of ``luma_key``: how luma is measured before the range test.
KEY_SCALES = {"linear": lambda y: y, "stops": _stops}


@register
class LumaKey(Node):
    """Select pixels by luma: 1 where ``low <= Y <= high``, soft ramps outside.

    ``Y`` uses the working space's luma weights (:func:`~trinodes.nodes.point.luma_weights`) on
    unpremultiplied linear colour; with ``scale: stops`` the range is in stops relative to 0.18
    (``log2(Y / 0.18)``), as scene-referred keys usually are.

    Examples
    --------
    ``{"op": "luma_key", "inputs": {"image": "src"}, "params": {"low": 0.5, "high": 100,
    "low_softness": 0.2}}``
    """

    op = "luma_key"
    category = "mask"
    inputs = (Input("image", IMAGE),)
    outputs = (Output("mask", MASK),)
    params = (
        Float("low", 0.0, doc="Lowest fully selected luma."),
        Float("high", 1.0, doc="Highest fully selected luma."),
        Float("low_softness", 0.0, min=0.0, doc="Width of the ramp below low."),
        Float("high_softness", 0.0, min=0.0, doc="Width of the ramp above high."),
        Choice("scale", "linear", choices=tuple(KEY_SCALES), doc="linear luma, or stops."),
        _USE_ALPHA,
    )

    def check(self, params, where, ctx):
        if params["low"] > params["high"]:
            return [Issue(f"{where}/params/low", f"low {params['low']!r} is above high "
                                                 f"{params['high']!r}")]
        return []

    def compute(self, inputs, p, ctx):
        image = inputs["image"]
        y = linear_rgb(image, ctx).astype(np.float64) @ luma_weights(ctx.color)
        values = window(KEY_SCALES[p.scale](y), p.low, p.high, p.low_softness, p.high_softness)
        return {"mask": _with_alpha(values, image, p)}


# -- hue key -----------------------------------------------------------------------------------

def _chroma_ramp(r, min_chroma, length):
    if min_chroma <= 0:
        return (r > 0).astype(np.float64)
    return np.clip(r / (min_chroma * length), 0.0, 1.0)


@register
class HueKey(Node):
    """Select pixels by hue angle about the illuminant axis.

    Angles are those of METHOD.md's cylindrical frame, as in the structure nodes (0 is red, 120
    green, 240 blue with the default axis). 1 within ``width_deg / 2`` of ``center_deg``, a soft
    ramp over ``softness_deg`` beyond, times the chroma ramp ``min(1, r / (min_chroma * L))``
    that spares near-greys (whose hue means nothing).

    Examples
    --------
    ``{"op": "hue_key", "inputs": {"image": "src"}, "params": {"center_deg": 30, "width_deg": 40}}``
    """

    op = "hue_key"
    category = "mask"
    inputs = (Input("image", IMAGE),)
    outputs = (Output("mask", MASK),)
    params = (
        Float("center_deg", 0.0, min=-360.0, max=360.0, doc="Hue angle selected (degrees)."),
        Float("width_deg", 60.0, min=0.0, max=360.0, doc="Width of the fully selected range."),
        Float("softness_deg", 30.0, min=0.0, max=180.0, doc="Ramp beyond each side."),
        Float("min_chroma", 0.02, min=0.0, max=1.0, doc="Chroma (relative to |w - b|) below "
              "which the key fades out."),
        Vector("black", [0.0, 0.0, 0.0], doc="Black end of the illuminant axis."),
        Vector("white", [1.0, 1.0, 1.0], doc="White end of the illuminant axis."),
        _USE_ALPHA,
    )

    def check(self, params, where, ctx):
        if np.allclose(params["black"], params["white"]):
            return [Issue(f"{where}/params/white", "black and white coincide")]
        return []

    def compute(self, inputs, p, ctx):
        image = inputs["image"]
        frame = Frame.from_axis(p.black, p.white)
        theta, r, _ = frame.to_cylindrical(linear_rgb(image, ctx))
        offset = np.mod(np.degrees(theta) - p.center_deg + 180.0, 360.0) - 180.0
        hue = _falloff(np.abs(offset) - p.width_deg / 2.0, p.softness_deg)
        values = np.nan_to_num(hue * _chroma_ramp(r, p.min_chroma, frame.L), nan=0.0)
        return {"mask": _with_alpha(values, image, p)}


# -- structure layer ---------------------------------------------------------------------------

def _triangles_issues(value, where):
    ok = isinstance(value, list) and value and all(
        (isinstance(t, int) and not isinstance(t, bool) and t >= 0) or isinstance(t, str)
        for t in value)
    return [] if ok else [Issue(where, "expected a non-empty list of triangle indices or "
                                       "names, e.g. [0, 2]")]


def _warm_layers():
    # the node's warm-up (Node.warm_up): numba and the layer kernels, while the image is read
    from ..method import layers  # kernel module: numba loads when a kernel first runs
    warm_up_kernels(layers)


@register
class StructureLayer(Node):
    """Membership of each pixel in some triangles of a structure (METHOD.md, Layers), as a mask.

    ``soft``: the bracketing weights of Recoloring (``1 - alpha`` for the vertex below a pixel's
    hue, ``alpha`` for the one above), which sum to 1 over all triangles; ``nearest``: 1 where the
    nearest triangle (true 3-D distance) is one of ``triangles``. ``chroma_ramp`` multiplies by
    ``min(1, r / (min_chroma L))`` to spare greys. The mask is the sum over ``triangles``.

    Examples
    --------
    ``{"op": "structure_layer", "inputs": {"image": "src", "structure": "fit"},
    "params": {"triangles": [0]}}``
    """

    op = "structure_layer"
    warm_up = staticmethod(_warm_layers)
    category = "mask"
    inputs = (Input("image", IMAGE), Input("structure", STRUCTURE))
    outputs = (Output("mask", MASK),)
    params = (
        JSONValue("triangles", [0], validator=_triangles_issues,
                  doc="Triangles (indices or names) whose layers are summed."),
        Choice("mode", "soft", choices=("soft", "nearest"), doc="Soft bracketing or hard "
               "nearest-triangle membership."),
        Bool("chroma_ramp", False, doc="Fade the mask out towards the axis (greys)."),
        Float("min_chroma", 0.02, min=1e-6, max=1.0, doc="Chroma ramp width (relative to L)."),
        _USE_ALPHA,
    )

    def compute(self, inputs, p, ctx):
        from ..method.layers import structure_layers  # kernel module: numba loads when a kernel first runs

        image = inputs["image"]
        structure = check_structure_space(inputs["structure"], ctx)
        values = structure_layers(linear_rgb(image, ctx), structure, triangles=p.triangles,
                                  mode=p.mode, chroma_ramp=p.chroma_ramp,
                                  min_chroma=p.min_chroma)
        return {"mask": _with_alpha(values, image, p)}


# -- mask math ---------------------------------------------------------------------------------

#: ``operation`` of ``mask_math`` -> ``(number of inputs, function)``.
MASK_OPS = {
    "multiply": (2, lambda a, b: a * b),
    "max": (2, np.maximum),
    "min": (2, np.minimum),
    "add": (2, lambda a, b: a + b),
    "subtract": (2, lambda a, b: a - b),
    "screen": (2, lambda a, b: a + b - a * b),
    "invert": (1, lambda a, b: 1.0 - a),
}


@register
class MaskMath(Node):
    """Combine masks (multiply, max, min, add, subtract, screen) or invert one.

    ``multiply`` is the intersection, ``max`` the union, ``subtract`` is a - b, ``invert`` is
    1 - a (no ``b``). With ``clamp`` (default) the result is clamped to ``[0, 1]``. Either input
    may be an image (one of its channels).

    Examples
    --------
    ``{"op": "mask_math", "inputs": {"a": "key", "b": "layer"},
    "params": {"operation": "multiply"}}``
    """

    op = "mask_math"
    category = "mask"
    inputs = (Input("a", MASK), Input("b", MASK, optional=True))
    outputs = (Output("mask", MASK),)
    params = (
        Choice("operation", "multiply", choices=tuple(MASK_OPS), doc="Operation."),
        Bool("clamp", True, doc="Clamp the result to [0, 1]."),
        String("a_channel", "", doc="Channel of a, when a is an image."),
        String("b_channel", "", doc="Channel of b, when b is an image."),
    )

    def compute(self, inputs, p, ctx):
        arity, fn = MASK_OPS[p.operation]
        a = mask_values(inputs["a"], p.a_channel, ctx.node)
        b = inputs.get("b")
        if arity == 2 and b is None:
            raise NodeError(ctx.node, f"operation {p.operation!r} needs input b")
        if arity == 1 and b is not None:
            raise NodeError(ctx.node, f"operation {p.operation!r} takes input a only")
        if b is not None:
            b = mask_values(b, p.b_channel, ctx.node)
            if b.shape != a.shape:
                raise NodeError(ctx.node, f"mask b is {b.shape[1]}x{b.shape[0]} but mask a is "
                                          f"{a.shape[1]}x{a.shape[0]}")
        out = np.asarray(fn(a, b), np.float32)
        return {"mask": Mask(np.clip(out, 0.0, 1.0) if p.clamp else out)}


# -- mask blur ---------------------------------------------------------------------------------

@register
class MaskBlur(Node):
    """Soften a mask with a Gaussian blur of ``radius`` pixels.

    ``scipy.ndimage.gaussian_filter`` with standard deviation ``radius`` (kernel truncated at 4
    radii; edges extend the border values). ``radius: 0`` passes the mask through.

    Examples
    --------
    ``{"op": "mask_blur", "inputs": {"mask": "key"}, "params": {"radius": 4}}``
    """

    op = "mask_blur"
    category = "mask"
    inputs = (Input("mask", MASK),)
    outputs = (Output("mask", MASK),)
    params = (
        Float("radius", 2.0, min=0.0, max=10000.0, doc="Gaussian standard deviation (pixels)."),
        String("channel", "", doc="Channel, when the input is an image."),
    )

    def compute(self, inputs, p, ctx):
        from scipy.ndimage import gaussian_filter

        values = mask_values(inputs["mask"], p.channel, ctx.node)
        if p.radius == 0:
            return {"mask": Mask(np.array(values))}
        blurred = gaussian_filter(values.astype(np.float32), sigma=float(p.radius),
                                  mode="nearest", truncate=4.0)
        return {"mask": Mask(blurred)}
