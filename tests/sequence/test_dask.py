"""Rendering frames on a real ``dask.distributed`` cluster (LocalCluster, processes, loopback)."""

import logging
import os
import pathlib
import signal
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

distributed = pytest.importorskip("distributed")

import slow_node  # noqa: E402
from registered import registered  # noqa: E402
from shot_helpers import link_shot, write_graph, write_sphere_shot  # noqa: E402

from trinodes.cli import main  # noqa: E402
from trinodes.engine import Graph  # noqa: E402
from trinodes.errors import FrameError, TrinodesError  # noqa: E402
from trinodes.sequence import dask as seq_dask  # noqa: E402
from trinodes.sequence.dask import render_frames_dask  # noqa: E402
from trinodes.sequence.local import render_frames  # noqa: E402
from trinodes.threads import cpu_count, get_threads, set_threads  # noqa: E402

FRAMES = list(range(1, 7))
PRELOAD = os.path.join(os.path.dirname(os.path.abspath(__file__)), "slow_node.py")


@pytest.fixture(scope="module", autouse=True)
def test_nodes():  # test_sleep and test_flaky here too, for the local renders compared
    with registered(*slow_node.NODES):
        yield


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None, preload=[PRELOAD],
                                  silence_logs=logging.CRITICAL) as c:
        yield c


@pytest.fixture(scope="module", autouse=True)
def _reproducible():
    # outputs record their render time unless SOURCE_DATE_EPOCH is set (the frames' jobs
    # carry it to the workers): set it so that two renders of a shot are byte-identical
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SOURCE_DATE_EPOCH", "1700000000")
        yield


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def plates(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dask_plates")
    write_sphere_shot(folder, FRAMES, size=24)  # 64x48 plates
    return folder


@pytest.fixture
def shot(plates, tmp_path):
    link_shot(plates, tmp_path)

    def make(extra=None, **fit):
        nodes = {
            "src": {"op": "read", "params": {"path": "plate.####.exr"}},
            "grade": {"op": "exposure", "inputs": {"image": "src"}, "params": {"stops": 0.25}},
            "fit": {"op": "fit_structure", "inputs": {"image": "src"},
                    "params": {"k": 3, **fit}},
            "flt": {"op": "structural_filter", "inputs": {"image": "grade", "structure": "fit"},
                    "params": {"factor": 0.5}},
            "out": {"op": "write", "inputs": {"image": "flt"},
                    "params": {"path": "out/o.####.exr"}},
        }
        if extra:
            nodes["extra"] = {"op": extra[0], "inputs": {"image": "flt"}, "params": extra[1]}
            nodes["out"]["inputs"]["image"] = "extra"
        return write_graph(tmp_path, nodes)
    return make


def _files(folder) -> dict:
    return {name: (folder / name).read_bytes() for name in sorted(os.listdir(folder))}


def test_a_cluster_render_is_bit_identical_to_a_local_one(cluster, shot, capsys):
    graph = shot(mode="frames", reference_frames="1-6x2", structures="held.json")
    folder = os.path.dirname(graph)
    out = pathlib.Path(folder) / "out"
    assert main(["render", graph, "--frames", "1-6", "--scheduler", cluster.scheduler_address]) == 0
    assert f"6 of 6 frames on {cluster.scheduler_address}" in capsys.readouterr().err
    on_cluster, held = _files(out), pathlib.Path(folder, "held.json").read_text()
    assert sorted(on_cluster) == [f"o.{f:04d}.exr" for f in FRAMES]
    os.remove(os.path.join(folder, "held.json"))
    assert main(["render", graph, "--frames", "1-6", "--workers", "2", "--quiet"]) == 0
    assert _files(out) == on_cluster
    assert pathlib.Path(folder, "held.json").read_text() == held


def test_bad_frames_are_reported_or_skipped_on_the_cluster(cluster, shot, capsys, monkeypatch):
    graph = shot()
    monkeypatch.setenv("TRINODES_SCHEDULER", cluster.scheduler_address)
    assert main(["render", graph, "--frames", "5-8"]) == 2
    assert f"trinodes: error: {graph}: frame 7: " in capsys.readouterr().err
    assert main(["render", graph, "--frames", "5-8", "--skip-bad-frames"]) == 3
    err = capsys.readouterr().err
    assert "on tcp://127.0.0.1" in err and err.strip().endswith("2 of 4 frames skipped: 7-8")


def test_a_failed_frame_is_retried_then_reported(client, shot, tmp_path):
    markers = tmp_path / "markers"
    markers.mkdir()
    graph = Graph.load(shot(extra=("test_flaky", {"folder": str(markers)})))
    result = render_frames_dask(graph, [1, 2, 3], client)
    assert result.rendered == [1, 2, 3] and sorted(os.listdir(markers)) == [
        "tried.1", "tried.2", "tried.3"]
    for name in os.listdir(markers):
        os.remove(markers / name)
    with pytest.raises(FrameError, match=r"failed after 1 tries: RuntimeError: first try of"):
        render_frames_dask(graph, [1, 2], client, retries=0)


def test_no_scheduler_at_the_address(monkeypatch, shot):
    monkeypatch.setattr(seq_dask, "CONNECT_TIMEOUT", 0.5)
    with pytest.raises(TrinodesError, match="--scheduler: no Dask scheduler at tcp://127.0.0.1:9"):
        render_frames_dask(Graph.load(shot()), FRAMES, "tcp://127.0.0.1:9")


def _busy_worker(client, timeout=30.0) -> str:
    """The address of a worker that is rendering a frame (not the pre-pass)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for address, keys in client.processing().items():
            if any(str(k).startswith("trinodes-") and "prepare" not in str(k) for k in keys):
                return address
        time.sleep(0.02)
    raise AssertionError("no frame started")


def test_a_worker_killed_mid_render_loses_and_corrupts_no_frame(client, shot):
    graph = Graph.load(shot(extra=("test_sleep", {"seconds": 0.6})))
    folder = os.path.dirname(graph.path)
    pids = client.run(os.getpid)
    with ThreadPoolExecutor(1) as background:
        render = background.submit(render_frames_dask, graph, FRAMES, client)
        victim = _busy_worker(client)
        time.sleep(0.2)  # well inside the frame's 0.6 s
        os.kill(pids[victim], signal.SIGKILL)
        result = render.result(timeout=120)
    assert result.rendered == FRAMES and result.skipped == {}
    out = pathlib.Path(folder) / "out"
    on_cluster = {name: data for name, data in _files(out).items() if not name.startswith(".")}
    assert sorted(on_cluster) == [f"o.{f:04d}.exr" for f in FRAMES]
    assert victim not in client.scheduler_info()["workers"]  # it died; the nanny started anew
    # the same frames rendered here (where test_sleep is registered too), with the thread
    # budget a frame had on the cluster: 2 workers on this machine's cores
    budget = get_threads()
    set_threads(max(1, cpu_count() // 2))
    try:
        local = render_frames(graph, FRAMES, workers=1)
    finally:
        set_threads(budget)
    assert {os.path.basename(p): pathlib.Path(p).read_bytes() for p in local.written} == on_cluster
