"""
The editor's websocket messages
===============================

Every message is a JSON object with a ``type``. Payloads (the proxy and exact images as half
float RGB, rows top first; LUT and display textures as float32; cloud positions float32 and
colours uint8) are not sent on the websocket: a message gives their ``url`` (``/api/image/...``)
and the page fetches them by HTTP.

Page to server: ``{"type": "edit", "seq", "edits", "filter", "gamut", "final"}`` (``final``: the
pointer is released or a value was typed: render exactly after the preview),
``{"type": "display", "display", "view"}``.

Server to page: ``init`` (the session's info and state), ``source`` and ``exact`` (``url``,
``width``, ``height``), ``lights`` (graphs with a ``fit_illuminants`` node, once: the
``lights`` ``[[r, g, b], ...]``, the ``node`` and the ``url``, ``width``, ``height`` of the
8-bit grey thumbnail of the first light's weight), ``display`` (shader, ``urls`` of its textures
and of the cloud, ``light_colors``: the lights' swatches through the view, or null),
``lut`` (``seq``, shader and ``url`` of its textures, the edited ``structure`` and its vertices'
display colours), ``error`` (``seq``, ``message``).

Public API: :func:`state_from`.

Examples
--------
>>> state_from({"edits": [{"triangle": 0, "rotate_deg": 5}]}, EditState()).edits
[{'triangle': 0, 'rotate_deg': 5}]
"""

from __future__ import annotations

from .session import EditState

__all__ = ["state_from"]


def state_from(message, current) -> EditState:
    """The :class:`~trinodes.editor.session.EditState` a page message asks for."""
    if not isinstance(message, dict):
        message = {}
    return EditState.from_message(message, current)
