"""Every fast path against its reference, so that speed never changes results silently.

Scenes: shaded spheres with a known structure (tests/synthetic.py) and the test photographs
(box-downsampled by 4 to keep the suite fast). Tolerances:

- numba chain (recolor -> structural_filter -> gamut_reproject, through the graph) against the
  float64 ``*_reference`` functions: 3e-5 absolute (each kernel is within 1e-5 of its reference;
  three in a row). Colours within the nearest-triangle tie band are left out (there the choice may
  differ by rounding; tests/method/test_filter.py).
- streamed against whole-frame renders, exact and preview: bit for bit.
- fused OCIO chain against node by node: 2e-5 absolute (OCIO's own optimisation of the merged ops).
- binned (and streamed, strip histograms) fit against the every-pixel fit: vertex hues within 0.5°.
- preview (log shaper) against exact, max-channel |diff| on the downsampled photographs (whose
  colours are less smooth than the full-size ones measured in docs/speed.md): 33^3 p99 <= 0.1,
  max <= 0.25; 65^3 p99 <= 0.06 and no worse than 33^3.
"""

import numpy as np
import pytest
from image_files import read_image, write_image
from synthetic import render_spheres

from trinodes.engine.graph import Graph
from trinodes.method.distance import triangle_distance
from trinodes.method.edit import edit_structure
from trinodes.method.filter import structural_filter_reference
from trinodes.method.fit import fit_structure
from trinodes.method.gamut import gamut_reproject_reference
from trinodes.method.recolor import recolor_reference
from trinodes.method.structure import Structure

PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")
CHAIN_TOL = 3e-5
#: Colours whose two smallest squared triangle distances differ by less than this times
#: ``|c - b|^2`` may go to either triangle (float32 rounding): left out of the comparison.
TIE_BAND = 3e-6


def angle_error_deg(a, b):
    return np.abs((np.degrees(np.asarray(a) - np.asarray(b)) + 180.0) % 360.0 - 180.0)


def scene(kind, photo, tmp_path):
    """``(plate path, image)`` of a sphere scene or a downsampled photograph."""
    if kind == "spheres":
        img = render_spheres([(0.8, 0.25, 0.1), (0.2, 0.7, 0.25), (0.15, 0.25, 0.8)],
                             size=48, noise=0.003).image
    else:
        img = np.array(photo(kind, 4))
    path = tmp_path / "plate.exr"
    write_image(path, img)
    return path, read_image(path, 3)


def structures(img, folder):
    source = fit_structure(img, k=3, working_space="ACEScg")
    target = edit_structure(source, [{"triangle": 0, "rotate_deg": 30},
                                     {"triangle": 1, "scale_radius": 1.3}])
    source.save(str(folder / "source.json"))
    target.save(str(folder / "target.json"))
    return source, target


def chain_graph(plate, folder, out=None):
    g = Graph(color={"working_space": "ACEScg"})
    g.add("plate", "read", path=str(plate), colorspace="ACEScg")
    g.add("s", "read_structure", path=str(folder / "source.json"))
    g.add("t", "read_structure", path=str(folder / "target.json"))
    g.add("rec", "recolor", inputs={"image": "plate", "source": "s", "target": "t"})
    g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "t"}, factor=0.5)
    g.add("gam", "gamut_reproject", inputs={"image": "filt"})
    if out is not None:
        g.add("out", "write", inputs={"image": "gam"}, path=str(out), bit_depth="float")
    return g


def clear_of_ties(c, s):
    c = np.asarray(c, np.float64).reshape(-1, 3)
    d2 = np.sort(np.stack([triangle_distance(c, s.black, s.white, t)[0] for t in s.vertices]) ** 2,
                 axis=0)
    band = TIE_BAND * np.einsum("nc,nc->n", c - s.black, c - s.black)
    return d2[1] - d2[0] > band


SCENES = ("spheres",) + PHOTOS


@pytest.mark.parametrize("kind", SCENES)
def test_graph_chain_matches_the_float64_references(photo, tmp_path, kind):
    plate, img = scene(kind, photo, tmp_path)
    source, target = structures(img, tmp_path)
    fast = chain_graph(plate, tmp_path).evaluate("gam").rgb.reshape(-1, 3)
    rec = recolor_reference(img, source, target)
    ref = gamut_reproject_reference(structural_filter_reference(rec, target, 0.5),
                                    target.black, target.white).reshape(-1, 3)
    bad = np.abs(fast - ref).max(axis=-1) > CHAIN_TOL
    assert not np.any(bad & clear_of_ties(rec, target))   # only near-ties may differ
    assert bad.mean() < 0.005


@pytest.mark.parametrize("quality", ["exact", "preview"])
def test_streamed_render_equals_whole_frame(photo, tmp_path, quality):
    plate, img = scene("oranges.jpg", photo, tmp_path)
    structures(img, tmp_path)
    whole = chain_graph(plate, tmp_path, tmp_path / "whole.exr")
    whole.render(stream_pixels=None, quality=quality)
    strips = chain_graph(plate, tmp_path, tmp_path / "strips.exr")
    result = strips.render(stream_pixels=0, strip_rows=24, quality=quality)
    assert {"plate", "rec", "filt", "gam"} <= set(result.streamed)
    np.testing.assert_array_equal(read_image(tmp_path / "whole.exr", 3),
                                  read_image(tmp_path / "strips.exr", 3))


def test_fused_ocio_chain_equals_node_by_node(photo):
    def chain():
        g = Graph()
        g.add("src", "pattern", kind="hue_sweep", width=96, height=32, color=[2.0, 2.0, 2.0])
        g.add("cct", "colorspace", inputs={"image": "src"}, to="ACEScct")
        g.add("ev", "exposure", inputs={"image": "cct"}, stops=0.5)
        g.add("grade", "cdl", inputs={"image": "ev"}, slope=[1.1, 1.0, 0.9],
              offset=[0.01, 0.0, -0.01], power=[1.0, 1.05, 1.1])
        g.add("sat", "saturation", inputs={"image": "grade"}, saturation=1.2)
        return g
    fused = chain().render(targets=["sat"])
    single = chain().render(targets=["sat"], fuse=False)
    assert fused.fused == ["cct", "ev", "grade"] and single.fused == []
    a, b = fused.outputs["sat"]["image"], single.outputs["sat"]["image"]
    assert a.colorspace == b.colorspace == "ACEScct"
    np.testing.assert_allclose(a.rgb, b.rgb, atol=2e-5)


@pytest.mark.parametrize("kind", ("spheres", "astronaut.png", "pigs.jpg", "starry_night.jpg"))
def test_streamed_binned_fit_matches_the_every_pixel_fit(photo, tmp_path, kind):
    plate, img = scene(kind, photo, tmp_path)
    g = Graph(color={"working_space": "ACEScg"})
    g.add("plate", "read", path=str(plate), colorspace="ACEScg")
    g.add("fit", "fit_structure", inputs={"image": "plate"}, k=3)
    g.add("save", "write_structure", inputs={"structure": "fit"}, path=str(tmp_path / "s.json"))
    result = g.render(stream_pixels=0, strip_rows=16)
    assert "plate" in result.streamed
    streamed = Structure.load(str(tmp_path / "s.json"))
    every = fit_structure(img, k=3, binned=False)
    assert angle_error_deg(streamed.angles(), every.angles()).max() < 0.5


@pytest.mark.parametrize("kind", PHOTOS)
def test_preview_error_is_within_the_stated_bounds(photo, tmp_path, kind):
    plate, img = scene(kind, photo, tmp_path)
    structures(img, tmp_path)
    g = chain_graph(plate, tmp_path)
    exact = g.evaluate("gam").rgb
    errors = {}
    for size in (33, 65):
        preview = g.render(targets=["gam"], quality="preview", preview_size=size)
        assert preview.baked == ["filt", "gam", "rec"]
        d = np.abs(preview.outputs["gam"]["image"].rgb - exact).max(axis=-1)
        errors[size] = d.max(), np.percentile(d, 99)
    assert errors[33][1] <= 0.1 and errors[33][0] <= 0.25
    assert errors[65][1] <= 0.06 and errors[65][1] <= errors[33][1] + 1e-3
