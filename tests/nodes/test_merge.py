"""merge: the operations on premultiplied RGBA, amount, masks, alpha, sizes and colour spaces."""

import numpy as np
import OpenImageIO as oiio
import pytest
from image_files import write_image as write

from trinodes.engine import Graph
from trinodes.errors import NodeError
from trinodes.nodes.merge import MERGE_OPS


def rgba(seed, shape=(6, 7)):
    """Premultiplied RGBA: colour in [0, alpha]."""
    rng = np.random.default_rng(seed)
    alpha = rng.random(shape).astype(np.float32)
    return np.concatenate([rng.random(shape + (3,)).astype(np.float32) * alpha[..., None],
                           alpha[..., None]], axis=-1)


def merge_graph(tmp_path, a, b, a_channels=None, b_channels=None):
    g = Graph()
    g.add("a", "read", path=write(tmp_path / "a.exr", a, a_channels))
    g.add("b", "read", path=write(tmp_path / "b.exr", b, b_channels))
    return g


def merged(g, inputs=None, **params):
    g.add("m", "merge", inputs=inputs or {"a": "a", "b": "b"}, **params)
    return g.evaluate("m")


RGBA = ["R", "G", "B", "A"]
FORMULAS = {
    "over": lambda a, b: b + a * (1 - b[..., 3:]),
    "mix": lambda a, b: b,
    "plus": lambda a, b: a + b,
    "multiply": lambda a, b: a * b,
    "screen": lambda a, b: a + b - a * b,
    "max": np.maximum,
    "min": np.minimum,
}


@pytest.mark.parametrize("operation", sorted(MERGE_OPS))
def test_operations_on_premultiplied_rgba(tmp_path, operation):
    a, b = rgba(1), rgba(2)
    out = merged(merge_graph(tmp_path, a, b, RGBA, RGBA), operation=operation)
    assert out.channels == tuple(RGBA)
    np.testing.assert_allclose(out.pixels, FORMULAS[operation](a, b), atol=1e-6)


def test_over_an_opaque_foreground_is_the_foreground(tmp_path):
    a, b = rgba(1), rgba(2)[..., :3]
    out = merged(merge_graph(tmp_path, a, b, RGBA), operation="over")
    np.testing.assert_array_equal(out.rgb, b)
    np.testing.assert_array_equal(out.alpha, np.ones(a.shape[:2], np.float32))


def test_amount_blends_the_result_over_the_background(tmp_path):
    a, b = rgba(3), rgba(4)
    g = merge_graph(tmp_path, a, b, RGBA, RGBA)
    np.testing.assert_array_equal(merged(g, operation="plus", amount=0.0).pixels, a)
    np.testing.assert_allclose(merged(g, operation="mix", amount=0.25).pixels,
                               0.75 * a + 0.25 * b, atol=1e-6)
    np.testing.assert_allclose(merged(g, operation="plus", amount=0.5).pixels, a + 0.5 * b,
                               atol=1e-6)


def test_mask_selects_where_b_is_merged(tmp_path):
    a, b = rgba(5), rgba(6)
    m = np.zeros(a.shape[:2] + (3,), np.float32)
    m[:, 3:] = 1.0
    m[:, 3] = 0.5
    g = merge_graph(tmp_path, a, b, RGBA, RGBA)
    g.add("matte", "read", path=write(tmp_path / "m.exr", m), colorspace="Raw")
    out = merged(g, {"a": "a", "b": "b", "mask": "matte"}, operation="over").pixels
    full = FORMULAS["over"](a, b)
    np.testing.assert_array_equal(out[:, :3], a[:, :3])
    np.testing.assert_array_equal(out[:, 4:], full[:, 4:])
    np.testing.assert_allclose(out[:, 3], 0.5 * (a[:, 3] + full[:, 3]), atol=1e-6)
    inverted = merged(g, {"a": "a", "b": "b", "mask": "matte"}, operation="over",
                      invert_mask=True).pixels
    np.testing.assert_array_equal(inverted[:, 4:], a[:, 4:])


def test_alpha_is_added_when_only_b_has_it_and_extra_channels_of_a_pass(tmp_path):
    a = np.concatenate([rgba(7)[..., :3], np.full((6, 7, 1), 9.0, np.float32)], axis=-1)
    b = rgba(8)
    out = merged(merge_graph(tmp_path, a, b, ["R", "G", "B", "Z"], RGBA), operation="over")
    assert out.channels == ("R", "G", "B", "Z", "A")
    np.testing.assert_array_equal(out.pixels[..., 3], 9.0)
    np.testing.assert_allclose(out.alpha, 1.0, atol=1e-7)  # opaque background
    np.testing.assert_allclose(out.rgb, b[..., :3] + a[..., :3] * (1 - b[..., 3:]), atol=1e-6)


def test_different_sizes_are_a_clear_error(tmp_path):
    g = merge_graph(tmp_path, rgba(1), rgba(2, shape=(5, 7)), RGBA, RGBA)
    with pytest.raises(NodeError, match="b is 7x5 but a is 7x6"):
        merged(g)


def test_inputs_in_other_spaces_are_merged_in_the_working_space(tmp_path):
    codes = (np.arange(6 * 7 * 3).reshape(6, 7, 3) % 256).astype(np.uint8)
    g = Graph()
    g.add("a", "read", path=write(tmp_path / "a.exr", rgba(1)[..., :3]))
    g.add("b", "read", path=write(tmp_path / "b.png", codes, fmt=oiio.UINT8))  # sRGB
    g.add("lin", "colorspace", inputs={"image": "b"})
    out = merged(g, operation="plus")
    assert out.colorspace == "ACEScg"
    np.testing.assert_allclose(out.rgb, g.evaluate("a").rgb + g.evaluate("lin").rgb, atol=1e-6)
