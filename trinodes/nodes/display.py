"""
Display node
============

``display`` renders an image for a monitor through the show's output transform: OCIO's
``DisplayViewTransform`` from the image's colour space to a display and view of the graph's config
(the view's looks included), as ``oiiotool --ociodisplay`` does. The result is tagged with the
display's colour space, so a following ``write`` stores it as it is.

Public API (ops): ``display``; :func:`display_view_problems` (the check ``write`` shares).

Examples
--------
>>> from trinodes.engine import Graph
>>> g = Graph()
>>> _ = g.add("src", "pattern", kind="constant", width=1, height=1, color=[0.18, 0.18, 0.18])
>>> _ = g.add("view", "display", inputs={"image": "src"}, view="Un-tone-mapped")
>>> image = g.evaluate("view")
>>> image.colorspace, [round(float(v), 3) for v in image.rgb[0, 0]]
('sRGB - Display', [0.461, 0.461, 0.461])
"""

from __future__ import annotations

from ..engine import Bool, ColorNode, String, register
from ..errors import ColorError, Issue

__all__ = ["Display", "display_view_problems"]


def display_view_problems(params, ctx) -> dict:
    """The ``display`` and ``view`` parameters against the config's displays and views:
    ``{field: text}``, empty when they are known (or no config is loaded yet)."""
    if ctx is None or ctx.color is None:
        return {}
    try:
        ctx.color.display_view(params["display"] or None, params["view"] or None)
    except ColorError as exc:
        return {"display" if str(exc).startswith("unknown display") else "view": str(exc)}
    return {}


@register
class Display(ColorNode):
    """Convert to a display and view of the config (the show's output transform, its looks
    included), as ``oiiotool --ociodisplay``; the output is tagged with the display's colour space.

    ``display`` defaults to the config's default display and ``view`` to that display's default
    view.
    """

    op = "display"
    params = (
        String("display", "", doc="Display of the OCIO config (default: the config's default)."),
        String("view", "", doc="View of that display (default: the display's default view)."),
        Bool("looks_bypass", False, doc="Leave out the looks the view applies."),
    )

    def check(self, params, where, ctx):
        return [Issue(f"{where}/params/{field}", message)
                for field, message in display_view_problems(params, ctx).items()]

    def output_space(self, p, ctx, input_space):
        return ctx.color.display_space(p.display or None, p.view or None)

    def transform(self, inputs, p, ctx):
        return ctx.color.display_transform(inputs["image"].colorspace, p.display or None,
                                           p.view or None, p.looks_bypass)
