"""
Accuracy of baked looks (``trinodes bake``) against the exact render
====================================================================

Bakes sections of a graph on each bundled photograph, display-range (sRGB decoded to linear
ACEScg) and as an HDR plate (``x (1 + 15 x^4)``: highlights up to 16), with candidate settings,
and prints what each bake prints: max and p99 of the largest channel |difference| between the
written file applied by OCIO (tetrahedral) and the exact section, relative to the value above 1.

Sections (all continuous: no ``nearest`` structural filter):

- ``grade``: exposure +0.25 -> cdl (slope, power) -> saturation 1.1 -> gamut_reproject clip hdr;
- ``recolor``: exposure +0.25 -> recolor (the vertex with the widest hue gap after it turned into
  the gap by 0.4 of it, at most 30 deg) -> gamut_reproject -> saturation 1.1;
- ``filter``: ``recolor`` with a ``soft`` structural_filter (factor 0.5) after the recolor.

Usage::

    .venv/bin/python benchmarks/bake_accuracy.py [--step 2] [--sections grade,recolor]
                                                 [--settings "clf 65,clf 129"] [--photos a.png]

A setting is ``FORMAT SIZE [SHAPER] [nowarp]`` (shaper default ``auto``; ``nowarp``: no lattice
warp in a ``.clf``, as before it was the default). ``--step`` box-downsamples the
photographs (2: a quarter of the pixels, as in docs/speed.md).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")
SECTIONS = ("grade", "recolor", "filter")
SETTINGS = ("clf 33 log", "clf 65", "clf 129", "cube 65")

__all__ = ["main", "photo", "hdr_plate", "section_graph", "measure"]


def photo(name, step=1) -> np.ndarray:
    """A bundled photograph, sRGB decoded to linear by OCIO (Rec.709 primaries), box-downsampled."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from frames import photo_linear

    x = photo_linear(os.path.join(ROOT, "tests", "data", name))
    h, w = (x.shape[0] // step) * step, (x.shape[1] // step) * step
    return np.ascontiguousarray(
        x[:h, :w].reshape(h // step, step, w // step, step, 3).mean(axis=(1, 3)), np.float32)


def hdr_plate(x) -> np.ndarray:
    """A display-range image made HDR: ``x (1 + 15 x^4)``, smooth, 1 stays below 16."""
    return (x * (1.0 + 15.0 * x ** 4)).astype(np.float32)


def _write_exr(path, rgb):
    import OpenImageIO as oiio

    out = oiio.ImageOutput.create(path)
    out.open(path, oiio.ImageSpec(rgb.shape[1], rgb.shape[0], 3, oiio.FLOAT))
    out.write_image(rgb)
    out.close()


def section_graph(plate, section):
    """The graph of ``section`` on the plate file (ACEScg); the section is ``ev`` .. ``last``."""
    from trinodes.engine.graph import Graph

    g = Graph(color={"working_space": "ACEScg"})
    g.add("src", "read", path=plate, colorspace="ACEScg")
    g.add("ev", "exposure", inputs={"image": "src"}, stops=0.25)
    if section == "grade":
        g.add("cdl", "cdl", inputs={"image": "ev"}, slope=[1.1, 1.0, 0.9], power=[1.1, 1.0, 0.9])
        g.add("sat", "saturation", inputs={"image": "cdl"}, saturation=1.1)
        g.add("last", "gamut_reproject", inputs={"image": "sat"}, method="clip", hdr=True)
        return g
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    s = g.evaluate("fit")
    angles = np.degrees(s.angles())
    order = np.argsort(angles)
    gaps = (np.roll(angles[order], -1) - angles[order]) % 360.0
    turn = float(min(30.0, 0.4 * gaps.max()))
    g.add("edit", "edit_structure", inputs={"structure": "fit"},
          edits=[{"triangle": int(order[np.argmax(gaps)]), "rotate_deg": turn}])
    g.add("rec", "recolor", inputs={"image": "ev", "source": "fit", "target": "edit"})
    last = "rec"
    if section == "filter":
        g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "edit"},
              factor=0.5, mode="soft")
        last = "filt"
    g.add("gam", "gamut_reproject", inputs={"image": last})
    g.add("last", "saturation", inputs={"image": "gam"}, saturation=1.1)
    return g


def measure(graph, setting, folder):
    """``(max, p99, seconds, MB)`` of one bake of ``graph``'s section with ``setting`` (the
    figures the bake prints: the file as read back by OCIO)."""
    from trinodes.bake import bake_section

    fmt, size, *rest = setting.split()
    shaper = next((w for w in rest if w != "nowarp"), "auto")
    t = time.perf_counter()
    result = bake_section(graph, "ev", "last", os.path.join(folder, f"look.{fmt}"),
                          size=int(size), shaper=shaper, warp="nowarp" not in rest)
    return (*result.accuracy, time.perf_counter() - t, result.file_bytes / 1e6)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--step", type=int, default=2, help="downsampling of the photographs")
    ap.add_argument("--sections", default=",".join(SECTIONS))
    ap.add_argument("--settings", default=",".join(SETTINGS))
    ap.add_argument("--photos", default=",".join(PHOTOS))
    args = ap.parse_args(argv)
    settings = args.settings.split(",")
    folder = tempfile.mkdtemp(prefix="trinodes-bake-accuracy-")
    times = {}
    print("max / p99 of |baked - exact| (largest channel, relative above 1); "
          f"photos downsampled by {args.step}")
    print(f"{'section':<9}{'plate':<22}" + "".join(f"{s:>20}" for s in settings))
    for section in args.sections.split(","):
        for name in args.photos.split(","):
            x = photo(name, args.step)
            for kind, rgb in (("", x), (" HDR", hdr_plate(x))):
                plate = os.path.join(folder, "plate.exr")
                _write_exr(plate, rgb)
                g = section_graph(plate, section)
                cells = []
                for setting in settings:
                    mx, p99, seconds, mb = measure(g, setting, folder)
                    times.setdefault(setting, []).append((seconds, mb))
                    mark = "" if mx <= 0.02 and p99 <= 0.005 else "*"
                    cells.append(f"{mx:9.4f}/{p99:.4f}{mark:<1}")
                print(f"{section:<9}{name.split('.')[0] + kind:<22}"
                      + "".join(f"{c:>20}" for c in cells), flush=True)
    print("* : outside the target (max <= 0.02, p99 <= 0.005)")
    for setting, runs in times.items():
        seconds = [t for t, _ in runs]
        print(f"{setting}: bake {min(seconds):.1f} .. {max(seconds):.1f} s (median "
              f"{sorted(seconds)[len(seconds) // 2]:.1f} s, the section's run and the read-back "
              f"included), file {max(mb for _, mb in runs):.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
