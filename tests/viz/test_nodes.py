"""The plot_cloud node: a sink that writes a point-cloud PNG from inside a graph."""

import os
import sys

import numpy as np
import pytest
from viz_helpers import assert_picture, read_png

from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import write_image
from trinodes.engine import Graph, registry
from trinodes.errors import NodeError, TrinodesError
from trinodes.method.structure import Structure


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plot")
    source = Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.2, 0.1], [0.1, 0.7, 0.2], [0.1, 0.2, 0.8]],
                       working_space="ACEScg")
    target = source.with_angles(source.angles() + np.radians([-140.0, 0.0, 0.0]))
    source.save(str(folder / "s.json"))
    target.save(str(folder / "t.json"))
    return folder


def cloud_graph(folder, out="cloud.png", structure=True, target=False, **params):
    g = Graph()
    g.add("src", "pattern", kind="hue_sweep", width=96, height=48)
    inputs = {"image": "src"}
    if structure:
        g.add("s", "read_structure", path=str(folder / "s.json"))
        inputs["structure"] = "s"
    if target:
        g.add("t", "read_structure", path=str(folder / "t.json"))
        inputs["target"] = "t"
    g.add("plot", "plot_cloud", inputs=inputs, path=str(folder / out), **params)
    return g


def test_registered_as_a_sink():
    cls = registry.get("plot_cloud")
    assert cls.sink and cls.outputs == ()
    assert [p.name for p in cls.all_inputs()] == ["image", "structure", "target"]
    assert {"path", "width", "height", "max_points"} <= {p.name for p in cls.all_params()}


def test_writes_the_png_and_reports_it(files):
    result = cloud_graph(files, width=500, height=260).render()
    path = str(files / "cloud.png")
    assert result.written == [path]
    assert_picture(path, (500, 260))


def test_structure_and_target_change_the_picture(files):
    cloud_graph(files, out="bare.png", structure=False, width=400).render()
    cloud_graph(files, out="drawn.png", width=400).render()
    _, bare = read_png(files / "bare.png")
    _, drawn = read_png(files / "drawn.png")
    assert bare.shape == drawn.shape == (200, 400, 3)
    assert np.any(bare != drawn, axis=2).mean() > 0.01
    cloud_graph(files, out="moved.png", target=True, width=480, max_points=3000).render()
    assert_picture(files / "moved.png", (480, 450))  # default height with a target


def test_transparent_pixels_are_ignored_in_a_graph(tmp_path):
    ctx = ColorContext.from_sources(env={})
    px = np.zeros((32, 64, 4), np.float32)
    px[:, :32] = (1.0, 0.0, 0.0, 0.0)            # transparent red
    px[:, 32:, :3] = np.linspace(0.05, 0.9, 32)[None, :, None]
    px[:, 32:, 3] = 1.0
    with_alpha, opaque = str(tmp_path / "alpha.exr"), str(tmp_path / "opaque.exr")
    write_image(Image(px, "ACEScg"), with_alpha, ctx, bit_depth="float")
    write_image(Image(np.ascontiguousarray(px[:, 32:]), "ACEScg"), opaque, ctx,
                bit_depth="float")
    for src in (with_alpha, opaque):
        g = Graph()
        g.add("src", "read", path=src)
        g.add("plot", "plot_cloud", inputs={"image": "src"}, path=src + ".png", width=300)
        g.render()
    assert np.array_equal(read_png(with_alpha + ".png")[1], read_png(opaque + ".png")[1])


def test_bad_use_is_reported(files):
    g = cloud_graph(files, out="cloud.jpg")
    with pytest.raises(TrinodesError) as info:
        g.check()
    assert "/nodes/plot/params/path" in str(info.value)
    lonely = cloud_graph(files, out="lonely.png", structure=False, target=True)
    with pytest.raises(NodeError, match="structure"):
        lonely.render()
    assert not os.path.exists(files / "lonely.png")


def test_loading_the_nodes_does_not_import_matplotlib():
    import subprocess

    code = ("import sys, trinodes; trinodes.load_builtin_nodes(); "
            "sys.exit('matplotlib' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
