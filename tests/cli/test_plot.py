"""``trinodes plot``: the picture written with a structure, with a target, and bad input as
one-line errors with no file written."""

import os

import numpy as np
import pytest
from viz_helpers import DATA, assert_picture, command_args

from trinodes.cli.plot import add_plot_args, cmd_plot
from trinodes.errors import ImageIOError, StructureError, TrinodesError
from trinodes.method.structure import Structure


def plot_args(*argv):
    return command_args(add_plot_args, *argv)


@pytest.fixture(scope="module")
def structure_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("structures")
    source = Structure((0, 0, 0), (1, 1, 1), [[0.55, 0.05, 0.04], [0.25, 0.12, 0.05],
                                              [0.30, 0.36, 0.45]], working_space="ACEScg")
    target = source.with_angles(source.angles() + np.radians([-140.0, 0.0, 0.0]))
    paths = str(folder / "s.json"), str(folder / "t.json")
    source.save(paths[0])
    target.save(paths[1])
    return paths


def test_cmd_plot_writes_the_picture(tmp_path, structure_files, capsys):
    out = str(tmp_path / "cloud.png")
    args = plot_args(os.path.join(DATA, "coffee.png"), "--structure", structure_files[0],
                     "-o", out, "--width", "640", "--max-points", "20000")
    assert cmd_plot(args) == 0
    assert_picture(out, (640, 320))
    assert out in capsys.readouterr().out


def test_cmd_plot_with_target(tmp_path, structure_files):
    pictures = {}
    for name, extra in (("moved", ["--target", structure_files[1]]), ("alone", [])):
        out = str(tmp_path / f"{name}.png")
        args = plot_args(os.path.join(DATA, "chelsea.png"), "--structure", structure_files[0],
                         *extra, "-o", out, "--width", "600", "--height", "500",
                         "--max-points", "5000")
        assert cmd_plot(args) == 0
        pictures[name] = assert_picture(out, (600, 500)).astype(np.int16)
    # the target is drawn: the picture differs from the plot of the source alone, in many pixels
    assert (np.abs(pictures["moved"] - pictures["alone"]).max(axis=-1) > 40).mean() > 0.01


@pytest.mark.parametrize("argv, error", [
    (["missing.png"], ImageIOError),
    (["{photo}", "--structure", "missing.json"], StructureError),
    (["{photo}", "--target", "{target}"], StructureError),
    (["{photo}", "-o", "{tmp}/cloud.tif"], ImageIOError),
    (["{photo}", "--working-space", "lin_rec709_scene", "--structure", "{source}"],
     StructureError),
])
def test_cmd_plot_bad_input(tmp_path, structure_files, argv, error):
    fill = {"photo": os.path.join(DATA, "coffee.png"), "source": structure_files[0],
            "target": structure_files[1], "tmp": str(tmp_path)}
    argv = [a.format(**fill) for a in argv]
    if "-o" not in argv:
        argv += ["-o", str(tmp_path / "cloud.png")]
    with pytest.raises(error) as info:
        cmd_plot(plot_args(*argv))
    assert isinstance(info.value, TrinodesError)
    assert "\n" not in str(info.value)
    assert not os.path.exists(tmp_path / "cloud.png")
