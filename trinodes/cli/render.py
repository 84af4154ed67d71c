"""
``trinodes render``
===================

``trinodes render GRAPH`` renders a graph file; with ``--frames RANGE`` it renders those frames
of a sequence graph locally on ``--workers N`` processes (default one per core), or on the Dask
cluster of ``--scheduler`` (default ``$TRINODES_SCHEDULER``). Without ``--skip-bad-frames`` the
first bad frame fails the render (exit status 2, the frame named); with it, bad frames are listed
at the end and the exit status is :data:`EXIT_SKIPPED_FRAMES` (3).

Public API: :func:`add_render_args`, :func:`cmd_render`, :func:`render_shot`,
:func:`quality_options`, :func:`report`, :data:`EXIT_SKIPPED_FRAMES`.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..bake import MAX_SIZE
from ..color.provenance import describe_color
from ..engine import registry
from ..engine.fuse import QUALITIES
from ..engine.preview import SHAPERS
from ..engine.validate import color_context_for
from ..errors import Issue, ValidationError
from ..frames import parse_frames
from ..progress import Progress
from ..sequence.dask import SCHEDULER_ENV, render_frames_dask
from ..sequence.local import render_frames
from ..sequence.render import skipped_summary
from .options import EXIT_OK, EXIT_SKIPPED_FRAMES, add_graph_args, context_vars, load_graph

__all__ = ["add_render_args", "cmd_render", "render_shot", "quality_options", "report",
           "EXIT_SKIPPED_FRAMES"]

def _whole_number(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return int(text)


def add_render_args(parser):
    """Arguments of ``trinodes render`` (the common flags are added by the command line)."""
    add_graph_args(parser)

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
    talk.add_argument("--verbose", action="store_true", help="print per-node timings and the "
                      "OCIO config and context used")
    parser.add_argument("--frames", metavar="RANGE", help="render these frames of a sequence "
                        "graph: 1001-1100, 1001-1100x2, 1,5,10-20")
    parser.add_argument("--workers", metavar="N", type=_whole_number, help="frames rendered at "
                        "once on this machine (default: one per core)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="render the frames on "
                        "this Dask cluster (default: $TRINODES_SCHEDULER with --frames)")
    parser.add_argument("--skip-bad-frames", action="store_true", help="skip frames that fail "
                        "(missing or unreadable) and list them at the end; exit status 3")


def _check_renders_something(graph) -> None:
    classes = [registry.get(nd.op) for nd in graph.nodes.values()]
    if None in classes:
        return                                   # an unknown op: validation names it
    if not any(cls.sink for cls in classes):
        sinks = ", ".join(op for op in registry.ops() if registry.get(op).sink)
        raise ValidationError([Issue("/nodes", f"nothing to render: no node writes a file "
                                                f"(add one of: {sinks})")], graph.path)


def cmd_render(args) -> int:
    graph = load_graph(args)
    _check_renders_something(graph)
    if args.frames is not None or args.scheduler or args.workers or args.skip_bad_frames:
        return render_shot(args, graph, context_vars(args))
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
        _print_color(graph, args)
        for name, seconds in result.timings.items():
            print(f"  {name:<24} {seconds * 1000:9.1f} ms", file=sys.stderr)
    if not args.quiet:
        for path in result.written:
            print(path)
    return EXIT_OK


def _scheduler(args):
    if args.scheduler and args.workers:
        raise ValidationError([Issue("--workers", "a cluster render uses the cluster's workers: "
                                     "give --workers or --scheduler, not both")])
    if args.workers:
        return None  # an explicit local render, whatever $TRINODES_SCHEDULER says
    return args.scheduler or os.environ.get(SCHEDULER_ENV) or None


def _print_color(graph, args) -> None:
    """The config and context a render used (``render --verbose``)."""
    color = describe_color(color_context_for(graph, ocio=args.ocio,
                                             context_vars=context_vars(args)))
    context = ", ".join(f"{k}={v}" for k, v in color["context"].items()) or "none"
    print(f"  config {color['config']} ({color['name']}, cache id {color['cache_id']}), "
          f"working space {color['working_space']}, context: {context}", file=sys.stderr)


def quality_options(args) -> dict:
    """The ``Graph.render`` options of ``--quality``, ``--preview-size`` and ``--preview-shaper``.

    Raises
    ------
    ValidationError
        An unknown quality or shaper, or a lattice size outside 2 .. 129; the issue names the flag.
    """
    issues = QUALITIES.issues(args.quality, "--quality")
    if not 2 <= args.preview_size <= MAX_SIZE:
        issues.append(Issue("--preview-size", f"expected 2 .. {MAX_SIZE} lattice points, "
                                              f"got {args.preview_size}"))
    issues += SHAPERS.issues(args.preview_shaper, "--preview-shaper")
    if args.quality == "exact":
        for flag, value, default in (("--preview-size", args.preview_size, 33),
                                     ("--preview-shaper", args.preview_shaper, "auto")):
            if value != default:
                issues.append(Issue(flag, "applies to --quality preview only"))
    if issues:
        raise ValidationError(issues)
    if args.quality == "exact":
        return {}
    return {"quality": args.quality, "preview_size": args.preview_size,
            "preview_shaper": args.preview_shaper}


def render_shot(args, graph, context_vars: dict) -> int:
    """Run ``trinodes render`` with ``--frames``; returns the exit status.

    ``args`` has the render flags (``frames``, ``workers``, ``scheduler``, ``skip_bad_frames``,
    ``cache``, ``quiet``, ``verbose``, ``ocio``).
    """
    if args.frames is None:
        raise ValidationError([Issue("--frames", "--workers, --scheduler and --skip-bad-frames "
                                     "render the frames of a sequence: give --frames")])
    frames = parse_frames(args.frames, "--frames")
    scheduler = _scheduler(args)
    progress = Progress(quiet=args.quiet)
    options = dict(ocio=args.ocio, context_vars=context_vars, disk_cache=args.cache,
                   skip_bad_frames=args.skip_bad_frames, progress=progress,
                   options=quality_options(args))
    if scheduler:
        shot = render_frames_dask(graph, frames, scheduler, **options)
    else:
        shot = render_frames(graph, frames, workers=args.workers, **options)
    report(shot, progress, quiet=args.quiet, verbose=args.verbose,
           where=scheduler or f"{shot.workers} worker{'s' if shot.workers != 1 else ''}")
    return EXIT_SKIPPED_FRAMES if shot.skipped else 0


def _files(n: int) -> str:
    return f"{n} file{'' if n == 1 else 's'}"


def report(shot, progress, quiet=False, verbose=False, where="", stream=None) -> None:
    """Print a shot render's summary, warnings, timings, skipped frames and files written."""
    err = stream or sys.stderr
    cached = shot.nodes - shot.evaluated
    skipped = f", {len(shot.skipped)} skipped" if shot.skipped else ""
    progress.finish(f"{len(shot.rendered)} of {len(shot.frames)} frames{skipped} on {where} "
                    f"({shot.fps:.2f} frames/s; {shot.evaluated} nodes, {cached} from cache); "
                    f"{_files(len(shot.written) + len(shot.prepared))} written,")
    for warning in shot.warnings:
        print(f"warning: {warning}", file=err)
    if verbose:
        print(f"  {'pre-pass':<24} {shot.prepare_seconds * 1000:9.1f} ms", file=err)
        for frame, seconds in sorted(shot.timings.items()):
            print(f"  frame {frame:<18} {seconds * 1000:9.1f} ms", file=err)
        for name, seconds in shot.node_timings.items():
            print(f"  {name:<24} {seconds * 1000:9.1f} ms (all frames)", file=err)
    for frame, message in shot.skipped.items():
        print(f"trinodes: skipped frame {frame}: {message}", file=err)
    if shot.skipped:
        print(f"trinodes: {skipped_summary(shot)}", file=err)
    if not quiet:
        for path in shot.prepared + shot.written:
            print(path)
