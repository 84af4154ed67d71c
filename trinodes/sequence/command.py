"""
``trinodes render GRAPH --frames ...``
======================================

The command line of a shot render: ``--frames RANGE`` renders those frames locally on
``--workers N`` processes (default one per core), or on the Dask cluster of ``--scheduler``
(default ``$TRINODES_SCHEDULER``). Without ``--skip-bad-frames`` the first bad frame fails the
render (exit status 2, the frame named); with it, bad frames are listed at the end and the exit
status is :data:`EXIT_SKIPPED_FRAMES` (3).

Public API: :func:`render_shot`, :func:`quality_options`, :func:`report`,
:data:`EXIT_SKIPPED_FRAMES`.
"""

from __future__ import annotations

import os
import sys

from ..errors import Issue, ValidationError
from .patterns import parse_frames
from .render import skipped_summary

__all__ = ["render_shot", "quality_options", "report", "EXIT_SKIPPED_FRAMES"]

#: Exit status of a render that skipped at least one frame.
EXIT_SKIPPED_FRAMES = 3


def _scheduler(args):
    if args.scheduler and args.workers:
        raise ValidationError([Issue("--workers", "a cluster render uses the cluster's workers: "
                                     "give --workers or --scheduler, not both")])
    if args.workers:
        return None  # an explicit local render, whatever $TRINODES_SCHEDULER says
    from .dask import SCHEDULER_ENV

    return args.scheduler or os.environ.get(SCHEDULER_ENV) or None


def quality_options(args) -> dict:
    """The ``Graph.render`` options of ``--quality``, ``--preview-size`` and ``--preview-shaper``.

    Raises
    ------
    ValidationError
        An unknown quality or shaper, or a lattice size outside 2 .. 129; the issue names the flag.
    """
    from ..bake import MAX_SIZE
    from ..engine.fuse import QUALITIES
    from ..engine.preview import SHAPERS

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
    from ..progress import Progress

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
        from .dask import render_frames_dask

        shot = render_frames_dask(graph, frames, scheduler, **options)
    else:
        from .local import render_frames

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
