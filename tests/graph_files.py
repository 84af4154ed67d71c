"""Graph files the command-line tests hand to ``trinodes``.

Public API: :func:`write_graph`, :func:`pattern_chain`.
"""

import json

__all__ = ["write_graph", "pattern_chain"]


def write_graph(path, nodes, **top):
    """Write a version-1 graph of ``nodes`` (and top-level fields ``top``, e.g. ``color``) to
    ``path``; returns the path."""
    path.write_text(json.dumps({"trinodes_graph": 1, **top, "nodes": nodes}))
    return path


def pattern_chain(name, op, params, size=(8, 4)):
    """Nodes: a ``pattern`` of ``size = (width, height)``, node ``name`` (``op`` with ``params``)
    on it, and a write of ``out.exr``."""
    width, height = size
    return {"src": {"op": "pattern", "params": {"width": width, "height": height}},
            name: {"op": op, "inputs": {"image": "src"}, "params": params},
            "out": {"op": "write", "inputs": {"image": name}, "params": {"path": "out.exr"}}}
