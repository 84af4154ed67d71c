"""
Graph model and graph files
===========================

A graph file is JSON (format version 1), never executable and never pickled::

    {"trinodes_graph": 1,
     "color": {"config": "ocio://...", "working_space": "scene_linear", "context": {"SHOT": "s1"}},
     "nodes": {"src": {"op": "read", "params": {"path": "in.png"}},
               "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": "out.exr"}}}}

An input names another node (its first output) or ``node.output``. Extra top-level keys (``meta``)
are kept.

Public API: :class:`Graph`, :class:`NodeDef`, :data:`FORMAT_VERSION`, :func:`parse_ref`,
:func:`parse_set`, :class:`SetText`.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field

from ..errors import Issue, ValidationError
from ..files import atomic_write_text
from ..names import did_you_mean
from . import registry
from .cache import MemoryCache
from .execute import Executor
from .plan import Plan
from .refs import parse_ref
from .validate import build_dag, validate_graph

__all__ = ["Graph", "NodeDef", "FORMAT_VERSION", "parse_ref", "parse_set", "SetText"]

FORMAT_VERSION = 1
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")
_NODE_KEYS = {"op", "inputs", "params", "meta"}
_COLOR_KEYS = {"config", "working_space", "context"}


@dataclass
class NodeDef:
    """One node of a graph as written in the file: op, input references, parameter values."""

    op: str
    inputs: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    meta: dict | None = None
    key_order: tuple = field(default=(), compare=False, repr=False)  # keys as loaded

    def to_dict(self) -> dict:
        d = {"op": self.op}
        if self.inputs:
            d["inputs"] = dict(self.inputs)
        if self.params:
            d["params"] = dict(self.params)
        if self.meta is not None:
            d["meta"] = self.meta
        return _in_order(d, self.key_order)


def _layout(value, indent: str) -> str:
    """JSON text of ``value``: objects one key a line, lists of plain values on one line."""
    inner = indent + "  "
    if isinstance(value, dict) and value:
        items = (f"{inner}{json.dumps(str(k), ensure_ascii=False)}: {_layout(v, inner)}"
                 for k, v in value.items())
        return "{\n" + ",\n".join(items) + f"\n{indent}}}"
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        return "[\n" + ",\n".join(inner + _layout(v, inner) for v in value) + f"\n{indent}]"
    return json.dumps(value, ensure_ascii=False, separators=(", ", ": "))


def _in_order(d: dict, order) -> dict:
    """``d`` with the keys of ``order`` first, in that order (a file saves as it was loaded)."""
    first = {k: d[k] for k in order if k in d}
    first.update((k, v) for k, v in d.items() if k not in first)
    return first


class SetText(str):
    """The text of a ``--set`` value, holding what it parses to as JSON (``.value``): a text
    parameter takes the text as typed (``part=1.50`` stays ``"1.50"``), any other the JSON value."""

    value = None


def parse_set(text: str) -> tuple:
    """Parse a ``--set NODE.PARAM=VALUE`` argument: JSON when it parses, else the string.

    The value is a :class:`SetText` (a ``str``) when it parsed to a number or ``true``/``false``:
    :meth:`Graph.with_overrides` gives a text parameter that text.

    Examples
    --------
    >>> parse_set("fit.k=4"), parse_set("src.path=plate.exr"), parse_set("cdl.slope=[1,1,1.1]")
    (('fit.k', '4'), ('src.path', 'plate.exr'), ('cdl.slope', [1, 1, 1.1]))
    >>> parse_set("fit.k=4")[1].value
    4
    """
    key, sep, raw = text.partition("=")
    if not sep or "." not in key:
        raise ValidationError([Issue("--set", f"{text!r} is not NODE.PARAM=VALUE")])
    try:
        value = json.loads(raw)
    except ValueError:
        value = raw
    if isinstance(value, (bool, int, float)):
        text_value = SetText(raw.strip())
        text_value.value = value
        return key.strip(), text_value
    return key.strip(), value


class Graph:
    """A node graph: load, build, validate, save and render.

    Examples
    --------
    >>> g = Graph()
    >>> g.add("src", "read", path="in.png")
    'src'
    >>> g.add("out", "write", inputs={"image": "src"}, path="out.exr")
    'out'
    >>> Graph.from_dict(g.to_dict()) == g
    True
    """

    def __init__(self, nodes=None, color=None, extra=None, path=None):
        self.nodes: dict = dict(nodes or {})
        self.color: dict = dict(color or {})
        self.extra: dict = dict(extra or {})
        self.path: str | None = path
        self.key_order: tuple = ()  # top-level keys as loaded, kept when saving
        self._cache = MemoryCache()  # content key -> outputs, reused across renders

    # -- construction --------------------------------------------------------------------------
    def add(self, name: str, op: str, /, inputs: dict | None = None, **params) -> str:
        """Add (or replace) node ``name``; returns the name."""
        self.nodes[name] = NodeDef(op, dict(inputs or {}), params)
        return name

    @property
    def base_dir(self) -> str:
        return os.path.dirname(os.path.abspath(self.path)) if self.path else os.getcwd()

    @classmethod
    def from_dict(cls, data, source: str | None = None) -> "Graph":
        """Build a graph from its JSON form; structural problems raise :class:`ValidationError`."""
        issues = []
        if not isinstance(data, dict):
            raise ValidationError([Issue("/", "a graph file must be a JSON object")], source)
        version = data.get("trinodes_graph")
        if version is None:
            issues.append(Issue("/trinodes_graph", "missing: this is not a trinodes graph file"))
        elif isinstance(version, bool) or not isinstance(version, int):
            issues.append(Issue("/trinodes_graph", f"expected a format version number, got {version!r}"))
        elif version > FORMAT_VERSION:
            issues.append(Issue("/trinodes_graph", f"format version {version} is newer than the "
                                f"supported version {FORMAT_VERSION}; upgrade trinodes"))
        elif version < 1:
            issues.append(Issue("/trinodes_graph", f"unknown format version {version}"))
        color = data.get("color", {})
        issues += _color_issues(color)
        nodes = {}
        raw_nodes = data.get("nodes")
        if not isinstance(raw_nodes, dict):
            issues.append(Issue("/nodes", "expected an object mapping node names to nodes"))
            raw_nodes = {}
        for name, nd in raw_nodes.items():
            node, node_issues = _node_from_dict(name, nd)
            issues += node_issues
            if node is not None:
                nodes[name] = node
        if issues:
            raise ValidationError(issues, source)
        extra = {k: v for k, v in data.items() if k not in ("trinodes_graph", "color", "nodes")}
        graph = cls(nodes, color if isinstance(color, dict) else {}, extra, source)
        graph.key_order = tuple(data)
        return graph

    @classmethod
    def loads(cls, text: str, source: str | None = None) -> "Graph":
        """Parse graph JSON text."""
        try:
            data = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_Object)
        except (ValueError, RecursionError) as exc:
            raise ValidationError([Issue("/", f"not valid JSON: {exc}")], source) from None
        duplicates = [Issue(where, "key given twice (JSON would keep only the last value)")
                      for where in _duplicate_keys(data, "")]
        if duplicates:
            raise ValidationError(duplicates, source)
        return cls.from_dict(data, source)

    @classmethod
    def load(cls, path) -> "Graph":
        """Read a graph file; relative paths in it resolve against its folder."""
        path = os.fspath(path)
        try:
            with open(path, encoding="utf-8") as fh:
                text = fh.read()
        except (OSError, UnicodeDecodeError) as exc:
            raise ValidationError([Issue("", f"cannot read graph file: {exc}")], path) from None
        return cls.loads(text, path)

    # -- serialisation -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = {"trinodes_graph": FORMAT_VERSION}
        if self.color:
            d["color"] = dict(self.color)
        d["nodes"] = {name: node.to_dict() for name, node in self.nodes.items()}
        d.update(self.extra)
        return _in_order(d, self.key_order)

    def to_json(self) -> str:
        """The graph file's text in its one canonical layout: keys in the order they were loaded
        (at every level), 2-space indent, a list of plain values on one line, UTF-8 text
        (``save`` adds the final newline); a file in that layout loads and saves byte for byte.

        Examples
        --------
        >>> g = Graph()
        >>> _ = g.add("ev", "exposure", stops=1.0)
        >>> print(Graph.loads('{"meta": {"by": "me"}, "trinodes_graph": 1, "nodes": '
        ...                   '{"g": {"op": "cdl", "params": {"slope": [1, 1.1, 1]}}}}').to_json())
        {
          "meta": {
            "by": "me"
          },
          "trinodes_graph": 1,
          "nodes": {
            "g": {
              "op": "cdl",
              "params": {
                "slope": [1, 1.1, 1]
              }
            }
          }
        }
        """
        return _layout(self.to_dict(), "")

    def save(self, path) -> None:
        """Write the graph file atomically (temporary file beside it, then rename), in the
        canonical layout of :meth:`to_json` with a final newline."""
        atomic_write_text(os.fspath(path), self.to_json() + "\n")
        self.path = os.fspath(path)

    def __eq__(self, other) -> bool:
        return isinstance(other, Graph) and self.to_dict() == other.to_dict()

    def copy(self) -> "Graph":
        g = Graph.from_dict(json.loads(json.dumps(self.to_dict())), self.path)
        g._cache = self._cache
        return g

    # -- overrides -----------------------------------------------------------------------------
    def with_overrides(self, overrides: dict | None) -> "Graph":
        """A copy with ``{"node.param": value}`` applied; unknown nodes raise ValidationError."""
        g = self.copy()
        issues = []
        for key, value in (overrides or {}).items():
            name, _, param = key.partition(".")
            if name not in g.nodes or not param:
                close = did_you_mean(name, g.nodes)
                issues.append(Issue(f"--set {key}", f"no node named {name!r}{close}"))
                continue
            g.nodes[name].params[param] = _as_declared(g.nodes[name].op, param, value)
        if issues:
            raise ValidationError(issues, self.path)
        return g

    # -- validation and rendering --------------------------------------------------------------
    def validate(self, ocio: str | None = None, context_vars: dict | None = None) -> list:
        """All problems of this graph as :class:`~trinodes.errors.Issue` objects (empty: valid)."""
        return validate_graph(self, ocio=ocio, context_vars=context_vars)[0]

    def check(self, ocio: str | None = None, context_vars: dict | None = None):
        """Raise :class:`ValidationError` with every problem, else return the colour context."""
        issues, color = validate_graph(self, ocio=ocio, context_vars=context_vars)
        if issues:
            raise ValidationError(issues, self.path)
        return color

    def render(self, overrides: dict | None = None, ocio: str | None = None,
               context_vars: dict | None = None, targets=None, check_files: bool = False,
               **options):
        """Validate, then compute what the sink nodes (or ``targets``) need.

        ``check_files``: also refuse, before any work, input files of the nodes to compute that
        are missing or unreadable (:func:`~trinodes.engine.validate.missing_file_issues`). One
        :class:`~trinodes.engine.plan.Plan` serves the validation, the file checks and the run.
        Returns a :class:`~trinodes.engine.execute.RenderResult`.
        """
        graph = self.with_overrides(overrides) if overrides else self
        dag = build_dag(graph)                  # once a render: validation and the plan share it
        issues, color = validate_graph(graph, ocio=ocio, context_vars=context_vars, dag=dag)
        if issues:
            raise ValidationError(issues, graph.path)
        plan = Plan(graph, color, frame=options.get("frame"), dag=dag)
        if check_files:
            issues = plan.file_issues(targets)
            if issues:
                raise ValidationError(issues, graph.path)
        return Executor(graph, color, cache=self._cache, plan=plan, **options).run(targets)

    def evaluate(self, node: str, port: str | None = None, **kwargs):
        """Compute one node's output value (its first output unless ``port`` is given)."""
        result = self.render(targets=[node], **kwargs)
        outputs = result.outputs[node]
        return outputs[port] if port else next(iter(outputs.values()))


#: Parameter types whose values are text: ``--set plate.part=1`` gives them the text ``"1"``.
_TEXT_TYPES = ("string", "choice", "colorspace", "path")


def _as_declared(op, param, value):
    """A :class:`SetText` override as its text for a text parameter, else its JSON value."""
    if not isinstance(value, SetText):
        return value
    cls = registry.get(op)
    declared = {p.name: p for p in cls.all_params()} if cls is not None else {}
    if param in declared and declared[param].type_name in _TEXT_TYPES:
        return str(value)
    return value.value


class _Object(dict):
    """A parsed JSON object that remembers the keys it held twice (``json`` keeps the last)."""

    def __init__(self, pairs):
        super().__init__()
        self.duplicates = []
        for key, value in pairs:
            if key in self:
                self.duplicates.append(key)
            self[key] = value


def _duplicate_keys(value, where):
    """JSON pointers of every key an object of ``value`` held twice, in document order."""
    if isinstance(value, _Object):
        yield from (f"{where}/{key}" for key in value.duplicates)
        for key, item in value.items():
            yield from _duplicate_keys(item, f"{where}/{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _duplicate_keys(item, f"{where}/{i}")


def _reject_constant(name):
    raise ValueError(f"{name} is not valid JSON")


def _color_issues(color) -> list:
    if not isinstance(color, dict):
        return [Issue("/color", "expected an object with config, working_space, context")]
    issues = []
    for key, value in color.items():
        where = f"/color/{key}"
        if key not in _COLOR_KEYS:
            issues.append(Issue(where, f"unknown key (expected one of {', '.join(sorted(_COLOR_KEYS))})"))
        elif key == "context":
            if not isinstance(value, dict) or not all(
                    isinstance(k, str) and isinstance(v, str) for k, v in value.items()):
                issues.append(Issue(where, "expected an object of string variables"))
        elif not isinstance(value, str) or not value:
            issues.append(Issue(where, f"expected a string, got {value!r}"))
    return issues


def _node_from_dict(name, nd):
    where = f"/nodes/{name}"
    if not NAME_RE.match(str(name)):
        return None, [Issue(where, "a node name must start with a letter or _ and hold only "
                                   "letters, digits, _ and -")]
    if not isinstance(nd, dict):
        return None, [Issue(where, "expected an object with op, inputs, params")]
    issues = [Issue(f"{where}/{k}", "unknown key (expected op, inputs, params, meta)")
              for k in nd if k not in _NODE_KEYS]
    op = nd.get("op")
    if not isinstance(op, str) or not op:
        issues.append(Issue(f"{where}/op", "missing or not a string"))
    inputs = nd.get("inputs", {})
    if not isinstance(inputs, dict):
        issues.append(Issue(f"{where}/inputs", "expected an object mapping ports to node names"))
        inputs = {}
    for port, ref in inputs.items():
        if not isinstance(ref, str) or not ref:
            issues.append(Issue(f"{where}/inputs/{port}", f"expected a node name, got {ref!r}"))
    params = nd.get("params", {})
    if not isinstance(params, dict):
        issues.append(Issue(f"{where}/params", "expected an object of parameter values"))
        params = {}
    meta = nd.get("meta")
    if issues:
        return None, issues
    return NodeDef(op, dict(inputs), dict(params), meta, tuple(nd)), []
