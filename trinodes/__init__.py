"""
trinodes
========

A node framework for colour work on images, built around triangular structures in linear RGB.

Public API: :class:`Graph`, :class:`Image`, :class:`Mask`, :class:`Structure`, the exceptions of
:mod:`trinodes.errors`, and :func:`load_builtin_nodes` (called by the engine's registry on its first
look-up).

Examples
--------
>>> import trinodes
>>> g = trinodes.Graph()
>>> g.add("src", "read", path="in.png")
'src'
"""

from .color.image import Image, Mask
from .errors import ColorError, ImageIOError, NodeError, StructureError, TrinodesError, ValidationError

__version__ = "0.1.0"

__all__ = ["Graph", "Image", "Mask", "Structure", "TrinodesError", "ValidationError", "ColorError",
           "ImageIOError", "StructureError", "NodeError", "load_builtin_nodes", "__version__"]


def load_builtin_nodes() -> None:
    """Register the built-in nodes, their value kinds and the shot modes of ``fit_structure``.

    The engine knows no node by name; its registry calls this once, before its first look-up.
    """
    # function-level: the façade stays light (no networkx, numba or OCIO until a node is used)
    from . import nodes  # noqa: F401  (the built-in nodes register themselves)
    from .sequence import shot  # noqa: F401  (fit_structure's frames and track modes)
    from .viz import nodes as _viz_nodes  # noqa: F401  (plot_cloud, with the drawing code)


def __getattr__(name):
    # lazy: keeps `import trinodes` light (no networkx, numba or OCIO until they are used)
    if name == "Structure":
        from .method.structure import Structure

        return Structure
    if name == "Graph":
        from .engine.graph import Graph

        return Graph
    raise AttributeError(name)
