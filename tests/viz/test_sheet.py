"""Contact sheets: valid PNGs, tiles placed pixel for pixel, labels drawn, common height."""


import numpy as np
import pytest
from viz_helpers import flat, read_png, tile_box

from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.errors import ImageIOError
from trinodes.viz import images
from trinodes.viz.sheet import _layout, contact_sheet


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


def test_write_png_errors(tmp_path):
    from trinodes.viz.figure import write_png

    with pytest.raises(ImageIOError):
        write_png(str(tmp_path / "nope" / "x.png"), np.zeros((4, 4, 3), np.uint8))
