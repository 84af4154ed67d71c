"""Tests of the ``display`` node: the show's output transform, as ``oiiotool --ociodisplay``."""

import os
import subprocess
import sys

import numpy as np
import pytest

from trinodes.color.config import ColorContext
from trinodes.engine import Graph
from trinodes.errors import ValidationError

from image_files import read_image, write_image

OIIOTOOL = os.path.join(os.path.dirname(sys.executable), "oiiotool")
PINNED = "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4"
STUDIO = "ocio://studio-config-latest"


def _plate(tmp_path):
    """An ACEScg float plate with values from 0 to 16 (scene-linear HDR)."""
    rng = np.random.default_rng(7)
    pixels = (rng.uniform(0.0, 1.0, (24, 32, 3)) ** 3 * 16.0).astype(np.float32)
    pixels[0, :8] = [0.18, 0.18, 0.18]
    return write_image(tmp_path / "plate.exr", pixels), pixels


def _graph(path, config, **params):
    g = Graph(color={"config": config, "working_space": "ACEScg"})
    g.add("src", "read", path=path, colorspace="ACEScg")
    g.add("view", "display", inputs={"image": "src"}, **params)
    return g


@pytest.mark.parametrize("config", [PINNED, STUDIO])
def test_matches_oiiotool_ociodisplay(tmp_path, config):
    path, _ = _plate(tmp_path)
    g = _graph(path, config)
    ours = g.evaluate("view")
    ctx = ColorContext.from_sources(cli=config, env={})
    display, view = ctx.default_display_view()
    out = tmp_path / "oiio.png"
    subprocess.run([OIIOTOOL, "--colorconfig", config, path, "--iscolorspace", "ACEScg", "--ociodisplay", display, view,
                    "-d", "uint8", "-o", str(out)], check=True, capture_output=True)
    theirs = read_image(out) * 255.0
    codes = np.clip(np.round(ours.rgb * 255.0), 0, 255)
    assert np.abs(codes - np.round(theirs)).max() <= 1.0
    assert ours.colorspace == ctx.display_space(display, view)


def test_view_changes_output_and_key(tmp_path):
    path, _ = _plate(tmp_path)
    a = _graph(path, PINNED)
    b = _graph(path, PINNED, view="Un-tone-mapped")
    assert not np.array_equal(a.evaluate("view").rgb, b.evaluate("view").rgb)
    assert a.render(targets=["view"]).keys["view"] != b.render(targets=["view"]).keys["view"]


def test_unknown_display_and_view_are_validation_errors(tmp_path):
    path, _ = _plate(tmp_path)
    with pytest.raises(ValidationError, match=r"/nodes/view/params/display: unknown display"):
        _graph(path, PINNED, display="sRGB").check()
    with pytest.raises(ValidationError, match=r"/nodes/view/params/view: unknown view "
                                              r"'ACES 1.0'.*did you mean"):
        _graph(path, PINNED, view="ACES 1.0").check()


def _write_graph(tmp_path, path, config, **write):
    g = Graph(color={"config": config, "working_space": "ACEScg"})
    g.add("src", "read", path=path, colorspace="ACEScg")
    g.add("out", "write", inputs={"image": "src"}, path=str(tmp_path / "review.png"), **write)
    return g


@pytest.mark.parametrize("config", [PINNED, STUDIO])
def test_write_through_a_display_and_view_matches_oiiotool(tmp_path, config):
    path, _ = _plate(tmp_path)
    ctx = ColorContext.from_sources(cli=config, env={})
    display, view = ctx.default_display_view()
    _write_graph(tmp_path, path, config, display=display, view=view).render()
    out = tmp_path / "oiio.png"
    subprocess.run([OIIOTOOL, "--colorconfig", config, path, "--iscolorspace", "ACEScg",
                    "--ociodisplay", display, view, "-d", "uint8", "-o", str(out)], check=True,
                   capture_output=True)
    ours = read_image(tmp_path / "review.png") * 255.0
    theirs = read_image(out) * 255.0
    assert np.abs(np.round(ours) - np.round(theirs)).max() <= 1.0


def test_write_of_a_display_node_keeps_its_display_encoding(tmp_path):
    path, _ = _plate(tmp_path)
    g = _graph(path, PINNED)
    g.add("out", "write", inputs={"image": "view"}, path=str(tmp_path / "node.png"))
    g.render()
    _write_graph(tmp_path, path, PINNED, view="ACES 1.0 - SDR Video").render()
    assert np.array_equal(read_image(tmp_path / "node.png"), read_image(tmp_path / "review.png"))


def test_write_display_and_colorspace_exclude_each_other(tmp_path):
    path, _ = _plate(tmp_path)
    g = _write_graph(tmp_path, path, PINNED, view="Un-tone-mapped",
                     colorspace="sRGB Encoded Rec.709 (sRGB)")
    with pytest.raises(ValidationError, match=r"/nodes/out/params/colorspace: colorspace and "
                                              r"display/view exclude each other"):
        g.check()
    with pytest.raises(ValidationError, match=r"/nodes/out/params/view: unknown view"):
        _write_graph(tmp_path, path, PINNED, view="Untonemapped").check()
