"""
Value kinds
===========

The kinds of value that flow on graph edges, by name, which kinds an input port accepts, and how a
kind's values are kept in a disk cache. The engine itself knows only the colour layer's values
(:class:`~trinodes.color.image.Image` and :class:`~trinodes.color.image.Mask`); every other kind
(a structure, say) is registered from above with :func:`register_kind`, by the package that
defines its values.

Public API: :data:`IMAGE`, :data:`MASK`, :func:`register_kind`, :func:`accepts`, :func:`kind_of`,
:func:`codec`, :class:`Codec`.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

from ..color.image import Image, Mask

__all__ = ["IMAGE", "MASK", "register_kind", "accepts", "kind_of", "codec", "Codec"]


class Codec(NamedTuple):
    """How a kind's values are kept as JSON: ``encode(value) -> dict``, ``decode(dict)``."""

    encode: Callable
    decode: Callable


# kind name -> value class; port kind -> value kinds it takes; kind name -> Codec
_CLASSES: dict = {}
_ACCEPTS: dict = {}
_CODECS: dict = {}


def register_kind(name: str, cls: type, accepts=(), encode=None, decode=None) -> str:
    """Declare a value kind: its name, its value class, the other kinds a port of it takes, and,
    for values a disk cache may keep, their JSON ``encode`` and ``decode``; returns ``name``.

    Examples
    --------
    >>> class Tag:
    ...     pass
    >>> TAG = register_kind("example_tag", Tag)
    >>> kind_of(Tag()), accepts(TAG, IMAGE)
    ('example_tag', False)
    """
    _CLASSES[name] = cls
    _ACCEPTS[name] = {name, *accepts}
    if encode is not None and decode is not None:
        _CODECS[name] = Codec(encode, decode)
    return name


#: Kinds of the colour layer's values; a mask port also takes an image (one of its channels).
IMAGE = register_kind("image", Image)
MASK = register_kind("mask", Mask, accepts=("image",))


def accepts(port_kind: str, value_kind: str) -> bool:
    """Whether an input port of ``port_kind`` takes a value of ``value_kind``.

    Examples
    --------
    >>> accepts(MASK, IMAGE), accepts(IMAGE, MASK)
    (True, False)
    """
    return value_kind in _ACCEPTS.get(port_kind, {port_kind})


def kind_of(value) -> str:
    """The kind name of a runtime value."""
    for name, cls in _CLASSES.items():
        if type(value) is cls:
            return name
    for name, cls in _CLASSES.items():
        if isinstance(value, cls):
            return name
    raise TypeError(f"not a graph value: {type(value).__name__}")


def codec(kind: str):
    """The :class:`Codec` of ``kind``, or ``None`` when its values are not kept on disk."""
    return _CODECS.get(kind)
