"""
Command-line options shared by the ``trinodes`` commands
========================================================

What the commands read from their arguments in the same way: the flags every command takes
(``--ocio``, ``--ocio-context``, ``--debug``), the log level of the commands that render or check
(``--log-level``, ``--quiet``, ``--verbose``), the graph file with its ``--set`` overrides, the
``--ocio-context`` variables, the one-line colour set-up, and, for the picture commands
(``plot``, ``compare``), the colour flags, the colour context and the PNG output check; and the
exit statuses of every command.

Public API: :data:`EXIT_STATUSES` and the ``EXIT_*`` numbers, :class:`OneLineParser`,
:func:`add_common_args`,
:func:`add_log_args`, :func:`command_log`, :func:`log_streams`, :func:`colour_setup`,
:func:`add_graph_args`, :func:`context_vars`,
:func:`load_graph`, :func:`expand_graph`, :func:`add_colour_args`, :func:`positive`, :func:`color_context`,
:func:`check_picture_output`, :func:`in_user_terms`.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys

from ..color.config import ColorContext, environment_defaults
from ..color.provenance import describe_color
from ..engine.graph import Graph, parse_set
from ..engine.validate import color_context_for
from ..engine.variables import expand_variables
from ..errors import ImageIOError, Issue, TrinodesError, ValidationError
from ..progress import LOG_LEVELS, Log

__all__ = ["EXIT_OK", "EXIT_INTERNAL", "EXIT_BAD_INPUT", "EXIT_SKIPPED_FRAMES", "EXIT_INTERRUPTED",
           "EXIT_TERMINATED", "EXIT_STATUSES", "OneLineParser", "add_common_args", "add_log_args",
           "command_log",
           "log_streams", "colour_setup", "add_graph_args", "context_vars",
           "load_graph", "expand_graph", "add_colour_args",
           "positive", "color_context", "check_picture_output", "in_user_terms"]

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


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr, ``PROG: error: MESSAGE (see PROG
    --help)``, and exit status 2 (:data:`EXIT_BAD_INPUT`); its sub-command parsers are of this
    class too, and arguments left over name the command they were given to.

    Examples
    --------
    >>> import contextlib, io
    >>> parser = OneLineParser(prog="trinodes")
    >>> _ = parser.add_subparsers(dest="command").add_parser("render")
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err), contextlib.suppress(SystemExit):
    ...     parser.parse_args(["render", "--bogus"])
    >>> print(err.getvalue(), end="")
    trinodes render: error: unrecognized arguments: --bogus (see 'trinodes render --help')
    """

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")

    def parse_args(self, args=None, namespace=None):
        args, extras = self.parse_known_args(args, namespace)
        if extras:
            self._command_parser(args).error(f"unrecognized arguments: {' '.join(extras)}")
        return args

    def _command_parser(self, args):
        """The parser of the sub-command ``args`` names (else this one)."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                chosen = action.choices.get(getattr(args, action.dest, None))
                if chosen is not None:
                    return chosen._command_parser(args) \
                        if isinstance(chosen, OneLineParser) else chosen
        return self


def add_common_args(parser) -> None:
    """The flags of every command: ``--ocio``, ``--ocio-context``, ``--debug``."""
    parser.add_argument("--ocio", metavar="CONFIG", help="OCIO config (path or ocio:// URI); "
                        "overrides the graph's color.config and $OCIO")
    parser.add_argument("--ocio-context", metavar="KEY=VALUE", action="append", default=[],
                        help="OCIO context variable (repeatable)")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")


def add_log_args(parser) -> None:
    """``--log-level error|warning|info|debug`` (default info), with ``--quiet`` (``error``) and
    ``--verbose`` (``debug``) as its short forms; the three exclude each other."""
    talk = parser.add_mutually_exclusive_group()
    # default None, not "info": argparse lets an exclusive flag given its default value pass
    talk.add_argument("--log-level", choices=LOG_LEVELS, default=None,
                      help="error: errors only; warning: and warnings; info (default): and "
                           "progress, the summary and the files written; debug: and per-node "
                           "timings and the colour set-up")
    talk.add_argument("--quiet", dest="log_level", action="store_const", const="error",
                      help="print nothing but errors (--log-level error)")
    talk.add_argument("--verbose", dest="log_level", action="store_const", const="debug",
                      help="also print per-node timings and the colour set-up (--log-level debug)")


def command_log(args) -> Log:
    """The :class:`~trinodes.progress.Log` of the command's ``--log-level``."""
    return Log(getattr(args, "log_level", None) or "info")


class _DropWarnings:
    """A text stream that passes on every line but those starting with ``warning:``."""

    def __init__(self, stream):
        self.stream, self._line = stream, ""

    def write(self, text):
        self._line += text
        *lines, self._line = self._line.split("\n")
        for line in lines:
            if not line.startswith("warning:"):
                self.stream.write(line + "\n")
        return len(text)

    def flush(self):
        self.stream.flush()

    def isatty(self):
        return False


@contextlib.contextmanager
def log_streams(level: str):
    """For a command that prints without a :class:`~trinodes.progress.Log` (``fit``, ``bake``):
    below ``info`` its stdout is dropped, below ``warning`` also its ``warning:`` lines on
    stderr. Errors are printed by the command line after this, unfiltered."""
    log = Log(level or "info")
    saved = sys.stdout, sys.stderr
    try:
        if not log.enabled("info"):
            sys.stdout = open(os.devnull, "w")
        if not log.enabled("warning"):
            sys.stderr = _DropWarnings(saved[1])
        yield
    finally:
        if sys.stdout is not saved[0]:
            sys.stdout.close()
        if isinstance(sys.stderr, _DropWarnings):
            sys.stderr.write("\n" if sys.stderr._line else "")  # an unfinished last line
        sys.stdout, sys.stderr = saved


def colour_setup(color) -> str:
    """The colour set-up of a render in one line (printed at ``--log-level debug``): the config
    (URI or path, its name and cache id), the working space and the context variables.

    Examples
    --------
    >>> from trinodes.color.config import ColorContext
    >>> colour_setup(ColorContext.from_sources(context_vars={"SHOT": "sh010"}))[:14]
    'colour: config'
    """
    described = describe_color(color)
    context = ", ".join(f"{k}={v}" for k, v in described["context"].items()) or "none"
    return (f"colour: config {described['config']} ({described['name']}, cache id "
            f"{described['cache_id']}); working space {described['working_space']}; "
            f"context {context}")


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


def load_graph(args, path=None, expand=True):
    """The graph file ``path`` (default ``args.graph``) with the ``--set NODE.PARAM=VALUE``
    overrides applied and, unless ``expand`` is false, ``${NAME}`` expanded
    (:func:`expand_graph`)."""
    graph = Graph.load(args.graph if path is None else path)
    overrides = dict(parse_set(s) for s in getattr(args, "set", None) or [])
    graph = graph.with_overrides(overrides) if overrides else graph
    return expand_graph(graph, args) if expand else graph


def expand_graph(graph, args):
    """A copy of ``graph`` with ``${NAME}`` expanded from the graph's ``color.context``, the
    ``--ocio-context`` variables, the environment and the config's declared defaults
    (:mod:`trinodes.engine.variables`)."""
    return expand_variables(graph, context_vars(args), defaults=_config_defaults(graph, args))


def _config_defaults(graph, args) -> dict:
    """The defaults the graph's OCIO config declares for its environment variables (none when
    the config does not load: validation then reports it where it belongs)."""
    try:
        color = color_context_for(graph, ocio=getattr(args, "ocio", None))
    except TrinodesError:
        return {}
    return environment_defaults(color.config)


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


def check_picture_output(path, inputs=()) -> str:
    """Fail before any work when the picture could not be written, or would replace one of the
    ``inputs`` (the images and structure files the command reads)."""
    path = os.fspath(path)
    if not path.lower().endswith(".png"):
        raise ImageIOError(f"{path}: pictures are written as PNG; give a .png file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ImageIOError(f"{path}: folder {folder} does not exist")
    for source in inputs:
        if source and os.path.exists(source) and os.path.exists(path) \
                and os.path.samefile(source, path):
            raise ImageIOError(f"{path}: -o would overwrite the input {source}; write the "
                               "picture to another file")
    return path


# -- the commands that build their own graph ---------------------------------------------------
def in_user_terms(exc, terms: dict) -> ValidationError:
    """The error ``exc`` of a graph a command built itself (``fit``, ``edit IMAGE``), each line's
    location (``/nodes/fit/params/k``) named as the user gave it (``-k``): ``terms`` maps a
    location to a label, the longest that starts a line wins; a label ``None`` drops the
    location (the message names the file already).

    Examples
    --------
    >>> from trinodes.errors import NodeError
    >>> str(in_user_terms(ValidationError([Issue("/nodes/fit/params/k", "0 is below the minimum 1")]),
    ...                   {"/nodes/fit/params/k": "-k", "/nodes/fit": "photo.jpg"}))
    '-k: 0 is below the minimum 1'
    >>> str(in_user_terms(NodeError("src", "/a/photo.jpg: no such image file"), {"/nodes/src": None}))
    '/a/photo.jpg: no such image file'
    """
    lines = [str(i) for i in exc.issues] if isinstance(exc, ValidationError) \
        else str(exc).splitlines()
    return ValidationError([Issue("", _in_user_terms(line, terms)) for line in lines])


def _in_user_terms(line: str, terms: dict) -> str:
    for where in sorted(terms, key=len, reverse=True):
        if line.startswith(where + ":"):
            rest = line[len(where) + 1:].strip()
            return f"{terms[where]}: {rest}" if terms[where] else rest
    return line
