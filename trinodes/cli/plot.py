"""
The ``plot`` and ``compare`` commands
=====================================

``trinodes plot IMAGE [--structure S.json] [--target T.json] -o cloud.png`` draws the image's
colours as a point cloud in the working space with the structure's triangles;
``trinodes compare A B [...] -o sheet.png`` writes a labelled before/after contact sheet
through the config's default display/view.

Public API: :func:`add_plot_args`, :func:`cmd_plot`, :func:`add_compare_args`,
:func:`cmd_compare`.

The command line adds the common flags (``--ocio``, ``--ocio-context``, ``--debug``); bad input
raises :class:`~trinodes.errors.TrinodesError` subclasses, which it prints as one line (exit 2).

Examples
--------
>>> import argparse
>>> parser = argparse.ArgumentParser()
>>> add_plot_args(parser)
>>> parser.parse_args(["photo.exr", "--structure", "s.json"]).output
'cloud.png'
"""

from __future__ import annotations

import os

from ..color.config import ColorContext
from ..color.io import read_image
from ..errors import ImageIOError, Issue, StructureError, ValidationError
from ..method.structure import Structure
from ..options import context_vars
from .cloud import DEFAULT_MAX_POINTS, DEFAULT_SIZE, DEFAULT_SIZE_TARGET, plot_cloud
from .images import display_function, display_image, image_cloud, read_cloud
from .sheet import DEFAULT_TILE_HEIGHT, contact_sheet

__all__ = ["add_plot_args", "cmd_plot", "add_compare_args", "cmd_compare"]


# --------------------------------------------------------------------------------------------
# shared


def _colour_args(parser):
    parser.add_argument("--colorspace", default="auto",
                        help="colour space of the image files (default auto)")
    parser.add_argument("--working-space", default="scene_linear",
                        help="working space (default scene_linear)")
    parser.add_argument("--display", help="OCIO display (default: the config's)")
    parser.add_argument("--view", help="OCIO view (default: the display's)")
    parser.add_argument("--title", help="title over the picture")


def _positive(text) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _color_context(args):
    return ColorContext.from_sources(cli=getattr(args, "ocio", None),
                                     working_space=getattr(args, "working_space", "scene_linear"),
                                     context_vars=context_vars(args))


def _check_output(path) -> str:
    """Fail before any work when the picture could not be written."""
    path = os.fspath(path)
    if not path.lower().endswith(".png"):
        raise ImageIOError(f"{path}: pictures are written as PNG; give a .png file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ImageIOError(f"{path}: folder {folder} does not exist")
    return path


def _load_structure(path, ctx, role):
    structure = Structure.load(path)
    if structure.working_space is not None:
        theirs = (ctx.resolve_space(structure.working_space)
                  if ctx.has_space(structure.working_space) else structure.working_space)
        if theirs != ctx.working_space:
            raise StructureError(f"{path}: structure is in {structure.working_space!r} but the "
                                 f"working space is {ctx.working_space!r} (see --working-space)")
    try:
        return structure.validate(role)
    except StructureError as exc:
        raise StructureError(f"{path}: {exc}") from None


# --------------------------------------------------------------------------------------------
# plot


def add_plot_args(parser):
    """Arguments of ``trinodes plot`` (the common flags are added by the command line)."""
    parser.add_argument("image", help="image file")
    parser.add_argument("--structure", metavar="S.json", help="structure to draw")
    parser.add_argument("--target", metavar="T.json",
                        help="edited structure: drawn beside the source, over the recolored cloud")
    parser.add_argument("-o", "--output", default="cloud.png", help="PNG to write (cloud.png)")
    parser.add_argument("--width", type=_positive, help="width in pixels (default 1600)")
    parser.add_argument("--height", type=_positive,
                        help="height in pixels (default 800, 1500 with --target)")
    parser.add_argument("--max-points", type=_positive, default=DEFAULT_MAX_POINTS,
                        help=f"points drawn at most (default {DEFAULT_MAX_POINTS})")
    parser.add_argument("--seed", type=int, default=0, help="seed of the subsampling (default 0)")
    parser.add_argument("--no-recolor", action="store_true",
                        help="draw the target over the unmoved cloud")
    _colour_args(parser)


def _plot_size(args, has_target):
    default = DEFAULT_SIZE_TARGET if has_target else DEFAULT_SIZE
    width = getattr(args, "width", None) or default[0]
    height = getattr(args, "height", None) or round(width * default[1] / default[0])
    return width, height


def cmd_plot(args) -> int:
    """``trinodes plot``: write the point-cloud picture of an image."""
    out = _check_output(args.output)
    ctx = _color_context(args)
    target_path = getattr(args, "target", None)
    if target_path and not getattr(args, "structure", None):
        raise StructureError("--target needs --structure (the structure it is moved from)")
    role = "source" if target_path else "target"
    structure_path = getattr(args, "structure", None)
    structure = _load_structure(structure_path, ctx, role) if structure_path else None
    target = _load_structure(target_path, ctx, "target") if target_path else None
    seed = getattr(args, "seed", 0)
    max_points = getattr(args, "max_points", None) or DEFAULT_MAX_POINTS
    image, size = read_cloud(args.image, ctx, getattr(args, "colorspace", "auto"), max_points,
                             seed)
    points = image_cloud(image, ctx, max_points, seed)
    title = getattr(args, "title", None)
    if title is None:
        title = f"{os.path.basename(args.image)}  ({size[0]}x{size[1]}, {len(points)} points, " \
                f"{ctx.working_space})"
    plot_cloud(points, display_function(ctx, getattr(args, "display", None),
                                        getattr(args, "view", None)),
               structure, target, out_path=out, size=_plot_size(args, target is not None),
               max_points=max_points, seed=seed, title=title,
               recolor=not getattr(args, "no_recolor", False))
    print(f"wrote {out}")
    return 0


# --------------------------------------------------------------------------------------------
# compare


def add_compare_args(parser):
    """Arguments of ``trinodes compare`` (the common flags are added by the command line)."""
    parser.add_argument("images", nargs="+", metavar="IMAGE", help="images, in order")
    parser.add_argument("-o", "--output", default="sheet.png", help="PNG to write (sheet.png)")
    parser.add_argument("--labels", nargs="+", metavar="LABEL",
                        help="one label per image (default: the file names)")
    parser.add_argument("--height", type=_positive,
                        help=f"tile height in pixels (default: the smallest image's, at most "
                             f"{DEFAULT_TILE_HEIGHT}); every image is resized to it")
    parser.add_argument("--columns", type=_positive, help="images per row (default: up to 4)")
    _colour_args(parser)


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
    out = _check_output(args.output)
    labels = _labels(args)
    ctx = _color_context(args)
    colorspace = getattr(args, "colorspace", "auto")
    images = [read_image(os.fspath(p), ctx, colorspace) for p in args.images]
    height = (getattr(args, "height", None)
              or min(min(img.size[1] for img in images), DEFAULT_TILE_HEIGHT))
    display, view = getattr(args, "display", None), getattr(args, "view", None)
    tiles = [(label, display_image(img, ctx, height, display, view, (0.15, 0.15, 0.15)))
             for label, img in zip(labels, images)]
    title = getattr(args, "title", None)
    if title is None:
        shown = display or ctx.default_display_view()[0]
        title = f"display {shown}, view {view or ctx.config.getDefaultView(shown)}"
    contact_sheet(tiles, out, tile_height=height, columns=getattr(args, "columns", None),
                  title=title)
    print(f"wrote {out}")
    return 0
