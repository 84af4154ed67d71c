"""Graphs shared by the engine tests."""

from trinodes.engine.graph import Graph


def simple_graph(out="out.exr"):
    g = Graph()
    g.add("src", "pattern", kind="hue_sweep", width=16, height=8)
    g.add("gain", "test_gain", inputs={"image": "src"}, gain=2.0)
    g.add("out", "write", inputs={"image": "gain"}, path=out, bit_depth="float")
    return g
