"""
Triangular-structure nodes
==========================

The method as nodes: fit a structure to an image, read and write structure files, edit a structure,
recolor an image from a source to a target structure, filter colours towards or away from their
triangles, and bring out-of-gamut colours back. Every pixel node here works on linear values: an
input tagged in another colour space is converted to the graph's working space first, and the output
is tagged with the working space. Alpha and extra channels pass through unchanged, and so do
pixels with a NaN or infinite colour value (bit for bit; the method runs on the finite ones).

Public API (ops): ``fit_structure``, ``read_structure``, ``write_structure``, ``edit_structure``,
``recolor``, ``structural_filter``, ``gamut_reproject``; :class:`FitPool` (colours pooled over strips or
frames for one fit: streaming and the shot modes).
"""

from __future__ import annotations

import numpy as np

from ..color.nonfinite import keep_nonfinite
from ..engine import (
    IMAGE,
    MASK,
    REQUIRED,
    Bool,
    Choice,
    ColorNode,
    ColorSpace,
    FilePath,
    Float,
    FloatOrList,
    Input,
    Int,
    JSONValue,
    Node,
    Output,
    String,
    Vector,
    register,
)
from ..engine.pixels import mask_weight, unpremultiply
from ..errors import Issue, NodeError, StructureError
from ..files import file_identity
from ..method._kernels import warm_up as warm_up_kernels
from ..method.edit import edit_structure
from ..method.names import vertex_names
from ..method.separation import MIN_SEPARATION_DEG, coincident_pairs, merge_coincident
from ..method.structure import Structure
from ..names import NameTable
from .kinds import STRUCTURE

__all__ = ["FitStructure", "ReadStructure", "WriteStructure", "EditStructure", "Recolor",
           "StructuralFilter", "GamutReproject", "linear_rgb", "check_structure_space",
           "SHOT_MODES", "mode_issues", "FitPool"]

#: ``fit_structure``'s shot modes besides ``single``, mode name -> what the mode does
#: (``issues``, ``key_extra``, ``structure``). They render the node's upstream at other frames,
#: which is the shot layer's work: :mod:`trinodes.sequence.shot` fills this table, and
#: :func:`trinodes.load_builtin_nodes` imports it with the nodes.
SHOT_MODES = NameTable("mode")


def mode_issues(params: dict, where: str) -> list:
    """Validation issues of ``fit_structure``'s shot parameters for its ``mode``."""
    mode = SHOT_MODES.get(params.get("mode"))
    return [] if mode is None else mode.issues(params, where)


def linear_rgb(image, ctx) -> np.ndarray:
    """Unpremultiplied colour of ``image`` in the working space, ``(H, W, 3)`` float32.

    A view of the image's own pixels when they already are that (images are never changed in
    place, and no caller writes to it): a whole frame is not copied to be read."""
    rgb = image.rgb if image.alpha is None else unpremultiply(image.rgb, image.alpha)
    if ctx.color.same_space(image.colorspace, ctx.color.working_space):
        return rgb
    return ctx.color.apply(ctx.color.processor(image.colorspace, ctx.color.working_space), rgb)


def check_structure_space(structure, ctx):
    """A structure fitted in another working space is an error (compared by resolved names)."""
    if structure.working_space is None:
        return structure
    try:
        theirs = ctx.color.resolve_space(structure.working_space)
    except Exception:
        theirs = structure.working_space
    if theirs != ctx.color.working_space:
        raise StructureError(f"working_space: structure is in {structure.working_space!r} but the "
                             f"graph's working space is {ctx.color.working_space!r}")
    return structure


def _init_issues(value, where):
    if value is None:
        return []
    if (not isinstance(value, list) or not value or not all(
            isinstance(v, list) and len(v) == 3 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v) for v in value)):
        return [Issue(where, "expected a list of RGB vertices, e.g. [[0.8, 0.3, 0.1], [0.1, 0.5, 0.2]]")]
    return []


def _edits_issues(value, where):
    if not isinstance(value, list) or not all(isinstance(e, dict) for e in value):
        return [Issue(where, 'expected a list of edits, e.g. [{"triangle": 0, "rotate_deg": 40}]')]
    return [Issue(where, message) for message in _dry_run_edits(value)]


def _dry_run_edits(edits) -> list:
    """Validate edits before any structure exists: apply them to a stand-in structure with enough
    triangles and every name the edits use (so only index and name checks are left for render)."""
    refs = [e.get("triangle") for e in edits]
    names = sorted({r for r in refs if isinstance(r, str)})
    count = max([r + 1 for r in refs if isinstance(r, int) and not isinstance(r, bool) and r >= 0]
                + [len(names), 1])
    count = max(count, len(names))
    angles = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    vertices = [[0.5 + 0.3 * np.cos(a), 0.5 + 0.3 * np.cos(a - 2.1), 0.5 + 0.3 * np.cos(a + 2.1)]
                for a in angles]
    stand_in = Structure((0, 0, 0), (1, 1, 1), vertices,
                         names=(names + [f"_{i}" for i in range(len(names), count)]))
    try:
        edit_structure(stand_in, edits)
    except StructureError as exc:
        return [str(exc)]
    return []


# The nodes' warm-ups (Node.warm_up): numba and the node's cached kernels loaded in a background
# thread while the render reads its image.

def _warm_fit():
    from ..method import distance, fit, histogram  # kernel modules: numba loads when a kernel first runs
    warm_up_kernels(histogram, distance, fit)


def _warm_recolor():
    from ..method import recolor  # kernel module: numba loads when a kernel first runs
    warm_up_kernels(recolor)


def _warm_filter():
    from ..method import filter as structural  # kernel module: numba loads when a kernel first runs
    warm_up_kernels(structural)


def _warm_gamut():
    from ..method import gamut  # kernel module: numba loads when a kernel first runs
    warm_up_kernels(gamut)


@register
class FitStructure(Node):
    """Fit a triangular structure to an image's colours (the paper's assign/rotate loop).

    Each pixel is assigned to its nearest triangle by true 3-D distance and each vertex turns
    about the illuminant axis until its triangle's plane holds the weighted mean of its colours.
    Without ``init``, vertices come from the peaks of a chroma-weighted hue histogram. Pixels weigh
    ``weights`` (a mask) times alpha times a chroma ramp ``min(1, r / (min_chroma L))``; non-finite
    pixels are ignored. ``fit_extent`` also sets each vertex's radius and height to span its colours.
    The fit's statistics go into the structure's ``meta.fit``.

    ``mode`` makes a structure stable over a shot (:mod:`trinodes.sequence.shot`): ``single``
    fits this frame; ``frames`` fits once on the pooled colours of ``reference_frames`` (its
    upstream rendered at those frames) and holds that structure for every frame, kept in
    ``structures`` when that names a file; ``track`` uses this frame's file of ``structures``
    (``structure.####.json``), written by the track pre-pass of ``trinodes render --frames``,
    which fits each frame warm-started from the previous one and smooths over time.
    """

    op = "fit_structure"
    warm_up = staticmethod(_warm_fit)
    category = "structure"
    disk_cache = True
    inputs = (Input("image", IMAGE), Input("weights", MASK, optional=True,
                                           doc="Which pixels count (a mask or an image channel)."))
    outputs = (Output("structure", STRUCTURE),)
    params = (
        Int("k", 3, min=1, max=16, allow=("auto",), doc="Number of triangles (ignored when init "
            "is given); auto: one per prominent hue peak (meta.fit.auto_k says why)."),
        JSONValue("init", None, validator=_init_issues, doc="Initial RGB vertices (optional)."),
        Vector("black", [0.0, 0.0, 0.0], doc="Black end of the illuminant axis."),
        Vector("white", [1.0, 1.0, 1.0], doc="White end of the illuminant axis."),
        Float("min_chroma", 0.02, min=0.0, max=1.0, doc="Chroma (relative to |w-b|) below which "
              "pixels weigh less."),
        Float("tolerance_deg", 0.01, min=1e-6, max=10.0, doc="Stop when no vertex turns more."),
        Int("max_iterations", 100, min=1, max=10000, doc="Iteration limit."),
        Bool("fit_extent", False, doc="Also fit each vertex's radius and height."),
        Bool("binned", True, doc="Fit on a weighted 3-D colour histogram, cells near the "
             "triangle boundaries split into their pixels (fast; follows the every-pixel fit)."),
        Int("bins", "auto", min=8, max=160, allow=("auto",), doc="Histogram resolution when "
            "binned (hue cells = 11.25 x bins); auto: chosen from the colours (a coarse grid "
            "split near the triangle boundaries for spread colours), 64 for pooled fits."),
        Choice("mode", "single", choices=("single", "frames", "track"), doc="single: fit this "
               "frame; frames: fit once on reference_frames, hold for the shot; track: per-frame "
               "structures of the track pre-pass."),
        String("reference_frames", "", doc="frames mode: the frames to pool, e.g. "
               "'1001-1100x10'."),
        Float("smoothing", 0.8, min=0.0, max=1.0, doc="track mode: temporal smoothing (0: none, "
              "1: the first frame's structure throughout)."),
        FilePath("structures", None, optional=True, doc="track: per-frame files, a frame pattern "
                 "(structure.####.json); frames: file keeping the held structure (optional)."),
        Float("min_separation_deg", MIN_SEPARATION_DEG, min=0.0, max=90.0, doc="Vertices closer "
              "in hue whose colours overlap are one population: a warning, or merged."),
        Bool("merge", False, doc="Merge near-coincident vertices (fewer triangles) instead of "
             "warning."),
    )

    def check(self, params, where, ctx):
        issues = mode_issues(params, where)
        if params["merge"] and params["mode"] == "track":
            issues.append(Issue(f"{where}/params/merge", "merge changes the number of triangles, "
                                "which a tracked structure keeps from frame to frame: fit a "
                                "smaller k instead"))
        return issues

    def key_extra(self, p, ctx):
        if p.mode == "single":
            return ""
        return SHOT_MODES[p.mode].key_extra(self, p, ctx)

    @staticmethod
    def _weights(image, mask, ctx, rows=None):
        """Pixel weights: the ``weights`` mask (rows ``rows`` of it for a strip) times alpha."""
        weights = None
        if mask is not None:
            size = image.size if rows is None else (image.size[0], mask.size[1])
            weights = mask_weight(mask, {"mask_channel": ""}, size, ctx.node)
            if rows is not None:
                weights = weights[rows]
        if image.alpha is not None:
            weights = image.alpha if weights is None else weights * image.alpha
        return weights

    def _fit(self, colors, weights, p, ctx, min_chroma):
        from ..method.fit import fit_structure  # kernel module: numba loads when a kernel first runs

        k = None if p.init is not None or p.k == "auto" else p.k
        options = dict(black=p.black, white=p.white, tolerance_deg=p.tolerance_deg,
                       max_iterations=p.max_iterations, fit_extent=p.fit_extent,
                       working_space=ctx.color.working_space, binned=p.binned,
                       bins=None if p.bins == "auto" else p.bins)
        structure = fit_structure(colors, k=k, init=p.init, weights=weights,
                                  min_chroma=min_chroma, **options)
        pairs = coincident_pairs(colors, structure, weights, p.min_separation_deg, min_chroma)
        if not pairs:
            return structure
        if p.merge:
            return merge_coincident(colors, structure, weights, p.min_separation_deg, min_chroma,
                                    **options)
        meta = dict(structure.meta)
        meta["fit"] = {**meta.get("fit", {}), "coincident": pairs}
        return structure.replace(meta=meta)

    def compute(self, inputs, p, ctx):
        if p.mode != "single":
            return {"structure": SHOT_MODES[p.mode].structure(self, p, ctx)}
        image = inputs["image"]
        weights = self._weights(image, inputs.get("weights"), ctx)
        structure = self._fit(linear_rgb(image, ctx), weights, p, ctx, p.min_chroma)
        return {"structure": self._finish(structure, ctx)}

    def stream_accumulator(self, inputs, p, ctx):
        if p.mode != "single":
            return _ShotModeAccumulator(self, p, ctx)
        return _HistogramAccumulator(self, inputs, p, ctx)

    def _finish(self, structure, ctx):
        if structure.names is None:
            structure = structure.replace(names=vertex_names(structure.angles()))
        for i in structure.meta.get("fit", {}).get("empty", []):
            ctx.warn(f"triangle {i} has no colours assigned; its vertex was kept")
        for pair in structure.meta.get("fit", {}).get("merged", []):
            ctx.warn(f"vertices {pair[0]} and {pair[1]} ended closer than 0.1 degrees")
        for pair in structure.meta.get("fit", {}).get("coincident", []):
            i, j = pair["pair"]
            ctx.warn(f"triangles {i} ({structure.names[i]}) and {j} ({structure.names[j]}) are "
                     f"{pair['separation_deg']:.1f} degrees apart and their colours overlap: "
                     f"nearly the same triangle twice; fit fewer (k={structure.k - 1}) or set "
                     f"merge: true")
        return structure


class _ShotModeAccumulator:
    """Stream consumer of a shot-mode fit: the streamed frame is not what it fits (its
    :data:`SHOT_MODES` entry fits the reference frames, or reads the tracked structure)."""

    def __init__(self, node, p, ctx):
        self.node, self.p, self.ctx = node, p, ctx

    def add(self, strip, row) -> None:
        pass

    def finish(self) -> dict:
        return {"structure": SHOT_MODES[self.p.mode].structure(self.node, self.p, self.ctx)}


class FitPool:
    """The colours of several images (strips of one image, frames of a shot) pooled in one colour
    histogram (see :class:`~trinodes.method.histogram.PooledHistogram`), then one fit on them with
    the fit node's parameters ``p``."""

    def __init__(self, node, p, ctx):
        from ..method.histogram import PooledHistogram  # kernel module: loaded when first used

        self.node, self.p, self.ctx = node, p, ctx
        self.pool = PooledHistogram(p.black, p.white, p.min_chroma,
                                    None if p.bins == "auto" else p.bins, binned=p.binned)

    @property
    def empty(self) -> bool:
        return self.pool.empty

    def add(self, image, mask=None, rows=None) -> None:
        """Pool ``image``'s colours, weighted by rows ``rows`` of ``mask`` (all of it by default)
        and its alpha."""
        self.pool.add(linear_rgb(image, self.ctx), self.node._weights(image, mask, self.ctx, rows))

    def fit(self) -> Structure:
        points, weights, min_chroma = self.pool.cloud()
        return self.node._finish(self.node._fit(points, weights, self.p, self.ctx, min_chroma),
                                 self.ctx)


class _HistogramAccumulator:
    """Streaming fit: the strips pooled (:class:`FitPool`), then one fit on their cells."""

    def __init__(self, node, inputs, p, ctx):
        self.mask, self.pool = inputs.get("weights"), FitPool(node, p, ctx)

    def add(self, strip, row):
        rows = slice(row, row + strip.size[1]) if self.mask is not None else None
        self.pool.add(strip, self.mask, rows)

    def finish(self):
        return {"structure": self.pool.fit()}


@register
class ReadStructure(Node):
    """Read a structure file (``trinodes_structure: 1`` JSON) fitted once and reused."""

    op = "read_structure"
    category = "structure"
    outputs = (Output("structure", STRUCTURE),)
    params = (FilePath("path", REQUIRED, must_exist=True,
                       doc="Structure file; relative to the graph's folder."),)

    def key_extra(self, p, ctx):
        return file_identity(ctx.path(p.path))

    def compute(self, inputs, p, ctx):
        structure = Structure.load(ctx.path(p.path))
        structure.validate("target")
        return {"structure": check_structure_space(structure, ctx)}

    def known_output(self, p, ctx, known):
        return Structure.load(ctx.path(p.path))     # a small file: its k and names


@register
class WriteStructure(Node):
    """Write a structure file atomically, for review, versioning and reuse by other graphs."""

    op = "write_structure"
    category = "structure"
    sink = True
    inputs = (Input("structure", STRUCTURE),)
    outputs = ()
    params = (FilePath("path", REQUIRED, output=True,
                       doc="Output .json file; relative to the graph's folder."),)

    def compute(self, inputs, p, ctx):
        path = ctx.path(p.path)
        inputs["structure"].save(path)
        ctx.written.append(path)
        return {}


@register
class EditStructure(Node):
    """Edit a structure: a list of edits applied in order.

    Per triangle (``"triangle"``: index or name): ``rotate_deg`` (positive turns red towards
    yellow), ``scale_radius`` (vividness; 0 desaturates fully), ``scale_height``, ``set_vertex``
    (absolute RGB). On the axis: ``{"white": [r, g, b]}`` retints the illuminant and the vertices
    follow it component-wise (von Kries) unless ``"keep_vertices": true``; ``{"black": [...]}``.
    ``turns_deg`` accumulates each vertex's rotation.
    """

    op = "edit_structure"
    category = "structure"
    inputs = (Input("structure", STRUCTURE),)
    outputs = (Output("structure", STRUCTURE),)
    params = (JSONValue("edits", [], validator=_edits_issues, doc="List of edits."),)

    def compute(self, inputs, p, ctx):
        if not p.edits:  # the default passes the structure on as it is
            return {"structure": inputs["structure"]}
        try:
            return {"structure": edit_structure(inputs["structure"], p.edits)}
        except StructureError as exc:   # k known once fitted: the field, as validation names it
            raise NodeError(ctx.node, str(exc), field="edits") from exc

    def known_output(self, p, ctx, known):
        structure = known.get("structure")
        return None if structure is None else edit_structure(structure, p.edits)

    def check_known(self, params, where, known):
        """Edits that do not apply to a structure read from a file (an index out of range, an
        unknown name), before any pixel is read."""
        structure = known.get("structure")
        if structure is None:
            return []
        try:
            edit_structure(structure.value, params["edits"])
        except StructureError as exc:
            return [Issue(f"{where}/params/edits", f"{exc} (the structure of "
                                                   f"'{structure.source}')")]
        return []


@register
class Recolor(ColorNode):
    """Recolor by moving triangles: METHOD.md's cylindrical interpolation from ``source`` to
    ``target`` (same number of triangles). Continuous everywhere; the identity when they are equal.
    Converts a differently tagged input to the working space first; the output is tagged with it."""

    op = "recolor"
    warm_up = staticmethod(_warm_recolor)
    category = "structure"
    working_space = True
    inputs = (Input("image", IMAGE), Input("source", STRUCTURE), Input("target", STRUCTURE))

    def prepare(self, inputs, p, ctx):
        from ..method.recolor import recolor_warnings  # kernel module: numba loads when a kernel first runs

        source = check_structure_space(inputs["source"], ctx).validate("source")
        target = check_structure_space(inputs["target"], ctx).validate("target")
        if source.k != target.k:
            raise StructureError(f"target has {target.k} triangles but source has {source.k}")
        for warning in recolor_warnings(source, target):
            ctx.warn(warning)
        return source, target

    def apply(self, rgb, p, inputs, ctx, state=None):
        from ..method.recolor import recolor  # kernel module: numba loads when a kernel first runs

        return keep_nonfinite(rgb, lambda finite: recolor(finite, *state))


@register
class StructuralFilter(ColorNode):
    """Scale each colour's distance to its triangle by ``factor`` (0 puts colours on their
    triangles, 1 is the identity, above 1 spreads them). ``nearest`` is the paper's (discontinuous
    where two triangles are equally near); ``soft`` blends all triangles with weights
    ``exp(-d^2 / sigma^2)`` and is continuous."""

    op = "structural_filter"
    warm_up = staticmethod(_warm_filter)
    category = "structure"
    working_space = True
    inputs = (Input("image", IMAGE), Input("structure", STRUCTURE))
    params = (
        FloatOrList("factor", 1.0, min=0.0, max=100.0, doc="One number, or one per triangle."),
        Choice("mode", "nearest", choices=("nearest", "soft"), doc="Assignment of colours."),
        Float("sigma", 0.05, min=1e-6, max=10.0, doc="Soft mode width (working-space RGB units)."),
    )

    def prepare(self, inputs, p, ctx):
        structure = check_structure_space(inputs["structure"], ctx).validate("target")
        if isinstance(p.factor, list) and len(p.factor) != structure.k:
            raise StructureError(f"factor has {len(p.factor)} values for {structure.k} triangles")
        return structure

    def apply(self, rgb, p, inputs, ctx, state=None):
        from ..method.filter import structural_filter  # kernel module: numba loads when a kernel first runs

        return keep_nonfinite(rgb, lambda finite: structural_filter(
            finite, state, factor=p.factor, mode=p.mode, sigma=p.sigma))


def _aces_rgc_processor(ctx):
    import PyOpenColorIO as ocio

    aces = next((n for n in ("aces_interchange", "ACES2065-1", "lin_ap0_scene")
                 if ctx.color.has_space(n)), None)
    if aces is None:
        raise StructureError("aces_rgc needs an ACES2065-1 colour space in the OCIO config")
    work = ctx.color.working_space
    group = ocio.GroupTransform([
        ocio.ColorSpaceTransform(work, aces),
        ocio.BuiltinTransform("ACES-LMT - ACES 1.3 Reference Gamut Compression"),
        ocio.ColorSpaceTransform(aces, work),
    ])
    return ctx.color.transform_processor(group)


@register
class GamutReproject(ColorNode):
    """Bring out-of-gamut colours back into the unit cube of the working space (or of the linear
    colour space ``gamut``). ``preserve_hue`` (default) moves a colour towards the axis point of
    its height, keeping hue and height; ``clip`` clamps each channel; ``aces_rgc`` is OCIO's ACES
    reference gamut compression. ``hdr`` treats only negative components as out of gamut. With
    ``preserve_hue`` and ``clip`` colours already in gamut are never changed; ``aces_rgc`` is the
    exception by design: it is OCIO's transform exactly, a smooth compression that also moves
    in-gamut colours near the AP1 boundary."""

    op = "gamut_reproject"
    warm_up = staticmethod(_warm_gamut)
    category = "structure"
    working_space = True
    params = (
        Choice("method", "preserve_hue", choices=("preserve_hue", "clip", "aces_rgc"),
               doc="How colours are brought back."),
        ColorSpace("gamut", None, optional=True, doc="Linear colour space whose cube is the gamut "
                   "(default: the working space)."),
        Bool("hdr", False, doc="Leave values above 1 alone (scene-referred plates)."),
        Vector("black", [0.0, 0.0, 0.0], doc="Axis black (preserve_hue)."),
        Vector("white", [1.0, 1.0, 1.0], doc="Axis white (preserve_hue)."),
    )

    def check(self, params, where, ctx):
        gamut = params.get("gamut")
        if params.get("method") == "aces_rgc":
            if gamut or params.get("hdr"):
                key = "gamut" if gamut else "hdr"
                return [Issue(f"{where}/params/{key}", "aces_rgc compresses towards ACEScg (AP1) "
                              "and takes no gamut or hdr")]
            return []
        if gamut and ctx.color is not None and not ctx.color.is_linear(gamut):
            return [Issue(f"{where}/params/gamut", f"{gamut!r} is not a linear colour space")]
        return []

    def prepare(self, inputs, p, ctx):
        if p.method == "aces_rgc":
            return _aces_rgc_processor(ctx)
        work = ctx.color.working_space
        space = ctx.color.resolve_space(p.gamut) if p.gamut else work
        # the axis is given in the working space; a linear map keeps it a straight line, so
        # hue and height about it are kept in both spaces
        axis = np.array([p.black, p.white], np.float32)
        if space != work:
            axis = ctx.color.convert(axis, work, space)
        return space, axis[0], axis[1]

    def apply(self, rgb, p, inputs, ctx, state=None):
        return keep_nonfinite(rgb, lambda finite: self._reproject(finite, p, ctx, state))

    @staticmethod
    def _reproject(rgb, p, ctx, state):
        from ..method.gamut import gamut_reproject  # kernel module: numba loads when a kernel first runs

        if p.method == "aces_rgc":
            return ctx.color.apply(state, rgb)
        space, black, white = state
        work = ctx.color.working_space
        if space == work:
            return gamut_reproject(rgb, black=black, white=white, method=p.method, hdr=p.hdr)
        there = ctx.color.convert(rgb, work, space)
        mapped = gamut_reproject(there, black=black, white=white, method=p.method, hdr=p.hdr)
        moved = np.any(mapped != there, axis=-1, keepdims=True)
        # colours the mapping left alone keep their exact input values (no round-trip error)
        return np.where(moved, ctx.color.convert(mapped, space, work), rgb)
