"""
``trinodes fit``
================

``trinodes fit IMAGE [-k N|auto] -o structure.json`` fits a triangular structure to an image's colours
(a graph read -> fit_structure -> write_structure) and prints its vertices, hue angles and pixel
shares.

Public API: :func:`add_fit_args`, :func:`fit_graph`, :func:`fit_terms`, :func:`cmd_fit`.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from ..engine.graph import Graph
from ..errors import TrinodesError
from .options import EXIT_OK, colour_setup, command_log, context_vars, in_user_terms

__all__ = ["add_fit_args", "fit_graph", "fit_terms", "cmd_fit"]


def _rgb(text: str) -> list:
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected R,G,B (three numbers), got {text!r}")
    return values


def k_value(text: str):
    """``-k``: a number of triangles or ``auto``."""
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number of triangles or auto, got {text!r}") from None


def add_fit_args(parser):
    """Arguments of ``trinodes fit`` (the common flags are added by the command line)."""
    parser.add_argument("image", help="image file")
    parser.add_argument("-k", type=k_value, default="auto", help="number of triangles, or auto "
                        "(the default: one per prominent hue peak)")
    parser.add_argument("--merge", action="store_true",
                        help="merge near-coincident triangles instead of warning")
    parser.add_argument("--colorspace", default="auto", help="colour space of the file (default auto)")
    parser.add_argument("--init", type=_rgb, nargs="+", metavar="R,G,B", help="initial vertices")
    parser.add_argument("--black", type=_rgb, default=[0.0, 0.0, 0.0], metavar="R,G,B")
    parser.add_argument("--white", type=_rgb, default=[1.0, 1.0, 1.0], metavar="R,G,B")
    parser.add_argument("--mask", metavar="MATTE", help="matte file: which pixels count")
    parser.add_argument("--fit-extent", action="store_true", help="also fit radii and heights")
    parser.add_argument("--working-space", default="scene_linear", help="working space")
    parser.add_argument("-o", "--output", default="structure.json", help="structure file to write")


def fit_graph(args):
    """The graph that ``trinodes fit`` renders: read -> fit_structure -> write_structure."""

    g = Graph(color={"working_space": args.working_space})
    g.add("src", "read", path=os.path.abspath(args.image), colorspace=args.colorspace)
    fit = {"k": args.k, "black": args.black, "white": args.white, "fit_extent": args.fit_extent,
           "merge": args.merge}
    if args.init:
        fit["init"] = args.init
    inputs = {"image": "src"}
    if args.mask:
        g.add("matte", "read", path=os.path.abspath(args.mask), colorspace="data")
        inputs["weights"] = "matte"
    g.add("fit", "fit_structure", inputs=inputs, **fit)
    g.add("out", "write_structure", inputs={"structure": "fit"}, path=os.path.abspath(args.output))
    return g


def fit_terms(args) -> dict:
    """The locations of :func:`fit_graph`'s nodes, as the user named them: the options."""
    return {"/nodes/src/params/path": "IMAGE", "/nodes/src/params/colorspace": "--colorspace",
            "/nodes/src": None, "/nodes/matte/params/path": "--mask", "/nodes/matte": "--mask",
            "/nodes/fit/params/k": "-k", "/nodes/fit/params/init": "--init",
            "/nodes/fit/params/black": "--black", "/nodes/fit/params/white": "--white",
            "/nodes/fit/params/merge": "--merge", "/nodes/fit/params/fit_extent": "--fit-extent",
            "/nodes/fit: axis: white": "--white", "/nodes/fit: axis: black": "--black",
            "/nodes/fit": args.image, "/nodes/out/params/path": "-o", "/nodes/out": "-o",
            "/color: color.working_space": "--working-space", "/color/working_space":
            "--working-space"}


def cmd_fit(args) -> int:
    g = fit_graph(args)
    log = command_log(args)
    try:
        if log.enabled("debug"):
            log.debug(colour_setup(g.check(ocio=args.ocio, context_vars=context_vars(args))))
        result = g.render(ocio=args.ocio, context_vars=context_vars(args),
                          targets=["fit", "out"])
    except TrinodesError as exc:
        raise in_user_terms(exc, fit_terms(args)) from exc
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    s = result.outputs["fit"]["structure"]
    info = s.meta.get("fit", {})
    if log.enabled("debug"):
        log.debug(_fit_details(info))
        for name, seconds in result.timings.items():
            log.debug(f"  {name:<24} {seconds * 1000:9.1f} ms")
    share = info.get("share", [float("nan")] * s.k)
    print(f"{args.image}: {s.k} triangles, axis {_fmt(s.black)} -> {_fmt(s.white)}, "
          f"{info.get('iterations', '?')} iterations, "
          f"{'converged' if info.get('converged') else 'not converged'}")
    for i, (vertex, theta) in enumerate(zip(s.vertices, np.degrees(s.angles()), strict=False)):
        name = s.names[i] if s.names else ""
        print(f"  {i} {name:<9} vertex {_fmt(vertex)}  hue {theta:7.2f} deg  share {share[i]:6.1%}")
    if "auto_k" in info:
        print(_auto_k_line(info["auto_k"]))
    print(f"wrote {result.written[0]}")
    return EXIT_OK


def _fit_details(info: dict) -> str:
    """What the fit ran on and how it ended (``--log-level debug``)."""
    if info.get("binned"):
        cloud = (f"binned: {'x'.join(str(b) for b in info.get('bins', []))} cells, "
                 f"{info.get('points', '?')} points (cells, and pixels of the cells split)")
    else:
        cloud = f"every pixel: {info.get('points', '?')} points"
    return (f"fit: {cloud}; init {info.get('init', '?')}; {info.get('iterations', '?')} "
            f"iterations, {'converged' if info.get('converged') else 'not converged'}; "
            f"empty triangles {info.get('empty') or 'none'}; merged {info.get('merged') or 'none'}")


def _auto_k_line(auto: dict) -> str:
    """Why auto chose its k: the hue peaks and their prominences (relative to the largest)."""
    peaks = ", ".join(f"{p['hue_deg']:.1f} deg {p['prominence']:.0%}" for p in auto["peaks"][:10])
    return (f"  k=auto chose {auto['k']}: hue peaks with prominence at least "
            f"{auto['threshold']:.0%} of the largest (at most {auto['max_k']}); peaks: "
            f"{peaks or 'none'}")


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"
