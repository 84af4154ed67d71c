"""Synthetic shots for the sequence tests: sphere plates under a slowly changing light."""

import json
import os

import numpy as np
from synthetic import render_spheres

#: Diffuse colours of the three spheres of every shot.
DIFFUSE = [[0.8, 0.25, 0.1], [0.15, 0.6, 0.2], [0.15, 0.25, 0.75]]


def light(t: float):
    """The light at shot time ``t`` in [0, 1]: a slow warm-to-cool drift."""
    return (1.0, 0.96 + 0.04 * t, 0.9 + 0.1 * t)


def write_sphere_shot(folder, frames, size=24, noise=0.01, pattern="plate.{:04d}.exr"):
    """Write one half-float EXR per frame of spheres under :func:`light`, with noise."""
    from trinodes.color.config import ColorContext
    from trinodes.color.image import Image
    from trinodes.color.io import write_image

    ctx = ColorContext.from_sources(env={})
    frames = list(frames)
    paths = []
    for i, frame in enumerate(frames):
        t = i / max(1, len(frames) - 1)
        rgb, _, _ = render_spheres(DIFFUSE, light=light(t), size=size, noise=noise, seed=frame,
                                   background=(0.05, 0.05, 0.05))
        path = os.path.join(folder, pattern.format(frame))
        write_image(Image(np.clip(rgb, 0.0, None), ctx.working_space), path, ctx,
                    bit_depth="half")
        paths.append(path)
    return paths


def link_shot(plates, folder) -> None:
    """Make ``folder`` a shot folder: links to the plates of ``plates`` and an empty ``out``."""
    for name in os.listdir(plates):
        os.symlink(os.path.join(plates, name), os.path.join(folder, name))
    os.mkdir(os.path.join(folder, "out"))


def write_graph(folder, nodes, name="shot.json"):
    """Write a graph file of ``nodes`` in ``folder``; returns its path."""
    path = os.path.join(str(folder), name)
    with open(path, "w") as fh:
        json.dump({"trinodes_graph": 1, "nodes": nodes}, fh)
    return path
