"""
Provenance of written files
===========================

What every file trinodes writes records about how it was made: the OCIO config actually
resolved (its URI or absolute path, its name and cache id), the working space, the context
variables, the trinodes, OpenColorIO and OpenImageIO versions, the graph (overrides applied)
and the frame; ``DateTime`` is the render time, or ``$SOURCE_DATE_EPOCH`` when it is set (so a
reproducible render is byte-identical), and ``Software`` is trinodes.

Public API: :func:`provenance`, :func:`render_time`, :func:`describe_color`.

Examples
--------
>>> from trinodes.color.config import ColorContext
>>> ctx = ColorContext.from_sources(env={}, context_vars={"SHOT": "sh010"})
>>> record = provenance(ctx, env={"SOURCE_DATE_EPOCH": "0"})
>>> record["DateTime"], record["trinodes:context"], record["Software"].split()[0]
('1970:01:01 00:00:00', '{"SHOT": "sh010"}', 'trinodes')
"""

from __future__ import annotations

import json
import os
import sys
import time

import OpenImageIO as oiio
import PyOpenColorIO as ocio

from trinodes.color.config import config_variables

__all__ = ["describe_color", "provenance", "render_time"]


def render_time(env=os.environ) -> str:
    """``DateTime`` text (``YYYY:MM:DD HH:MM:SS``): ``$SOURCE_DATE_EPOCH`` (UTC) when set, else
    now (local time)."""
    epoch = env.get("SOURCE_DATE_EPOCH")
    if epoch not in (None, ""):
        try:
            return time.strftime("%Y:%m:%d %H:%M:%S", time.gmtime(int(epoch)))
        except (ValueError, OverflowError, OSError):
            pass
    return time.strftime("%Y:%m:%d %H:%M:%S", time.localtime())


def _variables(color) -> dict:
    """The context variables of a render: those given (graph ``color.context``,
    ``--ocio-context``) and those the config takes from the environment."""
    found = config_variables(color.config)
    found.update(color.context_vars)
    return dict(sorted(found.items()))


def _version() -> str:
    # the package is imported before any of its modules; importing it here would make a cycle
    # (trinodes -> engine -> nodes -> this module)
    return sys.modules["trinodes"].__version__


def describe_color(color) -> dict:
    """The colour management of a render: ``config`` (URI or absolute path), ``name``,
    ``cache_id``, ``working_space`` and ``context`` (the variables)."""
    return {"config": color.config_name, "name": color.config.getName(),
            "cache_id": color.cache_id, "working_space": color.working_space,
            "context": _variables(color)}


def provenance(color, graph=None, frame=None, env=os.environ) -> dict:
    """The attributes of a file written by a render with colour context ``color``.

    Parameters
    ----------
    color
        The render's :class:`~trinodes.color.config.ColorContext`.
    graph
        The graph as a JSON-able dict (overrides applied), or ``None``.
    frame
        The frame number, or ``None``.
    env
        Read for ``SOURCE_DATE_EPOCH`` (and the config's environment variables).
    """
    described = describe_color(color)
    record = {
        "Software": f"trinodes {_version()}",
        "DateTime": render_time(env),
        "trinodes:config": described["config"],
        "trinodes:configName": described["name"],
        "trinodes:configCacheID": described["cache_id"],
        "trinodes:workingSpace": described["working_space"],
        "trinodes:context": json.dumps(described["context"], sort_keys=True),
        "trinodes:version": _version(),
        "trinodes:ocioVersion": ocio.__version__,
        "trinodes:oiioVersion": oiio.__version__,
        "trinodes:graph": json.dumps(graph) if graph is not None else "",
    }
    if frame is not None:
        record["trinodes:frame"] = int(frame)
    return record
