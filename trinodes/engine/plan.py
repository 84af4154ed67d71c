"""
Render plans
============

A :class:`Plan` is what one render knows before it computes: the graph's dependency DAG (built
once, shared with validation), the deterministic topological order of what the sinks or targets
need, and for every node one :class:`NodeRun` (its class, instance, resolved
:class:`~trinodes.engine.params.Params`, its :class:`~trinodes.engine.node.RenderContext`, the
references of its inputs), and the headers of the files its sources read (each opened once while
planning). Validation's file checks, the streaming and fusion decisions and the executor all read
the same plan: an input file is opened at most twice a render (its header here, its pixels when
the source computes).

Public API: :class:`Plan`, :class:`NodeRun`, :func:`input_value`.

Examples
--------
>>> from trinodes.engine.graph import Graph
>>> g = Graph()
>>> _ = g.add("src", "pattern", width=4, height=2)
>>> _ = g.add("ev", "exposure", inputs={"image": "src"}, stops=1.0)
>>> _ = g.add("out", "write", inputs={"image": "ev"}, path="out.exr")
>>> plan = Plan(g, g.check())
>>> plan.order()
['src', 'ev', 'out']
>>> plan.run("ev").params.stops, plan.run("ev").source()
(1.0, 'src')
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx

from ..errors import NodeError, TrinodesError
from .node import RenderContext
from .params import Params
from .refs import parse_ref
from .validate import build_dag, missing_file_issues, node_classes

__all__ = ["Plan", "NodeRun", "input_value"]


def input_value(values: dict, ref: str):
    """The value an input reference ``ref`` (``"node"`` or ``"node.port"``) names in
    ``values`` (``{node: {port: value}}``; a bare node name is its first output)."""
    src, port = parse_ref(ref)
    outs = values[src]
    return outs[port] if port else next(iter(outs.values()))


@dataclass
class NodeRun:
    """One node of a render: its class and instance, resolved parameters, context and inputs.

    ``refs`` maps the node's input ports to references; :meth:`inputs` gathers their values.
    Warnings the node gives go to ``ctx.warnings``; ``noted`` counts those already passed on to
    the render's result.
    """

    name: str
    cls: type
    node: object
    params: Params
    ctx: RenderContext
    refs: dict = field(default_factory=dict)
    noted: int = 0

    @property
    def warnings(self) -> list:
        return self.ctx.warnings

    def source(self, port: str = "image") -> str:
        """The node that feeds input ``port``."""
        return parse_ref(self.refs[port])[0]

    def inputs(self, values: dict, skip=()) -> dict:
        """``{port: value}`` of the inputs (but those in ``skip``) from the render's values."""
        return {port: input_value(values, ref) for port, ref in self.refs.items()
                if port not in skip}

    def new_warnings(self) -> list:
        """The warnings given since the last call (each is reported once)."""
        fresh = self.ctx.warnings[self.noted:]
        self.noted = len(self.ctx.warnings)
        return fresh


class Plan:
    """What one render of ``graph`` with colour context ``color`` (at ``frame``) computes.

    ``dag`` is the graph's :func:`~trinodes.engine.validate.build_dag` when the caller (the
    validation) built it already. ``written`` lists the files the render writes, in order (every
    node's context appends to it).
    """

    def __init__(self, graph, color, frame=None, dag=None):
        self.graph = graph
        self.color = color
        self.frame = frame
        self.dag = build_dag(graph) if dag is None else dag
        self.classes = node_classes(graph)
        self.written = []
        self._runs = {}
        self._headers = {}
        self._sizes = {}

    # -- nodes ---------------------------------------------------------------------------------
    def run(self, name) -> NodeRun:
        """The :class:`NodeRun` of node ``name`` (made once a plan)."""
        run = self._runs.get(name)
        if run is None:
            nd, cls = self.graph.nodes[name], self.classes[name]
            ctx = RenderContext(self.color, self.graph.base_dir, name, self.frame,
                                graph=self.graph, written=self.written)
            run = self._runs[name] = NodeRun(name, cls, cls(), cls.resolve(nd.params), ctx,
                                             dict(nd.inputs))
        return run

    def sinks(self) -> list:
        """The nodes that write something, in the graph's order."""
        return [n for n, cls in self.classes.items() if cls is not None and cls.sink]

    def needed(self, targets=None) -> set:
        """The targets (default: the sinks) and every node they depend on."""
        targets = self.sinks() if targets is None else targets
        return set(targets).union(*(nx.ancestors(self.dag, t) for t in targets))

    def order(self, targets=None) -> list:
        """What a render of ``targets`` (default: the sinks) computes, in a deterministic
        topological order."""
        return list(nx.lexicographical_topological_sort(self.dag.subgraph(self.needed(targets))))

    def users(self, order) -> dict:
        """``{node: [(user, port), ...]}``: who takes each planned node's outputs, in order."""
        out = {n: [] for n in order}
        for name in order:
            for port, ref in self.graph.nodes[name].inputs.items():
                src = parse_ref(ref)[0]
                if src in out:
                    out[src].append((name, port))
        return out

    # -- files ---------------------------------------------------------------------------------
    def header(self, name):
        """The header of the file source ``name`` reads (``(width, height, channels)``, see
        :meth:`~trinodes.engine.node.Node.probe`), opened once a plan; ``None`` when the node
        has no probe. An unreadable file raises :class:`~trinodes.errors.TrinodesError`."""
        if name not in self._headers:
            run = self.run(name)
            try:
                self._headers[name] = run.node.probe(run.params, run.ctx)
            except TrinodesError as exc:
                self._headers[name] = exc
        header = self._headers[name]
        if isinstance(header, TrinodesError):
            raise header
        return header

    def size(self, name) -> tuple | None:
        """``(width, height)`` of source ``name``'s image before any pixel is read: from its
        header, else from its strip reader; ``None`` when it has neither. Errors name the node."""
        if name in self._sizes:
            return self._sizes[name]
        try:
            header = self.header(name)
            if header is not None:
                size = header[0], header[1]
            else:                                   # a plugin source without a probe
                run = self.run(name)
                reader = run.node.stream_reader(run.params, run.ctx)
                size = None
                if reader is not None:
                    with reader:
                        size = reader.width, reader.height
        except NodeError:
            raise
        except TrinodesError as exc:
            raise NodeError(name, str(exc)) from exc
        self._sizes[name] = size
        return size

    def file_issues(self, targets=None) -> list:
        """:func:`~trinodes.engine.validate.missing_file_issues` of the nodes a render of
        ``targets`` computes, their headers kept for the render."""
        return missing_file_issues(self.graph, self.needed(targets), probe=self.header,
                                   frame=self.frame, classes=self.classes)
