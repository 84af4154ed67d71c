"""The editor's render session: section, proxy, preview LUT, exact render, save."""

import json
import os
import pathlib

import numpy as np
import pytest

from trinodes.editor.session import (
    EditSession,
    EditState,
    find_section,
    split_edits,
    standard_graph,
)
from trinodes.editor.shader import gpu_shader, lut_shader, pick_view
from trinodes.engine.graph import Graph
from trinodes.errors import TrinodesError, ValidationError


@pytest.fixture(scope="module")
def session(photo_path):
    s = EditSession(standard_graph(photo_path, k=3))
    yield s
    s.close()


def test_standard_graph_and_section(photo_path):
    g = standard_graph(photo_path, k=2)
    assert g.path == os.path.splitext(photo_path)[0] + ".trinodes.json"
    assert [g.nodes[n].op for n in ("src", "fit", "edit", "rec", "filter", "gamut", "out")] == [
        "read", "fit_structure", "edit_structure", "recolor", "structural_filter",
        "gamut_reproject", "write"]
    assert g.nodes["out"].params == {"path": "starry_night.edit.exr", "bit_depth": "half"}
    assert find_section(g) == ("edit", ["rec", "filter", "gamut"])


def test_graph_without_an_edit_is_refused():
    g = Graph()
    g.add("src", "pattern", width=4, height=4)
    with pytest.raises(ValidationError, match="edit_structure"):
        find_section(g)


def test_session_defaults(session):
    assert session.proxy is session.source          # 320 px wide: the proxy is the image
    assert session.display_referred                 # an 8-bit PNG
    assert (session.display, session.view) == pick_view(session.color, True)
    state = session.state_dict()
    assert state["edits"] == [] and state["filter"] == {"factor": 1.0}
    assert state["gamut"] == {"method": "preserve_hue"}
    assert state["structure"]["trinodes_structure"] == 1 and len(state["structure"]["vertices"]) == 3


def test_proxy_is_resized(photo_path):
    s = EditSession(standard_graph(photo_path, k=2), proxy_size=64)
    folder = s._tmp                                  # the proxy's EXR, removed by close()
    try:
        assert os.path.isfile(os.path.join(folder, "proxy.exr"))
        h, w = s.proxy.pixels.shape[:2]
        assert max(h, w) == 64 and s.source.pixels.shape[1] == 320
        assert s.exact_render(s.state).shape == (h, w, 3)
        # the fit is the full image's
        assert s.structure == s.graph.evaluate("fit")
    finally:
        s.close()
    assert not os.path.exists(folder)


def test_exact_render_follows_the_edit_and_the_preview_lut_matches_it(session):
    base = session.exact_render(session.state)
    np.testing.assert_allclose(base, session.proxy_rgb(), atol=2e-3)   # default: near identity
    state = EditState([{"triangle": 0, "rotate_deg": 40}], session.state.filter,
                      session.state.gamut)
    edited = session.exact_render(state)
    assert np.abs(edited - base).max() > 0.02
    from trinodes.engine.preview import preview_processor

    transform, _ = session.preview_transform(state)
    lut = session.color.apply(preview_processor(transform), session.proxy_rgb())
    assert np.percentile(np.abs(lut - edited), 99) < 0.06   # interpolation error (docs/speed.md)


def test_preview_lut_is_ocio_glsl_es_3(session):
    code = session.preview_lut(session.state)
    assert "vec4 trinodesLut(vec4 inPixel)" in code.text and "sampler3D" in code.text
    (tex,) = code.textures
    assert tex["dims"] == 3 and tex["width"] == session.lut_size
    assert len(code.payload) == 4 * tex["count"] == 4 * 3 * session.lut_size ** 3
    display = session.display_shader()
    assert "vec4 trinodesDisplay(vec4 inPixel)" in display.text


def test_gpu_shader_textures_of_a_1d_lut():
    import PyOpenColorIO as ocio

    lut = ocio.Lut1DTransform(length=4096)
    for i in range(4096):
        x = (i / 4095) ** 2
        lut.setValue(i, x, x, x)
    code = gpu_shader(ocio.GroupTransform([lut]), "one")
    assert code.textures and code.textures[0]["dims"] in (1, 2)
    assert len(code.payload) == 4 * sum(t["count"] for t in code.textures)
    assert lut_shader(ocio.GroupTransform([])).textures == []


def test_bad_edit_is_refused_and_changes_nothing(session):
    before = session.state
    with pytest.raises(TrinodesError, match="rotate_deg"):
        session.set_state(EditState([{"triangle": 0, "rotate_deg": "a lot"}], before.filter,
                                    before.gamut))
    with pytest.raises(TrinodesError):
        session.set_state(EditState([], {"factor": -3}, before.gamut))
    assert session.state is before


def test_split_edits(session):
    s = session.structure
    prefix, values = split_edits(s, [{"white": [1, 1, 0.9]}, {"triangle": 0, "rotate_deg": 10},
                                     {"triangle": 0, "rotate_deg": 5, "scale_radius": 2}])
    assert prefix == [{"white": [1, 1, 0.9]}]
    assert values[0] == {"rotate_deg": 15.0, "scale_radius": 2.0, "scale_height": 1.0}
    assert values[1] == {"rotate_deg": 0.0, "scale_radius": 1.0, "scale_height": 1.0}


def test_cloud(session):
    points, colors = session.cloud()
    assert points.dtype == np.float32 and colors.dtype == np.uint8
    assert 0 < len(points) <= 200_000 and colors.shape == points.shape


def test_save_changes_only_the_edited_params(photo_path, tmp_path):
    graph_path = str(tmp_path / "look.json")
    g = standard_graph(photo_path, k=2, graph_path=graph_path)
    g.extra["meta"] = {"note": "kept"}
    g.save(graph_path)
    s = EditSession(Graph.load(graph_path))
    try:
        state = EditState([{"triangle": 1, "rotate_deg": -20}], {"factor": [1.0, 0.5]},
                          {"method": "clip"})
        assert s.save(state) == graph_path
    finally:
        s.close()
    before, after = g.to_dict(), json.loads(pathlib.Path(graph_path).read_text())
    assert after["nodes"]["edit"]["params"]["edits"] == state.edits
    assert after["nodes"]["filter"]["params"] == {"factor": [1.0, 0.5]}
    assert after["nodes"]["gamut"]["params"] == {"method": "clip"}
    for name in ("edit", "filter", "gamut"):
        before["nodes"][name].pop("params"), after["nodes"][name].pop("params")
    assert after == json.loads(json.dumps(before))


def test_save_elsewhere_rebases_paths(photo_path, tmp_path):
    s = EditSession(standard_graph(photo_path, k=2), output=str(tmp_path / "sub" / "g.json"))
    try:
        saved = Graph.load(s.save())
    finally:
        s.close()
    src = saved.nodes["src"].params["path"]
    assert os.path.samefile(os.path.join(saved.base_dir, src), photo_path)


def test_export_look(session, tmp_path):
    path = session.export_look(str(tmp_path / "look.clf"))
    assert os.path.getsize(path) > 1000


def test_lights_of_a_graph_with_them(lights_graph):
    from trinodes.nodes.point import luma_weights

    given = np.array(lights_graph.nodes["lights"].params["given_lights"])
    s = EditSession(lights_graph.copy(), proxy_size=64)
    try:
        lights = s.state_dict()["lights"]
        assert len(lights) == 2
        expected = given / (given @ luma_weights(s.color))[:, None]   # unit luminance
        assert np.allclose(lights, expected, atol=1e-5)
        swatches = s.light_colors()
        assert swatches.shape == (2, 3) and swatches.dtype == np.uint8
        assert swatches[0, 0] > swatches[0, 2] and swatches[1, 2] > swatches[1, 0]  # warm, cool
        thumb = s.weights_thumbnail()
        h, w = s.source.pixels.shape[:2]
        assert thumb.dtype == np.uint8 and thumb.shape == (h, w)   # under WEIGHTS_SIZE: as is
        assert thumb.max() > thumb.min()                             # both lights have a share
    finally:
        s.close()


def test_no_lights_without_fit_illuminants(session):
    assert session.state_dict()["lights"] is None
    assert session.light_colors() is None and session.weights_thumbnail() is None


def test_export_look_waits_for_the_render_lock(session, tmp_path):
    import threading

    path = str(tmp_path / "locked.clf")
    done = threading.Event()

    def export():
        session.export_look(path)
        done.set()

    with session.lock:                       # a render in progress
        worker = threading.Thread(target=export, daemon=True)
        worker.start()
        assert not done.wait(3.0)            # the bake waits for it (the caches are shared)
        assert not os.path.exists(path)
    worker.join(120)
    assert done.is_set() and os.path.getsize(path) > 1000


def test_section_end_says_why_the_preview_stops_before_relight(lights_graph, session):
    from trinodes.editor.session import section_end

    assert session.info()["section_end"] is None             # the section ends at the write
    edit, chain = find_section(lights_graph)
    assert chain == ["rec"]
    end = section_end(lights_graph, chain)
    assert (end["node"], end["op"]) == ("relit", "relight")
    assert "not a point operator" in end["why"] and "3-D LUT" in end["why"]
