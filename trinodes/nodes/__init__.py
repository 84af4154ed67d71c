"""
Built-in nodes
==============

Importing this package registers every built-in node with the engine's registry, and the value
kinds they use (:mod:`.kinds`) with the engine's kinds. Each module holds one family: :mod:`.io`,
:mod:`.colour`, :mod:`.display`, :mod:`.point`, :mod:`.masks`, :mod:`.merge`, :mod:`.pattern`, :mod:`.structure`, :mod:`.lights`
(``plot_cloud`` is in :mod:`trinodes.viz.nodes`, with the drawing code).
:func:`trinodes.load_builtin_nodes` imports both on the registry's first look-up.
"""

from . import kinds  # noqa: F401  (first: the nodes' ports name its kinds)
from . import colour, io, pattern, structure  # noqa: F401
from . import display, masks, merge, point  # noqa: F401
from . import lights  # noqa: F401

__all__ = []
