"""``trinodes edit`` on the command line: the serving line, clean shutdown, bad input."""

import os
import signal
import subprocess
import sys

import httpx


def _default_sigint():
    # a test run started in the background (CI, nohup) ignores SIGINT, and a child inherits that;
    # the editor is tested as started from a terminal, where Ctrl-C reaches it
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(args, cwd):
    env = dict(os.environ)
    return subprocess.Popen([sys.executable, "-m", "trinodes.cli", "edit", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
                            env=env, preexec_fn=_default_sigint)


def test_serves_then_stops_cleanly_on_sigterm_and_ctrl_c(photo_path, tmp_path):
    for sig, status in ((signal.SIGTERM, 143), (signal.SIGINT, 130)):
        proc = _start([photo_path, "-k", "2", "--port", "0", "--no-open"], tmp_path)
        try:
            line = proc.stdout.readline()
            assert line.startswith("serving http://127.0.0.1:") and line.endswith("/\n"), line
            url = line.split()[1]
            assert httpx.get(url).status_code == 200
            proc.send_signal(sig)
            _, err = proc.communicate(timeout=30)
        finally:
            proc.kill()
        assert proc.returncode == status, err
        assert "Traceback" not in err


def test_bad_input_is_one_line_exit_2(tmp_path):
    proc = _start([str(tmp_path / "missing.png"), "--no-open"], tmp_path)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.count("\n") == 1 and "no such file" in err
    graph = tmp_path / "g.json"
    graph.write_text('{"trinodes_graph": 1, "nodes": {"p": {"op": "pattern"}}}')
    proc = _start([str(graph), "--no-open"], tmp_path)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "edit_structure" in err


def test_graph_variables_expand_as_for_render_and_save_keeps_them(photo_path, tmp_path):
    import json
    import shutil

    from trinodes.cli import build_parser
    from trinodes.cli.edit import build_session
    from trinodes.editor.session import standard_graph

    shutil.copy(photo_path, tmp_path / "shot.png")
    graph_path = str(tmp_path / "look.json")
    g = standard_graph(str(tmp_path / "shot.png"), k=2, graph_path=graph_path)
    g.nodes["src"].params["path"] = "${SHOT}.png"
    g.nodes["fit"].params["k"] = 1
    g.save(graph_path)
    args = build_parser().parse_args(["edit", graph_path, "--no-open", "--ocio-context",
                                      "SHOT=shot", "--set", "fit.k=2"])
    session = build_session(args)
    try:
        assert session.structure.k == 2                      # --set applied
        session.save()
    finally:
        session.close()
    saved = json.loads(open(graph_path).read())
    assert saved["nodes"]["src"]["params"]["path"] == "${SHOT}.png"   # written as it was
    assert saved["nodes"]["fit"]["params"]["k"] == 2


def test_errors_of_an_image_name_the_options(photo_path, tmp_path):
    import pytest

    from trinodes.cli import build_parser
    from trinodes.cli.edit import build_session
    from trinodes.errors import ValidationError

    def error(*argv):
        with pytest.raises(ValidationError) as info:
            build_session(build_parser().parse_args(["edit", *argv, "--no-open"]))
        return str(info.value)

    assert error(photo_path, "-k", "0") == "-k: 0 is below the minimum 1"
    assert error(photo_path, "--set", "fit.kk=2").startswith(
        "--set fit.kk: unknown parameter of 'fit_structure'")
    assert error(photo_path, "-o", str(tmp_path)) == f"-o: {tmp_path} is a folder, not a graph " \
                                                     "file name"
    (tmp_path / "bad.png").write_text("{}")
    assert error(str(tmp_path / "bad.png")).startswith(f"{tmp_path / 'bad.png'}: cannot read")
