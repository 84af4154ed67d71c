"""Contact sheets: valid PNGs, tiles placed pixel for pixel, labels drawn, common height."""

import argparse
import os

import numpy as np
import pytest

from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import write_image
from trinodes.errors import ImageIOError, TrinodesError
from trinodes.viz import images
from trinodes.cli.compare import add_compare_args, cmd_compare
from trinodes.viz.sheet import _layout, contact_sheet
from viz_helpers import DATA, read_png


def flat(height, width, rgb):
    return np.broadcast_to(np.asarray(rgb, np.float32), (height, width, 3)).copy()


def tile_box(sheet_tiles, index, title=None):
    layout = _layout(sheet_tiles, None, title)
    x, y, cell_width = layout.cell(index)
    x += (cell_width - sheet_tiles[index].shape[1]) // 2
    return layout, x, y


def test_tiles_are_placed_pixel_for_pixel(tmp_path):
    rng = np.random.default_rng(0)
    before = (rng.random((60, 80, 3)) * 255).astype(np.uint8)
    after = flat(60, 80, (0.2, 0.6, 0.9))
    path = tmp_path / "sheet.png"
    sheet = contact_sheet([("before", before), ("after", after)], str(path))
    spec, pixels = read_png(path)
    assert np.array_equal(pixels, sheet)
    tiles = [before / 255.0, after]
    layout, x, y = tile_box(tiles, 0)
    assert (spec.width, spec.height) == layout.size
    assert np.array_equal(sheet[y:y + 60, x:x + 80], before)
    layout, x, y = tile_box(tiles, 1)
    assert np.array_equal(sheet[y:y + 60, x:x + 80], np.round(after * 255).astype(np.uint8))


def test_labels_and_title_are_drawn():
    tiles = [("", flat(80, 80, 0.5)), ("", flat(80, 80, 0.8))]
    blank = contact_sheet(tiles)
    labelled = contact_sheet([("before", flat(80, 80, 0.5)), ("after", flat(80, 80, 0.8))])
    assert blank.shape == labelled.shape
    layout, x, y = tile_box([t for _, t in tiles], 0)
    strip = slice(y + layout.tile_height, y + layout.tile_height + layout.label_height)
    assert np.any(blank[strip] != labelled[strip])
    assert np.array_equal(blank[y:y + 80], labelled[y:y + 80])  # tiles untouched by labels
    titled = contact_sheet(tiles, title="a title")
    assert titled.shape[0] > blank.shape[0]
    long = contact_sheet([("x" * 500, flat(40, 40, 0.5))])  # a long label is shortened
    assert long.shape[1] < 200


def test_images_are_brought_to_a_common_height():
    sheet = contact_sheet([("small", flat(50, 100, 0.3)), ("big", flat(200, 100, 0.7))])
    layout = _layout([flat(50, 100, 0), flat(50, 25, 0)], None, None)
    assert sheet.shape[:2] == (layout.size[1], layout.size[0])
    explicit = contact_sheet([("a", flat(50, 100, 0.3)), ("b", flat(200, 100, 0.7))],
                             tile_height=120, columns=1)
    assert explicit.shape[0] > 2 * 120 and explicit.shape[1] < 300


def test_grids_grey_tiles_and_bad_input():
    tiles = [(str(i), flat(30, 40, i / 10)) for i in range(9)]
    sheet = contact_sheet(tiles)
    assert _layout([t for _, t in tiles], None, None).columns == 3
    assert sheet.shape[2] == 3
    assert contact_sheet([("grey", np.full((20, 30), 0.5))]).ndim == 3
    with pytest.raises(ValueError):
        contact_sheet([])
    with pytest.raises(ValueError):
        contact_sheet([("x", np.zeros((4, 4, 2)))])


def test_display_image_goes_through_the_display_view_and_composites_alpha():
    ctx = ColorContext.from_sources(env={})
    grey = images.display_image(Image(flat(8, 8, 0.18), "ACEScg"), ctx)
    assert np.allclose(grey, 0.356, atol=2e-3)  # ACES 1.0 SDR video of 18 % grey
    px = np.zeros((8, 8, 4), np.float32)
    px[:, :4] = (0.18, 0.18, 0.18, 1.0)
    shown = images.display_image(Image(px, "ACEScg"), ctx, background=(1.0, 0.0, 0.0))
    assert np.allclose(shown[:, :4], 0.356, atol=2e-3)
    assert np.allclose(shown[:, 4:], (1.0, 0.0, 0.0))  # transparent: the background
    half = images.display_image(Image(flat(40, 60, 0.18), "ACEScg"), ctx, height=20)
    assert half.shape == (20, 30, 3) and np.allclose(half, 0.356, atol=2e-3)


# ---- the command -----------------------------------------------------------------------------


def compare_args(*argv):
    parser = argparse.ArgumentParser()
    add_compare_args(parser)
    args = parser.parse_args(list(argv))
    args.ocio, args.ocio_context, args.debug = None, [], False
    return args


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


def test_write_png_errors(tmp_path):
    from trinodes.viz.figure import write_png

    with pytest.raises(ImageIOError):
        write_png(str(tmp_path / "nope" / "x.png"), np.zeros((4, 4, 3), np.uint8))
