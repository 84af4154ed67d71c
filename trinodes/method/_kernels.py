"""
Kernel plumbing of the method modules (not public API)
======================================================

What the numba kernels of :mod:`trinodes.method` share: the JIT options, float32 constants,
branch-free fast trigonometry, the array helpers that hand pixels to kernels, and one block
driver, :func:`block_kernel`, that runs a per-block function over an image in parallel.

Names: :func:`as_pixels`, :func:`frame_consts`, :func:`const_tuple`, :func:`n_chunks`,
:func:`block_kernel`, :func:`frame_coords`, :func:`fast_atan2`, :func:`fast_sincos`, ``JIT``, ``JIT_EXACT``,
``BLOCK``, ``CHUNK``,
``F32``, ``F0``, ``F1``, ``TWO_PI``.

Kernels are compiled when first called (``cache=True``: once per machine); while numba compiles,
:func:`trinodes.progress.compiling_notice` says so once on stderr. numba itself (about a second of
start-up, much of it numba loading its CPU target and ``scipy.linalg``) is imported only when a
kernel first runs: the method modules decorate with this module's :func:`njit` and loop with its
:data:`prange`, which stand in for numba's until then (see :class:`LazyKernel`).
"""

from __future__ import annotations

import inspect
import math
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from trinodes.progress import compiling_notice
from trinodes.threads import cpu_count, get_threads

__all__ = ["njit", "prange", "LazyKernel", "load_numba_kernels", "warm_up", "num_threads", "as_pixels",
           "frame_consts", "const_tuple", "n_chunks", "block_kernel", "fast_atan2", "fast_sincos",
           "frame_coords", "point_coords", "JIT", "JIT_EXACT", "BLOCK", "CHUNK", "F32", "F0", "F1", "TWO_PI"]

TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------------------------
# numba, loaded when a kernel first runs
# --------------------------------------------------------------------------------------------

def _prange(*args):
    """numba's ``prange`` in a kernel; ``range`` when called from Python (the kernels' globals
    name numba's own once numba is loaded)."""
    return range(*args)


prange = _prange


_LAZY: list = []          # every LazyKernel made before numba was loaded, in order
_LOCK = threading.RLock()
_NUMBA = None             # the numba module once loaded
_THREAD = threading.local()   # .ready: numba loaded and its thread count set, in this thread


class LazyKernel:
    """A numba kernel whose dispatcher is made, with numba imported, when a kernel first runs.

    numba resolves a kernel's callees and ``prange`` from the kernel's globals when it compiles,
    so loading numba makes every pending kernel's dispatcher at once and puts the dispatchers (and
    numba's ``prange``) in place of the stand-ins in those globals, before anything compiles.
    Attributes other than ``py_func`` are the dispatcher's.
    """

    def __init__(self, py_func, options: dict):
        self.py_func = py_func
        self.options = options
        self.dispatcher = None
        self.__doc__ = py_func.__doc__
        self.__name__ = py_func.__name__
        self.__module__ = py_func.__module__

    def __call__(self, *args, **kwargs):
        if self.dispatcher is None or not getattr(_THREAD, "ready", False):
            _enter_thread()
        return self.dispatcher(*args, **kwargs)

    def __getattr__(self, name):
        if name == "dispatcher":
            raise AttributeError(name)
        return getattr(self.dispatcher or load_numba_kernels()[self], name)


class _CompileNotice:
    """Tells the user (once) that kernels are being compiled, the first time one is."""

    def on_start(self, ev):
        compiling_notice()

    def on_end(self, ev):
        pass


def load_numba_kernels() -> dict:
    """Import numba and make the dispatcher of every pending kernel; ``{LazyKernel: dispatcher}``."""
    global _NUMBA
    with _LOCK:
        if _NUMBA is None:
            numba = _import_numba()
            from numba.core import event

            listener = type("CompileListener", (_CompileNotice, event.Listener), {})()
            event.register("numba:compile", listener)
            made = {lazy: numba.njit(**lazy.options)(lazy.py_func) for lazy in _LAZY}
            stand_in = _prange   # a global of this module's too, replaced below
            namespaces = {id(lazy.py_func.__globals__): lazy.py_func.__globals__ for lazy in _LAZY}
            for ns in namespaces.values():
                for name, value in list(ns.items()):
                    if isinstance(value, LazyKernel):
                        ns[name] = made[value]
                    elif value is stand_in:
                        ns[name] = numba.prange
            # published only now: a thread that finds a dispatcher set skips the lock, and every
            # callee in the globals must be a dispatcher by then
            for lazy, dispatcher in made.items():
                lazy.dispatcher = dispatcher
            _NUMBA = numba
        return {lazy: lazy.dispatcher for lazy in _LAZY}


def _enter_thread() -> None:
    """Load numba if need be and set its thread count from the budget in the calling thread
    (numba's ``set_num_threads`` holds for the thread that calls it only)."""
    load_numba_kernels()
    _NUMBA.set_num_threads(min(get_threads(), _NUMBA.config.NUMBA_NUM_THREADS))
    _THREAD.ready = True


# Idle OpenMP threads sleep instead of spinning: on a machine shared with other jobs a spinning
# pool makes every small parallel kernel wait for a descheduled thread (the fit of a 451x300
# photo took 0.6 s instead of 0.05 s under a load of 6). Set here, on the importing thread: numba
# may be imported by the warm-up thread while another thread reads the environment.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
# numba's thread count is per thread, and a thread that never sets it (one calling a kernel that
# numba loaded in another thread) uses the pool's size: a budget below the core count
# ($TRINODES_THREADS) is made the pool's size, unless the user set NUMBA_NUM_THREADS
if "numba" not in sys.modules and get_threads() < cpu_count():
    os.environ.setdefault("NUMBA_NUM_THREADS", str(get_threads()))


def _import_numba():
    import numba  # start-up heavy (about a second): only once a kernel runs, or warm_up

    return numba


def warm_up(*modules) -> None:
    """Do what the first kernel calls of a process wait for, ahead of them: import numba, load
    its CPU target (numba's typing and lowering registries, which import ``scipy.linalg``) and
    start its thread pool (about 0.7 s of one core on a 2-core machine); then load from numba's
    cache what it holds of the kernels of the method ``modules`` (some 30 ms a kernel).

    Meant for a background thread started as soon as a render is known to run kernels, so that it
    overlaps the reading of the image (OpenImageIO decodes without the GIL). What is not in the
    cache is compiled by the first call, as without a warm-up.

    Examples
    --------
    >>> import sys
    >>> from trinodes.method import gamut
    >>> warm_up(gamut); "numba" in sys.modules
    True
    """
    _import_numba()
    # numba's internals, imported here only: numba itself loads lazily (see _import_numba)
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target
    from numba.np.ufunc.parallel import _launch_threads

    # the contexts first: making one takes the compiler lock inside the property's own lock (in
    # that order, as a dispatcher made meanwhile in another thread does)
    typing, target = cpu_target.typing_context, cpu_target.target_context
    with global_compiler_lock:           # a kernel compiling meanwhile waits, as for another
        typing.refresh()
        target.refresh()
    _launch_threads()                    # the threading layer (the fit's prange kernels)
    if not modules:
        return
    load_numba_kernels()
    from numba.core.dispatcher import Dispatcher  # numba's internals, as above

    for module in modules:
        for value in list(vars(module).values()):
            # what Python calls: kernels and block drivers (a cached driver holds its block); a
            # module imported once numba was loaded holds numba's dispatchers, not LazyKernels
            kernel = value.driver if isinstance(value, BlockKernel) else value
            kernel = kernel.dispatcher if isinstance(kernel, LazyKernel) else kernel
            if isinstance(kernel, Dispatcher) and kernel.py_func.__module__ in (
                    module.__name__, __name__):
                _load_cached(kernel)


def _load_cached(dispatcher) -> None:
    """Load every compilation of ``dispatcher`` that numba's cache index lists for this code and
    this machine (numba's internals: the index is the cache's own)."""
    cache = getattr(dispatcher, "_cache", None)
    index = getattr(getattr(cache, "_cache_file", None), "_load_index", None)
    if index is None:
        return
    codegen = dispatcher.targetctx.codegen()
    for key in index():
        sig = key[0]
        if cache._index_key(sig, codegen) == key:
            dispatcher.compile(sig)


def njit(fn=None, **options):
    """numba's ``njit`` (same options), made when a kernel first runs; numba's own once loaded."""
    def wrap(py_func):
        with _LOCK:
            if _NUMBA is not None:
                # a stand-in made just before numba loaded (in another thread) and bound to its
                # name only after the load replaced the others: numba must see the dispatcher
                ns = py_func.__globals__
                for name, value in list(ns.items()):
                    if isinstance(value, LazyKernel) and value.dispatcher is not None:
                        ns[name] = value.dispatcher
                return _NUMBA.njit(**options)(py_func)
            lazy = LazyKernel(py_func, options)
            _LAZY.append(lazy)
            return lazy
    return wrap if fn is None else wrap(fn)


def num_threads() -> int:
    """numba's thread count in this thread (loads numba; the budget's, unless changed since)."""
    if not getattr(_THREAD, "ready", False):
        _enter_thread()
    return _NUMBA.get_num_threads()


# --------------------------------------------------------------------------------------------
# Array plumbing
# --------------------------------------------------------------------------------------------

def as_pixels(rgb) -> tuple[np.ndarray, tuple]:
    """Return ``(px, shape)``: a C-contiguous, writeable float32 ``(N, 3)`` view or copy of ``rgb``.

    ``rgb`` is never written to (kernels only read ``px``). A copy is made when needed: other
    dtypes, non-contiguous layouts, and read-only arrays (so that every kernel has a single
    compiled specialisation).

    Examples
    --------
    >>> px, shape = as_pixels(np.zeros((2, 4, 3)))
    >>> px.shape, px.dtype, shape
    ((8, 3), dtype('float32'), (2, 4, 3))
    """
    arr = np.asarray(rgb)
    if arr.ndim < 1 or arr.shape[-1] != 3:
        raise ValueError(f"expected an array of shape (..., 3), got {arr.shape}")
    shape = arr.shape
    px = np.ascontiguousarray(arr.reshape(-1, 3), dtype=np.float32)
    if not px.flags.writeable:
        px = px.copy()
    return px, shape


def frame_consts(frame) -> np.ndarray:
    """Flat float64 array ``[b, u, v, a]`` (12 numbers) of a frame, for the kernels."""
    return np.concatenate([frame.black, frame.u, frame.v, frame.a]).astype(np.float64)


def const_tuple(a) -> tuple:
    """A constant array as a tuple of Python floats (how the kernels take their constants)."""
    return tuple(float(x) for x in np.asarray(a, dtype=np.float64).reshape(-1))


# --------------------------------------------------------------------------------------------
# Fast branch-free float32 math
# --------------------------------------------------------------------------------------------
# The kernels compute in float32 (float32 SIMD has twice the lanes of float64): inputs and outputs
# are float32 anyway, and the error budget against the float64 references is 1e-5.

F32 = np.float32
F0, F1, _FHALF, _F4, _FQUARTER = F32(0.0), F32(1.0), F32(0.5), F32(4.0), F32(0.25)
_TINY = F32(1e-30)

# atan(t) = t * P(t^2) on [0, 1]; least squares on Chebyshev nodes, float32 error 1e-7.
_AT = tuple(F32(c) for c in (
    0.9999998807907104, -0.33332526683807373, 0.19984927773475647, -0.14155039191246033,
    0.10478239506483078, -0.07195606827735901, 0.039357755333185196, -0.014159038662910461,
    0.002399645047262311))
# Cephes sinf / cosf on [-pi/4, pi/4].
_S1, _S2, _S3 = F32(-1.6666654611e-1), F32(8.3321608736e-3), F32(-1.9515295891e-4)
_C1, _C2, _C3 = F32(4.166664568298827e-2), F32(-1.388731625493765e-3), F32(2.443315711809948e-5)
# pi/2 in three parts (Cody-Waite), 2/pi, pi/2, pi.
_DP1, _DP2, _DP3 = F32(1.5703125), F32(4.837512969970703125e-4), F32(7.54978995489188216e-8)
_TWO_OVER_PI, _HALF_PI, _PI = F32(2.0 / math.pi), F32(0.5 * math.pi), F32(math.pi)
_ROUND = F32(12582912.0)  # 1.5 * 2**23: (x + _ROUND) - _ROUND rounds a float32 to an integer

#: Kernel options: FMA contraction only (no fast-math: NaN and signed zeros keep their meaning),
#: IEEE division (no ZeroDivisionError checks), compiled once per machine (on-disk cache).
JIT = dict(cache=True, fastmath={"contract"}, error_model="numpy")
#: Options of the float64 kernels whose sums must round as written (no FMA contraction; IEEE
#: division too).
JIT_EXACT = dict(cache=True, fastmath=False, error_model="numpy")


@njit(inline="always", **JIT)
def frame_coords(c0, c1, c2, fs):
    """float32 coordinates ``(x, y, h)`` of a colour along ``u, v, a`` of the frame constants
    ``fs`` (see :func:`frame_consts`), and ``c - b``."""
    dx = c0 - F32(fs[0])
    dy = c1 - F32(fs[1])
    dz = c2 - F32(fs[2])
    return (dx * F32(fs[3]) + dy * F32(fs[4]) + dz * F32(fs[5]),
            dx * F32(fs[6]) + dy * F32(fs[7]) + dz * F32(fs[8]),
            dx * F32(fs[9]) + dy * F32(fs[10]) + dz * F32(fs[11]), dx, dy, dz)


@njit(inline="always", **JIT_EXACT)
def point_coords(px, n, fp):
    """float64 coordinates ``(x, y, h)`` of point ``n`` of ``px`` along ``u, v, a`` of the flat
    float64 frame ``fp`` (black, u, v, a, ...): the exact kernels' (fit, distances) frame."""
    dx = float(px[n, 0]) - fp[0]
    dy = float(px[n, 1]) - fp[1]
    dz = float(px[n, 2]) - fp[2]
    return (dx * fp[3] + dy * fp[4] + dz * fp[5], dx * fp[6] + dy * fp[7] + dz * fp[8],
            dx * fp[9] + dy * fp[10] + dz * fp[11])


@njit(inline="always", **JIT)
def fast_atan2(y, x):
    """float32 ``atan2(y, x)`` in ``[-pi, pi]``; branch-free (SIMD-friendly), error about 2e-7."""
    ax = abs(x)
    ay = abs(y)
    mn = min(ax, ay)
    t = mn / max(max(ax, ay), _TINY)
    s = t * t
    s2 = s * s
    s4 = s2 * s2
    f0 = (_AT[0] + _AT[1] * s) + (_AT[2] + _AT[3] * s) * s2       # Estrin's scheme
    f1 = (_AT[4] + _AT[5] * s) + (_AT[6] + _AT[7] * s) * s2
    ang = t * ((f0 + f1 * s4) + _AT[8] * (s4 * s4))
    ang = _HALF_PI - ang if ay > ax else ang
    ang = _PI - ang if x < F0 else ang
    return -ang if y < F0 else ang


@njit(inline="always", **JIT)
def fast_sincos(x):
    """float32 ``(sin x, cos x)`` for ``|x|`` below about 1e3; branch-free, error about 1e-7."""
    n = (x * _TWO_OVER_PI + _ROUND) - _ROUND
    z = ((x - n * _DP1) - n * _DP2) - n * _DP3
    q = n - _F4 * ((n * _FQUARTER + _ROUND) - _ROUND)
    q = q + _F4 if q < F0 else q                     # quadrant in {0, 1, 2, 3}
    zz = z * z
    s = z + z * zz * (_S1 + zz * (_S2 + zz * _S3))
    c = F1 - _FHALF * zz + zz * zz * (_C1 + zz * (_C2 + zz * _C3))
    odd = (q == F1) | (q == F32(3.0))
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if q >= F32(2.0) else sn
    cs = -cs if (q == F1) | (q == F32(2.0)) else cs
    return sn, cs


# --------------------------------------------------------------------------------------------
# The block driver
# --------------------------------------------------------------------------------------------

#: Pixels per inner (SIMD) block and blocks per parallel chunk of the kernels.
BLOCK = 512
CHUNK = 32


def n_chunks(n_pixels: int) -> tuple[int, int]:
    """``(number of blocks, number of chunks)`` for ``n_pixels``."""
    nb = (n_pixels + BLOCK - 1) // BLOCK
    return nb, (nb + CHUNK - 1) // CHUNK


# The driver is generated per block function, with that function's arguments spelled out (a
# driver handed the block function as an argument would not be cached). The text depends only on
# the block function's name and arity, so numba's on-disk cache (keyed on the code and on this
# file) serves it from the second process on. It is serial and releases the GIL: the blocks are
# split between threads in Python (:meth:`BlockKernel.__call__`). A ``parallel=True`` driver
# (numba's parfors) ran no faster and took 2-4 s more to compile, per kernel, on the first run.
_DRIVER = '''
def {name}(px, out, {args}, out_width, n_scratch):
    n_px = px.shape[0] // 3
    scratch = np.empty(n_scratch, dtype=SCRATCH)
    for lo in range(0, n_px, BLOCK):
        hi = min(n_px, lo + BLOCK)
        block(px[3 * lo:3 * hi], out[out_width * lo:out_width * hi], scratch, {args})
'''

#: Below this many pixels a kernel runs on one thread (a split costs more than it saves).
MIN_PIXELS_PER_THREAD = CHUNK * BLOCK

_POOL: list = []          # [ThreadPoolExecutor, its size], made when a kernel first splits


def _kernel_pool(n: int):
    """The kernels' thread pool, ``n`` threads (remade when the budget changes)."""
    with _LOCK:
        if not _POOL or _POOL[1] != n:
            if _POOL:
                _POOL[0].shutdown(wait=False)
            _POOL[:] = [ThreadPoolExecutor(n, thread_name_prefix="trinodes-kernel"), n]
        return _POOL[0]


class BlockKernel:
    """A per-block function run over every block of an image, runs of blocks on each thread."""

    def __init__(self, block, out_width: int, scratch: int, scratch_dtype):
        py = block.py_func
        n_args = len(inspect.signature(py).parameters) - 3
        name = f"_blocks_{py.__module__.rsplit('.', 1)[-1]}_{py.__name__.lstrip('_')}"
        namespace = {"np": np, "BLOCK": BLOCK, "block": block, "SCRATCH": scratch_dtype}
        args = ", ".join(f"arg{i}" for i in range(n_args))   # no clash with the driver's names
        exec(compile(_DRIVER.format(name=name, args=args), __file__, "exec"), namespace)
        fn = namespace[name]
        fn.__module__ = __name__
        self.driver = njit(nogil=True, **JIT)(fn)   # compiled on first call
        self.out_width, self.scratch = out_width, scratch

    def __call__(self, px, out, *args):
        """Run over ``px`` (flat float32, 3 numbers a pixel) into ``out`` (flat, ``out_width``
        numbers a pixel); ``args`` follow the block function's own ``(px, out, scratch)``."""
        n_px = px.shape[0] // 3
        threads = min(get_threads(), n_px // MIN_PIXELS_PER_THREAD)
        if threads <= 1:
            if n_px:
                self.driver(px, out, *args, self.out_width, self.scratch)
            return
        w = self.out_width
        # whole blocks per thread, so that the blocks are those of a one-thread run
        bounds = [min(n_px, -(-n_px * i // threads // BLOCK) * BLOCK) for i in range(threads)]
        bounds.append(n_px)
        futures = [_kernel_pool(threads).submit(self.driver, px[3 * lo:3 * hi],
                                                out[w * lo:w * hi], *args, w, self.scratch)
                   for lo, hi in zip(bounds[:-1], bounds[1:], strict=True) if hi > lo]
        for future in futures:
            future.result()


def block_kernel(out_width: int = 3, scratch: int = 0, scratch_dtype=np.float32):
    """Decorator: a block function ``block(px, out, scratch, *args)`` becomes a whole-image kernel.

    ``block`` (a numba function) gets one block of at most :data:`BLOCK` pixels (``px`` flat,
    three numbers a pixel; ``out`` the block's slice of the output, ``out_width`` numbers a
    pixel) and ``scratch``, an array of ``scratch`` numbers (``scratch_dtype``) owned by its
    thread. The
    result is called as ``kernel(px, out, *args)``.

    Examples
    --------
    >>> @block_kernel(out_width=1)
    ... @njit
    ... def _sums(px, out, scratch, scale):
    ...     for n in range(px.shape[0] // 3):
    ...         out[n] = scale * (px[3 * n] + px[3 * n + 1] + px[3 * n + 2])
    >>> px, out = np.ones(3000, np.float32), np.zeros(1000, np.float32)
    >>> _sums(px, out, F32(2.0)); float(out.min()), float(out.max())
    (6.0, 6.0)
    """
    def wrap(block):
        return BlockKernel(block, out_width, scratch, scratch_dtype)
    return wrap
