"""
The editor's websocket messages
===============================

Text messages are JSON objects with a ``type``. Binary messages (images, LUTs, the point cloud)
are ``uint32 LE n | n bytes of JSON header | payload``, the header padded with spaces so that the
payload starts at a multiple of 8 bytes; the header's ``parts`` gives each payload part's
``offset`` and ``length`` in bytes (each part also starts at a multiple of 8).

Page to server: ``{"type": "edit", "seq", "edits", "filter", "gamut", "final"}`` (``final``: the
pointer is released or a value was typed: render exactly after the preview),
``{"type": "display", "display", "view"}``.

Server to page: ``init`` (text), ``source`` (the proxy, half float RGB), ``display`` (shader,
cloud positions float32 and colours uint8), ``lut`` (shader and texture values, the edited
structure), ``exact`` (the section rendered on the proxy, half float RGB), ``error`` (text).

Public API: :func:`pack`, :func:`unpack`, :func:`state_from`.

Examples
--------
>>> header, parts = unpack(pack({"type": "x"}, [b"abc", b"de"]))
>>> header["type"], parts
('x', [b'abc', b'de'])
"""

from __future__ import annotations

import json
import struct

from .session import EditState

__all__ = ["pack", "state_from", "unpack"]


def _pad(n: int) -> int:
    return (-n) % 8


def pack(header: dict, parts) -> bytes:
    """A binary message: ``header`` (JSON) and ``parts`` (bytes), each part 8-byte aligned."""
    layout, offset = [], 0
    for part in parts:
        layout.append({"offset": offset, "length": len(part)})
        offset += len(part) + _pad(len(part))
    text = json.dumps({**header, "parts": layout}).encode()
    text += b" " * _pad(4 + len(text))
    chunks = [struct.pack("<I", len(text)), text]
    for part in parts:
        chunks += [bytes(part), b"\0" * _pad(len(part))]
    return b"".join(chunks)


def unpack(data: bytes) -> tuple:
    """``(header, parts)`` of a message made by :func:`pack`."""
    (n,) = struct.unpack_from("<I", data, 0)
    header = json.loads(data[4:4 + n])
    base = 4 + n
    parts = [data[base + p["offset"]: base + p["offset"] + p["length"]] for p in header["parts"]]
    return header, parts


def state_from(message, current) -> EditState:
    """The :class:`~trinodes.editor.session.EditState` a page message asks for."""
    if not isinstance(message, dict):
        message = {}
    return EditState.from_message(message, current)
