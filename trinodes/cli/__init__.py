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

Public API: :func:`main`, :func:`build_parser`, :func:`chosen_command`, :data:`COMMANDS`,
:data:`LOGGED`.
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

__all__ = ["main", "build_parser", "chosen_command", "COMMANDS", "LOGGED"]



# Each command's module is imported only when that command runs (or its --help is asked for):
# the commands' imports (the editor, the drawing code, the bake, the sequence runners) are
# start-up heavy, and a render should pay for its own only. Function-level, each commented.

def _render():
    from . import render  # function-level: the chosen command only (see above)
    return render.add_render_args, render.cmd_render


def _validate():
    from . import validate  # function-level: the chosen command only
    return validate.add_validate_args, validate.cmd_validate


def _nodes():
    from . import nodes  # function-level: the chosen command only
    return nodes.add_nodes_args, nodes.cmd_nodes


def _fit():
    from . import fit  # function-level: the chosen command only
    return fit.add_fit_args, fit.cmd_fit


def _fit_lights():
    from . import lights  # function-level: the chosen command only
    return lights.add_lights_args, lights.cmd_fit_lights


def _plot():
    from . import plot  # function-level: the chosen command only (matplotlib)
    return plot.add_plot_args, plot.cmd_plot


def _compare():
    from . import compare  # function-level: the chosen command only
    return compare.add_compare_args, compare.cmd_compare


def _bake():
    from . import bake  # function-level: the chosen command only
    return bake.add_bake_args, bake.cmd_bake


def _edit():
    from . import edit  # function-level: the chosen command only (the editor's server)
    return edit.add_edit_args, edit.cmd_edit


def _demo():
    from . import demo  # function-level: the chosen command only
    return demo.add_demo_args, demo.cmd_demo


def _schema():
    from . import schema  # function-level: the chosen command only
    return schema.add_schema_args, schema.cmd_schema


#: name -> (help, function returning the command's ``(add_arguments, run)`` functions, importing
#: its module on first call)
COMMANDS = {
    "render": ("render a graph file", _render),
    "validate": ("check a graph file without rendering", _validate),
    "nodes": ("list the available nodes", _nodes),
    "fit": ("fit a triangular structure to an image and write it", _fit),
    "fit-lights": ("estimate an image's lights and their weights, write them", _fit_lights),
    "plot": ("draw an image's colours as a point cloud (PNG)", _plot),
    "compare": ("labelled before/after contact sheet (PNG)", _compare),
    "bake": ("export a section of a graph as a 3-D LUT (.cube, .clf, .spi3d)", _bake),
    "edit": ("edit a graph's triangles in the browser (local editor)", _edit),
    "demo": ("render the bundled example on the bundled photograph", _demo),
    "schema": ("write the JSON Schema of graph files", _schema),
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


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of every command, in plain text; with ``command``, only that
    command's arguments are declared (the others keep their name and help), so that only its
    module is imported."""
    parser = OneLineParser(prog="trinodes", description=DESCRIPTION, epilog=_epilog(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"trinodes {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                title="commands")
    for name, (help_text, load) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if command is not None and name != command:
            continue
        load()[0](p)
        if name in LOGGED:
            add_log_args(p)
        add_common_args(p)
    return parser


def chosen_command(argv) -> str | None:
    """The command named in ``argv`` (the first word that is not an option), or None."""
    word = next((a for a in argv if not a.startswith("-")), None)
    return word if word in COMMANDS else None


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = chosen_command(argv)
    # no command named (``trinodes --help``, a typo): the table's names and help suffice
    parser = build_parser(command or "")
    args = parser.parse_args(argv)
    run = COMMANDS[args.command][1]()[1]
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
