"""
Pixel plumbing shared by all image nodes
========================================

Alpha (un)premultiplication, the colour-node wrapper and the mask/``mix`` blend, done once here so
that no node re-implements them. All functions work on any slice of an image (whole frame, strip or
tile).

Public API: :func:`unpremultiply`, :func:`premultiply`, :func:`converted_rgb`,
:func:`converted_image`, :func:`color_pixels`, :func:`run_color_node`, :func:`apply_color_node`,
:func:`masked`, :func:`mask_weight`, :func:`blend`.

Colour nodes never change their input in place: an input array may be shared with the cache and
with other nodes.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..color.image import Image, Mask
from ..errors import NodeError

__all__ = ["unpremultiply", "premultiply", "converted_rgb", "converted_image", "color_pixels",
           "run_color_node", "apply_color_node", "masked", "mask_weight", "blend"]


def unpremultiply(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Colour divided by alpha where alpha is not 0 (colour kept where it is 0)."""
    a = alpha[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a != 0, rgb / np.where(a != 0, a, 1), rgb).astype(np.float32)


def premultiply(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Colour times alpha where alpha is not 0 (inverse of :func:`unpremultiply`)."""
    a = alpha[..., None]
    return np.where(a != 0, rgb * a, rgb).astype(np.float32)


def converted_rgb(rgb, alpha, src: str, dst: str, color) -> np.ndarray:
    """Colour ``rgb`` (premultiplied by ``alpha`` unless it is ``None``) converted from ``src`` to
    ``dst`` by ``color`` (a :class:`~trinodes.color.config.ColorContext`), on unpremultiplied
    colour; a new array."""
    if alpha is not None:
        rgb = unpremultiply(rgb, alpha)
    rgb = color.convert(rgb, src, dst)
    return rgb if alpha is None else premultiply(rgb, alpha)


def converted_image(image: Image, space: str, color) -> Image:
    """``image`` with its colour converted to ``space`` (see :func:`converted_rgb`)."""
    return image.with_rgb(converted_rgb(image.rgb, image.alpha, image.colorspace, space, color),
                          space)


def color_pixels(node, rgb, alpha, src_space, inputs, p, ctx, state):
    """Run a colour node's :meth:`apply` on one slice: returns ``(rgb, output_space)``."""
    if node.is_identity(state):
        return rgb, node.output_space(p, ctx, node.input_space(p, ctx, src_space))
    if alpha is not None and p.premult:
        rgb = unpremultiply(rgb, alpha)
    else:
        alpha = None
    space = node.input_space(p, ctx, src_space)
    if space != src_space:
        rgb = ctx.color.convert(rgb, src_space, space)
    out = np.asarray(node.apply(rgb, p, inputs, ctx, state), dtype=np.float32)
    if alpha is not None:
        out = premultiply(out, alpha)
    return out, node.output_space(p, ctx, space)


def _colored(node, image, inputs, p, ctx, state) -> Image:
    if image.pixels.shape[2] < 3:
        raise NodeError(ctx.node, f"image: a data image of channels {', '.join(image.channels)} "
                                  f"has no colour")
    if node.is_identity(state):
        space = node.output_space(p, ctx, node.input_space(p, ctx, image.colorspace))
        return replace(image, colorspace=space)
    rgb, space = color_pixels(node, image.rgb, image.alpha, image.colorspace, inputs, p, ctx,
                              state)
    return image.with_rgb(rgb, space)


def run_color_node(node, inputs: dict, p, ctx) -> Image:
    """Apply a :class:`~trinodes.engine.node.ColorNode` to its whole input image (without its
    mask and ``mix``: :func:`apply_color_node` adds them)."""
    return _colored(node, inputs["image"], inputs, p, ctx, node.prepare(inputs, p, ctx))


def apply_color_node(node, image, inputs: dict, p, ctx, state, mask=None) -> Image:
    """A prepared colour node (``state`` from its ``prepare``) on ``image``, a whole image, a
    strip or a lattice, with its ``mask`` (the same rows as ``image``, or ``None``) and ``mix``:
    what the executor, the strip streamer and the preview bake all run."""
    return masked(ctx.node, image, _colored(node, image, inputs, p, ctx, state), mask, p,
                  ctx.color)


def masked(name, before: Image, after: Image, mask, p, color) -> Image:
    """``after`` blended over ``before`` by ``mask * mix`` (see :func:`mask_weight`); ``before``
    converted to ``after``'s colour space first."""
    weight = mask_weight(mask, p, after.size, name)
    if weight is None:
        return after
    if before.size != after.size or before.pixels.shape != after.pixels.shape:
        raise NodeError(name, "a mask needs the node's output the same size as its input")
    base = before
    if before.colorspace != after.colorspace:
        base = converted_image(before, after.colorspace, color)
    return after.with_pixels(blend(base.pixels, after.pixels, weight))


def mask_weight(mask_value, p, size, node_name: str) -> np.ndarray | None:
    """The per-pixel blend weight ``mask * mix`` as an ``(H, W)`` float32 array, or ``None`` for 1."""
    mix = float(p.get("mix", 1.0))
    if mask_value is None:
        return None if mix == 1.0 else np.full(size[::-1], mix, np.float32)
    if isinstance(mask_value, Mask):
        m = mask_value.values
    else:
        m = _image_channel(mask_value, p.get("mask_channel", ""), node_name)
    if (m.shape[1], m.shape[0]) != tuple(size):
        raise NodeError(node_name, f"mask is {m.shape[1]}x{m.shape[0]} but the image is "
                                   f"{size[0]}x{size[1]}")
    if p.get("invert_mask", False):
        m = 1.0 - m
    return (m * np.float32(mix)).astype(np.float32)


def _image_channel(image: Image, channel: str, node_name: str) -> np.ndarray:
    if not channel:
        channel = "A" if image.has_alpha else image.channels[0]
    if channel not in image.channels:
        raise NodeError(node_name, f"mask_channel {channel!r} is not one of the mask image's "
                                   f"channels {', '.join(image.channels)}")
    return image.pixels[:, :, image.channels.index(channel)]


def blend(before: np.ndarray, after: np.ndarray, weight: np.ndarray | None) -> np.ndarray:
    """``lerp(before, after, weight)`` as a select: weight 0 gives ``before`` exactly (NaN too),
    weight 1 gives ``after`` exactly."""
    if weight is None:
        return after
    w = weight[..., None] if after.ndim == weight.ndim + 1 else weight
    with np.errstate(invalid="ignore"):
        mixed = before + (after - before) * w
    out = np.where(w <= 0, before, np.where(w >= 1, after, mixed))
    return out.astype(np.float32)
