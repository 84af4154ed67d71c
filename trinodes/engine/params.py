"""
Typed node parameters
=====================

Parameters are declared on a node with a type, a default, and ranges or choices. Each type checks a
JSON value and reports problems as :class:`~trinodes.errors.Issue` objects at the parameter's location.

Public API: :class:`Param`, :class:`Float`, :class:`Int`, :class:`Bool`, :class:`String`,
:class:`Choice`, :class:`Vector`, :class:`FloatOrList`, :class:`ColorSpace`, :class:`FilePath`,
:class:`JSONValue`, :data:`REQUIRED`, :class:`Params`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import Issue
from ..names import did_you_mean

__all__ = [
    "REQUIRED",
    "Param",
    "Float",
    "Int",
    "Bool",
    "String",
    "Choice",
    "Vector",
    "FloatOrList",
    "ColorSpace",
    "FilePath",
    "JSONValue",
    "Params",
]


class _Required:
    def __repr__(self):
        return "REQUIRED"


#: Default of a parameter that must be given.
REQUIRED = _Required()


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass
class Param:
    """Base parameter: a name, a default and a docstring; subclasses check values.

    ``check(value, where, ctx)`` returns a list of issues (empty when the value is valid); ``ctx``
    is the validation context (colour context, graph folder), which may be ``None``.
    """

    name: str
    default: object = None
    doc: str = ""
    type_name = "any"

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def check(self, value, where: str, ctx=None) -> list:
        return []

    def describe(self) -> dict:
        d = {"name": self.name, "type": self.type_name, "doc": self.doc}
        d["required"] = self.required
        if not self.required:
            d["default"] = self.default
        return d


@dataclass
class Float(Param):
    """A finite number, optionally within ``[min, max]``."""

    min: float | None = None
    max: float | None = None
    type_name = "number"

    def check(self, value, where, ctx=None):
        if not _is_number(value) or not math.isfinite(value):
            return [Issue(where, f"expected a finite number, got {value!r}")]
        return _range_issues(value, self.min, self.max, where)

    def describe(self):
        return {**super().describe(), "min": self.min, "max": self.max}


@dataclass
class Int(Param):
    """An integer, optionally within ``[min, max]``; ``allow`` lists words also accepted
    (``"auto"``)."""

    min: int | None = None
    max: int | None = None
    allow: tuple = ()
    type_name = "integer"

    def check(self, value, where, ctx=None):
        if isinstance(value, str) and value in self.allow:
            return []
        if isinstance(value, bool) or not isinstance(value, int):
            words = "".join(f" or {w!r}" for w in self.allow)
            return [Issue(where, f"expected an integer{words}, got {value!r}")]
        return _range_issues(value, self.min, self.max, where)

    def describe(self):
        d = {**super().describe(), "min": self.min, "max": self.max}
        if self.allow:
            d["allow"] = list(self.allow)
        return d


def _range_issues(value, lo, hi, where):
    if lo is not None and value < lo:
        return [Issue(where, f"{value!r} is below the minimum {lo!r}")]
    if hi is not None and value > hi:
        return [Issue(where, f"{value!r} is above the maximum {hi!r}")]
    return []


@dataclass
class Bool(Param):
    type_name = "boolean"

    def check(self, value, where, ctx=None):
        if not isinstance(value, bool):
            return [Issue(where, f"expected true or false, got {value!r}")]
        return []


@dataclass
class String(Param):
    type_name = "string"

    def check(self, value, where, ctx=None):
        if not isinstance(value, str):
            return [Issue(where, f"expected a string, got {value!r}")]
        return []


@dataclass
class Choice(Param):
    """One of a fixed set of strings."""

    choices: tuple = ()
    type_name = "choice"

    def check(self, value, where, ctx=None):
        if value not in self.choices:
            allowed = ", ".join(map(repr, self.choices))
            return [Issue(where, f"{value!r} is not one of {allowed}"
                                 f"{did_you_mean(value, self.choices)}")]
        return []

    def describe(self):
        return {**super().describe(), "choices": list(self.choices)}


@dataclass
class Vector(Param):
    """A list of ``length`` finite numbers (``length=None``: any non-empty length)."""

    length: int | None = 3
    min: float | None = None
    max: float | None = None
    type_name = "vector"

    def check(self, value, where, ctx=None):
        n = "" if self.length is None else f"{self.length} "
        if not isinstance(value, list) or not value or (
                self.length is not None and len(value) != self.length):
            return [Issue(where, f"expected a list of {n}numbers, got {value!r}")]
        for i, x in enumerate(value):
            if not _is_number(x) or not math.isfinite(x):
                return [Issue(f"{where}/{i}", f"expected a finite number, got {x!r}")]
            issues = _range_issues(x, self.min, self.max, f"{where}/{i}")
            if issues:
                return issues
        return []

    def describe(self):
        return {**super().describe(), "length": self.length}


@dataclass
class FloatOrList(Param):
    """A number, or a list of numbers (one per item, e.g. per triangle)."""

    min: float | None = None
    max: float | None = None
    type_name = "number or list"

    def check(self, value, where, ctx=None):
        if isinstance(value, list):
            if not value:
                return [Issue(where, "expected a number or a non-empty list of numbers")]
            for i, x in enumerate(value):
                issues = Float(self.name, min=self.min, max=self.max).check(x, f"{where}/{i}")
                if issues:
                    return issues
            return []
        return Float(self.name, min=self.min, max=self.max).check(value, where)


@dataclass
class ColorSpace(Param):
    """The name (or role, or alias) of a colour space of the graph's OCIO config.

    ``allow`` lists extra accepted words (``"auto"``); ``None`` means "the working space" when
    ``optional`` is set.
    """

    allow: tuple = ()
    optional: bool = False
    type_name = "colorspace"

    def check(self, value, where, ctx=None):
        if value is None and self.optional:
            return []
        if not isinstance(value, str):
            return [Issue(where, f"expected a colour space name, got {value!r}")]
        if value in self.allow or ctx is None or ctx.color is None:
            return []
        try:
            ctx.color.resolve_space(value)
        except Exception as exc:  # ColorError: message names the space and suggests matches
            return [Issue(where, str(exc))]
        return []


@dataclass
class FilePath(Param):
    """A file path; relative paths resolve against the graph file's folder.

    ``must_exist``: a file the node reads (``trinodes validate`` and ``render`` report it missing
    before any work). ``output``: a file the node writes (validation refuses two outputs, or an
    output and an input, naming the same file).
    """

    must_exist: bool = False
    optional: bool = False
    output: bool = False
    type_name = "path"

    def check(self, value, where, ctx=None):
        if value is None and self.optional:
            return []
        if not isinstance(value, str) or not value:
            return [Issue(where, f"expected a file path, got {value!r}")]
        return []


@dataclass
class JSONValue(Param):
    """Any JSON value, checked by a function ``validator(value, where) -> list[Issue]``."""

    validator: object = None
    type_name = "json"

    def check(self, value, where, ctx=None):
        return list(self.validator(value, where)) if self.validator else []


@dataclass
class Params:
    """The resolved parameter values of one node, by attribute or by item.

    Examples
    --------
    >>> p = Params({"stops": 1.0})
    >>> p.stops, p["stops"]
    (1.0, 1.0)
    """

    values: dict = field(default_factory=dict)

    def __getattr__(self, name):
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, name):
        return self.values[name]

    def get(self, name, default=None):
        return self.values.get(name, default)
