"""
``trinodes fit-lights``
=======================

``trinodes fit-lights IMAGE --count 2 -o lights.json --weights w.exr`` estimates the light colours
of an image and each light's share of every pixel (a graph read -> fit_illuminants ->
write_lights, write), prints each light and the angles between them, and writes the lights file
and the weights (a float EXR, channels ``w0 .. w{K-1}``, tagged as data), each atomically.
``--given-lights '[[r, g, b], ...]'`` gives the light colours (from grey cards or highlights):
only the weights are estimated.

Public API: :func:`add_lights_args`, :func:`lights_graph`, :func:`cmd_fit_lights`.
"""

from __future__ import annotations

import itertools
import json
import os
import sys

import numpy as np

from ..engine.graph import Graph
from ..errors import Issue, ValidationError
from ..nodes.lights import lights_issues
from .options import EXIT_OK, context_vars

__all__ = ["add_lights_args", "cmd_fit_lights", "lights_graph"]


def add_lights_args(parser):
    """Arguments of ``trinodes fit-lights`` (the common flags are added by the command line)."""
    parser.add_argument("image", help="image file")
    parser.add_argument("--count", type=int, default=2, help="number of lights to estimate, 1 or "
                        "2 (default 2)")
    parser.add_argument("--colorspace", default="auto", help="colour space of the file "
                        "(default auto)")
    parser.add_argument("--given-lights", metavar="JSON", help="known light colours, e.g. "
                        "'[[1.2, 1, 0.7], [0.8, 1, 1.3]]': only the weights are estimated")
    parser.add_argument("--smoothness", type=float, default=None, help="Gaussian smoothing of the "
                        "weights in pixels (default 1; 0: none)")
    parser.add_argument("--working-space", default="scene_linear", help="working space")
    parser.add_argument("-o", "--output", default="lights.json", help="lights file to write")
    parser.add_argument("--weights", metavar="EXR", help="weights file to write (float EXR)")


def _given_lights(text):
    if text is None:
        return None
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise ValidationError([Issue("--given-lights", f"not valid JSON: {exc}")]) from None
    issues = lights_issues(value, "--given-lights")
    if issues:
        raise ValidationError(issues)
    return value


def lights_graph(args):
    """The graph that ``trinodes fit-lights`` renders: read -> fit_illuminants -> write_lights
    (and write of the weights)."""
    if args.weights and not args.weights.lower().endswith(".exr"):
        raise ValidationError([Issue("--weights", f"{args.weights}: the weights are written as a "
                                                  f"float EXR; give a .exr file name")])
    g = Graph(color={"working_space": args.working_space})
    g.add("src", "read", path=os.path.abspath(args.image), colorspace=args.colorspace)
    fit = {"count": args.count}
    given = _given_lights(args.given_lights)
    if given is not None:
        fit["given_lights"] = given
    if args.smoothness is not None:
        fit["smoothness"] = args.smoothness
    g.add("fit", "fit_illuminants", inputs={"image": "src"}, **fit)
    g.add("out", "write_lights", inputs={"lights": "fit.lights"},
          path=os.path.abspath(args.output))
    if args.weights:
        g.add("weights", "write", inputs={"image": "fit.weights"},
              path=os.path.abspath(args.weights), bit_depth="float")
    return g


def _angle_deg(a, b) -> float:
    cos = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def cmd_fit_lights(args) -> int:
    g = lights_graph(args)
    targets = ["fit", "out"] + (["weights"] if args.weights else [])
    result = g.render(ocio=args.ocio, context_vars=context_vars(args), targets=targets)
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    lights = result.outputs["fit"]["lights"]
    info = lights.meta.get("fit", {})
    how = "given" if info.get("given") else (
        f"estimated, common colour from {info.get('white', '?').replace('_', ' ')}, "
        f"{info.get('iterations', '?')} iterations")
    print(f"{args.image}: {lights.k} light{'s' if lights.k > 1 else ''} in "
          f"{lights.working_space} ({how}; {info.get('materials', '-')} materials)")
    for j, rgb in enumerate(lights.colors):
        print(f"  {j}  rgb ({', '.join(f'{x:.4f}' for x in rgb)})")
    for i, j in itertools.combinations(range(lights.k), 2):
        print(f"  angle between lights {i} and {j}: "
              f"{_angle_deg(lights.colors[i], lights.colors[j]):.2f} deg")
    for path in result.written:
        print(f"wrote {path}")
    return EXIT_OK
