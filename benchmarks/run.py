"""
trinodes speed and scale benchmark
==================================

Runs every target of the "Speed and scale" issue side by side in one process, on one machine, and
prints for each the measured time, the reference it is measured against, the ratio, the limit and
PASS/FAIL; then the ``preview`` accuracy table and the ``trinodes bake`` round trip through
``oiiotool --ociofiletransform``.

Usage::

    .venv/bin/python benchmarks/run.py [--repeat 5] [--skip-scale] [--skip-accuracy]
                                       [--only 1,2,3] [--json results.json]

Timings are the best (minimum) of ``--repeat`` runs after a warm-up (numba kernels compiled and
cached, processors built); every ratio is taken between timings of the same run. Frames are test
photographs (sRGB-decoded to linear, tiled), float32 RGB in memory.

Targets (reference R: PyOpenColorIO's CPU processor applying one 33^3 tetrahedral Lut3DTransform
in place to the UHD frame on one thread, ``apply(PackedImageDesc(frame, 3840, 2160, 3))``):

1. recolor (k=3, one vertex moved) -> structural_filter(0.5) -> gamut_reproject, exact: <= 4.0 R.
   Measured twice: the method kernels called directly, and a graph render (engine overhead).
2. the same graph at ``quality="preview"`` (bake included): <= 0.7 R.
3. colorspace -> exposure -> cdl -> saturation fused, both cores: <= 0.35 x the four OCIO
   processors applied one after another on one thread.
4. fit_structure (k=3, auto init, binned) on 6000x4000: <= 1.0 s, vertex hues within 0.5 deg of
   the unbinned (every-pixel) fit.
5. ``trinodes render`` of an 8192^2 half EXR through point operators and structure nodes (fit,
   edit, recolor, filter, gamut, exposure): peak RSS of the process <= 0.6 x the frame's float32
   RGB size (768 MiB).
6. linear cost: targets 1 and 4 at 1, 4 and 16 Mpx; per-Mpx cost at 16 Mpx <= 1.25 x at 1 Mpx.
7. fit_structure (k=3, auto init, binned) on noisy content (smooth sinusoidal colour fields times
   ``1 + 0.05 N(0, 1)`` per channel, clipped to [0, 1]; three seeds and fields): <= 0.5 s at
   6000x4000, <= 0.15 s at 3840x2160, vertex hues within 0.05 deg of the every-pixel fit (4K).
8. first run: ``trinodes demo`` with an empty numba cache, end to end in a fresh process: <= 30 s
   (the same demo with the cache warm is printed beside it).
9. every process start: a fresh process that imports the method modules and fits a 451x300
   crop of the demo photograph (warm cache), beyond the bare
   ``import numpy, PyOpenColorIO, OpenImageIO``; and no ``scipy.signal`` imported by it.
10. ``trinodes render`` of a 451x300 PNG (fit k=5, edit, recolor, gamut, write PNG) in a fresh
    process, warm cache: <= 1.5 s wall, of which <= 0.3 s before the first pixel is read beyond
    the bare ``import numpy, PyOpenColorIO, OpenImageIO``.
11. the 4K half EXR chain (read, fit k=3, recolor, structural_filter 0.5, gamut_reproject, write
    half): peak RSS <= 3 float32 UHD frames above the same graph on a 64x64 image.
12. that chain end to end (fit included, fresh process) <= 1.3 x ``oiiotool`` applying one 33^3
    ``.cube`` to the same file (``--ociofiletransform``, ``-d half``), alternating.
13. fit_illuminants (two lights estimated) on a 1 Mpx scene of spheres under two lights
    (1224x816, ``tests/lights_scenes.py``): <= 1.0 s; ``fit_structure`` (k=6) on the same frame,
    timed in the same rounds, printed beside it as its reference (``benchmarks/fit_lights.py``
    has the details: lights given, balance, relight, accuracy).

Rows 8, 10 and 12 run trinodes in child processes as installed: with Python's bytecode cache
(:func:`installed_env`; row 10 also prints its start without it, as a development shell with
``PYTHONDONTWRITEBYTECODE`` has it).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
from frames import PHOTO, ROOT, UHD, photo_linear, reference_lut, reference_lut_transform, tiled  # noqa: E402

PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")
FRAMES = {}  # key -> frame, for the bench_frame node

__all__ = ["main"]


# -- frames and timing -----------------------------------------------------------------------------

def best_of(fn, repeat) -> float:
    """Minimum wall time of ``repeat`` calls of ``fn``."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def race(candidates: dict, rounds: int) -> dict:
    """Minimum wall time of each callable over ``rounds`` rounds, each round calling every one
    once (interleaved, so that a noisy moment does not fall on one candidate only)."""
    for fn in candidates.values():
        fn()                                                  # warm-up
    best = {name: np.inf for name in candidates}
    for _ in range(rounds):
        for name, fn in candidates.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def with_threads(n, fn):
    """``fn`` run with a thread budget of ``n``."""
    from trinodes.threads import set_threads

    def run():
        set_threads(n)
        return fn()
    return run


def reference_fn(frame):
    """The reference apply, in place on a private copy of ``frame``, one thread."""
    _, apply = reference_lut()
    buf = frame.copy()
    return lambda: apply(buf)


# -- graphs ----------------------------------------------------------------------------------------

def register_frame_node():
    from trinodes.color.image import Image
    from trinodes.engine import Node, Output, String, register, registry

    if "bench_frame" in registry.ops():
        return

    @register
    class BenchFrame(Node):
        """A frame held in memory by the benchmark (no copy)."""

        op = "bench_frame"
        outputs = (Output("image"),)
        params = (String("key", ""),)

        def compute(self, inputs, p, ctx):
            return {"image": Image(FRAMES[p.key], ctx.color.working_space)}


def move_one_vertex(source):
    """The edit of the benchmarks: the vertex with the widest hue gap after it turns into that
    gap by 0.4 of it, at most 30 deg (one vertex moved, no fold)."""
    from trinodes.method.edit import edit_structure

    angles = np.degrees(source.angles())
    order = np.argsort(angles)
    gaps = (np.roll(angles[order], -1) - angles[order]) % 360.0
    i = int(order[np.argmax(gaps)])
    turn = float(min(30.0, 0.4 * gaps.max()))
    return edit_structure(source, [{"triangle": i, "rotate_deg": turn}])


def structures(frame, folder):
    """Fit k=3 to ``frame``, move one vertex; save both; returns them and their paths."""
    from trinodes.method.fit import fit_structure

    source = fit_structure(frame, k=3, working_space="ACEScg")
    target = move_one_vertex(source)
    paths = os.path.join(folder, "source.json"), os.path.join(folder, "target.json")
    source.save(paths[0])
    target.save(paths[1])
    return source, target, paths


def method_graph(key, paths):
    """bench frame -> recolor -> structural_filter(0.5) -> gamut_reproject, structures from files."""
    from trinodes.engine.graph import Graph

    g = Graph()
    g.add("src", "bench_frame", key=key)
    g.add("s", "read_structure", path=paths[0])
    g.add("t", "read_structure", path=paths[1])
    g.add("rec", "recolor", inputs={"image": "src", "source": "s", "target": "t"})
    g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "t"}, factor=0.5)
    g.add("gam", "gamut_reproject", inputs={"image": "filt"})
    return g


def render_once(graph, target, bake=False, **options):
    """Render ``target`` with a fresh cache (every node computes; with ``bake``, a preview bakes
    again too); returns its image."""
    from trinodes.engine.cache import MemoryCache
    from trinodes.engine.execute import Executor
    from trinodes.engine.fuse import clear_bakes

    if bake:
        clear_bakes()
    color = graph.check()
    return Executor(graph, color, cache=MemoryCache(), **options).run([target]) \
        .outputs[target]["image"]


def kernel_chain(frame, source, target):
    from trinodes.method.filter import structural_filter
    from trinodes.method.gamut import gamut_reproject
    from trinodes.method.recolor import recolor

    out = structural_filter(recolor(frame, source, target), target, 0.5)
    return gamut_reproject(out, target.black, target.white)


# -- targets ---------------------------------------------------------------------------------------

#: Targets retired by the speed issue of round 3 (their floors on this machine are printed beside
#: them): their rows still print, with their old limit, but count as information.
RETIRED = {2, 3}


def row(target, what, measured, reference, ref_name, limit, unit="s", note=""):
    ratio = measured / reference if reference else measured
    return {"target": target, "what": what, "measured": measured, "reference": reference,
            "reference_name": ref_name, "ratio": ratio, "limit": limit,
            "passed": bool(ratio <= limit), "unit": unit, "note": note,
            "retired": target in RETIRED and bool(np.isfinite(limit))}


def target_1_2(ctx):
    frame = FRAMES["uhd"]
    source, target, paths = ctx.structures
    g = method_graph("uhd", paths)
    n = ctx.threads
    times = race({
        "reference": reference_fn(frame),
        "kernels": with_threads(n, lambda: kernel_chain(frame, source, target)),
        "engine": with_threads(n, lambda: render_once(g, "gam")),
        "preview": with_threads(n, lambda: render_once(g, "gam", quality="preview", bake=True)),
        "preview_baked": with_threads(n, lambda: render_once(g, "gam", quality="preview")),
        "apply": with_threads(n, _preview_apply_fn(g, frame)),
        "apply_linear": with_threads(n, _preview_apply_fn(g, frame, "linear")),
        "lut_only": with_threads(n, _lut_only_fn(frame)),
        "lut_matrix": with_threads(n, _lut_only_fn(frame, behind="matrix")),
        "lut_log": with_threads(n, _lut_only_fn(frame, behind="log")),
    }, ctx.repeat)
    ref = ctx.reference = times["reference"]
    name = "OCIO Lut3D 33^3 tetrahedral, 1 thread"
    return [row(1, "exact chain, method kernels", times["kernels"], ref, name, 4.0),
            row(1, "exact chain, graph render", times["engine"], ref, name, 4.0),
            row(2, "preview chain, graph render (bake included)", times["preview"], ref, name,
                0.7),
            row(2, "preview chain, graph render, look already baked", times["preview_baked"],
                ref, name, 0.7, note="a new frame through the same look: the bake is reused"),
            row(2, "preview chain, baked processor apply only", times["apply"], ref, name, 0.7,
                note="log shaper (scene-linear HDR input, the default)"),
            row(2, "preview apply only, linear shaper", times["apply_linear"], ref, name, 0.7,
                note="no shaper: display-referred input in [0, 1]"),
            row(2, f"floor: the reference LUT alone, {n} threads (info)", times["lut_only"], ref,
                name, np.inf, note="no shaper at all"),
            row(2, f"floor: the LUT behind a MatrixTransform, {n} threads (info)",
                times["lut_matrix"], ref, name, np.inf, note="the cheapest OCIO op as a shaper"),
            row(2, f"floor: the LUT behind the log shaper, {n} threads (info)",
                times["lut_log"], ref, name, np.inf, note="LogCameraTransform, fast log")]


def _lut_only_fn(frame, behind=None):
    """The reference Lut3D, alone or behind one shaper op (``matrix``: a scale, ``log``: the
    preview's log shaper), applied by the engine's processor path across the threads."""
    import PyOpenColorIO as ocio

    from trinodes.engine.fuse import apply_processor
    from trinodes.engine.preview import SHAPERS, preview_processor

    first = {None: [], "matrix": [ocio.MatrixTransform.Scale([1.01, 1.0, 0.99, 1.0])],
             "log": [SHAPERS["log"].transform()]}[behind]
    proc = preview_processor(ocio.GroupTransform(first + [reference_lut_transform()]))
    out = np.empty_like(frame)
    return lambda: apply_processor(proc, frame, out=out)


def _preview_apply_fn(g, frame, shaper="auto"):
    """The engine's apply of the baked chain to the frame (bake done once, beforehand)."""
    from trinodes.color.image import Image
    from trinodes.engine.execute import Executor
    from trinodes.engine.fuse import fused_apply

    ex = Executor(g, g.check(), quality="preview", preview_shaper=shaper)
    ex.values = ex.run(["s", "t"]).outputs
    image = Image(frame, "ACEScg")
    return lambda: fused_apply(ex, ["rec", "filt", "gam"], image)


def ocio_chain_graph(key):
    from trinodes.engine.graph import Graph

    g = Graph()
    g.add("src", "bench_frame", key=key)
    g.add("cct", "colorspace", inputs={"image": "src"}, to="ACEScct")
    g.add("ev", "exposure", inputs={"image": "cct"}, stops=0.5)
    g.add("grade", "cdl", inputs={"image": "ev"}, slope=[1.1, 1.0, 0.9],
          offset=[0.01, 0.0, -0.01], power=[1.0, 1.05, 1.1])
    g.add("sat", "saturation", inputs={"image": "grade"}, saturation=1.2)
    return g


def target_3(ctx):
    import PyOpenColorIO as ocio

    from trinodes.color.image import Image
    from trinodes.engine.execute import Executor

    frame = FRAMES["uhd"]
    g = ocio_chain_graph("uhd")
    ex = Executor(g, g.check())
    ex.run(["sat"])
    transforms = []
    space = "ACEScg"
    for name in ("cct", "ev", "grade", "sat"):
        run = ex.plan.run(name)
        node, p, c = run.node, run.params, run.ctx
        stub = {"image": Image(np.zeros((1, 1, 3), np.float32), space)}
        transforms.append(node.transform(stub, p, c))
        space = node.output_space(p, c, node.input_space(p, c, space))
    processors = [ex.color.transform_processor(t) for t in transforms]
    fast = [ex.color.transform_processor(t, ocio.OPTIMIZATION_DEFAULT) for t in transforms]
    buf = frame.copy()

    def one_by_one(procs):
        def run():
            for proc in procs:
                proc.apply(ocio.PackedImageDesc(buf, buf.shape[1], buf.shape[0], 3))
        return run

    times = race({"sequential": with_threads(1, one_by_one(processors)),
                  "sequential_fast": with_threads(1, one_by_one(fast)),
                  "fused": with_threads(ctx.threads, lambda: render_once(g, "sat")),
                  "fused_1": with_threads(1, lambda: render_once(g, "sat")),
                  "preview": with_threads(ctx.threads,
                                          lambda: render_once(g, "sat", quality="preview")),
                  "unfused": with_threads(1, lambda: render_once(g, "sat", fuse=False))},
                 ctx.repeat)
    sequential, seq_fast = times["sequential"], times["sequential_fast"]
    name = "4 OCIO processors one after another, 1 thread, in place"
    fast_name = name + ", OCIO default optimisation (fast log/pow)"
    return [row(3, f"fused processor, graph render, {ctx.threads} threads", times["fused"],
                sequential, name, 0.35, note="exact log2 and pow: the same math on both sides"),
            row(3, "floor: fused processor, graph render, 1 thread (info)", times["fused_1"],
                sequential, name, np.inf, note="fusing saves 3 of 4 passes; the exact log2 "
                "(ACEScct) and pow (CDL) are most of the time"),
            row(3, f"preview quality: fused, fast log/pow, {ctx.threads} threads", times["preview"],
                sequential, name, 0.35, note="not like for like: approximate log/pow, "
                "relative error <= 1e-4"),
            row(3, "like for like, fast math both sides (info)", times["preview"], seq_fast,
                fast_name, np.inf),
            row(3, "unfused graph render, 1 thread (info)", times["unfused"], sequential, name,
                np.inf, note="engine node by node")]


def target_4(ctx):
    from trinodes.method.fit import fit_structure
    from trinodes.threads import set_threads

    set_threads(ctx.threads)
    frame = tiled(ctx.photo, 6000, 4000)
    fit_structure(frame[:64], k=3)
    timing = best_of(lambda: fit_structure(frame, k=3), ctx.repeat)
    binned = fit_structure(frame, k=3)
    t0 = time.perf_counter()
    exact = fit_structure(frame, k=3, binned=False)
    every = time.perf_counter() - t0
    err = np.abs((np.degrees(binned.angles() - exact.angles()) + 180.0) % 360.0 - 180.0).max()
    rows = [row(4, "fit_structure 6000x4000, binned", timing, 1.0, "1.0 s budget", 1.0,
                note=f"unbinned fit {every:.1f} s"),
            row(4, "binned vs every-pixel fit, vertex hue", float(err), 1.0, "0.5 deg", 0.5,
                unit="deg")]
    rows[1]["ratio"] = float(err)
    rows[1]["passed"] = bool(err <= 0.5)
    return rows


def target_6(ctx):
    from trinodes.method.fit import fit_structure
    from trinodes.threads import set_threads

    set_threads(ctx.threads)
    source, target, _ = ctx.structures
    sizes = {1: (1000, 1000), 4: (2000, 2000), 16: (4000, 4000)}
    frames = {mpx: tiled(ctx.photo, w, h) for mpx, (w, h) in sizes.items()}
    candidates = {}
    for mpx, frame in frames.items():
        candidates[("chain", mpx)] = lambda f=frame: kernel_chain(f, source, target)
        candidates[("fit", mpx)] = lambda f=frame: fit_structure(f, k=3)
    times = race(candidates, ctx.repeat)
    chain = {m: times[("chain", m)] for m in sizes}
    fit = {m: times[("fit", m)] for m in sizes}
    ctx.scaling = {"chain": chain, "fit": fit}
    rows = []
    for label, times in (("target 1 chain", chain), ("target 4 fit", fit)):
        per = {m: times[m] / m for m in times}
        pts = ", ".join(f"{m} Mpx {times[m]:.3f} s" for m in times)
        rows.append(row(6, f"{label}: per-Mpx cost 16 vs 1 Mpx", per[16], per[1],
                        "per-Mpx cost at 1 Mpx", 1.25, note=pts))
    return rows


def target_5(ctx):
    if ctx.skip_scale:
        return []
    folder, size = ctx.folder, ctx.scale_size
    render_cli(folder, ctx, 256, "warm")     # compiles or loads every kernel into numba's cache
    peak, wall = render_cli(folder, ctx, size, "scale")
    frame_bytes = size * size * 3 * 4
    mib = 1024 * 1024
    return [row(5, f"trinodes render {size}^2 half EXR, peak RSS", peak / mib,
                frame_bytes / mib, f"float32 RGB frame ({frame_bytes / mib:.0f} MiB)", 0.6,
                unit="MiB", note=f"render {wall:.1f} s wall")]


def render_cli(folder, ctx, size, name):
    """``trinodes render`` of the scale graph on a ``size``^2 half EXR in a child process:
    returns its peak RSS (bytes) and wall time."""
    path = os.path.join(folder, f"{name}.exr")
    write_half_exr(path, ctx.photo, size)
    gpath = os.path.join(folder, f"{name}.json")
    scale_graph(path, os.path.join(folder, f"{name}-out.exr")).save(gpath)
    cmd = [sys.executable, "-m", "trinodes.cli", "render", gpath, "--quiet"]
    env = dict(os.environ, TRINODES_THREADS=str(ctx.threads))
    t0 = time.perf_counter()
    # a fresh, small process starts the render: a child forked from this (large) benchmark
    # process would count this process's pages in its peak RSS
    proc = subprocess.run([sys.executable, "-c", _PEAK_RSS, *cmd], env=env, cwd=ROOT,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"trinodes render failed:\n{proc.stderr}")
    return int(proc.stdout.split()[-1]) * 1024, wall        # Linux: ru_maxrss in KiB


#: Run argv[1:], print its peak RSS (KiB) from RUSAGE_CHILDREN; exit with its status.
_PEAK_RSS = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)")


def write_half_exr(path, photo, size, rows=512, height=None):
    """A ``size x size`` (or ``size x height``) half EXR of the tiled photograph, written in
    strips (little memory)."""
    import OpenImageIO as oiio

    height = height or size
    out = oiio.ImageOutput.create(path)
    spec = oiio.ImageSpec(size, height, 3, oiio.HALF)
    spec.attribute("compression", "zip")
    spec.attribute("oiio:ColorSpace", "ACEScg")
    if not out.open(path, spec):
        raise SystemExit(oiio.geterror())
    band = tiled(photo, size, min(rows, height))
    for y in range(0, height, rows):
        n = min(rows, height - y)
        out.write_scanlines(y, y + n, 0, band[:n].astype(np.float16))
    out.close()


def scale_graph(src, dst):
    from trinodes.engine.graph import Graph

    g = Graph(color={"working_space": "ACEScg"})
    g.add("plate", "read", path=src, colorspace="ACEScg")
    g.add("fit", "fit_structure", inputs={"image": "plate"}, k=3)
    g.add("edit", "edit_structure", inputs={"structure": "fit"},   # vertices sorted by hue:
          edits=[{"triangle": 0, "rotate_deg": -15}])             # turning 0 down folds none
    g.add("ev", "exposure", inputs={"image": "plate"}, stops=0.25)
    g.add("rec", "recolor", inputs={"image": "ev", "source": "fit", "target": "edit"})
    g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "edit"}, factor=0.5)
    g.add("gam", "gamut_reproject", inputs={"image": "filt"})
    g.add("sat", "saturation", inputs={"image": "gam"}, saturation=1.1)
    g.add("out", "write", inputs={"image": "sat"}, path=dst, bit_depth="half")
    return g


def _hue_error(a, b):
    return float(np.abs((np.degrees(a.angles() - b.angles()) + 180.0) % 360.0 - 180.0).max())


def tests_on_path() -> None:
    """Make the synthetic scenes that live with the tests importable (for the targets using them)."""
    folder = os.path.join(ROOT, "tests")
    if folder not in sys.path:
        sys.path.insert(0, folder)


def target_7(ctx):
    tests_on_path()
    from synthetic import noisy_frame

    from trinodes.method.fit import fit_structure
    from trinodes.threads import set_threads

    set_threads(ctx.threads)
    rows, seeds = [], (1, 2, 3)
    fit_structure(noisy_frame(64, 64, 0), k=3)
    for (w, h), budget in (((6000, 4000), 0.5), (UHD, 0.15)):
        times = []
        for seed in seeds:
            frame = noisy_frame(w, h, seed)
            times.append(best_of(lambda f=frame: fit_structure(f, k=3), ctx.repeat))
        rows.append(row(7, f"noisy fit_structure {w}x{h}, worst of 3 seeds", max(times), budget,
                        f"{budget} s budget", 1.0,
                        note="seeds " + ", ".join(f"{t:.3f} s" for t in times)))
    errs = []
    for seed in seeds:
        frame = noisy_frame(*UHD, seed)
        errs.append(_hue_error(fit_structure(frame, k=3),
                               fit_structure(frame, k=3, binned=False)))
    err = row(7, "noisy 4K: binned vs every-pixel fit, vertex hue", max(errs), 0.05, "0.05 deg",
              0.05, unit="deg", note="seeds " + ", ".join(f"{e:.4f}" for e in errs))
    err["ratio"], err["passed"] = max(errs), bool(max(errs) <= 0.05)
    return rows + [err]


def _timed_run(cmd, env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t0


def installed_env(ctx, env=None) -> dict:
    """``env`` (default: this process's) for a child process that runs trinodes as installed:
    with Python's bytecode cache (pip compiles ``.pyc`` files at install; a
    ``PYTHONDONTWRITEBYTECODE`` set in a development shell would make every child compile every
    module it imports from source, some 0.1 s on this machine), kept in a folder of this run
    (``PYTHONPYCACHEPREFIX``), so that nothing is written beside the sources."""
    env = dict(os.environ if env is None else env)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = os.path.join(ctx.folder, "pycache")
    return env


def target_8(ctx):
    exe = os.path.join(os.path.dirname(sys.executable), "trinodes")
    cmd = [exe, "demo", "-o", os.path.join(ctx.folder, "demo")]
    env = installed_env(ctx, dict(
        os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""),
        NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="numba-cold-", dir=ctx.folder)))
    cold = _timed_run(cmd, env)
    warm = min(_timed_run(cmd, env) for _ in range(2))
    return [row(8, "trinodes demo, empty numba cache", cold, 30.0, "30 s budget", 1.0,
                note=f"the same demo with the cache warm {warm:.1f} s")]


_START = """
import sys, time
t0 = time.perf_counter()
import numpy, PyOpenColorIO, OpenImageIO
t1 = time.perf_counter()
from trinodes.method.fit import fit_structure
from trinodes.method.recolor import recolor
from trinodes.method.filter import structural_filter
from trinodes.method.gamut import gamut_reproject
inp = OpenImageIO.ImageInput.open(sys.argv[1])
img = (inp.read_image(0, 0, 0, 3, OpenImageIO.FLOAT)[:300, :451] ** 2.2).astype(numpy.float32)
inp.close()
fit_structure(img, k=5)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1, int("scipy.signal" in sys.modules))
"""


def target_9(ctx):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-c", _START, os.path.join(ROOT, "trinodes", "data", "demo",
                                                      "starry_night.jpg")]
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    runs = []
    for _ in range(max(3, ctx.repeat)):
        out = subprocess.run(cmd, check=True, capture_output=True, env=env, text=True).stdout.split()
        runs.append((float(out[0]), float(out[1]), int(out[2])))
    bare, method, scipy_signal = min(runs, key=lambda r: r[1])
    return [row(9, "fresh process: method imports + fit k=5, 451x300 photo", method, bare,
                "bare import numpy, PyOpenColorIO, OpenImageIO", np.inf,
                note=f"scipy.signal imported: {'yes' if scipy_signal else 'no'}")]


def small_render_graph(src, dst):
    """The small render of target 10: fit k=5, edit, recolor, gamut, write PNG."""
    from trinodes.engine.graph import Graph

    srgb = "sRGB Encoded Rec.709 (sRGB)"
    g = Graph(color={"working_space": "ACEScg"})
    g.add("src", "read", path=src, colorspace=srgb)
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=5)
    g.add("edit", "edit_structure", inputs={"structure": "fit"},
          edits=[{"triangle": 0, "rotate_deg": -40}])
    g.add("rec", "recolor", inputs={"image": "src", "source": "fit", "target": "edit"})
    g.add("gam", "gamut_reproject", inputs={"image": "rec"})
    g.add("out", "write", inputs={"image": "gam"}, path=dst, colorspace=srgb)
    return g


#: A fresh process: the bare import, then ``trinodes render`` (``argv[1:]``) through the CLI's
#: ``main``, noting when the first pixel is read; prints bare, start-to-first-pixel and total.
_RENDER_START = """
import sys, time
t0 = time.perf_counter()
import numpy, PyOpenColorIO, OpenImageIO
t1 = time.perf_counter()
from trinodes.color import io
first = []
read_all = io.StripReader.read_all
def timed(self):
    global numba_then
    if not first:
        numba_then = "numba" in sys.modules
    first.append(time.perf_counter())
    return read_all(self)
io.StripReader.read_all = timed
from trinodes.cli import main
status = main(sys.argv[1:])
t2 = time.perf_counter()
print(t1 - t0, first[0] - t1, t2 - t0, int(numba_then))
sys.exit(status)
"""

#: The fixed start of a process that renders with kernels: the CLI's imports and numba loaded with
#: one cached kernel run (what no graph can go below).
_KERNEL_START = """
import numpy
import trinodes.cli
from trinodes.method.gamut import gamut_reproject
gamut_reproject(numpy.zeros((1, 1, 3), numpy.float32))
"""


def start_floor(env, runs=3) -> float:
    """Best wall time of :data:`_KERNEL_START` in a fresh process (warm numba cache)."""
    cmd = [sys.executable, "-c", _KERNEL_START]
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return min(_timed_run(cmd, env) for _ in range(runs))


def target_10(ctx):
    """Every process start: ``trinodes render`` of a 451x300 PNG in a fresh process."""
    folder = ctx.folder
    graph = os.path.join(folder, "small.json")
    small_render_graph(os.path.join(ROOT, "tests", "data", "chelsea.png"),
                       os.path.join(folder, "small-out.png")).save(graph)
    dev = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env = installed_env(ctx, dev)
    cli = [sys.executable, "-m", "trinodes.cli", "render", graph, "--quiet"]
    start = [sys.executable, "-c", _RENDER_START, "render", graph, "--quiet"]
    subprocess.run(cli, check=True, capture_output=True, env=env)        # warm numba's cache
    walls, starts, sources = [], [], []
    for _ in range(max(3, ctx.repeat)):
        walls.append(_timed_run(cli, env))
        out = subprocess.run(start, check=True, capture_output=True, env=env,
                             text=True).stdout.split()
        starts.append((float(out[0]), float(out[1]), int(out[3])))
        if "PYTHONDONTWRITEBYTECODE" in dev:     # the same without the bytecode cache (info)
            out = subprocess.run(start, check=True, capture_output=True, env=dev,
                                 text=True).stdout.split()
            sources.append(float(out[1]))
    bare, before, numba_then = min(starts, key=lambda r: r[1])
    floor = start_floor(env)
    uncached = (f"; with PYTHONDONTWRITEBYTECODE (every module compiled from source) "
                f"{min(sources):.2f} s" if sources else "")
    return [row(10, "trinodes render 451x300 PNG, fresh process, wall", min(walls), 1.5,
                "1.5 s budget", 1.0, note="fit k=5, edit, recolor, gamut, write PNG; warm cache"),
            row(10, "  of which before the first pixel, beyond bare import", before, 0.3,
                "0.3 s budget", 1.0, note=f"bare import numpy, PyOpenColorIO, OpenImageIO "
                                          f"{bare:.2f} s; numba imported by then: "
                                          f"{'yes' if numba_then else 'no'}{uncached}"),
            row(10, "floor (info): CLI imports + numba + one cached kernel", floor, 1.5,
                "1.5 s budget", np.inf, note="a fresh process, no graph")]


def chain_graph(src, dst):
    """The 4K chain of targets 11 and 12: read, fit k=3, recolor, filter 0.5, gamut, write half."""
    from trinodes.engine.graph import Graph

    g = Graph(color={"working_space": "ACEScg"})
    g.add("src", "read", path=src, colorspace="ACEScg")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    g.add("edit", "edit_structure", inputs={"structure": "fit"},
          edits=[{"triangle": 0, "rotate_deg": -15}])
    g.add("rec", "recolor", inputs={"image": "src", "source": "fit", "target": "edit"})
    g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "edit"}, factor=0.5)
    g.add("gam", "gamut_reproject", inputs={"image": "filt"})
    g.add("out", "write", inputs={"image": "gam"}, path=dst, bit_depth="half")
    return g


def _chain_files(ctx, name, width, height):
    src = os.path.join(ctx.folder, f"{name}.exr")
    if not os.path.exists(src):
        write_half_exr(src, ctx.photo, width, height=height)
    graph = os.path.join(ctx.folder, f"{name}.json")
    chain_graph(src, os.path.join(ctx.folder, f"{name}-out.exr")).save(graph)
    return src, graph


def _peak_rss(cmd, env) -> int:
    proc = subprocess.run([sys.executable, "-c", _PEAK_RSS, *cmd], env=env, cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    return int(proc.stdout.split()[-1]) * 1024


def target_11(ctx):
    """Memory of whole-frame graphs: the 4K chain's peak RSS above the same graph on 64x64."""
    env = dict(os.environ, TRINODES_THREADS=str(ctx.threads))
    _, tiny = _chain_files(ctx, "chain-tiny", 64, 64)
    _, uhd = _chain_files(ctx, "chain-uhd", *UHD)
    render = [sys.executable, "-m", "trinodes.cli", "render"]
    _peak_rss(render + [uhd, "--quiet"], env)                      # warm numba's cache
    base = min(_peak_rss(render + [tiny, "--quiet"], env) for _ in range(2))
    peak = min(_peak_rss(render + [uhd, "--quiet"], env) for _ in range(2))
    frame = UHD[0] * UHD[1] * 3 * 4
    mib = 1024 * 1024
    return [row(11, "4K half EXR chain: peak RSS above the 64x64 graph", (peak - base) / mib,
                frame / mib, "float32 UHD frame (94.9 MiB)", 3.0, unit="MiB",
                note=f"peak {peak / mib:.0f} MiB, 64x64 graph {base / mib:.0f} MiB")]


def target_12(ctx):
    """End to end: the 4K chain (fit included) vs oiiotool applying one 33^3 .cube, alternating."""
    env = installed_env(ctx, dict(os.environ, TRINODES_THREADS=str(ctx.threads)))
    src, uhd = _chain_files(ctx, "chain-uhd", *UHD)
    cube = os.path.join(ctx.folder, "look.cube")
    g = np.linspace(0.0, 1.0, 33)
    with open(cube, "w") as fh:      # red fastest, as .cube files are
        fh.write("LUT_3D_SIZE 33\n")
        fh.writelines(f"{r ** 0.9:.6f} {0.05 + 0.9 * gg:.6f} {b ** 1.1:.6f}\n"
                      for b in g for gg in g for r in g)
    oiiotool = os.path.join(os.path.dirname(sys.executable), "oiiotool")
    lut = [oiiotool, src, "--ociofiletransform", cube, "-d", "half", "-o",
           os.path.join(ctx.folder, "oiiotool-out.exr")]
    render = [sys.executable, "-m", "trinodes.cli", "render", uhd, "--quiet"]
    subprocess.run(render, check=True, capture_output=True, env=env)  # warm numba's cache
    ours, theirs = [], []
    for _ in range(max(3, ctx.repeat // 2)):
        theirs.append(_timed_run(lut, env))
        ours.append(_timed_run(render, env))
    floor = start_floor(env)
    return [row(12, "4K half EXR chain, fresh process, vs oiiotool 33^3 .cube", min(ours),
                min(theirs), "oiiotool --ociofiletransform (33^3) -d half", 1.3,
                note="read, fit k=3, recolor, filter 0.5, gamut, write half; alternating"),
            row(12, "floor (info): CLI imports + numba + one cached kernel", floor, min(theirs),
                "oiiotool, as above", np.inf, note="what any trinodes process starts with")]


def target_13(ctx):
    tests_on_path()
    from lights_scenes import render_lit_spheres

    from trinodes.method.fit import fit_structure
    from trinodes.method.lights import fit_illuminants
    from trinodes.threads import set_threads

    set_threads(ctx.threads)
    frame = render_lit_spheres(size=408, noise=0.001, seed=1).image  # 1224 x 816
    times = race({"lights": lambda: fit_illuminants(frame),
                  "structure": lambda: fit_structure(frame, k=6)}, ctx.repeat)
    size = f"{frame.shape[1]}x{frame.shape[0]}"
    return [row(13, f"fit_illuminants {size}, two lights estimated", times["lights"], 1.0,
                "1.0 s budget", 1.0, note=f"fit_structure k=6 same frame, same rounds "
                                          f"{times['structure']:.3f} s"),
            row(13, "fit_illuminants vs fit_structure k=6, same frame (info)", times["lights"],
                times["structure"], "fit_structure k=6 on the same frame", np.inf)]


#: Target number -> function ``(ctx) -> [rows]``, run in this order.
TARGETS = {1: target_1_2, 3: target_3, 4: target_4, 6: target_6, 7: target_7, 8: target_8,
           9: target_9, 10: target_10, 11: target_11, 12: target_12, 13: target_13, 5: target_5}


# -- preview accuracy and bake round trip ----------------------------------------------------------

def accuracy(ctx):
    """Preview against exact on the test photographs (max, p99 of max-channel |diff|)."""
    from trinodes.threads import set_threads

    set_threads(ctx.threads)
    table = []
    for name in PHOTOS:
        photo = photo_linear(os.path.join(ROOT, "tests", "data", name))
        FRAMES[name] = photo
        source, target, paths = structures(photo, tempfile.mkdtemp(dir=ctx.folder))
        g = method_graph(name, paths)
        exact = render_once(g, "gam").rgb
        entry = {"photo": name}
        for shaper in ("log", "linear"):
            for size in (33, 65):
                prev = render_once(g, "gam", quality="preview", preview_size=size,
                                   preview_shaper=shaper).rgb
                d = np.abs(prev - exact).max(axis=-1)
                entry[f"{shaper} {size}"] = (float(d.max()), float(np.percentile(d, 99)))
        table.append(entry)
    return table


def bake_round_trip(ctx):
    """Bake the chain of one photo at default settings to .clf and .cube (and, with
    ``--input-space ACEScct``, a .clf applied between ``--colorconvert``s), apply with oiiotool,
    compare with the exact render; next to the accuracy the bake printed."""
    import shutil

    import OpenImageIO as oiio

    from trinodes.bake import bake_section, relative_error

    oiiotool = shutil.which("oiiotool") or os.path.join(os.path.dirname(sys.executable),
                                                       "oiiotool")
    photo = photo_linear(os.path.join(ROOT, "tests", "data", "coffee.png"))
    folder = tempfile.mkdtemp(dir=ctx.folder)
    plate = os.path.join(folder, "plate.exr")
    out = oiio.ImageOutput.create(plate)
    out.open(plate, oiio.ImageSpec(photo.shape[1], photo.shape[0], 3, oiio.FLOAT))
    out.write_image(photo)
    out.close()
    g = scale_graph(plate, os.path.join(folder, "exact.exr"))
    g.nodes["filt"].params["mode"] = "soft"          # a continuous section (no nearest jumps)
    g.nodes["out"].params["bit_depth"] = "float"
    g.render()
    exact = _read(os.path.join(folder, "exact.exr"))
    config = ["--colorconfig", "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4"]
    results = {}
    for ext, space in ((".clf", None), (".cube", None), (".clf", "ACEScct")):
        lut = os.path.join(folder, f"look{ext}")
        t = time.perf_counter()
        result = bake_section(g, "ev", "sat", lut, input_space=space)
        seconds = time.perf_counter() - t
        dst = os.path.join(folder, f"oiio{ext}.exr")
        apply = ["--ociofiletransform", lut]
        if space:
            apply = ["--colorconvert", "ACEScg", space] + apply + ["--colorconvert", space,
                                                                    "ACEScg"]
        subprocess.run([oiiotool] + config + [plate] + apply + ["-d", "float", "-o", dst],
                       check=True, capture_output=True)
        d = relative_error(_read(dst), exact)
        label = f"{ext} {result.size}^3 {result.shaper}" + (f", input {space}" if space else "")
        results[label] = {"oiiotool": (float(d.max()), float(np.percentile(d, 99))),
                          "printed": result.accuracy, "seconds": seconds,
                          "bytes": os.path.getsize(lut)}
    return results


def _read(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(path)
    try:
        return inp.read_image(0, 0, 0, 3, oiio.FLOAT)
    finally:
        inp.close()


# -- report ----------------------------------------------------------------------------------------

def machine() -> str:
    import numba
    import PyOpenColorIO as ocio

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh
                       if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numba {numba.__version__}, OCIO {ocio.__version__}, load avg "
            f"{os.getloadavg()[0]:.1f}")


def print_rows(rows):
    print(f"{'target':<7}{'what':<52}{'measured':>12}{'reference':>12}{'ratio':>8}{'limit':>7}  "
          f"result")
    for r in rows:
        digits = 1 if r["unit"] == "MiB" else 3

        def fmt(v, digits=digits, unit=r["unit"]):
            return f"{v:9.{digits}f} {unit}"
        limit = "-" if not np.isfinite(r["limit"]) else f"{r['limit']:g}"
        result = "info" if not np.isfinite(r["limit"]) else ("PASS" if r["passed"] else "FAIL")
        if r.get("retired"):
            result = f"retired ({'within' if r['passed'] else 'over'} its old limit)"
        print(f"{r['target']:<7}{r['what']:<52}{fmt(r['measured']):>12}"
              f"{fmt(r['reference']) if r['unit'] != 'deg' else '':>12}{r['ratio']:8.3f}"
              f"{limit:>7}  {result}")
        print(f"{'':7}  reference: {r['reference_name']}" + (f"; {r['note']}" if r['note'] else ""))


def print_accuracy(table, bake):
    if table:
        keys = [k for k in table[0] if k != "photo"]
        print("\npreview vs exact, |diff| in linear ACEScg (max over channels), max / p99, "
              "per photograph and shaper:")
        print(f"{'photo':<18}" + "".join(f"{k + '^3':>18}" for k in keys))
        for e in table:
            print(f"{e['photo']:<18}" + "".join(f"{e[k][0]:9.4f}/{e[k][1]:<8.4f}" for k in keys))
    if bake:
        print("\ntrinodes bake at default settings, coffee.png, exposure -> recolor -> soft "
              "structural_filter -> gamut_reproject -> saturation, applied by oiiotool "
              "--ociofiletransform vs the exact render (relative above 1), max / p99:")
        for label, r in bake.items():
            (mx, p99), (pmx, pp99) = r["oiiotool"], r["printed"]
            print(f"  {label:<32} oiiotool {mx:.5f} / {p99:.5f}   printed by bake {pmx:.5f} / "
                  f"{pp99:.5f}   ({r['seconds']:.1f} s, {r['bytes'] / 1e6:.1f} MB)")


class Context:
    """Shared state of one benchmark run."""

    def __init__(self, args):
        self.repeat = args.repeat
        self.threads = args.threads
        self.skip_scale = args.skip_scale
        self.scale_size = args.scale_size
        self.folder = tempfile.mkdtemp(prefix="trinodes-bench-")
        self.photo = photo_linear(PHOTO)
        FRAMES["uhd"] = tiled(self.photo, *UHD)
        self.structures = structures(FRAMES["uhd"], self.folder)
        self.reference = None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per timing (best is kept)")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--only", default="", help="comma-separated target numbers (default all)")
    ap.add_argument("--skip-scale", action="store_true", help="skip target 5 (8K render)")
    ap.add_argument("--scale-size", type=int, default=8192, help="target 5 frame size")
    ap.add_argument("--skip-accuracy", action="store_true", help="skip the preview accuracy and "
                    "bake round-trip tables")
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args(argv)
    register_frame_node()
    ctx = Context(args)
    only = {int(x) for x in args.only.split(",") if x}
    print(f"machine: {machine()}; {args.threads} threads; best of {args.repeat}")
    rows = []
    for number, run in TARGETS.items():
        if only and number not in only and not (number == 1 and 2 in only):
            continue
        rows += run(ctx)
    print_rows(rows)
    table = bake = None
    if not args.skip_accuracy:
        table, bake = accuracy(ctx), bake_round_trip(ctx)
        print_accuracy(table, bake)
    import shutil

    shutil.rmtree(ctx.folder, ignore_errors=True)
    failed = [r for r in rows
              if np.isfinite(r["limit"]) and not r["passed"] and not r.get("retired")]
    print(f"\n{len(rows) - len(failed)} of {len(rows)} rows within their limit"
          + (f"; failed: {', '.join(str(r['target']) for r in failed)}" if failed else ""))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"machine": machine(), "rows": rows, "accuracy": table,
                       "bake": bake},
                      fh, indent=2, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
