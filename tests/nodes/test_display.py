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
