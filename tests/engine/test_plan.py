"""One plan per render: the DAG built once, each input file opened at most twice, one run object
and one context per node, and intermediates let go after their last consumer."""

import gc
import weakref

import numpy as np
import OpenImageIO as oiio
import pytest
from image_files import write_image

import trinodes.engine.graph as graph_module
import trinodes.engine.plan as plan_module
import trinodes.engine.validate as validate_module
from trinodes.engine.cache import MemoryCache
from trinodes.engine.execute import Executor
from trinodes.engine.graph import Graph
from trinodes.engine.plan import Plan
from trinodes.errors import ValidationError


def _read_chain(tmp_path, width=32, height=16):
    path = write_image(tmp_path / "in.exr", np.random.default_rng(1).random((height, width, 3)))
    g = Graph(path=str(tmp_path / "g.json"))
    g.add("src", "read", path="in.exr")
    g.add("ev", "exposure", inputs={"image": "src"}, stops=0.5)
    g.add("sat", "saturation", inputs={"image": "ev"}, saturation=1.2)
    g.add("out", "write", inputs={"image": "sat"}, path="out.exr", bit_depth="float")
    return g, path


@pytest.fixture
def counts(monkeypatch):
    """Counts of DAG builds, of OIIO opens per file and of node contexts made."""
    seen = {"dags": 0, "opens": {}, "contexts": 0}
    build = validate_module.build_dag

    def counting_build(graph):
        seen["dags"] += 1
        return build(graph)

    open_input = oiio.ImageInput.open

    def counting_open(path, *args):
        seen["opens"][str(path)] = seen["opens"].get(str(path), 0) + 1
        return open_input(path, *args)

    context = plan_module.RenderContext

    def counting_context(*args, **kwargs):
        seen["contexts"] += 1
        return context(*args, **kwargs)

    monkeypatch.setattr(validate_module, "build_dag", counting_build)
    monkeypatch.setattr(plan_module, "build_dag", counting_build)
    monkeypatch.setattr(graph_module, "build_dag", counting_build)
    monkeypatch.setattr(oiio.ImageInput, "open", staticmethod(counting_open))
    monkeypatch.setattr(plan_module, "RenderContext", counting_context)
    return seen


@pytest.mark.parametrize("stream_pixels", [None, 1], ids=["whole", "streamed"])
def test_a_render_builds_its_dag_once_and_opens_its_input_at_most_twice(tmp_path, counts,
                                                                         stream_pixels):
    g, path = _read_chain(tmp_path)
    result = g.render(check_files=True, fuse=False, stream_pixels=stream_pixels)
    assert result.written == [str(tmp_path / "out.exr")]
    assert bool(result.streamed) == (stream_pixels == 1)
    assert counts["dags"] == 1
    assert counts["opens"][path] == 2        # its header while planning, its pixels
    assert counts["contexts"] == len(g.nodes)


def test_a_missing_input_is_found_by_the_plan_before_any_pixel(tmp_path, counts):
    g, path = _read_chain(tmp_path)
    g.nodes["src"].params["path"] = "gone.exr"
    with pytest.raises(ValidationError, match="/nodes/src/params/path: file 'gone.exr' not found"):
        g.render(check_files=True)
    assert counts["opens"] == {}


def test_an_unreadable_input_is_reported_at_its_path(tmp_path):
    g, path = _read_chain(tmp_path)
    (tmp_path / "in.exr").write_bytes(b"not an image")
    with pytest.raises(ValidationError, match="/nodes/src/params/path: .*in.exr"):
        g.render(check_files=True)


def test_the_plan_holds_one_run_per_node_with_resolved_params():
    g = Graph()
    g.add("src", "pattern", width=4, height=2)
    g.add("ev", "exposure", inputs={"image": "src"}, stops=1.0)
    plan = Plan(g, g.check())
    run = plan.run("ev")
    assert plan.run("ev") is run
    assert run.params.stops == 1.0 and run.params.mix == 1.0   # a default, resolved
    assert run.source() == "src" and run.ctx.node == "ev"
    assert run.ctx.written is plan.written
    assert plan.order(["ev"]) == ["src", "ev"]


def test_an_intermediate_is_released_after_its_last_consumer():
    g = Graph()
    g.add("src", "pattern", kind="hue_sweep", width=16, height=8)
    g.add("a", "exposure", inputs={"image": "src"}, stops=1.0)
    g.add("b", "exposure", inputs={"image": "a"}, stops=-1.0)
    g.add("c", "saturation", inputs={"image": "b"}, saturation=1.5)
    refs, alive = {}, {}

    def progress(done, total, name):
        if name in ("a", "b") and name in executor.values and name not in refs:
            refs[name] = weakref.ref(executor.values[name]["image"].pixels)
        if name == "c" and done < total:                # c starts: a and b are consumed
            gc.collect()
            alive.update({n: ref() is not None for n, ref in refs.items()})

    executor = Executor(g, g.check(), cache=MemoryCache(max_bytes=0), fuse=False,
                        progress=progress)
    result = executor.run(["c"])
    assert set(refs) == {"a", "b"}
    assert alive == {"a": False, "b": True}            # b is c's input until c has run
    assert list(result.outputs) == ["c"]


def test_the_memory_cache_and_the_targets_keep_what_they_hold():
    g = Graph()
    g.add("src", "pattern", kind="hue_sweep", width=16, height=8)
    g.add("a", "exposure", inputs={"image": "src"}, stops=1.0)
    g.add("b", "exposure", inputs={"image": "a"}, stops=-1.0)
    executor = Executor(g, g.check(), fuse=False)
    result = executor.run(["a", "b"])
    assert set(result.outputs) == {"a", "b"}
    assert executor.cache.get(result.keys["src"]) is not None
