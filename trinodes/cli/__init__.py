"""
The ``trinodes`` command
========================

``trinodes COMMAND ...``: one module per command (:mod:`.render`, :mod:`.validate`,
:mod:`.nodes`, :mod:`.demo`, :mod:`.fit`, :mod:`.lights`, :mod:`.plot`, :mod:`.compare`,
:mod:`.bake`, :mod:`.edit`, :mod:`.schema`), the options they share in :mod:`.options`, and here
the table of commands and :func:`main`, which turns errors into one line each on stderr and an exit
status (:data:`~.options.EXIT_STATUSES`: 0 success, 2 bad input, 3 frames skipped, 130
interrupted, 143 terminated, 1 internal error); ``--debug`` adds the traceback. With ``render
--json`` an error is also a JSON object on stdout (``exit_status``, ``error``). The commands of
:data:`LOGGED` take ``--log-level`` (:func:`~.options.add_log_args`). ``python -m trinodes.cli``
runs it too.

Public API: :func:`main`, :func:`build_parser`, :data:`COMMANDS`, :data:`LOGGED`.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import traceback

from .. import __version__
from ..errors import TrinodesError, ValidationError
from ..progress import quiet_notices
from .bake import add_bake_args, cmd_bake
from .compare import add_compare_args, cmd_compare
from .demo import add_demo_args, cmd_demo
from .edit import add_edit_args, cmd_edit
from .fit import add_fit_args, cmd_fit
from .lights import add_lights_args, cmd_fit_lights
from .nodes import add_nodes_args, cmd_nodes
from .options import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_STATUSES,
    EXIT_TERMINATED,
    OneLineParser,
    add_common_args,
    add_log_args,
    log_streams,
)
from .plot import add_plot_args, cmd_plot
from .render import add_render_args, cmd_render
from .schema import add_schema_args, cmd_schema
from .validate import add_validate_args, cmd_validate

__all__ = ["main", "build_parser", "COMMANDS", "LOGGED"]

#: name -> (help, function adding arguments, function running the command)
COMMANDS = {
    "render": ("render a graph file", add_render_args, cmd_render),
    "validate": ("check a graph file without rendering", add_validate_args, cmd_validate),
    "nodes": ("list the available nodes", add_nodes_args, cmd_nodes),
    "fit": ("fit a triangular structure to an image and write it", add_fit_args, cmd_fit),
    "fit-lights": ("estimate an image's lights and their weights, write them",
                   add_lights_args, cmd_fit_lights),
    "plot": ("draw an image's colours as a point cloud (PNG)", add_plot_args, cmd_plot),
    "compare": ("labelled before/after contact sheet (PNG)", add_compare_args, cmd_compare),
    "bake": ("export a section of a graph as a 3-D LUT (.cube, .clf, .spi3d)", add_bake_args,
             cmd_bake),
    "edit": ("edit a graph's triangles in the browser (local editor)", add_edit_args, cmd_edit),
    "demo": ("render the bundled example on the bundled photograph", add_demo_args, cmd_demo),
    "schema": ("write the JSON Schema of graph files", add_schema_args, cmd_schema),
}

#: Commands with ``--log-level`` (``--quiet``, ``--verbose``) -> whether the command prints
#: through its :class:`~trinodes.progress.Log` (else :func:`~.options.log_streams` filters it).
LOGGED = {"render": True, "validate": True, "fit": False, "fit-lights": False, "bake": False}

DESCRIPTION = ("Colour work on images with triangular structures in linear RGB: render, check\n"
               "and inspect graphs of nodes, fit and draw structures, export looks.")


def _epilog() -> str:
    statuses = "\n".join(f"  {code:<5}{meaning}" for code, meaning in EXIT_STATUSES.items())
    return (f"exit status:\n{statuses}\n\n"
            "Errors are one line each on stderr; --debug adds the traceback.\n"
            "Run 'trinodes COMMAND --help' for the arguments of a command.")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command, in plain text."""
    parser = OneLineParser(prog="trinodes", description=DESCRIPTION, epilog=_epilog(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"trinodes {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                title="commands")
    for name, (help_text, add_args, _) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_args(p)
        if name in LOGGED:
            add_log_args(p)
        add_common_args(p)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    run = COMMANDS[args.command][2]
    # a render farm cancels with SIGTERM: unwind as for Ctrl-C (temporary files removed)
    previous = signal.signal(signal.SIGTERM, _interrupt) \
        if threading.current_thread() is threading.main_thread() else None
    if getattr(args, "log_level", None) in ("error", "warning"):
        quiet_notices()                     # the kernels' "compiling" line is information
    try:
        if LOGGED.get(args.command) is False:
            with log_streams(args.log_level):
                return run(args)
        return run(args)
    except ValidationError as exc:
        for line in str(exc).splitlines():
            print(f"trinodes: error: {line}", file=sys.stderr)
        return _json_error(args, EXIT_BAD_INPUT, str(exc))
    except TrinodesError as exc:
        where = getattr(args, "graph", None)
        text = str(exc)
        if where and not text.startswith(where):
            text = f"{where}: {text}"
        print(f"trinodes: error: {text}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return _json_error(args, EXIT_BAD_INPUT, text)
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, _Terminated)
        what = "interrupted (terminated: SIGTERM)" if terminated else "interrupted"
        print(f"trinodes: {what}", file=sys.stderr)
        return _json_error(args, EXIT_TERMINATED if terminated else EXIT_INTERRUPTED, what)
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stdout = open(os.devnull, "w")
        return EXIT_OK
    except Exception as exc:  # an internal error: a bug in trinodes
        print(f"trinodes: internal error: {type(exc).__name__}: {exc}"
              + ("" if args.debug else " (run with --debug for the traceback)"), file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return _json_error(args, EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {exc}")
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _json_error(args, code: int, message: str) -> int:
    """With ``--json``, the error as a JSON object on stdout too (``error``: its first line,
    ``errors``: every line, as on stderr); returns ``code``."""
    if getattr(args, "json", False):
        graph = getattr(args, "graph", None)
        lines = message.splitlines() or [message]
        error = {"graph": os.path.abspath(graph) if graph else None, "exit_status": code,
                 "error": lines[0], "errors": lines}
        print(json.dumps(error, indent=2))
    return code


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread (exit status 128 + 15)."""


def _interrupt(signum, frame):
    raise _Terminated
