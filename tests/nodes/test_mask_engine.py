"""The engine's mask, mix and invert_mask on real graphs of point operators, and alpha handling."""

import numpy as np
import OpenImageIO as oiio
import pytest
from image_files import write_image as write

from trinodes.engine import Graph
from trinodes.errors import NodeError

CHAIN = (("exposure", {"stops": 0.5}),
         ("cdl", {"slope": [1.1, 1.0, 0.9], "power": [1.0, 1.1, 1.0]}),
         ("saturation", {"saturation": 1.3}),
         ("grade", {"lift": [0.01, 0, 0], "gain": [1.2, 1, 1]}),
         ("contrast", {"contrast": 1.2}))


def plate(shape=(8, 10)):
    rng = np.random.default_rng(11)
    px = (rng.random(shape + (3,)) * 1.2 - 0.1).astype(np.float32)
    px[0, 0] = [np.nan, 0.5, np.inf]
    return px


def masked_graph(tmp_path, mask, pixels=None, op="exposure", params=None, **mask_params):
    """``src`` -> ``op`` unmasked (``plain``) and masked by a data matte (``masked``)."""
    pixels = plate() if pixels is None else pixels
    mask = np.asarray(mask, np.float32)
    if mask.ndim == 2:
        mask = np.repeat(mask[..., None], 3, axis=-1)
    g = Graph()
    g.add("src", "read", path=write(tmp_path / "src.exr", pixels))
    g.add("matte", "read", path=write(tmp_path / "matte.exr", mask), colorspace="Raw")
    params = dict(params or {"stops": 1.0})
    g.add("plain", op, inputs={"image": "src"}, **params)
    g.add("masked", op, inputs={"image": "src", "mask": "matte"}, **params, **mask_params)
    return g


def evaluate(g, *names):
    return [g.evaluate(n).pixels for n in names]


def same_bits(x, y):
    return x.shape == y.shape and x.tobytes() == y.tobytes()


@pytest.mark.parametrize("op, params", CHAIN + (("colorspace", {"to": "ACEScct"}),))
def test_mask_zero_gives_the_input_bit_for_bit(tmp_path, op, params):
    g = masked_graph(tmp_path, np.zeros((8, 10)), op=op, params=params)
    if op == "colorspace":  # the input, converted to the output's colour space
        g.add("ref", "colorspace", inputs={"image": "src"}, to="ACEScct")
        assert same_bits(*evaluate(g, "masked", "ref"))
        assert g.evaluate("masked").colorspace == "ACEScct"
    else:
        src, masked = evaluate(g, "src", "masked")
        assert same_bits(masked, src)  # NaN and inf included


def test_mask_one_with_mix_one_gives_the_unmasked_result(tmp_path):
    g = masked_graph(tmp_path, np.ones((8, 10)))
    assert same_bits(*evaluate(g, "masked", "plain"))


def test_mix_half_gives_the_midpoint(tmp_path):
    cases = ((np.ones((8, 10)), {"mix": 0.5}), (np.full((8, 10), 0.5), {}))
    for mask, extra in cases:
        g = masked_graph(tmp_path, mask, **extra)
        g.add("nomask", "exposure", inputs={"image": "src"}, stops=1.0, **extra)
        src, plain, masked = evaluate(g, "src", "plain", "masked")
        expected = 0.5 * (src[1:] + plain[1:])  # row 0 holds NaN and inf
        np.testing.assert_allclose(masked[1:], expected, rtol=1e-6)
        if extra:  # mix without a mask blends everywhere
            np.testing.assert_allclose(g.evaluate("nomask").pixels[1:], expected, rtol=1e-6)


def test_mix_zero_gives_the_input(tmp_path):
    g = masked_graph(tmp_path, np.ones((8, 10)), mix=0.0)
    assert same_bits(*evaluate(g, "masked", "src"))


def test_invert_mask(tmp_path):
    g = masked_graph(tmp_path, np.zeros((8, 10)), invert_mask=True)
    assert same_bits(*evaluate(g, "masked", "plain"))
    ramp = np.tile(np.linspace(0, 1, 10, dtype=np.float32), (8, 1))
    g = masked_graph(tmp_path, ramp, invert_mask=True)
    src, plain, masked = evaluate(g, "src", "plain", "masked")
    w = (1 - ramp)[1:, :, None]
    np.testing.assert_allclose(masked[1:], src[1:] + (plain[1:] - src[1:]) * w, rtol=1e-6,
                               atol=1e-7)


def test_partial_mask_blends_per_pixel_and_keeps_nan_under_zero(tmp_path):
    mask = np.tile(np.linspace(0, 1, 10, dtype=np.float32), (8, 1))  # column 0 is 0: the NaN
    g = masked_graph(tmp_path, mask)
    src, plain, masked = evaluate(g, "src", "plain", "masked")
    assert np.isnan(masked[0, 0, 0]) and np.isinf(masked[0, 0, 2])
    assert same_bits(masked[:, 0], src[:, 0]) and same_bits(masked[:, -1], plain[:, -1])
    w = mask[1:, :, None]
    np.testing.assert_allclose(masked[1:], src[1:] + (plain[1:] - src[1:]) * w, rtol=1e-6,
                               atol=1e-7)


def test_mask_of_another_size_is_a_clear_error(tmp_path):
    g = masked_graph(tmp_path, np.ones((4, 5)))
    with pytest.raises(NodeError, match=r"/nodes/masked: mask is 5x4 but the image is 10x8"):
        g.evaluate("masked")
    g.add("key", "luma_key", inputs={"image": "matte"})
    g.add("keyed", "exposure", inputs={"image": "src", "mask": "key"}, stops=1.0)
    with pytest.raises(NodeError, match="mask is 5x4 but the image is 10x8"):
        g.evaluate("keyed")


def test_mask_channel_picks_a_channel_of_an_image_mask(tmp_path):
    matte = np.zeros((8, 10, 3), np.float32)
    matte[..., 1] = 1.0
    g = masked_graph(tmp_path, matte, mask_channel="G")
    assert same_bits(*evaluate(g, "masked", "plain"))
    g = masked_graph(tmp_path, matte)  # default: no alpha, so R (all 0)
    assert same_bits(*evaluate(g, "masked", "src"))
    g = masked_graph(tmp_path, matte, mask_channel="A")
    with pytest.raises(NodeError, match="mask_channel 'A'"):
        g.evaluate("masked")


def test_a_key_masks_a_node(tmp_path):
    g = masked_graph(tmp_path, np.ones((8, 10)))
    g.add("key", "luma_key", inputs={"image": "src"}, low=0.5, high=10.0)
    g.add("keyed", "exposure", inputs={"image": "src", "mask": "key"}, stops=1.0)
    src, plain, keyed = evaluate(g, "src", "plain", "keyed")
    on = g.evaluate("key").values == 1.0
    assert on.any() and (~on).any()
    assert same_bits(keyed[on], plain[on]) and same_bits(keyed[~on], src[~on])


def test_premultiplied_rgba_through_a_colour_chain(tmp_path):
    rng = np.random.default_rng(12)
    colour = rng.random((8, 10, 3)).astype(np.float32)
    alpha = rng.random((8, 10)).astype(np.float32)
    alpha[0, :3] = [0.0, 1.0, 0.5]
    g = Graph()
    g.add("rgb", "read", path=write(tmp_path / "rgb.exr", colour))
    g.add("rgba", "read", path=write(tmp_path / "rgba.exr",
                                     np.concatenate([colour * alpha[..., None], alpha[..., None]],
                                                    axis=-1), ["R", "G", "B", "A"]))
    for src in ("rgb", "rgba"):
        prev = src
        for i, (op, params) in enumerate(CHAIN):
            prev = g.add(f"{src}{i}", op, inputs={"image": prev}, **params)
    flat, premult = g.evaluate(f"rgb{len(CHAIN) - 1}"), g.evaluate(f"rgba{len(CHAIN) - 1}")
    assert premult.channels == ("R", "G", "B", "A")
    assert same_bits(premult.alpha, g.evaluate("rgba").alpha)
    a = premult.alpha[..., None]
    unpremultiplied = np.where(a > 0, premult.rgb / np.where(a > 0, a, 1), flat.rgb)
    np.testing.assert_allclose(unpremultiplied[a[..., 0] > 1e-3], flat.rgb[a[..., 0] > 1e-3],
                               rtol=2e-5, atol=2e-6)


def test_streamed_chain_with_a_mask_equals_the_whole_frame(tmp_path):
    g = masked_graph(tmp_path, np.tile(np.linspace(0, 1, 10, dtype=np.float32), (8, 1)))
    prev = "src"
    for i, (op, params) in enumerate(CHAIN):
        inputs = {"image": prev, "mask": "matte"} if i == 1 else {"image": prev}
        prev = g.add(f"c{i}", op, inputs=inputs, **params)
    g.add("out", "write", inputs={"image": prev}, path=str(tmp_path / "frame.exr"),
          bit_depth="float")
    assert g.render(stream_pixels=None).streamed == []
    strips = g.with_overrides({"out.path": str(tmp_path / "strips.exr")})
    assert {f"c{i}" for i in range(len(CHAIN))} <= set(
        strips.render(stream_pixels=0, strip_rows=3).streamed)
    frame, streamed = (oiio.ImageBuf(str(tmp_path / f)).get_pixels(oiio.FLOAT)
                       for f in ("frame.exr", "strips.exr"))
    assert same_bits(streamed, frame)


def test_validation_finds_a_mask_channel_the_mask_file_lacks(tmp_path):
    from trinodes.engine.validate import missing_file_issues
    from trinodes.errors import ValidationError

    matte = np.zeros((8, 10, 3), np.float32)
    g = masked_graph(tmp_path, matte, mask_channel="G")
    assert missing_file_issues(g) == []
    g = masked_graph(tmp_path, matte, mask_channel="alpha")
    issues = [str(i) for i in missing_file_issues(g)]
    assert issues == [f"/nodes/masked/params/mask_channel: 'alpha' is not a channel of the mask "
                      f"image from '{tmp_path / 'matte.exr'}' (channels R, G, B)"]
    g.add("graded", "exposure", inputs={"image": "matte"}, stops=1.0)   # through a point op
    g.nodes["masked"].inputs["mask"] = "graded"
    assert [i.location for i in missing_file_issues(g)] == ["/nodes/masked/params/mask_channel"]
    with pytest.raises(ValidationError, match="mask_channel: 'alpha' is not a channel"):
        g.render(targets=["masked"], check_files=True)                  # before any pixel
