"""
Command-line options shared by the ``trinodes`` commands
========================================================

What ``render``, ``validate``, ``bake``, ``plot`` and ``compare`` read from their arguments in the
same way: the graph file with its ``--set`` overrides, and ``--ocio-context`` variables.

Public API: :func:`context_vars`, :func:`load_graph`.
"""

from __future__ import annotations

from .errors import Issue, ValidationError

__all__ = ["context_vars", "load_graph"]


def context_vars(args) -> dict:
    """``--ocio-context KEY=VALUE`` (repeatable) as a dict.

    Examples
    --------
    >>> import argparse
    >>> context_vars(argparse.Namespace(ocio_context=["SHOT=sh010"]))
    {'SHOT': 'sh010'}
    """
    out = {}
    for item in getattr(args, "ocio_context", None) or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValidationError([Issue("--ocio-context", f"{item!r} is not KEY=VALUE")])
        out[key] = value
    return out


def load_graph(args):
    """The graph file ``args.graph`` with the ``--set NODE.PARAM=VALUE`` overrides applied and
    ``${NAME}`` expanded (:mod:`trinodes.engine.variables`)."""
    from .engine.graph import Graph, parse_set
    from .engine.variables import expand_variables

    graph = Graph.load(args.graph)
    overrides = dict(parse_set(s) for s in getattr(args, "set", None) or [])
    graph = graph.with_overrides(overrides) if overrides else graph
    return expand_variables(graph, context_vars(args))
