"""
``trinodes edit``
=================

``trinodes edit IMAGE_OR_GRAPH [-k N|auto] [-o GRAPH] [--port N] [--no-open]`` starts the editor
(:mod:`trinodes.editor`) on ``127.0.0.1`` and opens it in the browser. Given an image it fits a
structure (``-k``, default ``auto``) and edits the standard graph
(:func:`~trinodes.editor.session.standard_graph`), saved to ``-o`` (default
``<stem>.trinodes.json`` beside the image); given a graph file, it edits that graph's
``edit_structure``, ``structural_filter`` and ``gamut_reproject`` parameters (saved to ``-o`` or
the graph itself). Once listening it prints ``serving http://127.0.0.1:PORT/`` (flushed); Ctrl-C
or SIGTERM stop it.

Public API: :func:`add_edit_args`, :func:`build_session`, :func:`cmd_edit`.
"""

from __future__ import annotations

import os

from ..editor.command import missing_extra, serve
from ..editor.session import EditSession, standard_graph
from ..engine.graph import parse_set
from ..errors import Issue, TrinodesError, ValidationError
from .fit import k_value
from .options import EXIT_OK, context_vars, expand_graph, in_user_terms, load_graph

__all__ = ["add_edit_args", "build_session", "cmd_edit"]


def add_edit_args(parser) -> None:
    """Arguments of ``trinodes edit`` (the common flags are added by the command line)."""
    parser.add_argument("input", metavar="IMAGE_OR_GRAPH", help="an image file, or a graph "
                        "file (.json) with an edit_structure node")
    parser.add_argument("-k", type=k_value, default="auto", help="triangles to fit to an image, "
                        "or auto (the default: one per prominent hue peak)")
    parser.add_argument("-o", "--output", metavar="GRAPH", help="graph file that save writes "
                        "(default: <stem>.trinodes.json beside the image, or the graph itself)")
    parser.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (default "
                        "8765; 0: a free port)")
    parser.add_argument("--no-open", action="store_true", help="do not open the browser")
    parser.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                        help="override a parameter of the graph; VALUE is JSON when it parses")


def build_session(args) -> EditSession:
    """The :class:`~trinodes.editor.session.EditSession` for parsed ``trinodes edit`` args."""
    path = args.input
    if not os.path.isfile(path):
        raise ValidationError([Issue(path, "no such file")])
    if args.output and os.path.isdir(args.output):
        raise ValidationError([Issue("-o", f"{args.output} is a folder, not a graph file name")])
    if path.lower().endswith(".json"):
        # as render and validate load it, but save writes ${NAME} as the file has it
        written = load_graph(args, path, expand=False)
        output = args.output or path
    else:
        written = standard_graph(path, k=args.k, graph_path=args.output)
        output = written.path
        if args.set:
            written = written.with_overrides(dict(parse_set(s) for s in args.set))
    try:
        return EditSession(expand_graph(written, args), output=output,
                           ocio=getattr(args, "ocio", None), context_vars=context_vars(args),
                           written=written)
    except TrinodesError as exc:
        if path.lower().endswith(".json"):
            raise                         # the user's own graph: its file and node names
        raise in_user_terms(exc, _image_terms(path, args.set)) from exc


def _image_terms(path, sets=()) -> dict:
    """The locations of the editor's graph for an image, as the user named them (the image,
    ``-k``, each ``--set NODE.PARAM``)."""
    terms = {"/nodes/src/params/path": path, "/nodes/src": None, "/nodes/fit/params/k": "-k",
             "/nodes/fit": path}
    for item in sets:
        node, param = parse_set(item)[0].partition(".")[::2]
        terms[f"/nodes/{node}/params/{param}"] = f"--set {node}.{param}"
    return terms


def cmd_edit(args) -> int:
    """Run ``trinodes edit``; returns the exit status (errors raise :class:`TrinodesError`)."""
    missing_extra()
    session = build_session(args)
    try:
        serve(session, args.port, open_browser=not args.no_open)
    finally:
        session.close()
    return EXIT_OK
