"""What a fresh ``trinodes`` process imports: a command loads its own module only, a render
without structure nodes loads no numba, and no render loads the drawing, Dask or the editor."""

import json
import os
import subprocess
import sys

import numpy as np

from trinodes.color.config import ColorContext
from trinodes.color.image import Image
from trinodes.color.io import write_image
from trinodes.engine.graph import Graph

_PROBE = """
import json, sys
from trinodes.cli import main
status = main(sys.argv[1:])
print(json.dumps(sorted(m for m in sys.modules)))
sys.exit(status)
"""

#: heavy, optional or other commands' modules that a render never needs
NEVER = ("matplotlib", "dask", "distributed", "trinodes.editor", "trinodes.cli.plot",
         "trinodes.cli.edit", "trinodes.cli.compare", "trinodes.cli.bake")


def _imported(*argv) -> set:
    out = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True,
                         timeout=120, env=dict(os.environ, TRINODES_THREADS="1"))
    assert out.returncode == 0, out.stderr
    return set(json.loads(out.stdout.splitlines()[-1]))


def _loaded(modules, name) -> bool:
    return any(m == name or m.startswith(name + ".") for m in modules)


def test_a_point_operator_render_imports_neither_numba_nor_scipy(tmp_path):
    src = tmp_path / "in.exr"
    write_image(Image(np.full((4, 6, 3), 0.25, np.float32), "ACEScg"), str(src),
                ColorContext.from_sources(env={}))
    g = Graph(color={"working_space": "ACEScg"})
    g.add("src", "read", path=str(src))
    g.add("exp", "exposure", inputs={"image": "src"}, stops=1.0)
    g.add("out", "write", inputs={"image": "exp"}, path=str(tmp_path / "out.exr"))
    path = tmp_path / "g.json"
    g.save(str(path))
    modules = _imported("render", str(path), "--quiet")
    assert (tmp_path / "out.exr").exists()
    for name in NEVER + ("numba", "scipy", "fileseq"):
        assert not _loaded(modules, name), name


def test_a_command_imports_its_own_module_only():
    modules = _imported("nodes")
    assert "trinodes.cli.nodes" in modules
    others = [m for m in modules if m.startswith("trinodes.cli.")
              and m not in ("trinodes.cli.nodes", "trinodes.cli.options")]
    assert others == []
