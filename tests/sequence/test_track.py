"""``fit_structure`` in ``track`` mode: the pre-pass, its files, and a steadier structure."""

import numpy as np
import pytest
from shot_helpers import write_graph, write_sphere_shot

from trinodes.engine import Graph
from trinodes.errors import FrameError, NodeError, ValidationError
from trinodes.method.structure import Structure
from trinodes.sequence.local import render_frames
from trinodes.sequence.substitute import frame_graph
from trinodes.sequence.track import track_shot

FRAMES = list(range(1, 21))


def _nodes(smoothing=0.8, structures="track/s.####.json"):
    return {
        "src": {"op": "read", "params": {"path": "plate.####.exr"}},
        "fit": {"op": "fit_structure", "inputs": {"image": "src"}, "params": {"k": 3}},
        "trk": {"op": "fit_structure", "inputs": {"image": "src"},
                "params": {"k": 3, "mode": "track", "smoothing": smoothing,
                           "structures": structures}},
        "flt": {"op": "structural_filter", "inputs": {"image": "src", "structure": "trk"},
                "params": {"factor": 0.5}},
        "out": {"op": "write", "inputs": {"image": "flt"}, "params": {"path": "out/o.####.exr"}},
    }


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    """Spheres under a slowly changing light, with noise: 20 frames of 48x48 plates."""
    folder = tmp_path_factory.mktemp("track")
    write_sphere_shot(folder, FRAMES, size=24, noise=0.02)
    (folder / "track").mkdir()
    (folder / "out").mkdir()
    return folder


def _track(folder, **kw):
    graph = Graph.load(write_graph(folder, _nodes(**kw)))
    return graph, track_shot(graph, FRAMES, frame_graph(graph, FRAMES[0]).check())


def _jitter(vertices) -> float:
    """Frame-to-frame vertex movement: RMS over frames and vertices of |v(t+1) - v(t)|."""
    steps = np.diff(np.asarray(vertices), axis=0)
    return float(np.sqrt(np.mean(np.sum(steps ** 2, axis=-1))))


def test_tracked_structures_jitter_at_least_10x_less_than_independent_fits(shot):
    graph, result = _track(shot)
    assert result.written == [str(shot / "track" / f"s.{f:04d}.json") for f in FRAMES]
    tracked = [Structure.load(p) for p in result.written]
    independent = [frame_graph(graph, f).evaluate("fit", frame=f) for f in FRAMES]
    ratio = _jitter([s.vertices for s in independent]) / _jitter([s.vertices for s in tracked])
    print(f"jitter: independent / tracked = {ratio:.1f}")
    assert ratio >= 10.0, ratio
    # the track follows the shot: its hues stay within the independent fits' spread
    hues = lambda ss: np.degrees(np.unwrap([s.angles() for s in ss], axis=0))  # noqa: E731
    assert np.abs(hues(tracked) - hues(independent)).max() < 1.0
    assert [s.names for s in tracked] == [tracked[0].names] * len(FRAMES)  # same vertex order
    assert tracked[4].meta["track"]["frame"] == 5 and tracked[4].meta["track"]["frames"] == "1-20"


def test_smoothing_one_holds_the_first_frame_and_zero_keeps_each_fit(shot):
    _, held = _track(shot, smoothing=1.0, structures="track/h.####.json")
    first = Structure.load(held.written[0]).vertices
    assert all(np.allclose(Structure.load(p).vertices, first) for p in held.written)
    _, raw = _track(shot, smoothing=0.0, structures="track/r.####.json")
    raw_vertices = np.array([Structure.load(p).vertices for p in raw.written])
    assert _jitter(raw_vertices) > 0


def test_the_render_runs_the_pre_pass_then_frames_use_their_structure(shot):
    graph = Graph.load(write_graph(shot, _nodes(structures="track/c.####.json"), "render.json"))
    result = render_frames(graph, FRAMES[:6], workers=2)
    files = [str(shot / "track" / f"c.{f:04d}.json") for f in FRAMES[:6]]
    assert result.prepared == files
    assert result.written == [str(shot / "out" / f"o.{f:04d}.exr") for f in FRAMES[:6]]
    # each frame's node gives its frame's file; read_structure reads the same pattern
    reader = Graph()
    reader.add("trk", "read_structure", path=str(shot / "track" / "c.####.json"))
    for frame, path in zip(FRAMES[:6], files, strict=False):
        tracked = frame_graph(graph, frame).evaluate("trk", frame=frame)
        assert tracked == Structure.load(path) == frame_graph(reader, frame).evaluate("trk")


def test_without_the_pre_pass_a_frame_says_what_is_missing(shot):
    graph = Graph.load(write_graph(shot, _nodes(structures="track/none.####.json"), "x.json"))
    with pytest.raises(NodeError, match=r"no tracked structure for frame 3 .*none\.0003\.json"):
        graph.evaluate("trk", frame=3)
    still = Graph()
    still.add("src", "pattern", kind="hue_sweep")
    still.add("trk", "fit_structure", inputs={"image": "src"}, mode="track",
              structures="s.####.json")
    with pytest.raises(NodeError, match="track mode needs a frame: render with --frames"):
        still.evaluate("trk")


def test_files_tracked_with_other_parameters_are_not_used(shot):
    graph, _ = _track(shot, smoothing=0.5, structures="track/p.####.json")
    graph.nodes["trk"].params["smoothing"] = 0.6
    with pytest.raises(NodeError, match="tracked with other parameters"):
        graph.evaluate("trk", frame=2)


def test_a_bad_frame_stops_the_pre_pass_naming_it(shot):
    graph = Graph.load(write_graph(shot, _nodes(structures="track/b.####.json"), "b.json"))
    with pytest.raises(FrameError, match=r"^frame 21: track pre-pass of /nodes/trk: "):
        render_frames(graph, [19, 20, 21], workers=1)


@pytest.mark.parametrize("params, where, message", [
    ({"mode": "track"}, "structures", "track mode needs a frame pattern"),
    ({"mode": "track", "structures": "s.json"}, "structures", "track mode needs a frame pattern"),
    ({"mode": "frames"}, "reference_frames", "expected frames like 1001-1100"),
    ({"mode": "frames", "reference_frames": "1-9y"}, "reference_frames", "is not a frame"),
    ({"mode": "frames", "reference_frames": "1-9", "structures": "s.####.json"}, "structures",
     "not a frame pattern"),
])
def test_shot_parameters_are_validated(params, where, message):
    g = Graph()
    g.add("src", "pattern")
    g.add("fit", "fit_structure", inputs={"image": "src"}, **params)
    with pytest.raises(ValidationError) as info:
        g.check()
    assert [i.location for i in info.value.issues] == [f"/nodes/fit/params/{where}"]
    assert message in info.value.issues[0].message
