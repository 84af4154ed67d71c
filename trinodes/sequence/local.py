"""
Rendering frames on this machine
================================

Frames render in parallel in a pool of worker processes (``concurrent.futures``), by default one
per core. Each worker gets a thread budget of ``cores // workers`` for trinodes' kernels
(:func:`trinodes.threads.set_threads`) and for OpenImageIO's file I/O, so workers x threads never
exceed the core count; more workers than cores are not started. The graph goes to the workers
as its JSON text. With one worker, frames render in this process, one after another.

Workers are started from a fork server that has imported trinodes and nothing else (no thread of
OCIO's or numba's running), so they start quickly and safely; where there is no fork server
(Windows), they are spawned.

The pool is kept for later renders of the same process with the same number of workers (see
:func:`shutdown_workers`). As with every ``multiprocessing`` program, a script that calls
:func:`render_frames` with several workers must guard its entry point with
``if __name__ == "__main__":``.

Public API: :func:`render_frames`, :func:`plan_workers`, :func:`shutdown_workers`.
"""

from __future__ import annotations

import atexit
import time
from concurrent.futures import ProcessPoolExecutor, as_completed, wait
from concurrent.futures.process import BrokenProcessPool

from ..threads import cpu_count, get_threads
from .render import ShotPlan, ShotResult, budget, gather, prepare_shot, render_frame

__all__ = ["render_frames", "plan_workers", "shutdown_workers"]

#: Modules the fork server imports once, so every worker starts with them loaded.
PRELOAD = ["trinodes.sequence.render", "trinodes.nodes"]


def plan_workers(workers: int | None, frames: int, cores: int | None = None) -> tuple:
    """``(workers, kernel threads per worker)`` for ``frames`` frames on ``cores`` cores.

    Examples
    --------
    >>> plan_workers(None, 100, cores=16), plan_workers(3, 100, cores=16)
    ((16, 1), (3, 5))
    >>> plan_workers(None, 2, cores=16)
    (2, 8)
    >>> plan_workers(64, 100, cores=16)
    (16, 1)
    """
    cores = cores or cpu_count()
    n = max(1, min(workers or cores, frames, cores))
    return n, max(1, cores // n)


def _init_worker(threads: int) -> None:
    budget(threads)


def _mp_context():
    import multiprocessing

    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(PRELOAD)
        return context
    return multiprocessing.get_context("spawn")  # pragma: no cover - Windows


_POOL = {"key": None, "pool": None}


def _pool(workers: int, threads: int) -> ProcessPoolExecutor:
    """The worker pool, kept between renders of this process while its size stays the same
    (a worker's first frame loads the compiled kernels; later renders skip that)."""
    if _POOL["key"] != (workers, threads):
        shutdown_workers()
        _POOL["pool"] = ProcessPoolExecutor(workers, mp_context=_mp_context(),
                                            initializer=_init_worker, initargs=(threads,))
        _POOL["key"] = (workers, threads)
    return _POOL["pool"]


def shutdown_workers() -> None:
    """Stop the worker processes kept by :func:`render_frames` (also done at exit)."""
    pool, _POOL["pool"], _POOL["key"] = _POOL["pool"], None, None
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)


atexit.register(shutdown_workers)


def _render_in_pool(plan, shot, workers, threads, skip_bad_frames, progress):
    futures = [_pool(workers, threads).submit(render_frame, job) for job in plan.jobs(threads)]
    try:
        return gather((f.result() for f in as_completed(futures)), shot, skip_bad_frames,
                      progress)
    except BrokenProcessPool:
        shutdown_workers()
        raise
    except BaseException:
        for future in futures:
            future.cancel()
        wait(futures)  # frames already rendering finish before the error is reported
        raise


def render_frames(graph, frames, workers: int | None = None, ocio=None, context_vars=None,
                  skip_bad_frames: bool = False, disk_cache=None, progress=None,
                  options=None) -> ShotResult:
    """Render ``frames`` of ``graph`` on this machine.

    Parameters
    ----------
    graph : Graph
        The shot's graph (frame patterns and ``${frame}`` in its parameters).
    frames : iterable of int
        Frames to render (:func:`~trinodes.frames.parse_frames` reads ``1001-1100``).
    workers : int, optional
        Worker processes (default: one per core, at most one per frame).
    ocio, context_vars
        As for :meth:`Graph.render`; the config is resolved once and every worker loads it.
    skip_bad_frames : bool
        List frames that fail (missing or unreadable plates...) in ``skipped`` and go on,
        instead of failing the render at the first.
    disk_cache : str, optional
        A ``--cache`` folder shared by every frame.
    progress : callable, optional
        ``progress(done, total, label)`` after each frame.
    options : dict, optional
        Further :meth:`Graph.render` options for every frame (``quality``, ``preview_size``,
        ``preview_shaper``).

    Returns
    -------
    ShotResult

    Raises
    ------
    ValidationError
        The graph is invalid at the first frame.
    FrameError
        A frame failed (without ``skip_bad_frames``); the message names the frame.

    Examples
    --------
    >>> import tempfile, os
    >>> from trinodes.engine import Graph
    >>> g = Graph(path=os.path.join(tempfile.mkdtemp(), "shot.json"))
    >>> _ = g.add("src", "pattern", kind="ramp", width=8, height=4)
    >>> _ = g.add("out", "write", inputs={"image": "src"}, path="out.####.exr")
    >>> shot = render_frames(g, [1, 2, 3], workers=1)
    >>> [os.path.basename(p) for p in shot.written], shot.skipped
    (['out.0001.exr', 'out.0002.exr', 'out.0003.exr'], {})
    """
    plan = ShotPlan.make(graph, frames, ocio, context_vars, disk_cache, options)
    workers, threads = plan_workers(workers, len(plan.frames))
    prepared = prepare_shot(plan, skip_bad_frames=skip_bad_frames)
    plan.check_inputs(skip_bad_frames)  # every frame's inputs, before the first frame
    shot = ShotResult(frames=plan.frames, prepared=prepared.written, warnings=prepared.warnings,
                      workers=workers, threads=threads if workers > 1 else get_threads(),
                      prepare_seconds=prepared.seconds, skipped=dict(plan.bad))
    start = time.perf_counter()
    try:
        if workers == 1:
            return gather((render_frame(job) for job in plan.jobs()), shot, skip_bad_frames,
                          progress)
        return _render_in_pool(plan, shot, workers, threads, skip_bad_frames, progress)
    finally:
        shot.seconds = time.perf_counter() - start
