"""
Thread budget
=============

How many threads trinodes' kernels may use in this process: OCIO processors split their pixels
across a thread pool, and numba kernels use the same number. When several frames render at once,
each worker gets ``cores // workers`` so that the total never exceeds the core count.

Public API: :func:`get_threads`, :func:`set_threads`, :func:`parallel_rows`.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ThreadPoolExecutor

__all__ = ["get_threads", "set_threads", "parallel_rows", "cpu_count"]

_state = {"threads": None, "pool": None, "pool_size": 0}

#: Below this many pixels a split costs more than it saves.
MIN_PIXELS_PER_THREAD = 65536


def cpu_count() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def get_threads() -> int:
    """The thread budget (default: ``$TRINODES_THREADS``, else every core)."""
    if _state["threads"] is None:
        env = os.environ.get("TRINODES_THREADS", "")
        _state["threads"] = max(1, int(env)) if env.isdigit() else cpu_count()
    return _state["threads"]


def set_threads(n: int) -> None:
    """Set the thread budget of this process (OCIO splits and numba kernels).

    Examples
    --------
    >>> set_threads(1); get_threads()
    1
    """
    n = max(1, int(n))
    _state["threads"] = n
    numba = sys.modules.get("numba")  # not imported here: the kernels apply the budget on load
    if numba is not None and hasattr(numba, "set_num_threads"):
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def _pool(n: int) -> ThreadPoolExecutor:
    if _state["pool"] is None or _state["pool_size"] != n:
        if _state["pool"] is not None:
            _state["pool"].shutdown(wait=False)
        _state["pool"] = ThreadPoolExecutor(n, thread_name_prefix="trinodes")
        _state["pool_size"] = n
    return _state["pool"]


def parallel_rows(function, flat, threads: int | None = None) -> None:
    """Call ``function(block)`` on contiguous row blocks of the 2-D array ``flat`` in parallel.

    ``function`` must release the GIL to gain anything (OCIO's ``apply`` does) and must only
    touch its own block.
    """
    n = threads or get_threads()
    n = max(1, min(n, flat.shape[0] // MIN_PIXELS_PER_THREAD))
    if n == 1:
        function(flat)
        return
    bounds = [flat.shape[0] * i // n for i in range(n + 1)]
    blocks = [flat[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=False)]
    list(_pool(n).map(function, blocks))
