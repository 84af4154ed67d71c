"""``trinodes compare``: a contact sheet of photographs of different sizes, through the default
display/view, and bad input as one-line errors with no file written."""

import os

import numpy as np
import pytest
from viz_helpers import DATA, command_args, flat, read_png, tile_box

from trinodes.cli.compare import add_compare_args, cmd_compare
from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import write_image
from trinodes.errors import TrinodesError
from trinodes.viz.sheet import _layout


def compare_args(*argv):
    return command_args(add_compare_args, *argv)


def test_cmd_compare_photographs_of_different_sizes(tmp_path, capsys):
    out = str(tmp_path / "sheet.png")
    coffee, chelsea = os.path.join(DATA, "coffee.png"), os.path.join(DATA, "chelsea.png")
    assert cmd_compare(compare_args(coffee, chelsea, "-o", out, "--labels", "cup", "cat")) == 0
    spec, pixels = read_png(out)
    assert pixels.reshape(-1, 3).std(axis=0).min() > 10
    # both at the smaller height (300 px): 600x400 -> 450x300, 451x300 stays
    layout = _layout([np.zeros((300, 450, 3)), np.zeros((300, 451, 3))], None, "t")
    assert (spec.width, spec.height) == layout.size
    assert out in capsys.readouterr().out


def test_cmd_compare_converts_through_the_default_display_view(tmp_path):
    ctx = ColorContext.from_sources(env={})
    src = str(tmp_path / "grey.exr")
    write_image(Image(flat(64, 64, 0.18), "ACEScg"), src, ctx, bit_depth="float")
    out = str(tmp_path / "sheet.png")
    assert cmd_compare(compare_args(src, src, "-o", out, "--height", "32")) == 0
    _, pixels = read_png(out)
    tiles = [np.zeros((32, 32, 3))] * 2
    layout, x, y = tile_box(tiles, 0, title="t")
    assert np.all(np.abs(pixels[y:y + 32, x:x + 32].astype(int) - 91) <= 1)  # 0.356 * 255


@pytest.mark.parametrize("argv", [
    ["{coffee}", "{coffee}", "--labels", "only one"],
    ["{coffee}", "missing.exr"],
    ["{coffee}", "-o", "{tmp}/sheet.jpg"],
    ["{coffee}", "--display", "no such display"],
])
def test_cmd_compare_bad_input(tmp_path, argv):
    argv = [a.format(coffee=os.path.join(DATA, "coffee.png"), tmp=tmp_path) for a in argv]
    if "-o" not in argv:
        argv += ["-o", str(tmp_path / "sheet.png")]
    with pytest.raises(TrinodesError) as info:
        cmd_compare(compare_args(*argv))
    assert "\n" not in str(info.value)
    assert not os.path.exists(tmp_path / "sheet.png")
