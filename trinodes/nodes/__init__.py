"""
Built-in nodes
==============

Importing this package registers every built-in node with the engine's registry. Each module holds
one family: :mod:`.io`, :mod:`.colour`, :mod:`.pattern`, :mod:`.structure`.
"""

from . import colour, io, pattern, structure  # noqa: F401
from . import plot  # noqa: F401
from . import display, masks, merge, point  # noqa: F401

__all__ = []
