"""
``trinodes compare``
====================

``trinodes compare A B [...] -o sheet.png`` writes a labelled before/after contact sheet through
the config's default display/view.

Public API: :func:`add_compare_args`, :func:`cmd_compare`.

Examples
--------
>>> import argparse
>>> parser = argparse.ArgumentParser()
>>> add_compare_args(parser)
>>> parser.parse_args(["a.png", "b.png"]).output
'sheet.png'
"""

from __future__ import annotations

import os

from ..color.io import read_image
from ..errors import Issue, ValidationError
from ..viz.images import display_image
from ..viz.sheet import DEFAULT_TILE_HEIGHT, contact_sheet
from .options import add_colour_args, check_picture_output, color_context, positive

__all__ = ["add_compare_args", "cmd_compare"]


def add_compare_args(parser):
    """Arguments of ``trinodes compare`` (the common flags are added by the command line)."""
    parser.add_argument("images", nargs="+", metavar="IMAGE", help="images, in order")
    parser.add_argument("-o", "--output", default="sheet.png", help="PNG to write (sheet.png)")
    parser.add_argument("--labels", nargs="+", metavar="LABEL",
                        help="one label per image (default: the file names)")
    parser.add_argument("--height", type=positive,
                        help=f"tile height in pixels (default: the smallest image's, at most "
                             f"{DEFAULT_TILE_HEIGHT}); every image is resized to it")
    parser.add_argument("--columns", type=positive, help="images per row (default: up to 4)")
    add_colour_args(parser)


def _labels(args) -> list:
    labels = getattr(args, "labels", None)
    if not labels:
        return [os.path.basename(p) for p in args.images]
    if len(labels) != len(args.images):
        raise ValidationError([Issue("--labels", f"{len(labels)} labels for "
                                                 f"{len(args.images)} images")])
    return list(labels)


def cmd_compare(args) -> int:
    """``trinodes compare``: write a labelled contact sheet of the images."""
    out = check_picture_output(args.output, args.images)
    labels = _labels(args)
    ctx = color_context(args)
    colorspace = getattr(args, "colorspace", "auto")
    images = [read_image(os.fspath(p), ctx, colorspace) for p in args.images]
    height = (getattr(args, "height", None)
              or min(min(img.size[1] for img in images), DEFAULT_TILE_HEIGHT))
    display, view = getattr(args, "display", None), getattr(args, "view", None)
    tiles = [(label, display_image(img, ctx, height, display, view, (0.15, 0.15, 0.15)))
             for label, img in zip(labels, images, strict=False)]
    title = getattr(args, "title", None)
    if title is None:
        shown = display or ctx.default_display_view()[0]
        title = f"display {shown}, view {view or ctx.config.getDefaultView(shown)}"
    contact_sheet(tiles, out, tile_height=height, columns=getattr(args, "columns", None),
                  title=title)
    print(f"wrote {out}")
    return 0
