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
