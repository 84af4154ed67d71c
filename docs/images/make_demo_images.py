"""Make the README pictures of the demo with ``trinodes plot`` and ``trinodes compare``.

    python docs/images/make_demo_images.py

writes ``docs/images/demo_cloud.png`` (the point cloud of the bundled ``oranges.jpg`` with its
fitted k = 3 structure, and triangle 0 turned by -140°) and ``docs/images/demo_sheet.png``
(before/after: the photograph and its recolored version, as the demo's ``1_rotate_hue.png``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))

from trinodes.color.config import ColorContext  # noqa: E402
from trinodes.color.io import read_image, write_image  # noqa: E402
from trinodes.demo import DEMO_DIR  # noqa: E402
from trinodes.method.fit import fit_structure  # noqa: E402
from trinodes.method.gamut import gamut_reproject  # noqa: E402
from trinodes.method.names import vertex_names  # noqa: E402
from trinodes.method.recolor import recolor  # noqa: E402
from trinodes.viz.commands import (add_compare_args, add_plot_args, cmd_compare,  # noqa: E402
                                   cmd_plot)

PHOTO = os.path.join(DEMO_DIR, "oranges.jpg")
SRGB = "sRGB Encoded Rec.709 (sRGB)"  # as the demo graph reads it


def _args(add, argv):
    parser = argparse.ArgumentParser()
    add(parser)
    args = parser.parse_args(argv)
    args.ocio, args.ocio_context, args.debug = None, [], False
    return args


def _structures(ctx, folder):
    """The demo's fit (k = 3) and its edit: triangle 0 turned by -140° (files, and the pair)."""
    rgb = read_image(PHOTO, ctx, colorspace=SRGB).rgb
    source = fit_structure(rgb, k=3, working_space=ctx.working_space)
    source = source.replace(names=vertex_names(source.angles()))
    try:
        from trinodes.method.edit import edit_structure
        target = edit_structure(source, [{"triangle": 0, "rotate_deg": -140}])
    except ImportError:  # before edit_structure exists: the same rotation by hand
        turns = np.radians([-140.0] + [0.0] * (source.k - 1))
        target = source.with_angles(source.angles() + turns).replace(
            turns_deg=np.degrees(turns))
    paths = os.path.join(folder, "source.json"), os.path.join(folder, "target.json")
    source.save(paths[0])
    target.save(paths[1])
    return paths, source, target


def main():
    ctx = ColorContext.from_sources(env={})
    with tempfile.TemporaryDirectory() as folder:
        (s_path, t_path), source, target = _structures(ctx, folder)
        cmd_plot(_args(add_plot_args, [
            PHOTO, "--colorspace", SRGB, "--structure", s_path, "--target", t_path,
            "--width", "1100", "--max-points", "25000",
            "--title", "oranges.jpg: fitted structure (k = 3), triangle 0 turned by -140°",
            "-o", os.path.join(HERE, "demo_cloud.png")]))
        image = read_image(PHOTO, ctx, colorspace=SRGB)
        edited = gamut_reproject(recolor(image.rgb, source, target))
        after = os.path.join(folder, "after.exr")
        write_image(image.with_rgb(edited), after, ctx)
        cmd_compare(_args(add_compare_args, [
            PHOTO, after, "--colorspace", "auto", "--height", "300",
            "--labels", "before: oranges.jpg", "after: triangle 0 turned by -140°",
            "-o", os.path.join(HERE, "demo_sheet.png")]))


if __name__ == "__main__":
    main()
