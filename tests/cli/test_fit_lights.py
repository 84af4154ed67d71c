"""``trinodes fit-lights``: prints the lights and the angle between them, writes the lights file and
the weights EXR atomically; bad input is exit status 2 with one line naming the field."""

import json

import numpy as np
import OpenImageIO as oiio
import pytest
from lights_scenes import render_lit_spheres

from trinodes.cli import build_parser, main
from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import write_image

SCENE = render_lit_spheres(size=48, noise=0.001, seed=1)
REC709 = ["--ocio", "trinodes://rec709"]


@pytest.fixture(scope="module")
def plate(tmp_path_factory):
    path = tmp_path_factory.mktemp("plate") / "scene.exr"
    ctx = ColorContext.from_sources(cli="trinodes://rec709", env={})
    write_image(Image(SCENE.image, ctx.working_space), str(path), ctx, bit_depth="float")
    return str(path)


def angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_help_lists_the_command_in_plain_text(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    text = capsys.readouterr().out
    assert "fit-lights" in text and "\x1b" not in text


def test_fit_lights_prints_and_writes_lights_and_weights(plate, tmp_path, capsys):
    lights, weights = tmp_path / "lights.json", tmp_path / "w.exr"
    assert main(["fit-lights", plate, "--count", "2", "--colorspace", "auto", "-o", str(lights),
                 "--weights", str(weights), *REC709]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{plate}: 2 lights in Linear Rec.709 (sRGB) (estimated")
    assert out[1].startswith("  0  rgb (") and out[2].startswith("  1  rgb (")
    d = json.loads(lights.read_text())
    assert d["trinodes_lights"] == 1 and len(d["lights"]) == 2
    for got, true in zip(d["lights"], SCENE.lights, strict=False):
        assert angle_deg(got, true) < 2.0
    between = angle_deg(*d["lights"])
    assert out[3] == f"  angle between lights 0 and 1: {between:.2f} deg"
    assert out[4:] == [f"wrote {lights}", f"wrote {weights}"]
    inp = oiio.ImageInput.open(str(weights))
    spec, w = inp.spec(), inp.read_image(oiio.FLOAT)
    inp.close()
    assert tuple(spec.channelnames) == ("w0", "w1") and str(spec.format) == "float"
    assert np.abs(w.sum(-1) - 1).max() < 1e-6
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lights.json", "w.exr"]


def test_given_lights_estimate_the_weights_only(plate, tmp_path, capsys):
    lights = tmp_path / "lights.json"
    given = json.dumps(SCENE.lights.tolist())
    assert main(["fit-lights", plate, "--given-lights", given, "--smoothness", "2", "-o",
                 str(lights), *REC709]) == 0
    assert "(given;" in capsys.readouterr().out
    d = json.loads(lights.read_text())
    for got, true in zip(d["lights"], SCENE.lights, strict=False):  # as given, up to the normalisation
        assert angle_deg(got, true) < 1e-4
    assert d["meta"]["fit"]["given"] is True


@pytest.mark.parametrize("args, message", [
    (["--given-lights", "[[1, 1, 1], [1, 0, 1]]"],
     "trinodes: error: --given-lights/1/1: component must be > 0"),
    (["--given-lights", "[[1, 1"], "trinodes: error: --given-lights: not valid JSON"),
    (["--count", "3"], "/nodes/fit/params/count: 3 is above the maximum 2"),
    (["--smoothness", "-1"], "/nodes/fit/params/smoothness: -1.0 is below the minimum 0.0"),
    (["--weights", "w.png"], "trinodes: error: --weights: w.png: the weights are written as"),
    (["--colorspace", "ACEScgg"], "colorspace: unknown colour space 'ACEScgg'"),
])
def test_bad_input_is_exit_2_with_one_line_naming_the_field(plate, tmp_path, capsys, args,
                                                           message):
    lights = tmp_path / "lights.json"
    lights.write_text("earlier")
    assert main(["fit-lights", plate, "-o", str(lights), *args, *REC709]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert lights.read_text() == "earlier"   # never overwritten by a failed run


def test_a_missing_image_is_exit_2(tmp_path, capsys):
    assert main(["fit-lights", str(tmp_path / "missing.exr"), "-o", str(tmp_path / "l.json"),
                 *REC709]) == 2
    assert "missing.exr" in capsys.readouterr().err
    assert not (tmp_path / "l.json").exists()
