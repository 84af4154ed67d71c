"""
Pattern generator node
======================

``pattern`` makes an image from nothing, like oiiotool's ``--pattern`` or Nuke's Constant: handy for
tests, for checking a look on a known signal, and as a source for LUT baking.

Public API (ops): ``pattern``; :data:`PATTERNS`, the registry of pattern functions.
"""

from __future__ import annotations

import numpy as np

from ..color.image import Image
from ..engine import IMAGE, Choice, Int, Node, Output, Vector, register

__all__ = ["Pattern", "PATTERNS"]


def _constant(w, h, color):
    return np.broadcast_to(np.asarray(color, np.float32), (h, w, 3)).copy()


def _ramp(w, h, color):
    x = np.linspace(0.0, 1.0, w, dtype=np.float32)
    return (x[None, :, None] * np.asarray(color, np.float32)) * np.ones((h, 1, 1), np.float32)


def _hue_sweep(w, h, color):
    """Every hue left to right, full chroma at the top fading to grey at the bottom (HSV-like)."""
    hue = np.linspace(0.0, 6.0, w, endpoint=False, dtype=np.float64)
    sat = np.linspace(1.0, 0.0, h, dtype=np.float64)[:, None]
    k = (np.array([5.0, 3.0, 1.0])[None, None, :] + hue[None, :, None]) % 6.0
    rgb = 1.0 - np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)  # full-saturation hue wheel
    rgb = 1.0 - sat[..., None] * (1.0 - rgb)
    return (rgb * np.asarray(color)).astype(np.float32)


def _checker(w, h, color):
    yy, xx = np.mgrid[0:h, 0:w]
    on = ((xx // 8 + yy // 8) % 2).astype(np.float32)
    return on[..., None] * np.asarray(color, np.float32)


#: Pattern name -> function ``(width, height, color) -> (H, W, 3) float32``.
PATTERNS = {"constant": _constant, "ramp": _ramp, "hue_sweep": _hue_sweep, "checker": _checker}


@register
class Pattern(Node):
    """Generate an image in the working space: ``constant``, ``ramp``, ``hue_sweep`` or ``checker``,
    scaled by ``color``."""

    op = "pattern"
    category = "io"
    outputs = (Output("image", IMAGE),)
    params = (
        Choice("kind", "constant", choices=tuple(PATTERNS), doc="Which pattern."),
        Int("width", 256, min=1, max=65536, doc="Width in pixels."),
        Int("height", 256, min=1, max=65536, doc="Height in pixels."),
        Vector("color", [0.18, 0.18, 0.18], doc="Colour (constant) or scale (other patterns)."),
    )

    def compute(self, inputs, p, ctx):
        rgb = PATTERNS[p.kind](p.width, p.height, p.color)
        return {"image": Image(rgb, ctx.color.working_space)}
