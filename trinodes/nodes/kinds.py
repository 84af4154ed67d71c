"""
Value kinds of the built-in nodes
=================================

The kinds the engine does not know by itself, registered with it: :data:`STRUCTURE`, a
:class:`~trinodes.method.structure.Structure`, kept in a disk cache as its JSON dictionary.

Public API: :data:`STRUCTURE`.

Examples
--------
>>> from trinodes.engine.kinds import kind_of
>>> from trinodes.method.structure import Structure
>>> kind_of(Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.3, 0.1]])) == STRUCTURE
True
"""

from __future__ import annotations

from ..engine.kinds import register_kind
from ..method.structure import Structure

__all__ = ["STRUCTURE"]

STRUCTURE = register_kind("structure", Structure, encode=Structure.to_dict,
                          decode=Structure.from_dict)
