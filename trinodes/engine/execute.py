"""
Graph execution
===============

A render computes, in topological order, only the nodes that the sinks (``write`` and other output
nodes) or the requested targets need; each node once per render however many nodes consume it, and
not at all when a node with the same content key was computed before (see :mod:`.cache`). What it
computes is read from one :class:`~trinodes.engine.plan.Plan`; an intermediate value is let go as
soon as its last consumer has run (unless it is a target, or the memory cache keeps it).

A node class's ``warm_up`` (:attr:`~trinodes.engine.node.Node.warm_up`) runs in a background
thread from the start of the first render that plans it (:func:`start_warm_ups`).

Public API: :class:`Executor`, :class:`RenderResult`, :func:`start_warm_ups`.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

from ..errors import NodeError, TrinodesError
from .cache import DiskCache, MemoryCache, content_key
from .fuse import QUALITIES, bakes_node, fused_apply, is_baked, plan_fusion, preview_fuses
from .kinds import accepts, kind_of
from .node import ColorNode
from .pixels import apply_color_node, masked
from .plan import Plan, input_value
from .refs import parse_ref
from .stream import DEFAULT_STRIP_ROWS, plan_streams, run_stream_pass

#: Images from a streamable source with at least this many pixels are processed in strips.
DEFAULT_STREAM_PIXELS = 16 * 1024 * 1024

#: Pixels per strip when ``strip_rows`` is not given: the rows are this over the image width,
#: within 16 .. DEFAULT_STRIP_ROWS (256 rows of a 2K frame, 64 of an 8K one), so that the arrays a
#: strip passes through stay a few MiB whatever the width.
DEFAULT_STRIP_PIXELS = 512 * 1024

__all__ = ["Executor", "RenderResult", "start_warm_ups"]


@dataclass
class RenderResult:
    """What a render did: the outputs of the computed targets, which nodes ran, files written
    (``written``, in order: the plan's list, which every node's context appends to)."""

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
    (default: about :data:`DEFAULT_STRIP_PIXELS` pixels a strip), ``disk_cache``; ``plan``: the
    render's :class:`~trinodes.engine.plan.Plan` when the caller made it (validation and file
    checks share it), else one is made.

    Attributes read by the streaming, fusion and preview code: ``plan``, ``result`` (the
    :class:`RenderResult` of the current run, ``None`` before), ``values`` (the render's node
    outputs so far), ``fused`` (last node of a fused run -> the run), ``fused_processors``.
    """

    def __init__(self, graph, color, cache: MemoryCache | None = None, frame=None, progress=None,
                 stream_pixels: int | None = DEFAULT_STREAM_PIXELS, strip_rows: int | None = None,
                 fuse: bool = True, disk_cache=None, quality: str = "exact",
                 preview_size: int = 33, preview_shaper: str = "auto", plan: Plan | None = None):
        QUALITIES.require(quality, "quality")
        self.graph = graph
        self.color = color
        self.plan = plan if plan is not None else Plan(graph, color, frame)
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
        self.result = None

    # -- content keys --------------------------------------------------------------------------
    def keys(self, order) -> dict:
        """Content key of every planned node."""
        keys = {}
        for name in order:
            keys[name] = self.node_key(name, keys)
        return keys

    def node_key(self, name, keys, ports=None) -> str:
        """Content key of node ``name`` given the keys of the nodes it takes (``keys``); only of
        its inputs ``ports`` when given (a baked LUT's key leaves out the image)."""
        run = self.plan.run(name)
        up = {port: f"{keys[run.source(port)]}:{_port_of(ref)}"
              for port, ref in sorted(run.refs.items()) if ports is None or port in ports}
        extra = run.node.key_extra(run.params, run.ctx) + self._quality_key(name)
        return content_key(run.cls.op, run.params.values, up, self._color_id(), extra)

    def _quality_key(self, name) -> str:
        """Key material of a node whose output a ``preview`` render bakes (changes downstream keys)."""
        if self.quality == "exact" or not self.fuse:
            return ""
        if bakes_node(self.plan, name):
            return f"|{self.quality}:{self.preview_size}:{self.preview_shaper}"
        return f"|{self.quality}:fast" if preview_fuses(self.plan, name) else ""

    def _color_id(self) -> str:
        return f"{self.color.cache_id}|{self.color.working_space}"

    # -- what the streaming, fusion and preview code share -------------------------------------
    def note(self, run) -> None:
        """Pass node ``run``'s new warnings on to the render's result."""
        fresh = run.new_warnings()
        if self.result is not None:
            self.result.warnings += [w for w in fresh if w not in self.result.warnings]

    def _can_stream(self, name) -> bool:
        if self.stream_pixels is None:
            return False
        size = self.plan.size(name)
        return size is not None and size[0] * size[1] >= self.stream_pixels

    def _strip_rows(self, region) -> int:
        """``strip_rows``, or rows of about DEFAULT_STRIP_PIXELS of the region's source."""
        if self.strip_rows:
            return self.strip_rows
        width = max(1, self.plan.size(region.source)[0])
        return max(16, min(DEFAULT_STRIP_ROWS, DEFAULT_STRIP_PIXELS // width))

    # -- running -------------------------------------------------------------------------------
    def run(self, targets=None) -> RenderResult:
        plan = self.plan
        order = plan.order(targets)
        keys = self.keys(order)
        skipped = []
        if self.disk is not None and targets is None:
            sinks = [n for n in order if plan.run(n).cls.sink]
            skipped = [n for n in sinks if self.disk.sink_is_current(keys[n])]
            if skipped:
                order = plan.order([n for n in sinks if n not in skipped]) \
                    if len(skipped) < len(sinks) else []
                keys = {n: keys[n] for n in order}
        # only for what will be computed: an up-to-date render, or one served from the memory
        # cache, must not load numba (and then wait for it at exit)
        start_warm_ups(plan.run(n).cls for n in order if keys[n] not in self.cache)
        result = self.result = RenderResult(keys=keys, written=plan.written,
                                            warnings=list(self.color.notes))
        result.up_to_date = skipped
        wanted = set(targets or [])
        regions = plan_streams(plan, order, wanted, self._can_stream)
        self.fused = plan_fusion(plan, order, wanted, self.quality) if self.fuse else {}
        virtual = set().union(*[r.chain | {r.source} for r in regions]) if regions else set()
        fused_inner = {n for group in self.fused.values() for n in group[:-1]}
        streamed = {c: r for r in regions for c in r.consumers}
        kept = self._kept(virtual, wanted)
        consumers = {n: 0 for n in order}
        for name in order:
            for src in map(plan.run(name).source, plan.run(name).refs):
                consumers[src] += 1
        values = self.values = {}
        for i, name in enumerate(order):
            if self.progress:
                self.progress(i, len(order), name)
            if name not in virtual and name not in fused_inner:
                values[name] = self._run_node(name, keys[name], values, result, streamed.get(name))
            if self.progress:
                self.progress(i + 1, len(order), name)
            run = plan.run(name)
            for src in map(run.source, run.refs):
                consumers[src] -= 1
                if consumers[src] == 0 and src not in kept:
                    values.pop(src, None)  # free what no later node needs
        for name in sorted(virtual):  # a streamed reader warns once its strips have been read
            self.note(plan.run(name))
        result.streamed = sorted(virtual)
        result.fused = sorted(fused_inner)
        result.baked = sorted(n for g in self.fused.values() if is_baked(plan, g) for n in g)
        result.outputs = {n: values[n] for n in order if n in values and (not wanted or n in wanted)}
        return result

    def _kept(self, virtual, wanted) -> set:
        """Nodes whose outputs stay until the end: the targets, the non-image inputs of streamed
        nodes and of fused runs (read strip by strip, or by a bake), a fused run's image."""
        plan = self.plan
        kept = set(wanted)
        kept |= {plan.run(n).source(port) for n in virtual for port in plan.run(n).refs
                 if port != "image"}
        kept |= {plan.run(g[0]).source() for g in self.fused.values()}
        kept |= {plan.run(n).source(port) for g in self.fused.values() for n in g
                 for port in plan.run(n).refs if port != "image"}
        return kept

    def _run_node(self, name, key, values, result, region=None) -> dict:
        run = self.plan.run(name)
        cls = run.cls
        cached = None if cls.sink else self.cache.get(key)
        if cached is None and self.disk is not None and cls.disk_cache:
            cached = self.disk.get(key)
        if cached is not None:
            return cached
        written_before = len(result.written)
        start = time.perf_counter()
        try:
            if region is not None:
                outputs = run_stream_pass(self, region, name, values, self._strip_rows(region))
            elif name in self.fused:
                image = input_value(values, self.plan.run(self.fused[name][0]).refs["image"])
                outputs = {"image": fused_apply(self, self.fused[name], image)}
            else:
                outputs = self._compute(run, run.inputs(values))
        except NodeError:
            raise
        except TrinodesError as exc:
            raise NodeError(name, str(exc)) from exc
        result.timings[name] = time.perf_counter() - start
        result.evaluated.append(name)
        result.warnings += run.new_warnings()
        self._check_outputs(name, cls, outputs)
        if not cls.sink:
            self.cache.put(key, outputs)
        if self.disk is not None:
            if cls.sink:
                self.disk.record_sink(key, result.written[written_before:])
            elif cls.disk_cache:
                self.disk.put(key, outputs)
        return outputs

    def _compute(self, run, inputs) -> dict:
        """A node on whole values: a colour node through :func:`apply_color_node`, any other
        through its ``compute`` (then its mask and ``mix``, if it is maskable)."""
        node, p, ctx = run.node, run.params, run.ctx
        if isinstance(node, ColorNode) and type(node).compute is ColorNode.compute:
            state = node.prepare(inputs, p, ctx)
            return {"image": apply_color_node(node, inputs["image"], inputs, p, ctx, state,
                                              inputs.get("mask"))}
        outputs = node.compute(inputs, p, ctx)
        before, after = inputs.get("image"), outputs.get("image")
        if run.cls.maskable and before is not None and after is not None:
            outputs = {**outputs, "image": masked(run.name, before, after, inputs.get("mask"), p,
                                                  self.color)}
        return outputs

    @staticmethod
    def _check_outputs(name, cls, outputs):
        for port in cls.outputs:
            if port.name not in outputs:
                continue  # sinks may output nothing
            if not accepts(port.kind, kind_of(outputs[port.name])):
                raise TypeError(f"node {name!r} returned a {kind_of(outputs[port.name])} "
                                f"on its {port.kind} output {port.name!r}")


def _port_of(ref) -> str:
    """The output port a reference names (``""`` for a node's first output)."""
    return parse_ref(ref)[1] or ""


_WARM_UPS: set = set()        # the warm-up functions started in this process
_WARM_LOCK = threading.Lock()


def start_warm_ups(classes) -> threading.Thread | None:
    """Run the ``warm_up`` of each node class in ``classes`` not warmed up yet in this process,
    one after another in a background thread; returns the thread (None if nothing to run).

    The thread is not a daemon: a process that needed none of it waits for it at exit rather
    than stopping it halfway through loading a library.

    Examples
    --------
    >>> class Slow:
    ...     warm_up = staticmethod(lambda: print("warming up"))
    >>> start_warm_ups([Slow, Slow]).join()
    warming up
    >>> start_warm_ups([Slow]) is None
    True
    """
    with _WARM_LOCK:
        todo = [fn for fn in dict.fromkeys(getattr(cls, "warm_up", None) for cls in classes)
                if fn is not None and fn not in _WARM_UPS]
        _WARM_UPS.update(todo)
    if not todo:
        return None
    thread = threading.Thread(target=_run_warm_ups, args=(todo,), name="trinodes-warm-up")
    thread.start()
    return thread


def _run_warm_ups(functions) -> None:
    for fn in functions:
        try:
            fn()
        except Exception:  # a head start only: the node's own computation reports any problem
            pass
