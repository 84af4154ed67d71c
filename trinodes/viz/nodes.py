"""
Picture nodes
=============

``plot_cloud`` draws an image's colours as a point cloud in the working space, with a structure's
axis and triangles (and an edited target beside it), and writes the PNG: the ``trinodes plot``
command inside a graph.

Public API (ops): ``plot_cloud``.

It lives with the drawing code it runs, above the other nodes; :func:`trinodes.load_builtin_nodes`
registers it with them. matplotlib is imported only when the node runs, so loading the nodes never
imports it.
"""

from __future__ import annotations

from ..engine import IMAGE, REQUIRED, Bool, FilePath, Input, Int, Node, String, register
from ..errors import Issue, StructureError
from ..nodes.kinds import STRUCTURE
from ..nodes.structure import check_structure_space
from .cloud import DEFAULT_SIZE, DEFAULT_SIZE_TARGET, plot_cloud
from .images import display_function, image_cloud

__all__ = ["PlotCloud"]


@register
class PlotCloud(Node):
    """Write a point-cloud picture (PNG) of an image's colours in the working space.

    Two views: looking down the illuminant axis, and from the side. Each point is drawn in its own
    colour through the config's default display/view; a ``structure`` adds its axis and triangles,
    labelled with their hues; a ``target`` adds a second column showing it over the cloud
    recolored from ``structure`` to ``target``. At most ``max_points`` pixels are drawn (a fixed
    random subsample); fully transparent pixels are left out.
    """

    op = "plot_cloud"
    category = "io"
    sink = True
    inputs = (
        Input("image", IMAGE),
        Input("structure", STRUCTURE, optional=True, doc="Structure to draw over the cloud."),
        Input("target", STRUCTURE, optional=True,
              doc="Edited structure, drawn beside the source over the recolored cloud."),
    )
    outputs = ()
    params = (
        FilePath("path", REQUIRED, output=True,
                 doc="Output .png file; relative to the graph's folder."),
        Int("width", 1600, min=16, max=16384, doc="Width in pixels."),
        Int("height", 0, min=0, max=16384,
            doc="Height in pixels; 0: half the width, or 15/16 of it with a target."),
        Int("max_points", 60000, min=1, max=10_000_000, doc="Points drawn at most."),
        Int("seed", 0, doc="Seed of the subsampling."),
        String("title", "", doc="Title over the picture."),
        Bool("recolor", True, doc="Show the target over the recolored cloud (else unmoved)."),
    )

    def check(self, params, where, ctx):
        path = params.get("path")
        if isinstance(path, str) and path and not path.lower().endswith(".png"):
            return [Issue(f"{where}/params/path", f"{path!r}: the picture is a PNG; "
                                                  f"give a .png file name")]
        return []

    def compute(self, inputs, p, ctx):
        structure, target = inputs.get("structure"), inputs.get("target")
        if target is not None and structure is None:
            raise StructureError("a target needs the structure it is moved from "
                                 "(connect 'structure')")
        if structure is not None:
            check_structure_space(structure, ctx).validate(
                "source" if target is not None else "target")
        if target is not None:
            check_structure_space(target, ctx).validate("target")
        default = DEFAULT_SIZE_TARGET if target is not None else DEFAULT_SIZE
        size = (p.width, p.height or round(p.width * default[1] / default[0]))
        points = image_cloud(inputs["image"], ctx.color, p.max_points, p.seed)
        path = ctx.path(p.path)
        plot_cloud(points, display_function(ctx.color), structure, target, out_path=path,
                   size=size, max_points=p.max_points, seed=p.seed, title=p.title or None,
                   recolor=p.recolor)
        ctx.written.append(path)
        return {}
