"""
Illuminant-mixture nodes
========================

More than one light (docs/METHOD-lights.md): estimate the light colours of an image and each
light's share of every pixel, balance the image per pixel (von Kries by the effective illuminant
``L(x) = sum_j alpha_j(x) L_j``) so that the structure nodes work on it unchanged, and relight it,
with the lights as they were or edited. ``read -> fit_illuminants -> balance -> fit_structure ->
edit_structure -> recolor -> relight -> write`` is ordinary composition.

The weights are an image tagged with the config's data space (never colour-converted), float32,
one channel per light named ``w0 ... w{K-1}``, summing to 1; ``write`` writes them as they are
(a float EXR keeps them exactly) and ``read`` gives them back. ``balance`` and ``relight`` take
them on their ``weights`` port, with the lights on ``lights``; both work on unpremultiplied colour
in the working space (a differently tagged input is converted first), leave alpha and extra
channels untouched and take the usual ``mask`` and ``mix``. They are not point operators (each
pixel has its own illuminant), so they never join a fused, baked or streamed chain.

Public API (ops): ``fit_illuminants``, ``balance``, ``relight``, ``read_lights``,
``write_lights``; :func:`weight_channels`, :func:`lights_issues`, :func:`data_space`,
:func:`load_lights`, :func:`save_lights`.
"""

from __future__ import annotations

import inspect
import math
import os

import numpy as np

from ..color.image import Image
from ..engine import (
    IMAGE,
    REQUIRED,
    Bool,
    FilePath,
    Float,
    Input,
    Int,
    JSONValue,
    Node,
    Output,
    register,
)
from ..engine.node import MASK_PARAMS
from ..engine.pixels import premultiply, unpremultiply
from ..errors import Issue, NodeError, TrinodesError, ValidationError
from ..files import file_identity, read_json, write_json
from ..method.lights import Lights, balance, fit_illuminants, relight
from .kinds import LIGHTS
from .point import luma_weights

__all__ = [
    "Balance",
    "FitIlluminants",
    "ReadLights",
    "Relight",
    "WriteLights",
    "data_space",
    "lights_issues",
    "load_lights",
    "save_lights",
    "weight_channels",
]

_SMOOTHNESS = inspect.signature(fit_illuminants).parameters["smoothness"].default


def data_space(color) -> str:
    """The data colour space of the config: its ``data`` role, else its first ``isdata`` space."""
    if color.has_space("data"):
        return color.resolve_space("data")
    for cs in color.config.getColorSpaces():
        if cs.isData():
            return cs.getName()
    raise NodeError("", f"config {color.config_name} has no data colour space for the weights")


def weight_channels(k: int) -> tuple:
    """Names of the channels of a weights image of ``k`` lights.

    Examples
    --------
    >>> weight_channels(2)
    ('w0', 'w1')
    """
    return tuple(f"w{j}" for j in range(k))


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _colour_issues(rgb, where) -> list:
    if not isinstance(rgb, list) or len(rgb) != 3:
        return [Issue(where, "expected a colour [r, g, b]")]
    for c, x in enumerate(rgb):
        if not _is_number(x) or not math.isfinite(x):
            return [Issue(f"{where}/{c}", f"expected a finite number, got {x!r}")]
        if x <= 0:
            return [Issue(f"{where}/{c}", f"component must be > 0 (got {x!r}): a light has some "
                                          f"of every primary")]
    return []


def lights_issues(value, where, allow_null_entries=False) -> list:
    """Issues of a list of light colours (``null`` allowed; entries ``null`` when
    ``allow_null_entries``), each located at its entry and component.

    Examples
    --------
    >>> [str(i) for i in lights_issues([[1, 1, 1], [1, 0, 1]], "p")]
    ['p/1/1: component must be > 0 (got 0): a light has some of every primary']
    """
    if value is None:
        return []
    if not isinstance(value, list) or not value:
        kind = "colours or null" if allow_null_entries else "colours"
        return [Issue(where, f"expected null or a non-empty list of {kind} [r, g, b]")]
    issues = []
    for j, rgb in enumerate(value):
        if rgb is None and allow_null_entries:
            continue
        issues += _colour_issues(rgb, f"{where}/{j}")
    return issues


def _override_issues(value, where):
    return lights_issues(value, where, allow_null_entries=True)


def _linear_rgb(image, ctx, premult=True) -> tuple:
    """Unpremultiplied colour of ``image`` in the working space, and the alpha it was divided by
    (None when the image has none, or ``premult`` is off)."""
    if image.pixels.shape[2] < 3:
        raise NodeError(ctx.node, f"image: a data image of channels {', '.join(image.channels)} "
                                  f"has no colour")
    alpha = image.alpha if premult else None
    rgb = image.rgb if alpha is None else unpremultiply(image.rgb, alpha)
    work = ctx.color.working_space
    if image.colorspace != work:
        rgb = ctx.color.convert(np.array(rgb), image.colorspace, work)
    return rgb, alpha


def _graph_lights(lights: Lights, ctx) -> Lights:
    """``lights``, refused when they were fitted in another working space."""
    if lights.working_space is not None:
        try:
            theirs = ctx.color.resolve_space(lights.working_space)
        except TrinodesError:
            theirs = lights.working_space
        if theirs != ctx.color.working_space:
            raise NodeError(ctx.node, f"lights: working_space is {lights.working_space!r} but the "
                                      f"graph's working space is {ctx.color.working_space!r}")
    return lights


def _weights_of(image: Image, k: int, size, ctx) -> np.ndarray:
    """The ``(H, W, K)`` weights of a weights image (its channels ``w0 .. w{K-1}``)."""
    names = [c for c in image.channels if c[:1] == "w" and c[1:].isdigit()]
    if not names:
        raise NodeError(ctx.node, f"weights: expected the channels w0..w{k - 1} of "
                                  f"fit_illuminants' weights, got {', '.join(image.channels)}")
    if len(names) != k:
        raise NodeError(ctx.node, f"weights: {len(names)} channels ({', '.join(names)}) but the "
                                  f"lights are {k}")
    if names != list(weight_channels(k)):
        raise NodeError(ctx.node, f"weights: expected channels {', '.join(weight_channels(k))}, "
                                  f"got {', '.join(names)}")
    if tuple(image.size) != tuple(size):
        raise NodeError(ctx.node, f"weights: {image.size[0]}x{image.size[1]} but the image is "
                                  f"{size[0]}x{size[1]}")
    return image.pixels[:, :, [image.channels.index(n) for n in names]]


@register
class FitIlluminants(Node):
    """Estimate the light colours of an image and each light's share of every pixel.

    Outputs ``lights`` (``count`` colours, unit luminance of the working space; with
    ``given_lights`` those, and only the weights are estimated) and ``weights``: an image tagged
    with the config's data space, float32, channels ``w0 .. w{K-1}`` summing to 1. The method
    (docs/METHOD-lights.md): materials by voting along each pixel's possible balanced colours,
    each pixel's weight from its position in its material's wedge, smoothed by ``smoothness``
    pixels; without ``given_lights`` the lights' ratio from the materials' chromaticity lines and
    their common colour from the highlights (``meta.fit.white``). The input is converted to the
    working space first; alpha is divided out.
    """

    op = "fit_illuminants"
    category = "lights"
    inputs = (Input("image", IMAGE),)
    outputs = (Output("lights", LIGHTS, doc="The light colours."),
               Output("weights", IMAGE, doc="Each light's share of every pixel (data, w0..)."))
    params = (
        Int("count", 2, min=1, max=2, doc="Number of lights to estimate (ignored when "
            "given_lights are given)."),
        JSONValue("given_lights", None, validator=lights_issues, doc="Known light colours "
                  "[[r, g, b], ...] (grey cards, highlights): only the weights are estimated."),
        Float("smoothness", _SMOOTHNESS, min=0.0, max=1000.0, doc="Gaussian smoothing of the "
              "weights, in pixels (0: none)."),
    )

    def compute(self, inputs, p, ctx):
        rgb, _ = _linear_rgb(inputs["image"], ctx)
        lw = luma_weights(ctx.color)
        given = None if p.given_lights is None else Lights(p.given_lights, ctx.color.working_space,
                                                           lw)
        fit = fit_illuminants(rgb, count=p.count, given_lights=given, smoothness=p.smoothness,
                              luminance_weights=lw, working_space=ctx.color.working_space)
        k = fit.lights.k
        weights = Image(fit.weights, data_space(ctx.color), weight_channels(k),
                        data_window=inputs["image"].data_window,
                        display_window=inputs["image"].display_window)
        if fit.lights.meta.get("fit", {}).get("white") == "grey_world":
            ctx.warn("no usable highlights: the lights' common colour is grey world's guess "
                     "(give given_lights for a scene dominated by one colour)")
        return {"lights": fit.lights, "weights": weights}


class _LightsNode(Node):
    """``balance`` and ``relight``: a per-pixel illuminant divided out or multiplied in."""

    category = "lights"
    maskable = True
    channels_from = "image"
    inputs = (Input("image", IMAGE), Input("lights", LIGHTS),
              Input("weights", IMAGE, doc="fit_illuminants' weights (channels w0..)."))
    outputs = (Output("image", IMAGE),)

    @classmethod
    def all_params(cls) -> tuple:
        premult = Bool("premult", True, doc="Unpremultiply before and premultiply after, when "
                                            "the image has alpha.")
        return tuple(cls.params) + (premult,) + MASK_PARAMS

    def apply(self, rgb, lights, weights, p):
        raise NotImplementedError

    def compute(self, inputs, p, ctx):
        image = inputs["image"]
        lights = _graph_lights(inputs["lights"], ctx)
        weights = _weights_of(inputs["weights"], lights.k, image.size, ctx)
        rgb, alpha = _linear_rgb(image, ctx, p.premult)
        out = self.apply(rgb, lights, weights, p)  # a ValidationError names its field
        if alpha is not None:
            out = premultiply(out, alpha)
        return {"image": image.with_rgb(out, ctx.color.working_space)}


@register
class Balance(_LightsNode):
    """Balance per pixel: ``c(x) / L(x)`` with ``L(x) = sum_j w_j(x) L_j`` (von Kries), which puts
    the diffuse colours of every material back on a single-light triangle about the black ->
    white axis, where ``fit_structure``, ``recolor`` and the other structure nodes work
    unchanged. ``relight`` with the same lights and weights undoes it."""

    op = "balance"

    def apply(self, rgb, lights, weights, p):
        return balance(rgb, lights, weights)


@register
class Relight(_LightsNode):
    """Relight per pixel: ``c(x) * L'(x)``, ``L'(x) = sum_j w_j(x) L'_j``, with ``L'_j`` the
    lights, or ``lights_override`` (one entry per light: a colour, or null to keep that light;
    normalised to unit luminance, so it changes a light's colour, not its strength). A changed
    light relights only where it falls. Without an override, ``balance -> relight`` is the
    identity within one float32 rounding."""

    op = "relight"
    params = (JSONValue("lights_override", None, validator=_override_issues, doc="New light "
                        "colours, [[r, g, b] or null, ...] one per light (null: as they are)."),)

    def apply(self, rgb, lights, weights, p):
        override = p.lights_override
        if override is not None and len(override) != lights.k:
            raise ValidationError([Issue("lights_override", f"{len(override)} entries but the "
                                                            f"lights are {lights.k}")])
        return relight(rgb, lights, weights, override)


@register
class ReadLights(Node):
    """Read a lights file (``trinodes_lights: 1`` JSON), validated; the colours are normalised
    with the luminance weights of the graph's working space."""

    op = "read_lights"
    category = "lights"
    outputs = (Output("lights", LIGHTS),)
    params = (FilePath("path", REQUIRED, must_exist=True,
                       doc="Lights file; relative to the graph's folder."),)

    def key_extra(self, p, ctx):
        return file_identity(ctx.path(p.path))

    def compute(self, inputs, p, ctx):
        path = ctx.path(p.path)
        return {"lights": _graph_lights(load_lights(path, luma_weights(ctx.color)), ctx)}


@register
class WriteLights(Node):
    """Write a lights file (``trinodes_lights: 1`` JSON) atomically."""

    op = "write_lights"
    category = "lights"
    sink = True
    inputs = (Input("lights", LIGHTS),)
    outputs = ()
    params = (FilePath("path", REQUIRED, output=True,
                       doc="Output .json file; relative to the graph's folder."),)

    def compute(self, inputs, p, ctx):
        path = ctx.path(p.path)
        save_lights(inputs["lights"], path)
        ctx.written.append(path)
        return {}


def save_lights(lights: Lights, path) -> None:
    """Write the JSON form of ``lights`` to ``path`` atomically (temporary file, then rename)."""
    write_json(path, lights.to_dict(), "lights file")


def load_lights(path, luminance_weights) -> Lights:
    """Read and validate a lights file; every problem is reported, each with its field."""
    path = os.fspath(path)
    return Lights.from_dict(read_json(path, "lights file"), luminance_weights, source=path)
