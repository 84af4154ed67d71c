"""Mask sources (channel, data mattes, luma and hue keys, structure layers) and mask operations."""

import numpy as np
import OpenImageIO as oiio
import pytest
from image_files import write_image as write
from scipy.ndimage import gaussian_filter

from trinodes.color.config import ColorContext
from trinodes.color.image import Mask
from trinodes.engine import Graph
from trinodes.errors import NodeError
from trinodes.method.frame import Frame
from trinodes.method.structure import Structure
from trinodes.nodes.masks import window
from trinodes.nodes.point import luma_weights


def graph(tmp_path, pixels, channels=None):
    g = Graph(path=str(tmp_path / "graph.json"))
    g.add("src", "read", path=write(tmp_path / "src.exr", pixels, channels))
    return g


def mask_of(g, op, inputs=None, **params):
    g.add("m", op, inputs=inputs or {"image": "src"}, **params)
    value = g.evaluate("m")
    assert isinstance(value, Mask)
    return value.values


def sample(shape=(6, 8, 3), seed=1):
    return np.random.default_rng(seed).random(shape).astype(np.float32)


# -- channel -----------------------------------------------------------------------------------

def test_channel_takes_alpha_by_default_and_any_named_channel(tmp_path):
    px = sample((4, 5, 5))
    g = graph(tmp_path, px, ["R", "G", "B", "A", "matte"])
    src = g.evaluate("src")
    np.testing.assert_array_equal(mask_of(g, "channel"), src.alpha)
    np.testing.assert_array_equal(mask_of(g, "channel", channel="G"), src.pixels[..., 1])
    np.testing.assert_array_equal(mask_of(g, "channel", channel="matte"), px[..., 4])


def test_channel_without_alpha_takes_the_first_and_names_unknown_channels(tmp_path):
    px = sample()
    g = graph(tmp_path, px)
    np.testing.assert_array_equal(mask_of(g, "channel"), px[..., 0])
    with pytest.raises(NodeError, match="'Z' is not one of .*R, G, B"):
        mask_of(g, "channel", channel="Z")


# -- mattes read as data -----------------------------------------------------------------------

@pytest.mark.parametrize("space", ["Raw", "data"])
def test_a_matte_read_as_data_keeps_the_file_values(tmp_path, space):
    codes = np.arange(0, 256, 8, dtype=np.uint8).reshape(4, 8)
    path = write(tmp_path / "matte.png", codes, fmt=oiio.UINT8)
    g = Graph()
    g.add("matte", "read", path=path, colorspace=space)
    g.add("as_srgb", "read", path=path)
    matte = g.evaluate("matte")
    assert matte.colorspace == "Raw"
    stored = oiio.ImageBuf(path).get_pixels(oiio.FLOAT)[..., 0]  # OIIO's own uint8 -> float
    np.testing.assert_allclose(stored, codes / 255.0, atol=1e-7)
    for c in range(3):
        np.testing.assert_array_equal(matte.pixels[..., c], stored)
    assert not np.allclose(g.evaluate("as_srgb").rgb, matte.rgb)  # auto would linearise


def test_a_data_matte_drives_a_nodes_mask(tmp_path):
    codes = np.tile(np.array([0, 64, 128, 255], np.uint8), (3, 2))
    g = graph(tmp_path, sample((3, 8, 3)))
    g.add("matte", "read", path=write(tmp_path / "m.png", codes, fmt=oiio.UINT8), colorspace="Raw")
    g.add("plain", "exposure", inputs={"image": "src"}, stops=1.0)
    g.add("masked", "exposure", inputs={"image": "src", "mask": "matte"}, stops=1.0)
    src, plain = g.evaluate("src").rgb, g.evaluate("plain").rgb
    m = (codes / np.float32(255.0))[..., None]
    np.testing.assert_allclose(g.evaluate("masked").rgb, src + (plain - src) * m, atol=1e-7)


# -- luma key ----------------------------------------------------------------------------------

def test_window_ramps_are_smoothstep_outside_the_range():
    x = np.array([0.0, 0.1, 0.2, 0.3, 0.5, 0.9, 1.0, 1.1, 1.2, np.nan])
    out = window(x, 0.3, 1.0, low_softness=0.2, high_softness=0.2)
    np.testing.assert_allclose(out, [0, 0, 0.5, 1, 1, 1, 1, 0.5, 0, 0], atol=1e-6)
    np.testing.assert_array_equal(window(x, 0.3, 1.0)[:-1], (x[:-1] >= 0.3) & (x[:-1] <= 1.0))


def test_luma_key_uses_working_space_luma(tmp_path):
    px = sample((8, 8, 3))
    g = graph(tmp_path, px)
    m = mask_of(g, "luma_key", low=0.3, high=0.6, low_softness=0.1, high_softness=0.05)
    y = px.astype(np.float64) @ luma_weights(ColorContext.from_sources(env={}))
    np.testing.assert_allclose(m, window(y, 0.3, 0.6, 0.1, 0.05), atol=1e-6)
    assert 0 < m.mean() < 1


def test_luma_key_in_stops(tmp_path):
    grey = np.array([0.0, 0.05, 0.1, 0.18, 0.3, 0.4, 1.0], np.float32)  # -inf ... 2.47 stops
    g = graph(tmp_path, np.repeat(grey[None, :, None], 3, axis=2))
    m = mask_of(g, "luma_key", scale="stops", low=-1.0, high=1.0)
    np.testing.assert_allclose(m[0], [0, 0, 1, 1, 1, 0, 0], atol=1e-6)


def test_luma_key_can_multiply_by_alpha(tmp_path):
    px = np.concatenate([np.full((2, 3, 3), 0.5, np.float32), np.full((2, 3, 1), 0.5)], axis=-1)
    g = graph(tmp_path, px, ["R", "G", "B", "A"])  # premultiplied 0.5: unpremultiplied is 1
    m = mask_of(g, "luma_key", low=0.9, high=2.0, use_alpha=True)
    np.testing.assert_allclose(m, 0.5, atol=1e-6)


def test_luma_key_low_above_high_is_a_validation_issue(tmp_path):
    g = graph(tmp_path, sample())
    g.add("m", "luma_key", inputs={"image": "src"}, low=0.5, high=0.2)
    assert [i.location for i in g.validate()] == ["/nodes/m/params/low"]


# -- hue key -----------------------------------------------------------------------------------

def hue_ring(n=36, r=0.3, grey=0.4):
    theta = np.radians(np.arange(n) * 360.0 / n)
    f = Frame.from_axis()
    rgb = f.from_cylindrical(theta, np.full(n, r), np.full(n, grey * np.sqrt(3)))
    return rgb.astype(np.float32)


def test_hue_key_selects_angles_of_the_structure_frame(tmp_path):
    ring = hue_ring()  # one colour every 10 degrees, 0 = red
    g = graph(tmp_path, ring[None])
    m = mask_of(g, "hue_key", center_deg=120.0, width_deg=40.0, softness_deg=20.0)[0]
    angles = np.arange(36) * 10.0
    np.testing.assert_allclose(m[np.abs(angles - 120) <= 20], 1.0, atol=1e-5)
    assert np.all(m[np.abs(angles - 120) >= 40] == 0.0)
    np.testing.assert_allclose(m[angles == 150], 0.5, atol=1e-3)  # half-way down the ramp


def test_hue_key_wraps_round_and_spares_greys(tmp_path):
    ring = hue_ring()
    greys = np.full((36, 3), 0.4, np.float32)
    g = graph(tmp_path, np.stack([ring, greys]))
    m = mask_of(g, "hue_key", center_deg=-10.0, width_deg=30.0, softness_deg=0.0)
    angles = np.arange(36) * 10.0
    assert set(angles[m[0] == 1.0]) == {0.0, 340.0, 350.0}
    assert np.all(m[1] == 0.0)
    faint = graph(tmp_path, (greys + [0.002, 0, 0])[None].astype(np.float32))
    assert 0 < mask_of(faint, "hue_key", center_deg=0.0).max() < 0.1  # chroma ramp


# -- structure layers --------------------------------------------------------------------------

STRUCTURE = Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.3, 0.1], [0.2, 0.6, 0.2], [0.2, 0.3, 0.8]],
                      names=["orange", "green", "blue"])


def layer_graph(tmp_path, pixels):
    g = graph(tmp_path, pixels)
    STRUCTURE.save(tmp_path / "s.json")
    g.add("s", "read_structure", path=str(tmp_path / "s.json"))
    return g


def layer(g, **params):
    return mask_of(g, "structure_layer", inputs={"image": "src", "structure": "s"}, **params)


def test_soft_structure_layers_sum_to_one(tmp_path):
    px = sample((16, 16, 3), seed=3)
    g = layer_graph(tmp_path, px)
    layers = np.stack([layer(g, triangles=[i]) for i in range(3)])
    np.testing.assert_allclose(layers.sum(axis=0), 1.0, atol=1e-6)
    assert np.all(layers >= 0) and np.all(layers <= 1)
    np.testing.assert_allclose(layer(g, triangles=[0, 1, 2]), 1.0, atol=1e-6)
    np.testing.assert_allclose(layer(g, triangles=["green", 0]), layers[0] + layers[1], atol=1e-6)


def test_soft_layers_follow_the_bracketing(tmp_path):
    from trinodes.method.recolor import bracket

    px = sample((8, 8, 3), seed=4)
    g = layer_graph(tmp_path, px)
    theta, _, _ = STRUCTURE.frame.to_cylindrical(px)
    i0, i1, alpha, _ = bracket(theta, STRUCTURE.angles())
    for i in range(3):
        expected = np.where(i0 == i, 1 - alpha, 0) + np.where(i1 == i, alpha, 0)
        np.testing.assert_allclose(layer(g, triangles=[i]), expected, atol=1e-5)


def test_nearest_layers_are_the_hard_assignment(tmp_path):
    from trinodes.method.distance import nearest_triangle

    px = sample((8, 8, 3), seed=5)
    g = layer_graph(tmp_path, px)
    idx, _ = nearest_triangle(px.reshape(-1, 3), STRUCTURE)
    for i in range(3):
        np.testing.assert_array_equal(layer(g, triangles=[i], mode="nearest").reshape(-1),
                                      (idx == i).astype(np.float32))


def test_chroma_ramp_spares_greys(tmp_path):
    px = np.array([[[0.5, 0.5, 0.5], [0.505, 0.5, 0.5], [0.9, 0.3, 0.1]]], np.float32)
    g = layer_graph(tmp_path, px)
    plain = layer(g, triangles=[0, 1, 2])
    ramped = layer(g, triangles=[0, 1, 2], chroma_ramp=True)
    np.testing.assert_allclose(plain, 1.0, atol=1e-6)
    assert ramped[0, 0] < 1e-6 and 0 < ramped[0, 1] < 1 and ramped[0, 2] == pytest.approx(1.0)


def test_unknown_triangles_are_clear_errors(tmp_path):
    g = layer_graph(tmp_path, sample())
    with pytest.raises(NodeError, match="index 3 out of range"):
        layer(g, triangles=[3])
    with pytest.raises(NodeError, match="unknown triangle name 'red'"):
        layer(g, triangles=["red"])
    g.add("bad", "structure_layer", inputs={"image": "src", "structure": "s"}, triangles=[])
    assert [i.location for i in g.validate()] == ["/nodes/bad/params/triangles"]


# -- mask math and blur ------------------------------------------------------------------------

def two_masks(tmp_path):
    rng = np.random.default_rng(7)
    a, b = rng.random((2, 5, 6)).astype(np.float32)
    g = Graph()
    g.add("a", "read", path=write(tmp_path / "a.exr", np.repeat(a[..., None], 3, -1)))
    g.add("b", "read", path=write(tmp_path / "b.exr", np.repeat(b[..., None], 3, -1)))
    return g, a, b


@pytest.mark.parametrize("operation, fn", [
    ("multiply", lambda a, b: a * b), ("max", np.maximum), ("min", np.minimum),
    ("add", lambda a, b: np.clip(a + b, 0, 1)), ("subtract", lambda a, b: np.clip(a - b, 0, 1)),
    ("screen", lambda a, b: a + b - a * b)])
def test_mask_math_binary_operations(tmp_path, operation, fn):
    g, a, b = two_masks(tmp_path)
    out = mask_of(g, "mask_math", inputs={"a": "a", "b": "b"}, operation=operation)
    np.testing.assert_allclose(out, fn(a, b), atol=1e-7)


def test_mask_math_invert_and_clamp(tmp_path):
    g, a, b = two_masks(tmp_path)
    np.testing.assert_allclose(mask_of(g, "mask_math", inputs={"a": "a"}, operation="invert"),
                               1 - a, atol=1e-7)
    out = mask_of(g, "mask_math", inputs={"a": "a", "b": "b"}, operation="add", clamp=False)
    np.testing.assert_allclose(out, a + b, atol=1e-7)


def test_mask_math_input_errors(tmp_path):
    g, a, b = two_masks(tmp_path)
    with pytest.raises(NodeError, match="needs input b"):
        mask_of(g, "mask_math", inputs={"a": "a"}, operation="max")
    with pytest.raises(NodeError, match="takes input a only"):
        mask_of(g, "mask_math", inputs={"a": "a", "b": "b"}, operation="invert")
    g.add("c", "read", path=write(tmp_path / "c.exr", np.zeros((4, 4, 3), np.float32)))
    with pytest.raises(NodeError, match="4x4 but mask a is 6x5"):
        mask_of(g, "mask_math", inputs={"a": "a", "b": "c"})


def test_mask_blur_is_scipy_gaussian(tmp_path):
    m = np.zeros((40, 44), np.float32)
    m[15:25, 16:28] = 1.0
    g = Graph()
    g.add("src", "read", path=write(tmp_path / "m.exr", np.repeat(m[..., None], 3, -1)))
    np.testing.assert_array_equal(mask_of(g, "mask_blur", inputs={"mask": "src"}, radius=0.0), m)
    out = mask_of(g, "mask_blur", inputs={"mask": "src"}, radius=2.0)
    np.testing.assert_allclose(out, gaussian_filter(m, 2.0, mode="nearest"), atol=1e-6)
    assert 0 < out[15, 20] < 1 and out.sum() == pytest.approx(m.sum(), rel=1e-4)


def test_a_mask_chain_feeds_a_node(tmp_path):
    px = sample((8, 8, 3))
    g = graph(tmp_path, px)
    g.add("key", "luma_key", inputs={"image": "src"}, low=0.4, high=1.0)
    g.add("soft", "mask_blur", inputs={"mask": "key"}, radius=1.0)
    g.add("inv", "mask_math", inputs={"a": "soft"}, operation="invert")
    g.add("ev", "exposure", inputs={"image": "src", "mask": "inv"}, stops=1.0)
    m = g.evaluate("inv").values[..., None]
    np.testing.assert_allclose(g.evaluate("ev").rgb, px + px * m, rtol=1e-6)
