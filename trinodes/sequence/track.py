"""
The track pre-pass
==================

``fit_structure`` in ``track`` mode uses one structure per frame from its ``structures`` pattern.
This pass writes them, sequentially over the frames of a render, before the frames themselves
render (in parallel, in any order):

1. Forward, frame by frame: render the node's upstream at the frame and fit, warm-started from the
   previous frame's fit (the first frame starts from ``init``, or automatically). The warm start
   keeps vertex ``i`` on the same colour through the shot and lets each fit converge in a few steps.
   As in any fit, only the vertex angles are fitted unless ``fit_extent`` is set; otherwise the
   radii and heights stay those of the first frame's initialisation.
2. Smooth each vertex's angle (unwrapped), radius and height over time with a first-order
   recursive filter ``y_t = s y_(t-1) + (1 - s) x_t`` run forwards then backwards (no lag), where
   ``s`` is ``smoothing``: 0 keeps the per-frame fits, 1 holds the first frame's structure.
3. Write ``structures`` expanded at each frame, atomically, with ``meta["track"]`` (frame,
   smoothing, frames of the pass, and the key of the fit parameters that the node checks).

Public API: :func:`track_shot`, :func:`track_node`, :func:`track_nodes`, :func:`smooth_track`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..engine.node import RenderContext
from ..engine.params import Params
from ..errors import FrameError, TrinodesError
from ..frames import format_frames, frame_path
from ..nodes.structure import FitStructure, linear_rgb
from .shot import TrackMode, node_params, upstream_values
from .substitute import frame_graph, template_graph

__all__ = ["track_shot", "track_node", "track_nodes", "smooth_track", "TrackResult"]


@dataclass
class TrackResult:
    """What the pre-pass did: structure files written and warnings of the fits."""

    written: list = field(default_factory=list)
    warnings: list = field(default_factory=list)


def track_nodes(graph) -> list:
    """Names of the ``fit_structure`` nodes of ``graph`` in ``track`` mode.

    Examples
    --------
    >>> from trinodes.engine import Graph
    >>> g = Graph()
    >>> _ = g.add("fit", "fit_structure", mode="track", structures="s.####.json")
    >>> track_nodes(g)
    ['fit']
    """
    return [name for name, nd in graph.nodes.items()
            if nd.op == "fit_structure" and nd.params.get("mode") == "track"]


def _ema(x: np.ndarray, s: float) -> np.ndarray:
    y = np.array(x, dtype=np.float64)
    for t in range(1, len(y)):
        y[t] = s * y[t - 1] + (1.0 - s) * y[t]
    return y


def smooth_track(structures: list, smoothing: float) -> list:
    """Smooth a shot's structures over time (forward-backward first-order filter, no lag).

    Parameters
    ----------
    structures : list of Structure
        One per frame, in order, with the same number of vertices.
    smoothing : float
        0 returns them unchanged; 1 gives the first one's vertices to every frame.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> flicker = [[[0.8, 0.2 + 0.01 * (t % 2), 0.1]] for t in range(6)]
    >>> shot = [Structure((0, 0, 0), (1, 1, 1), vertices) for vertices in flicker]
    >>> jumps = lambda ss: np.abs(np.diff([s.vertices[0, 1] for s in ss])).max()
    >>> bool(jumps(smooth_track(shot, 0.8)) < 0.2 * jumps(shot))
    True
    """
    if smoothing <= 0.0 or len(structures) < 2:
        return list(structures)
    cyl = [s.frame.to_cylindrical(s.vertices) for s in structures]
    theta = np.unwrap(np.array([c[0] for c in cyl]), axis=0)
    r, h = np.array([c[1] for c in cyl]), np.array([c[2] for c in cyl])
    smoothed = [_ema(_ema(a, smoothing)[::-1], smoothing)[::-1] for a in (theta, r, h)]
    return [s.with_vertices(s.frame.from_cylindrical(*(a[t] for a in smoothed)))
            for t, s in enumerate(structures)]


def _fit_frame(node, graph, name, frame, color, previous, warnings):
    """Fit node ``name`` on its inputs at ``frame``, warm-started from ``previous``."""
    g = frame_graph(graph, frame)
    p = node_params(g, name)
    ctx = RenderContext(color, g.base_dir, name, frame, graph=g)
    values, upstream_warnings = upstream_values(graph, name, frame, color)
    image = values["image"]
    fit_p = p if previous is None else Params({**p.values, "init": previous})
    weights = node._weights(image, values.get("weights"), ctx)
    structure = node._finish(node._fit(linear_rgb(image, ctx), weights, fit_p, ctx, p.min_chroma),
                             ctx)
    warnings.extend(w for w in upstream_warnings + ctx.warnings if w not in warnings)
    return structure, p, ctx


def track_node(graph, name: str, frames, color, skip_bad_frames=False,
               progress=None) -> TrackResult:
    """Run the pre-pass of one ``track``-mode node over ``frames`` (sorted) and write its files.

    A frame whose inputs cannot be rendered or fitted fails the pass (:class:`FrameError`), or
    with ``skip_bad_frames`` is left out of the track (a warning; it gets no structure file).
    ``progress(done, total, label)`` is called after each frame's fit.
    """
    node, frames = FitStructure(), sorted(set(frames))
    result, fits, previous, done = TrackResult(), [], None, []
    for i, frame in enumerate(frames):
        try:
            previous, p, ctx = _fit_frame(node, graph, name, frame, color, previous,
                                          result.warnings)
        except TrinodesError as exc:
            message = f"track pre-pass of /nodes/{name}: {str(exc).splitlines()[0]}"
            if not skip_bad_frames:
                raise FrameError(frame, message) from exc
            result.warnings.append(f"frame {frame}: {message} (frame left out of the track)")
            continue
        fits.append(previous)
        done.append((frame, frame_path(ctx.path(p.structures), frame, field="structures")))
        if progress:
            progress(i + 1, len(frames), f"track {name} frame {frame}")
    if not fits:
        return result
    key, span = TrackMode.key(p, color), format_frames([f for f, _ in done])
    for (frame, path), structure in zip(done, smooth_track(fits, p.smoothing), strict=False):
        structure.meta["track"] = {"frame": frame, "smoothing": p.smoothing, "frames": span,
                                   "key": key}
        structure.save(path)
        result.written.append(path)
    return result


def track_shot(graph, frames, color, skip_bad_frames=False, progress=None) -> TrackResult:
    """Run the track pre-pass of every ``track``-mode ``fit_structure`` of ``graph``.

    Parameters
    ----------
    graph : Graph
        The shot's graph (or the graph of one of its frames).
    frames : iterable of int
        The frames of the render; the pass runs over them in increasing order.
    color : ColorContext
        The render's colour context (``graph.check()`` returns it).
    skip_bad_frames : bool
        Leave frames that fail out of the track instead of failing (see :func:`track_node`).

    Examples
    --------
    >>> from trinodes.engine import Graph
    >>> track_shot(Graph(), [1, 2], color=None).written
    []
    """
    template = template_graph(graph)
    result = TrackResult()
    for name in track_nodes(template):
        one = track_node(template, name, frames, color, skip_bad_frames, progress)
        result.written += one.written
        result.warnings += [w for w in one.warnings if w not in result.warnings]
    return result
