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
from image_files import read_image, write_image

from trinodes.bake import FORMATS, bake_section, relative_error
from trinodes.cli.bake import add_bake_args, cmd_bake
from trinodes.engine.execute import Executor
from trinodes.engine.graph import Graph
from trinodes.engine.preview import bake_chain, preview_processor
from trinodes.errors import ValidationError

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
                          shaper=shaper if ext != ".spi3d" else "auto", warp=False)
    assert result.nodes == ["ev", "rec", "filt", "gam"] and result.shaper == shaper
    assert result.input_space == result.output_space == "ACEScg"
    x = colours(hdr=shaper == "log")
    expected = apply(preview_of(graph, result.nodes, shaper), x)
    np.testing.assert_allclose(apply(file_processor(out), x), expected, atol=tol,
                               rtol=tol if ext == ".cube" else 0)


def test_clf_holds_the_log_shaper_and_a_tetrahedral_lut(graph, tmp_path):
    out = tmp_path / "look.clf"
    bake_section(graph, "rec", "gam", out, size=9, shaper="log")
    text = out.read_text()
    assert 'style="cameraLinToLog"' in text and 'interpolation="tetrahedral"' in text
    assert 'dim="9 9 9 3"' in text


def test_cube_has_a_shaper_for_linear_input_and_none_for_encoded(tmp_path):
    g = section_graph()
    bake_section(g, "rec", "gam", tmp_path / "a.cube", size=5, shaper="log", shaper_size=64)
    head = (tmp_path / "a.cube").read_text().splitlines()[:3]
    assert head[0] == "LUT_1D_SIZE 64" and head[1].startswith("LUT_1D_INPUT_RANGE -0.0625")
    assert head[2] == "LUT_3D_SIZE 5"
    g.add("enc", "colorspace", inputs={"image": "gam"}, to="sRGB Encoded Rec.709 (sRGB)")
    g.add("grade", "cdl", inputs={"image": "enc"}, slope=[1.1, 1.0, 0.9])
    # (the encoded gamut's wide colours are negative sRGB codes: outside any .cube's domain)
    result = bake_section(g, "grade", "grade", tmp_path / "b.cube", size=5, allow_clip=True)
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
    out = capsys.readouterr().out
    assert "look.cube" in out and "accuracy against the exact render on the section's input" in out
    assert "!<FileTransform> {src: look.cube, interpolation: tetrahedral}" in out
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
    bake_section(g, "ev", "gam", tmp_path / f"look{ext}", size=33, shaper="log", warp=False)
    subprocess.run([OIIOTOOL, str(src), "--ociofiletransform", str(tmp_path / f"look{ext}"),
                    "-d", "float", "-o", str(tmp_path / "oiio.exr")], check=True,
                   capture_output=True)
    np.testing.assert_allclose(read_image(tmp_path / "oiio.exr", 3),
                               read_image(tmp_path / "preview.exr", 3), atol=tol)


# -- what the graph renders, its accuracy, its domain ----------------------------------------------

def plate_graph(path, stops=0.25):
    g = Graph(color={"config": "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4",
                     "working_space": "ACEScg"})
    g.add("src", "read", path=str(path), colorspace="ACEScg")
    g.add("ev", "exposure", inputs={"image": "src"}, stops=stops)
    g.add("sat", "saturation", inputs={"image": "ev"}, saturation=1.2)
    return g


def grey_and_photo(photo):
    x = np.array(photo("coffee.png", 8))
    x[:4, :4] = 0.18
    return x


@pytest.mark.skipif(not os.path.exists(OIIOTOOL), reason="oiiotool not installed")
def test_input_space_is_converted_inside_the_file_so_it_bakes_what_the_graph_renders(
        photo, tmp_path):
    src = tmp_path / "plate.exr"
    write_image(src, grey_and_photo(photo))
    g = plate_graph(src)
    g.add("out", "write", inputs={"image": "sat"}, path=str(tmp_path / "exact.exr"),
          bit_depth="float")
    g.render()
    exact = read_image(tmp_path / "exact.exr", 3)
    assert exact[0, 0] == pytest.approx([0.18 * 2 ** 0.25] * 3, abs=1e-5)
    result = bake_section(g, "ev", "sat", tmp_path / "look.clf", size=33, input_space="ACEScct")
    assert result.input_space == result.output_space == "ACEScct"
    assert result.section_space == "ACEScg" and "converted inside the file" in result.summary()
    mx, p99 = result.accuracy
    assert p99 <= mx < 1e-3
    subprocess.run([OIIOTOOL, "--colorconfig", "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4",
                    str(src), "--colorconvert", "ACEScg", "ACEScct", "--ociofiletransform",
                    str(tmp_path / "look.clf"), "--colorconvert", "ACEScct", "ACEScg",
                    "-d", "float", "-o", str(tmp_path / "oiio.exr")], check=True,
                   capture_output=True)
    applied = read_image(tmp_path / "oiio.exr", 3)
    assert applied[0, 0] == pytest.approx([0.18 * 2 ** 0.25] * 3, abs=1e-4)
    err = np.abs(applied - exact).max(axis=-1) / np.maximum(1.0, np.abs(exact).max(axis=-1))
    assert err.max() <= mx + 1e-5


def test_input_space_bake_of_an_encoded_only_format_converts_too(photo, tmp_path):
    src = tmp_path / "plate.exr"
    write_image(src, grey_and_photo(photo))
    g = plate_graph(src)
    result = bake_section(g, "ev", "sat", tmp_path / "look.cube", input_space="ACEScct")
    proc = file_processor(tmp_path / "look.cube")
    cct = g.check().convert(np.array([[0.18] * 3], np.float32), "ACEScg", "ACEScct")
    out = g.check().convert(apply(proc, cct), "ACEScct", "ACEScg")
    assert out[0] == pytest.approx([0.18 * 2 ** 0.25] * 3, rel=2e-3)
    assert result.accuracy[1] < 5e-3


def test_default_bake_of_a_display_range_plate_and_an_hdr_plate(photo, tmp_path):
    # the bundled photographs side by side, display-range, and the same plate up to 16
    tiles = [np.array(photo(name, 8))[:32, :48] for name in (
        "astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
        "starry_night.jpg")]
    display = np.concatenate(tiles, axis=1)
    hdr = (display * (1.0 + 15.0 * display ** 4)).astype(np.float32)
    assert 15.0 < hdr.max() <= 16.0
    for name, pixels, shaper in (("display", display, "linear"), ("hdr", hdr, "log")):
        src = tmp_path / f"{name}.exr"
        write_image(src, pixels)
        g = plate_graph(src)
        g.add("cdl", "cdl", inputs={"image": "sat"}, slope=[1.1, 1.0, 0.9],
              power=[1.1, 1.0, 0.9])
        result = bake_section(g, "ev", "cdl", tmp_path / f"{name}.clf")
        assert result.size == 129 and result.shaper == shaper
        assert result.warnings == []
        mx, p99 = result.accuracy
        assert mx <= 0.02 and p99 <= 0.005, (name, result.accuracy)


def hdr_graph(tmp_path):
    src = tmp_path / "hdr.exr"
    rng = np.random.default_rng(1)
    write_image(src, (rng.random((16, 16, 3)) ** 3 * 16.0).astype(np.float32))
    return plate_graph(src)


def test_a_format_that_cannot_hold_the_input_is_refused_unless_clipping_is_allowed(tmp_path):
    g = hdr_graph(tmp_path)
    with pytest.raises(ValidationError) as info:
        bake_section(g, "ev", "sat", tmp_path / "look.spi3d", size=9)
    issue = info.value.issues[0]
    assert issue.location == "-o" and "clipped" in issue.message and "--allow-clip" in \
        issue.message and ".spi3d" in issue.message
    assert not (tmp_path / "look.spi3d").exists()
    with pytest.raises(ValidationError, match="clipped"):
        bake_section(g, "ev", "sat", tmp_path / "look.cube", size=9, shaper="linear")
    result = bake_section(g, "ev", "sat", tmp_path / "look.spi3d", size=9, allow_clip=True)
    assert any("clipped" in w for w in result.warnings)
    assert result.accuracy[0] > 0.1                        # and the accuracy shows it
    assert bake_section(g, "ev", "sat", tmp_path / "look.cube", size=9).shaper == "log"


def test_the_command_exits_2_naming_the_clip_or_warns_with_allow_clip(tmp_path, capsys):
    from trinodes.cli import main

    g = hdr_graph(tmp_path)
    g.save(tmp_path / "g.json")
    args = [str(tmp_path / "g.json"), "--from", "ev", "--to", "sat", "-o",
            str(tmp_path / "look.spi3d"), "--size", "9"]
    assert main(["bake"] + args) == 2
    assert "clipped" in capsys.readouterr().err and not (tmp_path / "look.spi3d").exists()
    assert main(["bake"] + args + ["--allow-clip"]) == 0
    captured = capsys.readouterr()
    assert "warning:" in captured.err and "clipped" in captured.err
    assert "accuracy against the exact render" in captured.out


def test_without_a_rendered_input_the_accuracy_is_measured_on_a_ramp_cube(tmp_path):
    g = plate_graph(tmp_path / "missing.exr")
    coarse = bake_section(g, "ev", "sat", tmp_path / "look.clf", size=9)
    result = bake_section(g, "ev", "sat", tmp_path / "look.clf", size=33)
    assert result.measured_on.startswith("a ramp cube") and result.shaper == "log"
    assert 0.0 < result.accuracy[1] <= result.accuracy[0] < coarse.accuracy[0] / 4


# -- the lattice warp, the file as read back, the issue's "done when" ------------------------------

def mosaic(photo, hdr=False):
    tiles = [np.array(photo(name, 8))[:32, :48] for name in (
        "astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
        "starry_night.jpg")]
    x = np.concatenate(tiles, axis=1)
    return (x * (1.0 + 15.0 * x ** 4)).astype(np.float32) if hdr else x


def recolor_graph(path):
    """benchmarks/bake_accuracy.py's ``recolor`` section: exposure -> recolor (the vertex with the
    widest hue gap after it turned 0.4 of the gap, at most 30 degrees) -> gamut -> saturation."""
    g = plate_graph(path)
    del g.nodes["sat"]
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=3)
    angles = np.degrees(g.evaluate("fit").angles())
    order = np.argsort(angles)
    gaps = (np.roll(angles[order], -1) - angles[order]) % 360.0
    g.add("edit", "edit_structure", inputs={"structure": "fit"},
          edits=[{"triangle": int(order[np.argmax(gaps)]),
                  "rotate_deg": float(min(30.0, 0.4 * gaps.max()))}])
    g.add("rec", "recolor", inputs={"image": "ev", "source": "fit", "target": "edit"})
    g.add("gam", "gamut_reproject", inputs={"image": "rec"})
    g.add("sat", "saturation", inputs={"image": "gam"}, saturation=1.1)
    return g


def test_the_lattice_warp_brings_a_recolor_of_an_hdr_plate_closer(photo, tmp_path):
    src = tmp_path / "hdr.exr"
    write_image(src, mosaic(photo, hdr=True))
    g = recolor_graph(src)
    even = bake_section(g, "ev", "sat", tmp_path / "even.clf", size=33, warp=False)
    warped = bake_section(g, "ev", "sat", tmp_path / "warped.clf", size=33)
    assert even.warp == 0 and warped.warp == 4096 and warped.shaper == "log"
    assert "<LUT1D" in (tmp_path / "warped.clf").read_text()[:100000]
    assert "<LUT1D" not in (tmp_path / "even.clf").read_text()[:100000]
    assert "lattice warp (4096-entry LUT1D)" in warped.summary()
    assert warped.accuracy[1] < 0.7 * even.accuracy[1], (even.accuracy, warped.accuracy)
    assert warped.accuracy[0] < even.accuracy[0]
    # the printed figures are those of the file as a client reads it
    x = read_image(src, 3).reshape(-1, 3)
    exact = chain_exact(g, ["ev", "rec", "gam", "sat"], x)
    for result in (even, warped):
        err = relative_error(apply(file_processor(result.path), x), exact)
        assert err.max() == pytest.approx(result.accuracy[0], rel=1e-3, abs=1e-6)
        assert np.percentile(err, 99) == pytest.approx(result.accuracy[1], rel=1e-3, abs=1e-6)
    # over the rest of the domain the warped lattice is coarser, and the line says so
    assert "whole input domain (a ramp cube" in warped.accuracy_line()
    assert np.isfinite(warped.domain_accuracy).all()


def chain_exact(g, nodes, x):
    from trinodes.engine.preview import chain_evaluator

    ex = Executor(g, g.check())
    values = ex.run(["fit", "edit"]).outputs
    return chain_evaluator(ex, nodes, "ACEScg", values)(x)


def test_a_grade_needs_no_warp(photo, tmp_path):
    src = tmp_path / "plate.exr"
    write_image(src, mosaic(photo))
    result = bake_section(plate_graph(src), "ev", "sat", tmp_path / "look.clf", size=65)
    assert result.warp == 0 and result.accuracy[0] < 1e-3


@pytest.mark.skipif(not os.path.exists(OIIOTOOL), reason="oiiotool not installed")
@pytest.mark.parametrize("hdr", [False, True], ids=["display", "hdr"])
def test_an_acescct_look_through_oiiotool_equals_the_render_to_its_printed_accuracy(
        photo, tmp_path, capsys, hdr):
    # issue 13, done when: default settings, --input-space ACEScct, applied between colorconverts
    from trinodes.cli import main

    src = tmp_path / "plate.exr"
    write_image(src, mosaic(photo, hdr))
    g = recolor_graph(src)
    g.add("out", "write", inputs={"image": "sat"}, path=str(tmp_path / "exact.exr"),
          bit_depth="float")
    g.render()
    g.save(tmp_path / "g.json")
    look = tmp_path / "look.clf"
    assert main(["bake", str(tmp_path / "g.json"), "--from", "ev", "--to", "sat", "-o", str(look),
                 "--input-space", "ACEScct"]) == 0
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if line.startswith("accuracy against"))
    mx, p99 = (float(line.split(word)[1].split(",")[0].split()[0]) for word in (" max ", " p99 "))
    assert mx <= 0.02 and p99 <= 0.005, line
    subprocess.run([OIIOTOOL, "--colorconfig", "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4",
                    str(src), "--colorconvert", "ACEScg", "ACEScct", "--ociofiletransform",
                    str(look), "--colorconvert", "ACEScct", "ACEScg", "-d", "float", "-o",
                    str(tmp_path / "oiio.exr")], check=True, capture_output=True)
    exact = read_image(tmp_path / "exact.exr", 3)
    err = relative_error(read_image(tmp_path / "oiio.exr", 3), exact)
    assert err.max() <= mx + 1e-4 and np.percentile(err, 99) <= p99 + 1e-4, (err.max(), line)


def test_debug_logging_says_what_the_bake_chose_and_how_long_it_took(tmp_path, capsys):
    from trinodes.cli import main

    g = hdr_graph(tmp_path)
    g.save(tmp_path / "g.json")
    args = ["bake", str(tmp_path / "g.json"), "--from", "ev", "--to", "sat", "-o",
            str(tmp_path / "look.clf"), "--size", "17"]
    assert main(args) == 0
    assert "bake:" not in capsys.readouterr().err
    assert main(args + ["--verbose"]) == 0
    err = capsys.readouterr().err
    for words in ("bake: format .clf", "17^3 (--size)", "bake: shaper log", "scene-linear",
                  "bake: sampled the section's input: 256 of 256 pixels", "bake: lattice without warp",
                  "bake: wrote", "MB) in", "read the file back"):
        assert words in err, (words, err)


def test_a_cube_says_what_it_cannot_hold(tmp_path):
    g = hdr_graph(tmp_path)
    line = bake_section(g, "ev", "sat", tmp_path / "look.cube", size=9).accuracy_line()
    assert "note: a .cube holds its shaper and lattice warp" in line and "what it gives" in line


def test_a_cube_samples_the_warp_into_its_shaper(photo, tmp_path):
    src = tmp_path / "hdr.exr"
    write_image(src, mosaic(photo, hdr=True))
    g = recolor_graph(src)
    even = bake_section(g, "ev", "sat", tmp_path / "even.cube", size=17, warp=False)
    warped = bake_section(g, "ev", "sat", tmp_path / "warped.cube", size=17)
    assert even.warp == 0 and warped.warp == 4096
    assert (tmp_path / "warped.cube").read_text().splitlines()[0] == "LUT_1D_SIZE 16384"
    assert warped.accuracy[1] < 0.8 * even.accuracy[1], (even.accuracy, warped.accuracy)
    x = read_image(src, 3).reshape(-1, 3)
    err = relative_error(apply(file_processor(warped.path), x),
                         chain_exact(g, ["ev", "rec", "gam", "sat"], x))
    assert err.max() == pytest.approx(warped.accuracy[0], rel=1e-3, abs=1e-6)
