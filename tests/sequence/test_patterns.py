"""Frame patterns, frame ranges and per-frame graphs (``${frame}``, patterns in paths)."""

import doctest
import importlib
import random

import pytest

from trinodes.engine import Graph
from trinodes.errors import ImageIOError, ValidationError
from trinodes.sequence.patterns import (expand_frame, format_frames, frame_path,
                                        has_frame_pattern, parse_frames, scan_frames)
from trinodes.sequence.substitute import (frame_graph, frame_overrides, is_sequence_graph,
                                          substitute_frame, template_graph)


@pytest.mark.parametrize("pattern, frame, expected", [
    ("plate.####.exr", 1001, "plate.1001.exr"),
    ("plate.####.exr", 7, "plate.0007.exr"),
    ("plate.#.exr", 1001, "plate.1001.exr"),  # one digit per '#', as in Nuke (not oiiotool)
    ("plate.@@@.exr", 7, "plate.007.exr"),
    ("plate.%04d.exr", 12, "plate.0012.exr"),
    ("plate.%d.exr", 12, "plate.12.exr"),
    ("plate.####.exr", -5, "plate.-005.exr"),
    ("v##/plate.####.exr", 3, "v03/plate.0003.exr"),
])
def test_expand_frame(pattern, frame, expected):
    assert has_frame_pattern(pattern)
    assert expand_frame(pattern, frame) == expected


def test_plain_paths_are_not_patterns():
    assert not has_frame_pattern("plate.exr")
    assert not has_frame_pattern(None)
    assert frame_path("still.exr", None) == "still.exr"


def test_a_pattern_without_a_frame_is_an_error_naming_the_path_and_the_frames_on_disk(tmp_path):
    for frame in (1001, 1002, 1003, 1005):
        (tmp_path / f"plate.{frame}.exr").write_text("")
    (tmp_path / "plate.10.exr").write_text("")  # too few digits for ####: not a frame of it
    pattern = str(tmp_path / "plate.####.exr")
    assert scan_frames(pattern) == [1001, 1002, 1003, 1005]
    with pytest.raises(ImageIOError, match=r"plate\.####\.exr: path is a frame pattern but no "
                                           r"frame is set.*frames on disk: 1001-1003,1005"):
        frame_path(pattern, None)


@pytest.mark.parametrize("text, frames", [
    ("1001-1005", [1001, 1002, 1003, 1004, 1005]),
    ("1001-1010x3", [1001, 1004, 1007, 1010]),
    ("1,5,10-12", [1, 5, 10, 11, 12]),
    ("1001", [1001]),
    (" 3, 1, 2-3 ", [1, 2, 3]),
    ("-2-1", [-2, -1, 0, 1]),
])
def test_parse_frames(text, frames):
    assert parse_frames(text) == frames


@pytest.mark.parametrize("text, message", [
    ("", "expected frames like 1001-1100"),
    ("1001-1100y2", "'1001-1100y2' is not a frame, START-END or START-ENDxSTEP"),
    ("1010-1001", "'1010-1001' ends before it starts"),
    ("1-10x0", "'1-10x0' has a step below 1"),
    ("1,,2", "'' is not a frame"),
    ("1-100000000", "holds more than 1000000 frames"),
])
def test_bad_frame_ranges_are_one_located_issue(text, message):
    with pytest.raises(ValidationError) as info:
        parse_frames(text)
    assert len(info.value.issues) == 1
    assert info.value.issues[0].location == "--frames"
    assert message in info.value.issues[0].message


def test_format_frames_round_trips():
    rng = random.Random(3)
    for _ in range(200):
        frames = sorted(set(rng.sample(range(990, 1030), rng.randint(1, 25))))
        assert parse_frames(format_frames(frames)) == frames
    assert format_frames(range(1001, 1101, 10)) == "1001-1091x10"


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


@pytest.mark.parametrize("module", ["patterns", "substitute", "shot", "track", "render", "local",
                                    "command", "__init__"])
def test_docstring_examples(module):
    name = "trinodes.sequence" + ("" if module == "__init__" else f".{module}")
    failures, _ = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert failures == 0
