"""
Benchmark: recolor -> structural_filter -> gamut_reproject on a UHD frame
=========================================================================

Times the method chain of trinodes (numba kernels, and optionally the float64 numpy references)
on a 3840x2160 float32 frame against one OCIO 33^3 tetrahedral ``Lut3DTransform`` applied
through ``PackedImageDesc`` (OCIO's CPU processor runs on the calling thread: one thread), all
in the same run. The project's target: the chain on 2 cores within 4x the LUT apply.

Usage::

    .venv/bin/python benchmarks/method_chain.py [--threads 2] [--repeat 5] [--reference]
                                                [--image tests/data/astronaut.png | --random]

The frame is a test photograph (sRGB-decoded to linear, tiled to UHD) by default. The structure
has k = 3 vertices; the edit rotates and saturates them so that some colours leave the gamut.
Timings are the best of ``--repeat`` runs after a warm-up (numba compiled and cached).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from frames import ROOT, UHD, reference_lut, uhd_photo  # noqa: E402

W, H = UHD


def load_frame(path: str | None, rng) -> np.ndarray:
    """A UHD float32 linear frame: a tiled photograph, or uniform noise when ``path`` is None."""
    if path is None:
        return rng.random((H, W, 3), dtype=np.float32)
    return uhd_photo(path)


def structures():
    from trinodes.method.edit import edit_structure
    from trinodes.method.frame import Frame
    from trinodes.method.structure import Structure

    fr = Frame.from_axis((0, 0, 0), (1, 1, 1))
    verts = fr.from_cylindrical(np.radians([25.0, 140.0, 235.0]), np.array([0.35, 0.25, 0.3]),
                                np.array([0.7, 0.8, 0.6]))
    source = Structure((0, 0, 0), (1, 1, 1), verts, names=["orange", "green", "blue"])
    target = edit_structure(source, [
        {"triangle": "orange", "rotate_deg": 20, "scale_radius": 1.4},
        {"triangle": "green", "rotate_deg": -15, "scale_radius": 1.2},
        {"triangle": "blue", "rotate_deg": 35, "scale_height": 1.1}])
    return source, target


def best_of(fn, repeat):
    """Best wall time of ``repeat`` calls (and the CPU time of that call, all threads)."""
    best = (np.inf, np.inf)
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=2, help="numba threads (default 2)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--reference", action="store_true",
                    help="also time the float64 numpy reference chain (once; slow)")
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--image", default=os.path.join(ROOT, "tests", "data",
                                                     "astronaut.png"))
    src.add_argument("--random", action="store_true", help="uniform noise instead of a photo")
    args = ap.parse_args(argv)

    import numba
    import PyOpenColorIO as ocio

    from trinodes.method.filter import structural_filter, structural_filter_reference
    from trinodes.method.gamut import gamut_reproject, gamut_reproject_reference, in_gamut
    from trinodes.method.recolor import recolor, recolor_reference

    numba.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    frame = load_frame(None if args.random else args.image, rng)
    source, target = structures()

    def chain():
        a = recolor(frame, source, target)
        b = structural_filter(a, target, 0.5)
        return gamut_reproject(b, target.black, target.white)

    out = chain()                                           # warm-up: compile / load the cache
    proc = reference_lut()[0]

    def lut():
        buf = frame.copy()
        proc.apply(ocio.PackedImageDesc(buf, W, H, 3))

    copy_t, _ = best_of(lambda: frame.copy(), args.repeat)
    lut_t, lut_cpu = best_of(lut, args.repeat)
    lut_t -= copy_t                                         # the apply alone
    rows = [("OCIO Lut3D 33^3 tetrahedral, 1 thread", lut_t, lut_cpu - copy_t)]
    a = recolor(frame, source, target)
    b = structural_filter(a, target, 0.5)
    rows += [("recolor (k=3)", *best_of(lambda: recolor(frame, source, target), args.repeat)),
             ("structural_filter(0.5)", *best_of(lambda: structural_filter(a, target, 0.5),
                                                 args.repeat)),
             ("gamut_reproject(preserve_hue)",
              *best_of(lambda: gamut_reproject(b, target.black, target.white), args.repeat)),
             ("chain (numba)", *best_of(chain, args.repeat))]

    print(f"frame {W}x{H} float32 ({'noise' if args.random else os.path.basename(args.image)}), "
          f"numba threads {args.threads} of {os.cpu_count()} CPUs, numba {numba.__version__}, "
          f"OCIO {ocio.__version__}")
    print(f"out of gamut after filter: {100 * (~in_gamut(b)).mean():.1f}% of pixels")
    if args.reference:
        t0 = time.perf_counter()
        ref = gamut_reproject_reference(
            structural_filter_reference(recolor_reference(frame, source, target), target, 0.5),
            target.black, target.white)
        rows.append(("chain (float64 numpy reference)", time.perf_counter() - t0, np.nan))
        print(f"numba vs reference: max |diff| = {np.abs(out - ref).max():.2e}")
    print(f"{'':40s} {'wall s':>8s} {'cpu s':>8s} {'x LUT':>7s}")
    for name, wall, cpu in rows:
        print(f"{name:40s} {wall:8.3f} {cpu:8.3f} {wall / lut_t:7.2f}")
    chain_t = rows[4][1]
    verdict = "within" if chain_t <= 4 * lut_t else "OVER"
    print(f"chain / LUT = {chain_t / lut_t:.2f} ({verdict} the 4x target)")


if __name__ == "__main__":
    main()
