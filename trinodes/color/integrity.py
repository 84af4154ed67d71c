"""
Cheap integrity checks of image files
=====================================

Checks that find a truncated file from a few bytes of it, without decoding pixels, for
``trinodes validate`` (a render finds every decode error anyway, through OpenImageIO):

- JPEG: the end-of-image marker after the last scan;
- PNG: the ``IEND`` chunk;
- EXR: every chunk offset inside the file, and the last chunk complete;
- TIFF: the first image's strips (or tiles) inside the file;
- DPX: the file size the header records.

Public API: :func:`truncation`.

Examples
--------
>>> import tempfile, os
>>> path = os.path.join(tempfile.mkdtemp(), "cut.png")
>>> with open(path, "wb") as fh:
...     _ = fh.write(b"\\x89PNG\\r\\n\\x1a\\n" + bytes(20))
>>> truncation(path)
'truncated PNG file (no IEND chunk)'
"""

from __future__ import annotations

import mmap
import os
import struct

__all__ = ["truncation"]

_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"
_EXR_MAGIC = b"\x76\x2f\x31\x01"
# scanlines per chunk by EXR compression id (none, rle, zips, zip, piz, pxr24, b44, b44a,
# dwaa, dwab, htj2k256, htj2k32)
_EXR_LINES = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256, 10: 256, 11: 32}


def _jpeg(data) -> str | None:
    last_scan = data.rfind(b"\xff\xda")
    if last_scan < 0 or data.find(b"\xff\xd9", last_scan) < 0:
        return "truncated JPEG file (no end-of-image marker)"
    return None


def _png(data) -> str | None:
    if data.rfind(_PNG_END, max(0, len(data) - 4096)) < 0:
        return "truncated PNG file (no IEND chunk)"
    return None


def _dpx(data) -> str | None:
    order = {b"SDPX": ">", b"XPDS": "<"}.get(bytes(data[:4]))
    if order is None or len(data) < 20:
        return None
    recorded = struct.unpack_from(order + "I", data, 16)[0]
    if recorded and len(data) < recorded:
        return f"truncated DPX file ({len(data)} of {recorded} bytes)"
    return None


def _exr_headers(data, multipart):
    """The headers of an EXR file (``{name: (type, bytes)}`` each) and where they end."""
    pos, headers = 8, []
    while True:
        header = {}
        while True:
            end = data.find(b"\0", pos)
            if end < 0:
                raise ValueError
            if end == pos:  # the empty name closing a header
                pos += 1
                break
            name = bytes(data[pos:end])
            type_end = data.find(b"\0", end + 1)
            size = struct.unpack_from("<i", data, type_end + 1)[0]
            start = type_end + 5
            if size < 0 or start + size > len(data):
                raise ValueError
            header[name] = (bytes(data[end + 1:type_end]), bytes(data[start:start + size]))
            pos = start + size
        headers.append(header)
        if not multipart or data[pos:pos + 1] == b"\0":
            return headers, pos + (1 if multipart else 0)


def _exr_chunks(header) -> int | None:
    if b"chunkCount" in header:
        return struct.unpack("<i", header[b"chunkCount"][1])[0]
    if b"tiles" in header:
        return None  # tiled single-part files: levels make the count long to derive; skipped
    _, y0, _, y1 = struct.unpack("<4i", header[b"dataWindow"][1])
    lines = _EXR_LINES.get(header[b"compression"][1][0], 1)
    return -(-(y1 - y0 + 1) // lines)


def _exr(data) -> str | None:
    if bytes(data[:4]) != _EXR_MAGIC:
        return None
    flags = struct.unpack_from("<I", data, 4)[0]
    multipart, deep = bool(flags & 0x1000), bool(flags & 0x800)
    try:
        headers, pos = _exr_headers(data, multipart)
        counts = [_exr_chunks(h) for h in headers]
    except (ValueError, KeyError, struct.error):
        return "truncated or corrupt EXR header"
    if None in counts or deep:
        return None
    total = sum(counts)
    if pos + 8 * total > len(data):
        return "truncated EXR file (offset table cut)"
    offsets = struct.unpack_from(f"<{total}Q", data, pos)
    if not offsets:
        return None
    last = max(offsets)
    if min(offsets) <= pos or last + 8 > len(data):
        return f"truncated EXR file (chunk at byte {last} of {len(data)})"
    tiled = flags & 0x200 or any(b"tiles" in h for h in headers)
    size_at = last + (4 if multipart else 0) + (16 if tiled else 4)
    if size_at + 4 > len(data) or size_at + 4 + struct.unpack_from(
            "<i", data, size_at)[0] > len(data):
        return f"truncated EXR file (last chunk ends past byte {len(data)})"
    return None


_TIFF_SIZES = {3: 2, 4: 4}  # SHORT, LONG
_TIFF_PAIRS = ((273, 279), (324, 325))  # (Strip|Tile)Offsets, (Strip|Tile)ByteCounts


def _tiff_values(data, order, entry):
    kind, count, inline = struct.unpack_from(order + "HII", data, entry + 2)
    size = _TIFF_SIZES.get(kind)
    if size is None:
        raise ValueError
    at = entry + 8 if size * count <= 4 else inline
    if at + size * count > len(data):
        raise ValueError
    return struct.unpack_from(order + ("H" if size == 2 else "I") * count, data, at)


def _tiff(data) -> str | None:
    order = {b"II*\0": "<", b"MM\0*": ">"}.get(bytes(data[:4]))
    if order is None:
        return None  # BigTIFF and others: no cheap check
    try:
        ifd = struct.unpack_from(order + "I", data, 4)[0]
        entries = struct.unpack_from(order + "H", data, ifd)[0]
        found = {}
        for i in range(entries):
            entry = ifd + 2 + 12 * i
            tag = struct.unpack_from(order + "H", data, entry)[0]
            if tag in (273, 279, 324, 325):
                found[tag] = _tiff_values(data, order, entry)
    except (ValueError, struct.error):
        return "truncated or corrupt TIFF header"
    for offsets, counts in _TIFF_PAIRS:
        if offsets in found and counts in found:
            end = max(o + c for o, c in zip(found[offsets], found[counts], strict=False))
            if end > len(data):
                return f"truncated TIFF file (image data ends at byte {end} of {len(data)})"
    return None


_CHECKS = {".tif": _tiff, ".tiff": _tiff, ".jpg": _jpeg, ".jpeg": _jpeg, ".png": _png, ".exr": _exr,
           ".dpx": _dpx}


def truncation(path) -> str | None:
    """What a cheap check finds wrong with the image file ``path`` (a truncated file), or
    ``None`` (nothing found, or no cheap check for its format)."""
    check = _CHECKS.get(os.path.splitext(os.fspath(path))[1].lower())
    if check is None:
        return None
    with open(path, "rb") as fh:
        if os.fstat(fh.fileno()).st_size == 0:
            return "empty file"
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            return check(data)
