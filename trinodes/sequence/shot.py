"""
Structures that hold for a shot
===============================

A structure fitted independently on every frame flickers: noise and small changes of the picture
move its vertices a little from frame to frame. ``fit_structure`` has two shot modes besides
``single`` (fit this frame):

``frames``
    Fit once on the pooled colours of ``reference_frames`` (``"1001-1100x10"``: a range, or a
    stride through the shot) and hold that structure for every frame. The node renders its own
    upstream (the ``image`` and ``weights`` inputs) at each reference frame through the executor,
    from the shot's graph (:func:`~trinodes.sequence.substitute.frame_graph`), pools the colour
    histograms and fits once. The result is kept per process, keyed by the reference frames'
    content keys, and in ``structures`` when that names a file, so the workers of a render load it
    instead of fitting again.
``track``
    Use the structure of this frame from ``structures`` (a pattern, ``structure.####.json``) that
    the track pre-pass (:mod:`.track`) wrote: a sequential pass over the shot that fits each frame
    warm-started from the previous one, then smooths the vertices over time with ``smoothing``.

Public API: :data:`MODES`, :class:`HeldMode`, :class:`TrackMode`, :func:`mode_issues`,
:func:`upstream_values`, :func:`upstream_keys`, :func:`node_params`, :func:`pool_fit`.
"""

from __future__ import annotations

import os
from collections import OrderedDict

from ..engine import registry
from ..engine.cache import content_key
from ..engine.execute import Executor
from ..engine.graph import parse_ref
from ..engine.params import Params
from ..engine.plan import input_value
from ..errors import Issue, StructureError, TrinodesError
from ..files import file_identity
from ..frames import frame_path, has_frame_pattern, parse_frames
from ..method.structure import Structure
from ..nodes.structure import SHOT_MODES, FitPool, mode_issues
from .substitute import frame_graph

__all__ = ["MODES", "HeldMode", "TrackMode", "mode_issues", "upstream_values", "upstream_keys",
           "node_params", "pool_fit"]

def node_params(graph, name) -> Params:
    """The resolved parameters (defaults filled in) of node ``name``
    (:meth:`~trinodes.engine.node.Node.resolve`).

    Examples
    --------
    >>> from trinodes.engine import Graph
    >>> g = Graph()
    >>> _ = g.add("fit", "fit_structure", k=4)
    >>> node_params(g, "fit").k, node_params(g, "fit").mode
    (4, 'single')
    """
    nd = graph.nodes[name]
    return registry.get(nd.op).resolve(nd.params)


def _upstream(graph, name, frame, color):
    """An executor of the graph of ``frame``, node ``name``'s input references and the nodes
    they name."""
    g = frame_graph(graph, frame)
    refs = dict(g.nodes[name].inputs)
    return Executor(g, color, frame=frame), refs, sorted({parse_ref(r)[0] for r in refs.values()})


def upstream_keys(graph, name, frame, color) -> list:
    """Content keys of node ``name``'s inputs in the graph of ``frame`` (port order)."""
    ex, refs, sources = _upstream(graph, name, frame, color)
    keys = ex.keys(ex.plan.order(sources))
    return [f"{port}={keys[parse_ref(ref)[0]]}:{parse_ref(ref)[1] or ''}"
            for port, ref in sorted(refs.items())]


def upstream_values(graph, name, frame, color) -> tuple:
    """Render node ``name``'s inputs at ``frame``: ``({port: value}, warnings)``.

    The upstream of ``name`` (not ``name`` itself) is rendered from the graph of ``frame``
    through an :class:`~trinodes.engine.execute.Executor` of its own.
    """
    ex, refs, sources = _upstream(graph, name, frame, color)
    result = ex.run(sources)
    values = {port: input_value(result.outputs, ref) for port, ref in refs.items()}
    return values, result.warnings


def pool_fit(node, p, ctx, frames):
    """Fit one structure on the pooled colours of node ``ctx.node``'s inputs at ``frames``."""
    pool = FitPool(node, p, ctx)
    for frame in frames:
        try:
            values, warnings = upstream_values(ctx.graph, ctx.node, frame, ctx.color)
        except TrinodesError as exc:
            raise StructureError(f"reference_frames: frame {frame}: {exc}") from exc
        ctx.warnings.extend(w for w in warnings if w not in ctx.warnings)
        pool.add(values["image"], values.get("weights"))
    if pool.empty:
        raise StructureError("reference_frames: no frame to fit")
    return pool.fit()


def _color_id(ctx) -> str:
    return f"{ctx.color.cache_id}|{ctx.color.working_space}"


def _load_if(path, check):
    """The structure in ``path`` when it exists, parses and passes ``check(meta)``; else None."""
    if not path or not os.path.exists(path):
        return None
    try:
        structure = Structure.load(path)
    except StructureError:
        return None  # a damaged file is recomputed, never an error
    return structure if check(structure.meta) else None


class HeldMode:
    """``frames``: one structure fitted on pooled reference frames, held for the shot."""

    name = "frames"
    _memo: OrderedDict = OrderedDict()  # key -> Structure, per process
    MEMO_SIZE = 16

    @staticmethod
    def issues(params, where) -> list:
        issues = []
        try:
            parse_frames(params.get("reference_frames"), f"{where}/params/reference_frames")
        except TrinodesError as exc:
            issues += getattr(exc, "issues", [Issue(f"{where}/params/reference_frames", str(exc))])
        if has_frame_pattern(params.get("structures")):
            issues.append(Issue(f"{where}/params/structures", "frames mode holds one structure "
                                "for the shot: give a single file, not a frame pattern"))
        return issues

    @staticmethod
    def frames(p) -> list:
        return parse_frames(p.reference_frames, "reference_frames")

    def key(self, p, ctx) -> str:
        """What the held structure depends on: fit parameters and the reference inputs."""
        params = {k: v for k, v in p.values.items() if k not in ("smoothing", "structures")}
        upstream = {str(f): upstream_keys(ctx.graph, ctx.node, f, ctx.color)
                    for f in self.frames(p)}
        return content_key("fit_structure:frames", params, upstream, _color_id(ctx))

    def key_extra(self, node, p, ctx) -> str:
        return self.key(p, ctx)

    def structure(self, node, p, ctx):
        key = self.key(p, ctx)
        if key in self._memo:
            self._memo.move_to_end(key)
            return self._memo[key]
        path = ctx.path(p.structures) if p.structures else None
        held = _load_if(path, lambda meta: meta.get("shot", {}).get("key") == key)
        if held is None:
            held = pool_fit(node, p, ctx, self.frames(p))
            held.meta["shot"] = {"mode": "frames", "reference_frames": p.reference_frames,
                                 "key": key}
            if path:
                held.save(path)
                ctx.written.append(path)
        self._memo[key] = held
        while len(self._memo) > self.MEMO_SIZE:
            self._memo.popitem(last=False)
        return held


class TrackMode:
    """``track``: the structure of this frame, as written by the track pre-pass."""

    name = "track"

    @staticmethod
    def issues(params, where) -> list:
        if not has_frame_pattern(params.get("structures")):
            return [Issue(f"{where}/params/structures", "track mode needs a frame pattern for "
                          "its per-frame structures, e.g. 'structure.####.json'")]
        return []

    @staticmethod
    def key(p, color) -> str:
        """What a tracked structure file depends on besides the plates: the fit parameters."""
        params = {k: v for k, v in p.values.items() if k not in ("reference_frames", "structures")}
        return content_key("fit_structure:track", params, {},
                           f"{color.cache_id}|{color.working_space}")

    @staticmethod
    def path(p, ctx) -> str:
        return frame_path(ctx.path(p.structures), ctx.frame, field="structures")

    def key_extra(self, node, p, ctx) -> str:
        if ctx.frame is None:
            return "no frame"
        return file_identity(self.path(p, ctx))

    def structure(self, node, p, ctx):
        if ctx.frame is None:
            raise StructureError("structures: track mode needs a frame: render with --frames")
        path = self.path(p, ctx)
        if not os.path.exists(path):
            raise StructureError(f"structures: no tracked structure for frame {ctx.frame} "
                                 f"({path}); rendering the shot with --frames runs the track "
                                 f"pre-pass")
        key = self.key(p, ctx.color)
        tracked = _load_if(path, lambda meta: meta.get("track", {}).get("key") == key)
        if tracked is None:
            raise StructureError(f"structures: {path} was tracked with other parameters or is "
                                 f"damaged; render the shot with --frames to track it again")
        return tracked


#: mode name -> what the mode does (``single`` is the node's own fit): the table of
#: :data:`trinodes.nodes.structure.SHOT_MODES`, filled here.
MODES = SHOT_MODES
MODES.update({"frames": HeldMode(), "track": TrackMode()})
