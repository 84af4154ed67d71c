"""
Colour space conversion node
============================

``colorspace`` converts between two colour spaces of the graph's OCIO config and re-tags the image;
it can also apply an OCIO look or a LUT file (``.cube``, ``.clf``, ``.spi3d``, ...) through OCIO.

Public API (ops): ``colorspace``.
"""

from __future__ import annotations

from ..engine import Choice, ColorNode, ColorSpace, FilePath, String, register
from ..errors import ColorError, Issue

__all__ = ["ColorSpaceNode"]


@register
class ColorSpaceNode(ColorNode):
    """Convert colour from ``from`` (default: the image's current colour space) to ``to``.

    With ``look``, the conversion is OCIO's LookTransform ``from -> to`` through those looks; with
    ``file``, the LUT is applied after the conversion, in ``to``. The output is tagged ``to``, so a
    grade made in ACEScct stays tagged ACEScct until converted back.
    """

    op = "colorspace"
    params = (
        ColorSpace("to", None, optional=True, doc="Target colour space (default: the working space)."),
        ColorSpace("from", None, optional=True, doc="Source colour space (default: the image's tag)."),
        String("look", "", doc="OCIO look(s) to apply, e.g. 'shot_grade' or '+a,-b'."),
        FilePath("file", None, optional=True, must_exist=True,
                 doc="LUT file applied through OCIO after converting."),
        Choice("direction", "forward", choices=("forward", "inverse"), doc="Direction of the LUT file."),
    )

    def check(self, params, where, ctx):
        if not params["look"] or ctx is None or ctx.color is None:
            return []
        try:
            ctx.color.check_looks(params["look"])
        except ColorError as exc:
            return [Issue(f"{where}/params/look", str(exc))]
        return []

    def _spaces(self, p, ctx, image_space):
        src = ctx.color.resolve_space(p["from"]) if p["from"] else image_space
        dst = ctx.color.resolve_space(p.to) if p.to else ctx.color.working_space
        return src, dst

    def output_space(self, p, ctx, input_space):
        return self._spaces(p, ctx, input_space)[1]

    def transform(self, inputs, p, ctx):
        src, dst = self._spaces(p, ctx, inputs["image"].colorspace)
        return ctx.color.transform(src, dst, look=p.look or None,
                                   file=ctx.path(p.file) if p.file else None,
                                   direction=p.direction, file_space=dst)
