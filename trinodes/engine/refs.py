"""
Input references
================

An input of a node names another node (its first output) or one of its outputs: ``"src"`` or
``"fit.structure"``. This module is below the graph model, so that validation, planning and
execution read references without importing the graph (which imports them to render).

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
