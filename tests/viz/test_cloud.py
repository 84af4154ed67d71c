"""Point-cloud pictures: valid PNGs of the size asked, not blank, structures drawn, alpha obeyed."""

import os
import subprocess
import sys

import numpy as np
import pytest
from synthetic import render_spheres
from viz_helpers import assert_picture

from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import write_image
from trinodes.errors import ImageIOError, StructureError
from trinodes.method.structure import Structure
from trinodes.viz import cloud, images
from trinodes.viz.cloud import cloud_points, plot_cloud, sample_indices

SMALL = (480, 240)


@pytest.fixture(scope="module")
def spheres():
    img, vertices, white = render_spheres([[0.8, 0.25, 0.1], [0.1, 0.6, 0.2], [0.15, 0.2, 0.8]],
                                          size=48)
    return img, Structure((0, 0, 0), white, vertices, names=["orange", "green", "blue"])


@pytest.fixture(scope="module")
def ctx():
    return ColorContext.from_sources(env={})


# ---- sampling ------------------------------------------------------------------------------


def test_sample_indices_deterministic_bounded_and_complete():
    valid = np.random.default_rng(3).random(50_000) > 0.3
    a, b = sample_indices(valid, 1000, seed=0), sample_indices(valid, 1000, seed=0)
    assert np.array_equal(a, b) and len(a) == 1000
    assert np.all(valid[a]) and np.all(np.diff(a) > 0)
    assert not np.array_equal(a, sample_indices(valid, 1000, seed=1))
    assert np.array_equal(sample_indices(valid, 10**6), np.flatnonzero(valid))
    with pytest.raises(ValueError):
        sample_indices(valid, 0)


def test_transparent_pixels_are_not_drawn():
    # left half: pure red, fully transparent; right half: opaque greys
    rgb = np.zeros((20, 40, 3), np.float32)
    rgb[:, :20] = (1.0, 0.0, 0.0)
    rgb[:, 20:] = np.linspace(0.1, 0.9, 20)[None, :, None]
    alpha = np.ones((20, 40), np.float32)
    alpha[:, :20] = 0.0
    points, colours = cloud_points(rgb, alpha=alpha)
    assert len(points) == 20 * 20
    assert not np.any(np.all(points == (1.0, 0.0, 0.0), axis=1))
    assert np.allclose(points[:, 0], points[:, 1])  # only greys are left
    # the picture is exactly that of the opaque pixels alone
    with_alpha = plot_cloud(rgb, alpha=alpha, size=SMALL)
    opaque_only = plot_cloud(rgb[:, 20:], size=SMALL)
    assert np.array_equal(with_alpha, opaque_only)
    assert not np.array_equal(with_alpha, plot_cloud(rgb, size=SMALL))


def test_image_cloud_ignores_transparent_premultiplied_pixels(ctx):
    # an image whose fully transparent half is pure red (premultiplied "emission")
    px = np.zeros((10, 20, 4), np.float32)
    px[:, :10] = (1.0, 0.0, 0.0, 0.0)
    px[:, 10:] = (0.25, 0.25, 0.25, 0.5)  # premultiplied grey 0.5 at half alpha
    points = images.image_cloud(Image(px, "ACEScg"), ctx)
    assert points.shape == (100, 3)
    assert np.allclose(points, 0.5)  # unpremultiplied, no red


def test_non_finite_pixels_are_not_drawn():
    rgb = np.full((4, 4, 3), 0.5)
    rgb[0, 0] = (np.nan, 0.1, 0.1)
    rgb[1, 1] = (np.inf, 0.1, 0.1)
    points, colours = cloud_points(rgb)
    assert len(points) == 14 and np.isfinite(points).all() and np.isfinite(colours).all()


def test_display_colours_from_array_callable_or_default():
    rgb = np.random.default_rng(0).random((8, 8, 3))
    shown = (np.arange(64 * 3).reshape(8, 8, 3) % 256).astype(np.uint8)
    _, from_array = cloud_points(rgb, shown)
    assert np.allclose(from_array, shown.reshape(-1, 3) / 255.0)
    _, from_fn = cloud_points(rgb, lambda x: 1.0 - x)
    points, _ = cloud_points(rgb)
    assert np.allclose(from_fn, 1.0 - points, atol=1e-6)
    _, default = cloud_points(rgb)
    assert np.allclose(default, cloud.default_display(points), atol=1e-6)


# ---- pictures ------------------------------------------------------------------------------


def test_spheres_png_of_requested_size(tmp_path, spheres):
    img, structure = spheres
    path = tmp_path / "cloud.png"
    returned = plot_cloud(img, structure=structure, out_path=str(path), size=(640, 360))
    pixels = assert_picture(path, (640, 360))
    assert np.array_equal(pixels, returned)
    assert not [p for p in os.listdir(tmp_path) if p != "cloud.png"]  # no temporary left


def test_drawing_a_structure_changes_the_picture(spheres):
    img, structure = spheres
    bare = plot_cloud(img, size=SMALL)
    drawn = plot_cloud(img, structure=structure, size=SMALL)
    changed = np.any(bare != drawn, axis=2).mean()
    assert changed > 0.01
    turned = structure.with_angles(structure.angles() + np.radians([40.0, 0.0, 0.0]))
    assert np.any(plot_cloud(img, structure=turned, size=SMALL) != drawn)


def test_target_is_drawn_beside_the_source(tmp_path, spheres):
    img, structure = spheres
    target = structure.with_angles(structure.angles() + np.radians([-140.0, 0.0, 0.0]))
    path, size = tmp_path / "moved.png", (400, 380)
    moved = plot_cloud(img, structure=structure, target=target, out_path=str(path), size=size,
                       max_points=3000)
    assert_picture(path, size)
    same = plot_cloud(img, structure=structure, target=structure, size=size, max_points=3000)
    # the target column shows the moved triangle and the recolored cloud
    assert np.any(moved[:, 200:] != same[:, 200:], axis=2).mean() > 0.01
    unmoved = plot_cloud(img, structure=structure, target=target, size=size, max_points=3000,
                         recolor=False)
    assert np.any(unmoved != moved)


def test_default_size(spheres):
    img, _ = spheres
    assert plot_cloud(img, max_points=2000).shape == (800, 1600, 3)


@pytest.mark.parametrize("size", [(333, 217), (101, 399), (1000, 1000)])
def test_exact_odd_sizes(size):
    rgb = np.random.default_rng(0).random((16, 16, 3))
    assert plot_cloud(rgb, size=size, max_points=200).shape == (size[1], size[0], 3)


def test_one_view_hdr_and_empty_images():
    rgb = np.random.default_rng(0).random((32, 32, 3))
    rgb[0, 0] = (500.0, 0.0, 0.0)  # a far HDR outlier does not squash the view
    assert plot_cloud(rgb, size=SMALL, views=("side",)).shape == (240, 480, 3)
    assert plot_cloud(np.zeros((0, 3)), size=SMALL).shape == (240, 480, 3)
    everything_transparent = plot_cloud(rgb, alpha=np.zeros((32, 32)), size=SMALL)
    assert everything_transparent.shape == (240, 480, 3)


def test_test_photograph(tmp_path, photo):
    rgb = photo("coffee.png", step=2)
    # vertices picked by hand: the red cup, the brown coffee, the blue-grey background
    structure = Structure((0, 0, 0), (1, 1, 1), [[0.55, 0.05, 0.04], [0.25, 0.12, 0.05],
                                                 [0.30, 0.36, 0.45]])
    path = tmp_path / "coffee.png"
    plot_cloud(rgb, structure=structure, out_path=str(path), size=(800, 400), title="coffee")
    pixels = assert_picture(path, (800, 400))
    assert np.any(pixels != plot_cloud(rgb, size=(800, 400), title="coffee"))


def test_bad_input_raises_trinodes_errors(tmp_path, spheres):
    img, structure = spheres
    with pytest.raises(StructureError):
        plot_cloud(img, target=structure, size=SMALL)
    two = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 1, 0]])
    with pytest.raises(StructureError):
        plot_cloud(img, structure=structure, target=two, size=SMALL)
    with pytest.raises(ImageIOError):
        plot_cloud(img, out_path=str(tmp_path / "cloud.jpg"), size=SMALL)
    with pytest.raises(ImageIOError):
        plot_cloud(img, out_path=str(tmp_path / "missing" / "cloud.png"), size=SMALL)
    with pytest.raises(ImageIOError):
        plot_cloud(img, size=(4, 4))
    with pytest.raises(ValueError):
        plot_cloud(img, views=("front",))


def test_importing_never_imports_matplotlib():
    code = ("import sys, trinodes, trinodes.nodes, trinodes.viz, trinodes.cli, "
            "trinodes.viz.cloud, trinodes.viz.sheet, trinodes.viz.images; "
            "sys.exit('matplotlib' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# ---- reading a large file in bands -----------------------------------------------------------


def test_read_cloud_reads_evenly_spaced_bands(tmp_path, ctx):
    height, width = 2000, 40
    rows = np.repeat(np.arange(height, dtype=np.float32)[:, None], width, axis=1)
    px = np.stack([rows, rows, rows], axis=2)
    path = str(tmp_path / "tall.exr")
    write_image(Image(px, "ACEScg"), path, ctx, bit_depth="float")
    image, size = images.read_cloud(path, ctx, max_points=100)
    assert size == (width, height)
    got = image.pixels[:, 0, 0].astype(int)
    assert len(got) == images.MIN_BANDS * images.BAND_ROWS
    starts = got[::images.BAND_ROWS]
    assert starts[0] == 0 and starts[-1] + images.BAND_ROWS >= height - images.BAND_ROWS
    assert np.all(starts % images.BAND_ROWS == 0)
    assert np.ptp(np.diff(starts)) <= images.BAND_ROWS  # evenly spaced
    # a small image is read whole
    whole, _ = images.read_cloud(path, ctx, max_points=10_000)
    assert whole.pixels.shape[0] == height
