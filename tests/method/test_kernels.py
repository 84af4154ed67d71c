"""The kernels' block driver: blocks split between threads give the one-thread result bit for
bit, whatever the split; numba's thread count follows the budget in every calling thread."""

import threading

import numpy as np
import pytest

from trinodes.method import _kernels
from trinodes.method._kernels import BLOCK, MIN_PIXELS_PER_THREAD, block_kernel, njit
from trinodes.threads import get_threads, set_threads


@block_kernel(out_width=2)
@njit
def _block_sums(px, out, scratch, scale):
    # (block-relative work: a wrong split would give other blocks, other sums)
    total = 0.0
    for n in range(px.shape[0] // 3):
        total += px[3 * n]
        out[2 * n] = scale * (px[3 * n] + px[3 * n + 1] + px[3 * n + 2])
        out[2 * n + 1] = total


@pytest.mark.parametrize("n_px", [1, BLOCK + 7, 3 * MIN_PIXELS_PER_THREAD + 3 * BLOCK + 5])
def test_threads_split_whole_blocks(n_px):
    px = np.random.default_rng(n_px).random(3 * n_px, dtype=np.float32)
    budget = get_threads()
    results = []
    try:
        for threads in (1, 2, 3):
            set_threads(threads)
            out = np.full(2 * n_px, np.nan, np.float32)
            _block_sums(px, out, np.float32(2.0))
            results.append(out)
    finally:
        set_threads(budget)
    assert not np.isnan(results[0]).any()
    for out in results[1:]:
        assert np.array_equal(out, results[0])


def test_numba_thread_count_is_set_in_each_calling_thread():
    px = np.ones(3 * BLOCK, np.float32)
    out = np.zeros(2 * BLOCK, np.float32)
    _block_sums(px, out, np.float32(1.0))        # numba loaded in this thread
    seen = []

    def other():
        seen.append(_kernels.num_threads())         # before any kernel call in this thread
        _block_sums(px, out, np.float32(1.0))
        seen.append(_kernels._NUMBA.get_num_threads())

    budget = get_threads()
    try:
        set_threads(1)
        thread = threading.Thread(target=other)
        thread.start()
        thread.join()
    finally:
        set_threads(budget)
    assert seen == [1, 1]


_WARM_PROBE = """
import sys
from trinodes.method import _kernels
if sys.argv[1] == "numba first":     # the module then holds numba's dispatchers
    _kernels.load_numba_kernels()
from trinodes.method import gamut
_kernels.warm_up(gamut)
driver = gamut._preserve_kernel.driver
driver = driver.dispatcher if isinstance(driver, _kernels.LazyKernel) else driver
print(len(driver.overloads))
"""


@pytest.mark.parametrize("order", ["module first", "numba first"])
def test_warm_up_loads_a_modules_cached_kernels_before_any_call(order):
    import subprocess
    import sys

    from trinodes.method.gamut import gamut_reproject

    gamut_reproject(np.full((1, 1, 3), 2.0, np.float32))     # compiled, in numba's cache
    out = subprocess.run([sys.executable, "-c", _WARM_PROBE, order], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "1"


def test_a_budget_below_the_cores_holds_in_a_thread_that_never_set_it():
    import os
    import subprocess
    import sys

    code = ("import threading\n"
            "from trinodes.method import _kernels, distance\n"
            "t = threading.Thread(target=_kernels.warm_up, args=(distance,)); t.start(); t.join()\n"
            "import numba\n"
            "print(numba.get_num_threads())\n")
    env = dict(os.environ, TRINODES_THREADS="1")
    env.pop("NUMBA_NUM_THREADS", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout
    assert out.split() == ["1"]
