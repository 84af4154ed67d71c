"""``preview`` quality: chains of colour nodes baked into shaper + Lut3D (trinodes.engine.preview).

Tolerances: an affine map through the ``linear`` shaper is reproduced to 1e-6 (tetrahedral
interpolation is exact on affine maps); the log shaper round-trips to 1e-6 relative; preview against
exact renders is bounded in tests/test_fast_paths.py (photographs).
"""

import numpy as np
import PyOpenColorIO as ocio
import pytest
from image_files import read_image, write_image

from trinodes.color.config import ColorContext
from trinodes.engine.graph import Graph
from trinodes.engine.preview import (
    SHAPERS,
    Shaper,
    bake_lut,
    lattice,
    preview_processor,
    register_shaper,
    shaper_for,
)


def apply(proc, rgb):
    out = np.array(rgb, np.float32, copy=True).reshape(-1, 3)
    proc.apply(ocio.PackedImageDesc(out, out.shape[0], 1, 3))
    return out


def structure_chain(width=48, height=24, kind="hue_sweep"):
    g = Graph()
    g.add("src", "pattern", kind=kind, width=width, height=height, color=[0.8, 0.8, 0.8])
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    g.add("edit", "edit_structure", inputs={"structure": "fit"},
          edits=[{"triangle": 0, "rotate_deg": 30}])
    g.add("rec", "recolor", inputs={"image": "src", "source": "fit", "target": "edit"})
    g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "edit"}, factor=0.5)
    g.add("gam", "gamut_reproject", inputs={"image": "filt"})
    return g


# -- shapers ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(SHAPERS))
def test_shaper_maps_its_domain_onto_0_1_monotonically(name):
    s = SHAPERS[name]
    ends = s.encode([s.lo, s.hi])
    assert ends[0] == pytest.approx(0.0, abs=1e-6) and ends[1] == pytest.approx(1.0, abs=1e-6)
    x = np.linspace(s.lo, s.hi, 20001)
    y = np.array(s.encode(x))
    assert np.all(np.diff(y) > 0)


def test_log_shaper_is_continuous_at_its_linear_toe():
    s = SHAPERS["log"]
    left, at, right = s.encode([-1e-6, 0.0, 1e-6])
    assert abs(right - at) == pytest.approx(at - left, rel=1e-2)


def test_shaper_round_trip_is_exact():
    s = SHAPERS["log"]
    x = np.array([-0.06, -0.01, 0.0, 1e-4, 0.18, 1.0, 10.0, 63.0], np.float32)
    coords = np.array(s.encode(x), np.float32)
    from trinodes.engine.preview import _decode

    back = _decode(s, np.repeat(coords[:, None], 3, axis=1))[:, 0]
    np.testing.assert_allclose(back, x, rtol=1e-5, atol=1e-7)


def test_auto_shaper_follows_the_input_space():
    ctx = ColorContext.from_sources(env={})
    assert shaper_for(ctx, "ACEScg").name == "log"
    assert shaper_for(ctx, "sRGB Encoded Rec.709 (sRGB)").name == "linear"
    assert shaper_for(ctx, "ACEScg", "acescct").name == "acescct"
    with pytest.raises(ValueError, match="unknown shaper"):
        shaper_for(ctx, "ACEScg", "nope")


def test_register_shaper():
    register_shaper(Shaper("test_wide", 0.0, 8.0))
    try:
        assert SHAPERS["test_wide"].encode([4.0])[0] == pytest.approx(0.5)
    finally:
        SHAPERS.pop("test_wide")
    with pytest.raises(TypeError):
        register_shaper("log")


# -- baking ----------------------------------------------------------------------------------------

def test_lattice_is_in_ocio_order():
    pts = lattice(3)
    assert pts.shape == (27, 3)
    assert pts[1].tolist() == [0.0, 0.0, 0.5] and pts[9].tolist() == [0.5, 0.0, 0.0]


def test_an_affine_map_is_baked_exactly():
    m = np.array([[0.9, 0.1, 0.0], [0.05, 0.8, 0.15], [0.0, 0.2, 1.1]], np.float32)
    proc = preview_processor(bake_lut(lambda x: x @ m.T + 0.01, SHAPERS["linear"], size=9))
    rgb = np.random.default_rng(0).random((500, 3), dtype=np.float32)
    np.testing.assert_allclose(apply(proc, rgb), rgb @ m.T + 0.01, atol=1e-6)


def test_log_shaper_covers_hdr_and_negatives():
    # linear output over log input: a cell spans 0.32 stops at 33^3, so even a scale is off by up
    # to (0.32 ln 2)^2 / 8 = 0.6 % on the grey axis and a few % off it; exact in the linear toe
    proc = preview_processor(bake_lut(lambda x: 0.5 * x, SHAPERS["log"], size=33))
    rgb = np.array([[-0.05, 0.02, 0.1], [0.18, 1.0, 4.0], [20.0, 50.0, 63.0]], np.float32)
    np.testing.assert_allclose(apply(proc, rgb), 0.5 * rgb, rtol=5e-2, atol=1e-4)
    grey = np.array([[0.18] * 3, [1.0] * 3, [40.0] * 3], np.float32)
    np.testing.assert_allclose(apply(proc, grey), 0.5 * grey, rtol=1e-2)
    toe = np.array([[-0.06, -0.04, -0.025]], np.float32)
    np.testing.assert_allclose(apply(proc, toe), 0.5 * toe, rtol=1e-4, atol=1e-7)


def test_input_outside_the_domain_is_clamped():
    proc = preview_processor(bake_lut(lambda x: x, SHAPERS["linear"], size=5))
    assert apply(proc, [[1.5, -0.5, 0.5]]).tolist() == [[1.0, 0.0, 0.5]]


def test_distinct_bakes_of_the_same_size_get_distinct_processors():
    # OCIO's processor cache would hand the identity LUT's processor to the second bake
    first = preview_processor(bake_lut(lambda x: x, SHAPERS["linear"], size=5))
    second = preview_processor(bake_lut(lambda x: x * x, SHAPERS["linear"], size=5))
    assert apply(first, [[0.5, 0.5, 0.5]])[0, 0] == pytest.approx(0.5)
    assert apply(second, [[0.5, 0.5, 0.5]])[0, 0] == pytest.approx(0.25, abs=0.02)


def test_size_below_two_is_refused():
    with pytest.raises(ValueError, match="size"):
        bake_lut(lambda x: x, SHAPERS["linear"], size=1)


# -- the engine's preview quality ------------------------------------------------------------------

def test_preview_bakes_the_structure_chain():
    exact = structure_chain().render(targets=["gam"])
    preview = structure_chain().render(targets=["gam"], quality="preview")
    assert exact.baked == [] and preview.baked == ["filt", "gam", "rec"]
    assert {"rec", "filt"} <= set(preview.fused) and "rec" not in preview.evaluated
    a, b = exact.outputs["gam"]["image"], preview.outputs["gam"]["image"]
    assert a.colorspace == b.colorspace
    assert not np.array_equal(a.rgb, b.rgb)
    assert np.percentile(np.abs(a.rgb - b.rgb), 90) < 0.05


def test_preview_and_exact_have_different_keys_and_share_no_cache():
    g = structure_chain()
    exact = g.render(targets=["gam"])
    preview = g.render(targets=["gam"], quality="preview")
    assert exact.keys["gam"] != preview.keys["gam"]
    assert exact.keys["fit"] == preview.keys["fit"]          # structures are the same
    again = g.render(targets=["gam"])
    np.testing.assert_array_equal(again.outputs["gam"]["image"].rgb,
                                  exact.outputs["gam"]["image"].rgb)
    assert not np.array_equal(preview.outputs["gam"]["image"].rgb,
                              exact.outputs["gam"]["image"].rgb)


def test_a_chain_of_ocio_transforms_is_fused_with_fast_math_in_preview():
    def chain():
        g = Graph()
        g.add("src", "pattern", kind="hue_sweep", width=32, height=8)
        g.add("cct", "colorspace", inputs={"image": "src"}, to="ACEScct")
        g.add("cdl", "cdl", inputs={"image": "cct"}, slope=[1.1, 1.0, 0.9], power=[1.2, 1.0, 0.8])
        g.add("back", "colorspace", inputs={"image": "cdl"}, to="ACEScg")
        return g
    exact = chain().render(targets=["back"])
    preview = chain().render(targets=["back"], quality="preview")
    assert preview.baked == [] and preview.fused == exact.fused == ["cct", "cdl"]
    assert preview.keys["src"] == exact.keys["src"] and preview.keys["back"] != exact.keys["back"]
    a, b = exact.outputs["back"]["image"].rgb, preview.outputs["back"]["image"].rgb
    # OCIO's fast log/exp/pow: about 2e-5 relative
    np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-6)
    assert not np.array_equal(a, b)


def test_transforms_next_to_a_structure_node_are_baked_with_it():
    g = structure_chain()
    g.add("ev", "exposure", inputs={"image": "src"}, stops=-0.5)
    g.nodes["rec"].inputs["image"] = "ev"
    g.add("sat", "saturation", inputs={"image": "gam"}, saturation=1.1, mix=0.5)
    exact = g.render(targets=["sat"])
    preview = g.render(targets=["sat"], quality="preview")
    assert preview.baked == ["ev", "filt", "gam", "rec", "sat"]
    d = np.abs(exact.outputs["sat"]["image"].rgb - preview.outputs["sat"]["image"].rgb)
    assert np.percentile(d, 90) < 0.05


def test_a_masked_node_and_a_target_split_the_baked_chain():
    g = structure_chain()
    g.add("matte", "pattern", kind="ramp", width=48, height=24, color=[1, 1, 1])
    g.nodes["filt"].inputs["mask"] = "matte"
    result = g.render(targets=["gam"], quality="preview")
    assert "filt" not in result.baked and {"rec", "gam"} <= set(result.baked)
    result = structure_chain().render(targets=["gam", "filt"], quality="preview")
    assert result.baked == ["filt", "gam", "rec"] and "filt" in result.outputs
    assert "filt" in result.evaluated and "gam" in result.evaluated


def test_preview_with_alpha_bakes_unpremultiplied_colour():
    from trinodes.color.image import Image
    from trinodes.engine.execute import Executor
    from trinodes.engine.fuse import fused_apply

    g = structure_chain()
    plain = g.render(targets=["gam"], quality="preview").outputs["gam"]["image"].rgb
    src = g.evaluate("src")
    alpha = np.linspace(0.25, 1.0, src.rgb.shape[1], dtype=np.float32)[None, :].repeat(
        src.rgb.shape[0], 0)
    rgba = Image(np.concatenate([src.rgb * alpha[..., None], alpha[..., None]], -1),
                 src.colorspace, ("R", "G", "B", "A"))
    ex = Executor(g, g.check(), quality="preview")
    ex.values = ex.run(["fit", "edit"]).outputs
    out = fused_apply(ex, ["rec", "filt", "gam"], rgba)
    assert out.channels == ("R", "G", "B", "A")
    np.testing.assert_array_equal(out.alpha, alpha)
    np.testing.assert_allclose(out.rgb / alpha[..., None], plain, atol=1e-5)


def test_unknown_quality_is_refused():
    with pytest.raises(ValueError, match="quality"):
        structure_chain().render(targets=["gam"], quality="draft")


def test_streamed_preview_equals_whole_frame_preview(tmp_path):
    src = tmp_path / "src.exr"
    write_image(src, structure_chain(64, 96, "hue_sweep").evaluate("src").rgb)

    def graph(out):
        g = structure_chain()                    # structures fitted to the pattern, not streamed
        g.add("plate", "read", path=str(src), colorspace="ACEScg")
        g.nodes["rec"].inputs["image"] = "plate"
        g.add("out", "write", inputs={"image": "gam"}, path=str(out), bit_depth="float")
        return g
    whole = graph(tmp_path / "whole.exr").render(quality="preview", stream_pixels=None)
    strips = graph(tmp_path / "strips.exr").render(quality="preview", stream_pixels=0,
                                                   strip_rows=16)
    assert whole.streamed == [] and {"plate", "rec", "gam"} <= set(strips.streamed)
    assert strips.baked == whole.baked == ["filt", "gam", "rec"]
    np.testing.assert_array_equal(read_image(tmp_path / "whole.exr", 3),
                                  read_image(tmp_path / "strips.exr", 3))


def test_a_bake_is_reused_while_only_the_image_changes(monkeypatch, tmp_path):
    import trinodes.engine.preview as preview

    calls = []
    real = preview.bake_chain
    monkeypatch.setattr(preview, "bake_chain", lambda *a, **k: calls.append(1) or real(*a, **k))
    fitted = structure_chain().evaluate("fit")
    fitted.save(str(tmp_path / "s.json"))
    g = Graph()
    g.add("src", "pattern", kind="hue_sweep", width=48, height=24, color=[0.8, 0.8, 0.8])
    g.add("s", "read_structure", path=str(tmp_path / "s.json"))
    g.add("edit", "edit_structure", inputs={"structure": "s"},
          edits=[{"triangle": 0, "rotate_deg": 30}])
    g.add("rec", "recolor", inputs={"image": "src", "source": "s", "target": "edit"})
    g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "edit"}, factor=0.5)
    first = g.render(targets=["filt"], quality="preview").outputs["filt"]["image"]
    g.nodes["src"].params["color"] = [0.5, 0.6, 0.7]              # a new "frame"
    second = g.render(targets=["filt"], quality="preview").outputs["filt"]["image"]
    assert len(calls) == 1 and not np.array_equal(first.rgb, second.rgb)
    g.nodes["filt"].params["factor"] = 0.25                       # a new look: baked again
    g.render(targets=["filt"], quality="preview")
    g.render(targets=["filt"], quality="preview", preview_size=17)
    assert len(calls) == 3
    fresh = Graph.from_dict(g.to_dict()).render(targets=["filt"], quality="preview")
    again = g.render(targets=["filt"], quality="preview")          # the cached bake
    np.testing.assert_array_equal(fresh.outputs["filt"]["image"].rgb,
                                  again.outputs["filt"]["image"].rgb)


def test_a_reused_bake_still_gives_its_nodes_warnings(tmp_path):
    structure_chain().evaluate("fit").save(str(tmp_path / "s.json"))
    g = Graph()
    g.add("src", "pattern", kind="hue_sweep", width=48, height=24, color=[0.8, 0.8, 0.8])
    g.add("s", "read_structure", path=str(tmp_path / "s.json"))
    g.add("edit", "edit_structure", inputs={"structure": "s"},
          edits=[{"triangle": 0, "rotate_deg": 170}])                # folds a sector
    g.add("rec", "recolor", inputs={"image": "src", "source": "s", "target": "edit"})
    first = g.render(targets=["rec"], quality="preview")
    g.nodes["src"].params["color"] = [0.7, 0.8, 0.9]                  # only the pixels change
    again = g.render(targets=["rec"], quality="preview")
    folds = [w for w in first.warnings if "folds" in w]
    assert folds and [w for w in again.warnings if "folds" in w] == folds
