"""
Exact-size figures and PNG files
================================

The plumbing the pictures of :mod:`trinodes.viz` share: a matplotlib figure of an exact size in
pixels rendered off-screen by the Agg backend (no window, no ``pyplot`` and no global backend
switch), its pixels as an array, and atomic PNG writing through OpenImageIO.

Public API: :func:`new_figure`, :func:`figure_pixels`, :func:`write_png`, :data:`DPI`.

matplotlib is imported inside :func:`new_figure` only, so importing this module (or ``trinodes``)
never imports it.

Examples
--------
>>> fig = new_figure((320, 200))
>>> figure_pixels(fig).shape
(200, 320, 3)
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ImageIOError
from ..files import atomic_path

__all__ = ["new_figure", "figure_pixels", "write_png", "DPI", "MAX_SIDE"]

#: Dots per inch of every figure: font sizes in points map to pixels as ``px = pt * DPI / 72``.
DPI = 100

#: Largest width or height accepted, in pixels.
MAX_SIDE = 16384


def _check_size(size) -> tuple:
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ImageIOError(f"picture size must be (width, height) in pixels, got {size!r}") \
            from None
    if not (16 <= width <= MAX_SIDE and 16 <= height <= MAX_SIDE):
        raise ImageIOError(f"picture size {width}x{height} px is outside 16..{MAX_SIDE} px")
    return width, height


def new_figure(size, facecolor="white"):
    """A matplotlib ``Figure`` of ``size = (width, height)`` pixels on an Agg canvas.

    Examples
    --------
    >>> new_figure((100, 50)).get_size_inches().tolist()
    [1.0, 0.5]
    """
    width, height = _check_size(size)
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise ImageIOError("drawing pictures needs matplotlib: pip install 'trinodes[plot]'") \
            from None

    fig = Figure(figsize=(width / DPI, height / DPI), dpi=DPI, facecolor=facecolor)
    FigureCanvasAgg(fig)
    fig.trinodes_size = (width, height)
    return fig


def figure_pixels(fig) -> np.ndarray:
    """Render ``fig`` and return its pixels, ``(height, width, 3)`` uint8, exactly the size asked.

    Agg rounds the canvas to whole pixels; a one-pixel difference from the size given to
    :func:`new_figure` is cropped or padded with the figure's face colour.
    """
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    width, height = getattr(fig, "trinodes_size", (rgba.shape[1], rgba.shape[0]))
    out = np.empty((height, width, 3), np.uint8)
    face = np.round(np.array(fig.get_facecolor()[:3]) * 255).astype(np.uint8)
    out[...] = face
    h, w = min(height, rgba.shape[0]), min(width, rgba.shape[1])
    out[:h, :w] = rgba[:h, :w, :3]
    return out


def write_png(path, pixels) -> str:
    """Write ``(H, W, 3)`` uint8 display pixels to a PNG file atomically; returns the path.

    Raises
    ------
    ImageIOError
        The folder does not exist or the file cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> grey = np.full((4, 6, 3), 128, np.uint8)
    >>> p = write_png(os.path.join(tempfile.mkdtemp(), "grey.png"), grey)
    >>> os.path.getsize(p) > 0
    True
    """
    import OpenImageIO as oiio

    path = os.fspath(path)
    pixels = np.ascontiguousarray(pixels, dtype=np.uint8)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ImageIOError(f"{path}: folder {folder} does not exist")
    if not path.lower().endswith(".png"):
        raise ImageIOError(f"{path}: pictures are written as PNG; give a .png file name")
    height, width, channels = pixels.shape
    spec = oiio.ImageSpec(width, height, channels, oiio.UINT8)
    spec.attribute("oiio:ColorSpace", "sRGB")
    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise ImageIOError(f"{path}: cannot write PNG: {oiio.geterror() or 'unknown error'}")
        ok = out.write_image(pixels)
        error = out.geterror()
        ok = out.close() and ok
        if not ok:
            raise ImageIOError(f"{path}: cannot write PNG: {error or oiio.geterror()}")
    return path
