"""
The ``trinodes`` command
========================

``trinodes render GRAPH``, ``validate GRAPH``, ``nodes``, ``demo`` and the method's own commands.
Exit status: 0 success, 2 bad input (graph, parameters, files), 1 internal error, 3 frames were
skipped (``--skip-bad-frames``). Errors are one line
each on stderr; ``--debug`` adds the traceback.

Public API: :func:`main`, :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import traceback

from .errors import TrinodesError, ValidationError
from .options import context_vars, load_graph

__all__ = ["main", "COMMANDS"]

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2


def _common(parser):
    parser.add_argument("--ocio", metavar="CONFIG", help="OCIO config (path or ocio:// URI); "
                        "overrides the graph's color.config and $OCIO")
    parser.add_argument("--ocio-context", metavar="KEY=VALUE", action="append", default=[],
                        help="OCIO context variable (repeatable)")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")


def _graph_args(parser):
    parser.add_argument("graph", help="graph file (.json)")
    parser.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                        help="override a parameter; VALUE is JSON when it parses (repeatable)")


def _issue(where, message):
    from .errors import Issue

    return Issue(where, message)


# -- commands ----------------------------------------------------------------------------------
def _check_files(graph) -> None:
    from .engine.validate import missing_file_issues

    issues = missing_file_issues(graph)
    if issues:
        raise ValidationError(issues, graph.path)


def _check_renders_something(graph) -> None:
    from .engine import registry

    classes = [registry.get(nd.op) for nd in graph.nodes.values()]
    if None in classes:
        return                                   # an unknown op: validation names it
    if not any(cls.sink for cls in classes):
        sinks = ", ".join(op for op in registry.ops() if registry.get(op).sink)
        raise ValidationError([_issue("/nodes", f"nothing to render: no node writes a file "
                                                f"(add one of: {sinks})")], graph.path)


def cmd_validate(args) -> int:
    graph = load_graph(args)
    graph.check(ocio=args.ocio, context_vars=context_vars(args))
    _check_files(graph)
    print(f"{args.graph}: valid ({len(graph.nodes)} nodes)")
    return EXIT_OK


def cmd_render(args) -> int:
    from .progress import Progress

    graph = load_graph(args)
    _check_renders_something(graph)
    if args.frames is not None or args.scheduler or args.workers or args.skip_bad_frames:
        from .sequence.command import render_shot

        return render_shot(args, graph, context_vars(args))
    from .sequence.command import quality_options

    options = quality_options(args)
    progress = Progress(quiet=args.quiet)
    result = graph.render(ocio=args.ocio, context_vars=context_vars(args), progress=progress,
                          disk_cache=args.cache, check_files=True, **options)
    parts = [f"{len(result.evaluated)} nodes"]
    for label, names in (("from cache", result.from_cache), ("fused", result.fused),
                         ("baked into a preview LUT", result.baked),
                         ("streamed", result.streamed), ("outputs up to date", result.up_to_date)):
        if names:
            parts.append(f"{len(names)} {label}")
    n = len(result.written)
    progress.finish(", ".join(parts) + f"; {n} file{'' if n == 1 else 's'} written,")
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.verbose:
        for name, seconds in result.timings.items():
            print(f"  {name:<24} {seconds * 1000:9.1f} ms", file=sys.stderr)
    if not args.quiet:
        for path in result.written:
            print(path)
    return EXIT_OK


def cmd_nodes(args) -> int:
    from .engine import registry

    classes = [registry.get(op) for op in registry.ops()]
    if args.op:
        classes = [c for c in classes if c.op in args.op]
        missing = set(args.op) - {c.op for c in classes}
        if missing:
            raise ValidationError([_issue("nodes", f"unknown op {m!r}") for m in sorted(missing)])
    if args.json:
        print(json.dumps([c.describe() for c in classes], indent=2, default=repr))
        return EXIT_OK
    for cls in classes:
        d = cls.describe()
        print(f"{d['op']}  [{d['category']}]")
        print(f"    {_summary(d['doc'])}")
        ins = ", ".join(f"{p['name']}:{p['kind']}{'?' if p['optional'] else ''}" for p in d["inputs"])
        outs = ", ".join(f"{p['name']}:{p['kind']}" for p in d["outputs"])
        print(f"    inputs: {ins or '-'}    outputs: {outs or '-'}")
        for p in d["params"]:
            default = "required" if p["required"] else f"default {json.dumps(p.get('default'), default=repr)}"
            choices = f" One of: {', '.join(p['choices'])}." if p.get("choices") else ""
            print(f"    - {p['name']} ({p['type']}, {default}): {_plain(p['doc'])}{choices}")
    return EXIT_OK


def _plain(text: str) -> str:
    """Docstring text for a terminal: reST literals shown bare."""
    return text.replace("``", "")


def _summary(doc: str) -> str:
    """The first sentence of a docstring's first paragraph, on one line."""
    paragraph = " ".join(doc.strip().split("\n\n")[0].split()) if doc else ""
    end = paragraph.find(". ")
    return _plain(paragraph if end < 0 else paragraph[:end + 1])


def _rgb(text: str) -> list:
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected R,G,B (three numbers), got {text!r}")
    return values


def _fit_args(parser):
    parser.add_argument("image", help="image file")
    parser.add_argument("-k", type=int, default=3, help="number of triangles (default 3)")
    parser.add_argument("--colorspace", default="auto", help="colour space of the file (default auto)")
    parser.add_argument("--init", type=_rgb, nargs="+", metavar="R,G,B", help="initial vertices")
    parser.add_argument("--black", type=_rgb, default=[0.0, 0.0, 0.0], metavar="R,G,B")
    parser.add_argument("--white", type=_rgb, default=[1.0, 1.0, 1.0], metavar="R,G,B")
    parser.add_argument("--mask", metavar="MATTE", help="matte file: which pixels count")
    parser.add_argument("--fit-extent", action="store_true", help="also fit radii and heights")
    parser.add_argument("--working-space", default="scene_linear", help="working space")
    parser.add_argument("-o", "--output", default="structure.json", help="structure file to write")


def fit_graph(args):
    """The graph that ``trinodes fit`` renders: read -> fit_structure -> write_structure."""
    import os

    from .engine.graph import Graph

    g = Graph(color={"working_space": args.working_space})
    g.add("src", "read", path=os.path.abspath(args.image), colorspace=args.colorspace)
    fit = {"k": args.k, "black": args.black, "white": args.white, "fit_extent": args.fit_extent}
    if args.init:
        fit["init"] = args.init
    inputs = {"image": "src"}
    if args.mask:
        g.add("matte", "read", path=os.path.abspath(args.mask), colorspace="data")
        inputs["weights"] = "matte"
    g.add("fit", "fit_structure", inputs=inputs, **fit)
    g.add("out", "write_structure", inputs={"structure": "fit"}, path=os.path.abspath(args.output))
    return g


def cmd_fit(args) -> int:
    import numpy as np

    g = fit_graph(args)
    result = g.render(ocio=args.ocio, context_vars=context_vars(args), targets=["fit", "out"])
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    s = result.outputs["fit"]["structure"]
    info = s.meta.get("fit", {})
    share = info.get("share", [float("nan")] * s.k)
    print(f"{args.image}: {s.k} triangles, axis {_fmt(s.black)} -> {_fmt(s.white)}, "
          f"{info.get('iterations', '?')} iterations, "
          f"{'converged' if info.get('converged') else 'not converged'}")
    for i, (vertex, theta) in enumerate(zip(s.vertices, np.degrees(s.angles()))):
        name = s.names[i] if s.names else ""
        print(f"  {i} {name:<9} vertex {_fmt(vertex)}  hue {theta:7.2f} deg  share {share[i]:6.1%}")
    print(f"wrote {result.written[0]}")
    return EXIT_OK


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"


def cmd_demo(args) -> int:
    from .demo import run_demo

    run_demo(args.output, ocio=args.ocio)
    return EXIT_OK


def _import(module: str):
    import importlib

    return importlib.import_module(module)


def _lazy(name):
    """A function of :mod:`trinodes.viz.commands`, imported only when called."""
    def call(*args):
        from .viz import commands

        return getattr(commands, name)(*args)
    return call


#: name -> (help, function adding arguments, function running the command)
COMMANDS = {
    "render": ("render a graph file", lambda p: (_graph_args(p), _render_flags(p)), cmd_render),
    "validate": ("check a graph file without rendering", _graph_args, cmd_validate),
    "nodes": ("list the available nodes", lambda p: (
        p.add_argument("op", nargs="*", help="only these ops"),
        p.add_argument("--json", action="store_true", help="machine-readable output")), cmd_nodes),
    "fit": ("fit a triangular structure to an image and write it", _fit_args, cmd_fit),
    "plot": ("draw an image's colours as a point cloud (PNG)", _lazy("add_plot_args"),
             _lazy("cmd_plot")),
    "compare": ("labelled before/after contact sheet (PNG)", _lazy("add_compare_args"),
                _lazy("cmd_compare")),
    "bake": ("export a section of a graph as a 3-D LUT (.cube, .clf, .spi3d)",
             lambda p: _import("trinodes.bake").add_bake_args(p),
             lambda args: _import("trinodes.bake").cmd_bake(args)),
    "edit": ("edit a graph's triangles in the browser (local editor)",
             lambda p: _import("trinodes.editor.command").add_edit_args(p),
             lambda args: _import("trinodes.editor.command").cmd_edit(args)),
    "demo": ("render the bundled example on the bundled photograph", lambda p: p.add_argument(
        "-o", "--output", default="trinodes-demo", help="output folder (default ./trinodes-demo)"),
        cmd_demo),
}


def _render_flags(parser):
    def positive_int(text: str) -> int:
        if not text.isdigit() or int(text) < 1:
            raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
        return int(text)

    parser.add_argument("--cache", metavar="DIR", help="disk cache folder: re-rendering an "
                        "unchanged graph skips outputs that are still as written")
    parser.add_argument("--quality", default="exact", help="exact (default) or preview, for "
                        "interactive use: chains holding structure nodes baked into a shaper + "
                        "3-D LUT, chains of OCIO transforms fused with OCIO's fast log/pow")
    parser.add_argument("--preview-size", type=int, default=33, metavar="N",
                        help="preview LUT lattice points per axis (default 33)")
    parser.add_argument("--preview-shaper", default="auto", metavar="NAME",
                        help="preview LUT input shaper: auto (default), log, acescct, linear")
    talk = parser.add_mutually_exclusive_group()
    talk.add_argument("--quiet", action="store_true", help="print nothing on success")
    talk.add_argument("--verbose", action="store_true", help="print per-node timings")
    parser.add_argument("--frames", metavar="RANGE", help="render these frames of a sequence "
                        "graph: 1001-1100, 1001-1100x2, 1,5,10-20")
    parser.add_argument("--workers", metavar="N", type=positive_int, help="frames rendered at "
                        "once on this machine (default: one per core)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="render the frames on "
                        "this Dask cluster (default: $TRINODES_SCHEDULER with --frames)")
    parser.add_argument("--skip-bad-frames", action="store_true", help="skip frames that fail "
                        "(missing or unreadable) and list them at the end; exit status 3")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="trinodes", description=__doc__.split("\n")[4])
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (help_text, add_args, _) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_args(p)
        _common(p)
    return parser


def _version() -> str:
    from . import __version__

    return f"trinodes {__version__}"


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
        return 143 if isinstance(exc, _Terminated) else 130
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


if __name__ == "__main__":
    sys.exit(main())
