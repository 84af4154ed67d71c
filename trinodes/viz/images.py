"""
Images to pictures
==================

The colour-managed glue between :class:`~trinodes.color.image.Image` values and the pure drawing
functions of :mod:`trinodes.viz.cloud` and :mod:`trinodes.viz.sheet`: sampling an image's pixels
for a point cloud (alpha and non-finite pixels left out, the sample converted to the working
space), reading a large file for a cloud without reading all of it, display conversion through an
OCIO display/view, and resizing.

Public API: :func:`display_function`, :func:`image_cloud`, :func:`read_cloud`,
:func:`display_image`, :func:`resize`.

Everything is subsampled or resized *before* colour conversion, so the cost of a picture does not
grow with the size of the image beyond reading it.

Examples
--------
>>> from trinodes.color.config import ColorContext
>>> from trinodes.color.image import Image
>>> ctx = ColorContext.from_sources(env={})
>>> image = Image(np.full((4, 4, 4), 0.5, np.float32), "ACEScg")
>>> image.pixels[:, :2, 3] = 0.0            # left half fully transparent
>>> image_cloud(image, ctx).shape
(8, 3)
"""

from __future__ import annotations

import os

import numpy as np

from ..color.image import Image
from ..color.io import StripReader
from ..errors import ImageIOError
from .cloud import DEFAULT_MAX_POINTS, _finite_rows, sample_indices

__all__ = ["display_function", "image_cloud", "read_cloud", "display_image", "resize",
           "POOL_FACTOR", "BAND_ROWS", "MIN_BANDS"]

#: A large file is read in bands of rows holding at least this many times the points drawn.
POOL_FACTOR = 16
#: Rows per band: the scanline chunk of zip/zips-compressed EXR files, so a band decodes once.
BAND_ROWS = 16
#: At least this many bands, spread evenly from top to bottom, so small features are not missed.
MIN_BANDS = 24


def display_function(ctx, display=None, view=None):
    """A function mapping linear working-space colour ``(..., 3)`` to display colour in [0, 1].

    ``display`` and ``view`` default to the config's (:meth:`ColorContext.default_display_view`).

    Examples
    --------
    >>> from trinodes.color.config import ColorContext
    >>> to_display = display_function(ColorContext.from_sources(env={}))
    >>> [round(float(v), 3) for v in to_display(np.array([[0.18, 0.18, 0.18]]))[0]]
    [0.356, 0.356, 0.356]
    """
    processor = ctx.display_processor(ctx.working_space, display, view)

    def to_display(rgb):
        out = ctx.apply(processor, np.asarray(rgb, dtype=np.float32))
        return np.clip(np.nan_to_num(out, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)

    return to_display


def _unpremultiplied(rgb, alpha):
    if alpha is None:
        return np.array(rgb, dtype=np.float32)
    out = np.array(rgb, dtype=np.float32)
    np.divide(out, alpha[:, None], out=out, where=(alpha != 0)[:, None])
    return out


def image_cloud(image: Image, ctx, max_points=DEFAULT_MAX_POINTS, seed=0) -> np.ndarray:
    """Sampled pixels of ``image`` as unpremultiplied working-space colour, ``(n, 3)`` float32.

    Fully transparent pixels (alpha 0) and pixels with a non-finite channel are left out; at most
    ``max_points`` of the others are picked (deterministically, see
    :func:`~trinodes.viz.cloud.sample_indices`) before the colour is converted.

    Examples
    --------
    >>> from trinodes.color.config import ColorContext
    >>> ctx = ColorContext.from_sources(env={})
    >>> image = Image(np.random.default_rng(0).random((50, 40, 3)), "ACEScg")
    >>> image_cloud(image, ctx, max_points=100).shape
    (100, 3)
    """
    flat = image.pixels.reshape(-1, image.pixels.shape[2])
    rgb = flat[:, :3]
    alpha = None if image.alpha_index is None else flat[:, image.alpha_index]
    valid = _finite_rows(rgb)
    if alpha is not None:
        valid &= alpha > 0
    idx = sample_indices(valid, max_points, seed)
    picked = _unpremultiplied(rgb[idx], None if alpha is None else alpha[idx])
    return ctx.convert(picked, image.colorspace, ctx.working_space)


def _band_starts(width, height, max_points) -> list | None:
    """First rows of the bands to read, or None when reading the whole image is as good."""
    pool = POOL_FACTOR * int(max_points)
    n_bands = max(MIN_BANDS, -(-pool // (width * BAND_ROWS)))
    if n_bands * BAND_ROWS * 2 >= height:
        return None
    last = (height - BAND_ROWS) // BAND_ROWS
    return sorted({int(b) * BAND_ROWS for b in np.round(np.linspace(0, last, n_bands))})


def read_cloud(path, ctx, colorspace="auto", max_points=DEFAULT_MAX_POINTS, seed=0):
    """Read the pixels a point cloud of an image file needs, as an :class:`Image`.

    A small file is read whole (:func:`~trinodes.color.io.read_image`). Of a large one, only
    evenly spaced bands of :data:`BAND_ROWS` rows are read and decoded (at least
    :data:`MIN_BANDS` bands, holding at least :data:`POOL_FACTOR` times ``max_points`` pixels),
    through :class:`~trinodes.color.io.StripReader`: the point cloud of a 12-Mpx EXR then costs a
    fraction of reading the file. The result is premultiplied, in the working space; its rows
    are the bands one after the other.

    Returns
    -------
    (Image, (width, height))
        The pixels read and the size of the whole image.

    Raises
    ------
    ImageIOError, ColorError
        As :func:`~trinodes.color.io.read_image`.
    """
    with StripReader(os.fspath(path), ctx, colorspace) as reader:
        size = (reader.width, reader.height)
        starts = _band_starts(reader.width, reader.height, max_points)
        if starts is None:
            return reader.read_all(), size
        strips = [reader.read(row, BAND_ROWS) for row in starts]
    pixels = np.concatenate([s.pixels for s in strips], axis=0)
    first = strips[0]
    return Image(pixels, first.colorspace, first.channels, dict(first.metadata)), size


def resize(pixels, width, height, filtername="") -> np.ndarray:
    """``pixels`` ``(H, W, C)`` resized to ``(height, width, C)`` float32 (OIIO ``resize``).

    The filter defaults to OIIO's choice (a good downsampling filter); resize linear,
    premultiplied values for correct results.

    Examples
    --------
    >>> resize(np.ones((10, 20, 3)), 8, 4).shape
    (4, 8, 3)
    """
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels, dtype=np.float32)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    h, w, c = pixels.shape
    if (w, h) == (width, height):
        return pixels.copy()
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(), pixels)
    out = oiio.ImageBufAlgo.resize(buf, filtername, 0.0, oiio.ROI(0, width, 0, height, 0, 1, 0, c))
    if out.has_error:
        raise ImageIOError(f"cannot resize a {w}x{h} image to {width}x{height}: {out.geterror()}")
    return np.asarray(out.get_pixels(oiio.FLOAT)).reshape(height, width, c)


def display_image(image: Image, ctx, height=None, display=None, view=None,
                  background=(0.0, 0.0, 0.0)) -> np.ndarray:
    """An image as display colour ``(h, w, 3)`` float32 in [0, 1], ready for a contact sheet.

    The premultiplied working-space pixels are resized to ``height`` rows first (keeping the
    aspect ratio; None: unchanged), then unpremultiplied, converted through the display/view
    (default: the config's) and composited over ``background`` (display colour) by alpha.

    Examples
    --------
    >>> from trinodes.color.config import ColorContext
    >>> ctx = ColorContext.from_sources(env={})
    >>> display_image(Image(np.full((40, 60, 3), 0.18), "ACEScg"), ctx, height=20).shape
    (20, 30, 3)
    """
    work = ctx.convert(image.rgb, image.colorspace, ctx.working_space)
    alpha = image.alpha
    pixels = work if alpha is None else np.concatenate([work, alpha[:, :, None]], axis=2)
    if height is not None and int(height) != pixels.shape[0]:
        height = max(1, int(height))
        width = max(1, int(round(pixels.shape[1] * height / pixels.shape[0])))
        pixels = resize(pixels, width, height)
    h, w = pixels.shape[:2]
    a = None if alpha is None else np.clip(pixels[:, :, 3].reshape(-1), 0.0, 1.0)
    rgb = _unpremultiplied(pixels[:, :, :3].reshape(-1, 3), a)
    shown = display_function(ctx, display, view)(rgb)
    if a is not None:
        shown = shown * a[:, None] + np.asarray(background, np.float32) * (1.0 - a[:, None])
    return shown.reshape(h, w, 3).astype(np.float32)
