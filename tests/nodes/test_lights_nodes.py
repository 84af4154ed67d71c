"""The illuminant-mixture nodes in graphs: fit_illuminants, balance, relight, read_lights and
write_lights. Defaults pass through where that is meaningful (balance -> relight without an
override, K = 1 white), parameters change the output and its content key, the weights are a data
image that writes and reads back exactly, and bad input is one error naming its field."""

import json

import numpy as np
import OpenImageIO as oiio
import pytest
from lights_scenes import render_lit_spheres
from registered import registered

from trinodes.color.image import Image
from trinodes.engine import Node, Output, String
from trinodes.engine.cache import DiskCache
from trinodes.engine.graph import Graph
from trinodes.errors import NodeError, TrinodesError
from trinodes.method.lights import Lights

SCENE = render_lit_spheres(size=48, noise=0.001, seed=1)
REC709 = {"config": "trinodes://rec709"}
WORK = "Linear Rec.709 (sRGB)"  # its working space, resolved
IMAGES = {}


class LitSource(Node):
    """Test source: the array registered under ``name`` in IMAGES, in the working space."""

    op = "test_lit"
    outputs = (Output("image"),)
    params = (String("name", "scene"),)

    def compute(self, inputs, p, ctx):
        return {"image": Image(IMAGES[p.name], ctx.color.working_space)}


@pytest.fixture(scope="module", autouse=True)
def test_nodes():
    IMAGES["scene"] = SCENE.image
    rgba = np.concatenate([SCENE.image, np.full(SCENE.image.shape[:2] + (1,), 0.5, np.float32)],
                          axis=2)
    rgba[:, :, :3] *= rgba[:, :, 3:]
    IMAGES["rgba"] = rgba
    IMAGES["small"] = SCENE.image[:24, :24]
    with registered(LitSource):
        yield


def graph(src="scene", fit=None, relight=None, color=REC709):
    g = Graph(color=dict(color))
    g.add("src", "test_lit", name=src)
    g.add("fit", "fit_illuminants", inputs={"image": "src"}, **(fit or {}))
    wiring = {"lights": "fit.lights", "weights": "fit.weights"}
    g.add("bal", "balance", inputs={"image": "src", **wiring})
    g.add("rel", "relight", inputs={"image": "bal", **wiring}, **(relight or {}))
    return g


@pytest.fixture(scope="module")
def fitted():
    g = graph()
    return g, g.render(targets=["fit", "bal", "rel"])


def angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_fit_gives_lights_and_data_weights_summing_to_one(fitted):
    _, result = fitted
    lights, weights = result.outputs["fit"]["lights"], result.outputs["fit"]["weights"]
    assert isinstance(lights, Lights) and lights.k == 2
    assert lights.working_space == WORK
    for got, true in zip(lights.colors, SCENE.lights, strict=False):
        assert angle_deg(got, true) < 2.0
    assert weights.channels == ("w0", "w1") and weights.colorspace == "Raw"
    assert weights.pixels.dtype == np.float32 and weights.size == (SCENE.image.shape[1],
                                                                   SCENE.image.shape[0])
    assert np.abs(weights.pixels.sum(axis=-1) - 1).max() < 1e-6
    lit = SCENE.irradiance.sum(-1) >= 0.01 * SCENE.irradiance.sum(-1).max()
    assert np.abs(weights.pixels[..., 0] - SCENE.weights[..., 0])[lit].mean() < 0.05


def test_balance_then_relight_without_override_is_the_identity(fitted):
    _, result = fitted
    back = result.outputs["rel"]["image"]
    assert back.colorspace == WORK
    assert np.abs(back.pixels - SCENE.image).max() < 1e-6
    balanced = result.outputs["bal"]["image"].pixels
    assert np.abs(balanced - SCENE.image).max() > 0.01  # balance does change the image


def test_alpha_is_kept_and_colour_balanced_unpremultiplied():
    g = graph("rgba")
    result = g.render(targets=["bal", "rel"])
    assert result.outputs["rel"]["image"].channels == ("R", "G", "B", "A")
    assert np.abs(result.outputs["rel"]["image"].pixels - IMAGES["rgba"]).max() < 1e-6
    plain = graph().render(targets=["bal"]).outputs["bal"]["image"].pixels
    bal = result.outputs["bal"]["image"].pixels
    assert np.array_equal(bal[..., 3], IMAGES["rgba"][..., 3])
    assert np.allclose(bal[..., :3], plain * 0.5, atol=1e-6)


def test_one_white_light_is_the_identity_bit_for_bit():
    g = graph(fit={"given_lights": [[1.0, 1.0, 1.0]]})
    result = g.render(targets=["fit", "bal", "rel"])
    assert result.outputs["fit"]["weights"].channels == ("w0",)
    assert np.all(result.outputs["fit"]["weights"].pixels == 1.0)
    assert np.array_equal(result.outputs["bal"]["image"].pixels, SCENE.image)
    assert np.array_equal(result.outputs["rel"]["image"].pixels, SCENE.image)


def test_given_lights_of_one_colour_balance_as_one_light():
    warm = SCENE.lights[0].tolist()
    one = graph(fit={"given_lights": [warm]}).render(targets=["bal"]).outputs["bal"]["image"]
    two = graph(fit={"given_lights": [warm, warm]}).render(targets=["bal"]).outputs["bal"]["image"]
    assert np.abs(one.pixels - two.pixels).max() < 1e-4


@pytest.mark.parametrize("node, params", [
    ("fit", {"smoothness": 4.0}),
    ("fit", {"count": 1}),
    ("fit", {"given_lights": SCENE.lights.tolist()}),
    ("rel", {"lights_override": [None, [1.0, 1.0, 1.0]]}),
    ("rel", {"mix": 0.5, "lights_override": [[1.0, 1.0, 1.0], None]}),
])
def test_changing_a_parameter_changes_the_output_and_its_key(fitted, node, params):
    g0, before = fitted
    g = g0.with_overrides({f"{node}.{k}": v for k, v in params.items()})
    after = g.render(targets=["rel", "fit"])
    assert after.keys[node] != before.keys[node] and after.keys["rel"] != before.keys["rel"]
    if node == "fit":
        a, b = after.outputs["fit"]["weights"].pixels, before.outputs["fit"]["weights"].pixels
        assert a.shape != b.shape or np.abs(a - b).max() > 1e-4
    else:
        assert np.abs(after.outputs["rel"]["image"].pixels - SCENE.image).max() > 1e-3


def test_a_changed_light_relights_only_where_it_falls(fitted):
    g0, before = fitted
    weights = before.outputs["fit"]["weights"].pixels
    relit = g0.with_overrides({"rel.lights_override": [None, [1.0, 1.0, 1.0]]}) \
        .render(targets=["rel"]).outputs["rel"]["image"].pixels
    only_warm = weights[..., 1] == 0
    assert only_warm.any()
    assert np.abs(relit[only_warm] - before.outputs["rel"]["image"].pixels[only_warm]).max() == 0


def test_mask_restricts_relight(fitted):
    g = fitted[0].with_overrides({"rel.lights_override": [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]})
    g.add("matte", "pattern", kind="constant", width=SCENE.image.shape[1],
          height=SCENE.image.shape[0], color=[0.0, 0.0, 0.0])
    g.nodes["rel"].inputs["mask"] = "matte"
    g.nodes["rel"].params["mask_channel"] = "R"
    out = g.render(targets=["rel", "bal"]).outputs
    assert np.array_equal(out["rel"]["image"].pixels, out["bal"]["image"].pixels)


def test_weights_write_as_float_exr_data_and_read_back_equal(fitted, tmp_path):
    g = fitted[0]
    g.add("w", "write", inputs={"image": "fit.weights"}, path=str(tmp_path / "w.exr"),
          bit_depth="float")
    g.add("l", "write_lights", inputs={"lights": "fit.lights"}, path=str(tmp_path / "l.json"))
    result = g.render(targets=["fit", "w", "l"])
    weights = result.outputs["fit"]["weights"].pixels
    inp = oiio.ImageInput.open(str(tmp_path / "w.exr"))
    spec = inp.spec()
    stored = inp.read_image(oiio.FLOAT)
    inp.close()
    assert tuple(spec.channelnames) == ("w0", "w1") and str(spec.format) == "float"
    assert spec.get_string_attribute("oiio:ColorSpace") in ("Raw", "data")  # tagged as data
    assert np.array_equal(stored, weights)
    back = Graph(color=REC709)
    back.add("w", "read", path=str(tmp_path / "w.exr"))
    back.add("l", "read_lights", path=str(tmp_path / "l.json"))
    back.add("src", "test_lit")
    back.add("bal", "balance", inputs={"image": "src", "lights": "l", "weights": "w"})
    out = back.render(targets=["w", "l", "bal"]).outputs
    assert out["w"]["image"].channels == ("w0", "w1") and out["w"]["image"].colorspace == "Raw"
    assert np.array_equal(out["w"]["image"].pixels, weights)
    assert out["l"]["lights"] == result.outputs["fit"]["lights"]
    assert np.array_equal(out["bal"]["image"].pixels,
                          fitted[1].outputs["bal"]["image"].pixels)


def test_lights_json_file_form(tmp_path, fitted):
    g = fitted[0]
    g.add("l", "write_lights", inputs={"lights": "fit.lights"}, path=str(tmp_path / "l.json"))
    g.render(targets=["l"])
    d = json.loads((tmp_path / "l.json").read_text())
    assert d["trinodes_lights"] == 1 and d["working_space"] == WORK
    assert len(d["lights"]) == 2 and d["meta"]["fit"]["given"] is False
    assert [p.name for p in tmp_path.iterdir()] == ["l.json"]  # no temporary file left


def test_the_disk_cache_keeps_lights_exactly(tmp_path):
    lights = Lights([[1.2, 1.0, 0.7], [0.8, 1.0, 1.3]], "ACEScg", [0.2722, 0.6741, 0.0537])
    cache = DiskCache(str(tmp_path))
    assert cache.put("k", {"lights": lights})
    back = cache.get("k")["lights"]
    assert np.array_equal(back.colors, lights.colors) and back.working_space == "ACEScg"


# -- bad input ------------------------------------------------------------------------------------

def messages(g):
    return [str(i) for i in g.validate()]


@pytest.mark.parametrize("node, param, value, where", [
    ("fit", "given_lights", [[1.0, 1.0, 1.0], [1.0, 0.5, 0.0]],
     "/nodes/fit/params/given_lights/1/2: component must be > 0"),
    ("fit", "given_lights", [[1.0, -1.0, 1.0]], "/nodes/fit/params/given_lights/0/1: component"),
    ("fit", "given_lights", [], "/nodes/fit/params/given_lights: expected null or a non-empty"),
    ("fit", "given_lights", [[1, 1]], "/nodes/fit/params/given_lights/0: expected a colour"),
    ("fit", "count", 3, "/nodes/fit/params/count: 3 is above the maximum 2"),
    ("fit", "smoothness", -1.0, "/nodes/fit/params/smoothness: -1.0 is below the minimum"),
    ("rel", "lights_override", [None, [0.0, 1.0, 1.0]],
     "/nodes/rel/params/lights_override/1/0: component must be > 0"),
])
def test_bad_parameters_are_one_issue_naming_the_field(node, param, value, where):
    problems = messages(graph().with_overrides({f"{node}.{param}": value}))
    assert len(problems) == 1 and problems[0].startswith(where), problems


def test_an_override_of_the_wrong_length_names_it(fitted):
    g = fitted[0].with_overrides({"rel.lights_override": [None]})
    with pytest.raises(NodeError, match=r"^/nodes/rel: lights_override: 1 entries but the "
                                        r"lights are 2$"):
        g.render(targets=["rel"])


def test_weights_of_another_count_of_lights_are_refused():
    g = graph()
    g.add("one", "fit_illuminants", inputs={"image": "src"}, count=1)
    g.nodes["bal"].inputs["weights"] = "one.weights"
    with pytest.raises(NodeError, match=r"^/nodes/bal: weights: 1 channels \(w0\) but the "
                                        r"lights are 2$"):
        g.render(targets=["bal"])


def test_weights_of_another_size_or_without_weight_channels_are_refused():
    g = graph()
    g.add("other", "test_lit", name="small")
    g.add("w", "fit_illuminants", inputs={"image": "other"})
    g.nodes["bal"].inputs["weights"] = "w.weights"
    with pytest.raises(NodeError, match=r"^/nodes/bal: weights: 24x24 but the image is 144x96"):
        g.render(targets=["bal"])
    g.nodes["bal"].inputs["weights"] = "src"
    with pytest.raises(NodeError, match=r"^/nodes/bal: weights: expected the channels w0..w1"):
        g.render(targets=["bal"])


def test_a_colour_node_refuses_the_weights_image():
    g = graph()
    g.add("ev", "exposure", inputs={"image": "fit.weights"}, stops=1.0)
    with pytest.raises(NodeError, match=r"^/nodes/ev: image: a data image of channels w0, w1 "
                                        r"has no colour$"):
        g.render(targets=["ev"])


def test_lights_of_another_working_space_are_refused(tmp_path):
    path = tmp_path / "l.json"
    path.write_text(json.dumps({"trinodes_lights": 1, "working_space": "ACEScg",
                                "lights": [[1.2, 1.0, 0.7], [0.8, 1.0, 1.3]]}))
    g = graph()
    g.add("l", "read_lights", path=str(path))
    g.nodes["bal"].inputs["lights"] = "l"
    with pytest.raises(NodeError, match=r"^/nodes/l: lights: working_space is 'ACEScg' but the "
                                        r"graph's working space is 'Linear Rec.709 \(sRGB\)'$"):
        g.render(targets=["bal"])


def test_a_bad_lights_file_names_the_file_and_field(tmp_path):
    path = tmp_path / "l.json"
    path.write_text(json.dumps({"trinodes_lights": 1, "lights": [[1.2, 1.0, 0.7], [0.8, 0, 1]]}))
    g = Graph(color=REC709)
    g.add("l", "read_lights", path=str(path))
    with pytest.raises(TrinodesError, match=r"l.json: lights\[1\]\[1\]: component must be > 0"):
        g.evaluate("l")
    path.write_text("{not json")
    with pytest.raises(TrinodesError, match=r"l.json: not valid JSON"):
        g.evaluate("l")


def test_a_failed_lights_write_leaves_no_file(tmp_path, fitted):
    target = tmp_path / "l.json"
    target.mkdir()
    g = fitted[0]
    g.add("l", "write_lights", inputs={"lights": "fit.lights"}, path=str(target))
    with pytest.raises(TrinodesError, match="is a folder, not a lights file"):
        g.render(targets=["l"])
    assert list(tmp_path.iterdir()) == [target]


def test_the_example_graph_renders_at_reduced_size(tmp_path):
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    folder = os.path.join(root, "graphs")
    small = tmp_path / "oranges.png"
    subprocess.run([os.path.join(os.path.dirname(sys.executable), "oiiotool"),
                    os.path.join(folder, "../trinodes/data/demo/oranges.jpg"), "--resize",
                    "178x200", "-o", str(small)], check=True, capture_output=True)
    g = Graph.load(os.path.join(folder, "relight_balance.json"))
    assert g.validate() == []
    assert all(g.nodes[n].params["path"].startswith("out/")
               for n in ("out", "weights", "save_lights"))
    g = g.with_overrides({"src.path": str(small), "out.path": str(tmp_path / "out.png"),
                          "weights.path": str(tmp_path / "w.exr"),
                          "save_lights.path": str(tmp_path / "l.json")})
    result = g.render()
    assert sorted(result.written) == sorted(str(tmp_path / n) for n in ("out.png", "w.exr",
                                                                       "l.json"))
