"""
``trinodes plot``
=================

``trinodes plot IMAGE [--structure S.json] [--target T.json] -o cloud.png`` draws the image's
colours as a point cloud in the working space with the structure's triangles.

Public API: :func:`add_plot_args`, :func:`cmd_plot`.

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

from ..errors import StructureError
from ..method.structure import Structure
from ..viz.cloud import DEFAULT_MAX_POINTS, DEFAULT_SIZE, DEFAULT_SIZE_TARGET, plot_cloud
from ..viz.images import display_function, image_cloud, read_cloud
from .options import add_colour_args, check_picture_output, color_context, positive

__all__ = ["add_plot_args", "cmd_plot"]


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


def add_plot_args(parser):
    """Arguments of ``trinodes plot`` (the common flags are added by the command line)."""
    parser.add_argument("image", help="image file")
    parser.add_argument("--structure", metavar="S.json", help="structure to draw")
    parser.add_argument("--target", metavar="T.json",
                        help="edited structure: drawn beside the source, over the recolored cloud")
    parser.add_argument("-o", "--output", default="cloud.png", help="PNG to write (cloud.png)")
    parser.add_argument("--width", type=positive, help="width in pixels (default 1600)")
    parser.add_argument("--height", type=positive,
                        help="height in pixels (default 800, 1500 with --target)")
    parser.add_argument("--max-points", type=positive, default=DEFAULT_MAX_POINTS,
                        help=f"points drawn at most (default {DEFAULT_MAX_POINTS})")
    parser.add_argument("--seed", type=int, default=0, help="seed of the subsampling (default 0)")
    parser.add_argument("--no-recolor", action="store_true",
                        help="draw the target over the unmoved cloud")
    add_colour_args(parser)


def _plot_size(args, has_target):
    default = DEFAULT_SIZE_TARGET if has_target else DEFAULT_SIZE
    width = getattr(args, "width", None) or default[0]
    height = getattr(args, "height", None) or round(width * default[1] / default[0])
    return width, height


def cmd_plot(args) -> int:
    """``trinodes plot``: write the point-cloud picture of an image."""
    out = check_picture_output(args.output, (args.image, getattr(args, "structure", None),
                                             getattr(args, "target", None)))
    ctx = color_context(args)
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
