"""Graph model: programmatic building, JSON round trip, overrides, relative paths."""

import json

import pytest
from engine_helpers import simple_graph

from trinodes.engine.graph import Graph, parse_set
from trinodes.errors import ValidationError


def test_round_trip_to_dict_and_file(tmp_path):
    g = simple_graph()
    g.extra["meta"] = {"author": "me"}
    assert Graph.from_dict(json.loads(json.dumps(g.to_dict()))) == g
    path = tmp_path / "g.json"
    g.save(path)
    assert Graph.load(path) == g
    assert Graph.load(path).extra["meta"] == {"author": "me"}


def test_parse_set_values():
    key, value = parse_set("fit.k=4")            # a number keeps its text for text parameters
    assert key == "fit.k" and value == "4" and value.value == 4
    assert parse_set("cdl.slope=[1,1,1.1]") == ("cdl.slope", [1, 1, 1.1])
    assert parse_set("src.path=a b.exr") == ("src.path", "a b.exr")
    with pytest.raises(ValidationError):
        parse_set("nodot=3")


def test_overrides_do_not_touch_the_original():
    g = simple_graph()
    h = g.with_overrides({"gain.gain": 3.0})
    assert h.nodes["gain"].params["gain"] == 3.0 and g.nodes["gain"].params["gain"] == 2.0
    with pytest.raises(ValidationError, match="no node named 'gian'"):
        g.with_overrides({"gian.gain": 3.0})


def test_relative_paths_resolve_against_graph_folder(tmp_path):
    sub = tmp_path / "shots"
    sub.mkdir()
    simple_graph("out.exr").save(sub / "g.json")
    result = Graph.load(sub / "g.json").render()
    assert result.written == [str(sub / "out.exr")]
    assert (sub / "out.exr").exists()
