"""Chains of OCIO-expressible colour nodes run as one fused processor, with the same result."""

import numpy as np

from trinodes.engine.graph import Graph


def chain():
    g = Graph()
    g.add("src", "pattern", kind="hue_sweep", width=64, height=16)
    g.add("log", "colorspace", inputs={"image": "src"}, to="ACEScct")
    g.add("srgb", "colorspace", inputs={"image": "log"}, to="sRGB Encoded Rec.709 (sRGB)")
    g.add("back", "colorspace", inputs={"image": "srgb"}, to="ACEScg")
    g.add("gain", "test_gain", inputs={"image": "back"}, gain=2.0)
    return g


def test_fused_chain_matches_node_by_node():
    fused = chain().render(targets=["gain"])
    single = chain().render(targets=["gain"], fuse=False)
    assert "log" not in fused.evaluated and "srgb" not in fused.evaluated
    assert {"log", "srgb", "back"} <= set(single.evaluated)
    a, b = fused.outputs["gain"]["image"], single.outputs["gain"]["image"]
    assert a.colorspace == b.colorspace == "ACEScg"
    np.testing.assert_allclose(a.rgb, b.rgb, atol=2e-5)


def test_a_masked_node_is_not_fused():
    g = chain()
    g.nodes["srgb"].params["mix"] = 0.5
    result = g.render(targets=["gain"])
    assert "srgb" in result.evaluated and "log" in result.evaluated


def test_a_target_in_the_middle_is_not_fused():
    result = chain().render(targets=["gain", "srgb"])
    assert "srgb" in result.evaluated
    assert result.outputs["srgb"]["image"].colorspace == "sRGB Encoded Rec.709 (sRGB)"
