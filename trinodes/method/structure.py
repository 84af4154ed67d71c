"""
Triangular structures
=====================

A structure is an illuminant axis ``black -> white`` and ``k >= 1`` coloured vertices; triangle
``i`` is ``(black, white, vertices[i])`` (METHOD.md, "Structure"). This module holds the value
type, its exact JSON form (``"trinodes_structure": 1``) and its validation.

The JSON form: ``trinodes_structure`` (the integer 1), ``black``, ``white`` (3 numbers each) and
``vertices`` (``k >= 1`` lists of 3 numbers) are required; ``working_space`` (string),
``names`` (``k`` strings), ``turns_deg`` (``k`` numbers) and ``meta`` (object) are optional, and
``null`` counts as absent. Unknown keys are errors (they are usually typos). A structure without
``working_space`` matches any working space.

Public API: :class:`Structure`, :data:`STRUCTURE_VERSION`, :data:`MIN_SEPARATION_DEG`,
:func:`jsonable` (numpy values as plain JSON, shared by the method's value types).

Errors are :class:`trinodes.errors.StructureError`; the message names the field
(``"vertices[2]: vertex lies on the illuminant axis"``) and the exception carries the individual
problems as ``issues`` (a list of :class:`trinodes.errors.Issue`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
from dataclasses import dataclass, field

import numpy as np

from trinodes.errors import Issue, StructureError
from trinodes.method.frame import AXIS_EPS, Frame

from ..files import read_json, write_json

__all__ = ["Structure", "STRUCTURE_VERSION", "MIN_SEPARATION_DEG", "jsonable"]

#: Value of the ``"trinodes_structure"`` key this version reads and writes.
STRUCTURE_VERSION = 1

#: Smallest allowed angle between two vertices of a source structure, in degrees.
MIN_SEPARATION_DEG = 0.1

#: Axis length (relative to the size of the end points) below which the axis is degenerate.
_AXIS_REL_EPS = 1e-9

_REQUIRED_KEYS = ("trinodes_structure", "black", "white", "vertices")
_OPTIONAL_KEYS = ("working_space", "names", "turns_deg", "meta")


# --------------------------------------------------------------------------------------------
# errors


def _raise(issues, source=None):
    """Raise one :class:`StructureError` carrying every issue, as a one-line message."""
    prefix = f"{source}: " if source else ""
    error = StructureError(prefix + "; ".join(str(i) for i in issues))
    error.issues = list(issues)
    error.source = source
    raise error


# --------------------------------------------------------------------------------------------
# value checks shared by the constructor, validate() and from_dict()


def _shape_issues(black, white, vertices, names, turns_deg):
    """Issues about array shapes and list lengths (arrays already float64)."""
    issues = []
    for name, arr in (("black", black), ("white", white)):
        if arr.shape != (3,):
            issues.append(Issue(name, f"expected 3 numbers, got shape {arr.shape}"))
    if vertices.ndim != 2 or vertices.shape[-1] != 3:
        issues.append(Issue("vertices", f"expected a (k, 3) array, got shape {vertices.shape}"))
        return issues
    k = vertices.shape[0]
    if k < 1:
        issues.append(Issue("vertices", "expected at least one vertex (k >= 1)"))
    if names is not None and len(names) != k:
        issues.append(Issue("names", f"expected {k} names (one per vertex), got {len(names)}"))
    if turns_deg is not None and turns_deg.shape != (k,):
        issues.append(Issue("turns_deg",
                            f"expected {k} numbers (one per vertex), got shape {turns_deg.shape}"))
    return issues


def _finite_issues(name, arr):
    """One issue per non-finite entry of ``arr``, located as ``name[i]`` / ``name[i][j]``."""
    bad = np.argwhere(~np.isfinite(arr))
    return [Issue(name + "".join(f"[{j}]" for j in idx), "non-finite number") for idx in bad]


def _axis_issues(black, white):
    L = float(np.linalg.norm(white - black))
    scale = max(1.0, float(np.abs(black).max()), float(np.abs(white).max()))
    if not L > _AXIS_REL_EPS * scale:
        return [Issue("white", f"degenerate illuminant axis: |white - black| = {L:.3g}")]
    return []


def _value_issues(s):
    """Issues about the numbers of a structure whose shapes are already right."""
    issues = (_finite_issues("black", s.black) + _finite_issues("white", s.white)
              + _finite_issues("vertices", s.vertices))
    if s.turns_deg is not None:
        issues += _finite_issues("turns_deg", s.turns_deg)
    if not issues:
        issues += _axis_issues(s.black, s.white)
    return issues


def _source_issues(s):
    """A source needs every vertex off the axis and vertex angles >= 0.1 degrees apart."""
    frame = s.frame
    theta, r, _ = frame.to_cylindrical(s.vertices)
    issues = [Issue(f"vertices[{i}]", "vertex lies on the illuminant axis")
              for i in np.flatnonzero(r <= AXIS_EPS * frame.L)]
    if issues:
        return issues
    sep = np.radians(MIN_SEPARATION_DEG)
    for i in range(s.k):
        for j in range(i):
            gap = abs(math.remainder(theta[i] - theta[j], 2 * math.pi))
            if gap < sep:
                issues.append(Issue(
                    f"vertices[{i}]",
                    f"vertex angle is within {MIN_SEPARATION_DEG}° of vertices[{j}] "
                    f"({math.degrees(gap):.3g}° apart)"))
    return issues


#: Checks that only some roles need, by role.
_ROLE_CHECKS = {
    "target": (),
    "source": (_source_issues,),
}


# --------------------------------------------------------------------------------------------
# JSON parsing


def _is_number(x):
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _to_float(x):
    try:
        return float(x)
    except (OverflowError, ValueError, TypeError):
        return math.inf  # an int too large for a float counts as non-finite


def _type_name(x):
    return {dict: "object", list: "array", str: "string", bool: "boolean",
            type(None): "null"}.get(type(x), type(x).__name__)


def _parse_numbers(value, path, n, issues):
    """A list of ``n`` numbers (``n=None``: any length) as a float64 array, or None."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        issues.append(Issue(path, f"expected an array of numbers, got {_type_name(value)}"))
        return None
    if n is not None and len(value) != n:
        issues.append(Issue(path, f"expected {n} numbers, got {len(value)}"))
        return None
    out, ok = [], True
    for j, x in enumerate(value):
        if not _is_number(x):
            issues.append(Issue(f"{path}[{j}]", f"expected a number, got {_type_name(x)}"))
            ok = False
            continue
        f = _to_float(x)
        if not math.isfinite(f):
            issues.append(Issue(f"{path}[{j}]", "non-finite number"))
            ok = False
        out.append(f)
    return np.array(out, dtype=np.float64) if ok else None


def _parse_vertices(value, issues):
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        issues.append(Issue("vertices", f"expected an array of vertices, got {_type_name(value)}"))
        return None
    if len(value) < 1:
        issues.append(Issue("vertices", "expected at least one vertex (k >= 1)"))
        return None
    rows = [_parse_numbers(v, f"vertices[{i}]", 3, issues) for i, v in enumerate(value)]
    if any(r is None for r in rows):
        return None
    return np.stack(rows)


def _parse_names(value, issues):
    if value is None:
        return None
    if not isinstance(value, (list, tuple)):
        issues.append(Issue("names", f"expected an array of strings, got {_type_name(value)}"))
        return None
    bad = [Issue(f"names[{i}]", f"expected a string, got {_type_name(x)}")
           for i, x in enumerate(value) if not isinstance(x, str)]
    issues.extend(bad)
    return None if bad else list(value)


def _parse_working_space(value, issues):
    if value is not None and not isinstance(value, str):
        issues.append(Issue("working_space", f"expected a string, got {_type_name(value)}"))
        return None
    return value


def _parse_meta(value, issues):
    if value is None:
        return {}
    if not isinstance(value, dict):
        issues.append(Issue("meta", f"expected an object, got {_type_name(value)}"))
        return {}
    return dict(value)


def _key_name(key):
    """A key as a one-line field name (quoted when it is not plain text, cut when long)."""
    name = key if isinstance(key, str) and key.isprintable() and key.strip() == key else repr(key)
    return name if len(name) <= 40 else name[:37] + "..."


def _header_issues(d):
    if not isinstance(d, dict):
        return [Issue("", f"expected a JSON object, got {_type_name(d)}")]
    issues = [Issue(str(key), "missing required key") for key in _REQUIRED_KEYS if key not in d]
    issues += [Issue(_key_name(key), "unknown key") for key in d
               if key not in _REQUIRED_KEYS + _OPTIONAL_KEYS]
    version = d.get("trinodes_structure", STRUCTURE_VERSION)
    is_int = _is_number(version) and not isinstance(version, float)
    if not (is_int and version == STRUCTURE_VERSION):
        issues.insert(0, Issue("trinodes_structure", f"unsupported version {version!r:.40} "
                                                     f"(expected {STRUCTURE_VERSION})"))
    return issues


def jsonable(x):
    """``x`` with numpy values turned into plain JSON values (non-finite floats become null)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, numbers.Integral):
        return int(x)
    if isinstance(x, numbers.Real):
        f = float(x)
        return f if math.isfinite(f) else None
    return x


# --------------------------------------------------------------------------------------------
# the structure


@dataclass(eq=False)
class Structure:
    """An illuminant axis ``black -> white`` and ``k`` coloured vertices.

    Arrays are stored as float64: ``black`` and ``white`` of shape ``(3,)``, ``vertices`` of shape
    ``(k, 3)``, ``turns_deg`` of shape ``(k,)`` (the accumulated rotation of each vertex, degrees)
    or None. The constructor checks shapes and lengths only; :meth:`validate` checks the numbers
    and the role.

    Examples
    --------
    >>> s = Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.2, 0.1], [0.1, 0.6, 0.2]], names=["a", "b"])
    >>> s.k, [round(float(x), 1) for x in np.degrees(s.angles())]
    (2, [7.6, 130.9])
    >>> Structure.from_dict(s.to_dict()) == s
    True
    """

    black: np.ndarray
    white: np.ndarray
    vertices: np.ndarray
    names: list | None = None
    turns_deg: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    working_space: str | None = None

    def __post_init__(self):
        try:
            self.black = np.array(self.black, dtype=np.float64)
            self.white = np.array(self.white, dtype=np.float64)
            self.vertices = np.array(self.vertices, dtype=np.float64)
            if self.turns_deg is not None:
                self.turns_deg = np.array(self.turns_deg, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise StructureError(f"structure arrays must be numeric: {exc}") from None
        if self.vertices.ndim == 1 and self.vertices.shape == (3,):
            self.vertices = self.vertices[None, :]
        if self.names is not None:
            self.names = [str(n) for n in self.names]
        self.meta = dict(self.meta) if self.meta is not None else {}
        issues = _shape_issues(self.black, self.white, self.vertices, self.names, self.turns_deg)
        if issues:
            _raise(issues)

    # ---- geometry -------------------------------------------------------------------------

    @property
    def k(self) -> int:
        """Number of coloured vertices (triangles)."""
        return int(self.vertices.shape[0])

    @property
    def frame(self) -> Frame:
        """The cylindrical :class:`~trinodes.method.frame.Frame` of the axis."""
        issues = _axis_issues(self.black, self.white)
        if issues:
            _raise(issues)
        return Frame.from_axis(self.black, self.white)

    def cylindrical(self):
        """``(theta, r, h)`` of the vertices, each of shape ``(k,)``; ``theta`` in radians."""
        return self.frame.to_cylindrical(self.vertices)

    def angles(self) -> np.ndarray:
        """Vertex angles ``theta_i`` in radians, in ``(-pi, pi]``."""
        return self.cylindrical()[0]

    def radii(self) -> np.ndarray:
        """Vertex distances ``r_i`` from the axis."""
        return self.cylindrical()[1]

    def heights(self) -> np.ndarray:
        """Vertex heights ``h_i`` along the axis, measured from ``black``."""
        return self.cylindrical()[2]

    # ---- derived structures ---------------------------------------------------------------

    def replace(self, **changes) -> "Structure":
        """A copy with some fields replaced (``dataclasses.replace``; shapes re-checked)."""
        current = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        current["meta"] = dict(self.meta)
        current.update(changes)
        return Structure(**current)

    def with_vertices(self, vertices) -> "Structure":
        """A copy with new vertices; ``names`` and ``turns_deg`` are kept if ``k`` is unchanged.

        Examples
        --------
        >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]], names=["red"])
        >>> s.with_vertices([[0, 1, 0]]).names, s.with_vertices([[0, 1, 0], [0, 0, 1]]).names
        (['red'], None)
        """
        vertices = np.array(vertices, dtype=np.float64).reshape(-1, 3)
        same_k = vertices.shape[0] == self.k
        return self.replace(vertices=vertices,
                            names=self.names if same_k else None,
                            turns_deg=self.turns_deg if same_k else None)

    def with_angles(self, theta) -> "Structure":
        """A copy whose vertices are turned to angles ``theta`` (radians), keeping ``r`` and ``h``.

        Examples
        --------
        >>> s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]])
        >>> np.round(s.with_angles([2 * np.pi / 3]).vertices, 6) + 0.0
        array([[0., 1., 0.]])
        """
        frame = self.frame
        _, r, h = frame.to_cylindrical(self.vertices)
        theta = np.broadcast_to(np.asarray(theta, dtype=np.float64), r.shape)
        return self.with_vertices(frame.from_cylindrical(theta, r, h))

    # ---- validation -----------------------------------------------------------------------

    def validate(self, role: str = "target", working_space: str | None = None) -> "Structure":
        """Check the structure for use as ``role`` (``"target"`` or ``"source"``).

        Parameters
        ----------
        role
            ``"target"`` checks the numbers (finite, non-degenerate axis); ``"source"`` also
            needs every vertex off the axis and vertex angles at least 0.1° apart.
        working_space
            Resolved name of the working space the structure is used in; a structure that names
            a different one is an error. A structure without ``working_space`` matches any.

        Returns
        -------
        Structure
            ``self``, so that calls chain.

        Raises
        ------
        StructureError
            naming every offending field.

        Examples
        --------
        >>> Structure((0, 0, 0), (1, 1, 1), [[0.5, 0.5, 0.5]]).validate("source")
        Traceback (most recent call last):
        ...
        trinodes.errors.StructureError: vertices[0]: vertex lies on the illuminant axis
        """
        if role not in _ROLE_CHECKS:
            raise ValueError(f"role must be one of {sorted(_ROLE_CHECKS)}, got {role!r}")
        issues = _shape_issues(self.black, self.white, self.vertices, self.names, self.turns_deg)
        issues = issues or _value_issues(self)
        if (working_space is not None and self.working_space is not None
                and working_space != self.working_space):
            issues.append(Issue("working_space",
                                f"structure is in {self.working_space!r} but the working space "
                                f"is {working_space!r}"))
        if not issues:
            for check in _ROLE_CHECKS[role]:
                issues += check(self)
        if issues:
            _raise(issues)
        return self

    # ---- JSON -----------------------------------------------------------------------------

    def to_dict(self) -> dict:
        """The JSON form of METHOD.md as plain Python values.

        ``names`` and ``turns_deg`` are written only when set, ``meta`` only when not empty.
        """
        d = {"trinodes_structure": STRUCTURE_VERSION,
             "working_space": self.working_space,
             "black": self.black.tolist(),
             "white": self.white.tolist(),
             "vertices": self.vertices.tolist()}
        if self.names is not None:
            d["names"] = list(self.names)
        if self.turns_deg is not None:
            d["turns_deg"] = self.turns_deg.tolist()
        if self.meta:
            d["meta"] = jsonable(self.meta)
        return d

    @classmethod
    def from_dict(cls, d, source: str | None = None) -> "Structure":
        """Parse the JSON form; any problem raises one :class:`StructureError`.

        Every problem found is reported, each with its field path; ``source`` (a file name)
        prefixes the message. Whatever ``d`` is, no other exception escapes. The result is
        valid as a target (finite numbers, non-degenerate axis).

        Examples
        --------
        >>> Structure.from_dict({"trinodes_structure": 1, "black": [0, 0, 0],
        ...                      "white": [1, 1, 1], "vertices": [[1, 0]]})
        Traceback (most recent call last):
        ...
        trinodes.errors.StructureError: vertices[0]: expected 3 numbers, got 2
        """
        issues = _header_issues(d)
        if issues and not isinstance(d, dict):
            _raise(issues, source)
        black = _parse_numbers(d["black"], "black", 3, issues) if "black" in d else None
        white = _parse_numbers(d["white"], "white", 3, issues) if "white" in d else None
        vertices = _parse_vertices(d["vertices"], issues) if "vertices" in d else None
        names = _parse_names(d.get("names"), issues)
        turns = d.get("turns_deg")
        turns = None if turns is None else _parse_numbers(turns, "turns_deg", None, issues)
        working_space = _parse_working_space(d.get("working_space"), issues)
        meta = _parse_meta(d.get("meta"), issues)
        if vertices is not None:
            issues += _shape_issues(np.zeros(3), np.zeros(3), vertices, names, turns)
        if black is not None and white is not None:
            issues += _axis_issues(black, white)
        if issues:
            _raise(issues, source)
        return cls(black, white, vertices, names, turns, meta, working_space)

    def save(self, path) -> None:
        """Write the JSON form to ``path`` atomically (temporary file, then ``os.replace``).

        The structure is validated as a target first, so a file on disk is always readable.
        """
        self.validate("target")
        write_json(path, self.to_dict(), "structure file", StructureError)

    @classmethod
    def load(cls, path) -> "Structure":
        """Read a structure file; unreadable or invalid files raise :class:`StructureError`.

        Examples
        --------
        >>> import tempfile, os
        >>> p = os.path.join(tempfile.mkdtemp(), "s.json")
        >>> Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]]).save(p)
        >>> Structure.load(p).k
        1
        """
        path = os.fspath(path)
        return cls.from_dict(read_json(path, "structure file", StructureError), source=path)

    # ---- comparison -----------------------------------------------------------------------

    def __eq__(self, other):
        if not isinstance(other, Structure):
            return NotImplemented
        same_turns = ((self.turns_deg is None and other.turns_deg is None)
                      or (self.turns_deg is not None and other.turns_deg is not None
                          and np.array_equal(self.turns_deg, other.turns_deg)))
        return (np.array_equal(self.black, other.black)
                and np.array_equal(self.white, other.white)
                and np.array_equal(self.vertices, other.vertices)
                and self.names == other.names and same_turns
                and self.working_space == other.working_space
                and jsonable(self.meta) == jsonable(other.meta))

    __hash__ = None
