"""The structure nodes in graphs: defaults pass through, parameters change output and key,
colour-space handling, alpha, structure files and bad input."""

import json
import os

import numpy as np
import PyOpenColorIO as ocio
import pytest
from registered import registered
from synthetic import render_spheres

from trinodes.color.image import Image
from trinodes.engine import Node, Output
from trinodes.engine.graph import Graph
from trinodes.errors import NodeError, ValidationError
from trinodes.method.structure import Structure

DIFFUSE = [[0.7, 0.2, 0.1], [0.15, 0.6, 0.2], [0.1, 0.2, 0.7]]
IMAGES = {}


class ArraySource(Node):
    """Test source: the array registered under ``name`` in IMAGES."""

    op = "test_array"
    outputs = (Output("image"),)
    from trinodes.engine import String
    params = (String("name", "spheres"), String("space", ""))

    def compute(self, inputs, p, ctx):
        image = IMAGES[p.name]
        space = ctx.color.resolve_space(p.space) if p.space else ctx.color.working_space
        return {"image": Image(image, space)}


@pytest.fixture(scope="module", autouse=True)
def test_nodes():
    with registered(ArraySource):
        yield


@pytest.fixture(scope="module", autouse=True)
def images():
    spheres, vertices, white = render_spheres(DIFFUSE, size=48, noise=0.002)
    IMAGES["spheres"] = spheres
    IMAGES["vertices"] = vertices
    rgba = np.concatenate([spheres, np.full(spheres.shape[:2] + (1,), 0.5, np.float32)], axis=2)
    rgba[:, :, :3] *= rgba[:, :, 3:]
    IMAGES["rgba"] = rgba
    IMAGES["black"] = np.zeros((16, 16, 3), np.float32)
    return IMAGES


def base(src="spheres", **fit):
    g = Graph()
    g.add("src", "test_array", name=src)
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3, **fit)
    return g


def hue_error(structure, vertices):
    frame = structure.frame
    truth = frame.to_cylindrical(np.asarray(vertices))[0]
    d = np.degrees(np.angle(np.exp(1j * (structure.angles()[:, None] - truth[None, :]))))
    return np.abs(d).min(axis=1).max()


def test_fit_finds_the_sphere_hues_and_names_them():
    s = base().evaluate("fit")
    assert s.k == 3 and hue_error(s, IMAGES["vertices"]) < 1.0
    assert sorted(s.names) == sorted(set(s.names)) and s.working_space == "ACEScg"
    assert s.meta["fit"]["converged"]


def test_fit_parameters_change_the_key():
    g = base()
    k1 = g.render(targets=["fit"]).keys["fit"]
    g.nodes["fit"].params["min_chroma"] = 0.05
    assert g.render(targets=["fit"]).keys["fit"] != k1


def test_fit_on_a_black_image_is_a_clear_error():
    with pytest.raises(NodeError, match=r"/nodes/fit: .*chromatic"):
        base("black").evaluate("fit")


def test_fit_ignores_transparent_pixels():
    g = Graph()
    g.add("src", "test_array", name="rgba")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    assert hue_error(g.evaluate("fit"), IMAGES["vertices"]) < 1.0


def edit_graph(edits):
    g = base()
    g.add("edit", "edit_structure", inputs={"structure": "fit"}, edits=edits)
    g.add("rec", "recolor", inputs={"image": "src", "source": "fit", "target": "edit"})
    return g


def test_edit_without_edits_and_recolor_to_itself_pass_through():
    g = edit_graph([])
    assert g.evaluate("edit") == g.evaluate("fit")
    np.testing.assert_allclose(g.evaluate("rec").rgb, IMAGES["spheres"], atol=1e-5)


def test_recolor_changes_with_the_edit_and_its_key():
    g = edit_graph([{"triangle": 0, "rotate_deg": 30}])
    moved = g.render(targets=["rec"])
    g2 = edit_graph([{"triangle": 0, "rotate_deg": 31}])
    assert g2.render(targets=["rec"]).keys["rec"] != moved.keys["rec"]
    assert np.abs(moved.outputs["rec"]["image"].rgb - IMAGES["spheres"]).max() > 0.05


def test_edits_are_validated_before_rendering():
    issues = [str(i) for i in edit_graph([{"triangle": 0, "rotate_deg": "a lot"}]).validate()]
    assert len(issues) == 1 and issues[0].startswith("/nodes/edit/params/edits:")
    assert "rotate_deg" in issues[0]


def test_recolor_converts_a_differently_tagged_input_and_keeps_alpha():
    ctx_space = "ACEScct"
    g = Graph()
    g.add("src", "test_array", name="rgba")
    g.add("log", "colorspace", inputs={"image": "src"}, to=ctx_space)
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    g.add("rec", "recolor", inputs={"image": "log", "source": "fit", "target": "fit"})
    out = g.evaluate("rec")
    assert out.colorspace == "ACEScg"
    np.testing.assert_array_equal(out.alpha, IMAGES["rgba"][:, :, 3])
    np.testing.assert_allclose(out.rgb, IMAGES["rgba"][:, :, :3], atol=2e-5)


def test_recolor_with_a_different_k_is_a_clear_error(tmp_path):
    path = tmp_path / "two.json"
    Structure((0, 0, 0), (1, 1, 1), DIFFUSE[:2]).save(str(path))
    g = base()
    g.add("other", "read_structure", path=str(path))
    g.add("rec", "recolor", inputs={"image": "src", "source": "fit", "target": "other"})
    with pytest.raises(NodeError, match="2 triangles but source has 3"):
        g.evaluate("rec")


def test_structure_files_round_trip_and_check_the_working_space(tmp_path):
    path = tmp_path / "s.json"
    g = base()
    g.add("save", "write_structure", inputs={"structure": "fit"}, path=str(path))
    result = g.render()
    assert result.written == [str(path)] and json.loads(path.read_text())["trinodes_structure"] == 1
    again = base()           # a graph writing and reading one file is refused (test_validate)
    again.add("load", "read_structure", path=str(path))
    assert again.evaluate("load") == g.evaluate("fit")
    other = Graph(color={"config": "trinodes://rec709"})
    other.add("load", "read_structure", path=str(path))
    with pytest.raises(NodeError, match="working_space"):
        other.evaluate("load")


def test_filter_factor_one_is_the_identity_and_zero_projects():
    g = base()
    g.add("f", "structural_filter", inputs={"image": "src", "structure": "fit"})
    np.testing.assert_allclose(g.evaluate("f").rgb, IMAGES["spheres"], atol=1e-6)
    g.nodes["f"].params["factor"] = 0.0
    projected = g.evaluate("f").rgb
    assert np.abs(projected - IMAGES["spheres"]).max() > 1e-3


def test_filter_factor_list_must_match_k():
    g = base()
    g.add("f", "structural_filter", inputs={"image": "src", "structure": "fit"}, factor=[1, 0.5])
    with pytest.raises(NodeError, match="factor has 2 values for 3 triangles"):
        g.evaluate("f")


def gamut_graph(**params):
    IMAGES["wide"] = np.array([[[1.4, 0.2, -0.1], [0.5, 0.4, 0.3], [0.2, 1.2, 0.1]]], np.float32)
    g = Graph()
    g.add("src", "test_array", name="wide")
    g.add("g", "gamut_reproject", inputs={"image": "src"}, **params)
    return g


def test_gamut_leaves_in_gamut_colours_alone_and_brings_others_in():
    out = gamut_graph().evaluate("g").rgb
    np.testing.assert_array_equal(out[0, 1], IMAGES["wide"][0, 1])
    assert out.min() >= 0 and out.max() <= 1


def test_gamut_aces_rgc_matches_the_ocio_builtin():
    out = gamut_graph(method="aces_rgc").evaluate("g").rgb
    cfg = ocio.Config.CreateFromFile("ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4")
    group = ocio.GroupTransform([ocio.ColorSpaceTransform("ACEScg", "ACES2065-1"),
                                 ocio.BuiltinTransform("ACES-LMT - ACES 1.3 Reference Gamut Compression"),
                                 ocio.ColorSpaceTransform("ACES2065-1", "ACEScg")])
    cpu = cfg.getProcessor(group).getDefaultCPUProcessor()
    expected = IMAGES["wide"].copy().reshape(-1, 3)
    cpu.apply(ocio.PackedImageDesc(expected, 3, 1, 3))
    np.testing.assert_allclose(out.reshape(-1, 3), expected, atol=1e-4)


def test_gamut_in_another_linear_space_and_a_non_linear_one_is_refused():
    out = gamut_graph(gamut="Linear Rec.709 (sRGB)").evaluate("g").rgb
    np.testing.assert_array_equal(out[0, 1], IMAGES["wide"][0, 1])
    issues = [str(i) for i in gamut_graph(gamut="ACEScct").validate()]
    assert issues == ["/nodes/g/params/gamut: 'ACEScct' is not a linear colour space"]


def test_nan_pixels_stay_put_under_gamut_and_pass_through():
    IMAGES["nan"] = np.array([[[np.nan, 0.5, 0.5], [2.0, 0.5, 0.5]]], np.float32)
    g = Graph()
    g.add("src", "test_array", name="nan")
    g.add("g", "gamut_reproject", inputs={"image": "src"})
    out = g.evaluate("g").rgb
    assert np.isnan(out[0, 0, 0]) and np.isfinite(out[0, 1]).all()


def test_gamut_axis_is_converted_into_the_gamut_space():
    # out of the Rec.709 gamut, under a warm white that stays inside it
    IMAGES["warm"] = np.array([[[0.9, 0.6, 0.1], [0.6, 0.5, 0.4]]], np.float32)
    g = Graph()
    g.add("src", "test_array", name="warm")
    white = [0.9, 0.8, 0.7]
    g.add("g", "gamut_reproject", inputs={"image": "src"}, gamut="Linear Rec.709 (sRGB)",
          white=white)
    out = g.evaluate("g").rgb.astype(np.float64)
    from trinodes.method.frame import Frame

    frame = Frame.from_axis((0, 0, 0), white)
    before, after = frame.to_cylindrical(IMAGES["warm"][0, 0]), frame.to_cylindrical(out[0, 0])
    assert abs(before[0] - after[0]) < 1e-4  # the hue about the given axis is kept


def test_aces_rgc_takes_no_gamut_or_hdr():
    issues = [str(i) for i in gamut_graph(method="aces_rgc", hdr=True).validate()]
    assert issues == ["/nodes/g/params/hdr: aces_rgc compresses towards ACEScg (AP1) and takes no "
                      "gamut or hdr"]


# -- k auto and near-coincident triangles ----------------------------------------------------

PIGS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "pigs.jpg")


def photo_fit(k, **fit):
    g = Graph()
    g.add("src", "read", path=PIGS, colorspace="sRGB Encoded Rec.709 (sRGB)")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=k, **fit)
    return g


def test_k_auto_in_a_graph_counts_the_spheres():
    g = Graph()
    g.add("src", "test_array", name="spheres")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k="auto")
    s = g.evaluate("fit")
    assert s.k == 3 and s.meta["fit"]["auto_k"]["k"] == 3


def test_k_is_a_number_or_auto():
    g = Graph()
    g.add("src", "test_array", name="spheres")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k="many")
    with pytest.raises(ValidationError, match=r"/nodes/fit/params/k: expected an integer or "
                                              r"'auto', got 'many'"):
        g.check()


def test_near_coincident_triangles_are_a_warning_naming_them():
    result = photo_fit(4).render(targets=["fit"])
    s = result.outputs["fit"]["structure"]
    pair = s.meta["fit"]["coincident"][0]
    assert pair["separation_deg"] < 5.0
    lines = [w for w in result.warnings if "nearly the same triangle twice" in w]
    assert len(lines) == 1 and lines[0].startswith("/nodes/fit: triangles ")
    assert "fit fewer (k=3) or set merge: true" in lines[0]


def test_merge_returns_fewer_separated_triangles():
    forced = photo_fit(4).evaluate("fit")
    merged_graph = photo_fit(4, merge=True)
    result = merged_graph.render(targets=["fit"])
    merged = result.outputs["fit"]["structure"]
    assert merged.k < forced.k
    theta = merged.angles()
    gaps = np.degrees(np.abs(np.angle(np.exp(1j * (theta[:, None] - theta[None, :])))))
    assert gaps[np.triu_indices(merged.k, 1)].min() >= 5.0
    assert merged.meta["fit"]["coincident_merged"]
    assert not [w for w in result.warnings if "nearly the same triangle" in w]


def test_well_separated_fits_give_no_warning():
    result = base().render(targets=["fit"])
    assert "coincident" not in result.outputs["fit"]["structure"].meta["fit"]
    assert not [w for w in result.warnings if "nearly the same" in w]


def test_separation_parameters_change_the_key():
    graphs = [base(**p) for p in ({}, {"merge": True}, {"min_separation_deg": 10.0})]
    keys = {g.render(targets=["fit"]).keys["fit"] for g in graphs}
    assert len(keys) == 3


def test_merge_is_refused_in_track_mode():
    g = base(merge=True, mode="track", structures="track/s.####.json")
    with pytest.raises(ValidationError, match=r"/nodes/fit/params/merge: merge changes the number "
                                              r"of triangles"):
        g.check()


def _edited_structure_graph(tmp_path, edits, fitted=False):
    from graph_files import write_graph

    Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.3, 0.1], [0.1, 0.3, 0.8]],
              names=["warm", "cool"]).save(str(tmp_path / "s.json"))
    structure = ({"op": "fit_structure", "inputs": {"image": "src"}, "params": {"k": 2}}
                 if fitted else {"op": "read_structure", "params": {"path": "s.json"}})
    return write_graph(tmp_path / "g.json", {
        "src": {"op": "pattern", "params": {"kind": "hue_sweep", "width": 16, "height": 8}},
        "s": structure,
        "edit": {"op": "edit_structure", "inputs": {"structure": "s"}, "params": {"edits": edits}},
        "more": {"op": "edit_structure", "inputs": {"structure": "edit"},
                 "params": {"edits": [{"triangle": "cool", "rotate_deg": 5}]}},
        "rec": {"op": "recolor", "inputs": {"image": "src", "source": "s", "target": "more"}},
        "out": {"op": "write", "inputs": {"image": "rec"}, "params": {"path": "out.exr"}}})


def test_validate_finds_a_triangle_out_of_range_of_a_structure_file(tmp_path, capsys):
    from trinodes.cli import main

    good = _edited_structure_graph(tmp_path, [{"triangle": 1, "rotate_deg": 10}])
    assert main(["validate", str(good)]) == 0
    capsys.readouterr()
    bad = _edited_structure_graph(tmp_path, [{"triangle": 5, "rotate_deg": 10}])
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err and "/nodes/edit/params/edits" in err
    assert "index 5 out of range for k=2" in err and "s.json" in err
    assert main(["render", str(bad), "--quiet"]) == 2           # refused before any pixel
    assert "/nodes/edit/params/edits" in capsys.readouterr().err
    assert not (tmp_path / "out.exr").exists()


def test_a_triangle_out_of_range_of_a_fit_is_a_one_line_render_error(tmp_path, capsys):
    from trinodes.cli import main

    bad = _edited_structure_graph(tmp_path, [{"triangle": 5, "rotate_deg": 10}], fitted=True)
    assert main(["validate", str(bad)]) == 0                   # k is known once fitted
    capsys.readouterr()
    assert main(["render", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and str(bad) in err
    assert "/nodes/edit/params/edits" in err and "index 5 out of range for k=2" in err


def test_bins_auto_lets_the_fit_choose_its_grid_and_a_number_fixes_it():
    g = base()
    assert g.nodes["fit"].params.get("bins", "auto") == "auto"
    key = g.render(targets=["fit"]).keys["fit"]
    assert g.evaluate("fit").meta["fit"]["bins"] in ([720, 32, 32], [360, 16, 8])
    g.nodes["fit"].params["bins"] = 32
    assert g.evaluate("fit").meta["fit"]["bins"] == [360, 16, 16]
    assert g.render(targets=["fit"]).keys["fit"] != key
    g.nodes["fit"].params["bins"] = "fine"
    with pytest.raises(ValidationError, match=r"/nodes/fit/params/bins: expected an integer or "
                                              r"'auto'"):
        g.check()
