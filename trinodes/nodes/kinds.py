"""
Value kinds of the built-in nodes
=================================

The kinds the engine does not know by itself, registered with it: :data:`STRUCTURE`, a
:class:`~trinodes.method.structure.Structure`, kept in a disk cache as its JSON dictionary, and
:data:`LIGHTS`, a :class:`~trinodes.method.lights.Lights` (the light colours of an illuminant
mixture), kept as its ``trinodes_lights`` dictionary with the luminance weights it was
normalised by (so a value read back from the cache is the value stored, bit for bit).

Public API: :data:`STRUCTURE`, :data:`LIGHTS`.

Examples
--------
>>> from trinodes.engine.kinds import kind_of
>>> from trinodes.method.structure import Structure
>>> kind_of(Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.3, 0.1]])) == STRUCTURE
True
"""

from __future__ import annotations

from ..engine.kinds import register_kind
from ..method.lights import Lights
from ..method.structure import Structure

__all__ = ["LIGHTS", "STRUCTURE"]

STRUCTURE = register_kind("structure", Structure, encode=Structure.to_dict,
                          decode=Structure.from_dict)


def _encode_lights(lights: Lights) -> dict:
    return {"lights": lights.to_dict(), "luminance_weights": lights.luminance_weights.tolist()}


def _decode_lights(d: dict) -> Lights:
    return Lights.from_dict(d["lights"], d["luminance_weights"])


LIGHTS = register_kind("lights", Lights, encode=_encode_lights, decode=_decode_lights)
