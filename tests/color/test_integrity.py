"""Truncated and corrupt input files: refused by render (any decode error) and by validate
(the cheap checks of trinodes.color.integrity), never a half-written output (issue 12)."""

from __future__ import annotations

import json

import numpy as np
import OpenImageIO as oiio
import pytest
from image_files import write_image as write_file

from trinodes.cli import main
from trinodes.color.integrity import truncation

FORMATS = {"jpg": "uint8", "png": "uint8", "tif": "uint16", "dpx": "uint16", "exr": "half"}
CHEAP = set(FORMATS)  # validate's cheap checks cover every format written


def _write(path, fmt):
    write_file(path, np.random.default_rng(1).random((48, 64, 3)), fmt=fmt)
    return path


def _truncated(tmp_path, ext):
    full = _write(tmp_path / f"full.{ext}", FORMATS[ext])
    cut = tmp_path / f"cut.{ext}"
    data = full.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    return full, cut


def _graph(tmp_path, src, out="out.exr"):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"trinodes_graph": 1, "nodes": {
        "src": {"op": "read", "params": {"path": src}},
        "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": out}}}}))
    return path


@pytest.mark.parametrize("ext", sorted(FORMATS))
def test_cheap_checks(tmp_path, ext):
    full, cut = _truncated(tmp_path, ext)
    assert truncation(full) is None
    found = truncation(cut)
    assert (found is not None) == (ext in CHEAP), found
    if found:
        assert "truncated" in found


@pytest.mark.parametrize("ext", sorted(FORMATS))
def test_truncated_input_is_exit_2_and_leaves_outputs(tmp_path, ext, capsys):
    _, cut = _truncated(tmp_path, ext)
    graph = _graph(tmp_path, cut.name)
    out = tmp_path / "out.exr"
    out.write_bytes(b"an earlier render")
    assert main(["render", str(graph), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cut.{ext}" in err and "Traceback" not in err
    assert out.read_bytes() == b"an earlier render"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"full.{ext}", f"cut.{ext}", "g.json", "out.exr"])           # no temporary file left
    if ext in CHEAP:
        assert main(["validate", str(graph)]) == 2
        err = capsys.readouterr().err
        assert "/nodes/src/params/path" in err and "truncated" in err and f"cut.{ext}" in err


@pytest.mark.parametrize("ext", sorted(FORMATS))
def test_intact_input_validates_and_renders(tmp_path, ext):
    full, _ = _truncated(tmp_path, ext)
    graph = _graph(tmp_path, full.name)
    assert main(["validate", str(graph)]) == 0
    assert main(["render", str(graph), "--quiet"]) == 0


def test_truncated_jpeg_streamed_is_refused(tmp_path):
    # the strip reader checks OIIO's error state after every strip too
    from trinodes.color.config import ColorContext
    from trinodes.color.io import StripReader, read_image
    from trinodes.errors import ImageIOError

    _, cut = _truncated(tmp_path, "jpg")
    ctx = ColorContext.from_sources(env={})
    with pytest.raises(ImageIOError, match=r"cut\.jpg: cannot read pixels: .*Premature end"):
        with StripReader(cut, ctx, rows=8) as reader:
            list(reader)
    with pytest.raises(ImageIOError, match=r"cut\.jpg: cannot read pixels: .*Premature end"):
        read_image(cut, ctx)


def test_exr_tail_cut_inside_last_chunk(tmp_path):
    full = _write(tmp_path / "f.exr", "half")
    cut = tmp_path / "c.exr"
    cut.write_bytes(full.read_bytes()[:-10])
    assert "last chunk" in truncation(cut)


@pytest.mark.parametrize("ext, options", [
    ("exr", {"compression": "piz"}), ("exr", {"compression": "dwaa:45"}),
    ("exr", {"compression": "none"}), ("exr", {"tile": (16, 16)}),
    ("tif", {"tile": (16, 16)}), ("tif", {"compression": "lzw"})])
def test_no_false_alarm_on_intact_layouts(tmp_path, ext, options):
    spec = oiio.ImageSpec(64, 48, 3, "half" if ext == "exr" else "uint16")
    if "tile" in options:
        spec.tile_width, spec.tile_height = options["tile"]
    if "compression" in options:
        spec.attribute("compression", options["compression"])
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(), np.random.default_rng(2).random((48, 64, 3)).astype(np.float32))
    path = tmp_path / f"ok.{ext}"
    assert buf.write(str(path)), buf.geterror()
    assert truncation(path) is None
    data = path.read_bytes()
    (tmp_path / f"cut.{ext}").write_bytes(data[: len(data) // 2])
    if "tile" not in options or ext == "tif":      # single-part tiled EXR: no cheap count
        assert truncation(tmp_path / f"cut.{ext}") is not None


def test_multi_part_exr(tmp_path):
    path = str(tmp_path / "parts.exr")
    a, b = oiio.ImageSpec(32, 16, 3, "half"), oiio.ImageSpec(32, 16, 1, "float")
    a.attribute("oiio:subimagename", "a")
    b.attribute("oiio:subimagename", "b")
    out = oiio.ImageOutput.create(path)
    assert out.open(path, (a, b))
    out.write_image(np.zeros((16, 32, 3), np.float32))
    assert out.open(path, b, "AppendSubimage")
    out.write_image(np.ones((16, 32, 1), np.float32))
    out.close()
    assert truncation(path) is None
    data = open(path, "rb").read()
    (tmp_path / "cut.exr").write_bytes(data[:-20])
    assert truncation(tmp_path / "cut.exr") is not None


def test_fit_refuses_a_truncated_jpeg(tmp_path, capsys):
    _, cut = _truncated(tmp_path, "jpg")
    assert main(["fit", str(cut), "-o", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err
    assert "cut.jpg" in err and ("truncated JPEG" in err or "Premature end" in err)
    assert not (tmp_path / "s.json").exists()
