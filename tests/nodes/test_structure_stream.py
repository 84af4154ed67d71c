"""A fit on a streamed image (strip histograms, merged) agrees with the whole-frame fit."""

import numpy as np

from trinodes.engine.graph import Graph


def graph(path, out):
    g = Graph()
    g.add("src", "read", path=str(path), colorspace="sRGB Encoded Rec.709 (sRGB)")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    g.add("rec", "recolor", inputs={"image": "src", "source": "fit", "target": "fit"})
    g.add("out", "write", inputs={"image": "rec"}, path=str(out), bit_depth="float")
    g.add("save", "write_structure", inputs={"structure": "fit"}, path=str(out) + ".json")
    return g


def test_streamed_fit_matches_whole_frame_fit(tmp_path):
    from trinodes.method.structure import Structure

    photo = "tests/data/starry_night.jpg"
    whole = graph(photo, tmp_path / "whole.exr").render(stream_pixels=None)
    strips = graph(photo, tmp_path / "strips.exr").render(stream_pixels=0, strip_rows=50)
    assert "src" in strips.streamed and whole.streamed == []
    a = Structure.load(str(tmp_path / "whole.exr") + ".json")
    b = Structure.load(str(tmp_path / "strips.exr") + ".json")
    diff = np.degrees(np.angle(np.exp(1j * (a.angles() - b.angles()))))
    assert np.abs(diff).max() <= 0.5, diff
