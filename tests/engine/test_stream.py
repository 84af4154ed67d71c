"""Strip streaming gives the same pixels as whole-frame rendering."""

import numpy as np
import OpenImageIO as oiio
from engine_helpers import simple_graph

from trinodes.engine.graph import Graph


def _pixels(path):
    inp = oiio.ImageInput.open(str(path))
    try:
        return inp.read_image(0, 0, 0, inp.spec().nchannels, oiio.FLOAT)
    finally:
        inp.close()


def _source(tmp_path, height=300):
    src = tmp_path / "src.exr"
    g = simple_graph(str(src)).with_overrides({"src.height": height, "src.width": 40})
    g.render()
    return src


def _chain(src, out):
    g = Graph()
    g.add("src", "read", path=str(src))
    g.add("a", "test_gain", inputs={"image": "src"}, gain=0.5)
    g.add("cc", "colorspace", inputs={"image": "a"}, to="ACEScct")
    g.add("b", "test_gain", inputs={"image": "cc"}, gain=1.25, mix=0.5)
    g.add("out", "write", inputs={"image": "b"}, path=str(out), bit_depth="float")
    return g


def test_streamed_render_equals_whole_frame(tmp_path):
    src = _source(tmp_path)
    whole = _chain(src, tmp_path / "whole.exr").render(stream_pixels=None)
    strips = _chain(src, tmp_path / "strips.exr").render(stream_pixels=0, strip_rows=64)
    assert whole.streamed == [] and set(strips.streamed) == {"src", "a", "cc", "b"}
    np.testing.assert_array_equal(_pixels(tmp_path / "whole.exr"), _pixels(tmp_path / "strips.exr"))


def test_a_use_that_needs_the_whole_image_disables_streaming(tmp_path):
    src = _source(tmp_path)
    g = _chain(src, tmp_path / "o.exr")
    g.add("m", "test_gain", inputs={"image": "src", "mask": "a"})
    g.add("out2", "write", inputs={"image": "m"}, path=str(tmp_path / "o2.exr"))
    assert g.render(stream_pixels=0).streamed == []


def test_failed_streamed_write_keeps_the_old_file(tmp_path, monkeypatch):
    src = _source(tmp_path)
    out = tmp_path / "o.exr"
    out.write_bytes(b"old")
    g = _chain(src, out)
    import engine_helpers  # noqa: F401
    from conftest import TestGain

    calls = {"n": 0}
    original = TestGain.apply

    def failing(self, rgb, p, inputs, ctx, state=None):
        calls["n"] += 1
        if calls["n"] > 3:
            raise RuntimeError("boom")
        return original(self, rgb, p, inputs, ctx, state)

    monkeypatch.setattr(TestGain, "apply", failing)
    try:
        g.render(stream_pixels=0, strip_rows=32)
    except RuntimeError:
        pass
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.exr", "src.exr"]
