"""
Cylindrical frame of an illuminant axis
=======================================

The coordinates every part of the method works in (METHOD.md, "Cylindrical frame").

Public API: :class:`Frame`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Frame", "AXIS_EPS"]

#: Relative tolerance: a radius below ``AXIS_EPS * L`` counts as "on the axis".
AXIS_EPS = 1e-9


@dataclass(frozen=True)
class Frame:
    """Orthonormal cylindrical frame around the axis ``black -> white``.

    ``a`` points along the axis, ``u`` is the red primary with its axial part removed (green if
    that is degenerate), ``v = a x u``; hue angle 0 is red and grows red -> yellow -> green.

    Examples
    --------
    >>> f = Frame.from_axis((0, 0, 0), (1, 1, 1))
    >>> theta, r, h = f.to_cylindrical(np.array([[1.0, 1.0, 0.0]]))
    >>> round(float(np.degrees(theta[0])), 6)
    60.0
    """

    black: np.ndarray
    white: np.ndarray
    L: float
    a: np.ndarray
    u: np.ndarray
    v: np.ndarray

    @classmethod
    def from_axis(cls, black=(0.0, 0.0, 0.0), white=(1.0, 1.0, 1.0)) -> "Frame":
        b = np.asarray(black, dtype=np.float64).reshape(3)
        w = np.asarray(white, dtype=np.float64).reshape(3)
        L = float(np.linalg.norm(w - b))
        if not np.isfinite(L) or L <= 1e-12:
            raise ValueError("degenerate illuminant axis: black and white coincide")
        a = (w - b) / L
        u = None
        for primary in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
            q = primary - primary.dot(a) * a
            n = np.linalg.norm(q)
            if n > 1e-6:
                u = q / n
                break
        v = np.cross(a, u)
        return cls(b, w, L, a, u, v)

    @property
    def basis(self) -> np.ndarray:
        """3x3 matrix whose rows are ``u, v, a``: ``(c - b) @ basis.T`` gives ``(x, y, h)``."""
        return np.stack([self.u, self.v, self.a])

    def to_cylindrical(self, rgb: np.ndarray):
        """``(theta, r, h)`` arrays for ``rgb`` of shape ``(..., 3)`` (float64 math)."""
        d = np.asarray(rgb, dtype=np.float64) - self.black
        x = d @ self.u
        y = d @ self.v
        h = d @ self.a
        return np.arctan2(y, x), np.hypot(x, y), h

    def from_cylindrical(self, theta, r, h) -> np.ndarray:
        """RGB array ``(..., 3)`` from cylindrical coordinates."""
        theta, r, h = (np.asarray(x, dtype=np.float64) for x in (theta, r, h))
        return (self.black + h[..., None] * self.a
                + (r * np.cos(theta))[..., None] * self.u
                + (r * np.sin(theta))[..., None] * self.v)
