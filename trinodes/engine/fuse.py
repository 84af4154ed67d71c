"""
Fusing chains of colour nodes
=============================

``exact`` quality (the default): consecutive colour nodes that are each one OCIO transform
(``colorspace``, ``exposure``, ``cdl``, ``saturation``, ...) are applied as a single fused OCIO
processor (OCIO merges and optimises the chain), in one pass over the pixels and split across the
thread budget, instead of one pass per node.

``preview`` quality: every maximal chain of colour nodes without a mask that holds at least one
node that is not an OCIO transform (``recolor``, ``structural_filter``, ``gamut_reproject``, any
plugin point operator) is baked into ``shaper -> Lut3D`` (:mod:`.preview`) and applied as one
processor (the process keeps its last bakes, keyed by content without the image: frames of a
shot, or a re-render with a new plate, through the same look do not bake again); chains of OCIO
transforms only are fused as above, with OCIO's default optimisation (its fast log/exp/pow,
relative error about 2e-5: about twice as fast on log and power curves).

A run of nodes fuses when each one after the first takes the previous one's image, the earlier
ones have no other consumer and are not render targets, none has a mask, and all agree on
``premult``; exact fusion also needs every ``mix`` at 1 (a baked chain evaluates ``mix``).

Public API: :data:`QUALITIES` (registry), :func:`plan_fusion`, :func:`fused_apply`,
:func:`is_baked`, :func:`bakes_node`, :func:`preview_fuses`, :func:`clear_bakes`;
:func:`apply_processor` and
:data:`LINE_PIXELS` are :mod:`trinodes.color.apply`'s, re-exported.

Examples
--------
>>> from trinodes.engine.graph import Graph
>>> g = Graph()
>>> _ = g.add("src", "pattern", kind="hue_sweep", width=8, height=2)
>>> _ = g.add("ev", "exposure", inputs={"image": "src"}, stops=1.0)
>>> _ = g.add("sat", "saturation", inputs={"image": "ev"}, saturation=1.2)
>>> g.render(targets=["sat"]).fused
['ev']
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import replace

import numpy as np
import PyOpenColorIO as ocio

from ..color.apply import LINE_PIXELS, apply_processor
from ..color.image import Image
from ..names import NameTable
from . import preview  # the module: tests replace its bake_chain
from .node import ColorNode
from .pixels import premultiply, unpremultiply

__all__ = ["QUALITIES", "plan_fusion", "fused_apply", "is_baked", "bakes_node", "preview_fuses",
           "clear_bakes", "apply_processor", "LINE_PIXELS"]

# -- which nodes may join a run --------------------------------------------------------------------

def _is_transform(plan, name) -> bool:
    """A colour node that is one OCIO transform (no own ``apply``, no working-space conversion)."""
    node = plan.run(name).node
    return (isinstance(node, ColorNode) and not node.working_space
            and type(node).transform is not ColorNode.transform)


def _fusable(plan, name) -> bool:
    run = plan.run(name)
    return _is_transform(plan, name) and "mask" not in run.refs and run.params.get("mix", 1.0) == 1.0


def _bakeable(plan, name) -> bool:
    run = plan.run(name)
    return isinstance(run.node, ColorNode) and "mask" not in run.refs


def _runs(plan, order, targets, member) -> dict:
    """Map the last node of each maximal run of ``member`` nodes to the run's names, in order."""
    users = {n: [user for user, _ in taken] for n, taken in plan.users(order).items()}
    previous = {}
    for name in order:
        if not member(plan, name):
            continue
        src = plan.run(name).source()
        if (src in users and member(plan, src) and users[src] == [name]
                and src not in targets
                and plan.run(src).params.premult == plan.run(name).params.premult):
            previous[name] = src
    groups, inner = {}, set(previous.values())
    for name in order:
        if member(plan, name) and name not in inner:
            run = [name]
            while run[-1] in previous:
                run.append(previous[run[-1]])
            groups[name] = run[::-1]
    return groups


# -- plans by quality ------------------------------------------------------------------------------

def _plan_exact(plan, order, targets) -> dict:
    return {last: run for last, run in _runs(plan, order, targets, _fusable).items()
            if len(run) > 1}


def _plan_preview(plan, order, targets) -> dict:
    baked = {last: run for last, run in _runs(plan, order, targets, _bakeable).items()
             if is_baked(plan, run)}
    members = {n for run in baked.values() for n in run}
    exact = {last: run for last, run in _plan_exact(plan, order, targets).items()
             if not members & set(run)}
    return {**exact, **baked}


#: Quality name -> planner ``(plan, order, targets) -> {last node: [run names]}``.
QUALITIES = NameTable("quality", {"exact": _plan_exact, "preview": _plan_preview})


def plan_fusion(plan, order, targets, quality: str = "exact") -> dict:
    """Map the last node of each fused run of ``plan`` (a :class:`~trinodes.engine.plan.Plan`)
    to the run's names, in order.

    ``exact``: runs of two or more OCIO-transform nodes. ``preview``: also every maximal run of
    unmasked colour nodes holding a node that is not an OCIO transform (baked; a run may be one
    node).
    """
    return QUALITIES.require(quality, "quality")(plan, order, targets)


def preview_fuses(plan, name) -> bool:
    """Whether ``preview`` quality may fuse node ``name`` at OCIO's default (fast) optimisation."""
    return _fusable(plan, name)


def bakes_node(plan, name) -> bool:
    """Whether ``preview`` quality bakes node ``name``: an unmasked colour node that is not an OCIO
    transform (it always lies in a baked run, if only of itself)."""
    return _bakeable(plan, name) and not _is_transform(plan, name)


def is_baked(plan, group) -> bool:
    """Whether a fused run is baked into a LUT (it holds a node that is not an OCIO transform)."""
    return any(not _is_transform(plan, name) for name in group)


# -- applying --------------------------------------------------------------------------------------

def _group_transform(executor, group, image_space):
    transforms, space = [], image_space
    for name in group:
        run = executor.plan.run(name)
        node, p, ctx = run.node, run.params, run.ctx
        stub = {"image": Image(np.zeros((1, 1, 3), np.float32), space)}
        transform = node.transform(stub, p, ctx)
        if transform is not None:
            transforms.append(transform)
        space = node.output_space(p, ctx, node.input_space(p, ctx, space))
    return ocio.GroupTransform(transforms), space


def _build_processor(executor, group, image_space):
    if is_baked(executor.plan, group):
        transform, space, _ = preview.bake_chain(executor, group, image_space,
                                                 size=executor.preview_size,
                                                 shaper=executor.preview_shaper)
        return preview.preview_processor(transform), space
    transform, space = _group_transform(executor, group, image_space)
    fast = executor.quality == "preview"
    optimization = preview.PREVIEW_OPTIMIZATION if fast else None
    return executor.color.transform_processor(transform, optimization), space


def _bake_key(executor, group, image_space) -> str | None:
    """Cache key of a baked run's processor: its nodes' keys without their image input (so a new
    frame or plate reuses the bake), the input space, lattice and shaper."""
    keys = executor.result.keys if executor.result is not None else None
    if not keys:
        return None
    parts = [executor.node_key(name, keys, ports=[p for p in executor.plan.run(name).refs
                                                     if p != "image"]) for name in group]
    return (f"bake|{'|'.join(parts)}|{image_space}|{executor.preview_size}|"
            f"{executor.preview_shaper}")


#: Baked processors of this process by :func:`_bake_key`, the most recently used last: the frames
#: of a shot, or an interactive re-render with a new plate, reuse the look's LUT.
_BAKES = OrderedDict()
_BAKES_KEPT = 16
_BAKES_LOCK = threading.Lock()


def clear_bakes() -> None:
    """Forget the baked processors this process keeps (the next preview render bakes again)."""
    with _BAKES_LOCK:
        _BAKES.clear()


def _processor_for(executor, group, image_space):
    """The processor of a fused run: built once a render, and a bake once a process."""
    key = (tuple(group), image_space)
    if key not in executor.fused_processors:
        shared = _bake_key(executor, group, image_space) if is_baked(executor.plan, group) \
            else None
        with _BAKES_LOCK:
            kept = _BAKES.get(shared) if shared else None
            if kept is not None:
                _BAKES.move_to_end(shared)
        warnings = executor.result.warnings if executor.result is not None else []
        if kept is None:
            before = len(warnings)
            kept = (_build_processor(executor, group, image_space), warnings[before:])
            if shared:
                with _BAKES_LOCK:
                    _BAKES[shared] = kept
                    while len(_BAKES) > _BAKES_KEPT:
                        _BAKES.popitem(last=False)
        else:                                # the nodes' warnings, as the bake gave them
            warnings += [w for w in kept[1] if w not in warnings]
        executor.fused_processors[key] = kept[0]
    return executor.fused_processors[key]


def fused_apply(executor, group, image: Image) -> Image:
    """Apply a fused run of nodes to an image (or a strip of one)."""
    processor, space = _processor_for(executor, group, image.colorspace)
    if processor.isNoOp():
        return replace(image, colorspace=space)
    rgb, alpha = image.rgb, image.alpha
    if alpha is not None and executor.plan.run(group[0]).params.premult:
        rgb = premultiply(apply_processor(processor, unpremultiply(rgb, alpha)), alpha)
    else:
        rgb = executor.color.apply(processor, rgb)
    return image.with_rgb(rgb, space)
