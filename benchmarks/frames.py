"""
Frames and the reference LUT shared by the benchmark scripts
============================================================

Public API: :func:`photo_linear`, :func:`tiled`, :func:`uhd_photo`,
:func:`reference_lut_transform`, :func:`reference_lut`, :data:`UHD`, :data:`PHOTO`.
"""

from __future__ import annotations

import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

__all__ = ["photo_linear", "tiled", "uhd_photo", "reference_lut_transform", "reference_lut", "UHD",
           "PHOTO"]

#: ``(width, height)`` of the benchmark frames.
UHD = (3840, 2160)
#: The default test photograph.
PHOTO = os.path.join(ROOT, "tests", "data", "astronaut.png")


def photo_linear(path) -> np.ndarray:
    """A photograph (8-bit sRGB) decoded to linear Rec.709 float32 ``(H, W, 3)`` by OCIO."""
    import OpenImageIO as oiio

    from trinodes.color.config import ColorContext

    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise SystemExit(f"cannot read {path}: {oiio.geterror()}")
    try:
        pixels = inp.read_image(0, 0, 0, 3, oiio.FLOAT)
    finally:
        inp.close()
    color = ColorContext.from_sources(env={})
    return color.convert(pixels, "sRGB Encoded Rec.709 (sRGB)", "Linear Rec.709 (sRGB)")


def tiled(photo, width, height) -> np.ndarray:
    """``photo`` tiled to ``width x height``, C-contiguous."""
    reps = (-(-height // photo.shape[0]), -(-width // photo.shape[1]), 1)
    return np.ascontiguousarray(np.tile(photo, reps)[:height, :width])


def uhd_photo(path=PHOTO) -> np.ndarray:
    """A UHD float32 linear frame: the photograph decoded and tiled."""
    return tiled(photo_linear(path), *UHD)


def reference_lut_transform(size: int = 33):
    """A mild ``size``^3 tetrahedral ``Lut3DTransform``."""
    import PyOpenColorIO as ocio

    g = np.linspace(0.0, 1.0, size, dtype=np.float32)
    r, gg, b = np.meshgrid(g, g, g, indexing="ij")           # OCIO order: blue fastest
    lut = np.stack([r ** 0.9, 0.05 + 0.9 * gg, b ** 1.1], axis=-1).astype(np.float32)
    t = ocio.Lut3DTransform()
    t.setGridSize(size)
    t.setData(np.ascontiguousarray(lut.reshape(-1)))
    t.setInterpolation(ocio.INTERP_TETRAHEDRAL)
    return t


def reference_lut(size: int = 33):
    """``(processor, apply)``: OCIO's CPU processor for :func:`reference_lut_transform`, and
    ``apply(frame)`` running it in place on one thread through ``PackedImageDesc``: the reference
    of the speed targets."""
    import PyOpenColorIO as ocio

    proc = ocio.Config.CreateRaw().getProcessor(reference_lut_transform(size)) \
        .getDefaultCPUProcessor()

    def apply(buf):
        proc.apply(ocio.PackedImageDesc(buf, buf.shape[1], buf.shape[0], 3))
    return proc, apply
