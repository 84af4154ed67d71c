"""
The ``trinodes`` command
========================

``trinodes COMMAND ...``: one module per command (:mod:`.render`, :mod:`.validate`,
:mod:`.nodes`, :mod:`.demo`, :mod:`.fit`, :mod:`.lights`, :mod:`.plot`, :mod:`.compare`,
:mod:`.bake`, :mod:`.edit`), the options
they share in :mod:`.options`, and here the table of commands and :func:`main`, which turns
errors into one line each on stderr and an exit status (:data:`~.options.EXIT_STATUSES`: 0
success, 2 bad input, 3 frames skipped, 130 interrupted, 143 terminated, 1 internal error);
``--debug`` adds the traceback. ``python -m trinodes.cli`` runs it too.

Public API: :func:`main`, :func:`build_parser`, :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import traceback

from .. import __version__
from ..errors import TrinodesError, ValidationError
from .bake import add_bake_args, cmd_bake
from .compare import add_compare_args, cmd_compare
from .demo import add_demo_args, cmd_demo
from .edit import add_edit_args, cmd_edit
from .fit import add_fit_args, cmd_fit
from .lights import add_lights_args, cmd_fit_lights
from .nodes import add_nodes_args, cmd_nodes
from .options import (EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK, EXIT_STATUSES,
                      EXIT_TERMINATED, add_common_args)
from .plot import add_plot_args, cmd_plot
from .render import add_render_args, cmd_render
from .validate import add_validate_args, cmd_validate

__all__ = ["main", "build_parser", "COMMANDS"]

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
}

DESCRIPTION = ("Colour work on images with triangular structures in linear RGB: render, check\n"
               "and inspect graphs of nodes, fit and draw structures, export looks.")


def _epilog() -> str:
    statuses = "\n".join(f"  {code:<5}{meaning}" for code, meaning in EXIT_STATUSES.items())
    return (f"exit status:\n{statuses}\n\n"
            "Errors are one line each on stderr; --debug adds the traceback.\n"
            "Run 'trinodes COMMAND --help' for the arguments of a command.")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command, in plain text."""
    parser = argparse.ArgumentParser(prog="trinodes", description=DESCRIPTION, epilog=_epilog(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"trinodes {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                title="commands")
    for name, (help_text, add_args, _) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_args(p)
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
    try:
        return run(args)
    except ValidationError as exc:
        for line in str(exc).splitlines():
            print(f"trinodes: error: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except TrinodesError as exc:
        where = getattr(args, "graph", None)
        text = str(exc)
        if where and not text.startswith(where):
            text = f"{where}: {text}"
        print(f"trinodes: error: {text}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        print("trinodes: interrupted", file=sys.stderr)
        return EXIT_TERMINATED if isinstance(exc, _Terminated) else EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stdout = open(os.devnull, "w")
        return EXIT_OK
    except Exception as exc:  # an internal error: a bug in trinodes
        print(f"trinodes: internal error: {type(exc).__name__}: {exc}"
              + ("" if args.debug else " (run with --debug for the traceback)"), file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return EXIT_INTERNAL
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread (exit status 128 + 15)."""


def _interrupt(signum, frame):
    raise _Terminated
