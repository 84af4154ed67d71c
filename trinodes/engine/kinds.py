"""
Value kinds
===========

The kinds of value that flow on graph edges, by name, and which kinds an input port accepts.

Public API: :data:`IMAGE`, :data:`MASK`, :data:`STRUCTURE`, :func:`accepts`, :func:`kind_of`.
"""

from __future__ import annotations

__all__ = ["IMAGE", "MASK", "STRUCTURE", "KINDS", "accepts", "kind_of"]

IMAGE = "image"
MASK = "mask"
STRUCTURE = "structure"
KINDS = (IMAGE, MASK, STRUCTURE)

# An input port of kind K also takes values of these kinds (a mask port takes an image and uses
# one of its channels).
_ACCEPTS = {IMAGE: {IMAGE}, MASK: {MASK, IMAGE}, STRUCTURE: {STRUCTURE}}


def accepts(port_kind: str, value_kind: str) -> bool:
    """Whether an input port of ``port_kind`` takes a value of ``value_kind``.

    Examples
    --------
    >>> accepts(MASK, IMAGE), accepts(IMAGE, STRUCTURE)
    (True, False)
    """
    return value_kind in _ACCEPTS.get(port_kind, {port_kind})


def kind_of(value) -> str:
    """The kind name of a runtime value."""
    from ..color.image import Image, Mask
    from ..method.structure import Structure

    for cls, name in ((Image, IMAGE), (Mask, MASK), (Structure, STRUCTURE)):
        if isinstance(value, cls):
            return name
    raise TypeError(f"not a graph value: {type(value).__name__}")
