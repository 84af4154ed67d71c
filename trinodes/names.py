"""
Name tables
===========

One type for every table that maps a name to something (the op registry, render qualities, preview
shapers, LUT formats, shot modes), in the spirit of colour-science's ``CanonicalMapping`` and
``validate_method``: a lookup gives the value, or an :class:`~trinodes.errors.Issue` that says the
name is unknown with the close matches (``difflib``) or the known names.

Public API: :class:`NameTable`, :class:`UnknownName`, :func:`close_matches`, :func:`did_you_mean`.

Examples
--------
>>> shapes = NameTable("shape", {"circle": 0, "square": 4})
>>> shapes.lookup("square")
4
>>> print(shapes.lookup("sqare", "--shape"))
--shape: unknown shape 'sqare' (did you mean 'square'?)
>>> print(shapes.lookup("hexagon", "--shape"))
--shape: unknown shape 'hexagon' (known: circle, square)
"""

from __future__ import annotations

import difflib
from collections.abc import MutableMapping

from .errors import Issue, ValidationError

__all__ = ["NameTable", "UnknownName", "close_matches", "did_you_mean"]


def close_matches(name, names, n: int = 1, cutoff: float = 0.6) -> list:
    """Up to ``n`` of ``names`` close to ``name`` (best first)."""
    return difflib.get_close_matches(str(name), [str(x) for x in names], n=n, cutoff=cutoff)


def did_you_mean(name, names, n: int = 1) -> str:
    """``" (did you mean 'x'?)"`` for the close matches of ``name`` in ``names``, else ``""``.

    Examples
    --------
    >>> did_you_mean("gian", ["gain", "gamma"])
    " (did you mean 'gain'?)"
    """
    close = close_matches(name, names, n)
    return f" (did you mean {', '.join(map(repr, close))}?)" if close else ""


class UnknownName(ValidationError, ValueError):
    """A name is not in its table (a :class:`ValidationError`, and a ``ValueError`` for the
    Python API's callers)."""


class NameTable(MutableMapping):
    """Names to values, whose lookups say what an unknown name may have meant.

    Parameters
    ----------
    what
        What the names name, for messages (``"op"``, ``"shaper"``).
    items
        The initial ``{name: value}``.
    extra
        Words accepted besides the names (``"auto"``), listed first among the known names.
    suggest
        How many close matches a message offers.
    listed
        Whether a message without a close match lists the known names.
    unknown
        The message's start, formatted with ``what`` and ``name`` (``name`` as its ``repr``).
    """

    def __init__(self, what: str, items=None, *, extra=(), suggest: int = 1, listed: bool = True,
                 unknown: str = "unknown {what} {name}"):
        self.what = what
        self.extra = tuple(extra)
        self.suggest = suggest
        self.listed = listed
        self.unknown = unknown
        self._items = dict(items or {})

    # -- mapping -------------------------------------------------------------------------------
    def __getitem__(self, name):
        return self._items[name]

    def __setitem__(self, name, value):
        self._items[name] = value

    def __delitem__(self, name):
        del self._items[name]

    def __iter__(self):
        return iter(self._items)

    def __len__(self):
        return len(self._items)

    def __repr__(self):
        return f"NameTable({self.what!r}, {sorted(self._items)})"

    # -- lookups -------------------------------------------------------------------------------
    def known(self) -> list:
        """The accepted words: ``extra``, then the names, sorted."""
        return list(self.extra) + sorted(self._items)

    def issue(self, name, where: str = "") -> Issue:
        """The issue of an unknown ``name`` at ``where``."""
        hint = did_you_mean(name, self.known(), self.suggest)
        if not hint and self.listed:
            hint = f" (known: {', '.join(self.known())})"
        return Issue(where, self.unknown.format(what=self.what, name=repr(name)) + hint)

    def lookup(self, name, where: str = ""):
        """The value of ``name``, or an :class:`Issue` at ``where`` when it is unknown (an
        ``extra`` word gives itself)."""
        if isinstance(name, str) and name in self._items:
            return self._items[name]
        if name in self.extra:
            return name
        return self.issue(name, where)

    def require(self, name, where: str = "", source: str | None = None):
        """The value of ``name``; raises :class:`UnknownName` (the issue at ``where``) else.

        Examples
        --------
        >>> NameTable("mode", {"soft": 1}).require("sotf", "mode")
        Traceback (most recent call last):
        ...
        trinodes.names.UnknownName: mode: unknown mode 'sotf' (did you mean 'soft'?)
        """
        value = self.lookup(name, where)
        if isinstance(value, Issue):
            raise UnknownName([value], source)
        return value

    def issues(self, name, where: str = "") -> list:
        """``[]`` for a known ``name``, else its one issue."""
        value = self.lookup(name, where)
        return [value] if isinstance(value, Issue) else []
