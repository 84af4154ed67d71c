"""Warm-ups (Node.warm_up): started in a background thread once a render plans the node, once
per process; what they raise is ignored; the render's result does not depend on them."""

import threading

import numpy as np
from engine_helpers import simple_graph
from registered import registered

from trinodes.engine import ColorNode, execute

STARTED = []


def _warm():
    STARTED.append(threading.current_thread().name)


def _broken():
    STARTED.append("broken")
    raise RuntimeError("no kernels here")


class WarmGain(ColorNode):
    """Gain, with a warm-up that records the thread it ran in."""

    op = "test_warm_gain"
    warm_up = staticmethod(_warm)

    def apply(self, rgb, p, inputs, ctx, state=None):
        return rgb * np.float32(2.0)


class BrokenWarmGain(WarmGain):
    """Gain, with a warm-up that fails."""

    op = "test_broken_warm_gain"
    warm_up = staticmethod(_broken)


def _threads_done():
    for thread in threading.enumerate():
        if thread.name == "trinodes-warm-up":
            thread.join()


def test_a_planned_node_is_warmed_up_once_in_a_background_thread(tmp_path):
    STARTED.clear()
    execute._WARM_UPS.discard(_warm)
    with registered(WarmGain):
        g = simple_graph(str(tmp_path / "o.exr"))
        g.add("warm", "test_warm_gain", inputs={"image": "gain"})
        g.add("out2", "write", inputs={"image": "warm"}, path=str(tmp_path / "o2.exr"))
        g.render()
        g.render()
        _threads_done()
    assert STARTED == ["trinodes-warm-up"]


def test_a_node_not_planned_is_not_warmed_up(tmp_path):
    STARTED.clear()
    execute._WARM_UPS.discard(_warm)
    with registered(WarmGain):
        g = simple_graph(str(tmp_path / "o.exr"))
        g.add("unused", "test_warm_gain", inputs={"image": "src"})
        g.render()
        _threads_done()
    assert STARTED == []


def test_a_failing_warm_up_does_not_fail_the_render(tmp_path):
    STARTED.clear()
    execute._WARM_UPS.discard(_broken)
    with registered(BrokenWarmGain):
        g = simple_graph(str(tmp_path / "o.exr"))
        g.add("warm", "test_broken_warm_gain", inputs={"image": "gain"})
        g.add("out2", "write", inputs={"image": "warm"}, path=str(tmp_path / "o2.exr"))
        result = g.render()
        _threads_done()
    assert STARTED == ["broken"]
    assert str(tmp_path / "o2.exr") in result.written


def test_an_up_to_date_render_warms_nothing_up(tmp_path):
    cache = str(tmp_path / "cache")
    with registered(WarmGain):
        g = simple_graph(str(tmp_path / "o.exr"))
        g.add("warm", "test_warm_gain", inputs={"image": "gain"})
        g.add("out2", "write", inputs={"image": "warm"}, path=str(tmp_path / "o2.exr"))
        g.render(disk_cache=cache)
        _threads_done()
        STARTED.clear()
        execute._WARM_UPS.discard(_warm)
        again = g.render(disk_cache=cache)
        _threads_done()
    assert sorted(again.up_to_date) == ["out", "out2"] and STARTED == []
