"""
Graph validation
================

Every problem of a graph is collected before any pixel is read, each with its location
(``/nodes/cc/params/to``): unknown ops (with close matches), unknown, missing or ill-typed
parameters, unknown colour spaces, missing inputs, dangling references, inputs of the wrong kind,
cycles, and two outputs (or an output and an input) naming the same file. Input files that do not
exist (and outputs that are existing folders) are reported by :func:`missing_file_issues` (the
command line checks them before a single render; a shot render leaves them to each frame, which
may be skipped).

Public API: :func:`validate_graph`, :func:`missing_file_issues`, :func:`render_nodes`,
:func:`color_context_for`, :func:`build_dag`, :func:`node_classes`.
"""

from __future__ import annotations

import os

import networkx as nx

from ..color.config import ColorContext, config_override_note, resolve_config
from ..errors import ColorError, Issue, TrinodesError
from ..frames import expand_frame, has_frame_pattern
from ..names import did_you_mean
from . import registry
from .kinds import accepts
from .node import Known, RenderContext
from .params import FilePath
from .refs import parse_ref

__all__ = ["validate_graph", "missing_file_issues", "render_nodes", "color_context_for",
           "build_dag", "node_classes"]


class _CheckContext:
    """What parameter checks may look at: the colour context and the graph folder."""

    def __init__(self, color, base_dir):
        self.color = color
        self.base_dir = base_dir


def color_context_for(graph, ocio=None, context_vars=None):
    """Resolve the graph's OCIO config and working space (``--ocio`` > ``$OCIO`` > graph > pinned)."""
    graph_cfg = graph.color.get("config")
    if graph_cfg and "://" not in graph_cfg and not os.path.isabs(graph_cfg):
        graph_cfg = os.path.join(graph.base_dir, graph_cfg)
    config, name = resolve_config(cli=ocio, graph=graph_cfg)
    note = config_override_note(cli=ocio, graph=graph_cfg)
    variables = dict(graph.color.get("context", {}))
    variables.update(context_vars or {})
    working = graph.color.get("working_space", "scene_linear")
    return ColorContext(config, name, working_space=working, context_vars=variables,
                        notes=[note] if note else [])


def validate_graph(graph, ocio=None, context_vars=None, dag=None):
    """Return ``(issues, color_context)``; the context is ``None`` when the config failed.
    ``dag``: the graph's :func:`build_dag`, when the caller has it (a render's plan)."""
    issues = []
    try:
        color = color_context_for(graph, ocio=ocio, context_vars=context_vars)
    except ColorError as exc:
        where = "--ocio" if ocio else ("/color/config" if graph.color.get("config") else "/color")
        message = str(exc)
        for prefix in ("--ocio:", "color.config:", "$OCIO:"):
            if message.startswith(prefix):
                message = message[len(prefix):].strip()
                where = "$OCIO" if prefix == "$OCIO:" else where
        issues.append(Issue(where, message))
        color = None
    if color is not None and not color.is_linear(color.working_space):
        issues.append(Issue("/color/working_space", f"{color.working_space!r} is not a "
                            "scene-linear colour space; the working space must be linear"))
    ctx = _CheckContext(color, graph.base_dir)
    classes = node_classes(graph)
    for name, nd in graph.nodes.items():
        issues += _node_issues(graph, name, nd, ctx, classes)
    issues += _cycle_issues(build_dag(graph) if dag is None else dag)
    issues += _file_clash_issues(graph, classes)
    return issues, color


# -- files -----------------------------------------------------------------------------------------

def node_classes(graph) -> dict:
    """``{node: class}`` of the graph's nodes (``None`` for an unknown op): one registry look-up
    a node."""
    return {name: registry.get(nd.op) for name, nd in graph.nodes.items()}


def _file_params(graph, classes, names=None):
    """``(node, where, param, value, path)`` of every file path set on a known node of the graph
    (or of the nodes ``names``)."""
    for name, nd in graph.nodes.items():
        cls = classes[name]
        if cls is None or (names is not None and name not in names):
            continue
        params = cls.resolve(nd.params)
        for param in cls.all_params():
            value = params[param.name]
            if isinstance(param, FilePath) and isinstance(value, str) and value:
                path = value if os.path.isabs(value) else os.path.join(graph.base_dir, value)
                yield name, f"/nodes/{name}/params/{param.name}", param, value, \
                    os.path.normcase(os.path.normpath(path))


def _same_file_key(path: str) -> str:
    """A path as compared for clashes: real path, frame patterns in one spelling (``####``,
    ``@@@@`` and ``%04d`` name the same files)."""
    if has_frame_pattern(path):
        path = expand_frame(path, 0)
    return os.path.realpath(path)


def _file_clash_issues(graph, classes) -> list:
    reads = {_same_file_key(path): name
             for name, _, p, _, path in _file_params(graph, classes) if p.must_exist}
    writes, issues = {}, []
    for name, where, param, value, path in _file_params(graph, classes):
        if not param.output:
            continue
        path = _same_file_key(path)
        if path in writes:
            issues.append(Issue(where, f"'{value}' is also written by node {writes[path]!r}: "
                                       "one output would overwrite the other"))
        elif path in reads:
            issues.append(Issue(where, f"'{value}' is the file node {reads[path]!r} reads: "
                                       "writing it would overwrite that input"))
        writes.setdefault(path, name)
    return issues


def render_nodes(graph, targets=None) -> set:
    """The nodes a render of ``targets`` (default: the graph's sinks) computes: the targets and
    all they depend on."""
    dag = build_dag(graph)
    if targets is None:
        targets = [n for n, nd in graph.nodes.items()
                   if registry.get(nd.op) is not None and registry.get(nd.op).sink]
    return set(targets).union(*(nx.ancestors(dag, t) for t in targets))


def _is_pattern(value: str) -> bool:
    return any(c in value for c in "#@%$")


def missing_file_issues(graph, names=None, probe=None, frame=None, classes=None) -> list:
    """Issues for the input files of the graph, or of its nodes ``names`` (``read`` paths,
    structure and CDL files), that do not exist, whose header does not read (the node's
    :meth:`~trinodes.engine.node.Node.probe`), or that its
    :meth:`~trinodes.engine.node.Node.check_files` finds unreadable; for outputs that are
    existing folders; and what the nodes' :meth:`~trinodes.engine.node.Node.check_known` find
    against what their inputs are known to be (a ``mask_channel`` the mask lacks, here). Paths holding a frame
    pattern or a variable (``#``, ``@``, ``%``, ``$``) are left to the render, which resolves
    them, except frame patterns when ``frame`` is given (a shot checks each frame's files).
    ``probe(name)``: the node's header (a render's :meth:`Plan.header
    <trinodes.engine.plan.Plan.header>`, which keeps it); by default the node's own probe.
    ``classes``: the graph's :func:`node_classes`, when the caller has them."""
    classes = node_classes(graph) if classes is None else classes
    probe = probe or _own_probe(graph, classes, frame)
    issues, missing, probed = [], set(), {}
    for name, where, param, value, path in _file_params(graph, classes, names):
        if param.output and os.path.isdir(path):
            issues.append(Issue(where, f"'{value}' is an existing folder, not a file name"
                                + ("" if os.path.isabs(value) else f" (in {graph.base_dir})")))
        if not param.must_exist:
            continue
        if frame is not None and has_frame_pattern(value) and "$" not in value:
            value, path = expand_frame(value, frame), expand_frame(path, frame)
        if _is_pattern(value):
            probed[name] = None                     # left to each frame's render
        elif not os.path.isfile(path):
            issues.append(Issue(where, f"file '{value}' not found"
                                + ("" if os.path.isabs(value) else f" (in {graph.base_dir})")))
            missing.add(name)
        else:
            probed.setdefault(name, where)
    for name, where in probed.items():
        if where is None or name in missing:
            continue
        try:
            probe(name)
        except TrinodesError as exc:
            issues.append(Issue(where, str(exc)))
    found = _Known(graph, classes, probe, frame)
    for name, nd in graph.nodes.items():
        cls = classes[name]
        if cls is not None and name not in missing and (names is None or name in names):
            params = cls.resolve(nd.params).values
            issues += cls().check_files(params, f"/nodes/{name}", graph.base_dir)
            known = {port: value for port, ref in nd.inputs.items()
                     if (value := found.of(ref)) is not None}
            if known:
                issues += _mask_channel_issues(cls, params, f"/nodes/{name}", known)
                issues += cls().check_known(params, f"/nodes/{name}", known)
    return issues


def _own_probe(graph, classes, frame):
    headers = {}

    def probe(name):
        if name not in headers:     # the file checks and the channel checks open it once
            nd, cls = graph.nodes[name], classes[name]
            ctx = RenderContext(None, graph.base_dir, name, frame, graph=graph)
            try:
                headers[name] = cls().probe(cls.resolve(nd.params), ctx)
            except TrinodesError as exc:
                headers[name] = exc
        if isinstance(headers[name], TrinodesError):
            raise headers[name]
        return headers[name]
    return probe


class _Known:
    """What the value at a reference is known to be before any pixel is read
    (:class:`~trinodes.engine.node.Known`, or ``None``): an image source's channels from its
    header (the node's probe), through the nodes that keep an input's channels
    (:attr:`~trinodes.engine.node.Node.channels_from`); else the node's
    :meth:`~trinodes.engine.node.Node.known_output` from its inputs' known values."""

    def __init__(self, graph, classes, probe, frame):
        self.graph, self.classes, self.probe, self.frame, self.known = graph, classes, probe, \
            frame, {}

    def of(self, ref):
        name, port = parse_ref(ref)
        cls = self.classes.get(name)
        if cls is None or not cls.outputs or port not in (None, cls.outputs[0].name):
            return None
        if name not in self.known:
            self.known[name] = None                 # a cycle finds nothing (reported elsewhere)
            self.known[name] = self._find(name, cls)
        return self.known[name]

    def _find(self, name, cls):
        nd = self.graph.nodes[name]
        if cls.channels_from is not None:
            ref = nd.inputs.get(cls.channels_from)
            return None if ref is None else self.of(ref)
        paths = [nd.params[p.name] for p in cls.all_params()
                 if isinstance(p, FilePath) and p.must_exist and nd.params.get(p.name)]
        source = paths[0] if paths else f"node {name!r}"
        try:
            header = self.probe(name)
        except TrinodesError:                       # reported by the file checks
            return None
        if header is not None:
            return Known(tuple(header[2]), source) if isinstance(header[2], tuple) else None
        inputs = {port: found for port, ref in nd.inputs.items()
                  if (found := self.of(ref)) is not None}
        ctx = RenderContext(None, self.graph.base_dir, name, self.frame, graph=self.graph)
        try:
            value = cls().known_output(cls.resolve(nd.params), ctx,
                                       {port: k.value for port, k in inputs.items()})
        except TrinodesError:                       # the render reports it, with its node
            return None
        if value is None:
            return None
        sources = {k.source for k in inputs.values()}
        return Known(value, sources.pop() if len(sources) == 1 and not paths else source)


def _mask_channel_issues(cls, params, where, known) -> list:
    """A ``mask_channel`` that the image on the ``mask`` input does not have."""
    channel = params.get("mask_channel") if cls.maskable else None
    if not channel or "mask" not in known:
        return []
    names = known["mask"].value
    if not isinstance(names, tuple) or channel in names:
        return []
    return [Issue(f"{where}/params/mask_channel", f"{channel!r} is not a channel of the mask "
                  f"image from '{known['mask'].source}' (channels {', '.join(names)})")]


def _node_issues(graph, name, nd, ctx, classes) -> list:
    where = f"/nodes/{name}"
    cls = classes[name]
    if cls is None:
        return [registry.lookup(nd.op, f"{where}/op")]       # the issue, with close matches
    issues = _param_issues(cls, nd, where, ctx)
    issues += _input_issues(graph, cls, nd, where, classes)
    if not issues:
        try:
            issues += cls().check(cls.resolve(nd.params).values, where, ctx)
        except TrinodesError as exc:  # anything else is a bug in the node: let it surface
            issues.append(Issue(where, str(exc)))
    return issues


def _param_issues(cls, nd, where, ctx) -> list:
    issues = []
    declared = {p.name: p for p in cls.all_params()}
    for key, value in nd.params.items():
        param = declared.get(key)
        if param is None:
            hint = did_you_mean(key, declared)
            issues.append(Issue(f"{where}/params/{key}", f"unknown parameter of {cls.op!r}{hint}"))
        else:
            issues += param.check(value, f"{where}/params/{key}", ctx)
    for param in declared.values():
        if param.required and param.name not in nd.params:
            issues.append(Issue(f"{where}/params/{param.name}", f"missing required parameter of {cls.op!r}"))
    return issues


def _input_issues(graph, cls, nd, where, classes) -> list:
    issues = []
    for port, ref in nd.inputs.items():
        spec = cls.input(port)
        loc = f"{where}/inputs/{port}"
        if spec is None:
            ports = ", ".join(p.name for p in cls.all_inputs()) or "none"
            issues.append(Issue(loc, f"{cls.op!r} has no input {port!r} (inputs: {ports})"))
            continue
        issues += _ref_issues(graph, ref, spec, loc, classes)
    for spec in cls.all_inputs():
        if not spec.optional and spec.name not in nd.inputs:
            issues.append(Issue(f"{where}/inputs/{spec.name}", f"missing required input ({spec.kind})"))
    return issues


def _ref_issues(graph, ref, spec, loc, classes) -> list:
    src, port = parse_ref(ref)
    if src not in graph.nodes:
        return [Issue(loc, f"no node named {src!r}{did_you_mean(src, graph.nodes)}")]
    src_cls = classes[src]
    if src_cls is None:
        return []  # reported at the source node
    out = src_cls.outputs[0] if port is None and src_cls.outputs else src_cls.output(port)
    if out is None:
        outs = ", ".join(o.name for o in src_cls.outputs) or "none"
        return [Issue(loc, f"node {src!r} ({src_cls.op}) has no output {port!r} (outputs: {outs})")]
    if not accepts(spec.kind, out.kind):
        return [Issue(loc, f"expects {_a(spec.kind)} but {ref!r} gives {_a(out.kind)}")]
    return []


def _a(word: str) -> str:
    return ("an " if word[0] in "aeiou" else "a ") + word


def build_dag(graph) -> nx.DiGraph:
    """The dependency graph: an edge ``src -> node`` for every input reference."""
    dag = nx.DiGraph()
    dag.add_nodes_from(graph.nodes)
    for name, nd in graph.nodes.items():
        for port, ref in nd.inputs.items():
            src, _ = parse_ref(ref)
            if src in graph.nodes:
                dag.add_edge(src, name, port=port)
    return dag


def _cycle_issues(dag) -> list:
    try:
        cycle = nx.find_cycle(dag)
    except nx.NetworkXNoCycle:
        return []
    names = [edge[0] for edge in cycle] + [cycle[0][0]]
    return [Issue("/nodes", f"cycle: {' -> '.join(names)}")]
