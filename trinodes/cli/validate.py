"""
``trinodes validate``
=====================

``trinodes validate GRAPH`` checks a graph file without rendering: every problem of the graph
(:meth:`~trinodes.engine.graph.Graph.check`), then its input files, each with its location.

Public API: :func:`add_validate_args`, :func:`cmd_validate`.
"""

from __future__ import annotations

from ..engine.validate import missing_file_issues
from ..errors import ValidationError
from .options import EXIT_OK, add_graph_args, context_vars, load_graph

__all__ = ["add_validate_args", "cmd_validate"]


def add_validate_args(parser) -> None:
    """Arguments of ``trinodes validate`` (the common flags are added by the command line)."""
    add_graph_args(parser)


def _check_files(graph) -> None:
    issues = missing_file_issues(graph)
    if issues:
        raise ValidationError(issues, graph.path)


def cmd_validate(args) -> int:
    graph = load_graph(args)
    graph.check(ocio=args.ocio, context_vars=context_vars(args))
    _check_files(graph)
    print(f"{args.graph}: valid ({len(graph.nodes)} nodes)")
    return EXIT_OK
