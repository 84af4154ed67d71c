"""
Image input and output nodes
============================

``read`` brings a file into the graph's working space; ``write`` converts to the file's colour space
and writes it atomically, with the rendering graph in its metadata. Either path may be a frame
pattern (``plate.####.exr``, ``plate.%04d.exr``; :mod:`trinodes.frames`), expanded with
the render's frame.

Public API (ops): ``read``, ``write``.
"""

from __future__ import annotations

import json

from ..color.io import StripReader, StripWriter, check_output, probe_image, read_image
from ..engine import IMAGE, REQUIRED, Choice, ColorSpace, FilePath, Input, Node, Output, String, register
from ..errors import ImageIOError, Issue
from ..files import file_identity
from ..frames import frame_path

__all__ = ["Read", "Write", "frame_file"]


def frame_file(p, ctx) -> str:
    """The node's ``path`` resolved against the graph folder, its frame pattern expanded."""
    return frame_path(ctx.path(p.path), ctx.frame)


@register
class Read(Node):
    """Read an image file (EXR, TIFF, PNG, JPEG, DPX, ...) with OpenImageIO into the working space.

    ``colorspace: auto`` takes the file's ``oiio:ColorSpace`` metadata, else the config's file
    rules, else a default by format (8/16-bit integer files: sRGB; float files: the working space).
    Files with unassociated alpha (PNG, most TIFFs) are linearised unpremultiplied, then premultiplied.
    """

    op = "read"
    category = "io"
    outputs = (Output("image", IMAGE),)
    params = (
        FilePath("path", REQUIRED, must_exist=True,
                 doc="Image file; relative to the graph file's folder."),
        ColorSpace("colorspace", "auto", allow=("auto",), doc="Colour space of the file."),
        String("part", "", doc="Part (subimage) of a multi-part EXR: index or name."),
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
                                    part=self._part(p))}

    def stream_reader(self, p, ctx):
        return StripReader(frame_file(p, ctx), ctx.color, colorspace=p.colorspace,
                           part=self._part(p))


@register
class Write(Node):
    """Write an image file atomically (temporary file beside the target, then rename).

    Colour is converted from the image's tag to ``colorspace`` (default: the working space for
    half and float files, the config's sRGB space for 8/16-bit integer files). The
    file carries ``oiio:ColorSpace`` and the rendering graph as ``trinodes:graph`` metadata.
    """

    op = "write"
    category = "io"
    sink = True
    inputs = (Input("image", IMAGE),)
    outputs = ()
    params = (
        FilePath("path", REQUIRED, output=True,
                 doc="Output file; relative to the graph file's folder."),
        ColorSpace("colorspace", None, optional=True, doc="Colour space of the file (default: "
                   "the working space for half/float files, sRGB for integer files)."),
        Choice("bit_depth", "auto", choices=("auto", "uint8", "uint16", "half", "float"),
               doc="auto: uint8 for PNG/JPEG, uint16 for TIFF/DPX, half for EXR."),
        String("compression", "", doc="EXR/TIFF compression (e.g. zip, piz, dwaa:45, lzw)."),
    )

    def check(self, params, where, ctx):
        bit_depth = None if params["bit_depth"] == "auto" else params["bit_depth"]
        problems = check_output(params["path"], bit_depth, params["compression"] or None)
        return [Issue(f"{where}/params/{field}", message) for field, message in problems.items()]

    @staticmethod
    def _metadata(ctx) -> dict:
        metadata = {"trinodes:graph": json.dumps(ctx.graph.to_dict()) if ctx.graph else ""}
        if ctx.frame is not None:
            metadata["trinodes:frame"] = int(ctx.frame)
        return metadata

    def compute(self, inputs, p, ctx):
        image = inputs["image"]
        width, height = image.size
        with self.stream_writer(inputs, p, ctx, image, width, height) as writer:
            writer.write(image)
        return {}

    def stream_writer(self, inputs, p, ctx, first_strip, width, height):
        x, y = first_strip.data_window[:2]
        merged = dict(first_strip.metadata)
        merged.update(self._metadata(ctx))
        writer = StripWriter(frame_file(p, ctx), ctx.color, width, height, first_strip.channels,
                             p.colorspace, None if p.bit_depth == "auto" else p.bit_depth,
                             p.compression or None, merged, (x, y, width, height),
                             first_strip.display_window, first_strip.colorspace)
        return _Recorded(writer, ctx)


class _Recorded:
    """A strip writer that records its path in the render's list of written files on success."""

    def __init__(self, writer, ctx):
        self.writer, self.ctx = writer, ctx

    def __enter__(self):
        self.writer.__enter__()
        return self

    def write(self, strip):
        self.writer.write(strip)

    def __exit__(self, *exc):
        result = self.writer.__exit__(*exc)
        if exc[0] is None:
            self.ctx.written.append(self.writer.path)
        return result
