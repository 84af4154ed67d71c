"""
Names of hues
=============

Plain-language names for the vertices of a fitted structure (``"orange"``, ``"blue"``), so edits can
address triangles by name. Angles are METHOD.md hue angles (0° red, growing towards yellow).

Public API: :func:`hue_name`, :func:`vertex_names`, :data:`HUE_NAMES`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hue_name", "vertex_names", "HUE_NAMES"]

#: (centre angle in degrees, name), about the default axis of a Rec.709-like working space.
HUE_NAMES = (
    (0.0, "red"), (30.0, "orange"), (60.0, "yellow"), (90.0, "lime"), (120.0, "green"),
    (165.0, "teal"), (180.0, "cyan"), (210.0, "azure"), (240.0, "blue"), (270.0, "violet"),
    (300.0, "magenta"), (330.0, "pink"),
)


def hue_name(theta_deg: float) -> str:
    """The name of the nearest hue centre.

    Examples
    --------
    >>> hue_name(25.0), hue_name(-118.0), hue_name(359.0)
    ('orange', 'blue', 'red')
    """
    centres = np.array([c for c, _ in HUE_NAMES])
    d = np.abs((theta_deg - centres + 180.0) % 360.0 - 180.0)
    return HUE_NAMES[int(np.argmin(d))][1]


def vertex_names(angles_rad) -> list:
    """Unique names for vertex angles: repeated names get a number (``green``, ``green2``).

    Examples
    --------
    >>> vertex_names(np.radians([20.0, 118.0, 125.0]))
    ['orange', 'green', 'green2']
    """
    names, seen = [], {}
    for theta in np.degrees(np.asarray(angles_rad, dtype=float)):
        base = hue_name(float(theta))
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}{seen[base]}")
    return names
