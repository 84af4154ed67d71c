"""``trinodes render --json`` and ``--dry-run``: the summary a farm reads back, and a plan that
reads no pixel and writes nothing."""

import json
import os

import pytest
from farm_helpers import write_plate, write_shot
from graph_files import write_graph

from trinodes.cli import main


@pytest.fixture
def still(tmp_path):
    """A graph reading one plate into an EXR, a PNG and a structure file."""
    write_plate(tmp_path / "plate.exr")
    return write_graph(tmp_path / "g.json", {
        "src": {"op": "read", "params": {"path": "plate.exr"}},
        "ev": {"op": "exposure", "inputs": {"image": "src"}, "params": {"stops": 1.0}},
        "exr": {"op": "write", "inputs": {"image": "ev"}, "params": {"path": "out.exr"}},
        "png": {"op": "write", "inputs": {"image": "ev"}, "params": {"path": "out.png"}}})


def _files(folder) -> set:
    return {os.path.join(root, f) for root, _, names in os.walk(folder) for f in names}


def _no_pixel_reads(monkeypatch):
    """Make every pixel read of trinodes fail the test."""
    import trinodes.color.io as color_io
    import trinodes.nodes.io as nodes_io

    def refuse(*args, **kwargs):
        raise AssertionError("a dry run read pixels")
    for module in (color_io, nodes_io):
        monkeypatch.setattr(module, "read_image", refuse)
        monkeypatch.setattr(module, "StripReader", refuse)


def test_json_summary_parses_and_lists_every_written_file(still, capsys):
    before = _files(still.parent)
    assert main(["render", str(still), "--json", "--set", "ev.stops=0.5"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)                    # stdout holds only the JSON
    written = _files(still.parent) - before
    assert set(summary["outputs"]) == written and len(written) == 2
    assert summary["exit_status"] == 0 and summary["error"] is None
    assert summary["graph"] == str(still) and summary["overrides"] == ["ev.stops=0.5"]
    assert summary["config"].startswith("ocio://") and summary["working_space"] == "ACEScg"
    assert summary["frames"] is None and summary["dry_run"] is False
    assert set(summary["timings"]["nodes"]) == {"src", "ev", "exr", "png"}
    assert "rendered" in captured.err                     # the log goes to stderr


def test_json_summary_of_a_shot_lists_frames_and_every_file(tmp_path, capsys):
    graph = write_shot(tmp_path, range(1, 5), missing=(3,))
    before = _files(tmp_path)
    code = main(["render", str(graph), "--frames", "1-4", "--workers", "1", "--json",
                 "--skip-bad-frames"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 3 == summary["exit_status"]
    assert set(summary["outputs"]) == _files(tmp_path) - before and len(summary["outputs"]) == 6
    frames = summary["frames"]
    assert frames["requested"] == [1, 2, 3, 4] and frames["rendered"] == [1, 2, 4]
    assert list(frames["skipped"]) == ["3"] and "plate.0003.exr" in frames["skipped"]["3"]
    assert set(summary["timings"]["frames"]) == {"1", "2", "4"}


def test_an_error_with_json_is_a_json_object_too(tmp_path, capsys):
    graph = write_shot(tmp_path, range(1, 3), missing=(2,))
    assert main(["render", str(graph), "--frames", "1-2", "--json"]) == 2
    captured = capsys.readouterr()
    error = json.loads(captured.out)
    assert error["exit_status"] == 2 and "frame 2" in error["error"]
    assert captured.err.count("\n") == 1 and captured.err.startswith("trinodes: error: ")
    assert not os.listdir(tmp_path / "out")              # no frame written before the check


def test_dry_run_reads_no_pixel_and_writes_nothing(still, capsys, monkeypatch):
    _no_pixel_reads(monkeypatch)
    before = _files(still.parent)
    assert main(["render", str(still), "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [str(still.parent / "out.exr"), str(still.parent / "out.png")]
    assert main(["render", str(still), "--dry-run", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["dry_run"] is True and summary["outputs"] == out
    assert _files(still.parent) == before
    assert main(["render", str(still)]) == 1                  # the patch does catch a render
    assert "a dry run read pixels" in capsys.readouterr().err


def test_dry_run_of_a_shot_lists_each_frame_and_names_a_missing_one(tmp_path, capsys,
                                                                      monkeypatch):
    _no_pixel_reads(monkeypatch)
    graph = write_shot(tmp_path, range(1001, 1004), missing=(1002,))
    before = _files(tmp_path)
    assert main(["render", str(graph), "--frames", "1001-1003", "--dry-run"]) == 2
    assert "frame 1002: /nodes/src/params/path" in capsys.readouterr().err
    assert main(["render", str(graph), "--frames", "1001-1003", "--dry-run",
                 "--skip-bad-frames"]) == 3
    captured = capsys.readouterr()
    out = tmp_path / "out"
    assert captured.out.splitlines() == [f"{f} {out / f'o.{f}.{ext}'}" for f in (1001, 1003)
                                         for ext in ("exr", "png")]
    assert "trinodes: skipped frame 1002" in captured.err
    assert main(["render", str(graph), "--frames", "1001,1003", "--dry-run", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"]["planned"] == {
        str(f): [str(out / f"o.{f}.exr"), str(out / f"o.{f}.png")] for f in (1001, 1003)}
    assert summary["frames"]["rendered"] == [] and len(summary["outputs"]) == 4
    assert _files(tmp_path) == before


def test_dry_run_refuses_a_missing_input(still, capsys):
    os.remove(still.parent / "plate.exr")
    assert main(["render", str(still), "--dry-run", "--json"]) == 2
    captured = capsys.readouterr()
    assert "/nodes/src/params/path: file 'plate.exr' not found" in json.loads(captured.out)["error"]
