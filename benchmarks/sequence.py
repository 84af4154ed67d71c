"""
Benchmark: frames per second of a UHD sequence rendered locally with 1 and 2 workers
=====================================================================================

Writes a sequence of 3840x2160 half-float EXR plates (a test photograph, sRGB-decoded to linear
and tiled to UHD, its exposure drifting and a little noise added per frame) into a temporary
folder, and renders the shot graph::

    read (plate.####.exr) -> exposure -> structural_filter -> write (out/o.####.exr, half, zip)
                                              ^
    fit_structure (mode frames: fitted once on every 4th frame, held in held.json)

with ``render_frames(..., workers=N)`` for each N. One worker renders in this process with every
core's threads; N workers are N processes with ``cores // N`` threads each (kernels and
OpenEXR I/O). A first render of one frame fits the held structure (the pre-pass, timed apart)
and loads the kernels in this process. Then each count is rendered once cold (worker start-up
and kernel loading included), then ``--repeat`` more times warm, the counts taking turns (so a
machine busy with other work slows them alike); the best warm render of a count gives its frames
per second.

Usage::

    .venv/bin/python benchmarks/sequence.py [--frames 8] [--workers 1 2] [--repeat 3]
                                           [--image tests/data/astronaut.png] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

import numpy as np
from frames import PHOTO as DEFAULT_IMAGE  # noqa: E402
from frames import UHD, uhd_photo

W, H = UHD


def write_plates(folder: str, frames: list, image: str) -> None:
    """One half EXR per frame: exposure drifting by 1/20 stop a frame, noise of 0.002."""
    from trinodes.color.config import ColorContext
    from trinodes.color.image import Image
    from trinodes.color.io import write_image

    ctx = ColorContext.from_sources(env={})
    base = uhd_photo(image)
    rng = np.random.default_rng(0)
    for i, frame in enumerate(frames):
        rgb = base * np.float32(2.0 ** (0.05 * i))
        rgb += rng.normal(0.0, 0.002, rgb.shape).astype(np.float32)
        write_image(Image(np.clip(rgb, 0.0, None), ctx.working_space),
                    os.path.join(folder, f"plate.{frame:04d}.exr"), ctx, bit_depth="half",
                    compression="zip")


def shot_graph(folder: str, frames: list):
    from trinodes.engine import Graph

    g = Graph(path=os.path.join(folder, "shot.json"))
    g.add("src", "read", path="plate.####.exr")
    g.add("grade", "exposure", inputs={"image": "src"}, stops=0.3)
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3, mode="frames",
          reference_frames=f"{frames[0]}-{frames[-1]}x4", structures="held.json")
    g.add("filter", "structural_filter", inputs={"image": "grade", "structure": "fit"},
          factor=0.6)
    g.add("out", "write", inputs={"image": "filter"}, path="out/o.####.exr", bit_depth="half",
          compression="zip")
    g.save(g.path)
    return g


def run(graph, frames, counts: list, repeat: int) -> list:
    """Cold, then ``repeat`` warm renders per worker count, the counts taking turns."""
    from trinodes.sequence.local import render_frames

    cold = [render_frames(graph, frames, workers=n) for n in counts]
    warm = [[] for _ in counts]
    for _ in range(repeat):
        for i, n in enumerate(counts):
            warm[i].append(render_frames(graph, frames, workers=n).fps)
    return [{"workers": c.workers, "threads": c.threads, "cold_fps": c.fps,
             "fps": max(w) if w else c.fps, "runs": w} for c, w in zip(cold, warm, strict=False)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    parser.add_argument("--frames", type=int, default=8, help="frames in the sequence (8)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=3, help="warm renders per count (3)")
    parser.add_argument("--image", default=DEFAULT_IMAGE, help="photograph to tile")
    parser.add_argument("--keep", metavar="DIR", help="write the shot here and keep it")
    args = parser.parse_args(argv)

    from trinodes.sequence.local import render_frames, shutdown_workers
    from trinodes.threads import cpu_count

    folder = args.keep or tempfile.mkdtemp(prefix="trinodes-seq-")
    os.makedirs(os.path.join(folder, "out"), exist_ok=True)
    frames = list(range(1001, 1001 + args.frames))
    try:
        start = time.perf_counter()
        write_plates(folder, frames, args.image)
        print(f"{len(frames)} plates of {W}x{H} half EXR in {folder} "
              f"({time.perf_counter() - start:.1f} s); {cpu_count()} cores")
        graph = shot_graph(folder, frames)
        first = render_frames(graph, frames[:1], workers=1)
        spec = graph.nodes["fit"].params["reference_frames"]
        print(f"pre-pass (structure fitted on frames {spec}): {first.prepare_seconds:.2f} s")
        rows = run(graph, frames, args.workers, args.repeat)
        shutdown_workers()
        for row in rows:
            runs = ", ".join(f"{fps:.3f}" for fps in row["runs"])
            print(f"workers {row['workers']} x threads {row['threads']}: {row['fps']:.3f} frames/s "
                  f"warm (best of {runs}), {row['cold_fps']:.3f} frames/s cold")
        base = rows[0]
        for row in rows[1:]:
            print(f"ratio {row['workers']} workers / {base['workers']}: "
                  f"{row['fps'] / base['fps']:.2f}x warm, "
                  f"{row['cold_fps'] / base['cold_fps']:.2f}x cold")
    finally:
        if not args.keep:
            shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
