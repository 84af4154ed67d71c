"""
Graph execution
===============

A render computes, in topological order, only the nodes that the sinks (``write`` and other output
nodes) or the requested targets need; each node once per render however many nodes consume it, and
not at all when a node with the same content key was computed before (see :mod:`.cache`).

Public API: :class:`Executor`, :class:`RenderResult`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import networkx as nx

from ..errors import NodeError, TrinodesError
from . import registry
from .cache import DiskCache, MemoryCache, content_key
from .graph import parse_ref
from .kinds import accepts, kind_of
from .node import RenderContext
from .params import Params
from .pixels import blend, converted_image, mask_weight
from .fuse import QUALITIES, bakes_node, fused_apply, is_baked, plan_fusion, preview_fuses
from .stream import DEFAULT_STRIP_ROWS, plan_streams, run_stream_pass
from .validate import build_dag

#: Images from a streamable source with at least this many pixels are processed in strips.
DEFAULT_STREAM_PIXELS = 16 * 1024 * 1024

#: Pixels per strip when ``strip_rows`` is not given: the rows are this over the image width,
#: within 16 .. DEFAULT_STRIP_ROWS (256 rows of a 2K frame, 64 of an 8K one), so that the arrays a
#: strip passes through stay a few MiB whatever the width.
DEFAULT_STRIP_PIXELS = 512 * 1024

__all__ = ["Executor", "RenderResult"]


@dataclass
class RenderResult:
    """What a render did: the outputs of the computed targets, which nodes ran, files written."""

    outputs: dict = field(default_factory=dict)
    evaluated: list = field(default_factory=list)
    written: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    keys: dict = field(default_factory=dict)
    streamed: list = field(default_factory=list)
    up_to_date: list = field(default_factory=list)
    fused: list = field(default_factory=list)
    baked: list = field(default_factory=list)

    @property
    def from_cache(self) -> list:
        """Planned nodes neither computed, fused into another nor streamed: served from a cache."""
        done = set(self.evaluated) | set(self.fused) | set(self.streamed)
        return [n for n in self.keys if n not in done]


class Executor:
    """Run a validated graph with a resolved colour context.

    Options (``Graph.render(**options)`` passes them on): ``fuse`` (fuse chains of colour nodes,
    default True), ``quality`` (a key of :data:`~trinodes.engine.fuse.QUALITIES`: ``"exact"``, the
    default, or ``"preview"``, which bakes every maximal chain of unmasked colour nodes holding a
    node that is not an OCIO transform into a shaper + 3-D LUT, see :mod:`.preview`, and fuses
    chains of OCIO transforms at OCIO's default optimisation, fast log/exp/pow; needs ``fuse``),
    ``preview_size`` (lattice points per axis, 33) and ``preview_shaper`` (``"auto"`` or a
    :data:`~trinodes.engine.preview.SHAPERS` name), ``stream_pixels`` and ``strip_rows``
    (default: about :data:`DEFAULT_STRIP_PIXELS` pixels a strip), ``disk_cache``.
    """

    def __init__(self, graph, color, cache: MemoryCache | None = None, frame=None, progress=None,
                 stream_pixels: int | None = DEFAULT_STREAM_PIXELS, strip_rows: int | None = None,
                 fuse: bool = True, disk_cache=None, quality: str = "exact",
                 preview_size: int = 33, preview_shaper: str = "auto"):
        if quality not in QUALITIES:
            raise ValueError(f"quality: expected one of {', '.join(QUALITIES)}, got {quality!r}")
        self.graph = graph
        self.color = color
        self.cache = cache if cache is not None else MemoryCache()
        self.frame = frame
        self.progress = progress
        self.stream_pixels = stream_pixels
        self.strip_rows = strip_rows
        self.fuse = fuse
        self.quality = quality
        self.preview_size = int(preview_size)
        self.preview_shaper = preview_shaper
        self.fused = {}
        self.values = {}
        self.fused_processors = {}
        self.disk = DiskCache(disk_cache) if isinstance(disk_cache, str) else disk_cache
        self._instances = {}
        self._result = None
        self._reader_contexts = []

    # -- planning ------------------------------------------------------------------------------
    def plan(self, targets=None) -> list:
        """The node names to compute, in a deterministic topological order."""
        dag = build_dag(self.graph)
        if targets is None:
            targets = [n for n, nd in self.graph.nodes.items() if registry.get(nd.op).sink]
        needed = set(targets)
        for t in targets:
            needed |= nx.ancestors(dag, t)
        return list(nx.lexicographical_topological_sort(dag.subgraph(needed)))

    def keys(self, order) -> dict:
        """Content key of every planned node."""
        keys = {}
        for name in order:
            keys[name] = self.node_key(name, keys)
        return keys

    def node_key(self, name, keys, ports=None) -> str:
        """Content key of node ``name`` given the keys of the nodes it takes (``keys``); only of
        its inputs ``ports`` when given (a baked LUT's key leaves out the image)."""
        nd = self.graph.nodes[name]
        cls = registry.get(nd.op)
        params = self._params(cls, nd)
        up = {port: f"{keys[parse_ref(ref)[0]]}:{parse_ref(ref)[1] or ''}"
              for port, ref in sorted(nd.inputs.items()) if ports is None or port in ports}
        extra = cls().key_extra(Params(params), self._ctx(name)) + self._quality_key(name)
        return content_key(nd.op, params, up, self._color_id(), extra)

    def _quality_key(self, name) -> str:
        """Key material of a node whose output a ``preview`` render bakes (changes downstream keys)."""
        if self.quality == "exact" or not self.fuse:
            return ""
        if bakes_node(self, name):
            return f"|{self.quality}:{self.preview_size}:{self.preview_shaper}"
        return f"|{self.quality}:fast" if preview_fuses(self, name) else ""

    def _color_id(self) -> str:
        return f"{self.color.cache_id}|{self.color.working_space}"

    @staticmethod
    def _params(cls, nd) -> dict:
        values = {p.name: p.default for p in cls.all_params()}
        values.update(nd.params)
        return values

    def _ctx(self, name) -> RenderContext:
        ctx = RenderContext(self.color, self.graph.base_dir, name, self.frame, graph=self.graph)
        ctx.written = self._result.written if self._result is not None else []
        return ctx

    # helpers shared with the strip streamer
    def instance(self, name):
        if name not in self._instances:
            self._instances[name] = registry.get(self.graph.nodes[name].op)()
        return self._instances[name]

    def params_of(self, name) -> Params:
        nd = self.graph.nodes[name]
        return Params(self._params(registry.get(nd.op), nd))

    def context(self, name) -> RenderContext:
        return self._ctx(name)

    def stream_reader(self, name):
        """Node ``name``'s strip reader, open (``None`` if it has none); an error opening its
        file names the node."""
        ctx = self._ctx(name)
        self._reader_contexts.append(ctx)  # its warnings come when the strips have been read
        try:
            return self.instance(name).stream_reader(self.params_of(name), ctx)
        except NodeError:
            raise
        except TrinodesError as exc:
            raise NodeError(name, str(exc)) from exc

    def note_warnings(self, ctx) -> None:
        for w in ctx.warnings:
            if w not in self._result.warnings:
                self._result.warnings.append(w)

    def converted(self, image, space):
        return converted_image(image, space, self.color)

    def input_value(self, values, ref):
        return self._input_value(values, ref)

    def _can_stream(self, name) -> bool:
        if self.stream_pixels is None:
            return False
        reader = self.stream_reader(name)
        if reader is None:
            return False
        with reader:
            return reader.width * reader.height >= self.stream_pixels

    def _strip_rows(self, region) -> int:
        """``strip_rows``, or rows of about DEFAULT_STRIP_PIXELS of the region's source."""
        if self.strip_rows:
            return self.strip_rows
        source = region.source
        with self.stream_reader(source) as r:
            width = max(1, r.width)
        return max(16, min(DEFAULT_STRIP_ROWS, DEFAULT_STRIP_PIXELS // width))

    # -- running -------------------------------------------------------------------------------
    def run(self, targets=None) -> RenderResult:
        order = self.plan(targets)
        keys = self.keys(order)
        skipped = []
        if self.disk is not None and targets is None:
            sinks = [n for n in order if registry.get(self.graph.nodes[n].op).sink]
            skipped = [n for n in sinks if self.disk.sink_is_current(keys[n])]
            if skipped:
                order = self.plan([n for n in sinks if n not in skipped]) if len(skipped) < len(sinks) else []
                keys = {n: keys[n] for n in order}
        result = self._result = RenderResult(keys=keys)
        result.up_to_date = skipped
        wanted = set(targets or [])
        regions = plan_streams(self.graph, order, {n: self.instance(n) for n in order}, wanted,
                               self._can_stream)
        self.fused = plan_fusion(self, order, wanted, self.quality) if self.fuse else {}
        virtual = set().union(*[r.chain | {r.source} for r in regions]) if regions else set()
        fused_inner = {n for group in self.fused.values() for n in group[:-1]}
        streamed = {c: r for r in regions for c in r.consumers}
        pinned = {parse_ref(ref)[0] for n in virtual for port, ref in self.graph.nodes[n].inputs.items()
                  if port != "image"}
        pinned |= {parse_ref(self.graph.nodes[g[0]].inputs["image"])[0] for g in self.fused.values()}
        pinned |= {parse_ref(ref)[0] for g in self.fused.values() for n in g  # a bake's structures
                   for port, ref in self.graph.nodes[n].inputs.items() if port != "image"}
        consumers = {n: 0 for n in order}
        for name in order:
            for ref in self.graph.nodes[name].inputs.values():
                consumers[parse_ref(ref)[0]] += 1
        values = self.values = {}
        for i, name in enumerate(order):
            if self.progress:
                self.progress(i, len(order), name)
            if name not in virtual and name not in fused_inner:
                values[name] = self._run_node(name, keys[name], values, result, streamed.get(name))
            if self.progress:
                self.progress(i + 1, len(order), name)
            for ref in self.graph.nodes[name].inputs.values():
                src = parse_ref(ref)[0]
                consumers[src] -= 1
                if consumers[src] == 0 and src not in wanted and src not in pinned:
                    values.pop(src, None)  # free what no later node needs
        for ctx in self._reader_contexts:
            self.note_warnings(ctx)
        result.streamed = sorted(virtual)
        result.fused = sorted(fused_inner)
        result.baked = sorted(n for g in self.fused.values() if is_baked(self, g) for n in g)
        result.outputs = {n: values[n] for n in order if n in values and (not wanted or n in wanted)}
        return result

    def _run_node(self, name, key, values, result, region=None) -> dict:
        nd = self.graph.nodes[name]
        cls = registry.get(nd.op)
        cached = None if cls.sink else self.cache.get(key)
        if cached is None and self.disk is not None and cls.disk_cache:
            cached = self.disk.get(key)
        if cached is not None:
            return cached
        node = self.instance(name)
        p = self.params_of(name)
        ctx = self._ctx(name)
        written_before = len(result.written)
        start = time.perf_counter()
        try:
            if region is not None:
                outputs = run_stream_pass(self, region, name, values, self._strip_rows(region))
            elif name in self.fused:
                first = self.graph.nodes[self.fused[name][0]]
                image = self._input_value(values, first.inputs["image"])
                outputs = {"image": fused_apply(self, self.fused[name], image)}
            else:
                inputs = {port: self._input_value(values, ref) for port, ref in nd.inputs.items()}
                outputs = node.compute(inputs, p, ctx)
                if cls.maskable:
                    outputs = self._apply_mask(name, inputs, outputs, p)
        except NodeError:
            raise
        except TrinodesError as exc:
            raise NodeError(name, str(exc)) from exc
        result.timings[name] = time.perf_counter() - start
        result.evaluated.append(name)
        result.warnings += ctx.warnings
        self._check_outputs(name, cls, outputs)
        if not cls.sink:
            self.cache.put(key, outputs)
        if self.disk is not None:
            if cls.sink:
                self.disk.record_sink(key, result.written[written_before:])
            elif cls.disk_cache:
                self.disk.put(key, outputs)
        return outputs

    @staticmethod
    def _input_value(values, ref):
        src, port = parse_ref(ref)
        outs = values[src]
        return outs[port] if port else next(iter(outs.values()))

    def _apply_mask(self, name, inputs, outputs, p) -> dict:
        before, after = inputs.get("image"), outputs.get("image")
        if before is None or after is None:
            return outputs
        weight = mask_weight(inputs.get("mask"), p, after.size, name)
        if weight is None:
            return outputs
        if before.size != after.size or before.pixels.shape != after.pixels.shape:
            raise NodeError(name, "a mask needs the node's output the same size as its input")
        base = before
        if before.colorspace != after.colorspace:
            base = converted_image(before, after.colorspace, self.color)
        return {**outputs, "image": after.with_pixels(blend(base.pixels, after.pixels, weight))}

    @staticmethod
    def _check_outputs(name, cls, outputs):
        for port in cls.outputs:
            if port.name not in outputs:
                continue  # sinks may output nothing
            if not accepts(port.kind, kind_of(outputs[port.name])):
                raise TypeError(f"node {name!r} returned a {kind_of(outputs[port.name])} "
                                f"on its {port.kind} output {port.name!r}")
