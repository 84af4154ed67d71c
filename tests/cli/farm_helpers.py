"""Small shots and graphs for the farm-facing command-line tests (plates written with OIIO)."""

import numpy as np
from graph_files import write_graph
from image_files import write_image


def write_plate(path, value=0.25, size=(8, 4)):
    """A small float EXR plate: ``value`` everywhere, or the ``(height, width, 3)`` array."""
    width, height = size
    write_image(path, np.broadcast_to(np.asarray(value, np.float32), (height, width, 3)))


def write_shot(folder, frames, missing=()):
    """Plates ``plate.####.exr`` of ``frames`` but ``missing``, and a graph reading them into an
    EXR and a PNG per frame; returns the graph's path."""
    for frame in frames:
        if frame not in missing:
            write_plate(folder / f"plate.{frame:04d}.exr", 0.1 + 0.01 * frame)
    (folder / "out").mkdir(exist_ok=True)
    return write_graph(folder / "shot.json", {
        "src": {"op": "read", "params": {"path": "plate.####.exr"}},
        "ev": {"op": "exposure", "inputs": {"image": "src"}, "params": {"stops": 0.5}},
        "exr": {"op": "write", "inputs": {"image": "ev"}, "params": {"path": "out/o.####.exr"}},
        "png": {"op": "write", "inputs": {"image": "ev"}, "params": {"path": "out/o.####.png"}}})
