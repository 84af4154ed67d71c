import json

import engine_helpers  # noqa: F401
import numpy as np
import pytest
from registered import registered

from trinodes.engine import ColorNode, Float

CALLS = {"gain": 0}


class TestGain(ColorNode):
    """Multiply colour by ``gain`` (a test node that counts its evaluations)."""

    op = "test_gain"
    params = (Float("gain", 1.0, min=0.0, max=100.0),)

    def apply(self, rgb, p, inputs, ctx, state=None):
        CALLS["gain"] += 1
        return rgb * np.float32(p.gain)


@pytest.fixture(scope="module", autouse=True)
def test_nodes():
    with registered(TestGain):
        yield


@pytest.fixture
def calls():
    CALLS["gain"] = 0
    return CALLS


@pytest.fixture
def graph_file(tmp_path):
    def make(data):
        path = tmp_path / "graph.json"
        path.write_text(json.dumps(data) if not isinstance(data, str) else data)
        return path
    return make
