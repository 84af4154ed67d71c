"""
Editing a structure
===================

Turn a structure into an edited one (the *target* of :func:`trinodes.method.recolor.recolor`) by a
list of edits, applied in order (METHOD.md, "Recoloring", "Retinting the illuminant").

Public API: :func:`edit_structure`, :func:`resolve_triangle`, :data:`TRIANGLE_OPS`,
:data:`AXIS_KEYS`.

Edits
-----
A triangle edit names its triangle and any of the operations (applied in the order
``set_vertex``, ``scale_height``, ``scale_radius``, ``rotate_deg``, whatever the key order)::

    {"triangle": 0 | "orange",          # index or name
     "set_vertex": [r, g, b],           # absolute RGB
     "scale_height": 1.1,               # h <- s h (height above black, along the axis)
     "scale_radius": 1.5,               # r <- s r, s >= 0 (0 puts the vertex on the axis)
     "rotate_deg": 30}                  # about the axis; positive turns red towards yellow

An axis edit moves the white and/or the black point::

    {"white": [r, g, b], "keep_vertices": false}   # von Kries: t' = t * (w' / w)
    {"black": [r, g, b]}                           # the vertices stay

``turns_deg`` (the accumulated rotation of every vertex, which recolor uses to tell 190 degrees
from -170) is updated by every edit that changes a vertex's angle: by ``rotate_deg`` exactly, by
the wrapped angle change for ``set_vertex`` and for axis edits (the vertex's angle in the new
frame minus its angle in the old one), so ``theta_source + turns`` always matches the target
vertex's angle. An on-axis vertex has no angle: ``rotate_deg`` still accumulates into its turns,
``set_vertex`` and axis edits leave them as they are.

Every edit is validated before anything is applied; problems raise
:class:`trinodes.errors.StructureError` naming the edit and key, e.g.
``edits[1].rotate_deg: expected a number``.
"""

from __future__ import annotations

import copy
import math
import numbers

import numpy as np

from trinodes.errors import StructureError
from trinodes.method.frame import AXIS_EPS, Frame

__all__ = ["edit_structure", "resolve_triangle", "TRIANGLE_OPS", "AXIS_KEYS"]


# --------------------------------------------------------------------------------------------
# Value checks
# --------------------------------------------------------------------------------------------

def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _number(value, where, minimum=None):
    if not _is_number(value):
        raise StructureError(f"{where}: expected a number, got {value!r:.40}")
    x = float(value)
    if not math.isfinite(x):
        raise StructureError(f"{where}: expected a finite number, got {value!r}")
    if minimum is not None and x < minimum:
        raise StructureError(f"{where}: expected a number >= {minimum:g}, got {value!r}")
    return x


def _rgb(value, where):
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise StructureError(f"{where}: expected 3 numbers [r, g, b], got {value!r:.60}")
    return np.array([_number(x, f"{where}[{i}]") for i, x in enumerate(value)])


def resolve_triangle(structure, key, where: str = "triangle") -> int:
    """Index of the triangle ``key`` (an index, or one of ``structure.names``).

    Raises
    ------
    StructureError
        Naming ``where``: not an int or string, index out of range, unknown name.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0, 0, 1]], names=["red", "blue"])
    >>> resolve_triangle(s, "blue"), resolve_triangle(s, 0)
    (1, 0)
    >>> resolve_triangle(s, "green", "edits[0].triangle")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trinodes.errors.StructureError: edits[0].triangle: unknown triangle name 'green' ...
    """
    k = structure.k
    if isinstance(key, (bool, np.bool_)) or not isinstance(key, (numbers.Integral, str)):
        raise StructureError(f"{where}: expected a triangle index or name, got {key!r:.40}")
    if isinstance(key, str):
        names = structure.names or []
        if key not in names:
            known = ", ".join(names) if names else "the structure has no names"
            raise StructureError(f"{where}: unknown triangle name {key!r} (names: {known})")
        return names.index(key)
    if not 0 <= int(key) < k:
        raise StructureError(f"{where}: index {int(key)} out of range for k={k}")
    return int(key)


# --------------------------------------------------------------------------------------------
# Triangle operations (registry: key -> (validate, apply)); applied in registry order
# --------------------------------------------------------------------------------------------

def _wrap(x: float) -> float:
    """Wrap an angle into ``(-pi, pi]``."""
    y = math.remainder(x, 2.0 * math.pi)
    return math.pi if y <= -math.pi else y


def _cyl(frame, t):
    th, r, h = frame.to_cylindrical(np.asarray(t, dtype=np.float64)[None])
    return float(th[0]), float(r[0]), float(h[0])


def _on_axis(frame, r) -> bool:
    return r <= AXIS_EPS * frame.L


def _op_set_vertex(frame, t, turn, value):
    th0, r0, _ = _cyl(frame, t)
    th1, r1, _ = _cyl(frame, value)
    if not (_on_axis(frame, r0) or _on_axis(frame, r1)):
        turn += math.degrees(_wrap(th1 - th0))
    return np.array(value, dtype=np.float64), turn


def _op_scale_height(frame, t, turn, s):
    th, r, h = _cyl(frame, t)
    return frame.from_cylindrical(th, r, s * h), turn


def _op_scale_radius(frame, t, turn, s):
    th, r, h = _cyl(frame, t)
    return frame.from_cylindrical(th, s * r, h), turn


def _op_rotate_deg(frame, t, turn, deg):
    th, r, h = _cyl(frame, t)
    if _on_axis(frame, r):
        return np.array(t, dtype=np.float64), turn + deg
    return frame.from_cylindrical(th + math.radians(deg), r, h), turn + deg


#: Triangle operations, key -> (validator ``(value, where) -> parsed``, ``apply``); applied in this
#: order within one edit.
TRIANGLE_OPS = {
    "set_vertex": (_rgb, _op_set_vertex),
    "scale_height": (lambda v, where: _number(v, where), _op_scale_height),
    "scale_radius": (lambda v, where: _number(v, where, minimum=0.0), _op_scale_radius),
    "rotate_deg": (lambda v, where: _number(v, where), _op_rotate_deg),
}

#: Keys of an axis edit.
AXIS_KEYS = ("white", "black", "keep_vertices")


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------

def _parse_triangle_edit(structure, edit, where):
    unknown = [key for key in edit if key != "triangle" and key not in TRIANGLE_OPS]
    if unknown:
        raise StructureError(f"{where}.{unknown[0]}: unknown key for a triangle edit "
                             f"(expected triangle, {', '.join(TRIANGLE_OPS)})")
    index = resolve_triangle(structure, edit["triangle"], f"{where}.triangle")
    ops = [(key, check(edit[key], f"{where}.{key}")) for key, (check, _) in TRIANGLE_OPS.items()
           if key in edit]
    if not ops:
        raise StructureError(f"{where}: a triangle edit needs at least one of "
                             f"{', '.join(TRIANGLE_OPS)}")
    return ("triangle", index, ops)


def _parse_axis_edit(edit, where):
    unknown = [key for key in edit if key not in AXIS_KEYS]
    if unknown:
        raise StructureError(f"{where}.{unknown[0]}: unknown key (expected triangle, "
                             f"{', '.join(TRIANGLE_OPS)} or white, black, keep_vertices)")
    if "white" not in edit and "black" not in edit:
        raise StructureError(f"{where}: an axis edit needs white or black")
    keep = edit.get("keep_vertices", False)
    if not isinstance(keep, (bool, np.bool_)):
        raise StructureError(f"{where}.keep_vertices: expected true or false, got {keep!r:.40}")
    if "keep_vertices" in edit and "white" not in edit:
        raise StructureError(f"{where}.keep_vertices: only applies with white")
    white = _rgb(edit["white"], f"{where}.white") if "white" in edit else None
    black = _rgb(edit["black"], f"{where}.black") if "black" in edit else None
    return ("axis", white, black, bool(keep))


def _parse(structure, edits):
    if isinstance(edits, dict) or not isinstance(edits, (list, tuple)):
        raise StructureError(f"edits: expected a list of edit objects, got {type(edits).__name__}")
    parsed = []
    for i, edit in enumerate(edits):
        where = f"edits[{i}]"
        if not isinstance(edit, dict):
            raise StructureError(f"{where}: expected an object, got {type(edit).__name__}")
        if "triangle" in edit:
            parsed.append(_parse_triangle_edit(structure, edit, where))
        else:
            parsed.append(_parse_axis_edit(edit, where))
    return parsed


# --------------------------------------------------------------------------------------------
# Applying
# --------------------------------------------------------------------------------------------

def _apply_axis(state, white, black, keep, where):
    b0, w0 = state["black"], state["white"]
    b1 = b0 if black is None else black
    w1 = w0 if white is None else white
    try:
        old, new = Frame.from_axis(b0, w0), Frame.from_axis(b1, w1)
    except ValueError:
        raise StructureError(f"{where}: black and white coincide (degenerate axis)") from None
    vertices = state["vertices"]
    if white is not None and not keep:
        if np.any(w0 == 0.0):
            raise StructureError(f"{where}.white: von Kries scaling needs a white point without "
                                 f"zero components (it is {w0.tolist()}); set keep_vertices")
        vertices = vertices * (w1 / w0)
    for i in range(vertices.shape[0]):
        th0, r0, _ = _cyl(old, state["vertices"][i])
        th1, r1, _ = _cyl(new, vertices[i])
        if not (_on_axis(old, r0) or _on_axis(new, r1)):
            state["turns"][i] += math.degrees(_wrap(th1 - th0))
    state.update(black=np.array(b1, dtype=np.float64), white=np.array(w1, dtype=np.float64),
                 vertices=np.array(vertices, dtype=np.float64))


def _apply_triangle(state, index, ops):
    frame = Frame.from_axis(state["black"], state["white"])
    t, turn = state["vertices"][index], state["turns"][index]
    for key, value in ops:
        t, turn = TRIANGLE_OPS[key][1](frame, t, turn, value)
    state["vertices"][index] = t
    state["turns"][index] = turn


def edit_structure(structure, edits):
    """Apply a list of edits (see the module docstring) and return the edited structure.

    Parameters
    ----------
    structure : Structure
        The structure to edit (not modified).
    edits : list of dict
        Applied in order; all are validated first.

    Returns
    -------
    Structure
        A new structure with the same ``names``, ``working_space`` and ``meta`` and updated
        ``turns_deg``; valid as a recolor target.

    Raises
    ------
    StructureError
        Naming the offending edit and key.

    Examples
    --------
    >>> from trinodes.method.structure import Structure
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]], names=["red"])
    >>> t = edit_structure(s, [{"triangle": "red", "rotate_deg": 120}])
    >>> np.round(t.vertices, 6).tolist(), t.turns_deg.tolist()
    ([[0.0, 1.0, 0.0]], [120.0])
    >>> edit_structure(s, [{"triangle": 0, "rotate_deg": "a lot"}])
    Traceback (most recent call last):
    ...
    trinodes.errors.StructureError: edits[0].rotate_deg: expected a number, got 'a lot'
    """
    structure.validate(role="target")
    parsed = _parse(structure, edits)
    turns = (np.zeros(structure.k) if structure.turns_deg is None
             else np.array(structure.turns_deg, dtype=np.float64))
    state = {"black": structure.black.copy(), "white": structure.white.copy(),
             "vertices": structure.vertices.copy(), "turns": turns}
    for i, edit in enumerate(parsed):
        if edit[0] == "triangle":
            _apply_triangle(state, edit[1], edit[2])
        else:
            _apply_axis(state, *edit[1:], f"edits[{i}]")
    out = structure.replace(black=state["black"], white=state["white"],
                            vertices=state["vertices"], turns_deg=state["turns"],
                            meta=copy.deepcopy(structure.meta))
    if not np.all(np.isfinite(out.vertices)):
        raise StructureError("edits: the edited vertices are not finite")
    return out.validate(role="target")
