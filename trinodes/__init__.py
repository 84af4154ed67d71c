"""
trinodes
========

A node framework for colour work on images, built around triangular structures in linear RGB.

Public API: :class:`Graph`, :class:`Image`, :class:`Mask`, :class:`Structure`, and the exceptions of
:mod:`trinodes.errors`.

Examples
--------
>>> import trinodes
>>> g = trinodes.Graph()
>>> g.add("src", "read", path="in.png")
'src'
"""

from .color.image import Image, Mask
from .errors import (ColorError, ImageIOError, NodeError, StructureError, TrinodesError,
                     ValidationError)

__version__ = "0.1.0"

__all__ = ["Graph", "Image", "Mask", "Structure", "TrinodesError", "ValidationError", "ColorError",
           "ImageIOError", "StructureError", "NodeError", "__version__"]


def __getattr__(name):
    # lazy: keeps `import trinodes` light (no networkx, numba or OCIO until they are used)
    if name == "Structure":
        from .method.structure import Structure

        return Structure
    if name == "Graph":
        from .engine.graph import Graph

        return Graph
    raise AttributeError(name)
