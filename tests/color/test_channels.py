"""Per-channel pixel types, data channels and the other parts of multi-part EXRs (issue 12)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import is_data_channel, read_image, write_image
from trinodes.engine import Graph

OIIOTOOL = Path(sys.executable).parent / "oiiotool"
NAMES = ("R", "G", "B", "A", "Z", "CryptoObject00.R", "CryptoObject00.G", "CryptoObject00.B",
         "CryptoObject00.A", "N.x")
TYPES = ["half"] * 4 + ["float"] * 5 + ["half"]


@pytest.fixture(scope="module")
def ctx():
    return ColorContext.from_sources(env={})


def _mixed_exr(path, seed=0):
    """A two-part EXR: half RGBA + float Z + float cryptomatte ids + a half AOV, and a float
    'spec' part with its own attribute."""
    h, w = 5, 7
    rng = np.random.default_rng(seed)
    beauty = oiio.ImageSpec(w, h, len(NAMES), oiio.FLOAT)
    beauty.channelnames = NAMES
    beauty.alpha_channel = 3
    beauty.z_channel = 4
    beauty.channelformats = tuple(oiio.TypeDesc(t) for t in TYPES)
    beauty.attribute("oiio:subimagename", "beauty")
    beauty.attribute("compression", "zip")
    second = oiio.ImageSpec(w, h, 3, oiio.FLOAT)
    second.attribute("oiio:subimagename", "spec")
    second.attribute("studio:note", "keep me")
    px = rng.random((h, w, len(NAMES))).astype(np.float32)
    px[..., :4] = px[..., :4].astype(np.float16)
    px[..., 9] = px[..., 9].astype(np.float16)
    px[..., 4] = rng.uniform(0, 1e4, (h, w)) + np.float32(1 / 3)  # not a half value
    ids = rng.integers(0x00800000, 0x7F000000, (h, w, 4), dtype=np.uint32)
    px[..., 5:9] = ids.view(np.float32)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), (beauty, second)), out.geterror()
    assert out.write_image(px)
    assert out.open(str(path), second, "AppendSubimage")
    spec_px = rng.random((h, w, 3)).astype(np.float32)
    assert out.write_image(spec_px)
    out.close()
    return px, spec_px


def _parts(path):
    inp = oiio.ImageInput.open(str(path))
    parts, index = [], 0
    while inp.seek_subimage(index, 0):
        spec = inp.spec()
        pixels = inp.read_image(index, 0, 0, spec.nchannels, oiio.FLOAT)
        parts.append((oiio.ImageSpec(spec), pixels))
        index += 1
    inp.close()
    return parts


def _types(spec):
    return [str(t) for t in (spec.channelformats or [spec.format] * spec.nchannels)]


def _bits(a):
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


def test_data_channel_names():
    assert [is_data_channel(n) for n in NAMES] == [False] * 4 + [True] * 5 + [False]
    assert is_data_channel("idObject") and is_data_channel("depth.Z")
    assert is_data_channel("P.x", ["P"]) and is_data_channel("mask", ["mask"])
    assert not is_data_channel("Zdepth_is_not") and not is_data_channel("grid")


def _copy(tmp_path, read=(), write=()):
    """Write :func:`_mixed_exr` as ``plate.exr``, render read -> write (with the ``read`` and
    ``write`` parameters) to ``out.exr``; the plate's two parts' pixels and the copy's parts."""
    px, spec_px = _mixed_exr(tmp_path / "plate.exr")
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="plate.exr", **dict(read))
    g.add("out", "write", inputs={"image": "src"}, path="out.exr", **dict(write))
    g.render()
    return px, spec_px, _parts(tmp_path / "out.exr")


def test_read_write_keeps_types_values_and_parts(tmp_path):
    src = tmp_path / "plate.exr"
    px, spec_px, ((spec, out), (spec2, out2)) = _copy(tmp_path, read={"part": "beauty"})
    assert spec.channelnames == NAMES and _types(spec) == TYPES
    assert spec.get_string_attribute("oiio:subimagename") == "beauty"
    assert np.array_equal(_bits(out), _bits(px))                     # every channel, bit for bit
    assert spec2.get_string_attribute("oiio:subimagename") == "spec"
    assert spec2.get_string_attribute("studio:note") == "keep me"
    assert _types(spec2) == ["float"] * 3 and np.array_equal(_bits(out2), _bits(spec_px))
    # the independent reference: oiiotool sees the same two parts and types
    info = subprocess.run([str(OIIOTOOL), "--info", "-v", "-a", str(tmp_path / "out.exr")],
                          capture_output=True, text=True, check=True).stdout
    assert "2 subimages" in info and "Z (float)" in info and "R (half)" in info
    diff = subprocess.run([str(OIIOTOOL), "-a", str(src), "-a", str(tmp_path / "out.exr"),
                           "--diff"], capture_output=True, text=True, check=False)
    assert diff.returncode == 0 and "PASS" in diff.stdout


def test_second_part_read_keeps_its_place(tmp_path):
    px, spec_px, ((spec, out), (spec2, out2)) = _copy(tmp_path, read={"part": "spec"})
    assert spec.get_string_attribute("oiio:subimagename") == "beauty"
    assert _types(spec) == TYPES and np.array_equal(_bits(out), _bits(px))
    assert spec2.get_string_attribute("oiio:subimagename") == "spec"
    assert np.array_equal(_bits(out2), _bits(spec_px))


def test_other_parts_drop(tmp_path):
    *_, parts = _copy(tmp_path, write={"other_parts": "drop"})
    assert len(parts) == 1


def test_explicit_bit_depths(tmp_path):
    px, _ = _mixed_exr(tmp_path / "plate.exr")
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="plate.exr")
    g.add("out", "write", inputs={"image": "src"}, path="out.exr", bit_depth="float",
          aov_bit_depth="float", data_channels=[], other_parts="drop")
    g.render()
    (spec, out), = _parts(tmp_path / "out.exr")
    assert _types(spec) == ["float"] * len(NAMES)
    g.nodes["out"].params.update(bit_depth="half", aov_bit_depth="half")
    g.render()
    (spec, out), = _parts(tmp_path / "out.exr")
    # colour, alpha and the AOV follow the asked depths; Z and the ids are never rounded
    assert _types(spec) == ["half"] * 4 + ["float"] * 5 + ["half"]
    assert np.array_equal(_bits(out[..., 4:9]), _bits(px[..., 4:9]))
    g.nodes["out"].params.update(data_channels=["N"])
    g.nodes["src"].params.update(path="out.exr")
    g.nodes["out"].params.update(path="again.exr", aov_bit_depth="half")
    g.render()
    assert _types(_parts(tmp_path / "again.exr")[0][0])[9] == "half"


def test_unknown_types_get_format_defaults(tmp_path, ctx):
    img = Image(np.zeros((2, 2, 5), np.float32) + 0.3, "ACEScg", ("R", "G", "B", "Z", "N.x"))
    write_image(img, tmp_path / "new.exr", ctx)
    spec = _parts(tmp_path / "new.exr")[0][0]
    assert _types(spec) == ["half", "half", "half", "float", "half"]
    colour_only = Image(np.zeros((2, 2, 4), np.float32) + 0.3, "ACEScg", ("R", "G", "B", "N.x"))
    write_image(colour_only, tmp_path / "colour.tif", ctx)
    assert _parts(tmp_path / "colour.tif")[0][0].format == oiio.UINT16  # half is no TIFF default
    # one pixel type a file: the Z data channel is never rounded, so the TIFF is float
    write_image(read_image(tmp_path / "new.exr", ctx), tmp_path / "copy.tif", ctx)
    assert _parts(tmp_path / "copy.tif")[0][0].format == oiio.FLOAT


def test_a_data_channel_makes_a_one_type_file_float(tmp_path, ctx):
    img = Image(np.zeros((2, 2, 4), np.float32) + 0.3, "ACEScg", ("R", "G", "B", "Z"))
    img.pixels[..., 3] = 123.4
    write_image(img, tmp_path / "z.tif", ctx, bit_depth="uint16")   # uint16 asked for colour
    spec = _parts(tmp_path / "z.tif")[0][0]
    assert spec.format == oiio.FLOAT
    inp = oiio.ImageInput.open(str(tmp_path / "z.tif"))
    try:
        assert inp.read_image(0, 0, 0, 4, oiio.FLOAT)[0, 0, 3] == np.float32(123.4)
    finally:
        inp.close()


def test_other_parts_a_format_cannot_hold_are_reported(tmp_path):
    _mixed_exr(tmp_path / "plate.exr")
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="plate.exr")
    g.add("out", "write", inputs={"image": "src"}, path="out.tif")
    result = g.render()
    assert [w for w in result.warnings if "holds one part" in w] == [
        f"/nodes/out: {tmp_path / 'out.tif'}: TIFF holds one part: the other 1 of "
        f"{tmp_path / 'plate.exr'} are not written (other_parts: drop says so quietly)"]
    g.nodes["out"].params["other_parts"] = "drop"
    assert not [w for w in g.render().warnings if "holds one part" in w]
