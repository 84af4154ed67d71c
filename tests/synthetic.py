"""
Synthetic scenes for tests
==========================

Shaded spheres in linear RGB whose true triangular structure is known (METHOD.md, "Synthetic scenes
for tests"; the paper's Figure 2).

Public API: :func:`render_spheres`, :class:`Spheres`, :func:`srgb_to_linear`,
:func:`noisy_frame` (noisy content: the fit's benchmark and tests).

Under a uniform light ``c_l``, a sphere of diffuse colour ``c_d`` and specular colour ``c_s`` is
rendered with Blinn-Phong shading as ``c = c_l * (alpha c_d + beta c_s)`` with
``beta = ks (n.h)^shininess`` and ``alpha = (1 - beta) max(n.l, 0)``, so ``alpha, beta >= 0`` and
``alpha + beta <= 1``: every pixel lies in the closed triangle ``(black, c_d c_l, c_s c_l)`` and the
diffuse vertex is reached where the sphere faces the light outside the highlight.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["render_spheres", "Spheres", "srgb_to_linear", "noisy_frame"]


class Spheres(NamedTuple):
    """What :func:`render_spheres` returns (unpacks as ``image, vertices, white``)."""

    image: np.ndarray
    vertices: np.ndarray
    white: np.ndarray


def srgb_to_linear(encoded):
    """The sRGB EOTF (IEC 61966-2-1) on values in ``[0, 1]``, as float32.

    Examples
    --------
    >>> [round(float(x), 4) for x in srgb_to_linear(np.array([0.0, 0.5, 1.0]))]
    [0.0, 0.214, 1.0]
    """
    x = np.asarray(encoded, dtype=np.float64)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4).astype(np.float32)


def _normals(size):
    """Unit normals of a sphere filling a ``size x size`` tile, and its coverage mask."""
    coords = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    x, y = np.meshgrid(coords, -coords)
    z2 = 1.0 - x * x - y * y
    inside = z2 > 0.0
    n = np.stack([x, y, np.sqrt(np.clip(z2, 0.0, None))], axis=-1)
    return n, inside


def _shade(n, light_dir, shininess, ks):
    """Diffuse and specular factors ``alpha, beta`` per pixel (view along +z)."""
    towards = np.asarray(light_dir, dtype=np.float64)
    towards = towards / np.linalg.norm(towards)
    half = towards + np.array([0.0, 0.0, 1.0])
    half /= np.linalg.norm(half)
    beta = ks * np.clip(n @ half, 0.0, None) ** shininess
    alpha = (1.0 - beta) * np.clip(n @ towards, 0.0, None)
    return alpha, beta


def render_spheres(diffuse_colors, light=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0), size=64,
                   noise=0.0, seed=0, background=None, light_dir=(-0.4, 0.5, 1.0),
                   shininess=40.0, ks=0.6, return_labels=False):
    """Render one Blinn-Phong shaded sphere per diffuse colour, in a grid.

    Parameters
    ----------
    diffuse_colors : array_like, shape (k, 3)
        Diffuse colours ``c_d`` (linear RGB).
    light : array_like, shape (3,)
        Light colour ``c_l``.
    specular : array_like, shape (3,) or (k, 3), or None
        Specular colour ``c_s`` (None: no highlight; the axis white is then ``c_l``). With one
        per sphere, the returned white is that of the first.
    size : int
        Diameter of each sphere in pixels (its square tile).
    noise : float
        Standard deviation of additive Gaussian noise on every pixel (background included).
    seed : int
        Seed of the noise.
    background : array_like, shape (3,), or None
        Background colour (None: black).
    light_dir, shininess, ks
        Light direction (towards the light; view is +z), Blinn exponent, specular strength.
    return_labels : bool
        Also return an ``(H, W)`` int array: the sphere index of each pixel, -1 on the background.

    Returns
    -------
    image : ndarray, float32, shape (H, W, 3)
    vertices : ndarray, shape (k, 3)
        The true coloured vertices ``c_d * c_l``.
    white : ndarray, shape (3,)
        The true axis white ``c_s * c_l`` (``c_l`` without specular).
    labels : ndarray, shape (H, W)
        Only with ``return_labels``.

    Examples
    --------
    >>> img, verts, white = render_spheres([[0.8, 0.2, 0.1], [0.1, 0.3, 0.9]], size=16)
    >>> img.shape, img.dtype, verts.shape, white.tolist()
    ((16, 32, 3), dtype('float32'), (2, 3), [1.0, 1.0, 1.0])
    """
    cd = np.atleast_2d(np.asarray(diffuse_colors, dtype=np.float64))
    cl = np.asarray(light, dtype=np.float64).reshape(3)
    k = cd.shape[0]
    cs = (np.ones((k, 3)) if specular is None
          else np.broadcast_to(np.asarray(specular, dtype=np.float64), (k, 3)))
    ks_eff = 0.0 if specular is None else ks

    n, inside = _normals(size)
    alpha, beta = _shade(n, light_dir, shininess, ks_eff)
    cols = int(np.ceil(np.sqrt(k)))
    rows = int(np.ceil(k / cols))
    bg = np.zeros(3) if background is None else np.asarray(background, dtype=np.float64)
    image = np.broadcast_to(bg, (rows * size, cols * size, 3)).copy()
    labels = np.full((rows * size, cols * size), -1, dtype=np.int64)
    for i in range(k):  # one tile per sphere; the shading itself is vectorised
        y0, x0 = (i // cols) * size, (i % cols) * size
        tile = cl * (alpha[..., None] * cd[i] + beta[..., None] * cs[i])
        view = image[y0:y0 + size, x0:x0 + size]
        view[inside] = tile[inside]
        labels[y0:y0 + size, x0:x0 + size][inside] = i
    if noise > 0:
        image += np.random.default_rng(seed).normal(0.0, noise, image.shape)
    white = cl * (np.ones(3) if specular is None else cs[0])
    out = Spheres(image.astype(np.float32), cd * cl, white)
    return (*out, labels) if return_labels else out


def noisy_frame(width, height, seed):
    """Smooth sinusoidal colour fields times ``1 + 0.05 N(0, 1)`` per channel, clipped to [0, 1]."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    y /= height
    x /= width
    out = np.empty((height, width, 3), np.float32)
    for c in range(3):
        fx, fy, ph = rng.uniform(0.5, 3.0), rng.uniform(0.5, 3.0), rng.uniform(0, 2 * np.pi)
        out[..., c] = 0.5 + 0.4 * (np.sin(2 * np.pi * (fx * x + fy * y) + ph)
                                   * np.cos(2 * np.pi * fy * x - ph))
    out *= 1.0 + 0.05 * rng.standard_normal((height, width, 3), dtype=np.float32)
    return np.clip(out, 0.0, 1.0, out=out)
