"""
trinodes attributes in every file format
========================================

EXR and PNG keep any string attribute (``trinodes:ColorSpace``, ``trinodes:graph``...) as it is.
(PNG: as text, numbers too). TIFF, JPEG and DPX keep only their own fields, so :func:`carry`
packs every ``trinodes:*`` attribute into one field the format does keep, as a JSON object, and
:func:`unpack` unpacks it on reading:

- TIFF: the ``DocumentName`` tag;
- JPEG: the EXIF ``ImageHistory`` tag;
- DPX: the user-defined data section (identified by ``trinodes`` in its 32-byte user id), which
  OpenImageIO reads as ``dpx:UserData`` but does not write: :func:`add_dpx_user_data` puts it
  into the finished file.

Public API: :func:`carry`, :func:`unpack`, :func:`add_dpx_user_data`, :data:`CARRIERS`.

Examples
--------
>>> carry(".tif", {"trinodes:ColorSpace": "ACEScct", "Artist": "me"})
{'Artist': 'me', 'DocumentName': '{"trinodes:ColorSpace": "ACEScct"}'}
"""

from __future__ import annotations

import json
import os
import shutil
import struct

__all__ = ["CARRIERS", "add_dpx_user_data", "carry", "unpack"]

PREFIX = "trinodes:"

#: Format extension -> the attribute that holds the ``trinodes:*`` attributes as JSON.
CARRIERS = {".tif": "DocumentName", ".tiff": "DocumentName", ".jpg": "Exif:ImageHistory",
            ".jpeg": "Exif:ImageHistory", ".dpx": "dpx:UserData"}

_DPX_USER_ID = b"trinodes"
_DPX_HEADER = 2048          # generic + industry headers; the user data section follows
_DPX_ALIGN = 8192


#: Longest packed text a carrier holds (a JPEG APP1 segment is at most 64 KiB; DPX user data
#: at most 1 MiB); beyond it the graph is left out and ``trinodes:graphOmitted`` says so.
_LIMITS = {"Exif:ImageHistory": 60_000, "dpx:UserData": 1_000_000}


def _packed(attributes: dict, carrier=None) -> str:
    ours = {k: v for k, v in attributes.items() if k.startswith(PREFIX)}
    text = json.dumps(ours, sort_keys=True)
    limit = _LIMITS.get(carrier)
    if limit and len(text.encode("utf-8")) > limit and "trinodes:graph" in ours:
        size = len(str(ours.pop("trinodes:graph")).encode("utf-8"))
        ours["trinodes:graphOmitted"] = f"{size} bytes: more than this format's field holds"
        text = json.dumps(ours, sort_keys=True)
    return text


def carry(ext: str, attributes: dict) -> dict:
    """``attributes`` as the format ``ext`` stores them: for TIFF and JPEG the ``trinodes:*``
    ones moved into the carrier field; for DPX they are left out (see
    :func:`add_dpx_user_data`); other formats unchanged."""
    carrier = CARRIERS.get(ext.lower())
    if ext.lower() == ".png":  # PNG text chunks hold strings only
        return {k: str(v) if k.startswith(PREFIX) and not isinstance(v, str) else v
                for k, v in attributes.items()}
    if carrier is None:
        return dict(attributes)
    out = {k: v for k, v in attributes.items() if not k.startswith(PREFIX) and k != carrier}
    if carrier != "dpx:UserData" and any(k.startswith(PREFIX) for k in attributes):
        out[carrier] = _packed(attributes, carrier)
    return out


def unpack(spec) -> dict:
    """The ``trinodes:*`` attributes of a file's ``ImageSpec``, wherever the format keeps them."""
    found = {p.name: p.value for p in spec.extra_attribs if p.name.startswith(PREFIX)}
    for carrier in set(CARRIERS.values()):
        value = spec.getattribute(carrier)
        if value is None:
            continue
        if carrier == "dpx:UserData":
            data = bytes(bytearray(value))
            if not data.startswith(_DPX_USER_ID):
                continue
            value = data[32:].rstrip(b"\0").decode("utf-8", "replace")
        try:
            decoded = json.loads(value)
        except (TypeError, ValueError):
            continue
        if isinstance(decoded, dict):
            found.update({k: v for k, v in decoded.items() if str(k).startswith(PREFIX)})
    return found


def is_carrier(name: str) -> bool:
    """Whether an attribute name is a carrier (kept out of an image's metadata on reading)."""
    return name in CARRIERS.values()


def add_dpx_user_data(path, attributes: dict, file_name=None) -> None:
    """Write the ``trinodes:*`` attributes into the user-defined data section of the DPX file
    ``path`` (as OpenImageIO wrote it: no user data yet), moving the image data when the space
    before it is too small; offsets and the file size in the header follow. ``file_name``
    replaces the header's file name (OpenImageIO records the temporary file's)."""
    payload = _packed(attributes, "dpx:UserData").encode("utf-8")
    user = _DPX_USER_ID.ljust(32, b"\0") + payload + b"\0"
    with open(path, "rb") as fh:
        header = bytearray(fh.read(_DPX_HEADER))
    if file_name is not None:
        header[36:136] = os.fsencode(file_name)[:99].ljust(100, b"\0")
    order = ">" if header[:4] == b"SDPX" else "<"
    offset = struct.unpack_from(order + "I", header, 4)[0]
    size = os.path.getsize(path)
    shift = 0
    if _DPX_HEADER + len(user) > offset:
        need = _DPX_HEADER + len(user)
        shift = -(-need // _DPX_ALIGN) * _DPX_ALIGN - offset
    struct.pack_into(order + "I", header, 32, len(user))
    if shift:
        struct.pack_into(order + "I", header, 4, offset + shift)
        struct.pack_into(order + "I", header, 16, size + shift)
        elements = struct.unpack_from(order + "H", header, 770)[0]
        for i in range(min(elements, 8)):
            at = 780 + 72 * i + 28
            element_offset = struct.unpack_from(order + "I", header, at)[0]
            if element_offset not in (0, 0xFFFFFFFF):
                struct.pack_into(order + "I", header, at, element_offset + shift)
    if not shift:
        with open(path, "r+b") as fh:
            fh.write(header)
            fh.seek(_DPX_HEADER)
            fh.write(user)
        return
    moved = f"{path}.user"
    with open(path, "rb") as src, open(moved, "wb") as dst:
        dst.write(header)
        dst.write(user.ljust(offset + shift - _DPX_HEADER, b"\0"))
        src.seek(offset)
        shutil.copyfileobj(src, dst, 1 << 20)
    os.replace(moved, path)
