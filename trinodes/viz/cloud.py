"""
Point-cloud views
=================

An image's colours as a point cloud in the linear working space, each point drawn in its own
display colour, seen looking down the illuminant axis and from the side, with the axis and every
triangle of a structure drawn and labelled with its hue (``"orange 37.2°"``). With a target
structure, source and target are drawn side by side, the target's cloud being the source's
recolored (METHOD.md, "Recoloring").

Public API: :func:`plot_cloud`, :func:`cloud_points`, :func:`sample_indices`,
:func:`default_display`, :data:`VIEWS` (of :class:`View`), :data:`DEFAULT_MAX_POINTS`,
:data:`DEFAULT_SIZE`, :data:`DEFAULT_SIZE_TARGET`.

Pure functions on arrays: colour management is the caller's (see :mod:`trinodes.viz.images`,
which passes a display-processor function as ``display_rgb``). matplotlib is imported when a
picture is drawn, never on import.

Views
-----
Coordinates are those of the structure's cylindrical frame (METHOD.md, "Cylindrical frame"):

- ``top``: looking down the illuminant axis from white towards black; ``x = (c - b)·u`` (hue 0°,
  red, to the right), ``y = (c - b)·v`` (hue 90° up), so hue angles read counter-clockwise and
  each triangle shows as a spoke from the axis to its vertex.
- ``side``: looking along ``v``; ``x = (c - b)·u``, ``y = h`` (black at the bottom, white at the
  top), so triangles show as filled polygons.

Both views keep true proportions (equal aspect). Brighter points (top) and nearer points (side)
are drawn last. Axis limits cover the 0.1-99.9 % range of the points and the whole structure, so
a few extreme HDR values do not shrink the picture.

Examples
--------
>>> rgb = np.random.default_rng(0).random((64, 64, 3))
>>> pixels = plot_cloud(rgb, size=(480, 240), max_points=2000)
>>> pixels.shape, pixels.dtype
((240, 480, 3), dtype('uint8'))
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import StructureError
from ..method.frame import Frame
from ..method.names import vertex_names
from .figure import DPI, figure_pixels, new_figure, write_png

__all__ = ["plot_cloud", "cloud_points", "sample_indices", "default_display", "VIEWS", "View",
           "DEFAULT_MAX_POINTS", "DEFAULT_SIZE", "DEFAULT_SIZE_TARGET"]

#: Points drawn per panel at most: enough to see the cloud's shape, few enough to stay fast.
DEFAULT_MAX_POINTS = 60_000

#: Default picture size (width, height) in pixels: the views side by side.
DEFAULT_SIZE = (1600, 800)
#: Default picture size with a target: a 2x2 grid (views in rows, source and target in columns).
DEFAULT_SIZE_TARGET = (1600, 1500)

_BACKGROUND_RGB = (110, 110, 110)  # neutral mid grey: dark and bright colours both stand out
_GRID = (0.85, 0.85, 0.85, 0.35)
_FIGURE = "#f4f4f4"
_PERCENTILES = (0.1, 99.9)


# --------------------------------------------------------------------------------------------
# points


def default_display(rgb) -> np.ndarray:
    """A colour-management-free stand-in for a display transform: clip to [0, 1], gamma 1/2.2.

    Examples
    --------
    >>> default_display(np.array([[0.0, 0.2176, 2.0]])).round(3).tolist()
    [[0.0, 0.5, 1.0]]
    """
    return np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0) ** (1.0 / 2.2)


def sample_indices(valid, max_points=DEFAULT_MAX_POINTS, seed=0) -> np.ndarray:
    """Indices of at most ``max_points`` of the ``True`` entries of ``valid``, sorted.

    Deterministic: the same mask, ``max_points`` and ``seed`` give the same indices. Every valid
    entry is kept when there are no more than ``max_points``.

    Examples
    --------
    >>> valid = np.array([True, False, True, True, True])
    >>> sample_indices(valid, 10).tolist(), len(sample_indices(valid, 2))
    ([0, 2, 3, 4], 2)
    """
    idx = np.flatnonzero(np.asarray(valid, dtype=bool).reshape(-1))
    max_points = int(max_points)
    if max_points < 1:
        raise ValueError(f"max_points must be at least 1, got {max_points}")
    if idx.size <= max_points:
        return idx
    pick = np.random.default_rng(seed).choice(idx.size, max_points, replace=False)
    return idx[np.sort(pick)]


def _finite_rows(rgb) -> np.ndarray:
    """Whether every channel of each row of ``(N, 3)`` colour is finite (fast on big arrays)."""
    finite = np.isfinite(rgb)
    return finite[:, 0] & finite[:, 1] & finite[:, 2]


def _drawable(rgb, alpha) -> np.ndarray:
    """Which pixels are drawn: finite colour, and alpha above 0 when there is alpha."""
    valid = _finite_rows(rgb)
    if alpha is not None:
        a = np.asarray(alpha).reshape(-1)
        if a.shape[0] != rgb.shape[0]:
            raise ValueError(f"alpha has {a.shape[0]} values for {rgb.shape[0]} pixels")
        valid &= a > 0  # NaN alpha compares False: not drawn
    return valid


def _display_colours(display_rgb, points, idx) -> np.ndarray:
    if display_rgb is None:
        colours = default_display(points)
    elif callable(display_rgb):
        colours = display_rgb(points)
    else:
        colours = np.asarray(display_rgb).reshape(-1, 3)[idx]
        if colours.dtype == np.uint8:
            colours = colours / 255.0
    colours = np.nan_to_num(np.asarray(colours, dtype=np.float32), nan=0.0, posinf=1.0,
                            neginf=0.0)
    return np.clip(colours.reshape(-1, 3), 0.0, 1.0)


def cloud_points(rgb_linear, display_rgb=None, alpha=None, max_points=DEFAULT_MAX_POINTS,
                 seed=0):
    """The points :func:`plot_cloud` draws and their colours.

    Parameters
    ----------
    rgb_linear : array_like, shape (H, W, 3) or (N, 3)
        Unpremultiplied linear colour of the working space.
    display_rgb : array_like of the same shape, callable, or None
        Display colour of each pixel (float in [0, 1] or uint8), or a function mapping linear
        ``(N, 3)`` colour to display colour (called on the sampled points only); None:
        :func:`default_display`.
    alpha : array_like, shape (H, W) or (N,), optional
        Pixels with alpha 0 (fully transparent) are not drawn.
    max_points, seed
        Subsampling (:func:`sample_indices`); pixels with a non-finite channel are never drawn.

    Returns
    -------
    points : ndarray, shape (n, 3), float64
    colours : ndarray, shape (n, 3), float32 in [0, 1]

    Examples
    --------
    >>> rgb = np.zeros((2, 2, 3)); rgb[:, 1] = (1.0, 0.0, 0.0)
    >>> points, colours = cloud_points(rgb, alpha=np.array([[1.0, 0.0], [1.0, 0.0]]))
    >>> points.tolist()
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    """
    rgb = np.asarray(rgb_linear).reshape(-1, 3)
    idx = sample_indices(_drawable(rgb, alpha), max_points, seed)
    points = rgb[idx].astype(np.float64)
    return points, _display_colours(display_rgb, points, idx)


# --------------------------------------------------------------------------------------------
# views (a registry: name -> projection)


@dataclass(frozen=True)
class View:
    """A viewpoint: its panel title, axis labels, and a projection ``(frame, xyz) -> (xy, depth)``.

    ``depth`` grows towards the viewer: points are drawn in increasing depth.
    """

    title: str
    xlabel: str
    ylabel: str
    project: object
    hue_wheel: bool = False


def _project_top(frame, xyz):
    d = np.asarray(xyz, dtype=np.float64) - frame.black
    return np.stack([d @ frame.u, d @ frame.v], axis=-1), d @ frame.a


def _project_side(frame, xyz):
    d = np.asarray(xyz, dtype=np.float64) - frame.black
    return np.stack([d @ frame.u, d @ frame.a], axis=-1), -(d @ frame.v)


#: The available views, by name.
VIEWS = {
    "top": View("looking down the axis (white → black)", "u  (hue 0°, red →)",
                "v  (hue 90° ↑)", _project_top, hue_wheel=True),
    "side": View("side view (along v)", "u  (hue 0°, red →)", "h  (black → white)",
                 _project_side),
}


# --------------------------------------------------------------------------------------------
# panels


@dataclass
class _Panel:
    """One column of pictures: a structure (or none), its hue labels, the points drawn with it."""

    label: str
    structure: object
    points: np.ndarray
    colours: np.ndarray
    labels: list


def _axis_frame(structure):
    return structure.frame if structure is not None else Frame.from_axis()


def _vertex_display(display_rgb, vertices) -> np.ndarray:
    fn = display_rgb if callable(display_rgb) else default_display
    return _display_colours(fn, np.asarray(vertices, dtype=np.float64), None)


def _names(structure, fallback=None) -> list:
    """The structure's vertex names, else ``fallback``, else names of the hue angles."""
    return structure.names or fallback or vertex_names(structure.angles())


def _labels(structure, names) -> list:
    """``"name 37.2°"`` per vertex: its name and hue angle in the structure's own frame."""
    angles = np.degrees(structure.angles())
    return [f"{name} {theta:.1f}°" for name, theta in zip(names, angles, strict=False)]


def _moved_points(points, structure, target, recolor):
    if not recolor or points.shape[0] == 0:
        return points
    from ..method.recolor import recolor_reference  # kernel module: numba loads when a kernel first runs

    return recolor_reference(points, structure, target).astype(np.float64)


def _panels(points, colours, display_rgb, structure, target, recolor) -> list:
    if target is None:
        labels = _labels(structure, _names(structure)) if structure is not None else []
        return [_Panel("", structure, points, colours, labels)]
    if structure is None:
        raise StructureError("a target structure needs the source structure it is moved from")
    if target.k != structure.k:
        raise StructureError(f"target has {target.k} triangles but the structure has "
                             f"{structure.k}")
    moved = _moved_points(points, structure, target, recolor)
    moved_colours = (colours if moved is points
                     else _display_colours(display_rgb if callable(display_rgb) else None,
                                           moved, None))
    names = _names(structure)  # vertex i of the target is vertex i of the source
    return [_Panel("source", structure, points, colours, _labels(structure, names)),
            _Panel("target", target, moved, moved_colours, _labels(target, _names(target, names)))]


def _geometry(structure, frame) -> np.ndarray:
    """Points the limits must include: the axis ends and the vertices (or the default axis)."""
    if structure is None:
        return np.stack([frame.black, frame.white])
    return np.vstack([structure.black, structure.white, structure.vertices])


def _limits(view, frame, panels) -> tuple:
    """Shared ``(xlim, ylim)`` of one view over every panel."""
    chunks = []
    for panel in panels:
        if panel.points.shape[0]:
            xy, _ = view.project(frame, panel.points)
            chunks.append(np.percentile(xy, _PERCENTILES, axis=0))
        chunks.append(view.project(frame, _geometry(panel.structure, frame))[0])
    allxy = np.vstack(chunks)
    lo, hi = allxy.min(axis=0), allxy.max(axis=0)
    pad = 0.1 * max(float((hi - lo).max()), 1e-6)
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)


# --------------------------------------------------------------------------------------------
# layout: fixed margins in pixels (no layout engine), so each panel's pixel box is known


@dataclass(frozen=True)
class _Style:
    """Sizes scaled to the panel: fonts in points, points in whole pixels."""

    font: float
    point_px: int

    @classmethod
    def for_panel(cls, width_px, height_px, n_points):
        side = min(width_px, height_px)
        font = float(np.clip(side / 55.0, 6.0, 13.0))
        # about 2 px wide points; 3 px when few points fill a large panel, 1 px when crowded
        spacing = side / np.sqrt(max(n_points, 1))
        return cls(font, int(np.clip(round(spacing * 0.7), 1, 3)))

    @property
    def font_px(self) -> float:
        return self.font * DPI / 72.0


def _axes_boxes(size, rows, cols, style, title) -> tuple:
    """Pixel boxes ``(x, y, w, h)`` (from the bottom left) of a rows x cols grid of panels."""
    f = style.font_px
    width, height = size
    top = 2.2 * f if title else 0.0
    cell_w, cell_h = width / cols, (height - top) / rows
    left, right, bottom, above = 5.0 * f, 1.0 * f, 3.4 * f, 2.2 * f
    w = max(cell_w - left - right, 8.0)
    h = max(cell_h - bottom - above, 8.0)
    boxes = {(i, j): (j * cell_w + left, height - top - (i + 1) * cell_h + bottom, w, h)
             for i in range(rows) for j in range(cols)}
    return boxes, (w, h)


def _fit_aspect(limits, box) -> tuple:
    """Grow the limits (about their centre) so that one data unit is as wide as it is tall."""
    (x0, x1), (y0, y1) = limits
    w, h = box
    dx, dy = x1 - x0, y1 - y0
    if dx / dy < w / h:
        dx = dy * w / h
    else:
        dy = dx * h / w
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return (cx - dx / 2, cx + dx / 2), (cy - dy / 2, cy + dy / 2)


def _splat(xy, colours, limits, box, point_px, background) -> np.ndarray:
    """Points as square dots of ``point_px`` pixels on an opaque RGB image of the panel's box.

    Points come in drawing order; where dots overlap, the later one is kept.
    """
    (x0, x1), (y0, y1) = limits
    w, h = max(int(round(box[0])), 1), max(int(round(box[1])), 1)
    image = np.empty((h, w, 3), np.uint8)
    image[...] = background
    if xy.shape[0] == 0:
        return image
    col = np.floor((xy[:, 0] - x0) / (x1 - x0) * w).astype(np.int64)
    row = np.floor((y1 - xy[:, 1]) / (y1 - y0) * h).astype(np.int64)
    shift = np.arange(point_px) - (point_px - 1) // 2
    dr, dc = (a.reshape(-1) for a in np.meshgrid(shift, shift, indexing="ij"))
    rows = (row[:, None] + dr[None, :]).reshape(-1)
    cols = (col[:, None] + dc[None, :]).reshape(-1)
    order = np.repeat(np.arange(xy.shape[0]), dr.size)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    rows, cols, order = rows[inside], cols[inside], order[inside]
    flat = rows * w + cols
    # the last point drawn on a pixel wins (its entry has the largest index)
    last = np.full(h * w, -1, np.int64)
    np.maximum.at(last, flat, np.arange(flat.size))
    pixels = np.flatnonzero(last >= 0)
    winners = order[last[pixels]]
    image.reshape(-1, 3)[pixels] = np.round(colours[winners] * 255.0).astype(np.uint8)
    return image


# --------------------------------------------------------------------------------------------
# drawing


def _outline(width=2.5, colour="black"):
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=width, foreground=colour)]


def _ray_length(limits, c, s) -> float:
    """How far a ray from the origin at direction (c, s) stays inside the limits."""
    (x0, x1), (y0, y1) = limits
    lengths = [edge / comp for edge, comp in ((x1, c), (x0, c), (y1, s), (y0, s))
               if abs(comp) > 1e-9 and edge / comp > 0]
    return min(lengths) if lengths else 0.0


def _draw_hue_wheel(ax, limits, style):
    """Faint spokes every 30° from the axis, and angle labels every 60° near the border."""
    from matplotlib.collections import LineCollection

    extent = min(limits[0][1] - limits[0][0], limits[1][1] - limits[1][0])
    spokes = []
    for deg in range(0, 360, 30):
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        length = _ray_length(limits, c, s)
        if length <= 0:
            continue
        spokes.append([(0.0, 0.0), (length * c, length * s)])
        at = length - 0.06 * extent  # inside the border, clear of the tick labels
        if deg % 60 == 0 and at > 0.12 * extent:
            ax.text(at * c, at * s, f"{deg}°", color="#e6e6e6", fontsize=style.font * 0.75,
                    ha="center", va="center", zorder=3)
    ax.add_collection(LineCollection(spokes, colors=_GRID, linewidths=0.7, zorder=3))


def _draw_points(ax, view, frame, panel, limits, box, style):
    """The cloud, splatted on the panel's background (one image: fast to draw)."""
    if panel.points.shape[0]:
        xy, depth = view.project(frame, panel.points)
        order = np.argsort(depth)
        xy, colours = xy[order], panel.colours[order]
    else:
        xy, colours = np.zeros((0, 2)), np.zeros((0, 3))
    image = _splat(xy, colours, limits, box, style.point_px, _BACKGROUND_RGB)
    (x0, x1), (y0, y1) = limits
    ax.imshow(image, extent=(x0, x1, y0, y1), origin="upper", interpolation="nearest",
              aspect="auto", zorder=1, resample=False)


def _draw_axis(ax, view, frame, structure, style):
    b, w = (frame.black, frame.white) if structure is None else (structure.black, structure.white)
    xy, _ = view.project(frame, np.stack([b, w]))
    ax.plot(xy[:, 0], xy[:, 1], color="white", lw=1.6, zorder=4, path_effects=_outline(3.0))
    ax.scatter(xy[:, 0], xy[:, 1], s=40, c=["black", "white"], edgecolors=["white", "black"],
               linewidths=0.8, zorder=5)
    if np.hypot(*(xy[1] - xy[0])) < 1e-9:  # looking down the axis: one point
        ax.annotate("axis", xy[0], xytext=(6, -10), textcoords="offset points", color="white",
                    fontsize=style.font * 0.8, zorder=6, path_effects=_outline(2.0))
        return
    for point, name in zip(xy, ("black", "white"), strict=False):
        ax.annotate(name, point, xytext=(6, 0), textcoords="offset points", color="white",
                    fontsize=style.font * 0.8, va="center", zorder=6, path_effects=_outline(2.0))


def _draw_triangles(ax, view, frame, structure, colours, labels, style):
    centre, _ = view.project(frame, np.stack([structure.black, structure.white]))
    centre = centre.mean(axis=0)
    for t, colour, label in zip(structure.vertices, colours, labels, strict=False):
        xy, _ = view.project(frame, np.stack([structure.black, structure.white, t]))
        ax.fill(xy[:, 0], xy[:, 1], facecolor=(*colour, 0.22), edgecolor="none", zorder=3)
        ax.plot(xy[[0, 2, 1], 0], xy[[0, 2, 1], 1], color=colour, lw=1.8, zorder=4,
                path_effects=_outline(3.2))
        ax.scatter(xy[2:, 0], xy[2:, 1], s=110, c=[colour], edgecolors="black", linewidths=1.0,
                   zorder=5)
        away = xy[2] - centre
        away = away / (np.hypot(*away) or 1.0)
        ax.annotate(label, xy[2], xytext=tuple(10 * away), textcoords="offset points",
                    ha="left" if away[0] >= 0 else "right", va="center", color="white",
                    fontsize=style.font, fontweight="bold", zorder=6, path_effects=_outline(2.6))


def _draw_panel(ax, view, frame, panel, limits, box, display_rgb, style):
    ax.set_facecolor(np.array(_BACKGROUND_RGB) / 255.0)
    if view.hue_wheel:
        _draw_hue_wheel(ax, limits, style)
    _draw_points(ax, view, frame, panel, limits, box, style)
    _draw_axis(ax, view, frame, panel.structure, style)
    if panel.structure is not None:
        colours = _vertex_display(display_rgb, panel.structure.vertices)
        _draw_triangles(ax, view, frame, panel.structure, colours, panel.labels, style)
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    title = f"{panel.label}: {view.title}" if panel.label else view.title
    ax.set_title(title, fontsize=style.font)
    ax.set_xlabel(view.xlabel, fontsize=style.font * 0.85, labelpad=2)
    ax.set_ylabel(view.ylabel, fontsize=style.font * 0.85, labelpad=2)
    ax.tick_params(labelsize=style.font * 0.7, length=2, pad=2)
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(_locator())


def _locator():
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(5)


def _grid_shape(n_views, n_panels) -> tuple:
    """(rows, columns): views side by side; with a target, one column per structure."""
    return (1, n_views) if n_panels == 1 else (n_views, n_panels)


def _check_views(views) -> tuple:
    views = tuple(views)
    unknown = [v for v in views if v not in VIEWS]
    if unknown or not views:
        raise ValueError(f"views must be among {sorted(VIEWS)}, got {list(views)}")
    return views


def _figure(panels, views, frame, display_rgb, size, title):
    rows, cols = _grid_shape(len(views), len(panels))
    fig = new_figure(size, facecolor=_FIGURE)
    n_points = max(p.points.shape[0] for p in panels)
    style = _Style.for_panel(size[0] / cols, size[1] / rows, n_points)
    boxes, box = _axes_boxes(size, rows, cols, style, title)
    for i, name in enumerate(views):
        view = VIEWS[name]
        limits = _fit_aspect(_limits(view, frame, panels), box)
        for j, panel in enumerate(panels):
            cell = (0, i) if len(panels) == 1 else (i, j)
            x, y, w, h = boxes[cell]
            ax = fig.add_axes((x / size[0], y / size[1], w / size[0], h / size[1]))
            _draw_panel(ax, view, frame, panel, limits, box, display_rgb, style)
    if title:
        fig.suptitle(title, fontsize=style.font * 1.15, y=1.0 - 0.4 * style.font_px / size[1],
                     va="top")
    return fig


def plot_cloud(rgb_linear, display_rgb=None, structure=None, target=None, *, out_path=None,
               size=None, max_points=DEFAULT_MAX_POINTS, seed=0, title=None, alpha=None,
               views=("top", "side"), recolor=True) -> np.ndarray:
    """Draw an image's colours as a point cloud, with a structure's axis and triangles.

    Parameters
    ----------
    rgb_linear : array_like, shape (H, W, 3) or (N, 3)
        Unpremultiplied linear colour in the working space of the structures.
    display_rgb : array_like, callable or None
        Display colour of the points, as in :func:`cloud_points`; a callable also colours the
        triangles and the recolored target cloud (otherwise :func:`default_display` does).
    structure : Structure, optional
        Drawn over the cloud; its frame sets the coordinates (default axis ``0 -> 1`` without).
    target : Structure, optional
        An edited structure (same ``k``): a second column shows it, over the cloud recolored
        from ``structure`` to ``target`` (``recolor=False``: over the unmoved cloud).
    out_path : str, optional
        PNG file to write (atomically).
    size : (int, int), optional
        ``(width, height)`` in pixels; default :data:`DEFAULT_SIZE`, or
        :data:`DEFAULT_SIZE_TARGET` with a target.
    max_points, seed
        At most ``max_points`` pixels are drawn, chosen at random with ``seed`` (deterministic).
    title : str, optional
        Title over the picture.
    alpha : array_like, optional
        Alpha of each pixel; fully transparent pixels are not drawn.
    views : sequence of str
        Names in :data:`VIEWS`, in order.
    recolor : bool
        Recolor the target's cloud (METHOD.md float64 reference implementation).

    Returns
    -------
    numpy.ndarray
        The picture, ``(height, width, 3)`` uint8 sRGB-encoded display pixels.

    Raises
    ------
    StructureError
        A target without a structure, different ``k``, or a structure unusable as a source.
    ImageIOError
        The PNG cannot be written, or the size is unusable.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.3, 0.1], [0.1, 0.3, 0.8]])
    >>> rgb = np.random.default_rng(1).random((32, 32, 3)) * 0.8
    >>> plot_cloud(rgb, structure=s, size=(400, 200), max_points=500).shape
    (200, 400, 3)
    """
    views = _check_views(views)
    size = tuple(size) if size is not None else (DEFAULT_SIZE if target is None
                                                 else DEFAULT_SIZE_TARGET)
    points, colours = cloud_points(rgb_linear, display_rgb, alpha, max_points, seed)
    panels = _panels(points, colours, display_rgb, structure, target, recolor)
    fig = _figure(panels, views, _axis_frame(structure), display_rgb, size, title)
    pixels = figure_pixels(fig)
    if out_path is not None:
        write_png(os.fspath(out_path), pixels)
    return pixels
