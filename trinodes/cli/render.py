"""
``trinodes render``
===================

``trinodes render GRAPH`` renders a graph file; with ``--frames RANGE`` it renders those frames
of a sequence graph locally on ``--workers N`` processes (default one per core), or on the Dask
cluster of ``--scheduler`` (default ``$TRINODES_SCHEDULER``). Without ``--skip-bad-frames`` the
first bad frame fails the render (exit status 2, the frame named); with it, bad frames are listed
at the end and the exit status is :data:`EXIT_SKIPPED_FRAMES` (3).

``--dry-run`` validates and plans (each frame, with ``--frames``), checks the input files' headers
and lists the files a render would write, reading no pixel and writing nothing. ``--json`` prints
one JSON object on stdout, the render's summary (:func:`render_summary`: outputs, frames,
timings, warnings, exit status, graph and colour set-up), and nothing else there. What else is
printed follows ``--log-level`` (:func:`~.options.add_log_args`).

Public API: :func:`add_render_args`, :func:`cmd_render`, :func:`render_shot`,
:func:`quality_options`, :func:`report`, :func:`planned_outputs`, :func:`render_summary`,
:data:`SUMMARY_VERSION`, :data:`EXIT_SKIPPED_FRAMES`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from .. import __version__
from ..bake import MAX_SIZE
from ..color.provenance import describe_color
from ..engine import registry
from ..engine.fuse import QUALITIES
from ..engine.params import FilePath
from ..engine.plan import Plan
from ..engine.preview import SHAPERS
from ..errors import Issue, ValidationError
from ..frames import frame_path, parse_frames
from ..sequence.dask import SCHEDULER_ENV, render_frames_dask
from ..sequence.local import render_frames
from ..sequence.render import ShotPlan, skipped_summary
from ..sequence.substitute import frame_graph
from .options import (EXIT_OK, EXIT_SKIPPED_FRAMES, add_graph_args, colour_setup, command_log,
                      context_vars, load_graph)

__all__ = ["add_render_args", "cmd_render", "render_shot", "quality_options", "report",
           "planned_outputs", "render_summary", "SUMMARY_VERSION", "EXIT_SKIPPED_FRAMES"]

#: Version of the ``--json`` summary's layout (its ``trinodes_render`` field).
SUMMARY_VERSION = 1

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
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout "
                        "(outputs, frames, timings, warnings, exit status) and nothing else there")
    parser.add_argument("--dry-run", action="store_true", help="validate, plan and list the "
                        "files that would be written, reading no pixel and writing nothing")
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
    log = command_log(args)
    if args.dry_run:
        return _dry_run_frame(args, graph, log)
    color = None
    if args.json or log.enabled("debug"):
        color = graph.check(ocio=args.ocio, context_vars=context_vars(args))
        log.debug(colour_setup(color))
    progress = log.progress()
    result = graph.render(ocio=args.ocio, context_vars=context_vars(args), progress=progress,
                          disk_cache=args.cache, check_files=True, **options)
    parts = [f"{len(result.evaluated)} nodes"]
    for label, names in (("from cache", result.from_cache), ("fused", result.fused),
                         ("baked into a preview LUT", result.baked),
                         ("streamed", result.streamed), ("outputs up to date", result.up_to_date)):
        if names:
            parts.append(f"{len(names)} {label}")
    progress.finish(", ".join(parts) + f"; {_files(len(result.written))} written,")
    for warning in result.warnings:
        log.warning(warning)
    for name, seconds in result.timings.items():
        log.debug(f"  {name:<24} {seconds * 1000:9.1f} ms")
    if args.json:
        _print_json(render_summary(args, color, result.written, warnings=result.warnings,
                                   timings={"seconds": time.perf_counter() - progress.start,
                                            "nodes": dict(result.timings)},
                                   up_to_date=len(result.up_to_date)))
    else:
        for path in result.written:
            log.output(path)
    return EXIT_OK


def planned_outputs(plan) -> list:
    """The files the sinks of ``plan`` would write (their output paths resolved against the graph
    folder, frame patterns expanded at the plan's frame), in render order; nothing is read.

    Examples
    --------
    >>> from trinodes.engine.graph import Graph
    >>> g = Graph(path="/shots/sh010/comp.json")
    >>> _ = g.add("src", "pattern", width=4, height=2)
    >>> _ = g.add("out", "write", inputs={"image": "src"}, path="out/sh010.####.exr")
    >>> planned_outputs(Plan(g, g.check(), frame=1001))
    ['/shots/sh010/out/sh010.1001.exr']
    """
    paths = []
    for name in plan.order():
        run = plan.run(name)
        if not run.cls.sink:
            continue
        for param in run.cls.all_params():
            value = run.params[param.name]
            if isinstance(param, FilePath) and param.output and isinstance(value, str) and value:
                paths.append(frame_path(run.ctx.path(value), plan.frame))
    return paths


def _dry_run_frame(args, graph, log) -> int:
    """``render --dry-run`` of one frame: validation, the plan and its input files' headers."""
    start = time.perf_counter()
    color = graph.check(ocio=args.ocio, context_vars=context_vars(args))
    log.debug(colour_setup(color))
    plan = Plan(graph, color)
    issues = plan.file_issues()
    if issues:
        raise ValidationError(issues, graph.path)
    outputs = planned_outputs(plan)
    log.info(f"dry run: {len(plan.order())} nodes planned; {_files(len(outputs))} would be "
             f"written")
    if args.json:
        _print_json(render_summary(args, color, outputs, dry_run=True,
                                   timings={"seconds": time.perf_counter() - start, "nodes": {}}))
    else:
        for path in outputs:
            log.output(path)
    return EXIT_OK


def render_summary(args, color, outputs, frames=None, warnings=(), timings=None, up_to_date=0,
                   dry_run=False, exit_status=EXIT_OK) -> dict:
    """The ``render --json`` summary: what a render farm's submitter reads back.

    ``outputs``: the files written (or, ``dry_run``, that would be); ``frames``: ``None`` for a
    single-frame render, else ``{"requested", "rendered", "skipped": {frame: reason}}`` (and, in a
    dry run, ``"planned": {frame: [paths]}``); ``timings``: ``{"seconds", "nodes": {node:
    seconds}}`` (and for frames ``"prepare"``, ``"frames": {frame: seconds}``; a shot's node
    timings are summed over its frames); ``up_to_date``: outputs skipped as still current
    (``--cache``). ``color`` is the render's :class:`~trinodes.color.config.ColorContext`.
    """
    described = describe_color(color)
    return {
        "trinodes_render": SUMMARY_VERSION,
        "trinodes_version": __version__,
        "graph": os.path.abspath(args.graph),
        "overrides": list(getattr(args, "set", None) or []),
        "config": described["config"],
        "config_name": described["name"],
        "working_space": described["working_space"],
        "context": described["context"],
        "quality": args.quality,
        "cache": os.path.abspath(args.cache) if args.cache else None,
        "dry_run": bool(dry_run),
        "frames": frames,
        "outputs": list(outputs),
        "up_to_date": int(up_to_date),
        "timings": _rounded(timings or {}),
        "warnings": list(warnings),
        "exit_status": int(exit_status),
        "error": None,
    }


def _rounded(value):
    """Seconds to the microsecond, in nested dicts."""
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    return round(value, 6) if isinstance(value, float) else value


def _print_json(summary: dict) -> None:
    sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    sys.stdout.flush()


def _scheduler(args):
    if args.scheduler and args.workers:
        raise ValidationError([Issue("--workers", "a cluster render uses the cluster's workers: "
                                     "give --workers or --scheduler, not both")])
    if args.workers:
        return None  # an explicit local render, whatever $TRINODES_SCHEDULER says
    return args.scheduler or os.environ.get(SCHEDULER_ENV) or None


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
    ``cache``, ``log_level``, ``json``, ``dry_run``, ``ocio``).
    """
    if args.frames is None:
        raise ValidationError([Issue("--frames", "--workers, --scheduler and --skip-bad-frames "
                                     "render the frames of a sequence: give --frames")])
    frames = parse_frames(args.frames, "--frames")
    scheduler = _scheduler(args)
    log = command_log(args)
    render_options = quality_options(args)
    if getattr(args, "dry_run", False):
        return _dry_run_shot(args, graph, frames, context_vars, render_options, log)
    color = None
    if getattr(args, "json", False) or log.enabled("debug"):
        color = frame_graph(graph, min(frames)).check(ocio=args.ocio, context_vars=context_vars)
        log.debug(colour_setup(color))
    progress = log.progress()
    options = dict(ocio=args.ocio, context_vars=context_vars, disk_cache=args.cache,
                   skip_bad_frames=args.skip_bad_frames, progress=progress,
                   options=render_options)
    if scheduler:
        shot = render_frames_dask(graph, frames, scheduler, **options)
    else:
        shot = render_frames(graph, frames, workers=args.workers, **options)
    report(shot, progress, log, paths=not getattr(args, "json", False),
           where=scheduler or f"{shot.workers} worker{'s' if shot.workers != 1 else ''}")
    code = EXIT_SKIPPED_FRAMES if shot.skipped else EXIT_OK
    if getattr(args, "json", False):
        frames_done = {"requested": list(shot.frames), "rendered": list(shot.rendered),
                       "skipped": {str(f): m for f, m in shot.skipped.items()}}
        timings = {"seconds": time.perf_counter() - progress.start,
                   "prepare": shot.prepare_seconds,
                   "frames": {str(f): s for f, s in sorted(shot.timings.items())},
                   "nodes": dict(shot.node_timings)}
        _print_json(render_summary(args, color, shot.prepared + shot.written, frames_done,
                                   shot.warnings, timings, shot.up_to_date, exit_status=code))
    return code


def _dry_run_shot(args, graph, frames, context_vars, options, log) -> int:
    """``render --frames --dry-run``: the shot planned, every frame's inputs checked, and the
    files of each frame listed."""
    start = time.perf_counter()
    plan = ShotPlan.make(graph, frames, args.ocio, context_vars, None, options)
    plan.check_inputs(args.skip_bad_frames)
    color = frame_graph(graph, plan.frames[0]).check(ocio=plan.ocio, context_vars=context_vars)
    log.debug(colour_setup(color))
    bad = dict(plan.bad)
    planned = {f: planned_outputs(Plan(frame_graph(graph, f), color, frame=f))
               for f in plan.frames if f not in bad}
    outputs = [path for paths in planned.values() for path in paths]
    skipped = f", {len(bad)} skipped" if bad else ""
    log.info(f"dry run: {len(planned)} of {len(plan.frames)} frames planned{skipped}; "
             f"{_files(len(outputs))} would be written")
    for frame, message in bad.items():  # the frames' errors: at every level
        print(f"trinodes: skipped frame {frame}: {message}", file=log.stream)
    code = EXIT_SKIPPED_FRAMES if bad else EXIT_OK
    if args.json:
        frames_done = {"requested": list(plan.frames), "rendered": [],
                       "skipped": {str(f): m for f, m in bad.items()},
                       "planned": {str(f): paths for f, paths in planned.items()}}
        _print_json(render_summary(args, color, outputs, frames_done, dry_run=True,
                                   timings={"seconds": time.perf_counter() - start, "nodes": {}},
                                   exit_status=code))
    else:
        for frame, paths in planned.items():
            for path in paths:
                log.output(f"{frame} {path}")
    return code


def _files(n: int) -> str:
    return f"{n} file{'' if n == 1 else 's'}"


def report(shot, progress, log=None, where="", paths=True) -> None:
    """Print a shot render's summary, warnings, timings (``debug``), skipped frames (at every
    level) and files written (``paths``) through ``log`` (a :class:`~trinodes.progress.Log`,
    default ``info``)."""
    log = log or command_log(None)
    cached = shot.nodes - shot.evaluated
    skipped = f", {len(shot.skipped)} skipped" if shot.skipped else ""
    progress.finish(f"{len(shot.rendered)} of {len(shot.frames)} frames{skipped} on {where} "
                    f"({shot.fps:.2f} frames/s; {shot.evaluated} nodes, {cached} from cache); "
                    f"{_files(len(shot.written) + len(shot.prepared))} written,")
    for warning in shot.warnings:
        log.warning(warning)
    log.debug(f"  {'pre-pass':<24} {shot.prepare_seconds * 1000:9.1f} ms")
    for frame, seconds in sorted(shot.timings.items()):
        log.debug(f"  frame {frame:<18} {seconds * 1000:9.1f} ms")
    for name, seconds in shot.node_timings.items():
        log.debug(f"  {name:<24} {seconds * 1000:9.1f} ms (all frames)")
    for frame, message in shot.skipped.items():  # the frames' errors: at every level
        print(f"trinodes: skipped frame {frame}: {message}", file=log.stream)
    if shot.skipped:
        print(f"trinodes: {skipped_summary(shot)}", file=log.stream)
    if paths:
        for path in shot.prepared + shot.written:
            log.output(path)
