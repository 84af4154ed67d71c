"""
Shots: image sequences, stable structures across frames, parallel and cluster rendering
======================================================================================

- :mod:`trinodes.frames` (on the ground floor, re-exported here): frame patterns in paths
  (``plate.####.exr``, ``plate.%04d.exr``, ``plate.@@@.exr``; one digit per ``#`` or ``@``, as in
  Nuke) and frame ranges (``1001-1100x2``).
- :mod:`.substitute`: the graph of one frame (``${frame}`` in parameters, patterns in paths).
- :mod:`.shot`: ``fit_structure``'s ``frames`` (fit once on reference frames, hold) and ``track``
  (per-frame structures of the track pre-pass) modes; :mod:`.track`: the pre-pass.
- :mod:`.local`: frames in parallel on this machine; :mod:`.dask`: on a Dask cluster (optional
  extra ``trinodes[dask]``, imported only when used); :mod:`.render`: what both share.
- :mod:`trinodes.cli.render`: ``trinodes render GRAPH --frames RANGE``.

Public API: :func:`render_frames`, :func:`render_frames_dask`, :func:`frame_graph`,
:func:`parse_frames`, :func:`format_frames`, :func:`expand_frame`, :func:`has_frame_pattern`,
:func:`track_shot`, :class:`ShotResult`.

Examples
--------
>>> from trinodes.sequence import parse_frames, expand_frame
>>> [expand_frame("plate.####.exr", f) for f in parse_frames("1001-1005x2")]
['plate.1001.exr', 'plate.1003.exr', 'plate.1005.exr']
"""

from __future__ import annotations

from ..frames import expand_frame, format_frames, has_frame_pattern, parse_frames
from .dask import render_frames_dask
from .local import render_frames
from .render import ShotResult
from .substitute import frame_graph
from .track import track_shot

__all__ = ["render_frames", "render_frames_dask", "frame_graph", "parse_frames", "format_frames",
           "expand_frame", "has_frame_pattern", "track_shot", "ShotResult"]
