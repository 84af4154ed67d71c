"""Execution: only what sinks need, each node once, content keys, caching across renders."""

import os
import time

import numpy as np
import pytest
from engine_helpers import simple_graph

from trinodes.engine.graph import Graph


def test_only_needed_nodes_are_computed(tmp_path, calls):
    g = simple_graph(str(tmp_path / "o.exr"))
    g.add("unused", "test_gain", inputs={"image": "src"}, gain=5.0)
    result = g.render()
    assert "unused" not in result.evaluated
    assert calls["gain"] == 1


def test_shared_node_runs_once_per_render(tmp_path, calls):
    g = simple_graph(str(tmp_path / "o.exr"))
    g.add("out2", "write", inputs={"image": "gain"}, path=str(tmp_path / "o2.exr"))
    result = g.render()
    assert result.evaluated.count("gain") == 1 and calls["gain"] == 1
    assert sorted(result.written) == sorted([str(tmp_path / "o.exr"), str(tmp_path / "o2.exr")])


def test_identical_subgraphs_share_a_content_key(tmp_path, calls):
    g = simple_graph(str(tmp_path / "o.exr"))
    g.add("src2", "pattern", kind="hue_sweep", width=16, height=8)
    g.add("gain2", "test_gain", inputs={"image": "src2"}, gain=2.0)
    g.add("out2", "write", inputs={"image": "gain2"}, path=str(tmp_path / "o2.exr"))
    result = g.render()
    assert result.keys["gain"] == result.keys["gain2"]
    assert calls["gain"] == 1


def test_changing_a_parameter_changes_the_key_and_the_output():
    g = simple_graph()
    a = g.evaluate("gain")
    key_a = g.render(targets=["gain"]).keys["gain"]
    g.nodes["gain"].params["gain"] = 3.0
    b = g.evaluate("gain")
    assert g.render(targets=["gain"]).keys["gain"] != key_a
    np.testing.assert_allclose(b.rgb, a.rgb * 1.5, rtol=1e-6)


def test_downstream_change_does_not_recompute_upstream(tmp_path, calls):
    g = simple_graph(str(tmp_path / "o.exr"))
    g.add("more", "test_gain", inputs={"image": "gain"}, gain=1.5)
    g.nodes["out"].inputs["image"] = "more"
    g.render()
    assert calls["gain"] == 2
    g.nodes["more"].params["gain"] = 0.5
    result = g.render()
    assert "gain" not in result.evaluated and "more" in result.evaluated
    assert calls["gain"] == 3


def test_read_key_follows_the_file(tmp_path):
    src = tmp_path / "in.exr"
    simple_graph(str(src)).render()
    g = Graph()
    g.add("src", "read", path=str(src))
    key1 = g.render(targets=["src"]).keys["src"]
    time.sleep(0.01)
    simple_graph(str(src)).with_overrides({"gain.gain": 4.0}).render()
    os.utime(src, None)
    assert g.render(targets=["src"]).keys["src"] != key1


def test_write_leaves_no_temporary_files(tmp_path):
    simple_graph(str(tmp_path / "o.exr")).render()
    assert [p.name for p in tmp_path.iterdir()] == ["o.exr"]


def test_disk_cache_makes_an_unchanged_rerender_skip_its_outputs(tmp_path, calls):
    cache = str(tmp_path / "cache")
    out = tmp_path / "o.exr"
    first = simple_graph(str(out)).render(disk_cache=cache)
    assert first.written == [str(out)] and calls["gain"] == 1
    again = simple_graph(str(out)).render(disk_cache=cache)
    assert again.evaluated == [] and again.written == [] and again.up_to_date == ["out"]
    assert calls["gain"] == 1
    changed = simple_graph(str(out)).with_overrides({"gain.gain": 3.0}).render(disk_cache=cache)
    assert changed.written == [str(out)] and calls["gain"] == 2
    out.unlink()
    assert simple_graph(str(out)).render(disk_cache=cache).written == [str(out)]


def test_an_unreadable_input_file_is_named_with_its_node(tmp_path):
    from trinodes.errors import NodeError

    (tmp_path / "bad.exr").write_bytes(b"not an image at all")
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("plate", "read", path="bad.exr")
    g.add("out", "write", inputs={"image": "plate"}, path="out.exr")
    with pytest.raises(NodeError, match=r"^/nodes/plate: .*bad\.exr: cannot read image"):
        g.render()
    assert not (tmp_path / "out.exr").exists()
