"""Colour nodes never change their input image in place (inputs are shared with the cache), and
their output (when they change the image) does not share memory with their input."""

import numpy as np
import OpenImageIO as oiio
import pytest

from trinodes.engine.graph import Graph

EDITS = {
    "exposure": {"stops": 1.0},
    "cdl": {"slope": [1.2, 1.0, 0.8], "power": [1.1, 1.0, 0.9]},
    "saturation": {"saturation": 1.5},
    "clamp": {"max": 0.5},
    "colorspace": {"to": "ACEScct"},
    "recolor": {},
    "structural_filter": {"factor": 0.5},
    "gamut_reproject": {},
}
STRUCTURE_PORTS = {"recolor": {"source": "fit", "target": "edit"},
                   "structural_filter": {"structure": "fit"}, "gamut_reproject": {}}


def plate(path, channels):
    rng = np.random.default_rng(3)
    px = rng.random((24, 32, channels), dtype=np.float32) * 1.4 - 0.1
    if channels == 4:
        px[..., 3] = rng.random((24, 32), dtype=np.float32)
        px[:4, :, 3] = 0.0
    spec = oiio.ImageSpec(32, 24, channels, oiio.FLOAT)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec)
    out.write_image(px)
    out.close()
    return str(path), px


@pytest.mark.parametrize("op", sorted(EDITS))
@pytest.mark.parametrize("channels", [3, 4])
def test_colour_node_leaves_its_input(tmp_path, op, channels):
    g = Graph(color={"working_space": "ACEScg"})
    path, written = plate(tmp_path / "plate.exr", channels)
    g.add("src", "read", path=path, colorspace="ACEScg")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=2)
    g.add("edit", "edit_structure", inputs={"structure": "fit"},
          edits=[{"triangle": 0, "rotate_deg": 20}])
    g.add("node", op, inputs={"image": "src", **STRUCTURE_PORTS.get(op, {})}, **EDITS[op])
    out = g.render(targets=["src", "node"]).outputs
    src, node = out["src"]["image"], out["node"]["image"]
    assert np.array_equal(src.pixels, written)
    assert not np.shares_memory(node.pixels, src.pixels)
