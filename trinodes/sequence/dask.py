"""
Rendering frames on a Dask cluster
==================================

``trinodes render GRAPH --frames 1001-1100 --scheduler tcp://HOST:8786`` (or
``$TRINODES_SCHEDULER``) sends the frames of a render to an existing ``dask.distributed`` cluster
(the optional extra: ``pip install 'trinodes[dask]'``; dask is imported only here, only then).

- The graph travels as its JSON text (a :class:`~trinodes.sequence.render.FrameJob` per frame),
  never as pickled objects, with the OCIO config resolved here to one name (``ocio://...``,
  ``trinodes://...`` or an absolute path) that every worker loads, so every frame is rendered in
  the same colour management. Workers need trinodes installed and the plates and output folders
  at the same paths (a shared file system).
- Each output is written atomically by the worker that made it (temporary file, then rename): a
  worker lost mid-frame leaves no partial file, and the scheduler runs that frame again.
- The pre-pass (track, held structures) runs first as one task, with the whole machine's cores.
- A frame that raises anything but a trinodes error (a lost worker, a bug) is retried
  (``retries``, default 2), then reported like a bad frame.
- Each frame gets a thread budget (kernels and file I/O) of
  ``cores // (threads of all workers on its host)``, as locally: a local render with as many
  workers as the cluster has threads on this machine gives bit-identical files.

Public API: :func:`render_frames_dask`, :func:`connect`, :data:`SCHEDULER_ENV`,
:data:`DEFAULT_RETRIES`, :data:`CONNECT_TIMEOUT`.
"""

from __future__ import annotations

import time
import uuid

from ..errors import TrinodesError
from ..threads import cpu_count
from .render import FrameOutcome, ShotPlan, ShotResult, gather, prepare_shot, render_frame, with_threads

__all__ = ["render_frames_dask", "connect", "SCHEDULER_ENV", "DEFAULT_RETRIES", "CONNECT_TIMEOUT"]

#: Environment variable naming the scheduler when ``--scheduler`` is not given.
SCHEDULER_ENV = "TRINODES_SCHEDULER"

#: Extra tries of a frame that failed for a reason other than its input.
DEFAULT_RETRIES = 2


def _distributed():
    try:
        import distributed
    except ImportError:
        raise TrinodesError("--scheduler: rendering on a cluster needs dask.distributed; install "
                            "it with pip install 'trinodes[dask]'") from None
    return distributed


#: Seconds to wait for the scheduler to answer.
CONNECT_TIMEOUT = 30.0


def connect(scheduler, timeout: float | None = None):
    """``(client, owned)``: a ``distributed.Client`` for an address, or the client given.

    Raises
    ------
    TrinodesError
        dask.distributed is not installed, or no scheduler answers at the address.
    """
    distributed = _distributed()
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    try:
        return distributed.Client(str(scheduler), timeout=timeout or CONNECT_TIMEOUT), True
    except (OSError, TimeoutError) as exc:
        raise TrinodesError(f"--scheduler: no Dask scheduler at {scheduler}: {exc}") from None


def _host_threads(client) -> dict:
    """Threads of all workers on each host, ``{host: nthreads}``."""
    from distributed.comm import get_address_host

    try:
        workers = client.scheduler_info(n_workers=-1)["workers"]  # every worker, not the first few
    except TypeError:  # distributed before 2025: always every worker
        workers = client.scheduler_info()["workers"]
    totals = {}
    for address, info in workers.items():
        host = get_address_host(address)
        totals[host] = totals.get(host, 0) + int(info.get("nthreads", 1))
    return totals


def _frame_task(job, host_threads: dict) -> FrameOutcome:
    """A frame on a worker, with its share of the worker host's cores."""
    from distributed import get_worker
    from distributed.comm import get_address_host


    worker = get_worker()
    nthreads = getattr(getattr(worker, "state", worker), "nthreads", 1)
    sharing = host_threads.get(get_address_host(worker.address), nthreads)
    return render_frame(with_threads(job, max(1, cpu_count() // max(1, sharing))))


def _prepare_task(plan, skip_bad_frames):
    """The pre-pass on a worker; a trinodes error comes back as its text (not as a pickle)."""
    try:
        return prepare_shot(plan, cpu_count(), skip_bad_frames)
    except TrinodesError as exc:
        return str(exc)


def _outcome(future, frame: int, retries: int) -> FrameOutcome:
    if future.status == "finished":
        return future.result()
    exc = future.exception()
    return FrameOutcome(frame, error=f"failed after {retries + 1} tries: "
                                     f"{type(exc).__name__}: {exc}".splitlines()[0])


def _outcomes(distributed, futures: dict, retries: int):
    for future in distributed.as_completed(list(futures)):
        yield _outcome(future, futures[future], retries)


def render_frames_dask(graph, frames, scheduler, ocio=None, context_vars=None,
                       skip_bad_frames: bool = False, disk_cache=None, progress=None,
                       retries: int = DEFAULT_RETRIES, options=None) -> ShotResult:
    """Render ``frames`` of ``graph`` on a Dask cluster.

    Parameters
    ----------
    graph : Graph
        The shot's graph.
    frames : iterable of int
        Frames to render.
    scheduler : str or distributed.Client
        The scheduler's address (``tcp://HOST:8786``), or a connected client.
    ocio, context_vars, skip_bad_frames, disk_cache, progress, options
        As for :func:`~trinodes.sequence.local.render_frames`.
    retries : int
        Extra tries of a frame whose task failed other than by a trinodes error.

    Returns
    -------
    ShotResult
        ``workers`` is the number of worker threads of the cluster.

    Examples
    --------
    >>> from distributed import Client, LocalCluster                      # doctest: +SKIP
    >>> client = Client(LocalCluster(n_workers=2, threads_per_worker=1))   # doctest: +SKIP
    >>> shot = render_frames_dask(graph, range(1001, 1009), client)       # doctest: +SKIP
    >>> shot.rendered[:2], shot.skipped                                    # doctest: +SKIP
    ([1001, 1002], {})
    """
    distributed = _distributed()
    plan = ShotPlan.make(graph, frames, ocio, context_vars, disk_cache, options)
    client, owned = connect(scheduler)
    token = uuid.uuid4().hex[:8]
    futures = {}
    try:
        host_threads = _host_threads(client)
        prepared = client.submit(_prepare_task, plan, skip_bad_frames, pure=False,
                                 key=f"trinodes-prepare-{token}", retries=retries).result()
        if isinstance(prepared, str):
            raise TrinodesError(prepared)
        plan.check_inputs(skip_bad_frames)  # every frame's inputs, before the first frame
        shot = ShotResult(frames=plan.frames, prepared=prepared.written,
                          warnings=prepared.warnings, workers=sum(host_threads.values()),
                          prepare_seconds=prepared.seconds, skipped=dict(plan.bad))
        start = time.perf_counter()
        futures = {client.submit(_frame_task, job, host_threads, pure=False, retries=retries,
                                 key=f"trinodes-{token}-{job.frame}"): job.frame
                   for job in plan.jobs()}
        try:
            return gather(_outcomes(distributed, futures, retries), shot, skip_bad_frames,
                          progress)
        finally:
            shot.seconds = time.perf_counter() - start
    finally:
        for future in futures:
            future.cancel()
        if owned:
            client.close()
