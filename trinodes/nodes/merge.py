"""
Merging two images
==================

``merge`` combines a background ``a`` and a foreground ``b`` of the same size, on premultiplied
colour and alpha in the working space (as Nuke's Merge does, with ``b`` in the role of Nuke's A
input). An image without alpha counts as opaque.

Public API (ops): ``merge``; :data:`MERGE_OPS`, the registry of merge functions.

Operations on premultiplied RGBA (each channel, alpha included):

- ``over``: ``b + a (1 - alpha_b)``
- ``mix``: ``b`` (so that ``amount`` gives ``(1 - amount) a + amount b``)
- ``plus``: ``a + b``
- ``multiply``: ``a b``
- ``screen``: ``a + b - a b``
- ``max``, ``min``: per channel.

``amount`` blends the result over ``a`` (``a + amount (operation(a, b) - a)``: for ``over``
and ``plus`` that is the foreground's opacity), and so do ``mask`` and ``mix``: where the mask is
0 the output is ``a`` exactly.

The output has ``a``'s channels (extra channels of ``a`` pass through), plus an alpha channel when
only ``b`` has one, and is tagged with the working space.

Examples
--------
>>> from trinodes.engine import Graph
>>> g = Graph()
>>> _ = g.add("bg", "pattern", kind="constant", width=1, height=1, color=[0.5, 0.5, 0.5])
>>> _ = g.add("fg", "pattern", kind="constant", width=1, height=1, color=[0.25, 0.0, 0.0])
>>> _ = g.add("m", "merge", inputs={"a": "bg", "b": "fg"}, operation="plus", amount=0.5)
>>> g.evaluate("m").rgb[0, 0].tolist()
[0.625, 0.5, 0.5]
"""

from __future__ import annotations

import numpy as np

from ..color.image import Image
from ..engine import IMAGE, Choice, Float, Input, Node, Output, register
from ..engine.pixels import blend, converted_rgb, mask_weight
from ..errors import NodeError

__all__ = ["Merge", "MERGE_OPS"]


def _over(a, b):
    return b + a * (1.0 - b[..., 3:4])


#: ``operation`` of ``merge`` -> function of premultiplied RGBA ``(a, b)``.
MERGE_OPS = {
    "over": _over,
    "mix": lambda a, b: b,
    "plus": lambda a, b: a + b,
    "multiply": lambda a, b: a * b,
    "screen": lambda a, b: a + b - a * b,
    "max": np.maximum,
    "min": np.minimum,
}


def _rgba(image: Image, ctx) -> np.ndarray:
    """Premultiplied RGBA ``(H, W, 4)`` float32 in the working space (alpha 1 when absent)."""
    rgb, alpha, work = image.rgb, image.alpha, ctx.color.working_space
    if image.colorspace != work:
        rgb = converted_rgb(rgb, alpha, image.colorspace, work, ctx.color)
    if alpha is None:
        alpha = np.ones(rgb.shape[:2], np.float32)
    return np.concatenate([rgb, alpha[..., None]], axis=-1).astype(np.float32)


def _weight(inputs, p, size, node):
    """Per-pixel weight of the result over ``a``: mask * mix * amount (None for 1)."""
    weight = mask_weight(inputs.get("mask"), p, size, node)
    if p.amount == 1.0:
        return weight
    amount = np.float32(p.amount)
    return np.full(size[::-1], amount, np.float32) if weight is None else weight * amount


def _output(a: Image, b: Image, rgba: np.ndarray, ctx) -> Image:
    """``a``'s layout with colour (and alpha) replaced; alpha appended when only ``b`` has it."""
    pixels = a.pixels.copy()
    pixels[..., :3] = rgba[..., :3]
    channels = a.channels
    if a.has_alpha:
        pixels[..., a.alpha_index] = rgba[..., 3]
    elif b.has_alpha:
        pixels = np.concatenate([pixels, rgba[..., 3:4]], axis=-1)
        channels = channels + ("A",)
    return Image(pixels, ctx.color.working_space, channels, dict(a.metadata), a.data_window,
                 a.display_window)


@register
class Merge(Node):
    """Merge foreground ``b`` onto background ``a`` (over, mix, plus, multiply, ...).

    On premultiplied RGBA in the working space (see the module docstring for the formulas);
    ``amount``, the mask and ``mix`` blend the result over ``a``.

    Examples
    --------
    ``{"op": "merge", "inputs": {"a": "plate", "b": "graded", "mask": "matte"},
    "params": {"operation": "over"}}``
    """

    op = "merge"
    category = "composite"
    maskable = True
    inputs = (Input("a", IMAGE, doc="Background."), Input("b", IMAGE, doc="Foreground."))
    outputs = (Output("image", IMAGE),)
    params = (
        Choice("operation", "over", choices=tuple(MERGE_OPS), doc="How b is combined with a."),
        Float("amount", 1.0, min=0.0, max=1.0, doc="Strength of the operation (0: a)."),
    )

    def compute(self, inputs, p, ctx):
        a, b = inputs["a"], inputs["b"]
        if a.size != b.size:
            raise NodeError(ctx.node, f"b is {b.size[0]}x{b.size[1]} but a is "
                                      f"{a.size[0]}x{a.size[1]}")
        base, fg = _rgba(a, ctx), _rgba(b, ctx)
        with np.errstate(invalid="ignore", over="ignore"):
            result = np.asarray(MERGE_OPS[p.operation](base, fg), np.float32)
        # the engine masks nodes through their "image" input; merge has none, so it blends here
        rgba = blend(base, result, _weight(inputs, p, a.size, ctx.node))
        return {"image": _output(a, b, rgba, ctx)}
