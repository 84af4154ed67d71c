"""
Synthetic scenes under two lights
=================================

Blinn-Phong spheres of several materials lit by point lights of different colours from different
sides, in linear RGB, each light rendered separately so that the true light weights are known
(docs/METHOD-lights.md, "Synthetic scenes for tests"). The single-light version, and the shading
conventions this one follows, are in ``synthetic.py``.

Public API: :func:`render_lit_spheres`, :class:`LitScene`, :func:`rotate_hue`,
:func:`unit_luminance`, :data:`REC709_LUMINANCE`, :data:`WARM`, :data:`COOL`, :data:`MATERIALS`.

Geometry: an orthographic camera looks down ``-z`` (view vector ``+z``); sphere ``i`` of radius 1
sits at the centre of its tile, tiles of ``size`` pixels are 2 world units wide and laid out in a
grid of ``cols`` columns in the plane ``z = 0``. Light ``j`` is a point at ``positions[j]`` (world
units, the grid's centre at the origin) with colour ``L_j`` (normalised to unit Rec.709
luminance) and intensity ``I_j``. At a surface point ``P`` with normal ``n``::

    E_j  = I_j max(n . l_j, 0) / |p_j - P|^2           (what a white Lambertian surface reflects)
    b_j  = ks (n . h_j)^shininess  where n . l_j > 0, else 0
    c_j  = (I_j / |p_j - P|^2) L_j * ((1 - b_j) max(n . l_j, 0) rho + b_j c_s)
    c    = sum_j c_j,   alpha_j = E_j / sum_k E_k     (0 where no light arrives)

with ``l_j`` the unit vector to the light and ``h_j`` the half vector of ``l_j`` and the view.
The diffuse part of ``c`` is exactly ``(sum_j E_j) rho * L(x)`` with ``L(x) = sum_j alpha_j L_j``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "COOL",
    "MATERIALS",
    "REC709_LUMINANCE",
    "WARM",
    "LitScene",
    "render_lit_spheres",
    "rotate_hue",
    "unit_luminance",
]

#: Rec.709 / sRGB relative luminance weights (the renderer's working space).
REC709_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])

#: A warm (tungsten-like) and a cool (sky-like) light, before normalisation (about 31° apart).
WARM = (1.0, 0.78, 0.52)
COOL = (0.62, 0.80, 1.0)

#: Diffuse reflectances of six materials, hues roughly 60° apart about the grey axis.
MATERIALS = np.array([
    [0.75, 0.22, 0.18],   # red
    [0.70, 0.62, 0.15],   # yellow
    [0.20, 0.62, 0.24],   # green
    [0.16, 0.55, 0.60],   # teal
    [0.22, 0.28, 0.78],   # blue
    [0.62, 0.22, 0.62],   # purple
])

#: Default light positions (world units; the grid of 3 x 2 tiles spans x in [-3, 3], y in [-2, 2]):
#: the warm light up and to the left, the cool one lower and to the right, both in front.
POSITIONS = ((-7.0, 3.0, 4.0), (7.0, -1.5, 4.5))


class LitScene(NamedTuple):
    """What :func:`render_lit_spheres` returns."""

    image: np.ndarray        #: (H, W, 3) float32, every light together (and noise)
    per_light: np.ndarray    #: (K, H, W, 3) float32, each light alone (no noise)
    irradiance: np.ndarray   #: (H, W, K) float64, ``E_j``
    weights: np.ndarray      #: (H, W, K) float64, ``alpha_j`` (0 where no light arrives)
    labels: np.ndarray       #: (H, W) int, material index, -1 on the background
    lights: np.ndarray       #: (K, 3) the light colours, unit luminance
    materials: np.ndarray    #: (M, 3) the diffuse reflectances rendered


def unit_luminance(colors, luminance_weights=REC709_LUMINANCE):
    """Colours scaled to luminance 1.

    Examples
    --------
    >>> unit_luminance([[2.0, 2.0, 2.0]]).round(6).tolist()
    [[1.0, 1.0, 1.0]]
    """
    c = np.atleast_2d(np.asarray(colors, dtype=np.float64))
    return c / (c @ np.asarray(luminance_weights, dtype=np.float64))[:, None]


def rotate_hue(rgb, degrees):
    """Rotate colours about the grey axis ``(1, 1, 1)`` by ``degrees``.

    The sense is that of ``edit_structure``'s ``rotate_deg`` about the default axis (positive turns
    red towards yellow); height along the axis and distance from it are kept.

    Examples
    --------
    >>> rotate_hue([1.0, 0.0, 0.0], 120).round(6).tolist()
    [0.0, 1.0, 0.0]
    """
    c = np.asarray(rgb, dtype=np.float64)
    a = np.ones(3) / np.sqrt(3.0)
    t = np.radians(degrees)
    along = (c @ a)[..., None] * a
    return c * np.cos(t) + np.cross(a, c) * np.sin(t) + along * (1.0 - np.cos(t))


def _geometry(n_materials, size, cols):
    """Per pixel: surface point, normal, material label (world units; tiles 2 units wide)."""
    rows = -(-n_materials // cols)
    h, w = rows * size, cols * size
    px = 2.0 / size
    x = (np.arange(w) + 0.5) * px - cols          # world x of pixel centres, grid centred at 0
    y = rows - (np.arange(h) + 0.5) * px          # world y, up
    X, Y = np.meshgrid(x, y)
    col = np.clip(((X + cols) / 2.0).astype(int), 0, cols - 1)
    row = np.clip(((rows - Y) / 2.0).astype(int), 0, rows - 1)
    cx, cy = 2.0 * col - cols + 1.0, rows - 2.0 * row - 1.0
    dx, dy = X - cx, Y - cy
    z2 = 1.0 - dx * dx - dy * dy
    index = row * cols + col
    labels = np.where((z2 > 0) & (index < n_materials), index, -1)
    nz = np.sqrt(np.clip(z2, 0.0, None))
    normal = np.stack([dx, dy, nz], axis=-1)
    point = np.stack([X, Y, nz], axis=-1)
    return point, normal, labels


def render_lit_spheres(materials=MATERIALS, lights=(WARM, COOL), positions=POSITIONS,
                       intensities=None, size=84, cols=3, specular=(1.0, 1.0, 1.0), ks=0.5,
                       shininess=40.0, noise=0.0, seed=0, edit=None):
    """Render one sphere per material under point lights of different colours.

    Parameters
    ----------
    materials : array_like, shape (M, 3)
        Diffuse reflectances ``rho``.
    lights : array_like, shape (K, 3)
        Light colours (normalised to unit Rec.709 luminance here).
    positions : array_like, shape (K, 3)
        Light positions, world units.
    intensities : array_like, shape (K,), optional
        ``I_j``; default: half of each light's distance squared to the grid centre, so both
        give irradiance about 0.5 there.
    size, cols
        Tile (sphere diameter) in pixels; tiles per row.
    specular, ks, shininess
        Specular colour ``c_s`` (None: no highlight), strength and Blinn exponent.
    noise, seed
        Standard deviation of additive Gaussian noise on ``image``, and its seed.
    edit : (int, array_like), optional
        ``(i, rho')``: render material ``i`` with reflectance ``rho'`` instead (the ground truth
        of an edit of that material; the noise is the same for the same seed).

    Returns
    -------
    LitScene

    Examples
    --------
    >>> s = render_lit_spheres(size=16)
    >>> s.image.shape, s.per_light.shape, s.weights.shape
    ((32, 48, 3), (2, 32, 48, 3), (32, 48, 2))
    >>> lit = s.irradiance.sum(-1) > 0
    >>> bool(np.allclose(s.weights[lit].sum(-1), 1.0))
    True
    """
    rho = np.array(materials, dtype=np.float64).reshape(-1, 3)
    if edit is not None:
        rho[edit[0]] = np.asarray(edit[1], dtype=np.float64)
    colors = unit_luminance(lights)
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    k = colors.shape[0]
    if intensities is None:
        intensities = 0.5 * (pos ** 2).sum(axis=1)
    intensities = np.broadcast_to(np.asarray(intensities, dtype=np.float64), (k,))
    point, normal, labels = _geometry(rho.shape[0], size, cols)
    on = labels >= 0
    albedo = np.where(on[..., None], rho[np.clip(labels, 0, None)], 0.0)
    cs = np.zeros(3) if specular is None else np.asarray(specular, dtype=np.float64)
    view = np.array([0.0, 0.0, 1.0])

    irradiance = np.zeros(labels.shape + (k,))
    per_light = np.zeros((k,) + labels.shape + (3,))
    for j in range(k):  # one pass per light; the shading itself is vectorised
        to_light = pos[j] - point
        dist2 = (to_light ** 2).sum(-1)
        towards = to_light / np.sqrt(dist2)[..., None]
        ndotl = np.clip((normal * towards).sum(-1), 0.0, None) * on
        half = towards + view
        half /= np.linalg.norm(half, axis=-1, keepdims=True)
        beta = ks * np.clip((normal * half).sum(-1), 0.0, None) ** shininess * (ndotl > 0)
        if specular is None:
            beta = np.zeros_like(beta)
        falloff = intensities[j] / dist2
        irradiance[..., j] = falloff * ndotl
        shade = (1.0 - beta)[..., None] * ndotl[..., None] * albedo + beta[..., None] * cs
        per_light[j] = falloff[..., None] * colors[j] * shade

    total = irradiance.sum(-1, keepdims=True)
    weights = np.divide(irradiance, total, out=np.zeros_like(irradiance), where=total > 0)
    image = per_light.sum(axis=0)
    if noise > 0:
        image = image + np.random.default_rng(seed).normal(0.0, noise, image.shape)
    return LitScene(image.astype(np.float32), per_light.astype(np.float32), irradiance, weights,
                    labels, colors, rho)
