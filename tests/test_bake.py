"""``trinodes bake``: a graph section as a .clf / .cube / .spi3d LUT (trinodes.bake).

Tolerances, against trinodes' own ``preview`` processor of the same section: ``.clf`` 1e-5 (the
same shaper and lattice), ``.cube`` 5e-4 (a 16384-entry 1-D shaper sampled in linear, values to 6
decimals), ``.spi3d`` 1e-5 on ``[0, 1]`` (``linear`` shaper). ``oiiotool --ociofiletransform``
applies the files as OCIO does.
"""

import argparse
import os
import shutil
import subprocess
import sys

import numpy as np
import PyOpenColorIO as ocio
import pytest

from trinodes.bake import FORMATS, bake_section
from trinodes.cli.bake import add_bake_args, cmd_bake
from trinodes.engine.execute import Executor
from trinodes.engine.graph import Graph
from trinodes.engine.preview import bake_chain, preview_processor
from trinodes.errors import ValidationError

from image_files import read_image, write_image

OIIOTOOL = shutil.which("oiiotool") or os.path.join(os.path.dirname(sys.executable), "oiiotool")


def section_graph(source="pattern", path=None):
    g = Graph()
    if source == "pattern":
        g.add("src", "pattern", kind="hue_sweep", width=64, height=32, color=[0.8, 0.8, 0.8])
    else:
        g.add("src", "read", path=str(path), colorspace="ACEScg")
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    g.add("edit", "edit_structure", inputs={"structure": "fit"},
          edits=[{"triangle": 0, "rotate_deg": 30}])
    g.add("ev", "exposure", inputs={"image": "src"}, stops=0.25)
    g.add("rec", "recolor", inputs={"image": "ev", "source": "fit", "target": "edit"})
    g.add("filt", "structural_filter", inputs={"image": "rec", "structure": "edit"}, factor=0.5)
    g.add("gam", "gamut_reproject", inputs={"image": "filt"})
    return g


def file_processor(path):
    ocio.ClearAllCaches()  # OCIO caches LUT files by path
    config = ocio.Config.CreateRaw()
    return config.getProcessor(ocio.FileTransform(str(path), interpolation=ocio.INTERP_BEST)) \
        .getDefaultCPUProcessor()


def apply(proc, rgb):
    out = np.array(rgb, np.float32, copy=True)
    flat = out.reshape(-1, 3)
    proc.apply(ocio.PackedImageDesc(flat, flat.shape[0], 1, 3))
    return out


def preview_of(g, nodes, shaper, size=17):
    ex = Executor(g, g.check())
    ex.values = ex.run(["fit", "edit"]).outputs
    return preview_processor(bake_chain(ex, nodes, "ACEScg", size, shaper)[0])


def colours(seed=0, n=4000, hdr=True):
    rng = np.random.default_rng(seed)
    x = rng.random((n, 3), dtype=np.float32)
    return (x ** 3 * 4.0).astype(np.float32) if hdr else x


@pytest.fixture(scope="module")
def graph():
    return section_graph()


@pytest.mark.parametrize("ext, shaper, tol", [(".clf", "log", 1e-5), (".cube", "log", 5e-4),
                                              (".spi3d", "linear", 1e-5),
                                              (".cube", "linear", 1e-5)])
def test_baked_file_applies_like_the_preview(graph, tmp_path, ext, shaper, tol):
    out = tmp_path / f"look{ext}"
    result = bake_section(graph, "ev", "gam", out, size=17,
                          shaper=shaper if ext != ".spi3d" else "auto")
    assert result.nodes == ["ev", "rec", "filt", "gam"] and result.shaper == shaper
    assert result.input_space == result.output_space == "ACEScg"
    x = colours(hdr=shaper == "log")
    expected = apply(preview_of(graph, result.nodes, shaper), x)
    np.testing.assert_allclose(apply(file_processor(out), x), expected, atol=tol,
                               rtol=tol if ext == ".cube" else 0)


def test_clf_holds_the_log_shaper_and_a_tetrahedral_lut(graph, tmp_path):
    out = tmp_path / "look.clf"
    bake_section(graph, "rec", "gam", out, size=9)
    text = out.read_text()
    assert 'style="cameraLinToLog"' in text and 'interpolation="tetrahedral"' in text
    assert 'dim="9 9 9 3"' in text


def test_cube_has_a_shaper_for_linear_input_and_none_for_encoded(tmp_path):
    g = section_graph()
    bake_section(g, "rec", "gam", tmp_path / "a.cube", size=5, shaper_size=64)
    head = (tmp_path / "a.cube").read_text().splitlines()[:3]
    assert head[0] == "LUT_1D_SIZE 64" and head[1].startswith("LUT_1D_INPUT_RANGE -0.0625")
    assert head[2] == "LUT_3D_SIZE 5"
    g.add("enc", "colorspace", inputs={"image": "gam"}, to="sRGB Encoded Rec.709 (sRGB)")
    g.add("grade", "cdl", inputs={"image": "enc"}, slope=[1.1, 1.0, 0.9])
    result = bake_section(g, "grade", "grade", tmp_path / "b.cube", size=5)
    assert result.shaper == "linear" and result.input_space == "sRGB Encoded Rec.709 (sRGB)"
    assert (tmp_path / "b.cube").read_text().splitlines()[0] == "LUT_3D_SIZE 5"


def test_input_space_can_be_given_instead_of_rendered(graph, tmp_path):
    result = bake_section(graph, "rec", "gam", tmp_path / "l.clf", size=5,
                          input_space="scene_linear")
    assert result.input_space == "ACEScg"


@pytest.mark.parametrize("kwargs, location", [
    ({"from_node": "nope", "to_node": "gam"}, "--from"),
    ({"from_node": "rec", "to_node": "gma"}, "--to"),
    ({"from_node": "filt", "to_node": "rec"}, "--from"),
    ({"from_node": "fit", "to_node": "gam"}, "--from"),
    ({"from_node": "rec", "to_node": "gam", "path": "look.png"}, "-o"),
    ({"from_node": "rec", "to_node": "gam", "size": 1}, "--size"),
    ({"from_node": "rec", "to_node": "gam", "size": 200}, "--size"),
    ({"from_node": "rec", "to_node": "gam", "path": "l.spi3d", "shaper": "log"}, "--shaper"),
    ({"from_node": "rec", "to_node": "gam", "shaper": "gamma"}, "--shaper"),
])
def test_bad_requests_are_validation_errors_with_a_location(graph, tmp_path, kwargs, location):
    kwargs = dict(kwargs)
    path = tmp_path / kwargs.pop("path", "look.clf")
    with pytest.raises(ValidationError) as info:
        bake_section(graph, path=path, **kwargs)
    assert info.value.issues[0].location == location
    assert not path.exists()


def test_a_masked_node_or_a_non_colour_node_is_refused(tmp_path):
    g = section_graph()
    g.add("matte", "pattern", kind="ramp", width=64, height=32)
    g.nodes["filt"].inputs["mask"] = "matte"
    with pytest.raises(ValidationError) as info:
        bake_section(g, "rec", "gam", tmp_path / "l.clf")
    assert info.value.issues[0].location == "/nodes/filt/inputs/mask"
    assert "did you mean 'gam'" in str(_error(section_graph(), "rec", "gma", tmp_path))


def _error(g, a, b, tmp_path):
    with pytest.raises(ValidationError) as info:
        bake_section(g, a, b, tmp_path / "l.clf")
    return info.value


def test_a_failed_bake_keeps_the_old_file(graph, tmp_path, monkeypatch):
    out = tmp_path / "look.clf"
    out.write_text("old")

    def boom(*args):
        raise RuntimeError("disk full")
    from trinodes import bake

    monkeypatch.setitem(FORMATS, ".clf", bake._Format("clf", boom))
    with pytest.raises(RuntimeError):
        bake_section(graph, "rec", "gam", out, size=5)
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["look.clf"]


def test_cmd_bake(tmp_path, capsys):
    g = section_graph()
    path = tmp_path / "graph.json"
    g.save(path)
    parser = argparse.ArgumentParser()
    add_bake_args(parser)
    args = parser.parse_args([str(path), "--from", "rec", "--to", "gam", "-o",
                              str(tmp_path / "look.cube"), "--size", "9",
                              "--set", "filt.factor=0.25"])
    assert cmd_bake(args) == 0
    assert "look.cube" in capsys.readouterr().out
    assert (tmp_path / "look.cube").read_text().count("\n") > 9 ** 3


@pytest.mark.skipif(not os.path.exists(OIIOTOOL), reason="oiiotool not installed")
@pytest.mark.parametrize("ext, tol", [(".clf", 1e-4), (".cube", 1e-3)])
def test_oiiotool_applies_the_bake_like_the_preview_render(photo, tmp_path, ext, tol):
    src = tmp_path / "plate.exr"
    write_image(src, photo("coffee.png", 4))
    g = section_graph("read", src)
    g.add("out", "write", inputs={"image": "gam"}, path=str(tmp_path / "preview.exr"),
          bit_depth="float")
    g.render(quality="preview", preview_size=33)
    bake_section(g, "ev", "gam", tmp_path / f"look{ext}", size=33)
    subprocess.run([OIIOTOOL, str(src), "--ociofiletransform", str(tmp_path / f"look{ext}"),
                    "-d", "float", "-o", str(tmp_path / "oiio.exr")], check=True,
                   capture_output=True)
    np.testing.assert_allclose(read_image(tmp_path / "oiio.exr", 3),
                               read_image(tmp_path / "preview.exr", 3), atol=tol)
