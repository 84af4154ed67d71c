"""
``trinodes validate``
=====================

``trinodes validate GRAPH`` checks a graph file without rendering: every problem of the graph
(:meth:`~trinodes.engine.graph.Graph.check`), then its input files, each with its location. With
``--frames RANGE`` it checks a shot as ``render --frames`` plans it (the graph at the first frame,
outputs that every frame would write) and every frame's input files
(:func:`~trinodes.sequence.render.frame_input_problems`), naming each bad frame (exit status 2).

Public API: :func:`add_validate_args`, :func:`cmd_validate`.
"""

from __future__ import annotations

from ..engine.validate import missing_file_issues
from ..errors import Issue, ValidationError
from ..frames import parse_frames
from ..sequence.render import ShotPlan
from ..sequence.substitute import frame_graph
from .options import (EXIT_OK, add_graph_args, colour_setup, command_log, context_vars,
                      load_graph)

__all__ = ["add_validate_args", "cmd_validate"]


def add_validate_args(parser) -> None:
    """Arguments of ``trinodes validate`` (the common flags are added by the command line)."""
    add_graph_args(parser)
    parser.add_argument("--frames", metavar="RANGE", help="check these frames of a sequence "
                        "graph, each frame's input files: 1001-1100, 1001-1100x2, 1,5,10-20")


def _check_files(graph) -> None:
    issues = missing_file_issues(graph)
    if issues:
        raise ValidationError(issues, graph.path)


def _check_frames(args, graph) -> tuple:
    """The colour context and frames of ``--frames``; every bad frame is an issue."""
    frames = parse_frames(args.frames, "--frames")
    first = frame_graph(graph, min(frames)) if frames else graph
    color = first.check(ocio=args.ocio, context_vars=context_vars(args))
    _check_files(first)                       # files without a frame in their name, every node
    plan = ShotPlan.make(graph, frames, ocio=args.ocio, context_vars=context_vars(args))
    if plan.bad:
        raise ValidationError([Issue(f"frame {frame}", message) for frame, message in plan.bad],
                              graph.path)
    return color, plan.frames


def cmd_validate(args) -> int:
    log = command_log(args)
    graph = load_graph(args)
    if args.frames is not None:
        color, frames = _check_frames(args, graph)
        what = f"{len(graph.nodes)} nodes, {len(frames)} frames"
    else:
        color = graph.check(ocio=args.ocio, context_vars=context_vars(args))
        _check_files(graph)
        what = f"{len(graph.nodes)} nodes"
    log.debug(colour_setup(color))
    if log.enabled("info"):
        print(f"{args.graph}: valid ({what})")
    return EXIT_OK
