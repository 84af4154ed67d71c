"""Plugins through the ``trinodes.nodes`` entry-point group; a broken one only warns."""

import os
import subprocess
import sys
import textwrap

import pytest

from trinodes.engine import registry
from trinodes.errors import PluginWarning


def make_plugin_dist(root, module_source, entry_points):
    """A minimal installed distribution on ``root`` (a .dist-info folder + a module)."""
    (root / "tn_example_plugin.py").write_text(textwrap.dedent(module_source))
    info = root / "tn_example_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tn-example-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[trinodes.nodes]\n" + entry_points)
    return root


PLUGIN = """
    import numpy as np
    from trinodes.engine import ColorNode, Float

    class Invert(ColorNode):
        '''Invert colour (1 - c), from a plugin.'''
        op = "plugin_invert"
        params = (Float("amount", 1.0),)

        def apply(self, rgb, p, inputs, ctx, state=None):
            return rgb + (1 - 2 * rgb) * np.float32(p.amount)
"""


def test_plugin_shows_up_in_trinodes_nodes(tmp_path):
    root = make_plugin_dist(tmp_path, PLUGIN, "invert = tn_example_plugin:Invert\n"
                                              "broken = tn_no_such_module:Thing\n")
    env = dict(os.environ, PYTHONPATH=str(root))
    out = subprocess.run([sys.executable, "-m", "trinodes.cli", "nodes", "--json"], env=env,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert '"op": "plugin_invert"' in out.stdout
    assert "plugin 'broken'" in out.stderr and "skipped" in out.stderr


def test_broken_plugin_warns_and_loading_goes_on(tmp_path, monkeypatch):
    root = make_plugin_dist(tmp_path, PLUGIN, "broken = tn_no_such_module:Thing\n"
                                              "invert = tn_example_plugin:Invert\n")
    monkeypatch.syspath_prepend(str(root))
    import importlib

    importlib.invalidate_caches()
    with pytest.warns(PluginWarning, match="broken"):
        loaded = registry.load_plugins()
    assert loaded == ["invert"]
    assert registry.get("plugin_invert").op == "plugin_invert"
