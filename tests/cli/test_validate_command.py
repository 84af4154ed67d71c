"""``trinodes validate --frames``: every frame's inputs checked, each bad frame named."""

from farm_helpers import write_shot

from trinodes.cli import main


def test_validate_frames_names_each_missing_frame(tmp_path, capsys):
    graph = write_shot(tmp_path, range(1001, 1011), missing=(1004, 1007))
    assert main(["validate", str(graph), "--frames", "1001-1010"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2
    for line, frame in zip(lines, (1004, 1007)):
        assert line == (f"trinodes: error: {graph}: frame {frame}: /nodes/src/params/path: "
                        f"file 'plate.{frame}.exr' not found (in {tmp_path})")
    assert not list((tmp_path / "out").iterdir())


def test_validate_frames_passes_a_complete_shot(tmp_path, capsys):
    graph = write_shot(tmp_path, range(1001, 1011), missing=(1004,))
    assert main(["validate", str(graph), "--frames", "1001-1003,1005-1010"]) == 0
    assert capsys.readouterr().out == f"{graph}: valid (4 nodes, 9 frames)\n"
    assert main(["validate", str(graph), "--frames", "1001-1003", "--quiet"]) == 0
    assert capsys.readouterr().out == ""


def test_validate_frames_checks_the_shot_as_render_plans_it(tmp_path, capsys):
    graph = write_shot(tmp_path, range(1, 3))
    graph.write_text(graph.read_text().replace("out/o.####.png", "out/still.png"))
    assert main(["validate", str(graph), "--frames", "1-2"]) == 2
    assert "/nodes/png/params/path: every frame would write" in capsys.readouterr().err
    assert main(["validate", str(graph), "--frames", "2-1"]) == 2
    assert "--frames" in capsys.readouterr().err
