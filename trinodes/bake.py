"""
Baking a section of a graph into a LUT file
===========================================

``trinodes bake GRAPH --from NODE --to NODE -o look.clf`` exports the chain of colour nodes from
``--from`` to ``--to`` (each taking the previous one's image; structure nodes included) as a LUT
that Nuke, Resolve, ``oiiotool --ociofiletransform`` or any OCIO config can apply. The chain is
evaluated exactly on the lattice, as ``preview`` quality does (:mod:`trinodes.engine.preview`):
the file holds ``shaper -> 3-D LUT`` (with a lattice warp between them, below) from
the section's input values to its output values.

The file bakes what the graph renders: the section's nodes run on the values they get in the
graph (its input as rendered, in the working space). ``--input-space ACEScct`` makes a file that
takes and gives ACEScct values: it converts them to the section's space before the section and
back after it, inside the file (exact OCIO ops in a ``.clf``; in the LUT of the other formats).

Every bake then reads the file back and applies it as a client does (OCIO ``FileTransform``,
tetrahedral) to the section's input as rendered (at most :data:`MAX_SAMPLES` colours) and to a
ramp cube over the whole input domain, and reports ``accuracy`` (on the input; on the ramp cube
when the input does not render) and ``domain_accuracy``: max and p99 of :func:`relative_error`
against the exact section. A format whose input domain does not hold that input (``.spi3d``:
0 .. 1; a ``linear`` shaper) is refused unless ``allow_clip`` (``--allow-clip``), which makes it
a warning.

Formats (by the output's extension, :data:`FORMATS`; sizes by :data:`DEFAULT_SIZES`):

- ``.clf`` (the default choice; 129^3): Academy/ASC Common LUT Format, written by
  ``GroupTransform.write``: the shaper as a CLF ``Log`` (``cameraLinToLog``), a data-driven
  lattice warp (a ``LUT1D`` of :data:`WARP_ENTRIES` entries, below), the tetrahedral ``LUT3D``
  and the input-space conversions, all exact. 129^3 (OCIO's largest) is the only size that
  meets :data:`TARGET` through a recolor on the bundled photographs and their HDR plates
  (docs/speed.md); the file is about 97 MB and takes 5-20 s to bake on 2 cores.
- ``.cube`` (65^3, the largest Resolve reads): Resolve ``.cube`` from ``ocio.Baker``: a 1-D shaper
  LUT (``--shaper-size`` entries, default 16384, sampled uniformly over the shaper's linear
  domain: the shaper and the lattice warp in one) and the 3-D LUT, values to 6 decimals; no 1-D
  part for the ``linear`` shaper without warp. Against the ``.clf`` of the same size and warp it
  differs by at most 1.5e-4 (2e-3 with 4096 entries, 3e-5 with 65536). It does not carry its
  interpolation: apply it tetrahedral (the printed snippet).
- ``.spi3d`` (65^3): Sony Imageworks 3-D LUT from ``ocio.Baker``. It cannot hold a shaper: its
  domain is input values in ``[0, 1]`` (display-referred, log or otherwise encoded input).

Shaper ``auto``: ``linear`` when the section's input lies in ``[0, 1]`` (display-range input: the
whole lattice on it: p99 1-5x lower than through the log shaper), else ``log`` for
scene-linear input (to 64) and ``linear`` for encoded input.

Lattice warp (``.clf`` and ``.cube``, ``warp=True``, ``--no-warp`` to turn it off): a recolor stretches hue
sectors (a vertex turned 30 degrees into a 7 degree sector stretches it 5x) and the gamut
reprojection folds colours onto the cube, so the section has steep parts and creases where an
even lattice errs most (max 0.020-0.035 on HDR plates at 129^3). After the shaper, a per-channel
piecewise-linear ``LUT1D`` moves lattice planes to where the error is: the even lattice is baked
and measured on the section's input, each of :data:`WARP_ROUNDS` rounds multiplies the density of
lattice planes per channel by the square root of the (smoothed) largest error there, with
:data:`WARP_FLOOR` of them kept evenly over the whole domain, and the candidate closest to
:data:`TARGET` is written (the even one when it is within half the target already, as for point
operators). Lattice points are decoded through the warp as OCIO applies it (inverted exactly) and
the exact inverse shaper. Away from the section's input the warped lattice is coarser: the
printed ``domain_accuracy`` says by how much. A ``.cube`` samples shaper and warp into its 1-D
LUT; a ``.spi3d`` holds no warp; neither holds exact conversions (with ``--input-space`` the warp
is refined on errors measured in the section's output space): the accuracy they print is what
they give, with a note saying what they cannot hold.

Public API: :func:`bake_section`, :class:`BakeResult`, :func:`relative_error`, :data:`FORMATS`,
:data:`DEFAULT_SIZES`, :data:`DEFAULT_SHAPER_SIZE`, :data:`MAX_SIZE`, :data:`TARGET`,
:data:`WARP_ENTRIES`, :data:`WARP_ROUNDS`, :data:`WARP_FLOOR`. The command line is
:mod:`trinodes.cli.bake`.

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
>>> result.nodes, result.shaper, os.path.isfile(out), result.accuracy[0] < 1e-5
(['ev', 'sat'], 'linear', True, True)
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np
import PyOpenColorIO as ocio

from .engine import registry
from .engine.execute import Executor
from .engine.graph import parse_ref
from .engine.node import ColorNode
from .engine.preview import (
    SHAPERS,
    _decode,
    _raw_config,
    bake_lut,
    chain_evaluator,
    lattice,
    lut_transform,
    preview_processor,
)
from .errors import Issue, TrinodesError, ValidationError
from .files import atomic_path
from .names import NameTable, did_you_mean
from .progress import Log

__all__ = ["bake_section", "BakeResult", "FORMATS", "relative_error", "DEFAULT_SHAPER_SIZE",
           "DEFAULT_SIZES", "MAX_SIZE", "TARGET", "WARP_ENTRIES", "WARP_ROUNDS", "WARP_FLOOR"]

#: Entries of a ``.cube`` file's 1-D shaper.
DEFAULT_SHAPER_SIZE = 16384

#: Largest 3-D LUT OCIO handles.
MAX_SIZE = 129

#: Lattice points per axis by format when ``size`` is not given (measured choice: docs/speed.md).
DEFAULT_SIZES = {".clf": 129, ".cube": 65, ".spi3d": 65}

#: Colours of the section's input the accuracy is measured on, at most (evenly strided).
MAX_SAMPLES = 1 << 20

#: Input this far outside a domain still counts as inside it (float rounding of conversions).
DOMAIN_SLACK = 1e-5

#: Accuracy a bake aims for, ``(max, p99)`` of :func:`relative_error` (issue 13): the lattice warp
#: keeps the candidate closest to it.
TARGET = (0.02, 0.005)

#: Entries per channel of the lattice warp (a ``LUT1D`` between shaper and 3-D LUT).
WARP_ENTRIES = 4096

#: Rounds of warp refinement (each bakes and measures the section once more).
WARP_ROUNDS = 3

#: Share of the lattice a warp keeps spread evenly over the shaper's whole domain.
WARP_FLOOR = 0.25

#: Bins per channel of the error profile a warp round follows.
WARP_BINS = 256


@dataclass
class BakeResult:
    """What :func:`bake_section` wrote, and how close it is to the exact section.

    ``input_space``/``output_space`` are the spaces of the file's values; ``section_space`` the
    space the section's nodes run in (the graph's). ``accuracy`` is ``(max, p99)`` of
    :func:`relative_error` of the file as read back and applied by OCIO against the exact
    section, on ``measured_on``; ``domain_accuracy`` the same on a ramp cube of
    ``ramp_colours`` over the file's whole input domain. ``warp``: entries of the lattice warp
    (0: none; a ``.cube`` samples it into its 1-D LUT); ``file_bytes``, ``seconds``: the file's
    size, the bake's time.
    """

    path: str
    format: str
    size: int
    shaper: str
    domain: tuple
    nodes: list
    input_space: str
    output_space: str
    warnings: list = field(default_factory=list)
    accuracy: tuple = (float("nan"), float("nan"))
    measured_on: str = ""
    section_space: str = ""
    warp: int = 0                     # entries of the lattice warp (LUT1D); 0: none
    domain_accuracy: tuple = (float("nan"), float("nan"))
    ramp_colours: int = 0
    file_bytes: int = 0
    seconds: float = 0.0

    def summary(self) -> str:
        lo, hi = self.domain
        inside = "" if self.input_space == self.section_space or not self.section_space else \
            f" (the section runs in {self.section_space}, converted inside the file)"
        warp = f" + lattice warp ({self.warp}-entry LUT1D)" if self.warp else ""
        return (f"wrote {self.path}: {self.format} {self.size}^3, shaper {self.shaper} "
                f"(input {lo:g} .. {hi:g}){warp}, {' -> '.join(self.nodes)}, "
                f"{self.input_space} -> {self.output_space}{inside}")

    def accuracy_line(self) -> str:
        """The file's accuracy as read back by OCIO; with a measured input also over the whole
        domain (a ramp cube); for ``.cube``/``.spi3d`` what they cannot hold."""
        mx, p99 = self.accuracy
        line = (f"accuracy against the exact render on {self.measured_on}: max {mx:.5f}, p99 "
                f"{p99:.5f} (|difference|, relative above 1; the file as read back by OCIO)")
        if not self.measured_on.startswith("a ramp cube"):
            dmx, dp99 = self.domain_accuracy
            line += (f"\nover the file's whole input domain (a ramp cube, {self.ramp_colours} "
                     f"colours): max {dmx:.5f}, p99 {dp99:.5f}")
        note = _NOTES.get(os.path.splitext(self.path)[1].lower())
        if note:
            line += f"\nnote: {note}: the accuracy above is what it gives"
        return line

    def snippet(self) -> str:
        """The OCIO config entry applying the file: a look in the file's input space."""
        name = os.path.splitext(os.path.basename(self.path))[0]
        src = os.path.basename(self.path)
        return "\n".join([
            "looks:",
            "  - !<Look>",
            f"    name: {name}",
            f"    process_space: {self.input_space}",
            f"    transform: !<FileTransform> {{src: {src}, interpolation: tetrahedral}}"])


# -- formats ---------------------------------------------------------------------------------------

#: What a format cannot hold that a ``.clf`` does (printed under its accuracy).
_NOTES = {
    ".cube": ("a .cube holds its shaper and lattice warp as one sampled 1-D LUT and the 3-D LUT "
              "(65^3 at most in Resolve), not exact conversions: through a recolor up to 3.5x "
              "further off in p99 than the default .clf on the bundled photographs "
              "(docs/speed.md)"),
    ".spi3d": ("a .spi3d holds a 3-D LUT on input 0 .. 1 only: no shaper, no lattice warp, no "
               "exact conversions"),
}

def _write_clf(transform, head, size, shaper_size, path):
    transform.write(formatName="Academy/ASC Common LUT Format", fileName=path,
                    config=_raw_config())


def _baker_config(transform, head):
    config = _raw_config()
    for name, from_ref in (("section_input", None), ("shaper", ocio.GroupTransform(head)),
                           ("section_output", transform)):
        space = ocio.ColorSpace(name=name)
        if from_ref is not None:
            space.setTransform(from_ref, ocio.COLORSPACE_DIR_FROM_REFERENCE)
        config.addColorSpace(space)
    return config


def _bake_with(format_name, transform, head, size, shaper_size, path):
    # head: the ops before the 3-D LUT (shaper, warp), sampled into the file's 1-D shaper
    baker = ocio.Baker()
    baker.setConfig(_baker_config(transform, head))
    baker.setFormat(format_name)
    baker.setInputSpace("section_input")
    baker.setTargetSpace("section_output")
    baker.setCubeSize(int(size))
    if head:
        baker.setShaperSpace("shaper")
        baker.setShaperSize(int(shaper_size))
    with open(path, "w", encoding="ascii") as fh:
        fh.write(baker.bake())


def _write_cube(transform, head, size, shaper_size, path):
    _bake_with("resolve_cube", transform, head, size, shaper_size, path)


def _write_spi3d(transform, head, size, shaper_size, path):
    _bake_with("spi3d", transform, head, size, shaper_size, path)


@dataclass(frozen=True)
class _Format:
    name: str
    write: object
    shapers: tuple | None = None  # allowed shaper names (None: any)
    auto: str | None = None       # shaper for "auto" (None: by the section's input)
    holds_ops: bool = False       # holds exact colour-space conversions around the LUT
    warps: bool = False           # holds a lattice warp (a LUT1D after the shaper)


#: Extension -> format: its name, writer and the shapers it can hold.
FORMATS = NameTable("LUT format", {
    ".clf": _Format("Academy/ASC Common LUT Format", _write_clf, holds_ops=True, warps=True),
    ".cube": _Format("Resolve cube (1-D shaper + 3-D)", _write_cube, warps=True),
    ".spi3d": _Format("Sony Imageworks spi3d", _write_spi3d, shapers=("linear",), auto="linear"),
}, unknown="unsupported {what} {name}")


# -- the section -----------------------------------------------------------------------------------

def _section(graph, from_node, to_node) -> list:
    """The node names from ``from_node`` to ``to_node`` along image inputs; checked."""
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


def _check_size(size, shaper_size):
    issues = []
    if not isinstance(size, int) or not 2 <= size <= MAX_SIZE:
        issues.append(Issue("--size", f"expected 2 .. {MAX_SIZE} lattice points, got {size!r}"))
    if not isinstance(shaper_size, int) or not 2 <= shaper_size <= 65536:
        issues.append(Issue("--shaper-size", f"expected 2 .. 65536 entries, got {shaper_size!r}"))
    if issues:
        raise ValidationError(issues)


def _section_values(graph, chain, color):
    """Run what the section needs (its structures and, where it renders, its input image).

    Returns ``(executor, values, section_space, samples, warnings)``: ``samples`` are the input
    image's colours (``None`` when it does not render, e.g. a missing plate), ``section_space``
    their tag (the working space when they do not render).
    """
    needed = sorted({parse_ref(ref)[0] for name in chain
                     for port, ref in graph.nodes[name].inputs.items() if port != "image"})
    source, port = parse_ref(graph.nodes[chain[0]].inputs["image"])
    executor = Executor(graph, color, cache=getattr(graph, "_cache", None))
    try:
        result = executor.run(needed + [source])
    except TrinodesError:
        result = executor.run(needed) if needed else executor.run([])
        return executor, result.outputs, color.working_space, None, result.warnings
    outputs = result.outputs[source]
    image = outputs[port or next(iter(outputs))]
    return executor, result.outputs, image.colorspace, image.rgb, result.warnings


def _samples(rgb, limit=MAX_SAMPLES) -> np.ndarray:
    """Up to ``limit`` finite colours of an image, evenly strided."""
    flat = np.asarray(rgb, np.float32).reshape(-1, 3)
    flat = flat[::max(1, -(-len(flat) // limit))]
    return np.ascontiguousarray(flat[np.isfinite(flat).all(axis=1)])


def _ramp_cube(shaper, n=24) -> np.ndarray:
    """``n**3`` colours between the lattice points of ``shaper``'s domain (cell centres)."""
    g = (np.arange(n, dtype=np.float32) + 0.5) / n
    r, gg, b = np.meshgrid(g, g, g, indexing="ij")
    return _decode(shaper, np.stack([r, gg, b], axis=-1).reshape(-1, 3))


def _auto_shaper(color, space, samples) -> tuple:
    """``auto`` for a bake, ``(name, why)``: ``linear`` when the section's input lies in
    ``[0, 1]`` (display-range input gets the whole lattice), else ``log`` (scene-linear input) or
    ``linear`` (encoded)."""
    if samples is not None and len(samples) and samples.min() >= -DOMAIN_SLACK \
            and samples.max() <= 1.0 + DOMAIN_SLACK:
        return "linear", "auto: the section's input lies in 0 .. 1"
    span = "" if samples is None or not len(samples) else \
        f"the section's input spans {samples.min():.4g} .. {samples.max():.4g}, "
    if color.is_linear(space):
        return "log", f"auto: {span}{space} is scene-linear"
    return "linear", f"auto: {span}{space} is encoded"


def _pick_shaper(color, space, fmt, ext, name, samples) -> tuple:
    why = "--shaper"
    if name == "auto":
        name, why = (fmt.auto, f"auto: {ext} holds no shaper") if fmt.auto else \
            _auto_shaper(color, space, samples)
    shaper = SHAPERS.require(name, "--shaper")
    if fmt.shapers is not None and shaper.name not in fmt.shapers:
        raise ValidationError([Issue("--shaper", f"{ext} holds no shaper (its input domain is "
                                                 "0 .. 1); use shaper 'linear', or .clf or .cube")])
    return shaper, why


def _conversion(color, src, dst):
    """The exact ``src -> dst`` conversion as a group of OCIO ops (a file can hold them)."""
    return color.config.getProcessor(color.context, color.transform(src, dst),
                                     ocio.TRANSFORM_DIR_FORWARD).createGroupTransform()


def _group(transforms):
    # (bake_section's ``ocio`` parameter hides the module there)
    return ocio.GroupTransform(transforms)


# -- the lattice warp (.clf) -----------------------------------------------------------------------

@dataclass
class _Candidate:
    transform: object       # GroupTransform: shaper, warp (LUT1D) and 3-D LUT
    round: int              # 0: no warp
    accuracy: tuple         # (max, p99) in memory, on the samples
    seconds: float

    @property
    def score(self) -> float:
        return max(self.accuracy[0] / TARGET[0], self.accuracy[1] / TARGET[1])


def _warp_table(density) -> np.ndarray:
    """``(WARP_ENTRIES, 3)`` monotone warp ``[0, 1] -> [0, 1]``: per channel the CDF of
    ``WARP_FLOOR`` (even) plus the rest spread by ``density`` (``(bins, 3)``, piecewise constant)."""
    d = density / density.mean(axis=0)
    d = WARP_FLOOR + (1.0 - WARP_FLOOR) * d
    cdf = np.concatenate([np.zeros((1, 3)), np.cumsum(d, axis=0)])
    cdf /= cdf[-1]
    edges = np.linspace(0.0, 1.0, len(d) + 1)
    grid = np.linspace(0.0, 1.0, WARP_ENTRIES)
    return np.stack([np.interp(grid, edges, cdf[:, c]) for c in range(3)], axis=1)


def _warp_transform(table):
    lut = ocio.Lut1DTransform(length=len(table), inputHalfDomain=False)
    lut.setData(np.ascontiguousarray(table.astype(np.float32).reshape(-1)))
    return lut


def _bake_warped(evaluate, shaper, size, table):
    """``GroupTransform([shaper, LUT1D warp, LUT3D])`` (no warp for ``table`` None): the lattice
    points are decoded through the warp as OCIO applies it (piecewise linear, inverted exactly)
    and the exact inverse shaper."""
    if table is None:
        return bake_lut(evaluate, shaper, size)
    grid = np.linspace(0.0, 1.0, len(table))
    coords = lattice(size).astype(np.float64)
    encoded = np.stack([np.interp(coords[:, c], table[:, c].astype(np.float32), grid)
                        for c in range(3)], axis=1).astype(np.float32)
    points = _decode(shaper, encoded)
    lut = lut_transform(np.asarray(evaluate(points), np.float32), size)
    head = [] if shaper.is_identity else [shaper.transform()]
    return ocio.GroupTransform(head + [_warp_transform(table), lut])


def _error_profile(encoded, err) -> np.ndarray:
    """Per channel and bin of the shaper's output, the largest error there, spread over the
    neighbouring bins (a warp round puts lattice planes where the error is)."""
    from scipy.ndimage import gaussian_filter1d, maximum_filter1d  # scipy: heavy, bake only

    bins = np.minimum((np.clip(encoded, 0.0, 1.0) * WARP_BINS).astype(np.intp), WARP_BINS - 1)
    profile = np.zeros((WARP_BINS, 3))
    for c in range(3):
        np.maximum.at(profile[:, c], bins[:, c], err)
    profile = gaussian_filter1d(maximum_filter1d(profile, 3, axis=0), 2.0, axis=0)
    return np.maximum(profile, 0.1 * profile.max(axis=0, keepdims=True) + 1e-12)


def _refine(evaluate, shaper, size, samples, log, measure=None) -> _Candidate:
    """Bake ``shaper -> LUT3D`` and up to :data:`WARP_ROUNDS` warped variants, each round moving
    lattice planes (per channel, after the shaper) towards where the previous one erred most on
    ``samples``; keep the one closest to :data:`TARGET` (the unwarped one when it is).
    ``measure`` maps outputs to the values the error is measured in (the section's output space,
    for a LUT baked on other values)."""
    measure = measure or (lambda rgb: rgb)
    exact = measure(evaluate(samples))
    encoded = samples if shaper.is_identity else \
        np.asarray(_through(preview_processor(shaper.transform()), samples))
    density = np.ones((WARP_BINS, 3))
    best = None
    for rnd in range(WARP_ROUNDS + 1):
        t0 = time.perf_counter()
        transform = _bake_warped(evaluate, shaper, size, None if rnd == 0 else
                                 _warp_table(density))
        err = relative_error(measure(_through(preview_processor(transform), samples)), exact)
        cand = _Candidate(transform, rnd, (float(err.max()), float(np.percentile(err, 99))),
                          time.perf_counter() - t0)
        log.debug(f"bake: lattice {'without warp' if rnd == 0 else f'warp round {rnd}'}: max "
                  f"{cand.accuracy[0]:.5f}, p99 {cand.accuracy[1]:.5f} in memory "
                  f"({cand.seconds:.1f} s)")
        if best is None or cand.score < best.score:
            best = cand
        if rnd == 0 and cand.score <= 0.5:
            log.debug("bake: within half the target without a warp: no warp")
            break
        if not np.isfinite(err).all():
            log.debug("bake: the section gives non-finite values on its input: no (further) warp")
            break
        profile = _error_profile(encoded, err)
        density *= np.sqrt(profile / profile.mean(axis=0))
    return best


def _lattice(evaluate, shaper, size, samples, fmt, warp, log, measure=None) -> tuple:
    """``(GroupTransform([shaper, (warp,) LUT3D]), warp entries)``: refined by :func:`_refine`
    where the format holds a warp, ``warp`` asks for one and the section's input renders."""
    if not (fmt.warps and warp and samples is not None):
        return bake_lut(evaluate, shaper, size), 0
    best = _refine(evaluate, shaper, size, samples, log, measure)
    kept = f"of warp round {best.round}" if best.round else "without warp"
    log.debug(f"bake: kept the lattice {kept} (closest to the target max {TARGET[0]:g}, "
              f"p99 {TARGET[1]:g})")
    return best.transform, (WARP_ENTRIES if best.round else 0)


def _through(processor, rgb) -> np.ndarray:
    """A copy of ``rgb`` ``(N, 3)`` through an OCIO CPU processor."""
    out = np.array(rgb, np.float32, order="C", copy=True).reshape(-1, 3)
    processor.apply(ocio.PackedImageDesc(out, out.shape[0], 1, 3))
    return out


def _check_domain(values, shaper, ext, allow_clip, where) -> list:
    """Issues (``allow_clip``: warnings) for input values outside the baked domain."""
    if values is None or not len(values):
        return []
    outside = (values < shaper.lo - DOMAIN_SLACK) | (values > shaper.hi + DOMAIN_SLACK)
    if not outside.any():
        return []
    share = 100.0 * outside.any(axis=1).mean()
    message = (f"{ext} with shaper {shaper.name!r} holds input {shaper.lo:g} .. {shaper.hi:g} "
               f"but {where} spans {values.min():.4g} .. {values.max():.4g}: {share:.3g}% of its "
               f"pixels would be clipped")
    if allow_clip:
        return [f"{message} (--allow-clip)"]
    hint = ("use .clf or .cube (log shaper)" if ext == ".spi3d" else "use --shaper log")
    raise ValidationError([Issue("-o", f"{message}; {hint}, or --allow-clip")])


def _file_processor(path):
    # OCIO caches LUT files by path: the file just written must be read afresh
    ocio.ClearAllCaches()
    return preview_processor(ocio.FileTransform(str(path), interpolation=ocio.INTERP_TETRAHEDRAL))


def relative_error(a, b) -> np.ndarray:
    """Per colour, the largest channel ``|a - b|``, relative to the largest ``|b|`` channel where
    that is above 1 (absolute below).

    Examples
    --------
    >>> relative_error(np.array([[0.51, 8.0, 0.0]]), np.array([[0.5, 10.0, 0.0]])).tolist()
    [0.2]
    """
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return np.abs(a - b).max(axis=-1) / np.maximum(1.0, np.abs(b).max(axis=-1))


def _accuracy(color, processor, evaluate, samples, section_space, file_space, out_space,
              file_out_space) -> tuple:
    """``(max, p99)`` of :func:`relative_error` between the file as written, read back and
    applied by OCIO as a config would (``processor``: between its spaces, tetrahedral), and the
    exact section, on ``samples`` (in the section's space)."""
    exact = evaluate(samples)
    x = samples if file_space == section_space else \
        color.apply(color.processor(section_space, file_space), samples)
    y = color.apply(processor, x)
    if file_out_space != out_space:
        y = color.apply(color.processor(file_out_space, out_space), y)
    err = relative_error(y, exact)
    return float(err.max()), float(np.percentile(err, 99))


def bake_section(graph, from_node, to_node, path, size: int | None = None, shaper: str = "auto",
                 shaper_size: int = DEFAULT_SHAPER_SIZE, input_space: str | None = None,
                 allow_clip: bool = False, ocio=None, context_vars=None,
                 log: Log | None = None, warp: bool = True) -> BakeResult:
    """Bake the chain of colour nodes ``from_node .. to_node`` of ``graph`` into a LUT file.

    The file maps what the graph renders: the section runs on its input as rendered (tagged, in
    the working space, as the graph's nodes see it). With ``input_space`` the file takes and
    gives values in that space and converts them to the section's space before the section and
    back after it, inside the file, so point operators keep acting on the values they act on in
    the graph. After writing, the file is applied by OCIO to the section's input (or, when that
    does not render, to a ramp cube) and compared with the exact section: ``BakeResult.accuracy``.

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
        3-D lattice points per axis (2 .. 129); default by format (:data:`DEFAULT_SIZES`).
    shaper
        ``auto``: ``linear`` when the section's input lies in ``[0, 1]`` (display-range input),
        else ``log`` for a scene-linear input and ``linear`` for an encoded one; always
        ``linear`` for ``.spi3d``. Or a name of :data:`trinodes.engine.preview.SHAPERS`.
    shaper_size
        Entries of a ``.cube`` file's 1-D shaper.
    input_space
        Colour space of the values the file takes and gives; default: the section's own (the tag
        of the image that feeds ``from_node``).
    allow_clip
        Write a file whose domain does not hold the section's input (a warning, not an error).
    ocio, context_vars
        As for :meth:`Graph.render`.
    log
        A :class:`~trinodes.progress.Log`: at ``debug`` it says what size, shaper, format,
        sampling and lattice warp were chosen and why, and how long each step took.
    warp
        For a ``.clf`` or ``.cube`` of a section whose input renders: refine a lattice warp (a
        ``LUT1D`` between the shaper and the 3-D LUT) on that input, and keep it where it is closer to
        :data:`TARGET` than the even lattice. ``False``: the even lattice (as ``preview``).

    Returns
    -------
    BakeResult

    Raises
    ------
    ValidationError
        Unknown node (``--from``/``--to``), a section that is not a chain of colour nodes, a bad
        format, size or shaper, input outside the format's domain (without ``allow_clip``); the
        issue's location names the option or node.
    """
    log = log or Log("warning")
    started = time.perf_counter()
    ext, fmt = _format_of(path)
    size_why = "--size" if size is not None else f"the default for {ext}"
    size = DEFAULT_SIZES[ext] if size is None else size
    _check_size(size, shaper_size)
    color = graph.check(ocio=ocio, context_vars=context_vars)
    chain = _section(graph, from_node, to_node)
    executor, values, section_space, image, warnings = _section_values(graph, chain, color)
    log.debug(f"bake: ran what the section needs (its input, structures) in "
              f"{time.perf_counter() - started:.1f} s")
    file_space = section_space if input_space is None else \
        color.resolve_space(input_space, "--input-space")
    samples = None if image is None else _samples(image)
    evaluate = chain_evaluator(executor, chain, section_space, values)
    evaluate(np.zeros((1, 3), np.float32))
    out_space = evaluate.output_space
    # the file gives its input space back when the section ends where it began
    file_out_space = file_space if out_space == section_space else out_space
    converted = file_space != section_space
    log.debug(f"bake: section {' -> '.join(chain)} runs in {section_space}; the file takes "
              f"{file_space} and gives {file_out_space}"
              + (" (exact conversions inside the file)" if converted and fmt.holds_ops else
                 " (conversions baked into the LUT)" if converted else ""))
    log.debug(f"bake: format {ext} ({fmt.name}), {size}^3 ({size_why})")
    log.debug("bake: sampled the section's input: " + (
        "it does not render: a ramp cube instead" if samples is None else
        f"{len(samples)} of {int(np.prod(image.shape[:-1]))} pixels (1 in "
        f"{max(1, -(-int(np.prod(image.shape[:-1])) // MAX_SAMPLES))}, finite ones)"))
    file_samples = samples if samples is None or not converted else \
        color.apply(color.processor(section_space, file_space), samples)
    warp_entries = 0
    if fmt.holds_ops or not converted:
        # shaper + LUT on the section's own values, exact conversions around them
        chosen, why = _pick_shaper(color, section_space, fmt, ext, shaper, samples)
        log.debug(f"bake: shaper {chosen.name} (input {chosen.lo:g} .. {chosen.hi:g}; {why})")
        notes = _check_domain(samples, chosen, ext, allow_clip, "the section's input")
        lut, warp_entries = _lattice(evaluate, chosen, size, samples, fmt, warp, log)
        transforms = [lut]
        if converted:
            transforms.insert(0, _conversion(color, file_space, section_space))
        if file_out_space != out_space:
            transforms.append(_conversion(color, out_space, file_out_space))
        transform = _group(transforms)
    else:
        # a format that holds a shaper and a LUT only: the LUT on the file's own values
        chosen, why = _pick_shaper(color, file_space, fmt, ext, shaper, file_samples)
        log.debug(f"bake: shaper {chosen.name} (input {chosen.lo:g} .. {chosen.hi:g} in "
                  f"{file_space}; {why})")
        notes = _check_domain(file_samples, chosen, ext, allow_clip,
                              f"the section's input in {file_space}")
        to_section = color.processor(file_space, section_space)
        back = None if file_out_space == out_space else color.processor(out_space,
                                                                        file_out_space)

        def in_file_space(points):
            out = evaluate(color.apply(to_section, points))
            return out if back is None else color.apply(back, out)

        to_out = None if file_out_space == out_space else \
            color.processor(file_out_space, out_space)
        lut, warp_entries = _lattice(in_file_space, chosen, size, file_samples, fmt, warp, log,
                                     None if to_out is None else
                                     (lambda rgb: color.apply(to_out, rgb)))
        transform = lut
    baked = time.perf_counter()
    try:
        with atomic_path(str(path)) as tmp:
            fmt.write(transform, list(lut)[:-1], size, shaper_size, tmp)
    except OSError as exc:
        raise ValidationError([Issue("-o", f"cannot write {path}: {exc.strerror or exc}")]) \
            from None
    written = time.perf_counter()
    file_bytes = os.path.getsize(path)
    log.debug(f"bake: wrote {path} ({file_bytes / 1e6:.1f} MB) in {written - baked:.1f} s")
    processor = _file_processor(path)
    ramp = _ramp_cube(chosen)                   # in the values the shaper sees
    if converted and not fmt.holds_ops:
        ramp = color.apply(color.processor(file_space, section_space), ramp)
    spaces = (section_space, file_space, out_space, file_out_space)
    domain_accuracy = _accuracy(color, processor, evaluate, ramp, *spaces)
    if samples is None:
        measured_on, accuracy, samples = "a ramp cube", domain_accuracy, ramp
    else:
        measured_on = "the section's input"
        accuracy = _accuracy(color, processor, evaluate, samples, *spaces)
    log.debug(f"bake: read the file back through OCIO and measured it in "
              f"{time.perf_counter() - written:.1f} s; {time.perf_counter() - started:.1f} s in all")
    return BakeResult(str(path), fmt.name, int(size), chosen.name, (chosen.lo, chosen.hi), chain,
                      file_space, file_out_space,
                      list(warnings) + list(executor.result.warnings) + notes,
                      accuracy=accuracy, measured_on=f"{measured_on} ({len(samples)} colours)",
                      section_space=section_space, warp=warp_entries,
                      domain_accuracy=domain_accuracy, ramp_colours=len(ramp), file_bytes=file_bytes,
                      seconds=time.perf_counter() - started)
