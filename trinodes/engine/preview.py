"""
Preview quality: chains of colour nodes baked into a shaper and a 3-D LUT
========================================================================

For interactive use a maximal chain of colour nodes (any :class:`~trinodes.engine.node.ColorNode`
without a mask, the structure nodes ``recolor``, ``structural_filter`` and ``gamut_reproject``
included) is *baked*: the exact chain is evaluated once on the points of a lattice, and every pixel
is then mapped by one OCIO processor, ``shaper -> Lut3D (tetrahedral)``, split across the thread
budget. The same baked transform is what ``trinodes bake`` writes as a ``.clf``, ``.cube`` or
``.spi3d`` file (:mod:`trinodes.bake`).

Public API: :data:`SHAPERS` (registry), :class:`Shaper`, :func:`register_shaper`,
:func:`shaper_for`, :func:`lattice`, :func:`lut_transform`, :func:`bake_lut`, :func:`bake_chain`,
:func:`chain_evaluator`, :func:`preview_processor`, :data:`PREVIEW_OPTIMIZATION`,
:data:`DEFAULT_SIZE`.

Domain
------
The LUT holds the chain's output values unencoded: ``.cube`` and ``.spi3d`` cannot hold an output
curve, so the preview and the exported files are one LUT, and on the structure chain a log-encoded
output measured no more accurate (it would be on pure exposure-like chains: through the log shaper
a scale is off by up to 0.6 % on greys at 33^3, a cell spanning 0.32 stops). Its input is the
chain's input colour encoded by the shaper:

- ``log`` (default for scene-linear input): ``y = s log2(x + 0.1) + o`` for ``x >= 0`` and a linear
  toe (same slope at 0) for negatives, mapping linear ``[-0.0625, 64]`` to ``[0, 1]``: negatives to
  ``-1/16`` and highlights to ``64`` (8.5 stops above 18% grey). An OCIO ``LogCameraTransform``.
  The offset ``0.1`` keeps the lattice denser near white than a pure log (ACEScct-like) curve
  would: about a quarter less error on ordinary photographs.
- ``acescct``: the ACEScct curve (``LogCameraTransform``), linear ``[-0.0069, 222.9]``: for
  brighter HDR, at some cost in accuracy below 1.
- ``linear``: none, domain ``[0, 1]`` (default when the input is not scene-linear: display-referred,
  log or otherwise encoded values, whose encoding is the shaper).

Input outside the domain is clamped to it (OCIO clamps Lut3D input), so such pixels differ from the
exact path. Inside it, the error is interpolation error; measured figures are in ``docs/speed.md``.

Examples
--------
>>> import numpy as np
>>> transform = bake_lut(lambda rgb: rgb * 0.5, SHAPERS["linear"], size=5)
>>> proc = preview_processor(transform)
>>> [round(v, 6) for v in proc.applyRGB([0.2, 0.4, 0.6])]
[0.1, 0.2, 0.3]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import PyOpenColorIO as ocio

from ..color.config import CPU_OPTIMIZATION
from ..color.image import Image
from ..names import NameTable
from .pixels import apply_color_node

__all__ = ["SHAPERS", "Shaper", "register_shaper", "shaper_for", "lattice", "lut_transform",
           "bake_lut", "bake_chain", "chain_evaluator", "preview_processor",
           "PREVIEW_OPTIMIZATION", "DEFAULT_SIZE"]

#: Lattice points per axis of a preview LUT.
DEFAULT_SIZE = 33

#: Optimisation of preview processors: OCIO's defaults, fast log/exp included (their 2e-5 relative
#: error is far below a LUT's interpolation error).
PREVIEW_OPTIMIZATION = ocio.OPTIMIZATION_DEFAULT


@dataclass(frozen=True)
class Shaper:
    """A per-channel encoding of the LUT's input: linear ``[lo, hi]`` to ``[0, 1]``.

    ``offset`` is ``None`` for an affine shaper, else the curve is
    ``y = slope log2(x + offset) + log_offset`` above ``brk`` with a linear toe below it (an OCIO
    ``LogCameraTransform``), its constants solved so that ``y(lo) = 0`` and ``y(hi) = 1``.

    Examples
    --------
    >>> s = SHAPERS["log"]
    >>> [round(v, 4) for v in s.encode([-0.0625, 0.0, 1.0, 64.0])]
    [0.0, 0.0882, 0.4265, 1.0]
    """

    name: str
    lo: float
    hi: float
    offset: float | None = None
    brk: float = 0.0
    doc: str = ""

    @property
    def is_identity(self) -> bool:
        return self.offset is None and self.lo == 0.0 and self.hi == 1.0

    def _log_constants(self) -> tuple:
        c, ln2 = self.offset, math.log(2.0)
        toe = (self.brk - self.lo) / ((self.brk + c) * ln2)   # toe length in log2 units
        slope = 1.0 / (math.log2((self.hi + c) / (self.brk + c)) + toe)
        log_offset = 1.0 - slope * math.log2(self.hi + c)
        return slope, log_offset

    def transform(self):
        """A fresh OCIO transform encoding linear values (forward direction)."""
        if self.offset is None:
            return ocio.MatrixTransform.Fit([self.lo] * 3 + [0.0], [self.hi] * 3 + [1.0],
                                            [0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0])
        slope, log_offset = self._log_constants()
        return ocio.LogCameraTransform([self.brk] * 3, 2.0, [slope] * 3, [log_offset] * 3,
                                       [1.0] * 3, [self.offset] * 3)

    def encode(self, values) -> list:
        """Encoded values (exact processor), for checks and docs."""
        rgb = np.repeat(np.asarray(values, np.float32)[:, None], 3, axis=1)
        return [float(v) for v in _apply_exact(self.transform(), rgb)[:, 0]]


def _acescct() -> Shaper:
    # ACEScct: y = (log2(x) + 9.72) / 17.52 above 2^-7, toe below; solved as lo/hi of that curve.
    lo = (0.0 - 0.0729055341958355) / 10.5402377416545
    hi = 2.0 ** (17.52 - 9.72)
    return Shaper("acescct", lo, hi, offset=0.0, brk=2.0 ** -7,
                  doc="ACEScct curve: linear -0.0069 .. 222.9")


#: Shaper name -> :class:`Shaper` (``auto`` picks ``log`` or ``linear``, see :func:`shaper_for`).
SHAPERS = NameTable("shaper", {
    "log": Shaper("log", -0.0625, 64.0, offset=0.1,
                  doc="scene-linear HDR: linear -0.0625 .. 64, log2(x + 0.1) with a linear toe"),
    "acescct": _acescct(),
    "linear": Shaper("linear", 0.0, 1.0, doc="no shaper: input values 0 .. 1"),
}, extra=("auto",))


def register_shaper(shaper: Shaper) -> None:
    """Add (or replace) a named shaper.

    Examples
    --------
    >>> register_shaper(Shaper("demo", 0.0, 4.0)); SHAPERS.pop("demo").hi
    4.0
    """
    if not isinstance(shaper, Shaper):
        raise TypeError("expected a Shaper")
    SHAPERS[shaper.name] = shaper


def shaper_for(color, space, name: str = "auto") -> Shaper:
    """The shaper ``name``, or for ``auto`` ``log`` on scene-linear ``space`` and ``linear`` else.

    Examples
    --------
    >>> from trinodes.color.config import ColorContext
    >>> ctx = ColorContext.from_sources(env={})
    >>> shaper_for(ctx, "ACEScg").name, shaper_for(ctx, "ACEScct").name
    ('log', 'linear')
    """
    if name == "auto":
        name = "log" if color.is_linear(space) else "linear"
    return SHAPERS.require(name, "shaper")


# -- processors ------------------------------------------------------------------------------------

def _raw_config():
    # OCIO's processor cache can hand back the processor of another Lut3DTransform of the same size
    # (an identity LUT and a baked one collide in OCIO 2.6): baked transforms never use it.
    config = ocio.Config.CreateRaw()
    config.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    return config


def _processor(transform, flags):
    return _raw_config().getProcessor(transform).getOptimizedCPUProcessor(flags)


def _apply_exact(transform, rgb) -> np.ndarray:
    out = np.array(rgb, np.float32, order="C", copy=True)
    flat = out.reshape(-1, 3)
    _processor(transform, CPU_OPTIMIZATION).apply(ocio.PackedImageDesc(flat, flat.shape[0], 1, 3))
    return out


def preview_processor(transform):
    """CPU processor of a baked transform (OCIO defaults, processor cache off).

    Examples
    --------
    >>> proc = preview_processor(bake_lut(lambda x: 1.0 - x, SHAPERS["linear"], size=3))
    >>> proc.applyRGB([0.25, 0.5, 1.0])
    [0.75, 0.5, 0.0]
    """
    return _processor(transform, PREVIEW_OPTIMIZATION)


# -- baking ----------------------------------------------------------------------------------------

def lattice(size: int) -> np.ndarray:
    """Lattice coordinates ``(size**3, 3)`` in ``[0, 1]``, in OCIO's Lut3D order (blue fastest).

    Examples
    --------
    >>> lattice(2)[:3].tolist()
    [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]
    """
    g = np.linspace(0.0, 1.0, int(size), dtype=np.float32)
    r, gg, b = np.meshgrid(g, g, g, indexing="ij")
    return np.stack([r, gg, b], axis=-1).reshape(-1, 3)


def _decode(shaper: Shaper, coords) -> np.ndarray:
    inverse = ocio.GroupTransform([shaper.transform()], direction=ocio.TRANSFORM_DIR_INVERSE)
    return _apply_exact(inverse, coords)


def lut_transform(values, size: int):
    """A tetrahedral ``Lut3DTransform`` holding ``(size**3, 3)`` values in lattice order.

    Examples
    --------
    >>> lut_transform(lattice(3), 3).getGridSize()
    3
    """
    data = np.nan_to_num(np.asarray(values, np.float32)).reshape(-1)
    lut = ocio.Lut3DTransform()
    lut.setGridSize(int(size))
    lut.setData(np.ascontiguousarray(data))
    lut.setInterpolation(ocio.INTERP_TETRAHEDRAL)
    return lut


def bake_lut(evaluate, shaper: Shaper, size: int = DEFAULT_SIZE):
    """Bake ``evaluate((N, 3) float32) -> (N, 3)`` into ``GroupTransform([shaper, Lut3D])``.

    The lattice points are decoded through the exact inverse shaper, mapped by ``evaluate`` and
    stored unencoded. Non-finite results are stored as 0 (a NaN would spread to its neighbours).
    """
    if int(size) < 2:
        raise ValueError(f"size: a LUT needs at least 2 points per axis, got {size}")
    points = _decode(shaper, lattice(size))
    lut = lut_transform(np.asarray(evaluate(points), np.float32), size)
    transforms = [] if shaper.is_identity else [shaper.transform()]
    return ocio.GroupTransform(transforms + [lut])


def _node_image(executor, name, image, values):
    """One colour node on a lattice image, as the engine runs it on a strip (mix included)."""
    run = executor.plan.run(name)
    inputs = run.inputs(values, skip=("image",))
    inputs["image"] = image
    state = run.node.prepare(inputs, run.params, run.ctx)
    executor.note(run)
    return apply_color_node(run.node, image, inputs, run.params, run.ctx, state)


def bake_chain(executor, group, image_space: str, size: int = DEFAULT_SIZE, shaper="auto",
               values=None):
    """Bake a chain of colour nodes of ``executor``'s graph fed an image tagged ``image_space``.

    Parameters
    ----------
    executor
        A :class:`~trinodes.engine.execute.Executor` (node instances, parameters, contexts).
    group
        Node names, in chain order (each takes the previous one's image).
    image_space
        Colour space of the chain's input.
    size, shaper
        Lattice points per axis; a :data:`SHAPERS` name, ``"auto"`` or a :class:`Shaper`.
    values
        Outputs of the nodes feeding the chain's other inputs (structures), ``{name: outputs}``;
        default: the executor's current render values.

    Returns
    -------
    (ocio.GroupTransform, str, Shaper)
        The baked transform, the colour space of its output, the shaper used.

    Examples
    --------
    >>> from trinodes.engine.execute import Executor
    >>> from trinodes.engine.graph import Graph
    >>> g = Graph()
    >>> _ = g.add("src", "pattern", width=4, height=4)
    >>> _ = g.add("cct", "colorspace", inputs={"image": "src"}, to="ACEScct")
    >>> transform, space, shaper = bake_chain(Executor(g, g.check()), ["cct"], "ACEScg", 9, values={})
    >>> space, shaper.name
    ('ACEScct', 'log')
    """
    shaper = shaper if isinstance(shaper, Shaper) else shaper_for(executor.color, image_space,
                                                                  shaper)
    evaluate = chain_evaluator(executor, group, image_space, values)
    transform = bake_lut(evaluate, shaper, size)
    return transform, evaluate.output_space, shaper


def chain_evaluator(executor, group, image_space: str, values=None):
    """The exact chain as a function ``(N, 3) float32 -> (N, 3)`` of colours tagged ``image_space``.

    What :func:`bake_chain` samples on the lattice, and what ``trinodes bake`` measures a baked
    file against. After its first call the function's ``output_space`` attribute is the colour
    space of its results.

    Examples
    --------
    >>> from trinodes.engine.execute import Executor
    >>> from trinodes.engine.graph import Graph
    >>> g = Graph()
    >>> _ = g.add("src", "pattern", width=4, height=4)
    >>> _ = g.add("ev", "exposure", inputs={"image": "src"}, stops=1.0)
    >>> evaluate = chain_evaluator(Executor(g, g.check()), ["ev"], "ACEScg", values={})
    >>> evaluate(np.array([[0.1, 0.2, 0.3]], np.float32)).round(6).tolist(), evaluate.output_space
    ([[0.2, 0.4, 0.6]], 'ACEScg')
    """
    values = executor.values if values is None else values

    def evaluate(points):
        points = np.asarray(points, np.float32).reshape(-1, 3)
        n = len(points)
        width = max(1, min(n, 1024))        # rows of pixels, as kernels and OCIO split images
        padded = np.concatenate([points, np.repeat(points[-1:], -n % width, axis=0)])
        image = Image(np.ascontiguousarray(padded.reshape(-1, width, 3)), image_space)
        for name in group:
            image = _node_image(executor, name, image, values)
        evaluate.output_space = image.colorspace
        return image.rgb.reshape(-1, 3)[:n]

    evaluate.output_space = None
    return evaluate
