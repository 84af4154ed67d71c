"""Per-frame graphs: ``${frame}`` in parameters, frame patterns in paths
(:mod:`trinodes.sequence.substitute`)."""

from trinodes.engine import Graph
from trinodes.sequence.substitute import (
    frame_graph,
    frame_overrides,
    is_sequence_graph,
    substitute_frame,
    template_graph,
)


def test_substitute_frame():
    assert substitute_frame("grade.${frame}.cdl", 1001) == "grade.1001.cdl"
    assert substitute_frame("${frame}", 7) == 7  # the whole value: an integer
    assert substitute_frame("${frame:04d}", 7) == "0007"
    assert substitute_frame({"a": ["x${frame}", 1.5]}, 2) == {"a": ["x2", 1.5]}


def _graph():
    g = Graph()
    g.add("src", "read", path="plate.####.exr")
    g.add("size", "pattern", width="${frame}", height=4)
    g.add("st", "read_structure", path="shot/structure.####.json")
    g.add("fit", "fit_structure", inputs={"image": "src"}, mode="track",
          structures="track.####.json")
    g.add("out", "write", inputs={"image": "src"}, path="out/v${frame:03d}.####.exr")
    return g


def test_frame_graph_rewrites_params_and_keeps_self_expanding_patterns():
    g = frame_graph(_graph(), 12)
    params = {name: nd.params for name, nd in g.nodes.items()}
    assert params["size"]["width"] == 12
    assert params["st"]["path"] == "shot/structure.0012.json"  # read_structure: expanded here
    assert params["src"]["path"] == "plate.####.exr"  # read/write/fit expand from ctx.frame
    assert params["fit"]["structures"] == "track.####.json"
    assert params["out"]["path"] == "out/v012.####.exr"
    assert g.nodes["st"].meta == {"frame_params": {"path": "shot/structure.####.json"}}
    assert g.validate() == []


def test_the_graph_of_another_frame_comes_from_any_frame_graph():
    shot = _graph()
    assert frame_graph(frame_graph(shot, 5), 9) == frame_graph(shot, 9)
    assert template_graph(frame_graph(shot, 5)) == shot
    assert frame_overrides(frame_graph(shot, 5), 5) == {}


def test_is_sequence_graph():
    assert is_sequence_graph(_graph())
    still = Graph()
    still.add("src", "read", path="plate.exr")
    assert not is_sequence_graph(still)
