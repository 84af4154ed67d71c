"""
Seeing it: point clouds and contact sheets
==========================================

Pictures for looking at colour work: an image's colours as a point cloud in the working space with
a structure's axis and triangles (:mod:`.cloud`), and labelled before/after contact sheets
(:mod:`.sheet`). Both write ordinary PNG files, rendered off-screen (matplotlib's Agg renderer;
no window, no network).

Public API: :func:`plot_cloud`, :func:`cloud_points`, :func:`contact_sheet` (re-exported),
and the modules :mod:`.cloud`, :mod:`.sheet`, :mod:`.images` (colour-managed glue),
:mod:`.figure` (exact-size figures, PNG writing), :mod:`.nodes` (the ``plot_cloud`` node). The
commands ``trinodes plot`` and ``trinodes compare`` are :mod:`trinodes.cli.plot` and
:mod:`trinodes.cli.compare`.

Importing this package never imports matplotlib: the drawing functions load it on first use.

Examples
--------
>>> import trinodes.viz
>>> trinodes.viz.plot_cloud.__module__, trinodes.viz.contact_sheet.__module__
('trinodes.viz.cloud', 'trinodes.viz.sheet')
"""

from __future__ import annotations

from .cloud import cloud_points, plot_cloud
from .sheet import contact_sheet

__all__ = ["plot_cloud", "cloud_points", "contact_sheet"]
