"""
Fusing chains of OCIO-expressible colour nodes
==============================================

Consecutive colour nodes that are each one OCIO transform (``colorspace``, ``exposure``, ``cdl``,
``saturation``, ...) are applied as a single fused OCIO processor (OCIO merges and optimises the
chain), in one pass over the pixels and split across the thread budget, instead of one pass per
node.

A run of nodes fuses when each one after the first takes the previous one's image, the earlier
ones have no other consumer and are not render targets, none has a mask or a ``mix`` below 1, and
all agree on ``premult``.

Public API: :func:`plan_fusion`, :func:`fused_apply`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import PyOpenColorIO as ocio

from ..color.image import Image
from .graph import parse_ref
from .node import ColorNode
from .pixels import premultiply, unpremultiply

__all__ = ["plan_fusion", "fused_apply"]


def _fusable(executor, name) -> bool:
    node = executor.instance(name)
    if not isinstance(node, ColorNode) or node.working_space:
        return False
    if type(node).transform is ColorNode.transform:
        return False
    nd = executor.graph.nodes[name]
    p = executor.params_of(name)
    return "mask" not in nd.inputs and p.get("mix", 1.0) == 1.0


def plan_fusion(executor, order, targets) -> dict:
    """Map the last node of each fusable run (two nodes or more) to the run's names, in order."""
    graph = executor.graph
    users = {n: [] for n in order}
    for name in order:
        for ref in graph.nodes[name].inputs.values():
            src = parse_ref(ref)[0]
            if src in users:
                users[src].append(name)
    previous = {}
    for name in order:
        if not _fusable(executor, name):
            continue
        src = parse_ref(graph.nodes[name].inputs["image"])[0]
        if (src in users and _fusable(executor, src) and users[src] == [name]
                and src not in targets
                and executor.params_of(src).premult == executor.params_of(name).premult):
            previous[name] = src
    groups, inner = {}, set(previous.values())
    for name in order:
        if name in previous and name not in inner:
            run = [name]
            while run[-1] in previous:
                run.append(previous[run[-1]])
            groups[name] = run[::-1]
    return groups


def _group_transform(executor, group, image_space):
    transforms, space = [], image_space
    for name in group:
        node, p, ctx = executor.instance(name), executor.params_of(name), executor.context(name)
        stub = {"image": Image(np.zeros((1, 1, 3), np.float32), space)}
        transform = node.transform(stub, p, ctx)
        if transform is not None:
            transforms.append(transform)
        space = node.output_space(p, ctx, node.input_space(p, ctx, space))
    return ocio.GroupTransform(transforms), space


def fused_apply(executor, group, image: Image) -> Image:
    """Apply a fused run of nodes to an image (or a strip of one)."""
    key = (tuple(group), image.colorspace)
    if key not in executor.fused_processors:
        transform, space = _group_transform(executor, group, image.colorspace)
        executor.fused_processors[key] = (executor.color.transform_processor(transform), space)
    processor, space = executor.fused_processors[key]
    if processor.isNoOp():
        return replace(image, colorspace=space)
    rgb, alpha = np.array(image.rgb), image.alpha
    if alpha is not None and executor.params_of(group[0]).premult:
        rgb = executor.color.apply(processor, unpremultiply(rgb, alpha))
        rgb = premultiply(rgb, alpha)
    else:
        rgb = executor.color.apply(processor, rgb)
    return image.with_rgb(rgb, space)
