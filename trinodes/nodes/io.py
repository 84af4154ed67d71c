"""
Image input and output nodes
============================

``read`` brings a file into the graph's working space; ``write`` converts to the file's colour space
and writes it atomically, with the rendering graph in its metadata.

Public API (ops): ``read``, ``write``.
"""

from __future__ import annotations

import json
import os

from ..engine import IMAGE, REQUIRED, Choice, ColorSpace, FilePath, Input, Node, Output, String, register

__all__ = ["Read", "Write"]


def file_identity(path: str) -> str:
    """Size and modification time of a file, so an edited input is never served from a cache."""
    try:
        st = os.stat(path)
    except OSError:
        return f"{path}|missing"
    return f"{os.path.abspath(path)}|{st.st_size}|{st.st_mtime_ns}"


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
        FilePath("path", REQUIRED, doc="Image file; relative to the graph file's folder."),
        ColorSpace("colorspace", "auto", allow=("auto",), doc="Colour space of the file."),
        String("part", "", doc="Part (subimage) of a multi-part EXR: index or name."),
    )

    def key_extra(self, p, ctx):
        return file_identity(ctx.path(p.path))

    def compute(self, inputs, p, ctx):
        from ..color.io import read_image

        part = p.part if p.part else None
        if part is not None and part.isdigit():
            part = int(part)
        return {"image": read_image(ctx.path(p.path), ctx.color, colorspace=p.colorspace, part=part)}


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
        FilePath("path", REQUIRED, doc="Output file; relative to the graph file's folder."),
        ColorSpace("colorspace", None, optional=True, doc="Colour space of the file (default: "
                   "the working space for half/float files, sRGB for integer files)."),
        Choice("bit_depth", "auto", choices=("auto", "uint8", "uint16", "half", "float"),
               doc="auto: uint8 for PNG/JPEG, uint16 for TIFF/DPX, half for EXR."),
        String("compression", "", doc="EXR/TIFF compression (e.g. zip, piz, dwaa:45, lzw)."),
    )

    def compute(self, inputs, p, ctx):
        from ..color.io import write_image

        path = ctx.path(p.path)
        metadata = {"trinodes:graph": json.dumps(ctx.graph.to_dict()) if ctx.graph else ""}
        if ctx.frame is not None:
            metadata["trinodes:frame"] = int(ctx.frame)
        write_image(inputs["image"], path, ctx.color, colorspace=p.colorspace,
                    bit_depth=None if p.bit_depth == "auto" else p.bit_depth,
                    compression=p.compression or None, metadata=metadata)
        ctx.written.append(path)
        return {}
