"""
``trinodes bake``
=================

``trinodes bake GRAPH --from A --to B -o look.cube`` exports a section of a graph (structure
nodes included) as a shaper + 3-D LUT (``.cube``, ``.clf``, ``.spi3d``): the command line of
:func:`trinodes.bake.bake_section`.

Public API: :func:`add_bake_args`, :func:`cmd_bake`.
"""

from __future__ import annotations

import sys

from ..bake import DEFAULT_SHAPER_SIZE, FORMATS, bake_section
from .options import context_vars, load_graph

__all__ = ["add_bake_args", "cmd_bake"]


def add_bake_args(parser) -> None:
    """Arguments of ``trinodes bake`` (the common flags are added by the command line)."""
    parser.add_argument("graph", help="graph file (.json)")
    parser.add_argument("--from", dest="from_node", required=True, metavar="NODE",
                        help="first node of the section")
    parser.add_argument("--to", dest="to_node", required=True, metavar="NODE",
                        help="last node of the section")
    parser.add_argument("-o", "--output", required=True,
                        help=f"LUT file to write ({', '.join(FORMATS)})")
    parser.add_argument("--size", type=int, default=33, help="3-D LUT points per axis (default 33)")
    parser.add_argument("--shaper", default="auto",
                        help="input shaper: auto (default: log for scene-linear input, else "
                             "linear) or a name of trinodes.engine.preview.SHAPERS (log, acescct, "
                             "linear)")
    parser.add_argument("--shaper-size", type=int, default=DEFAULT_SHAPER_SIZE,
                        help=f".cube 1-D shaper entries (default {DEFAULT_SHAPER_SIZE})")
    parser.add_argument("--input-space", metavar="SPACE",
                        help="colour space of the section's input (default: as rendered)")
    parser.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                        help="override a parameter; VALUE is JSON when it parses (repeatable)")


def cmd_bake(args) -> int:
    """Run ``trinodes bake``; returns the exit status (errors raise :class:`TrinodesError`)."""
    graph = load_graph(args)
    result = bake_section(graph, args.from_node, args.to_node, args.output, size=args.size,
                          shaper=args.shaper, shaper_size=args.shaper_size,
                          input_space=args.input_space, ocio=getattr(args, "ocio", None),
                          context_vars=context_vars(args))
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(result.summary())
    return 0
