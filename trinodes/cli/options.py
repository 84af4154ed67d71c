"""
Command-line options shared by the ``trinodes`` commands
========================================================

What the commands read from their arguments in the same way: the flags every command takes
(``--ocio``, ``--ocio-context``, ``--debug``), the graph file with its ``--set`` overrides, the
``--ocio-context`` variables, and, for the picture commands (``plot``, ``compare``), the colour
flags, the colour context and the PNG output check; and the exit statuses of every command.

Public API: :data:`EXIT_STATUSES` and the ``EXIT_*`` numbers, :func:`add_common_args`,
:func:`add_graph_args`, :func:`context_vars`,
:func:`load_graph`, :func:`add_colour_args`, :func:`positive`, :func:`color_context`,
:func:`check_picture_output`.
"""

from __future__ import annotations

import argparse
import os

from ..color.config import ColorContext
from ..engine.graph import Graph, parse_set
from ..engine.variables import expand_variables
from ..errors import ImageIOError, Issue, ValidationError

__all__ = ["EXIT_OK", "EXIT_INTERNAL", "EXIT_BAD_INPUT", "EXIT_SKIPPED_FRAMES", "EXIT_INTERRUPTED",
           "EXIT_TERMINATED", "EXIT_STATUSES", "add_common_args", "add_graph_args", "context_vars",
           "load_graph", "add_colour_args",
           "positive", "color_context", "check_picture_output"]

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_SKIPPED_FRAMES = 0, 1, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # 128 + SIGINT, 128 + SIGTERM

#: exit status -> what it means (printed by ``trinodes --help``)
EXIT_STATUSES = {
    EXIT_OK: "success",
    EXIT_INTERNAL: "internal error (a bug in trinodes: please report it)",
    EXIT_BAD_INPUT: "bad input: graph, parameters, files, colour spaces",
    EXIT_SKIPPED_FRAMES: "frames were skipped (render --skip-bad-frames)",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C)",
    EXIT_TERMINATED: "terminated (SIGTERM, as a render farm cancels)",
}


def add_common_args(parser) -> None:
    """The flags of every command: ``--ocio``, ``--ocio-context``, ``--debug``."""
    parser.add_argument("--ocio", metavar="CONFIG", help="OCIO config (path or ocio:// URI); "
                        "overrides the graph's color.config and $OCIO")
    parser.add_argument("--ocio-context", metavar="KEY=VALUE", action="append", default=[],
                        help="OCIO context variable (repeatable)")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")


def add_graph_args(parser) -> None:
    """The graph file and its ``--set`` overrides."""
    parser.add_argument("graph", help="graph file (.json)")
    parser.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                        help="override a parameter; VALUE is JSON when it parses (repeatable)")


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
    graph = Graph.load(args.graph)
    overrides = dict(parse_set(s) for s in getattr(args, "set", None) or [])
    graph = graph.with_overrides(overrides) if overrides else graph
    return expand_variables(graph, context_vars(args))


# -- the picture commands ----------------------------------------------------------------------
def add_colour_args(parser) -> None:
    """Colour flags of ``plot`` and ``compare``."""
    parser.add_argument("--colorspace", default="auto",
                        help="colour space of the image files (default auto)")
    parser.add_argument("--working-space", default="scene_linear",
                        help="working space (default scene_linear)")
    parser.add_argument("--display", help="OCIO display (default: the config's)")
    parser.add_argument("--view", help="OCIO view (default: the display's)")
    parser.add_argument("--title", help="title over the picture")


def positive(text) -> int:
    """An argument type: a positive integer.

    Examples
    --------
    >>> positive("3")
    3
    """
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def color_context(args):
    """The colour context of ``--ocio``, ``--working-space`` and ``--ocio-context``."""
    return ColorContext.from_sources(cli=getattr(args, "ocio", None),
                                     working_space=getattr(args, "working_space", "scene_linear"),
                                     context_vars=context_vars(args))


def check_picture_output(path) -> str:
    """Fail before any work when the picture could not be written."""
    path = os.fspath(path)
    if not path.lower().endswith(".png"):
        raise ImageIOError(f"{path}: pictures are written as PNG; give a .png file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ImageIOError(f"{path}: folder {folder} does not exist")
    return path
