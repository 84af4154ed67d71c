"""Tests of trinodes.engine.schema: the JSON Schema of graph files, and the canonical layout."""

import glob
import json
import os
import subprocess
import sys

import jsonschema
import pytest

from trinodes.engine import Graph
from trinodes.errors import ValidationError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GRAPHS = sorted(glob.glob(os.path.join(ROOT, "graphs", "*.json")))
SHIPPED = os.path.join(ROOT, "trinodes", "data", "graph.schema.json")


@pytest.fixture(scope="module")
def validator():
    with open(SHIPPED, encoding="utf-8") as fh:
        schema = json.load(fh)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_shipped_schema_is_the_generated_one():
    code = ("import json, trinodes; from trinodes.engine.schema import graph_schema; "
            "print(json.dumps(graph_schema(), indent=2))")
    generated = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               check=True).stdout
    with open(SHIPPED, encoding="utf-8") as fh:
        assert fh.read() == generated, "regenerate it with: trinodes schema -o " + SHIPPED


@pytest.mark.parametrize("path", GRAPHS, ids=os.path.basename)
def test_bundled_graphs_validate_against_the_schema(validator, path):
    with open(path, encoding="utf-8") as fh:
        errors = [e.message for e in validator.iter_errors(json.load(fh))]
    assert errors == []


@pytest.mark.parametrize("path", GRAPHS, ids=os.path.basename)
def test_bundled_graphs_round_trip_byte_for_byte(tmp_path, path):
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    saved = tmp_path / "saved.json"
    Graph.load(path).save(saved)
    assert saved.read_text(encoding="utf-8") == text


@pytest.mark.parametrize("node, where", [
    ({"op": "exposure", "params": {"stopz": 1}}, "stopz"),
    ({"op": "exposur"}, "exposur"),
    ({"op": "write", "params": {"bit_depth": "half"}}, "'path' is a required property"),
    ({"op": "fit_structure", "params": {"k": 0}}, "0 is less than the minimum"),
    ({"op": "cdl", "params": {"slope": [1, 1]}}, "is too short"),
    ({"op": "exposure", "inputs": {"imag": "a"}}, "imag"),
])
def test_schema_refuses_what_validation_refuses(validator, node, where):
    doc = {"trinodes_graph": 1, "nodes": {"a": node}}
    messages = " | ".join(e.message for e in validator.iter_errors(doc))
    for e in validator.iter_errors(doc):
        messages += " | " + " | ".join(c.message for c in (e.context or []))
    assert where in messages
    with pytest.raises(ValidationError):
        Graph.from_dict(doc).check()


def test_frame_text_in_a_number_parameter(validator):
    doc = {"trinodes_graph": 1, "nodes": {"a": {"op": "exposure", "params": {"stops": "${frame}"}}}}
    assert list(validator.iter_errors(doc)) == []


def test_save_keeps_key_order_at_every_level(tmp_path):
    text = ('{\n  "meta": {\n    "z": 1,\n    "a": 2\n  },\n  "trinodes_graph": 1,\n  "nodes": {\n'
            '    "ev": {\n      "params": {\n        "stops": 1.0\n      },\n'
            '      "op": "exposure"\n    }\n  }\n}\n')
    src = tmp_path / "g.json"
    src.write_text(text, encoding="utf-8")
    Graph.load(src).save(tmp_path / "out.json")
    assert (tmp_path / "out.json").read_text(encoding="utf-8") == text
