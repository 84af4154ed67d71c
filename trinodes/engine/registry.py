"""
Node registry
=============

Maps op names to node classes. The engine names no node: on the first look-up the package façade
(:func:`trinodes.load_builtin_nodes`) loads the built-in nodes, which register themselves, and
third-party packages add nodes through the entry-point group ``trinodes.nodes`` (an entry point may
name a module, a node class or a list of node classes). A plugin that fails to load is a
:class:`~trinodes.errors.PluginWarning`, never a crash.

Public API: :func:`register`, :func:`unregister`, :func:`get`, :func:`lookup`, :func:`ops`,
:func:`suggest`, :func:`load_plugins`, :data:`ENTRY_POINT_GROUP`. The table is a
:class:`~trinodes.names.NameTable`.
"""

from __future__ import annotations

import types
import warnings
from importlib.metadata import entry_points

from ..errors import PluginWarning
from ..names import NameTable, close_matches
from .node import Node

__all__ = ["register", "unregister", "get", "lookup", "ops", "suggest", "load_plugins",
           "ENTRY_POINT_GROUP", "registry"]

ENTRY_POINT_GROUP = "trinodes.nodes"
_REGISTRY = NameTable("op", suggest=3, listed=False)
_loaded = {"builtins": False, "plugins": False}


def register(cls):
    """Class decorator: add a node class to the registry under its ``op`` name.

    Examples
    --------
    >>> from trinodes.engine.node import ColorNode
    >>> @register
    ... class Identity(ColorNode):
    ...     '''Pass colour through.'''
    ...     op = "example_identity"
    ...     def apply(self, rgb, p, inputs, ctx, state=None):
    ...         return rgb
    >>> get("example_identity") is Identity
    True
    """
    if not (isinstance(cls, type) and issubclass(cls, Node)) or not cls.op:
        raise TypeError(f"{cls!r} is not a Node class with an op name")
    _REGISTRY[cls.op] = cls
    return cls


def unregister(op: str) -> None:
    """Remove the node class registered under ``op`` (no error when there is none).

    Examples
    --------
    >>> unregister("example_identity"); get("example_identity") is None
    True
    """
    _REGISTRY.pop(op, None)


def _ensure_loaded():
    if not _loaded["builtins"]:
        _loaded["builtins"] = True
        # the façade, at the top of the package, says where the built-in nodes are: the engine
        # below it names none (a function-level import: the façade imports the engine lazily)
        import trinodes

        trinodes.load_builtin_nodes()
    if not _loaded["plugins"]:
        _loaded["plugins"] = True
        load_plugins()


def registry() -> NameTable:
    """The op → class table (built-ins and plugins)."""
    _ensure_loaded()
    return _REGISTRY


def get(op: str):
    """The node class for ``op``, or ``None``."""
    return registry().get(op)


def lookup(op: str, where: str = ""):
    """The node class for ``op``, or an :class:`~trinodes.errors.Issue` at ``where`` naming the
    close matches (``unknown op 'colorspce' (did you mean 'colorspace'?)``)."""
    return registry().lookup(op, where)


def ops() -> list:
    """Sorted op names."""
    return sorted(registry())


def suggest(op: str) -> list:
    """Close matches for a mistyped op name."""
    return close_matches(op, ops(), n=3)


def load_plugins(group: str = ENTRY_POINT_GROUP) -> list:
    """Load node plugins from entry points; return the names loaded. Broken ones only warn."""
    loaded = []
    for ep in entry_points(group=group):
        try:
            obj = ep.load()
            classes = _node_classes(obj)
            if not classes:
                raise TypeError("it defines no Node classes")
            for cls in classes:
                register(cls)
            loaded.append(ep.name)
        except Exception as exc:  # a broken plugin must never stop trinodes
            warnings.warn(f"node plugin {ep.name!r} ({ep.value}) was skipped: {exc}",
                          PluginWarning, stacklevel=2)
    return loaded


def _node_classes(obj) -> list:
    if isinstance(obj, type) and issubclass(obj, Node):
        return [obj]
    if isinstance(obj, (list, tuple)):
        return [c for c in obj if isinstance(c, type) and issubclass(c, Node)]
    if isinstance(obj, types.ModuleType):
        return [c for c in vars(obj).values()
                if isinstance(c, type) and issubclass(c, Node) and c.op
                and c.__module__ == obj.__name__]
    return []
