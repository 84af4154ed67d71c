"""``trinodes render --frames``: sequences, ``${frame}``, bad frames, workers, held structures."""

import os
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio
import pytest
from shot_helpers import link_shot, write_graph, write_sphere_shot

from trinodes.cli import main
from trinodes.engine import Graph
from trinodes.errors import FrameError
from trinodes.method.structure import Structure
from trinodes.sequence.local import plan_workers, render_frames
from trinodes.threads import cpu_count

FRAMES = range(1001, 1005)


def _nodes(**fit):
    return {
        "src": {"op": "read", "params": {"path": "plate.####.exr"}},
        "grade": {"op": "exposure", "inputs": {"image": "src"}, "params": {"stops": 0.5}},
        "fit": {"op": "fit_structure", "inputs": {"image": "src"}, "params": {"k": 3, **fit}},
        "flt": {"op": "structural_filter", "inputs": {"image": "grade", "structure": "fit"},
                "params": {"factor": 0.5}},
        "out": {"op": "write", "inputs": {"image": "flt"}, "params": {"path": "out/o.%04d.exr"}},
    }


@pytest.fixture(scope="module")
def plates(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plates")
    write_sphere_shot(folder, FRAMES, size=16)
    return folder


@pytest.fixture
def shot(plates, tmp_path):
    """A shot folder: links to the plates, an ``out`` folder and a graph file."""
    link_shot(plates, tmp_path)

    def make(**fit):
        return write_graph(tmp_path, _nodes(**fit))
    return make


def _bytes(path) -> bytes:
    with open(path, "rb") as fh:
        return fh.read()


def _pixels(path):
    inp = oiio.ImageInput.open(str(path))
    try:
        return inp.read_image(0, 0, 0, 3, "float"), inp.spec().get_int_attribute("trinodes:frame")
    finally:
        inp.close()


def test_render_frames_writes_each_frame_with_its_number(shot, capsys):
    graph = shot()
    assert main(["render", graph, "--frames", "1001-1004", "--workers", "2"]) == 0
    out, err = capsys.readouterr()
    folder = os.path.dirname(graph)
    expected = [os.path.join(folder, "out", f"o.{f}.exr") for f in FRAMES]
    assert out.split() == expected
    assert "rendered 4 of 4 frames on 2 workers" in err
    for frame, path in zip(FRAMES, expected, strict=False):
        pixels, tag = _pixels(path)
        assert tag == frame
        single = Graph.load(graph).render(frame=frame)  # one frame in this process
        assert single.written == [path] and np.array_equal(_pixels(path)[0], pixels)


def test_local_workers_give_bit_identical_files(shot, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")  # else files record the render time
    g = Graph.load(shot())
    one = render_frames(g, FRAMES, workers=1)
    first = {p: _bytes(p) for p in one.written}
    two = render_frames(g, FRAMES, workers=2)
    assert two.workers == min(2, cpu_count()) and two.workers * two.threads <= cpu_count()
    assert {p: _bytes(p) for p in two.written} == first


def test_frame_steps_and_lists(shot, capsys):
    graph = shot()
    assert main(["render", graph, "--frames", "1001-1004x3", "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert sorted(os.listdir(os.path.join(os.path.dirname(graph), "out"))) == ["o.1001.exr",
                                                                               "o.1004.exr"]


def test_frame_reaches_parameters(tmp_path):
    graph = write_graph(tmp_path, {
        "src": {"op": "pattern", "params": {"width": "${frame}", "height": 2}},
        "out": {"op": "write", "inputs": {"image": "src"},
                "params": {"path": "w${frame}.exr", "bit_depth": "float"}}})
    shot = render_frames(Graph.load(graph), [3, 5], workers=1)
    assert [_pixels(p)[0].shape[1] for p in shot.written] == [3, 5]


def test_an_output_without_its_frame_is_refused(shot, capsys):
    graph = shot()
    assert main(["render", graph, "--frames", "1001-1002", "--set", "out.path=out/o.exr"]) == 2
    err = capsys.readouterr().err
    assert err.strip().endswith("/nodes/out/params/path: every frame would write 'out/o.exr': "
                                "name the frame in it (out.####.exr, ${frame})")
    assert main(["render", graph, "--frames", "1001", "--set", "out.path=out/o.exr"]) == 0


def test_a_missing_frame_fails_the_render_naming_it(shot, capsys):
    graph = shot()
    assert main(["render", graph, "--frames", "1001-1006", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"trinodes: error: {graph}: frame 1005: ") and "plate.1005.exr" in err
    assert len(err.strip().splitlines()) == 1


def test_bad_frames_are_skipped_and_listed_with_exit_status_3(shot, capsys):
    graph = shot()
    folder = os.path.dirname(graph)
    os.remove(os.path.join(folder, "plate.1002.exr"))
    with open(os.path.join(folder, "plate.1002.exr"), "wb") as fh:
        fh.write(b"not an exr at all")  # unreadable
    code = main(["render", graph, "--frames", "1001-1005", "--skip-bad-frames", "--workers", "2"])
    out, err = capsys.readouterr()
    assert code == 3
    assert sorted(os.listdir(os.path.join(folder, "out"))) == ["o.1001.exr", "o.1003.exr",
                                                               "o.1004.exr"]
    assert "trinodes: skipped frame 1002: " in err and "trinodes: skipped frame 1005: " in err
    assert err.strip().endswith("trinodes: 2 of 5 frames skipped: 1002,1005")


def test_a_pattern_without_frames_and_flags_without_frames(shot, capsys):
    graph = shot()
    assert main(["render", graph]) == 2
    err = capsys.readouterr().err
    assert "plate.####.exr: path is a frame pattern but no frame is set" in err
    assert "frames on disk: 1001-1004" in err
    assert main(["render", graph, "--workers", "2"]) == 2
    assert "--frames: --workers, --scheduler and --skip-bad-frames" in capsys.readouterr().err
    assert main(["render", graph, "--frames", "1004-1001"]) == 2
    assert "--frames: '1004-1001' ends before it starts" in capsys.readouterr().err


def test_dask_is_imported_only_for_a_cluster_render():
    code = ("import sys, trinodes.cli, trinodes.sequence.local, trinodes.cli.render; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "[]", out.stderr


def test_plan_workers_never_oversubscribes_the_cores():
    for cores in (1, 2, 3, 8, 16, 64):
        for workers in (None, 1, 2, 5, 100):
            for frames in (1, 3, 1000):
                n, threads = plan_workers(workers, frames, cores)
                assert 1 <= n <= min(frames, cores) and n * threads <= cores


def test_frames_mode_fits_once_on_reference_frames_and_holds(shot):
    graph = shot(mode="frames", reference_frames="1001-1004x3", structures="held.json")
    folder = os.path.dirname(graph)
    result = render_frames(Graph.load(graph), FRAMES, workers=2)
    held_path = os.path.join(folder, "held.json")
    assert result.prepared == [held_path]
    held = Structure.load(held_path)
    assert held.meta["shot"]["reference_frames"] == "1001-1004x3"
    # every frame used it: rendering a frame with the held structure read from its file agrees
    g = Graph.load(graph)
    g.nodes["fit"].op, g.nodes["fit"].params = "read_structure", {"path": "held.json"}
    g.nodes["fit"].inputs = {}
    for frame in FRAMES:
        before = _pixels(os.path.join(folder, "out", f"o.{frame}.exr"))[0]
        g.render(frame=frame)
        assert np.array_equal(_pixels(os.path.join(folder, "out", f"o.{frame}.exr"))[0], before)
    # a second render finds the held structure current; editing a reference plate refits it
    mtime = os.stat(held_path).st_mtime_ns
    assert render_frames(Graph.load(graph), FRAMES, workers=1).prepared == []
    assert os.stat(held_path).st_mtime_ns == mtime
    os.remove(os.path.join(folder, "plate.1004.exr"))
    write_sphere_shot(folder, [1004], size=16, noise=0.05)
    assert render_frames(Graph.load(graph), FRAMES, workers=1).prepared == [held_path]
    assert Structure.load(held_path) != held


def test_frames_mode_pools_differ_from_a_single_frame_fit(shot):
    graph = Graph.load(shot(mode="frames", reference_frames="1001-1004"))
    held = graph.evaluate("fit", frame=1001)
    graph.nodes["fit"].params["mode"] = "single"
    single = graph.evaluate("fit", frame=1001)
    assert held.k == single.k == 3 and held != single


def test_frames_mode_reference_frame_errors_name_the_frame(shot):
    graph = Graph.load(shot(mode="frames", reference_frames="1001-1009x8"))
    with pytest.raises(FrameError, match=r"frame 1001: .*reference_frames: frame 1009: "):
        render_frames(graph, [1001], workers=1)


def test_disk_cache_skips_frames_already_written(shot, tmp_path):
    g = Graph.load(shot())
    cache = str(tmp_path / "cache")
    first = render_frames(g, FRAMES, workers=1, disk_cache=cache)
    again = render_frames(g, FRAMES, workers=2, disk_cache=cache)
    assert first.up_to_date == 0 and again.up_to_date == len(FRAMES) and again.written == []
