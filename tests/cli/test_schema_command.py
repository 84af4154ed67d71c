"""``trinodes schema``: the JSON Schema of graph files, the text of the shipped file."""

import os
import subprocess
import sys

from trinodes.cli import main

SHIPPED = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
    __file__)))), "trinodes", "data", "graph.schema.json")


def _shipped() -> str:
    with open(SHIPPED, encoding="utf-8") as fh:
        return fh.read()


def test_schema_command_writes_the_shipped_file(tmp_path):
    # a fresh process: the registry holds the built-in nodes only (no test plugins)
    command = [sys.executable, "-m", "trinodes.cli", "schema"]
    out = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout == _shipped() and out.stdout.endswith("}\n")
    target = tmp_path / "graph.schema.json"
    out = subprocess.run(command + ["-o", str(target)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and out.stdout == ""
    assert target.read_text(encoding="utf-8") == _shipped()


def test_schema_into_a_missing_folder_is_a_one_line_error(tmp_path, capsys):
    assert main(["schema", "-o", str(tmp_path / "no" / "schema.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err
    assert not (tmp_path / "no").exists()


def test_help_lists_the_schema_command(capsys):
    try:
        main(["--help"])
    except SystemExit as exc:
        assert exc.code == 0
    out = capsys.readouterr().out
    assert "schema    write the JSON Schema of graph files" in out and "exit status:" in out
