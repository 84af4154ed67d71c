"""
Built-in nodes
==============

Importing this package registers every built-in node with the engine's registry, and the value
kinds they use (:mod:`.kinds`) with the engine's kinds. Each module holds one family: :mod:`.io`,
:mod:`.colour`, :mod:`.display`, :mod:`.point`, :mod:`.masks`, :mod:`.merge`, :mod:`.pattern`,
:mod:`.structure`, :mod:`.lights` (``plot_cloud`` is in :mod:`trinodes.viz.nodes`, with the drawing code).
:func:`trinodes.load_builtin_nodes` imports both on the registry's first look-up.
"""

from . import (  # noqa: F401  # noqa: F401
    colour,
    display,
    io,
    kinds,  # noqa: F401  (first: the nodes' ports name its kinds)
    lights,  # noqa: F401
    masks,
    merge,
    pattern,
    point,
    structure,
)

__all__ = []
