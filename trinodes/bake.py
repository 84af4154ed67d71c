"""
Baking a section of a graph into a LUT file
===========================================

``trinodes bake GRAPH --from NODE --to NODE -o look.cube`` exports the chain of colour nodes from
``--from`` to ``--to`` (each taking the previous one's image; structure nodes included) as a LUT
that Nuke, Resolve, ``oiiotool --ociofiletransform`` or any OCIO config can apply. The chain is
evaluated exactly on the lattice, as ``preview`` quality does (:mod:`trinodes.engine.preview`):
the file holds ``shaper -> 3-D LUT`` from the section's input values to its output values.

Formats (by the output's extension, :data:`FORMATS`):

- ``.clf``: Academy/ASC Common LUT Format, written by ``GroupTransform.write``: the log shaper as a
  CLF ``Log`` (``cameraLinToLog``) and the tetrahedral ``LUT3D``, both exact.
- ``.cube``: Resolve ``.cube`` from ``ocio.Baker``: a 1-D shaper LUT (``--shaper-size`` entries,
  default 16384, sampled uniformly over the shaper's linear domain) and the 3-D LUT, values to 6
  decimals; no 1-D part for the ``linear`` shaper. Against the ``.clf`` (exact shaper) it differs
  by at most 1.5e-4 (2e-3 with 4096 entries, 3e-5 with 65536).
- ``.spi3d``: Sony Imageworks 3-D LUT from ``ocio.Baker``. It cannot hold a shaper: its domain is
  input values in ``[0, 1]`` (display-referred, log or otherwise encoded input).

Public API: :func:`bake_section`, :class:`BakeResult`, :data:`FORMATS`, :func:`add_bake_args`,
:func:`cmd_bake`.

Examples
--------
>>> import os, tempfile
>>> from trinodes.engine.graph import Graph
>>> g = Graph()
>>> _ = g.add("src", "pattern", kind="hue_sweep", width=8, height=2)
>>> _ = g.add("ev", "exposure", inputs={"image": "src"}, stops=1.0)
>>> _ = g.add("sat", "saturation", inputs={"image": "ev"}, saturation=1.2)
>>> out = os.path.join(tempfile.mkdtemp(), "look.clf")
>>> result = bake_section(g, "ev", "sat", out, size=17)
>>> result.nodes, result.shaper, os.path.isfile(out)
(['ev', 'sat'], 'log', True)
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

import PyOpenColorIO as ocio

from .color.atomic import atomic_path
from .errors import Issue, ValidationError
from .names import NameTable, did_you_mean

__all__ = ["bake_section", "BakeResult", "FORMATS", "add_bake_args", "cmd_bake",
           "DEFAULT_SHAPER_SIZE", "MAX_SIZE"]

#: Entries of a ``.cube`` file's 1-D shaper.
DEFAULT_SHAPER_SIZE = 16384

#: Largest 3-D LUT OCIO handles.
MAX_SIZE = 129


@dataclass
class BakeResult:
    """What :func:`bake_section` wrote."""

    path: str
    format: str
    size: int
    shaper: str
    domain: tuple
    nodes: list
    input_space: str
    output_space: str
    warnings: list = field(default_factory=list)

    def summary(self) -> str:
        lo, hi = self.domain
        return (f"wrote {self.path}: {self.format} {self.size}^3, shaper {self.shaper} "
                f"(input {lo:g} .. {hi:g}), {' -> '.join(self.nodes)}, "
                f"{self.input_space} -> {self.output_space}")


# -- formats ---------------------------------------------------------------------------------------

def _raw_config():
    config = ocio.Config.CreateRaw()
    config.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    return config


def _write_clf(transform, shaper, size, shaper_size, path):
    transform.write(formatName="Academy/ASC Common LUT Format", fileName=path,
                    config=_raw_config())


def _baker_config(transform, shaper):
    config = _raw_config()
    for name, from_ref in (("section_input", None), ("shaper", shaper.transform()),
                           ("section_output", transform)):
        space = ocio.ColorSpace(name=name)
        if from_ref is not None:
            space.setTransform(from_ref, ocio.COLORSPACE_DIR_FROM_REFERENCE)
        config.addColorSpace(space)
    return config


def _bake_with(format_name, transform, shaper, size, shaper_size, path):
    baker = ocio.Baker()
    baker.setConfig(_baker_config(transform, shaper))
    baker.setFormat(format_name)
    baker.setInputSpace("section_input")
    baker.setTargetSpace("section_output")
    baker.setCubeSize(int(size))
    if not shaper.is_identity:
        baker.setShaperSpace("shaper")
        baker.setShaperSize(int(shaper_size))
    with open(path, "w", encoding="ascii") as fh:
        fh.write(baker.bake())


def _write_cube(transform, shaper, size, shaper_size, path):
    _bake_with("resolve_cube", transform, shaper, size, shaper_size, path)


def _write_spi3d(transform, shaper, size, shaper_size, path):
    _bake_with("spi3d", transform, shaper, size, shaper_size, path)


@dataclass(frozen=True)
class _Format:
    name: str
    write: object
    shapers: tuple | None = None  # allowed shaper names (None: any)
    auto: str | None = None       # shaper for "auto" (None: by the input space)


#: Extension -> format: its name, writer and the shapers it can hold.
FORMATS = NameTable("LUT format", {
    ".clf": _Format("Academy/ASC Common LUT Format", _write_clf),
    ".cube": _Format("Resolve cube (1-D shaper + 3-D)", _write_cube),
    ".spi3d": _Format("Sony Imageworks spi3d", _write_spi3d, shapers=("linear",), auto="linear"),
}, unknown="unsupported {what} {name}")


# -- the section -----------------------------------------------------------------------------------

def _section(graph, from_node, to_node) -> list:
    """The node names from ``from_node`` to ``to_node`` along image inputs; checked."""
    from .engine import registry
    from .engine.graph import parse_ref
    from .engine.node import ColorNode

    issues = [Issue(flag, f"no node named {name!r}{did_you_mean(name, graph.nodes)}")
              for flag, name in (("--from", from_node), ("--to", to_node))
              if name not in graph.nodes]
    if issues:
        raise ValidationError(issues, graph.path)
    chain = [to_node]
    while chain[-1] != from_node:
        ref = graph.nodes[chain[-1]].inputs.get("image")
        if ref is None or len(chain) > len(graph.nodes):
            raise ValidationError([Issue("--from", f"node {from_node!r} is not upstream of "
                                                   f"{to_node!r} through image inputs")], graph.path)
        chain.append(parse_ref(ref)[0])
    chain.reverse()
    for name in chain:
        nd = graph.nodes[name]
        if not issubclass(registry.get(nd.op), ColorNode):
            issues.append(Issue(f"/nodes/{name}", f"op {nd.op!r} is not a colour node (point "
                                                  "operator): a LUT cannot hold it"))
        elif "mask" in nd.inputs:
            issues.append(Issue(f"/nodes/{name}/inputs/mask",
                                "a masked node depends on more than the pixel's colour: a LUT "
                                "cannot hold it"))
    if issues:
        raise ValidationError(issues, graph.path)
    return chain


def _format_of(path) -> tuple:
    ext = os.path.splitext(str(path))[1].lower()
    return ext, FORMATS.require(ext or str(path), "-o")


def _pick_shaper(color, space, fmt, ext, name):
    from .engine.preview import SHAPERS, shaper_for

    if name == "auto" and fmt.auto:
        name = fmt.auto
    SHAPERS.require(name, "--shaper")
    shaper = shaper_for(color, space, name)
    if fmt.shapers is not None and shaper.name not in fmt.shapers:
        raise ValidationError([Issue("--shaper", f"{ext} holds no shaper (its input domain is "
                                                 "0 .. 1); use shaper 'linear', or .clf or .cube")])
    return shaper


def _check_size(size, shaper_size):
    issues = []
    if not isinstance(size, int) or not 2 <= size <= MAX_SIZE:
        issues.append(Issue("--size", f"expected 2 .. {MAX_SIZE} lattice points, got {size!r}"))
    if not isinstance(shaper_size, int) or not 2 <= shaper_size <= 65536:
        issues.append(Issue("--shaper-size", f"expected 2 .. 65536 entries, got {shaper_size!r}"))
    if issues:
        raise ValidationError(issues)


def _section_values(graph, chain, color, input_space):
    """Run what the section needs (its structures; its input's tag): ``(executor, values, space)``."""
    from .engine.execute import Executor
    from .engine.graph import parse_ref

    needed = {parse_ref(ref)[0] for name in chain
              for port, ref in graph.nodes[name].inputs.items() if port != "image"}
    source = parse_ref(graph.nodes[chain[0]].inputs["image"])[0]
    if input_space is None:
        needed.add(source)
    executor = Executor(graph, color, cache=getattr(graph, "_cache", None))
    result = executor.run(sorted(needed)) if needed else executor.run([])
    values = result.outputs
    if input_space is None:
        first = values[source]
        image = first[parse_ref(graph.nodes[chain[0]].inputs["image"])[1] or next(iter(first))]
        input_space = image.colorspace
    else:
        input_space = color.resolve_space(input_space, "--input-space")
    return executor, values, input_space, result.warnings


def bake_section(graph, from_node, to_node, path, size: int = 33, shaper: str = "auto",
                 shaper_size: int = DEFAULT_SHAPER_SIZE, input_space: str | None = None,
                 ocio=None, context_vars=None) -> BakeResult:
    """Bake the chain of colour nodes ``from_node .. to_node`` of ``graph`` into a LUT file.

    Parameters
    ----------
    graph
        A :class:`~trinodes.engine.graph.Graph`.
    from_node, to_node
        First and last node of the section; each node after the first takes the previous one's
        image. Every node must be an unmasked colour node.
    path
        Output file; the extension picks the format (:data:`FORMATS`). Written atomically.
    size
        3-D lattice points per axis (2 .. 129).
    shaper
        ``auto`` (``log`` for a scene-linear input, else ``linear``; always ``linear`` for
        ``.spi3d``) or a name of :data:`trinodes.engine.preview.SHAPERS`.
    shaper_size
        Entries of a ``.cube`` file's 1-D shaper.
    input_space
        Colour space of the section's input; default: the tag of the image that feeds
        ``from_node`` (computed).
    ocio, context_vars
        As for :meth:`Graph.render`.

    Returns
    -------
    BakeResult

    Raises
    ------
    ValidationError
        Unknown node (``--from``/``--to``), a section that is not a chain of colour nodes, a bad
        format, size or shaper; the issue's location names the option or node.
    """
    from .engine.preview import bake_chain

    ext, fmt = _format_of(path)
    _check_size(size, shaper_size)
    color = graph.check(ocio=ocio, context_vars=context_vars)
    chain = _section(graph, from_node, to_node)
    executor, values, space, warnings = _section_values(graph, chain, color, input_space)
    chosen = _pick_shaper(color, space, fmt, ext, shaper)
    transform, out_space, chosen = bake_chain(executor, chain, space, size, chosen, values)
    try:
        with atomic_path(str(path)) as tmp:
            fmt.write(transform, chosen, size, shaper_size, tmp)
    except OSError as exc:
        raise ValidationError([Issue("-o", f"cannot write {path}: {exc.strerror or exc}")]) \
            from None
    return BakeResult(str(path), fmt.name, int(size), chosen.name, (chosen.lo, chosen.hi), chain,
                      space, out_space, list(warnings) + list(executor.result.warnings))


# -- command line ----------------------------------------------------------------------------------

def add_bake_args(parser) -> None:
    """Arguments of ``trinodes bake`` (imports nothing heavy: the parser is built for every command)."""
    parser.add_argument("graph", help="graph file (.json)")
    parser.add_argument("--from", dest="from_node", required=True, metavar="NODE",
                        help="first node of the section")
    parser.add_argument("--to", dest="to_node", required=True, metavar="NODE",
                        help="last node of the section")
    parser.add_argument("-o", "--output", required=True,
                        help=f"LUT file to write ({', '.join(FORMATS)})")
    parser.add_argument("--size", type=int, default=33, help="3-D LUT points per axis (default 33)")
    parser.add_argument("--shaper", default="auto",
                        help="input shaper: auto (default: log for scene-linear input, else "
                             "linear) or a name of trinodes.engine.preview.SHAPERS (log, acescct, "
                             "linear)")
    parser.add_argument("--shaper-size", type=int, default=DEFAULT_SHAPER_SIZE,
                        help=f".cube 1-D shaper entries (default {DEFAULT_SHAPER_SIZE})")
    parser.add_argument("--input-space", metavar="SPACE",
                        help="colour space of the section's input (default: as rendered)")
    parser.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                        help="override a parameter; VALUE is JSON when it parses (repeatable)")


def cmd_bake(args) -> int:
    """Run ``trinodes bake``; returns the exit status (errors raise :class:`TrinodesError`)."""
    from .options import context_vars, load_graph

    graph = load_graph(args)
    result = bake_section(graph, args.from_node, args.to_node, args.output, size=args.size,
                          shaper=args.shaper, shaper_size=args.shaper_size,
                          input_space=args.input_space, ocio=getattr(args, "ocio", None),
                          context_vars=context_vars(args))
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(result.summary())
    return 0
