"""The shared options: ``--log-level`` (``--quiet``, ``--verbose``) on render, validate, fit and
bake, and the filter of commands that print without a log."""

import io
import sys

import numpy as np
import pytest
from farm_helpers import write_plate
from graph_files import pattern_chain, write_graph

from trinodes.cli import main
from trinodes.cli.options import log_streams
from trinodes.progress import LOG_LEVELS

PINNED = "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4"


@pytest.fixture
def warned(tmp_path, monkeypatch):
    """A graph whose render warns: $OCIO overrides its color.config."""
    monkeypatch.setenv("OCIO", PINNED)
    return write_graph(tmp_path / "w.json", {
        "src": {"op": "pattern", "params": {"width": 8, "height": 4}},
        "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": "w.exr"}}},
        color={"config": "trinodes://rec709"})


@pytest.mark.parametrize("flags, level", [
    (["--log-level", "error"], "error"), (["--quiet"], "error"),
    (["--log-level", "warning"], "warning"), ([], "info"), (["--log-level", "info"], "info"),
    (["--log-level", "debug"], "debug"), (["--verbose"], "debug"),
])
def test_render_prints_what_its_log_level_asks_for(warned, capsys, flags, level):
    assert main(["render", str(warned), *flags]) == 0
    captured = capsys.readouterr()
    rank = LOG_LEVELS.index(level)
    assert ("warning: $OCIO" in captured.err) == (rank >= 1)
    assert ("rendered 2 nodes" in captured.err) == (rank >= 2)
    assert captured.out == (f"{warned.parent / 'w.exr'}\n" if rank >= 2 else "")
    assert ("colour: config " + PINNED in captured.err) == (rank >= 3)
    assert (" ms\n" in captured.err) == (rank >= 3)                # per-node timings


def test_log_level_flags_exclude_each_other(warned, capsys):
    for flags in (["--quiet", "--verbose"], ["--quiet", "--log-level", "info"],
                  ["--log-level", "loud"]):
        with pytest.raises(SystemExit) as exit_info:
            main(["render", str(warned), *flags])
        assert exit_info.value.code == 2
    assert "--log-level" in capsys.readouterr().err


def test_validate_at_debug_prints_the_colour_set_up(warned, capsys):
    assert main(["validate", str(warned), "--verbose"]) == 0
    captured = capsys.readouterr()
    assert f"colour: config {PINNED} (" in captured.err
    assert "; working space ACEScg; context none\n" in captured.err
    assert "valid (2 nodes)" in captured.out


def test_fit_is_silent_but_for_errors_when_quiet(tmp_path, capsys):
    image = tmp_path / "plate.exr"
    write_plate(image, np.random.default_rng(1).uniform(0.05, 0.9, (8, 16, 3)), size=(16, 8))
    out = tmp_path / "s.json"
    assert main(["fit", str(image), "-k", "2", "-o", str(out), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "") and out.is_file()
    assert main(["fit", str(tmp_path / "missing.exr"), "--log-level", "error"]) == 2
    assert "missing.exr" in capsys.readouterr().err


def test_log_streams_drop_stdout_below_info_and_warnings_below_warning(monkeypatch):
    out, err = io.StringIO(), io.StringIO()
    monkeypatch.setattr(sys, "stdout", out)
    monkeypatch.setattr(sys, "stderr", err)
    for level in LOG_LEVELS:
        with log_streams(level):
            print(f"{level} result")
            print(f"warning: {level}", file=sys.stderr)
            sys.stderr.write(f"note {level}\n")
    assert out.getvalue() == "info result\ndebug result\n"
    assert err.getvalue().splitlines() == ["note error", "warning: warning", "note warning",
                                           "warning: info", "note info", "warning: debug",
                                           "note debug"]
    assert sys.stdout is out and sys.stderr is err


def test_bake_is_silent_but_for_errors_when_quiet(tmp_path, capsys):
    path = write_graph(tmp_path / "g.json", pattern_chain("ev", "exposure", {"stops": 0.5}))
    out = tmp_path / "look.clf"
    assert main(["bake", str(path), "--from", "ev", "--to", "ev", "-o", str(out), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "") and out.is_file()
    assert main(["bake", str(path), "--from", "ev", "--to", "nope", "-o", str(out),
                 "--quiet"]) == 2
    assert "nope" in capsys.readouterr().err


@pytest.mark.parametrize("argv, prog, what", [
    (["render", "g.json", "--bogus"], "trinodes render", "unrecognized arguments: --bogus"),
    (["render"], "trinodes render", "the following arguments are required: graph"),
    (["fit", "a.png", "-k", "many"], "trinodes fit", "argument -k"),
    (["nosuch"], "trinodes", "invalid choice: 'nosuch'"),
])
def test_bad_arguments_are_one_line_exit_2(argv, prog, what, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "usage:" not in err
    assert err.startswith(f"{prog}: error: ") and what in err
    assert err.endswith(f"(see '{prog} --help')\n")
