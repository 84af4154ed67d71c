"""
Contact sheets
==============

Before/after pictures: display images side by side (or in a grid) at a common height, each with
its label underneath, written as an ordinary PNG.

Public API: :func:`contact_sheet`, :data:`DEFAULT_TILE_HEIGHT`.

Tiles are placed pixel for pixel (no resampling by the plotting library); only the labels and the
title are drawn with matplotlib (imported when a sheet is drawn). Display conversion is the
caller's: :func:`trinodes.viz.images.display_image` makes tiles through an OCIO display/view.

Examples
--------
>>> before = np.full((60, 80, 3), 0.2)
>>> after = np.full((60, 80, 3), 0.7)
>>> contact_sheet([("before", before), ("after", after)]).shape[2]
3
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .figure import figure_pixels, new_figure, write_png
from .images import resize

__all__ = ["contact_sheet", "DEFAULT_TILE_HEIGHT"]

#: Height of every tile when neither the caller nor the images say otherwise, in pixels.
DEFAULT_TILE_HEIGHT = 600

_BACKGROUND = (0.15, 0.15, 0.15)
_TEXT = "#f2f2f2"
_MIN_FONT_PX = 13.0


def _as_display(pixels) -> np.ndarray:
    """Display pixels as float32 ``(h, w, 3)`` in [0, 1] (uint8 scaled, grey replicated)."""
    arr = np.asarray(pixels)
    scale = 255.0 if arr.dtype == np.uint8 else 1.0
    arr = arr.astype(np.float32) / scale
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] not in (1, 3):
        raise ValueError(f"a tile needs (h, w, 3) or (h, w) pixels, got shape {arr.shape}")
    arr = np.repeat(arr, 3, axis=2) if arr.shape[2] == 1 else arr
    return np.clip(np.nan_to_num(arr, nan=0.0), 0.0, 1.0)


def _fit_height(pixels, height) -> np.ndarray:
    if pixels.shape[0] == height:
        return pixels
    width = max(1, int(round(pixels.shape[1] * height / pixels.shape[0])))
    return np.clip(resize(pixels, width, height), 0.0, 1.0)


@dataclass(frozen=True)
class _Layout:
    """Pixel geometry of a sheet: cells in a grid, a label strip under each tile.

    Each column is as wide as its widest tile; tiles are centred in their cells.
    """

    rows: int
    column_widths: tuple
    tile_height: int
    label_height: int
    gap: int
    title_height: int

    @property
    def columns(self) -> int:
        return len(self.column_widths)

    @property
    def size(self) -> tuple:
        width = sum(self.column_widths) + (self.columns + 1) * self.gap
        height = (self.title_height + self.rows * (self.tile_height + self.label_height)
                  + (self.rows + 1) * self.gap)
        return width, height

    @property
    def font_px(self) -> float:
        return self.label_height / 1.9

    def cell(self, index) -> tuple:
        """Top-left pixel ``(x, y)`` and width of cell ``index`` (row-major)."""
        row, col = divmod(index, self.columns)
        x = self.gap + sum(self.column_widths[:col]) + col * self.gap
        y = self.title_height + self.gap + row * (self.tile_height + self.label_height + self.gap)
        return x, y, self.column_widths[col]


def _layout(tiles, columns, title) -> _Layout:
    n = len(tiles)
    columns = int(columns) if columns else (n if n <= 4 else math.ceil(math.sqrt(n)))
    columns = max(1, min(columns, n))
    widths = tuple(max(t.shape[1] for t in tiles[c::columns]) for c in range(columns))
    tile_height = tiles[0].shape[0]
    font_px = max(_MIN_FONT_PX, tile_height / 20.0)
    label_height = int(round(1.9 * font_px))
    return _Layout(rows=math.ceil(n / columns), column_widths=widths, tile_height=tile_height,
                   label_height=label_height, gap=max(8, tile_height // 40),
                   title_height=int(round(2.2 * font_px)) if title else 0)


def _canvas(tiles, layout, background) -> np.ndarray:
    width, height = layout.size
    canvas = np.empty((height, width, 3), np.float32)
    canvas[...] = background
    for i, tile in enumerate(tiles):
        x, y, cell_width = layout.cell(i)
        x += (cell_width - tile.shape[1]) // 2
        canvas[y:y + tile.shape[0], x:x + tile.shape[1]] = tile
    return np.round(canvas * 255.0).astype(np.uint8)


def _fitted_text(text, width_px, font_px) -> tuple:
    """Font size (px) and text that fit ``width_px`` (smaller font, then an ellipsis)."""
    def fits(size, text):
        return 0.58 * size * len(text) <= width_px  # 0.58 em: DejaVu Sans's average advance

    size = font_px
    while not fits(size, text) and size > _MIN_FONT_PX * 0.8:
        size *= 0.9
    while len(text) > 2 and not fits(size, text):
        text = text[:-2] + "…"
    return size, text


def _labels(fig, labels, layout, title):
    width, height = layout.size
    to_pt = 72.0 / fig.dpi
    for i, label in enumerate(labels):
        x, y, cell_width = layout.cell(i)
        centre_y = y + layout.tile_height + layout.label_height / 2.0
        size, text = _fitted_text(str(label), cell_width, layout.font_px)
        fig.text((x + cell_width / 2.0) / width, 1.0 - centre_y / height, text,
                 ha="center", va="center", color=_TEXT, fontsize=size * to_pt)
    if title:
        size, text = _fitted_text(str(title), width - 2 * layout.gap, layout.font_px * 1.15)
        fig.text(0.5, 1.0 - (layout.gap + layout.title_height / 2.0) / height, text,
                 ha="center", va="center", color=_TEXT, fontsize=size * to_pt,
                 fontweight="bold")


def contact_sheet(images, out_path=None, tile_height=None, columns=None, title=None,
                  background=_BACKGROUND) -> np.ndarray:
    """Lay out labelled display images at a common height; optionally write a PNG.

    Parameters
    ----------
    images : sequence of (str, array_like)
        ``(label, pixels)``: display-encoded ``(h, w, 3)`` (or grey ``(h, w)``) pixels, uint8 or
        float in [0, 1]. Laid out row by row, in order.
    out_path : str, optional
        PNG file to write (atomically).
    tile_height : int, optional
        Height every image is resized to (OIIO); default: the smallest image height, at most
        :data:`DEFAULT_TILE_HEIGHT` when images differ.
    columns : int, optional
        Images per row; default all of them up to 4, else about a square grid.
    title : str, optional
        A line over the sheet.
    background : (float, float, float)
        Sheet colour (display RGB in [0, 1]).

    Returns
    -------
    numpy.ndarray
        The sheet, ``(height, width, 3)`` uint8.

    Raises
    ------
    ValueError
        No images, or pixels of the wrong shape.
    ImageIOError
        The PNG cannot be written.

    Examples
    --------
    >>> sheet = contact_sheet([("a", np.zeros((50, 50, 3))), ("b", np.ones((100, 50, 3)))],
    ...                       tile_height=40)
    >>> sheet.shape[0] > 40
    True
    """
    images = list(images)
    if not images:
        raise ValueError("a contact sheet needs at least one image")
    labels = [label for label, _ in images]
    tiles = [_as_display(pixels) for _, pixels in images]
    heights = {t.shape[0] for t in tiles}
    if tile_height is None:
        tile_height = min(heights) if len(heights) == 1 else min(min(heights),
                                                                 DEFAULT_TILE_HEIGHT)
    tiles = [_fit_height(t, max(1, int(tile_height))) for t in tiles]
    layout = _layout(tiles, columns, title)
    fig = new_figure(layout.size, facecolor=background)
    fig.figimage(_canvas(tiles, layout, background), xo=0, yo=0, origin="upper")
    _labels(fig, labels, layout, title)
    pixels = figure_pixels(fig)
    if out_path is not None:
        write_png(os.fspath(out_path), pixels)
    return pixels
