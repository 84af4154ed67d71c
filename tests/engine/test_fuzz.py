"""The loader never raises anything but ValidationError, and never hangs, on any JSON."""

import copy
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trinodes.engine.graph import Graph
from trinodes.errors import ValidationError

VALID = {
    "trinodes_graph": 1,
    "color": {"working_space": "scene_linear"},
    "nodes": {
        "src": {"op": "pattern", "params": {"kind": "ramp", "width": 4, "height": 2}},
        "cc": {"op": "colorspace", "inputs": {"image": "src"}, "params": {"to": "ACEScct"}},
        "out": {"op": "write", "inputs": {"image": "cc"}, "params": {"path": "o.exr"}},
    },
}

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False)
    | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=20,
)


def load_and_validate(data):
    try:
        Graph.from_dict(data).validate()
    except ValidationError:
        pass


@settings(max_examples=150, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(json_values)
def test_random_json_documents(data):
    load_and_validate(data)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, prefix + (i,))


PATHS = [p for p in _paths(VALID) if p]


@settings(max_examples=200, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(PATHS), json_values, st.booleans())
def test_random_mutations_of_a_valid_graph(path, value, delete):
    data = copy.deepcopy(VALID)
    parent = data
    for key in path[:-1]:
        parent = parent[key]
    if delete and isinstance(parent, dict):
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    load_and_validate(data)


@settings(max_examples=100, deadline=2000)
@given(st.text(max_size=200))
def test_random_text(text):
    try:
        Graph.loads(text).validate()
    except ValidationError:
        pass


def test_deeply_nested_json_is_an_error_not_a_crash():
    text = "[" * 100000 + "]" * 100000
    with pytest.raises(ValidationError, match="not valid JSON"):
        Graph.loads(text)
    nested = '{"trinodes_graph": 1, "nodes": {}, "meta": ' + "[" * 100000 + "]" * 100000 + "}"
    with pytest.raises(ValidationError, match="not valid JSON"):
        Graph.loads(nested)
    assert Graph.loads(json.dumps(VALID)) == Graph.from_dict(VALID)   # and the parser still works
