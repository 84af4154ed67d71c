"""``trinodes fit``: k chosen automatically by default, the reason printed, coincident triangles
warned about or merged."""

import json
import os

import pytest

from trinodes.cli import main

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")


def test_fit_without_k_chooses_it_and_says_why(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["fit", os.path.join(DATA, "starry_night.jpg"), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    k = len(json.loads(out.read_text())["vertices"])
    assert f"k=auto chose {k}: hue peaks with prominence at least 10% of the largest" in text
    assert text.count(" deg  share ") == k


@pytest.mark.parametrize("value", ["auto", "4"])
def test_k_auto_or_a_number(tmp_path, capsys, value):
    out = tmp_path / "s.json"
    assert main(["fit", os.path.join(DATA, "pigs.jpg"), "-k", value, "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert ("k=auto chose" in captured.out) == (value == "auto")
    if value == "4":   # the forced k splits one population: the warning names the pair
        assert "nearly the same triangle twice; fit fewer (k=3) or set merge: true" in captured.err


def test_merge_flag_merges_coincident_triangles(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["fit", os.path.join(DATA, "pigs.jpg"), "-k", "4", "--merge",
                 "-o", str(out)]) == 0
    assert len(json.loads(out.read_text())["vertices"]) < 4
    assert "nearly the same triangle" not in capsys.readouterr().err


def test_a_bad_k_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fit", os.path.join(DATA, "pigs.jpg"), "-k", "many"])
    assert exc.value.code == 2
    assert "expected a number of triangles or auto, got 'many'" in capsys.readouterr().err


@pytest.mark.parametrize("args, line", [
    (["-k", "0"], "trinodes: error: -k: 0 is below the minimum 1\n"),
    (["--white", "0,0,0"], "trinodes: error: --white: degenerate illuminant axis: "
                           "|white - black| = 0\n"),
    (["--colorspace", "nope"], "trinodes: error: --colorspace: unknown colour space 'nope'"),
    (["--working-space", "ACEScct"], "trinodes: error: --working-space: 'ACEScct' is not a "
                                     "scene-linear colour space"),
    (["--mask", "missing.png"], "trinodes: error: --mask: "),
])
def test_errors_name_the_options_not_the_graph_it_builds(tmp_path, capsys, args, line):
    image = os.path.join(DATA, "pigs.jpg")
    assert main(["fit", image, *args, "-o", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(line) and err.count("\n") == 1 and "/nodes/" not in err
    assert not (tmp_path / "s.json").exists()


def test_a_missing_image_is_named_as_given(tmp_path, capsys):
    missing = str(tmp_path / "missing.png")
    assert main(["fit", missing, "-o", str(tmp_path / "s.json")]) == 2
    assert capsys.readouterr().err == f"trinodes: error: {missing}: no such image file\n"


@pytest.mark.parametrize("level", ["--verbose", "--quiet"])
def test_verbose_says_what_the_fit_ran_on_and_its_timings(tmp_path, capsys, level):
    out = tmp_path / "s.json"
    assert main(["fit", os.path.join(DATA, "pigs.jpg"), "-k", "3", "-o", str(out), level]) == 0
    err = capsys.readouterr().err
    assert ("colour: config " in err) == (level == "--verbose")
    assert ("fit: binned: " in err and " iterations, converged" in err) == (level == "--verbose")
    assert (" ms" in err) == (level == "--verbose")
