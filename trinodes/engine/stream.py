"""
Strip streaming
===============

Large images are not held whole when they need not be: a source node that can be read in strips
(``read``), the chain of point operators (colour nodes) that follows it, and the nodes that take the
chain's output strip by strip (``write`` writes each strip, ``fit_structure`` accumulates a colour
histogram) are evaluated one strip of rows at a time. Every colour node is a function of each pixel
alone, so strip results are identical to whole-frame results.

The engine knows no node by name: nodes opt in through three hooks of
:class:`~trinodes.engine.node.Node`: ``stream_reader``, ``stream_writer`` and ``stream_accumulator``.

Public API: :func:`plan_streams`, :class:`StreamRegion`, :func:`run_stream_pass`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..color.image import Image, Mask
from ..errors import NodeError, TrinodesError
from .fuse import fused_apply
from .node import ColorNode, Node
from .pixels import apply_color_node

__all__ = ["StreamRegion", "plan_streams", "run_stream_pass", "overrides", "DEFAULT_STRIP_ROWS"]

DEFAULT_STRIP_ROWS = 256


@dataclass
class StreamRegion:
    """A streamed source, the colour nodes fed by it and the strip consumers at its end."""

    source: str
    chain: set = field(default_factory=set)      # colour nodes computed per strip
    consumers: set = field(default_factory=set)  # writers and accumulators fed by the chain


def plan_streams(plan, order, targets, can_stream) -> list:
    """Find the regions of ``plan`` (a :class:`~trinodes.engine.plan.Plan`) that can run strip
    by strip.

    ``can_stream(name)`` says whether a source's image is big enough to be worth streaming. A
    region is kept only if every use of the source and of its chain is a colour node's ``image``
    input, a writer's or an accumulator's image input.
    """
    consumers = plan.users(order)
    regions = []
    for name in order:
        node = plan.run(name).node
        if not overrides(node, "stream_reader") or name in targets or not can_stream(name):
            continue
        region = _grow(name, plan, consumers, targets)
        if region is not None and region.consumers:
            regions.append(region)
    return regions


def _grow(source, plan, consumers, targets):
    region = StreamRegion(source)
    frontier = [source]
    while frontier:
        current = frontier.pop()
        for user, port in consumers[current]:
            node = plan.run(user).node
            if isinstance(node, ColorNode) and port == "image" and user not in targets:
                if user not in region.chain:
                    region.chain.add(user)
                    frontier.append(user)
            elif port == "image" and (overrides(node, "stream_writer")
                                      or overrides(node, "stream_accumulator")):
                region.consumers.add(user)
            else:
                return None
    # a chain node whose mask comes from inside the region would need a whole image
    inside = region.chain | {source}
    for name in region.chain:
        run = plan.run(name)
        if "mask" in run.refs and run.source("mask") in inside:
            return None
    return region


def overrides(node, hook: str) -> bool:
    """Whether ``node`` implements a streaming hook of :class:`Node`."""
    return getattr(type(node), hook) is not getattr(Node, hook)


class _StripEvaluator:
    """Evaluates the chain for one consumer, strip by strip, preparing each node once."""

    def __init__(self, executor, region, reader, values):
        self.ex = executor
        self.region = region
        self.reader = reader
        self.values = values
        self.states = {}

    def strip(self, name, row, rows, memo):
        if name in memo:
            return memo[name]
        if name == self.region.source:
            out = self.reader.read(row, rows)
        else:
            out = self._color_strip(name, row, rows, memo)
        memo[name] = out
        return out

    def _color_strip(self, name, row, rows, memo):
        plan = self.ex.plan
        group = self.ex.fused.get(name)
        if group:
            return fused_apply(self.ex, group, self.strip(plan.run(group[0]).source(), row, rows,
                                                          memo))
        run = plan.run(name)
        image = self.strip(run.source(), row, rows, memo)
        inputs = run.inputs(self.values, skip=("image",))
        inputs["image"] = image
        if name not in self.states:
            self.states[name] = run.node.prepare(inputs, run.params, run.ctx)
            self.ex.note(run)
        mask = inputs.get("mask")
        return apply_color_node(run.node, image, inputs, run.params, run.ctx, self.states[name],
                                None if mask is None else _rows_of(mask, row, rows))


def _rows_of(value, row, rows):
    """Rows ``row .. row + rows`` of a whole mask or image value."""
    if isinstance(value, Mask):
        return Mask(value.values[row:row + rows])
    return Image(value.pixels[row:row + rows], value.colorspace, value.channels)


def run_stream_pass(executor, region, consumer, values, rows=DEFAULT_STRIP_ROWS) -> dict:
    """Stream the region's source through its chain into one consumer; returns its outputs."""
    plan = executor.plan
    run, source = plan.run(consumer), plan.run(region.source)
    src_name = run.source()
    try:
        reader = source.node.stream_reader(source.params, source.ctx)
    except NodeError:
        raise
    except TrinodesError as exc:
        raise NodeError(region.source, str(exc)) from exc
    with reader:
        evaluator = _StripEvaluator(executor, region, reader, values)
        other = run.inputs(values, skip=("image",))
        sink = None
        try:
            for row in range(0, reader.height, rows):
                strip = evaluator.strip(src_name, row, rows, {})
                if sink is None:
                    sink = _open_sink(run.node, other, run.params, run.ctx, strip, reader)
                    sink.__enter__()
                sink.add(strip, row)
            outputs = sink.finish()
        except BaseException as exc:
            if sink is not None:
                sink.__exit__(type(exc), exc, exc.__traceback__)
            raise
        sink.__exit__(None, None, None)
    executor.note(run)
    return outputs


def _open_sink(node, inputs, p, ctx, first_strip, reader):
    writer = node.stream_writer(inputs, p, ctx, first_strip, reader.width, reader.height)
    if writer is not None:
        return _WriterSink(writer)
    return _AccumulatorSink(node.stream_accumulator(inputs, p, ctx))


class _WriterSink:
    def __init__(self, writer):
        self.writer = writer

    def __enter__(self):
        self.writer.__enter__()
        return self

    def add(self, strip, row):
        self.writer.write(strip)

    def finish(self):
        return {}

    def __exit__(self, *exc):
        return self.writer.__exit__(*exc)


class _AccumulatorSink:
    def __init__(self, accumulator):
        self.acc = accumulator
        self.outputs = None

    def __enter__(self):
        return self

    def add(self, strip, row):
        self.acc.add(strip, row)

    def finish(self):
        return self.acc.finish()

    def __exit__(self, *exc):
        return False
