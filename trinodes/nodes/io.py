"""
Image input and output nodes
============================

``read`` brings a file into the graph's working space; ``write`` converts to the file's colour space
and writes it atomically, with the render's provenance in its metadata
(:mod:`trinodes.color.provenance`). Either path may be a frame pattern (``plate.####.exr``,
``plate.%04d.exr``; :mod:`trinodes.frames`), expanded with the render's frame.

Public API (ops): ``read``, ``write``.
"""

from __future__ import annotations

import dataclasses
import os

from ..color.image import Mask
from ..color.io import FORMATS, StripReader, StripWriter, check_output, probe_image, read_image
from ..color.provenance import provenance
from ..engine import (
    IMAGE,
    MASK,
    REQUIRED,
    Choice,
    ColorSpace,
    FilePath,
    Input,
    JSONValue,
    Node,
    Output,
    String,
    register,
)
from ..engine.pixels import premultiply, unpremultiply
from ..errors import ImageIOError, Issue, NodeError
from ..files import file_identity
from ..frames import frame_path
from .display import display_view_problems

__all__ = ["Read", "Write", "frame_file", "extra_channels"]


def frame_file(p, ctx) -> str:
    """The node's ``path`` resolved against the graph folder, its frame pattern expanded."""
    return frame_path(ctx.path(p.path), ctx.frame)


@register
class Read(Node):
    """Read an image file (EXR, TIFF, PNG, JPEG, DPX, ...) with OpenImageIO into the working space.

    ``colorspace: auto`` takes the file's ``trinodes:ColorSpace`` (what trinodes wrote), else its
    ``oiio:ColorSpace``, else the config's file rules, else a default by format (8/16-bit integer
    files: sRGB; float files: the working space); a warning says which tag won when they disagree.
    Files with unassociated alpha (PNG, most TIFFs) are linearised unpremultiplied, then
    premultiplied. A truncated or corrupt file is an error naming it. Pixels with a NaN or
    infinite colour or alpha value are counted (one warning) and, with ``nonfinite: keep``, passed
    on as they are (the structure nodes leave them unchanged); ``black`` sets those values to 0
    (``oiiotool --fixnan black``), ``error`` refuses the file.
    """

    op = "read"
    category = "io"
    outputs = (Output("image", IMAGE),)
    params = (
        FilePath("path", REQUIRED, must_exist=True,
                 doc="Image file; relative to the graph file's folder."),
        ColorSpace("colorspace", "auto", allow=("auto",), doc="Colour space of the file."),
        String("part", "", doc="Part (subimage) of a multi-part EXR: index or name."),
        Choice("nonfinite", "keep", choices=("keep", "black", "error"),
               doc="NaN and infinite pixels: keep them, set them to 0, or refuse the file."),
    )

    def key_extra(self, p, ctx):
        try:
            return file_identity(frame_file(p, ctx))
        except ImageIOError:  # a pattern without a frame: compute reports it, with the node
            return f"{p.path}|no frame"

    @staticmethod
    def _part(p):
        return int(p.part) if p.part.isdigit() else (p.part or None)

    def probe(self, p, ctx):
        return probe_image(frame_file(p, ctx), self._part(p))

    def compute(self, inputs, p, ctx):
        return {"image": read_image(frame_file(p, ctx), ctx.color, colorspace=p.colorspace,
                                    part=self._part(p), nonfinite=p.nonfinite, warn=ctx.warn)}

    def stream_reader(self, p, ctx):
        return StripReader(frame_file(p, ctx), ctx.color, colorspace=p.colorspace,
                           part=self._part(p), nonfinite=p.nonfinite, warn=ctx.warn)


def _names_issues(value, where):
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        return [Issue(where, 'expected a list of channel or layer names, e.g. ["P", "N.x"]')]
    return []


def _depth(value):
    return None if value == "auto" else value


_DEPTHS = ("auto", "uint8", "uint16", "half", "float")


def extra_channels(channels) -> tuple:
    """The channels of an image beyond its colour (the first three) and alpha (``A``).

    Examples
    --------
    >>> extra_channels(("R", "G", "B", "A", "Z", "N.x"))
    ('Z', 'N.x')
    """
    return tuple(c for c in channels[3:] if c != "A")


def _lost_channels(path, channels) -> str | None:
    """What a file ``path`` would lose of the image's ``channels`` (a format without extra
    channels: PNG, JPEG, DPX), or None."""
    fmt = FORMATS.get(os.path.splitext(path)[1].lower())
    extras = extra_channels(channels)
    if fmt is None or fmt.extra_channels or not extras:
        return None
    kept = "R, G, B" + (", A" if fmt.alpha else "")
    return (f"{path!r}: {fmt.name} holds only {kept}: channels {', '.join(extras)} would be "
            "lost; write EXR or TIFF, or set extra_channels: drop")


@register
class Write(Node):
    """Write an image file atomically (temporary file beside the target, then rename).

    Colour is converted from the image's tag to ``colorspace`` (default: the working space for
    half and float files, the config's sRGB space for 8/16-bit integer files, the tag itself for a
    display-referred image such as a ``display`` node's), or, with ``display`` and/or ``view``,
    through that display and view of the config (OCIO's ``DisplayViewTransform``, the view's looks
    included, as ``oiiotool --ociodisplay``) for review media. Every channel
    keeps the pixel type it was read with (``bit_depth: auto``; EXR per channel); ``bit_depth``
    sets the colour and alpha channels, ``aov_bit_depth`` the other channels of an EXR. Data
    channels (``Z``, ``id*``, ``crypto*`` and ``data_channels``) are never converted or rounded.
    An image read from one part of a multi-part EXR gets the file's other parts copied through
    bit for bit (``other_parts: keep``). Channels beyond colour and alpha (AOVs, ``Z``, data)
    are kept (``extra_channels: keep``): an error, before any pixel is read where the headers
    tell, for PNG, JPEG and DPX, which cannot hold them; ``drop`` writes colour and alpha only.
    A mask is written as a one-channel data file
    (``channel_name``). Every file records its colour space (``oiio:ColorSpace`` where the format
    holds it, ``trinodes:ColorSpace`` always) and the render's provenance: the OCIO config
    resolved, working space, context variables, versions, the graph and the frame, with
    ``DateTime`` (``$SOURCE_DATE_EPOCH`` when set) and ``Software``.
    """

    op = "write"
    category = "io"
    sink = True
    inputs = (Input("image", MASK, doc="An image, or a mask (written as a one-channel file)."),)
    outputs = ()
    params = (
        FilePath("path", REQUIRED, output=True,
                 doc="Output file; relative to the graph file's folder."),
        ColorSpace("colorspace", None, optional=True, doc="Colour space of the file (default: "
                   "the working space for half/float files, sRGB for integer files)."),
        Choice("bit_depth", "auto", choices=_DEPTHS,
               doc="Colour and alpha; auto: as read, else uint8 for PNG/JPEG, uint16 for "
                   "TIFF/DPX, half for EXR."),
        String("compression", "", doc="EXR/TIFF compression (e.g. zip, piz, dwaa:45, lzw)."),
        Choice("aov_bit_depth", "auto", choices=_DEPTHS,
               doc="Extra (non-data) channels of an EXR; auto: as read, else bit_depth."),
        JSONValue("data_channels", [], validator=_names_issues,
                  doc="More channels (or layers) never converted or rounded, beside Z, id* and "
                      "crypto*."),
        Choice("other_parts", "keep", choices=("keep", "drop"),
               doc="The other parts of the multi-part EXR the image was read from."),
        Choice("extra_channels", "keep", choices=("keep", "drop"),
               doc="Channels beyond colour and alpha: keep them (PNG, JPEG and DPX cannot: an "
                   "error), or drop them (write colour and alpha only)."),
        String("channel_name", "Y", doc="Channel of the file when a mask is written."),
        String("display", "", doc="Write through this display of the config (its default view "
               "unless view is given); excludes colorspace."),
        String("view", "", doc="Write through this view (of display, or of the config's default "
               "display); excludes colorspace."),
    )

    def check(self, params, where, ctx):
        problems = check_output(params["path"], _depth(params["bit_depth"]),
                                params["compression"] or None)
        aov = check_output(params["path"], _depth(params["aov_bit_depth"])).get("bit_depth")
        if aov:
            problems["aov_bit_depth"] = aov
        if not params["channel_name"]:
            problems["channel_name"] = "expected a channel name"
        problems.update(_display_problems(params, ctx))
        return [Issue(f"{where}/params/{field}", message) for field, message in problems.items()]

    def check_known(self, params, where, known):
        image = known.get("image")
        if params["extra_channels"] != "keep" or image is None:
            return []
        lost = _lost_channels(params["path"], image.value)
        return [] if lost is None else [Issue(f"{where}/params/path", f"{lost} (image from "
                                                                       f"'{image.source}')")]

    @staticmethod
    def _metadata(ctx, image) -> dict:
        metadata = {k: v for k, v in image.metadata.items() if not k.startswith("trinodes:")}
        metadata.update(provenance(ctx.color, ctx.graph.to_dict() if ctx.graph else None,
                                   ctx.frame))
        return metadata

    def compute(self, inputs, p, ctx):
        image = inputs["image"]
        if isinstance(image, Mask):
            return self._write_mask(image, p, ctx)
        width, height = image.size
        with self.stream_writer(inputs, p, ctx, image, width, height) as writer:
            writer.write(image)
        return {}

    def _write_mask(self, mask, p, ctx):
        width, height = mask.size
        metadata = provenance(ctx.color, ctx.graph.to_dict() if ctx.graph else None, ctx.frame)
        writer = StripWriter(frame_file(p, ctx), ctx.color, width, height, (p.channel_name,),
                             None, _depth(p.bit_depth), p.compression or None, metadata)
        with _Recorded(writer, ctx) as recorded:
            recorded.write(mask)
        return {}

    def stream_writer(self, inputs, p, ctx, first_strip, width, height):
        channels = first_strip.channels
        if p.extra_channels == "drop":
            channels = tuple(c for c in channels if c not in extra_channels(channels))
        elif (lost := _lost_channels(p.path, channels)) is not None:
            raise NodeError(ctx.node, lost, field="path")        # never lost silently
        x, y = first_strip.data_window[:2]
        colorspace, source, to_display = p.colorspace, first_strip.colorspace, None
        if p.display or p.view:
            colorspace = source = ctx.color.display_space(p.display or None, p.view or None)
            to_display = ctx.color.display_processor(first_strip.colorspace, p.display or None,
                                                     p.view or None)
        writer = StripWriter(frame_file(p, ctx), ctx.color, width, height, channels,
                             colorspace, _depth(p.bit_depth), p.compression or None,
                             self._metadata(ctx, first_strip), (x, y, width, height),
                             first_strip.display_window, source,
                             _depth(p.aov_bit_depth), tuple(p.data_channels),
                             first_strip.origin, p.other_parts, ctx.warn)
        return _Recorded(writer, ctx, to_display, source,
                         None if channels == first_strip.channels else channels)


def _display_problems(params, ctx) -> dict:
    """``display``/``view`` against ``colorspace`` and the config's displays: ``{field: text}``."""
    if not (params["display"] or params["view"]):
        return {}
    if params["colorspace"]:
        return {"colorspace": "colorspace and display/view exclude each other: the file is "
                              "either in a colour space or through a display and view"}
    return display_view_problems(params, ctx)


class _Recorded:
    """A strip writer that records its path in the render's list of written files on success;
    with ``to_display`` (a display/view processor), the strips go through it first; with
    ``channels``, only those channels of each strip are written."""

    def __init__(self, writer, ctx, to_display=None, display_space=None, channels=None):
        self.writer, self.ctx = writer, ctx
        self.to_display, self.display_space = to_display, display_space
        self.channels = channels

    def __enter__(self):
        self.writer.__enter__()
        return self

    def write(self, strip):
        if self.channels is not None:
            keep = [strip.channels.index(c) for c in self.channels]
            strip = dataclasses.replace(strip, pixels=strip.pixels[..., keep],
                                        channels=self.channels)
        if self.to_display is not None:
            rgb = self.ctx.color.apply(self.to_display, unpremultiply(strip.rgb, strip.alpha)
                                       if strip.alpha is not None else strip.rgb)
            rgb = rgb if strip.alpha is None else premultiply(rgb, strip.alpha)
            strip = strip.with_rgb(rgb, self.display_space)
        self.writer.write(strip)

    def __exit__(self, *exc):
        result = self.writer.__exit__(*exc)
        if exc[0] is None:
            self.ctx.written.append(self.writer.path)
        return result
