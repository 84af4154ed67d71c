"""
The bundled demo
================

``trinodes demo`` renders the example graphs bundled in ``trinodes/data/demo`` on the bundled
photograph into an output folder and prints, per output, what was done and where it went.

Public API: :func:`add_demo_args`, :func:`cmd_demo`, :func:`run_demo`, :func:`demo_graphs`.
"""

from __future__ import annotations

import os
from importlib import resources

from ..engine.graph import Graph
from ..errors import ImageIOError
from .options import EXIT_OK

__all__ = ["add_demo_args", "cmd_demo", "run_demo", "demo_graphs", "DEMO_DIR"]

DEMO_DIR = str(resources.files("trinodes") / "data" / "demo")
DEMO_GRAPHS = ("convert.json", "paper_edits.json")


def demo_graphs() -> list:
    """Paths of the bundled demo graph files."""
    return [os.path.join(DEMO_DIR, name) for name in DEMO_GRAPHS]


def _retarget(graph: Graph, out_dir: str) -> Graph:
    """Point every ``write`` path of the form ``OUT/name`` into ``out_dir``."""
    for nd in graph.nodes.values():
        path = nd.params.get("path")
        if isinstance(path, str) and path.startswith("OUT/"):
            nd.params["path"] = os.path.join(out_dir, path[4:])
    return graph


def _describe(graph: Graph, path: str) -> str:
    """The ``meta.doc`` of the node that wrote ``path``, else its op."""
    for nd in graph.nodes.values():
        if nd.params.get("path") == path:
            return (nd.meta or {}).get("doc", nd.op)
    return "output"


def run_demo(out_dir: str = "trinodes-demo", ocio: str | None = None, echo=print) -> list:
    """Render the demo graphs into ``out_dir``; returns the files written."""
    out_dir = os.path.abspath(out_dir)
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise ImageIOError(f"{out_dir}: cannot make the output folder: "
                           f"{exc.strerror or exc}") from None
    written = []
    for path in demo_graphs():
        graph = _retarget(Graph.load(path), out_dir)
        title = graph.extra.get("meta", {}).get("title", os.path.basename(path))
        result = graph.render(ocio=ocio)
        echo(f"{title}:")
        for warning in result.warnings:
            echo(f"  warning: {warning}")
        for file in result.written:
            echo(f"  {_describe(graph, file)}\n      -> {os.path.relpath(file)}")
        written += result.written
    return written


def add_demo_args(parser) -> None:
    """Arguments of ``trinodes demo`` (the common flags are added by the command line)."""
    parser.add_argument("-o", "--output", default="trinodes-demo",
                        help="output folder (default ./trinodes-demo)")


def cmd_demo(args) -> int:
    run_demo(args.output, ocio=args.ocio)
    return EXIT_OK
