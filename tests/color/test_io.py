"""Tests of trinodes.color.io: reading and writing image files with colour management."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import PyOpenColorIO as ocio
import pytest

import trinodes.color.io as tio
from trinodes.color.config import PINNED_CONFIG, ColorContext
from trinodes.color.image import Image
from trinodes.color.io import (
    FORMATS,
    StripReader,
    StripWriter,
    open_strips,
    read_data_image,
    read_image,
    write_image,
)
from trinodes.errors import ColorError, ImageIOError

DATA = Path(__file__).resolve().parents[1] / "data"
SRGB = "sRGB Encoded Rec.709 (sRGB)"


@pytest.fixture(scope="module")
def ctx():
    return ColorContext.from_sources(env={})


@pytest.fixture(scope="module")
def rec709():
    return ColorContext.from_sources(cli="trinodes://rec709", env={})


def _rng(seed=0):
    return np.random.default_rng(seed)


def _write_raw(path, pixels, fmt="float", names=None, alpha=None, attrs=None):
    """Write pixels exactly as given with OIIO (no trinodes involved)."""
    pixels = np.ascontiguousarray(pixels)
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    if names:
        spec.channelnames = names
    if alpha is not None:
        spec.alpha_channel = alpha
    for key, value in (attrs or {}).items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), out.geterror()
    assert out.write_image(pixels), out.geterror()
    out.close()
    return path


def _read_raw(path, fmt=oiio.FLOAT):
    """Pixels as stored (unassociated alpha left alone) and the spec."""
    hint = oiio.ImageSpec()
    hint.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), hint)
    spec = inp.spec()
    px = inp.read_image(0, 0, 0, spec.nchannels, fmt)
    inp.close()
    return px, spec


def _srgb_codes(shape, seed=0, dtype=np.uint8):
    top = np.iinfo(dtype).max
    return _rng(seed).integers(0, top + 1, shape).astype(dtype)


def _smooth(shape):
    """Smooth colour in [0.1, 0.9], kind to lossy codecs."""
    y, x = np.mgrid[0:shape[0], 0:shape[1]] / max(shape)
    return (0.1 + 0.8 * np.dstack([x, y, (x + y) / 2])).astype(np.float32)


def _premultiplied(ctx, shape=(6, 7), seed=0, smooth=False):
    """A premultiplied ACEScg RGBA image from sRGB-encoded colour in [0, 1]."""
    rng = _rng(seed)
    enc = _smooth(shape) if smooth else rng.random(shape + (3,)).astype(np.float32)
    alpha = (_smooth(shape)[..., 0] if smooth else
             rng.uniform(0.05, 1.0, shape).astype(np.float32))
    rgb = ctx.convert(enc, SRGB, "ACEScg") * alpha[..., None]
    return Image(np.dstack([rgb, alpha]), "ACEScg")


def _oiiotool():
    found = shutil.which("oiiotool") or str(Path(sys.executable).with_name("oiiotool"))
    if not os.path.exists(found):
        pytest.skip("oiiotool not found")
    return found


def _no_temp_files(folder):
    return not [p for p in os.listdir(folder) if ".tmp-" in p]


# -- agreement with oiiotool ------------------------------------------------------------------

@pytest.mark.parametrize("source", ["png-rgb", "exr-rgba"])
def test_matches_oiiotool_colorconvert(tmp_path, ctx, source):
    if source == "png-rgb":
        src = _write_raw(tmp_path / "in.png", _srgb_codes((24, 32, 3)), "uint8")
        space = SRGB
    else:
        rng = _rng(1)
        px = rng.uniform(0, 2, (24, 32, 4)).astype(np.float32)
        px[..., 3] = rng.random((24, 32))
        px[:3, :, 3] = 0.0  # transparent rows, some emissive
        px[..., :3] *= px[..., 3:]
        px[0, :5, :3] = 0.5
        src = _write_raw(tmp_path / "in.exr", px)
        space = "ACEScg"
    img = read_image(src, ctx, colorspace=space)
    ours = tmp_path / "ours.exr"
    write_image(img, ours, ctx, colorspace="ACEScct", bit_depth="float")
    ref = tmp_path / "ref.exr"
    subprocess.run([_oiiotool(), "--colorconfig", PINNED_CONFIG, str(src),
                    "--colorconvert:unpremult=1", space, "ACEScct", "-d", "float", "-o", str(ref)],
                   check=True, capture_output=True)
    a, b = _read_raw(ours)[0], _read_raw(ref)[0]
    assert a.shape == b.shape
    assert np.abs(a - b).max() <= 1e-5


# -- bit depths and formats -------------------------------------------------------------------

@pytest.mark.parametrize("ext, bit_depth, atol", [
    (".exr", "half", 2e-3), (".exr", "float", 1e-6),
    (".tif", "uint8", 0.5 / 255 + 1e-6), (".tif", "uint16", 0.5 / 65535 + 1e-6),
    (".tif", "float", 1e-6),
    (".png", "uint8", 0.5 / 255 + 1e-6), (".png", "uint16", 0.5 / 65535 + 1e-6),
    (".dpx", "uint8", 0.5 / 255 + 1e-6), (".dpx", "uint16", 0.5 / 65535 + 1e-6),
    (".dpx", "float", 1e-6),
    (".jpg", "uint8", 0.05),
])
def test_bit_depth_round_trip(tmp_path, ctx, ext, bit_depth, atol):
    enc = _smooth((16, 16)) if ext == ".jpg" else _rng(2).random((8, 9, 3)).astype(np.float32)
    img = Image(ctx.convert(enc, SRGB, "ACEScg"), "ACEScg")
    path = tmp_path / f"out{ext}"
    write_image(img, path, ctx, bit_depth=bit_depth)
    raw, spec = _read_raw(path)
    assert spec.format == tio._BIT_DEPTHS[bit_depth]
    written = ctx.working_space if bit_depth in ("half", "float") else SRGB
    # DPX records only a transfer curve (OIIO reads any linear DPX as linear Rec.709): the
    # trinodes:ColorSpace tag in its user data says which linear space it is.
    back = read_image(path, ctx, to_working=False)
    assert back.colorspace == written
    expected = ctx.convert(img.rgb, "ACEScg", back.colorspace)
    assert np.abs(back.rgb - expected).max() <= atol


def test_default_bit_depths(tmp_path, ctx):
    img = Image(np.full((2, 2, 3), 0.5, np.float32), "ACEScg")
    expected = {".exr": oiio.HALF, ".tif": oiio.UINT16, ".png": oiio.UINT8, ".jpg": oiio.UINT8,
                ".dpx": oiio.UINT16}
    for ext, fmt in expected.items():
        write_image(img, tmp_path / f"d{ext}", ctx)
        assert _read_raw(tmp_path / f"d{ext}")[1].format == fmt, ext
    assert set(FORMATS) >= set(expected) | {".tiff", ".jpeg"}


@pytest.mark.parametrize("ext, dtype", [(".png", np.uint8), (".png", np.uint16),
                                        (".tif", np.uint8), (".tif", np.uint16)])
def test_unassociated_rgba_round_trip_is_exact(tmp_path, ctx, ext, dtype):
    codes = _srgb_codes((16, 16, 4), seed=3, dtype=dtype)
    codes[..., 3] = np.maximum(codes[..., 3], 1)
    codes[0, :4] = 0  # fully transparent pixels with no colour
    fmt = "uint8" if dtype == np.uint8 else "uint16"
    src = _write_raw(tmp_path / f"in{ext}", codes, fmt, attrs={"oiio:UnassociatedAlpha": 1})
    img = read_image(src, ctx)
    assert img.channels == ("R", "G", "B", "A") and img.colorspace == "ACEScg"
    out = tmp_path / f"out{ext}"
    write_image(img, out, ctx, bit_depth=fmt)
    raw, spec = _read_raw(out, oiio.UINT8 if dtype == np.uint8 else oiio.UINT16)
    assert spec.get_int_attribute("oiio:UnassociatedAlpha", 0) == 1
    assert np.array_equal(raw, codes)


def test_unassociated_file_read_premultiplied(tmp_path, ctx):
    codes = np.array([[[255, 255, 255, 128], [255, 0, 0, 0]]], np.uint8)
    src = _write_raw(tmp_path / "a.png", codes, "uint8", attrs={"oiio:UnassociatedAlpha": 1})
    img = read_image(src, ctx, to_working=False)
    np.testing.assert_allclose(img.pixels[0, 0], [128 / 255] * 4, atol=1e-6)
    np.testing.assert_allclose(img.pixels[0, 1], [0, 0, 0, 0])


def test_alpha_kept_through_conversion(tmp_path, ctx):
    img = _premultiplied(ctx)
    path = tmp_path / "rgba.exr"
    write_image(img, path, ctx, colorspace="ACEScct", bit_depth="float")
    raw, spec = _read_raw(path)
    assert spec.channelnames == ("R", "G", "B", "A") and spec.alpha_channel == 3
    assert np.array_equal(raw[..., 3], img.alpha)
    # Stored premultiplied in ACEScct: unpremultiplied, converted, premultiplied again.
    a = img.alpha[..., None]
    expected = ctx.convert(img.rgb / a, "ACEScg", "ACEScct") * a
    np.testing.assert_allclose(raw[..., :3], expected, atol=1e-6)
    back = read_image(path, ctx)
    np.testing.assert_allclose(back.pixels, img.pixels, atol=1e-5)


def test_jpeg_gets_the_image_over_black(tmp_path, ctx):
    img = _premultiplied(ctx, (16, 16), smooth=True)
    path = tmp_path / "flat.jpg"
    write_image(img, path, ctx, colorspace=SRGB)
    back = read_image(path, ctx, to_working=False)
    assert back.channels == ("R", "G", "B")
    over_black = ctx.convert(img.rgb, "ACEScg", SRGB)
    unpremultiplied = ctx.convert(img.rgb / img.alpha[..., None], "ACEScg", SRGB)
    assert np.abs(back.rgb - over_black).max() < 0.05
    assert np.abs(back.rgb - over_black).mean() < np.abs(back.rgb - unpremultiplied).mean() / 5


def test_extra_channels_survive_exr(tmp_path, ctx):
    rng = _rng(4)
    px = rng.random((5, 6, 7)).astype(np.float32)
    names = ("R", "G", "B", "A", "Z", "N.x", "N.y")
    img = Image(px, "ACEScg", names, {"trinodes:graph": '{"nodes": {}}', "Foo": (1.5, 2.5)},
                data_window=(3, 4, 6, 5), display_window=(0, 0, 20, 10))
    path = tmp_path / "aov.exr"
    write_image(img, path, ctx, colorspace="ACEScct", bit_depth="float", compression="piz",
                metadata={"trinodes:graph": json.dumps({"n": 1}), "shot": "sh010", "frame": 12})
    back = read_image(path, ctx)
    assert back.colorspace == "ACEScg"
    assert set(back.channels) == set(names) and back.channels[:4] == ("R", "G", "B", "A")
    for i, name in enumerate(names[3:], start=3):
        assert np.array_equal(back.pixels[..., back.channels.index(name)], px[..., i]), name
    assert back.data_window == (3, 4, 6, 5) and back.display_window == (0, 0, 20, 10)
    assert json.loads(back.metadata["trinodes:graph"]) == {"n": 1}
    assert back.metadata["shot"] == "sh010" and back.metadata["frame"] == 12
    assert back.metadata["Foo"] == (1.5, 2.5)
    assert not any(k.startswith("oiio:") for k in back.metadata)
    spec = _read_raw(path)[1]
    assert spec.get_string_attribute("trinodes:ColorSpace") == "ACEScct"
    assert ctx.map_interop_name(spec.get_string_attribute("oiio:ColorSpace")) == "ACEScct"
    assert spec.get_string_attribute("compression") == "piz"


def test_png_keeps_colour_and_alpha_only(tmp_path, ctx):
    px = _rng(5).random((4, 4, 5)).astype(np.float32)
    img = Image(px, "ACEScg", ("R", "G", "B", "A", "Z"))
    write_image(img, tmp_path / "a.png", ctx)
    assert _read_raw(tmp_path / "a.png")[1].channelnames == ("R", "G", "B", "A")


def test_multi_part_exr(tmp_path, ctx):
    path = str(tmp_path / "parts.exr")
    beauty = oiio.ImageSpec(4, 3, 3, "float")
    beauty.attribute("oiio:subimagename", "beauty")
    depth = oiio.ImageSpec(4, 3, 1, "float")
    depth.channelnames = ("Z",)
    depth.attribute("oiio:subimagename", "depth")
    out = oiio.ImageOutput.create(path)
    assert out.open(path, (beauty, depth))
    out.write_image(np.full((3, 4, 3), 0.25, np.float32))
    assert out.open(path, depth, "AppendSubimage")
    out.write_image(np.full((3, 4, 1), 7.0, np.float32))
    out.close()
    assert read_image(path, ctx).pixels[0, 0].tolist() == [0.25] * 3
    assert read_image(path, ctx, part=0).pixels[0, 0].tolist() == [0.25] * 3
    for part in (1, "depth"):
        img = read_image(path, ctx, part=part)
        assert img.channels == ("R", "G", "B") and img.pixels[0, 0].tolist() == [7.0] * 3
    for part in (2, "specular", -1, True):
        with pytest.raises(ImageIOError, match=r"parts\.exr: no part .*\(parts: 0 \('beauty'\)"):
            read_image(path, ctx, part=part)


# -- atomic writes ----------------------------------------------------------------------------

def test_failed_write_keeps_existing_file(tmp_path, ctx, monkeypatch):
    path = tmp_path / "out.exr"
    first = Image(np.full((8, 4, 3), 0.5, np.float32), "ACEScg")
    write_image(first, path, ctx)
    before = path.read_bytes()

    def half_then_fail(out, y0, y1, pixels):
        out.write_scanlines(y0, (y0 + y1) // 2, 0, pixels[: (y1 - y0) // 2])
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(tio, "_write_block", half_then_fail)
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_image(Image(np.ones((8, 4, 3), np.float32), "ACEScg"), path, ctx)
    assert path.read_bytes() == before
    assert _no_temp_files(tmp_path)


def test_failed_oiio_write_raises_imageioerror(tmp_path, ctx, monkeypatch):
    monkeypatch.setattr(tio, "_write_block", lambda *args: False)
    with pytest.raises(ImageIOError, match="new.png: cannot write pixels"):
        write_image(Image(np.ones((2, 2, 3), np.float32), "ACEScg"), tmp_path / "new.png", ctx)
    assert os.listdir(tmp_path) == []


def test_temp_file_keeps_extension_beside_target(tmp_path, ctx, monkeypatch):
    seen = []

    def spy(out, y0, y1, pixels):
        seen.extend(os.listdir(tmp_path))
        return out.write_scanlines(y0, y1, 0, pixels)

    monkeypatch.setattr(tio, "_write_block", spy)
    write_image(Image(np.ones((2, 2, 3), np.float32), "ACEScg"), tmp_path / "shot.exr", ctx)
    assert len(seen) == 1 and seen[0].startswith(".shot.tmp-") and seen[0].endswith(".exr")
    assert os.listdir(tmp_path) == ["shot.exr"]


def test_missing_folders_are_made_and_a_folder_target_is_refused(tmp_path, ctx):
    write_image(Image(np.ones((2, 2, 3)), "ACEScg"), tmp_path / "no" / "a.exr", ctx)
    assert os.listdir(tmp_path / "no") == ["a.exr"]
    (tmp_path / "folder.exr").mkdir()
    with pytest.raises(ImageIOError, match="is a folder"):
        write_image(Image(np.ones((2, 2, 3)), "ACEScg"), tmp_path / "folder.exr", ctx)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ImageIOError, match="cannot make folder"):
        write_image(Image(np.ones((2, 2, 3)), "ACEScg"), blocker / "a.exr", ctx)


def test_strip_writer(tmp_path, ctx):
    img = _premultiplied(ctx, (10, 5))
    whole, strips = tmp_path / "whole.exr", tmp_path / "strips.exr"
    write_image(img, whole, ctx, bit_depth="float")
    with StripWriter(strips, ctx, 5, 10, img.channels, bit_depth="float") as writer:
        for y in range(0, 10, 4):
            writer.write(Image(img.pixels[y:y + 4], "ACEScg"))
        assert writer.rows_written == 10
    assert np.array_equal(_read_raw(whole)[0], _read_raw(strips)[0])


def test_strip_writer_incomplete_or_mismatched(tmp_path, ctx):
    path = tmp_path / "s.exr"
    with pytest.raises(ImageIOError, match="only 3 of 10 rows written"):
        with StripWriter(path, ctx, 5, 10) as writer:
            writer.write(Image(np.zeros((3, 5, 3)), "ACEScg"))
    with pytest.raises(ImageIOError, match="does not match"):
        with StripWriter(path, ctx, 5, 10) as writer:
            writer.write(Image(np.zeros((3, 6, 3)), "ACEScg"))
    with pytest.raises(ImageIOError, match="past row 10"):
        with StripWriter(path, ctx, 5, 10) as writer:
            writer.write(Image(np.zeros((11, 5, 3)), "ACEScg"))
    assert os.listdir(tmp_path) == []


# -- errors -----------------------------------------------------------------------------------

def test_missing_file(tmp_path, ctx):
    with pytest.raises(ImageIOError, match=r"nope\.exr: no such image file"):
        read_image(tmp_path / "nope.exr", ctx)


@pytest.mark.parametrize("keep", [3000, 0.6])
def test_corrupt_png(tmp_path, ctx, keep):
    data = (DATA / "coffee.png").read_bytes()
    size = keep if isinstance(keep, int) else int(len(data) * keep)
    (tmp_path / "bad.png").write_bytes(data[:size])
    with pytest.raises(ImageIOError, match=r"bad\.png: cannot read"):
        read_image(tmp_path / "bad.png", ctx)


def test_not_an_image(tmp_path, ctx):
    (tmp_path / "x.exr").write_text("hello")
    with pytest.raises(ImageIOError, match=r"x\.exr: cannot read image"):
        read_image(tmp_path / "x.exr", ctx)


def test_unknown_colour_space(tmp_path, ctx):
    with pytest.raises(ColorError, match="colorspace: unknown colour space 'sRGBB'"):
        read_image(DATA / "coffee.png", ctx, colorspace="sRGBB")
    with pytest.raises(ColorError, match="unknown colour space 'nope'"):
        write_image(Image(np.ones((2, 2, 3)), "ACEScg"), tmp_path / "a.exr", ctx, colorspace="nope")
    with pytest.raises(ColorError, match="unknown colour space 'bogus'"):
        write_image(Image(np.ones((2, 2, 3)), "bogus"), tmp_path / "a.exr", ctx)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("name, options, message", [
    ("a.bmp", {}, r"cannot write '\.bmp' files"),
    ("a", {}, "cannot write 'no extension' files"),
    ("a.png", {"bit_depth": "half"}, "PNG cannot store half"),
    ("a.jpg", {"bit_depth": "uint16"}, "JPEG cannot store uint16"),
    ("a.exr", {"bit_depth": "uint8"}, "OpenEXR cannot store uint8"),
    ("a.exr", {"bit_depth": "int12"}, "unknown bit depth 'int12'"),
    ("a.exr", {"compression": "gzip"}, "unknown OpenEXR compression 'gzip'"),
    ("a.png", {"compression": "zip"}, "PNG takes no compression"),
    ("a.exr", {"metadata": {"bad": {"x": 1}}}, "metadata 'bad': unsupported value"),
])
def test_write_errors(tmp_path, ctx, name, options, message):
    with pytest.raises(ImageIOError, match=message):
        write_image(Image(np.ones((2, 2, 3)), "ACEScg"), tmp_path / name, ctx, **options)
    assert os.listdir(tmp_path) == []


def test_compressions(tmp_path, ctx):
    img = Image(_rng(6).random((4, 4, 3)).astype(np.float32), "ACEScg")
    for name, compression in [("a.exr", "dwaa:45"), ("b.tif", "lzw"), ("c.exr", "none")]:
        write_image(img, tmp_path / name, ctx, compression=compression)
        assert read_image(tmp_path / name, ctx).size == (4, 4)


# -- reading formats, grey, auto colour space -------------------------------------------------

@pytest.mark.parametrize("name", ["oranges.jpg", "coffee.png"])
def test_read_shipped_photos(ctx, name):
    img = read_image(DATA / name, ctx)
    raw = _read_raw(DATA / name)[0]
    assert img.colorspace == "ACEScg" and img.pixels.dtype == np.float32
    assert img.pixels.shape == raw.shape
    np.testing.assert_allclose(img.rgb, ctx.convert(raw, SRGB, "ACEScg"), atol=1e-6)


def test_read_tiff_and_dpx(tmp_path, ctx):
    codes = _srgb_codes((6, 5, 3), seed=7, dtype=np.uint16)
    tif = _write_raw(tmp_path / "a.tif", codes, "uint16")
    img = read_image(tif, ctx, to_working=False)
    assert img.colorspace == SRGB
    np.testing.assert_allclose(img.rgb, codes / 65535.0, atol=1e-6)
    values = (np.arange(90).reshape(6, 5, 3) / 89.0).astype(np.float32)
    dpx = _write_raw(tmp_path / "a.dpx", values, "uint16", attrs={"oiio:BitsPerSample": 10})
    img = read_image(dpx, ctx, to_working=False)
    assert img.colorspace == SRGB and img.channels == ("R", "G", "B")
    np.testing.assert_allclose(img.rgb, values, atol=1.0 / 1023)


@pytest.mark.parametrize("names, alpha, channels", [
    (("Y",), None, ("R", "G", "B")),
    (("Y", "A"), 1, ("R", "G", "B", "A")),
])
def test_grey_becomes_rgb(tmp_path, ctx, names, alpha, channels):
    codes = _srgb_codes((4, 5, len(names)), seed=8)
    codes[..., -1] = np.maximum(codes[..., -1], 1)
    path = _write_raw(tmp_path / "grey.png", codes, "uint8", names, alpha,
                      {"oiio:UnassociatedAlpha": 1})
    img = read_image(path, ctx, to_working=False)
    assert img.channels == channels
    assert np.array_equal(img.pixels[..., 0], img.pixels[..., 1])
    assert np.array_equal(img.pixels[..., 0], img.pixels[..., 2])
    grey = codes[..., 0] / 255.0 * (codes[..., 1] / 255.0 if alpha else 1.0)
    np.testing.assert_allclose(img.pixels[..., 0], grey, atol=1e-6)
    data = read_data_image(path)
    assert data.channels == channels and data.colorspace == "Raw"


def test_auto_colour_space_defaults(tmp_path, ctx):
    _write_raw(tmp_path / "f.exr", np.zeros((2, 2, 3), np.float32))
    _write_raw(tmp_path / "h.tif", np.zeros((2, 2, 3), np.float32), "half")
    _write_raw(tmp_path / "i.tif", np.zeros((2, 2, 3), np.uint8), "uint8")
    for name, space in [("f.exr", "ACEScg"), ("h.tif", "ACEScg"), ("i.tif", SRGB)]:
        assert read_image(tmp_path / name, ctx, to_working=False).colorspace == space, name


def test_auto_colour_space_file_rules(tmp_path, rec709):
    rgb = np.full((2, 2, 3), 0.5, np.float32)
    ruled = _write_raw(tmp_path / "plate_acescg.exr", rgb)
    img = read_image(ruled, rec709)
    assert img.colorspace == "Linear Rec.709 (sRGB)"
    np.testing.assert_allclose(img.rgb, rec709.convert(rgb, "ACEScg", "scene_linear"), atol=1e-6)
    assert read_image(ruled, rec709, to_working=False).colorspace == "ACEScg"
    # A file's own tag wins over the rules.
    tagged = _write_raw(tmp_path / "tagged_acescg.exr", rgb,
                        attrs={"oiio:ColorSpace": "lin_rec2020_scene"})
    assert read_image(tagged, rec709, to_working=False).colorspace == "Linear Rec.2020"


def test_unknown_tag_warns_and_falls_back(tmp_path, rec709):
    # The Rec.709 config has no gamma 1.8 space.
    path = _write_raw(tmp_path / "g.exr", np.zeros((2, 2, 3), np.float32),
                      attrs={"oiio:ColorSpace": "g18_rec709_scene"})
    with pytest.warns(UserWarning, match="'g18_rec709_scene' is not in config trinodes://rec709"):
        img = read_image(path, rec709, to_working=False)
    assert img.colorspace == "Linear Rec.709 (sRGB)"


def test_tags_that_disagree_warn(tmp_path, ctx):
    # trinodes:ColorSpace wins over oiio:ColorSpace, and one warning says so
    img = Image(np.full((2, 2, 3), 0.18, np.float32), "ACEScg")
    write_image(img, tmp_path / "log.png", ctx, colorspace="ACEScct")  # PNG can't record ACEScct
    messages = []
    back = read_image(tmp_path / "log.png", ctx, warn=messages.append)
    assert messages == [f"{tmp_path / 'log.png'}: trinodes:ColorSpace 'ACEScct' and "
                        "oiio:ColorSpace 'srgb_rec709_scene' disagree; using trinodes:ColorSpace "
                        "'ACEScct'"]
    np.testing.assert_allclose(back.rgb, img.rgb, rtol=0.03)  # an 8-bit ACEScct code is ~5%
    with pytest.warns(tio.ImageWarning, match="disagree; using trinodes:ColorSpace 'ACEScct'"):
        assert read_image(tmp_path / "log.png", ctx, to_working=False).colorspace == "ACEScct"
    # a file trinodes wrote: its oiio:ColorSpace is only what the format could hold
    write_image(img, tmp_path / "ours.png", ctx, colorspace="ACEScct",
                metadata={"Software": "trinodes 0.1.0"})
    messages = []
    assert read_image(tmp_path / "ours.png", ctx, to_working=False,
                      warn=messages.append).colorspace == "ACEScct"
    assert messages == []


@pytest.mark.parametrize("config", ["pinned", "rec709"])
def test_written_colour_space_is_read_back(tmp_path, ctx, rec709, config):
    context = {"pinned": ctx, "rec709": rec709}[config]
    rgb = _rng(9).random((3, 3, 3)).astype(np.float32)
    img = Image(rgb, context.working_space)
    for i, space in enumerate(context.config.getColorSpaceNames(ocio.SEARCH_REFERENCE_SPACE_SCENE,
                                                                ocio.COLORSPACE_ALL)):
        path = tmp_path / f"{config}{i}.exr"
        write_image(img, path, context, colorspace=space, bit_depth="float")
        back = read_image(path, context, to_working=False)
        assert back.colorspace == space
        if not context.is_data(space):
            expected = context.convert(rgb, context.working_space, space)
            np.testing.assert_allclose(back.rgb, expected, atol=1e-6)


def test_data_images(tmp_path, ctx, rec709):
    px = _rng(10).uniform(-1, 3, (4, 4, 3)).astype(np.float32)
    path = _write_raw(tmp_path / "normals.exr", px)
    img = read_data_image(path, ctx=rec709)
    assert img.colorspace == "Raw" and np.array_equal(img.pixels, px)
    # A data image keeps its data space by default, and is never converted.
    write_image(img, tmp_path / "copy.exr", rec709, bit_depth="float")
    back = read_image(tmp_path / "copy.exr", rec709)
    assert back.colorspace == "Raw" and np.array_equal(back.pixels, px)
    assert read_image(path, ctx, colorspace="Raw").colorspace == "Raw"
    assert read_data_image(DATA / "coffee.png").colorspace == "Raw"


def test_linear_rec709_working_space(tmp_path, rec709):
    img = read_image(DATA / "coffee.png", rec709)
    assert img.colorspace == "Linear Rec.709 (sRGB)"
    write_image(img, tmp_path / "c.png", rec709)
    assert np.array_equal(_read_raw(tmp_path / "c.png", oiio.UINT8)[0],
                          _read_raw(DATA / "coffee.png", oiio.UINT8)[0])


# -- strips -----------------------------------------------------------------------------------

def test_strip_reader_matches_read_image(ctx):
    whole = read_image(DATA / "coffee.png", ctx)
    with open_strips(DATA / "coffee.png", ctx, rows=150) as reader:
        assert (reader.width, reader.height, reader.channels) == (600, 400, ("R", "G", "B"))
        assert reader.source_colorspace == SRGB and reader.colorspace == "ACEScg"
        strips = list(reader)
        middle = reader.read(100, 20)
    assert [s.data_window for s in strips] == [(0, 0, 600, 150), (0, 150, 600, 150),
                                               (0, 300, 600, 100)]
    assert np.array_equal(np.concatenate([s.pixels for s in strips]), whole.pixels)
    assert np.array_equal(middle.pixels, whole.pixels[100:120])
    with pytest.raises(ImageIOError, match="reader is closed"):
        reader.read()


def test_strip_reader_with_data_window(tmp_path, ctx):
    img = Image(_rng(11).random((5, 6, 4)).astype(np.float32), "ACEScg",
                data_window=(3, 4, 6, 5), display_window=(0, 0, 20, 10))
    write_image(img, tmp_path / "dw.exr", ctx, bit_depth="float")
    with StripReader(tmp_path / "dw.exr", ctx, rows=2) as reader:
        strips = list(reader)
    assert [s.data_window for s in strips] == [(3, 4, 6, 2), (3, 6, 6, 2), (3, 8, 6, 1)]
    assert all(s.display_window == (0, 0, 20, 10) for s in strips)
    np.testing.assert_allclose(np.concatenate([s.pixels for s in strips]), img.pixels, atol=1e-6)


def test_part_of_single_part_file(ctx):
    assert read_image(DATA / "coffee.png", ctx, part=0).size == (600, 400)
    with pytest.raises(ImageIOError, match=r"no part 1 \(parts: 0\)"):
        read_image(DATA / "coffee.png", ctx, part=1)


def test_strip_reader_bounds_and_context(ctx):
    with StripReader(DATA / "coffee.png", ctx) as reader:
        with pytest.raises(ImageIOError, match="outside the image"):
            reader.read(400, 10)
    with pytest.raises(ValueError):
        StripReader(DATA / "coffee.png")
