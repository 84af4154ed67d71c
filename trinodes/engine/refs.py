"""
References to node outputs
==========================

An input of a graph node names another node (its first output) or one of its outputs:
``"fit.structure"``. Below :mod:`.graph`, so that validation and execution read references
without importing the graph model that calls them.

Public API: :func:`parse_ref`.
"""

from __future__ import annotations

__all__ = ["parse_ref"]


def parse_ref(ref: str) -> tuple:
    """``"fit.structure"`` → ``("fit", "structure")``; ``"src"`` → ``("src", None)``.

    Examples
    --------
    >>> parse_ref("fit.structure"), parse_ref("src")
    (('fit', 'structure'), ('src', None))
    """
    node, _, port = ref.partition(".")
    return node, (port or None)
