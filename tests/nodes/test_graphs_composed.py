"""The composed example graphs of graphs/: they validate, and render at reduced size."""

import json
import os
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio
import pytest

from trinodes.engine import Graph

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GRAPHS = os.path.join(ROOT, "graphs")
OIIOTOOL = os.path.join(os.path.dirname(sys.executable), "oiiotool")
COMPOSED = ("recolor_layer_cdl", "luma_keyed_exposure", "matte_edit")
SMALL = "89x100"  # oranges.jpg is 709x800
SCALE = 100 / 800


def load(name):
    return Graph.load(os.path.join(GRAPHS, f"{name}.json"))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """Reduced copies of the demo photograph and of the painted matte."""
    folder = tmp_path_factory.mktemp("small")
    for src, dst in (("../trinodes/data/demo/oranges.jpg", "oranges.png"),
                     ("mattes/oranges_half.png", "matte.png")):
        subprocess.run([OIIOTOOL, os.path.join(GRAPHS, src), "--resize", SMALL, "-o",
                        str(folder / dst)], check=True, capture_output=True)
    return folder


def reduced(name, small, tmp_path):
    g = load(name)
    overrides = {"src.path": str(small / "oranges.png"), "out.path": str(tmp_path / "out.png")}
    if "matte" in g.nodes:
        overrides["matte.path"] = str(small / "matte.png")
    for node in g.nodes.values():
        if node.op == "mask_blur":  # blur radii scale with the image
            node.params["radius"] = node.params.get("radius", 2.0) * SCALE
    return g.with_overrides(overrides)


@pytest.mark.parametrize("name", COMPOSED)
def test_composed_graphs_validate_as_shipped(name):
    g = load(name)
    assert g.validate() == []
    assert g.nodes["src"].params["path"] == "../trinodes/data/demo/oranges.jpg"
    assert g.nodes["out"].params["path"].startswith("out/")
    with open(os.path.join(GRAPHS, f"{name}.json")) as fh:
        assert json.load(fh)["meta"]["title"]


@pytest.mark.parametrize("name", COMPOSED)
def test_composed_graphs_render_at_reduced_size(name, small, tmp_path):
    result = reduced(name, small, tmp_path).render()
    assert result.written == [str(tmp_path / "out.png")]
    spec = oiio.ImageInput.open(result.written[0]).spec()
    assert (spec.width, spec.height) == (89, 100)


def test_painted_matte_is_data_and_soft():
    g = load("matte_edit")
    matte = g.evaluate("matte")
    assert matte.colorspace == "Raw" and matte.size == (709, 800)
    values = matte.pixels[..., 0]
    assert values.max() == 1.0 and values.min() == 0.0
    assert 0.0 < np.mean((values > 0) & (values < 1)) < 0.05  # a soft rim


def test_matte_edit_changes_only_under_the_matte(small, tmp_path):
    g = reduced("matte_edit", small, tmp_path)
    src, comp = g.evaluate("src").pixels, g.evaluate("comp").pixels
    matte = g.evaluate("matte").pixels[..., 0]
    assert comp[matte == 0].tobytes() == src[matte == 0].tobytes()
    inside = matte == 1
    assert inside.any()
    assert np.all(comp[inside][:, 1] <= src[inside][:, 1])  # the graded half orange is redder


def test_luma_keyed_exposure_lifts_shadows_only(small, tmp_path):
    g = reduced("luma_keyed_exposure", small, tmp_path)
    src, lift = g.evaluate("src").pixels, g.evaluate("lift").pixels
    key = g.evaluate("soft").values
    gain = 1 + (2 ** 1.5 - 1) * key[..., None]  # the exposure blended by the blurred key
    np.testing.assert_allclose(lift, src * gain, rtol=1e-5, atol=1e-7)
    y = src @ [0.27, 0.67, 0.06]
    assert key[y < 0.01].mean() > 0.8 and key[y > 0.2].mean() < 0.05


def test_recolor_is_restricted_to_its_structure_layer(small, tmp_path):
    g = reduced("recolor_layer_cdl", small, tmp_path)
    src, recolored = g.evaluate("src").pixels, g.evaluate("recolor").pixels
    layer = g.evaluate("layer").values
    assert recolored[layer == 0].tobytes() == src[layer == 0].tobytes()
    assert (layer == 0).any() and (layer > 0.5).any()
    changed = np.abs(recolored - src).max(axis=-1) > 1e-4
    assert changed[layer > 0.5].mean() > 0.5
    assert g.evaluate("cdl").colorspace == "ACEScct"
