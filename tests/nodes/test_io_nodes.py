"""The read and write nodes: non-finite pixels, variables in parameters, masks written
(issue 12)."""

from __future__ import annotations

import json

import numpy as np
import OpenImageIO as oiio
import pytest
from image_files import read_image as read_raw
from image_files import write_image as write_raw

from trinodes.cli import main
from trinodes.engine import Graph
from trinodes.errors import NodeError, ValidationError

BAD = [(0, 0, 0, np.nan), (1, 3, 1, np.inf), (2, 5, 2, -np.inf), (3, 7, 0, -np.inf),
       (4, 2, 1, np.nan), (5, 9, 2, np.inf)]  # (row, column, channel, value)


def _frames(tmp_path):
    rng = np.random.default_rng(7)
    clean = (rng.random((8, 12, 3)) * np.array([1.0, 0.8, 0.6]) + 0.02).astype(np.float32)
    clean[6, :4] = [1.6, -0.2, 0.3]                      # out of gamut: gamut_reproject moves it
    dirty = clean.copy()
    for y, x, c, v in BAD:
        dirty[y, x, c] = v
    dirty[7, 11] = [np.nan, np.inf, -np.inf]
    write_raw(tmp_path / "clean.exr", clean)
    write_raw(tmp_path / "dirty.exr", dirty)
    fit = Graph(path=str(tmp_path / "fit.json"))
    fit.add("src", "read", path="clean.exr")
    fit.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    fit.add("out", "write_structure", inputs={"structure": "fit"}, path="structure.json")
    fit.render()
    return clean, dirty


def _method_graph(tmp_path, src, out, **read):
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path=src, **read)
    g.add("st", "read_structure", path="structure.json")
    g.add("edit", "edit_structure", inputs={"structure": "st"},
          edits=[{"triangle": 0, "rotate_deg": 40}, {"triangle": 1, "scale_radius": 1.8}])
    g.add("rec", "recolor", inputs={"image": "src", "source": "st", "target": "edit"})
    g.add("flt", "structural_filter", inputs={"image": "rec", "structure": "edit"}, factor=0.5)
    g.add("gam", "gamut_reproject", inputs={"image": "flt"})
    g.add("out", "write", inputs={"image": "gam"}, path=out, bit_depth="float")
    return g


def test_nonfinite_pixels_pass_the_method_nodes_unchanged(tmp_path):
    clean, dirty = _frames(tmp_path)
    _method_graph(tmp_path, "clean.exr", "clean_out.exr").render()
    result = _method_graph(tmp_path, "dirty.exr", "dirty_out.exr").render()
    warnings = [w for w in result.warnings if "non-finite" in w]
    assert warnings == [(f"/nodes/src: {tmp_path / 'dirty.exr'}: 7 non-finite (NaN or infinite) "
                         "pixels; kept as they are")]
    a, b = read_raw(tmp_path / "clean_out.exr"), read_raw(tmp_path / "dirty_out.exr")
    bad = ~np.isfinite(dirty).all(-1)
    assert bad.sum() == 7
    assert np.array_equal(b[bad].view(np.uint32), dirty[bad].view(np.uint32))
    assert np.array_equal(a[~bad], b[~bad])
    assert not np.array_equal(a, clean)                  # the nodes did change the image


def test_streamed_read_warns_once_too(tmp_path):
    _frames(tmp_path)
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="dirty.exr")
    g.add("out", "write", inputs={"image": "src"}, path="out.exr", bit_depth="float")
    result = g.render(stream_pixels=1, strip_rows=3)
    assert result.streamed == ["src"]
    assert [w for w in result.warnings if "non-finite" in w] == [
        f"/nodes/src: {tmp_path / 'dirty.exr'}: 7 non-finite (NaN or infinite) pixels; "
        "kept as they are"]


@pytest.mark.parametrize("policy", ["black", "error"])
def test_nonfinite_choices(tmp_path, policy):
    _, dirty = _frames(tmp_path)
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="dirty.exr", nonfinite=policy)
    g.add("out", "write", inputs={"image": "src"}, path="out.exr", bit_depth="float")
    if policy == "error":
        with pytest.raises(NodeError, match=r"dirty\.exr: 7 non-finite .*nonfinite: error"):
            g.render()
        assert not (tmp_path / "out.exr").exists()
        return
    g.render()
    out = read_raw(tmp_path / "out.exr")
    assert np.isfinite(out).all()
    assert np.array_equal(out, np.where(np.isfinite(dirty), dirty, 0))


# -- ${NAME} in parameters ---------------------------------------------------------------------

def _write_graph(tmp_path, out_path, context=None):
    write_raw(tmp_path / "in.exr", np.full((2, 3, 3), 0.25, np.float32))
    doc = {"trinodes_graph": 1, "nodes": {
        "src": {"op": "read", "params": {"path": "in.exr"}},
        "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": out_path}}}}
    if context:
        doc["color"] = {"context": context}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))
    return path


def test_variables_expand_from_context_then_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("SHOT", "from_env")
    monkeypatch.setenv("SEQ", "sq01")
    graph = _write_graph(tmp_path, "renders/${SEQ}/${SHOT}.exr", {"SHOT": "sh010"})
    assert main(["render", str(graph), "--quiet"]) == 0
    assert (tmp_path / "renders" / "sq01" / "sh010.exr").is_file()
    assert main(["render", str(graph), "--quiet", "--ocio-context", "SHOT=sh020"]) == 0
    assert (tmp_path / "renders" / "sq01" / "sh020.exr").is_file()
    assert main(["render", str(graph), "--quiet", "--set",
                 "out.path=renders/$${SHOT}_${SHOT}.exr"]) == 0
    assert (tmp_path / "renders" / "${SHOT}_sh010.exr").is_file()


def test_unresolved_variable_is_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("SHOT", raising=False)
    graph = _write_graph(tmp_path, "renders/${SHOT}.####.exr")
    for command in ("render", "validate"):
        assert main([command, str(graph)]) == 2
        err = capsys.readouterr().err
        assert "/nodes/out/params/path" in err and "${SHOT}" in err, err
    assert not (tmp_path / "renders").exists()


def test_frame_variable_keeps_its_meaning(tmp_path):
    from trinodes.engine.variables import expand_variables

    g = Graph()
    g.add("note", "write_structure", path="a.${frame}.${X}.json")
    expanded = expand_variables(g, {"X": "x"}, env={})
    assert expanded.nodes["note"].params["path"] == "a.${frame}.x.json"
    with pytest.raises(ValidationError, match=r"/nodes/note/params/path: unresolved \$\{Y\}"):
        g.nodes["note"].params["path"] = "${Y}"
        expand_variables(g, {}, env={})


# -- masks ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("channel", [None, "matte"])
def test_structure_layer_mask_written_and_read_back(tmp_path, channel):
    _frames(tmp_path)
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="clean.exr")
    g.add("st", "read_structure", path="structure.json")
    g.add("layer", "structure_layer", inputs={"image": "src", "structure": "st"},
          triangles=[0, 1])
    params = {"channel_name": channel} if channel else {}
    g.add("out", "write", inputs={"image": "layer"}, path="matte.exr", **params)
    mask = g.evaluate("layer").values
    g.render()
    inp = oiio.ImageInput.open(str(tmp_path / "matte.exr"))
    spec = inp.spec()
    assert spec.channelnames == ((channel or "Y"),) and str(spec.format) == "float"
    assert np.array_equal(inp.read_image(0, 0, 0, 1, oiio.FLOAT)[..., 0], mask)
    inp.close()
    back = Graph(path=str(tmp_path / "b.json"))
    back.add("m", "read", path="matte.exr")
    image = back.evaluate("m")
    assert image.colorspace == "Raw"                        # tagged as data, never converted
    assert np.array_equal(image.pixels[..., 0], mask)


def _aov_graph(tmp_path, out, **write):
    """An EXR plate with an AOV (``Z``) and alpha, graded and written to ``out``."""
    px = np.random.default_rng(4).random((6, 8, 5)).astype(np.float32)
    write_raw(tmp_path / "plate.exr", px, ["R", "G", "B", "A", "Z"])
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="plate.exr")
    g.add("cc", "exposure", inputs={"image": "src"}, stops=0.5)
    g.add("out", "write", inputs={"image": "cc"}, path=out, **write)
    g.save(g.path)
    return g


@pytest.mark.parametrize("ext", [".png", ".jpg", ".dpx"])
def test_extra_channels_are_never_lost_silently(tmp_path, capsys, ext):
    g = _aov_graph(tmp_path, f"out{ext}")
    assert main(["validate", g.path]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "/nodes/out/params/path" in err and f"out{ext}" in err
    assert "channels Z would be lost" in err and "EXR or TIFF" in err and "plate.exr" in err
    assert main(["render", g.path, "--quiet"]) == 2                 # refused before any pixel
    assert "channels Z would be lost" in capsys.readouterr().err
    assert not (tmp_path / f"out{ext}").exists()
    with pytest.raises(NodeError, match="channels Z would be lost"):
        g.render()                                                  # the render's own check


def test_extra_channels_drop_writes_colour_and_alpha(tmp_path):
    g = _aov_graph(tmp_path, "out.png", extra_channels="drop")
    g.render()
    spec = oiio.ImageInput.open(str(tmp_path / "out.png")).spec()
    assert list(spec.channelnames) == ["R", "G", "B", "A"]
    g = _aov_graph(tmp_path, "out.exr", extra_channels="drop")      # in EXR too: asked for
    g.render()
    assert list(oiio.ImageInput.open(str(tmp_path / "out.exr")).spec().channelnames) == [
        "R", "G", "B", "A"]
    g = _aov_graph(tmp_path, "all.exr")
    g.render()
    assert "Z" in oiio.ImageInput.open(str(tmp_path / "all.exr")).spec().channelnames
