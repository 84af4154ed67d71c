"""Every validation error of a graph file, each with its location."""

import json

import pytest

from trinodes.engine.graph import Graph
from trinodes.errors import ValidationError


def issues_of(data):
    try:
        g = Graph.from_dict(data, "g.json")
    except ValidationError as exc:
        return [str(i) for i in exc.issues]
    return [str(i) for i in g.validate()]


def base(**nodes):
    return {"trinodes_graph": 1, "nodes": nodes}


SRC = {"op": "pattern", "params": {"width": 4, "height": 4}}


def test_valid_graph_has_no_issues():
    assert issues_of(base(src=SRC, out={"op": "write", "inputs": {"image": "src"},
                                        "params": {"path": "o.exr"}})) == []


@pytest.mark.parametrize("data, where, words", [
    ([], "/", "JSON object"),
    ({"nodes": {}}, "/trinodes_graph", "missing"),
    ({"trinodes_graph": 2, "nodes": {}}, "/trinodes_graph", "newer than the supported"),
    ({"trinodes_graph": "1", "nodes": {}}, "/trinodes_graph", "version number"),
    ({"trinodes_graph": 1, "nodes": []}, "/nodes", "expected an object"),
    (base(x={"op": "pattern", "params": []}), "/nodes/x/params", "expected an object"),
    (base(x={"op": "pattern", "colour": 1}), "/nodes/x/colour", "unknown key"),
    (base(**{"a.b": SRC}), "/nodes/a.b", "node name"),
    ({"trinodes_graph": 1, "color": {"confg": "x"}, "nodes": {}}, "/color/confg", "unknown key"),
])
def test_structural_errors(data, where, words):
    found = issues_of(data)
    assert any(i.startswith(where + ":") and words in i for i in found), found


def test_unknown_op_suggests_close_matches():
    found = issues_of(base(x={"op": "colorspce"}))
    assert len(found) == 1
    assert found[0].startswith("/nodes/x/op: unknown op 'colorspce' (did you mean 'colorspace'")


@pytest.mark.parametrize("params, where, words", [
    ({"widht": 3}, "/nodes/src/params/widht", "did you mean 'width'"),
    ({"width": "3"}, "/nodes/src/params/width", "expected an integer"),
    ({"width": 0}, "/nodes/src/params/width", "below the minimum"),
    ({"kind": "stripes"}, "/nodes/src/params/kind", "is not one of"),
    ({"color": [1, 2]}, "/nodes/src/params/color", "list of 3 numbers"),
])
def test_parameter_errors(params, where, words):
    found = issues_of(base(src={"op": "pattern", "params": params}))
    assert len(found) == 1 and found[0].startswith(where) and words in found[0], found


def test_missing_required_parameter_and_input():
    found = issues_of(base(out={"op": "write"}))
    assert "/nodes/out/params/path: missing required parameter of 'write'" in found
    assert any(i.startswith("/nodes/out/inputs/image: missing required input") for i in found)


def test_unknown_colour_space_is_reported_with_suggestion():
    found = issues_of(base(src=SRC, cc={"op": "colorspace", "inputs": {"image": "src"},
                                        "params": {"to": "ACEScgg"}}))
    assert len(found) == 1 and found[0].startswith("/nodes/cc/params/to:") and "ACEScg" in found[0]


def test_dangling_reference_and_missing_output():
    found = issues_of(base(src=SRC, a={"op": "colorspace", "inputs": {"image": "scr"}},
                           b={"op": "colorspace", "inputs": {"image": "src.structure"}}))
    assert "/nodes/a/inputs/image: no node named 'scr' (did you mean 'src'?)" in found
    assert any(i.startswith("/nodes/b/inputs/image: node 'src' (pattern) has no output 'structure'")
               for i in found)


def test_unknown_input_port():
    found = issues_of(base(src=SRC, a={"op": "colorspace", "inputs": {"image": "src", "img": "src"}}))
    assert any(i.startswith("/nodes/a/inputs/img:") for i in found), found


def test_cycle_names_its_nodes():
    found = issues_of(base(a={"op": "colorspace", "inputs": {"image": "b"}},
                           b={"op": "colorspace", "inputs": {"image": "a"}}))
    assert any(i.startswith("/nodes: cycle:") and "a" in i and "b" in i for i in found), found


def test_all_errors_are_collected_at_once():
    found = issues_of(base(a={"op": "nope"}, b={"op": "pattern", "params": {"width": -1}},
                           c={"op": "write", "inputs": {"image": "zzz"}, "params": {"path": "x.png"}}))
    assert len(found) == 3


def test_unknown_config_is_a_color_issue():
    data = {"trinodes_graph": 1, "color": {"config": "ocio://no-such-config"}, "nodes": {"src": SRC}}
    found = issues_of(data)
    assert len(found) == 1 and found[0].startswith("/color/config:"), found


def test_unknown_working_space():
    data = {"trinodes_graph": 1, "color": {"working_space": "nope"}, "nodes": {"src": SRC}}
    found = issues_of(data)
    assert len(found) == 1 and "nope" in found[0], found


def test_invalid_json_text(graph_file):
    with pytest.raises(ValidationError) as err:
        Graph.load(graph_file("{not json"))
    assert "graph.json" in str(err.value) and "not valid JSON" in str(err.value)


def test_nan_literal_is_rejected(graph_file):
    with pytest.raises(ValidationError):
        Graph.load(graph_file('{"trinodes_graph": 1, "nodes": {"a": {"op": "pattern", '
                              '"params": {"color": [NaN, 0, 0]}}}}'))


def test_two_outputs_naming_one_file_are_refused():
    write = {"op": "write", "inputs": {"image": "src"}, "params": {"path": "o.exr"}}
    issues = issues_of(base(src=SRC, a=write, b=dict(write, params={"path": "./o.exr"})))
    assert issues == ["/nodes/b/params/path: './o.exr' is also written by node 'a': one output "
                      "would overwrite the other"]


def test_an_output_over_an_input_is_refused(tmp_path):
    plate = tmp_path / "plate.exr"
    plate.write_bytes(b"")
    data = base(src={"op": "read", "params": {"path": str(plate)}},
                out={"op": "write", "inputs": {"image": "src"}, "params": {"path": "plate.exr"}})
    g = Graph.from_dict(data, str(tmp_path / "g.json"))
    assert [str(i) for i in g.validate()] == [
        "/nodes/out/params/path: 'plate.exr' is the file node 'src' reads: writing it would "
        "overwrite that input"]


def test_missing_input_files_are_named_and_patterns_left_to_the_render(tmp_path):
    import numpy as np
    from image_files import write_image

    from trinodes.engine.validate import missing_file_issues

    write_image(tmp_path / "here.exr", np.zeros((2, 2, 3)))
    data = base(a={"op": "read", "params": {"path": "here.exr"}},
                b={"op": "read", "params": {"path": "gone.exr"}},
                c={"op": "read", "params": {"path": "plate.####.exr"}},
                d={"op": "read_structure", "params": {"path": "/no/such/s.json"}},
                e={"op": "cdl", "inputs": {"image": "a"}, "params": {"file": "grade.cc"}})
    g = Graph.from_dict(data, str(tmp_path / "g.json"))
    assert [str(i) for i in missing_file_issues(g)] == [
        f"/nodes/b/params/path: file 'gone.exr' not found (in {tmp_path})",
        "/nodes/d/params/path: file '/no/such/s.json' not found",
        f"/nodes/e/params/file: file 'grade.cc' not found (in {tmp_path})"]


def test_a_key_given_twice_is_refused_where_it_is():
    text = ('{"trinodes_graph": 1, "nodes": {"src": {"op": "pattern"}, "a": {"op": "pattern", '
            '"params": {"width": 4, "height": 2, "width": 8}}, "src": {"op": "pattern"}}}')
    with pytest.raises(ValidationError) as info:
        Graph.loads(text, "g.json")
    assert [str(i) for i in info.value.issues] == [
        "/nodes/src: key given twice (JSON would keep only the last value)",
        "/nodes/a/params/width: key given twice (JSON would keep only the last value)"]


def test_an_input_image_that_does_not_read_is_named(tmp_path):
    from trinodes.engine.validate import missing_file_issues

    (tmp_path / "bad.exr").write_bytes(b"not an image")
    data = base(a={"op": "read", "params": {"path": "bad.exr"}})
    issues = [str(i) for i in missing_file_issues(Graph.from_dict(data, str(tmp_path / "g.json")))]
    assert len(issues) == 1 and issues[0].startswith("/nodes/a/params/path: ")
    assert "bad.exr: cannot read image" in issues[0]


@pytest.mark.parametrize("params, where, words", [
    ({"path": "o.png", "bit_depth": "half"}, "bit_depth", "PNG cannot store half"),
    ({"path": "o.xyz"}, "path", "cannot write '.xyz' files"),
    ({"path": "o.png", "compression": "zip"}, "compression", "takes no compression"),
])
def test_write_settings_a_file_cannot_hold_are_refused_before_rendering(params, where, words):
    issues = issues_of(base(src=SRC, out={"op": "write", "inputs": {"image": "src"},
                                          "params": params}))
    assert len(issues) == 1 and issues[0].startswith(f"/nodes/out/params/{where}: ")
    assert words in issues[0]


def test_a_frame_pattern_in_another_spelling_is_the_same_file(tmp_path):
    # plate.####.exr and plate.%04d.exr name the same files: writing one overwrites the other
    graph = Graph.from_dict({"trinodes_graph": 1, "nodes": {
        "src": {"op": "read", "params": {"path": "plate.####.exr"}},
        "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": "plate.%04d.exr"}}}},
        str(tmp_path / "g.json"))
    issues = [str(i) for i in graph.validate()]
    assert any(i.startswith("/nodes/out/params/path: 'plate.%04d.exr' is the file node 'src' "
                            "reads") for i in issues), issues


def test_an_output_that_is_an_existing_folder_is_named(tmp_path, capsys):
    from trinodes.cli import main

    (tmp_path / "out.exr").mkdir()
    path = tmp_path / "g.json"
    path.write_text(json.dumps(base(src=SRC, out={"op": "write", "inputs": {"image": "src"},
                                                  "params": {"path": "out.exr"}})))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"trinodes: error: {path}: /nodes/out/params/path: 'out.exr' is an existing "
                   f"folder, not a file name (in {tmp_path})\n")
    assert main(["render", str(path), "--quiet"]) == 2
    assert "'out.exr' is an existing folder" in capsys.readouterr().err
