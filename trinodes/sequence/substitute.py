"""
Per-frame graphs
================

A shot renders one graph once per frame. :func:`frame_graph` makes the graph of one frame as a
copy with rewritten parameters (the engine itself knows nothing of frames beyond ``ctx.frame``):

- ``${frame}`` in any string parameter (also inside lists and objects) becomes the frame number;
  ``${frame:04d}`` takes a format spec. A parameter that is exactly ``"${frame}"`` becomes the
  integer, so numeric parameters can take it.
- Frame patterns (``plate.####.exr``, :mod:`trinodes.frames`) in the file-path parameters of nodes
  that do not expand them themselves (``read_structure``, ``write_structure``, plugins) become the
  frame's file. The ops in :data:`SELF_EXPANDING` keep their patterns and expand them from
  ``ctx.frame`` at render time (``read``/``write`` also work with ``Graph.render(frame=N)``).

Every rewritten value's original is kept in the node's ``meta["frame_params"]``, so the graph of
another frame can be made from the graph of any frame (a ``fit_structure`` in ``frames`` mode
renders its upstream at its reference frames that way), and the graph recorded in an output's
metadata says where each value came from.

Public API: :func:`frame_graph`, :func:`template_graph`, :func:`frame_overrides`,
:func:`substitute_frame`, :func:`is_sequence_graph`, :data:`SELF_EXPANDING`, :data:`TEMPLATE_KEY`.
"""

from __future__ import annotations

import re

from ..engine import registry
from ..engine.params import FilePath
from ..frames import expand_frame, has_frame_pattern

__all__ = ["frame_graph", "template_graph", "frame_overrides", "substitute_frame",
           "is_sequence_graph", "SELF_EXPANDING", "TEMPLATE_KEY"]

#: op -> path parameters that the node expands from ``ctx.frame`` itself (left as patterns).
SELF_EXPANDING = {"read": ("path",), "write": ("path",), "fit_structure": ("structures",)}

#: Key of a node's ``meta`` that holds the original (per-shot) values of rewritten parameters.
TEMPLATE_KEY = "frame_params"

_VAR = re.compile(r"\$\{frame(?::([^}]*))?\}")


def substitute_frame(value, frame: int):
    """``value`` with ``${frame}`` replaced, recursively in lists and dicts.

    Examples
    --------
    >>> substitute_frame("grade.${frame}.cdl", 1001), substitute_frame("${frame}", 7)
    ('grade.1001.cdl', 7)
    >>> substitute_frame(["v${frame:04d}", 2], 12)
    ['v0012', 2]
    """
    if isinstance(value, str):
        if _VAR.fullmatch(value) and _VAR.fullmatch(value).group(1) is None:
            return int(frame)
        return _VAR.sub(lambda m: format(int(frame), m.group(1) or "d"), value)
    if isinstance(value, list):
        return [substitute_frame(v, frame) for v in value]
    if isinstance(value, dict):
        return {k: substitute_frame(v, frame) for k, v in value.items()}
    return value


def _has_var(value) -> bool:
    if isinstance(value, str):
        return _VAR.search(value) is not None
    if isinstance(value, list):
        return any(_has_var(v) for v in value)
    if isinstance(value, dict):
        return any(_has_var(v) for v in value.values())
    return False


def _path_params(op: str) -> set:
    """File-path parameters of ``op`` whose frame patterns :func:`frame_graph` expands."""
    cls = registry.get(op)
    if cls is None:
        return set()
    keep = set(SELF_EXPANDING.get(op, ()))
    return {p.name for p in cls.all_params() if isinstance(p, FilePath) and p.name not in keep}


def _frame_value(op, param, value, frame):
    value = substitute_frame(value, frame)
    if param in _path_params(op) and has_frame_pattern(value):
        value = expand_frame(value, frame)
    return value


def template_graph(graph):
    """The shot's graph behind a per-frame graph: rewritten parameters restored (a copy).

    A graph that was never made by :func:`frame_graph` comes back as an equal copy.
    """
    g = graph.copy()
    for node in g.nodes.values():
        meta = dict(node.meta or {})
        node.params.update(meta.pop(TEMPLATE_KEY, {}) or {})
        node.meta = meta or None
    return g


def frame_overrides(graph, frame: int) -> dict:
    """``{"node.param": value}`` for every parameter whose value changes at ``frame``.

    Examples
    --------
    >>> from trinodes.engine import Graph
    >>> g = Graph()
    >>> _ = g.add("st", "read_structure", path="shot/structure.####.json")
    >>> _ = g.add("note", "write_structure", inputs={"structure": "st"}, path="copy.${frame}.json")
    >>> frame_overrides(g, 1001)
    {'st.path': 'shot/structure.1001.json', 'note.path': 'copy.1001.json'}
    """
    out = {}
    for name, node in graph.nodes.items():
        for param, value in node.params.items():
            new = _frame_value(node.op, param, value, frame)
            if new != value or type(new) is not type(value):
                out[f"{name}.{param}"] = new
    return out


def frame_graph(graph, frame: int):
    """The graph of ``frame``: a copy of the shot's graph with its per-frame values filled in.

    Parameters
    ----------
    graph : Graph
        The shot's graph, or the graph of another frame (its templates are used).
    frame : int
        The frame number.

    Returns
    -------
    Graph
        A copy sharing ``graph``'s memory cache; originals in ``meta["frame_params"]``.

    Examples
    --------
    >>> from trinodes.engine import Graph
    >>> g = Graph()
    >>> _ = g.add("st", "read_structure", path="structure.####.json")
    >>> f2 = frame_graph(frame_graph(g, 1001), 1002)
    >>> f2.nodes["st"].params["path"], f2.nodes["st"].meta
    ('structure.1002.json', {'frame_params': {'path': 'structure.####.json'}})
    """
    template = template_graph(graph)
    overrides = frame_overrides(template, frame)
    g = template.with_overrides(overrides)
    for key in overrides:
        name, _, param = key.partition(".")
        node = g.nodes[name]
        meta = dict(node.meta or {})
        meta.setdefault(TEMPLATE_KEY, {})[param] = template.nodes[name].params[param]
        node.meta = meta
    return g


def is_sequence_graph(graph) -> bool:
    """Whether any parameter of ``graph`` uses ``${frame}`` or a frame pattern in a path.

    Examples
    --------
    >>> from trinodes.engine import Graph
    >>> g = Graph()
    >>> _ = g.add("src", "read", path="plate.####.exr")
    >>> is_sequence_graph(g)
    True
    """
    for node in template_graph(graph).nodes.values():
        cls = registry.get(node.op)
        paths = {p.name for p in cls.all_params() if isinstance(p, FilePath)} if cls else set()
        for param, value in node.params.items():
            if _has_var(value) or (param in paths and has_frame_pattern(value)):
                return True
    return False
