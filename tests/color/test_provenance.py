"""Colour-space tags in every format and the provenance every output records (issue 12)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import PyOpenColorIO as ocio
import pytest
from image_files import write_image as write_file

import trinodes
from trinodes.cli import main
from trinodes.color import tags
from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import read_image, write_image
from trinodes.color.provenance import render_time

OIIOTOOL = Path(sys.executable).parent / "oiiotool"
# format -> (bit depth, tolerance of an ACEScct round trip in ACEScg)
ROUND_TRIP = {".png": ("uint8", 0.03), ".tif": ("uint16", 2e-4), ".dpx": ("uint16", 2e-4),
              ".jpg": ("uint8", 0.08), ".exr": ("half", 2e-3)}


@pytest.fixture(scope="module")
def ctx():
    return ColorContext.from_sources(env={})


def _spec(path):
    inp = oiio.ImageInput.open(str(path))
    spec = oiio.ImageSpec(inp.spec())
    inp.close()
    return spec


def _smooth(h=16, w=16):
    y, x = np.mgrid[0:h, 0:w] / max(h, w)
    return np.stack([0.1 + 0.5 * x, 0.2 + 0.3 * y, 0.15 + 0.2 * x * y], -1).astype(np.float32)


@pytest.mark.parametrize("ext", sorted(ROUND_TRIP))
def test_acescct_reads_back_as_acescct(tmp_path, ctx, ext):
    bit_depth, tol = ROUND_TRIP[ext]
    img = Image(_smooth(), "ACEScg")
    path = tmp_path / f"log{ext}"
    write_image(img, path, ctx, colorspace="ACEScct", bit_depth=bit_depth,
                metadata={"Software": "trinodes test"})
    assert tags.unpack(_spec(path))["trinodes:ColorSpace"] == "ACEScct"
    messages = []
    back = read_image(path, ctx, to_working=False, warn=messages.append)
    assert back.colorspace == "ACEScct" and messages == []
    np.testing.assert_allclose(read_image(path, ctx).rgb, img.rgb, atol=tol)


def test_srgb_files_keep_oiio_colour_space(tmp_path, ctx):
    img = Image(_smooth(), "ACEScg")
    for ext in (".png", ".tif", ".jpg", ".dpx"):
        write_image(img, tmp_path / f"s{ext}", ctx)   # integer default: sRGB
        spec = _spec(tmp_path / f"s{ext}")
        assert ctx.map_interop_name(spec.get_string_attribute("oiio:ColorSpace")) == \
            "sRGB Encoded Rec.709 (sRGB)", ext
        assert tags.unpack(spec)["trinodes:ColorSpace"] == "sRGB Encoded Rec.709 (sRGB)"


def test_large_dpx_user_data_moves_the_pixels(tmp_path, ctx):
    img = Image(_smooth(), "ACEScg")
    path = tmp_path / "big.dpx"
    note = "x" * 20000                      # more than the space OIIO leaves before the pixels
    write_image(img, path, ctx, colorspace="ACEScct", bit_depth="uint16",
                metadata={"trinodes:note": note})
    assert tags.unpack(_spec(path))["trinodes:note"] == note
    small = tmp_path / "small.dpx"
    write_image(img, small, ctx, colorspace="ACEScct", bit_depth="uint16")
    diff = subprocess.run([str(OIIOTOOL), str(path), str(small), "--diff"], capture_output=True,
                          text=True, check=False)
    assert diff.returncode == 0, diff.stdout


def _render(tmp_path, ext, env_epoch, monkeypatch, extra=()):
    graph = tmp_path / "g.json"
    src = tmp_path / "in.png"
    buf = oiio.ImageBuf(oiio.ImageSpec(8, 6, 3, "uint8"))
    buf.set_pixels(oiio.ROI(), _smooth(6, 8))
    buf.specmod().attribute("photoshop:ICCProfile", "sRGB IEC61966-2.1")
    buf.specmod().attribute("DateTime", "2013:01:01 00:00:00")
    buf.specmod().attribute("Software", "Photoshop")
    buf.specmod().attribute("Artist", "Vincent")
    assert buf.write(str(src))
    graph.write_text(json.dumps({"trinodes_graph": 1,
                                 "color": {"context": {"SEQ": "sq01"}},
                                 "nodes": {
        "src": {"op": "read", "params": {"path": "in.png"}},
        "out": {"op": "write", "inputs": {"image": "src"},
                "params": {"path": f"out{ext}", "colorspace": "ACEScg",
                           "bit_depth": "float"}}}}))
    monkeypatch.setenv("SOURCE_DATE_EPOCH", env_epoch)
    assert main(["render", str(graph), "--quiet", "--ocio", "ocio://default",
                 "--ocio-context", "SHOT=sh010", "--set", "out.compression=zip"
                 if ext in (".exr", ".tif") else "out.bit_depth=float", *extra]) == 0
    return tmp_path / f"out{ext}"


@pytest.mark.parametrize("ext", [".exr", ".tif", ".dpx"])  # PNG: the test below
def test_provenance_in_every_output(tmp_path, ext, monkeypatch):
    out = _render(tmp_path, ext, "1700000000", monkeypatch)
    spec = _spec(out)
    ours = tags.unpack(spec)
    resolved = ocio.ResolveConfigPath("ocio://default")
    config = ocio.Config.CreateFromFile(resolved)
    assert ours["trinodes:config"] == resolved != "ocio://default"
    assert ours["trinodes:configName"] == config.getName()
    assert ours["trinodes:configCacheID"]
    assert ours["trinodes:workingSpace"] == config.getCanonicalName("scene_linear")
    assert json.loads(ours["trinodes:context"]) == {"SEQ": "sq01", "SHOT": "sh010"}
    assert ours["trinodes:version"] == trinodes.__version__
    assert ours["trinodes:ocioVersion"] == ocio.__version__
    assert ours["trinodes:oiioVersion"] == oiio.__version__
    graph = json.loads(ours["trinodes:graph"])
    assert graph["nodes"]["out"]["params"]["compression" if ext in (".exr", ".tif")
                                          else "bit_depth"] in ("zip", "float")
    assert ours["trinodes:ColorSpace"] == config.getCanonicalName("ACEScg")
    assert spec.get_string_attribute("DateTime") == "2023:11:14 22:13:20"
    assert spec.get_string_attribute("Software") == f"trinodes {trinodes.__version__}"
    if ext != ".dpx":                                      # DPX has no Artist field
        assert spec.get_string_attribute("Artist") == "Vincent"
    assert not spec.getattribute("photoshop:ICCProfile")   # the colour space changed


def test_cli_reports_disagreeing_tags_once_as_a_trinodes_warning(tmp_path, capsys):
    buf = oiio.ImageBuf(oiio.ImageSpec(4, 4, 3, "uint8"))
    buf.set_pixels(oiio.ROI(), _smooth(4, 4))
    buf.specmod().attribute("trinodes:ColorSpace", "ACEScct")
    buf.specmod().attribute("Software", "another tool")
    assert buf.write(str(tmp_path / "in.png"))
    graph = tmp_path / "g.json"
    graph.write_text(json.dumps({"trinodes_graph": 1, "nodes": {
        "src": {"op": "read", "params": {"path": "in.png"}},
        "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": "out.exr"}}}}))
    assert main(["render", str(graph), "--log-level", "warning"]) == 0  # --quiet: errors only
    err = capsys.readouterr().err.splitlines()
    assert err == [f"warning: /nodes/src: {tmp_path / 'in.png'}: trinodes:ColorSpace 'ACEScct' "
                   "and oiio:ColorSpace 'srgb_rec709_scene' disagree; using trinodes:ColorSpace "
                   "'ACEScct'"]


@pytest.mark.parametrize("ext, depth", [(".png", "uint16"), (".jpg", "uint8")])
def test_provenance_in_png_jpeg_and_frames(tmp_path, monkeypatch, ext, depth):
    graph = tmp_path / "g.json"
    write_file(tmp_path / "in.png", _smooth(4, 4), fmt="uint8")
    graph.write_text(json.dumps({"trinodes_graph": 1, "nodes": {
        "src": {"op": "read", "params": {"path": "in.png"}},
        "out": {"op": "write", "inputs": {"image": "src"},
                "params": {"path": f"out.####{ext}", "bit_depth": depth}}}}))
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")
    g = trinodes.Graph.load(graph)
    g.render(frame=1001)
    spec = _spec(tmp_path / f"out.1001{ext}")
    ours = tags.unpack(spec)
    assert int(ours["trinodes:frame"]) == 1001
    assert ours["trinodes:config"] == "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4"
    assert ours["trinodes:configName"] and ours["trinodes:configCacheID"]
    assert ours["trinodes:workingSpace"] == "ACEScg"
    assert ours["trinodes:version"] == trinodes.__version__
    assert ours["trinodes:ocioVersion"] == ocio.__version__
    assert ours["trinodes:oiioVersion"] == oiio.__version__
    assert json.loads(ours["trinodes:graph"])["nodes"]["out"]["params"]["bit_depth"] == depth
    assert json.loads(ours["trinodes:context"]) == {}
    assert spec.get_string_attribute("DateTime") == "1970:01:01 00:00:00"
    assert spec.get_string_attribute("Software") == f"trinodes {trinodes.__version__}"


@pytest.mark.parametrize("ext", [".exr", ".tif", ".dpx"])
def test_reproducible_renders_are_byte_identical(tmp_path, ext, monkeypatch):
    first = _render(tmp_path, ext, "1700000000", monkeypatch).read_bytes()
    again = _render(tmp_path, ext, "1700000000", monkeypatch).read_bytes()
    assert first == again
    later = _render(tmp_path, ext, "1800000000", monkeypatch).read_bytes()
    assert later != first


def test_render_time_without_epoch():
    assert render_time({}) != render_time({"SOURCE_DATE_EPOCH": "0"})
    assert render_time({"SOURCE_DATE_EPOCH": "0"}) == "1970:01:01 00:00:00"


def test_verbose_prints_config_and_context(tmp_path, monkeypatch, capsys):
    _render(tmp_path, ".exr", "0", monkeypatch)
    capsys.readouterr()
    assert main(["render", str(tmp_path / "g.json"), "--verbose", "--ocio-context",
                 "SHOT=sh020"]) == 0
    err = capsys.readouterr().err
    assert "config ocio://cg-config" in err and "SEQ=sq01, SHOT=sh020" in err


def test_a_graph_too_big_for_jpeg_exif_is_left_out(tmp_path, ctx):
    path = tmp_path / "big.jpg"
    write_image(Image(_smooth(), "ACEScg"), path, ctx, metadata={"trinodes:graph": "x" * 70000})
    ours = tags.unpack(_spec(path))
    assert "trinodes:graph" not in ours and ours["trinodes:graphOmitted"].startswith("70000")
    assert ours["trinodes:ColorSpace"] == "sRGB Encoded Rec.709 (sRGB)"
    read_image(path, ctx)                                   # still a valid JPEG


@pytest.mark.parametrize("bit_depth", ["float", "uint16"])
def test_linear_dpx_we_wrote_reads_back_without_a_tag_warning(tmp_path, ctx, bit_depth):
    # DPX holds a transfer curve, no primaries: OIIO reads its ACEScg file as linear Rec.709;
    # trinodes:ColorSpace (its user data) says which linear space it is, with no warning
    img = Image(_smooth(), "ACEScg")
    path = tmp_path / "lin.dpx"
    write_image(img, path, ctx, colorspace="ACEScg", bit_depth=bit_depth)  # no Software
    assert _spec(path).get_string_attribute("oiio:ColorSpace") == "lin_rec709_scene"
    messages = []
    back = read_image(path, ctx, to_working=False, warn=messages.append)
    assert back.colorspace == "ACEScg" and messages == []
    np.testing.assert_allclose(back.rgb, img.rgb, atol=1e-6 if bit_depth == "float" else 1e-4)


def test_dpx_tags_that_do_disagree_still_warn(tmp_path, ctx):
    path = tmp_path / "lin.dpx"
    write_image(Image(_smooth(), "Linear Rec.709 (sRGB)"), path, ctx, bit_depth="float",
                colorspace="Linear Rec.709 (sRGB)")
    data = path.read_bytes()
    old = b'"trinodes:ColorSpace": "Linear Rec.709 (sRGB)"'
    new = b'"trinodes:ColorSpace": "ACEScct"'
    assert old in data
    path.write_bytes(data.replace(old, new.ljust(len(old))))  # a log space in a linear DPX
    messages = []
    assert read_image(path, ctx, to_working=False, warn=messages.append).colorspace == "ACEScct"
    assert len(messages) == 1 and "disagree" in messages[0]
