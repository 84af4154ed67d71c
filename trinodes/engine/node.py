"""
Node declarations
=================

One way to define a node, used by the built-in nodes and by plugins alike: a class with an ``op``
name, typed input and output ports, typed parameters and a docstring, and one method that computes.

Public API: :class:`Input`, :class:`Output`, :class:`Node`, :class:`ColorNode`,
:class:`RenderContext`, :class:`Known`.

A :class:`ColorNode` is a *point operator*: it maps unpremultiplied colour pixels ``(..., 3)`` to
new ones, and the engine does the rest (colour space of the input, alpha, extra channels, masks and
``mix``). Because it sees pixels only, the engine may run it on strips or tiles of an image.

Examples
--------
>>> import numpy as np
>>> from trinodes.engine.params import Float
>>> class Gain(ColorNode):
...     '''Multiply colour by a constant.'''
...     op = "example_gain"
...     params = (Float("gain", 1.0),)
...     def apply(self, rgb, p, inputs, ctx):
...         return rgb * np.float32(p.gain)
>>> [port.name for port in Gain.all_inputs()]
['image', 'mask']
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .kinds import IMAGE, MASK
from .params import Bool, Float, Params, String
from .pixels import run_color_node

__all__ = ["Input", "Output", "Node", "ColorNode", "RenderContext", "MASK_PARAMS", "Known"]


@dataclass(frozen=True)
class Input:
    """An input port: a name, a value kind, whether it may be left unconnected."""

    name: str
    kind: str = IMAGE
    optional: bool = False
    doc: str = ""


@dataclass(frozen=True)
class Output:
    """An output port: a name and a value kind."""

    name: str
    kind: str = IMAGE
    doc: str = ""


#: Parameters the engine adds to every node that turns an input image into an output image.
MASK_PARAMS = (
    String("mask_channel", "", doc="Channel of a mask image to use (default: A, else the first)."),
    Bool("invert_mask", False, doc="Use 1 - mask."),
    Float("mix", 1.0, min=0.0, max=1.0, doc="Blend of the result over the input."),
)
MASK_INPUT = Input("mask", MASK, optional=True,
                   doc="Where to apply the node (a mask, or an image's channel).")


@dataclass(frozen=True)
class Known:
    """What an input is known to be before any pixel is read (:meth:`Node.check_known`): the
    ``value`` (an image's channel names, a structure) and ``source``, the file it comes from."""

    value: object
    source: str


@dataclass
class RenderContext:
    """What a node sees while it computes: colour management, the graph folder, the node's name.

    ``written`` is the render's list of the files written so far (a sink appends what it wrote;
    the render's result holds the same list).
    """

    color: object  # trinodes.color.config.ColorContext
    base_dir: str = "."
    node: str = ""
    frame: int | None = None
    warnings: list = field(default_factory=list)
    graph: object = None
    written: list = field(default_factory=list)

    def warn(self, message: str) -> None:
        """Record a warning for this node (reported by the command line)."""
        self.warnings.append(f"/nodes/{self.node}: {message}")

    def path(self, value: str) -> str:
        """Resolve a relative path against the graph file's folder."""
        import os

        return value if os.path.isabs(value) else os.path.normpath(os.path.join(self.base_dir, value))


class Node:
    """Base class of every node.

    Subclasses set ``op``, ``inputs``, ``outputs``, ``params`` and a docstring, and implement
    :meth:`compute`. ``sink = True`` marks nodes that write something (renders compute what the sinks
    need). ``maskable`` adds the ``mask`` input and the mask parameters (the engine applies them).
    """

    op: str = ""
    inputs: tuple = ()
    outputs: tuple = (Output("image"),)
    params: tuple = ()
    sink: bool = False
    maskable: bool = False
    disk_cache: bool = False  # store outputs in a --cache folder (small, expensive results)
    category: str = "other"
    #: The image input whose channels (alpha and extra channels) the first output has, as they
    #: are, or None: the checks before any pixel is read (:meth:`check_known`) look through it.
    channels_from: str | None = None
    #: A function of no arguments that a render runs in a background thread as soon as its plan
    #: holds this node (once per process; see :func:`~trinodes.engine.execute.start_warm_ups`),
    #: to get ready what the node's first computation would wait for (numba, for the kernel
    #: nodes) while earlier nodes run. It only saves time: what it raises is ignored.
    warm_up = None

    # -- declaration ---------------------------------------------------------------------------
    @classmethod
    def all_inputs(cls) -> tuple:
        return tuple(cls.inputs) + ((MASK_INPUT,) if cls.maskable else ())

    @classmethod
    def all_params(cls) -> tuple:
        return tuple(cls.params) + (MASK_PARAMS if cls.maskable else ())

    @classmethod
    def input(cls, name):
        return next((p for p in cls.all_inputs() if p.name == name), None)

    @classmethod
    def output(cls, name):
        return next((p for p in cls.outputs if p.name == name), None)

    @classmethod
    def param(cls, name):
        return next((p for p in cls.all_params() if p.name == name), None)

    @classmethod
    def resolve(cls, values: dict) -> Params:
        """The node's parameters: its declared defaults, updated with ``values``.

        Examples
        --------
        >>> class Blur(Node):
        ...     params = (Float("size", 1.0), Float("gain", 2.0))
        >>> Blur.resolve({"size": 3.0}).values
        {'size': 3.0, 'gain': 2.0}
        """
        resolved = {p.name: p.default for p in cls.all_params()}
        resolved.update(values)
        return Params(resolved)

    @classmethod
    def describe(cls) -> dict:
        """A JSON-able description (``trinodes nodes --json``)."""
        return {
            "op": cls.op,
            "category": cls.category,
            "doc": (cls.__doc__ or "").strip(),
            "inputs": [{"name": p.name, "kind": p.kind, "optional": p.optional, "doc": p.doc}
                       for p in cls.all_inputs()],
            "outputs": [{"name": p.name, "kind": p.kind, "doc": p.doc} for p in cls.outputs],
            "params": [p.describe() for p in cls.all_params()],
        }

    # -- behaviour -----------------------------------------------------------------------------
    def check(self, params: dict, where: str, ctx) -> list:
        """Cross-parameter checks beyond each parameter's own type (issues, not exceptions)."""
        return []

    def check_files(self, params: dict, where: str, base_dir: str) -> list:
        """Checks of the node's existing input files beyond their existence (say, that an image
        file's header reads); run by ``trinodes validate`` and ``render``, not by every render."""
        return []

    def check_known(self, params: dict, where: str, known: dict) -> list:
        """Checks against what the node's inputs are known to be before any pixel is read:
        ``{port: Known}`` (only the ports known): an image's channel names (from the header of
        the file it comes from), a structure read from a file (:meth:`known_output`); run with
        :meth:`check_files` by ``trinodes validate`` and ``render``."""
        return []

    def known_output(self, p, ctx, known: dict):
        """What the node's first output is known to be before any pixel is read, from a small
        file it reads or from its inputs' ``known`` values (``{port: value}``), or ``None``.
        Image sources need not: their channels come from :meth:`probe`."""
        return None

    def probe(self, p, ctx):
        """The header of the file a source reads, without its pixels: ``(width, height,
        channels)`` (the channel names of the image it gives), or ``None`` for a node that reads
        no image file. Called at most once a
        render, while planning (file checks, the streaming decision); raises
        :class:`~trinodes.errors.TrinodesError` when the file is missing or does not read."""
        return None

    def key_extra(self, params, ctx) -> str:
        """Extra content-key material (a read node adds its file's size and time)."""
        return ""

    def compute(self, inputs: dict, p, ctx: RenderContext) -> dict:
        """Compute the outputs ``{port: value}`` from the inputs ``{port: value}``."""
        raise NotImplementedError

    # -- strip streaming (optional; see trinodes.engine.stream) --------------------------------
    def stream_reader(self, p, ctx):
        """A source's strip reader: a context manager with ``width``, ``height`` and
        ``read(row, rows) -> Image``, or ``None`` when this node cannot stream."""
        return None

    def stream_writer(self, inputs: dict, p, ctx, first_strip, width: int, height: int):
        """A sink's strip writer: a context manager with ``write(strip)`` taking strips in order."""
        return None

    def stream_accumulator(self, inputs: dict, p, ctx):
        """An object with ``add(strip, row)`` and ``finish() -> outputs`` for a node that needs to
        see every pixel of its ``image`` input once, but not all at the same time."""
        return None


class ColorNode(Node):
    """A point operator on colour: implement :meth:`apply` on unpremultiplied ``(..., 3)`` pixels.

    ``working_space`` (class attribute) makes the engine convert a differently tagged input to the
    graph's working space first (the structure nodes need linear values). :meth:`output_space` says
    what the output is tagged (by default, what the pixels were in when :meth:`apply` saw them).
    """

    inputs = (Input("image", IMAGE),)
    outputs = (Output("image", IMAGE),)
    maskable = True
    working_space = False
    category = "colour"
    channels_from = "image"

    @classmethod
    def all_params(cls) -> tuple:
        premult = Bool("premult", True, doc="Unpremultiply before and premultiply after, "
                                            "when the image has alpha.")
        return tuple(cls.params) + (premult,) + MASK_PARAMS

    def input_space(self, p, ctx, image_space: str) -> str:
        return ctx.color.working_space if self.working_space else image_space

    def output_space(self, p, ctx, input_space: str) -> str:
        return input_space

    def transform(self, inputs: dict, p, ctx):
        """The OCIO transform this node applies, if it is one (``None`` otherwise).

        A node that returns a transform needs no :meth:`apply`: the engine applies it through a
        cached CPU processor, and may fuse a chain of such nodes into a single processor.
        ``inputs["image"]`` may be a strip of the image; only its tag and channels are meaningful.
        """
        return None

    def prepare(self, inputs: dict, p, ctx):
        """Per-render state computed once from parameters and non-image inputs (e.g. a processor)."""
        transform = self.transform(inputs, p, ctx)
        return None if transform is None else ctx.color.transform_processor(transform)

    def is_identity(self, state) -> bool:
        """Whether the prepared node leaves every pixel as it is; the engine then passes its input
        on bit for bit (no alpha round trip). True for a transform OCIO finds to be a no-op."""
        return state is not None and hasattr(state, "isNoOp") and state.isNoOp()

    def apply(self, rgb: np.ndarray, p, inputs: dict, ctx, state=None) -> np.ndarray:
        """Map unpremultiplied colour ``(..., 3)`` to new colour; by default, apply the processor
        :meth:`prepare` made from :meth:`transform`.

        Return a new array: ``rgb`` may be a view of an image the cache and other nodes share, so
        it must never be changed in place (``rgb *= g`` would change them all)."""
        if state is None:
            raise NotImplementedError(f"{type(self).__name__} defines neither apply nor transform")
        return ctx.color.apply(state, rgb)

    def compute(self, inputs, p, ctx):
        return {"image": run_color_node(self, inputs, p, ctx)}
