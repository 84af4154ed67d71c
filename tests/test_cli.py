"""The ``trinodes`` command: exit codes, one-line errors, no tracebacks, the demo."""

import json
import os
import subprocess
import sys

import pytest
from graph_files import pattern_chain, write_graph

from trinodes.cli import main

GRAPH = {
    "trinodes_graph": 1,
    "nodes": {
        "src": {"op": "pattern", "params": {"kind": "hue_sweep", "width": 8, "height": 4}},
        "cc": {"op": "colorspace", "inputs": {"image": "src"}, "params": {"to": "ACEScct"}},
        "out": {"op": "write", "inputs": {"image": "cc"},
                "params": {"path": "out.exr", "colorspace": "ACEScct"}},
    },
}


@pytest.fixture
def graph_path(tmp_path):
    path = tmp_path / "g.json"
    path.write_text(json.dumps(GRAPH))
    return path


def test_render_writes_and_prints_outputs(graph_path, capsys):
    assert main(["render", str(graph_path)]) == 0
    assert capsys.readouterr().out.strip() == str(graph_path.parent / "out.exr")


def test_validate_ok(graph_path, capsys):
    assert main(["validate", str(graph_path)]) == 0
    assert "valid" in capsys.readouterr().out


def test_bad_graph_exits_2_with_located_one_line_errors(tmp_path, capsys):
    bad = dict(GRAPH, nodes=dict(GRAPH["nodes"], cc={"op": "colorspace", "inputs": {"image": "src"},
                                                     "params": {"to": "ACEScct", "gamma": 2}}))
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    for command in ("validate", "render"):
        assert main([command, str(path)]) == 2
        err = capsys.readouterr().err
        assert err.strip() == (f"trinodes: error: {path}: /nodes/cc/params/gamma: "
                               "unknown parameter of 'colorspace'")
        assert "Traceback" not in err
    assert not (tmp_path / "out.exr").exists()


def test_set_overrides_are_validated(graph_path, capsys):
    assert main(["render", str(graph_path), "--set", "src.width=0"]) == 2
    assert "/nodes/src/params/width" in capsys.readouterr().err
    assert main(["render", str(graph_path), "--set", "src.width=4", "--quiet"]) == 0
    assert capsys.readouterr().out == ""


def test_missing_graph_file(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.json")]) == 2
    assert "nope.json" in capsys.readouterr().err


def test_unknown_ocio_config(graph_path, capsys):
    assert main(["render", str(graph_path), "--ocio", "/no/such/config.ocio"]) == 2
    assert "--ocio" in capsys.readouterr().err


def test_nodes_lists_every_builtin(capsys):
    assert main(["nodes", "--json"]) == 0
    ops = {d["op"] for d in json.loads(capsys.readouterr().out)}
    assert {"read", "write", "colorspace", "pattern"} <= ops


def test_console_script_runs_the_demo(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), "trinodes")
    out = subprocess.run([exe, "demo"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    files = sorted(os.listdir(tmp_path / "trinodes-demo"))
    assert files and all(f"trinodes-demo/{f}" in out.stdout for f in files)


PHOTO = os.path.join(os.path.dirname(__file__), "data", "starry_night.jpg")


def test_fit_prints_each_triangle_and_writes_the_structure(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["fit", PHOTO, "-k", "3", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["trinodes_structure"] == 1 and len(data["vertices"]) == 3
    for name in data["names"]:
        assert name in text
    assert text.count(" deg  share ") == 3 and f"wrote {out}" in text


def test_fit_with_init_and_mask(tmp_path, capsys):
    import numpy as np
    import OpenImageIO as oiio

    matte = tmp_path / "matte.png"
    buf = oiio.ImageBuf(oiio.ImageSpec(576, 448, 1, oiio.UINT8))
    oiio.ImageBufAlgo.fill(buf, [1.0], oiio.ROI(0, 288, 0, 448))
    assert buf.write(str(matte))
    out = tmp_path / "s.json"
    args = ["fit", PHOTO, "--init", "0.4,0.4,0.1", "0.1,0.15,0.4", "--mask", str(matte), "-o", str(out)]
    assert main(args) == 0
    assert len(json.loads(out.read_text())["vertices"]) == 2 and np.isfinite(
        json.loads(out.read_text())["vertices"]).all()


def test_fit_errors_are_one_line(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "missing.png"), "-o", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.png" in err
    assert not (tmp_path / "s.json").exists()
    with pytest.raises(SystemExit) as exit_info:
        main(["fit", PHOTO, "--init", "1,2"])
    assert exit_info.value.code == 2


def test_render_quality_preview_bakes_structure_chains(tmp_path, capsys):
    import numpy as np
    import OpenImageIO as oiio

    graph = {"trinodes_graph": 1, "nodes": {
        "src": {"op": "pattern", "params": {"kind": "hue_sweep", "width": 32, "height": 8}},
        "fit": {"op": "fit_structure", "inputs": {"image": "src"}, "params": {"k": 2}},
        "filt": {"op": "structural_filter", "inputs": {"image": "src", "structure": "fit"},
                 "params": {"factor": 0.5}},
        "out": {"op": "write", "inputs": {"image": "filt"}, "params": {"path": "out.exr"}}}}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(graph))
    assert main(["render", str(path), "--quiet"]) == 0
    exact = oiio.ImageBuf(str(tmp_path / "out.exr")).get_pixels(oiio.FLOAT)
    assert main(["render", str(path), "--quality", "preview", "--preview-size", "17"]) == 0
    assert "1 baked into a preview LUT" in capsys.readouterr().err
    preview = oiio.ImageBuf(str(tmp_path / "out.exr")).get_pixels(oiio.FLOAT)
    assert not np.array_equal(exact, preview)
    assert np.percentile(np.abs(exact - preview), 90) < 0.05


@pytest.mark.parametrize("flags, field", [
    (["--quality", "draft"], "--quality"),
    (["--quality", "preview", "--preview-size", "1"], "--preview-size"),
    (["--quality", "preview", "--preview-shaper", "gamma"], "--preview-shaper"),
    (["--preview-size", "17"], "--preview-size"),                 # exact quality: no LUT
    (["--preview-shaper", "log"], "--preview-shaper"),
])
def test_render_quality_flags_are_validated(graph_path, capsys, flags, field):
    assert main(["render", str(graph_path), *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err
    assert not (graph_path.parent / "out.exr").exists()


def test_validate_and_render_name_a_missing_input_file(tmp_path, capsys):
    graph = {"trinodes_graph": 1, "nodes": {
        "src": {"op": "read", "params": {"path": "plate.exr"}},
        "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": "out.exr"}}}}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(graph))
    for command in ("validate", "render"):
        assert main([command, str(path)]) == 2
        err = capsys.readouterr().err
        assert err == (f"trinodes: error: {path}: /nodes/src/params/path: file 'plate.exr' not "
                       f"found (in {tmp_path})\n")


def test_render_of_a_graph_that_writes_nothing_says_so(tmp_path, capsys):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"trinodes_graph": 1, "nodes": {"src": GRAPH["nodes"]["src"]}}))
    assert main(["render", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"trinodes: error: {path}: /nodes: nothing to render") and "write" in err


def test_set_gives_text_parameters_their_text(graph_path, capsys):
    # a part index and a number-like CDL id are text parameters: --set must not make them ints
    from trinodes.engine.graph import Graph, parse_set

    g = Graph.load(graph_path)
    g.add("cdl", "cdl", inputs={"image": "src"})
    g.add("plate", "read", path="plate.exr")
    over = dict(parse_set(s) for s in ("plate.part=1", "cdl.cccid=1.50", "src.width=4",
                                       "cdl.saturation=1e0"))
    params = {n: nd.params for n, nd in g.with_overrides(over).nodes.items()}
    assert params["plate"]["part"] == "1" and params["cdl"]["cccid"] == "1.50"
    assert params["src"]["width"] == 4 and type(params["src"]["width"]) is int
    assert params["cdl"]["saturation"] == 1.0 and type(params["cdl"]["saturation"]) is float


def test_sigterm_unwinds_like_ctrl_c_and_leaves_no_temporary_file(tmp_path):
    import signal
    import time

    path = write_graph(tmp_path / "g.json",
                       pattern_chain("slow", "test_sleep", {"seconds": 30}, size=(64, 64)))
    nodes = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sequence")
    code = (f"import sys; sys.path.insert(0, {nodes!r}); import slow_node; "
            f"slow_node.register_nodes(); "
            f"from trinodes.cli import main; sys.exit(main(['render', {str(path)!r}]))")
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    time.sleep(5)                                            # imports done, sleeping
    start = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert time.monotonic() - start < 20                     # not after the 30 s sleep
    assert "trinodes: interrupted" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_bake_makes_the_output_folder(tmp_path, capsys):
    out = tmp_path / "luts" / "show" / "look.clf"
    graph = os.path.join(os.path.dirname(__file__), os.pardir, "graphs", "rotate_hue.json")
    assert main(["bake", graph, "--from", "recolor", "--to", "gamut", "-o", str(out)]) == 0
    assert out.is_file()


def test_render_checks_only_the_files_it_reads(tmp_path, capsys):
    graph = {"trinodes_graph": 1, "nodes": dict(GRAPH["nodes"], spare={
        "op": "read", "params": {"path": "not-used.exr"}})}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(graph))
    assert main(["render", str(path), "--quiet"]) == 0       # no sink needs "spare"
    assert main(["validate", str(path)]) == 2                # but the file is named broken
    assert "/nodes/spare/params/path: file 'not-used.exr' not found" in capsys.readouterr().err
