"""
``trinodes bake``
=================

``trinodes bake GRAPH --from A --to B -o look.clf`` exports a section of a graph (structure
nodes included) as a shaper + 3-D LUT (``.clf``, ``.cube``, ``.spi3d``): the command line of
:func:`trinodes.bake.bake_section`. It prints what it wrote, the file's accuracy against the exact
render and the OCIO config entry that applies it; a clip is exit 2 unless ``--allow-clip``.
``--log-level debug`` (``--verbose``) says on stderr what size, shaper, format, sampling and
lattice warp were chosen and why, with the time of each step.

Public API: :func:`add_bake_args`, :func:`cmd_bake`.
"""

from __future__ import annotations

import sys

from ..bake import DEFAULT_SHAPER_SIZE, DEFAULT_SIZES, FORMATS, bake_section
from .options import command_log, context_vars, load_graph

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
    parser.add_argument("--size", type=int, default=None,
                        help="3-D LUT points per axis (default: "
                             + ", ".join(f"{n} for {ext}" for ext, n in DEFAULT_SIZES.items())
                             + ")")
    parser.add_argument("--shaper", default="auto",
                        help="input shaper: auto (default: linear for input within 0 .. 1, else "
                             "log for scene-linear input) or a name of "
                             "trinodes.engine.preview.SHAPERS (log, acescct, linear)")
    parser.add_argument("--shaper-size", type=int, default=DEFAULT_SHAPER_SIZE,
                        help=f".cube 1-D shaper entries (default {DEFAULT_SHAPER_SIZE})")
    parser.add_argument("--input-space", metavar="SPACE",
                        help="colour space of the file's input and output values (default: the "
                             "section's, as rendered); converted to the section's inside the file")
    parser.add_argument("--allow-clip", action="store_true",
                        help="write a file whose input domain does not hold the section's input "
                             "(a warning instead of an error)")
    parser.add_argument("--no-warp", dest="warp", action="store_false",
                        help=".clf, .cube: keep the lattice even (as preview) instead of refining "
                             "a lattice warp (a LUT1D after the shaper) on the section's input")
    parser.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                        help="override a parameter; VALUE is JSON when it parses (repeatable)")


def cmd_bake(args) -> int:
    """Run ``trinodes bake``; returns the exit status (errors raise :class:`TrinodesError`)."""
    graph = load_graph(args)
    result = bake_section(graph, args.from_node, args.to_node, args.output, size=args.size,
                          shaper=args.shaper, shaper_size=args.shaper_size,
                          input_space=args.input_space,
                          allow_clip=getattr(args, "allow_clip", False),
                          ocio=getattr(args, "ocio", None),
                          context_vars=context_vars(args), log=command_log(args),
                          warp=getattr(args, "warp", True))
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(result.summary())
    print(result.accuracy_line())
    print("OCIO config:\n" + result.snippet())
    return 0
