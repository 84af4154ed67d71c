"""
Exceptions
==========

The typed exception hierarchy of trinodes. Every error a user can cause derives from
:class:`TrinodesError`; the command line turns these into one-line messages and exit code 2.

Public API: :class:`TrinodesError`, :class:`ValidationError`, :class:`Issue`,
:class:`ColorError`, :class:`ImageIOError`, :class:`StructureError`, :class:`NodeError`,
:class:`FrameError`, :class:`PluginWarning`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "TrinodesError",
    "Issue",
    "ValidationError",
    "ColorError",
    "ImageIOError",
    "StructureError",
    "NodeError",
    "FrameError",
    "PluginWarning",
]


class TrinodesError(Exception):
    """Base class of every error caused by bad input (graph, parameters, files)."""


@dataclass(frozen=True)
class Issue:
    """One validation problem: a JSON-pointer-like location and a plain message."""

    location: str
    message: str

    def __str__(self) -> str:
        return f"{self.location}: {self.message}" if self.location else self.message


class ValidationError(TrinodesError):
    """A graph (or structure) file has one or more problems, all collected in ``issues``."""

    def __init__(self, issues, source: str | None = None):
        self.issues = list(issues)
        self.source = source
        super().__init__(self._text())

    def _text(self) -> str:
        prefix = f"{self.source}: " if self.source else ""
        return "\n".join(prefix + str(issue) for issue in self.issues)


class ColorError(TrinodesError):
    """An OCIO config, colour space, look or transform cannot be resolved or applied."""


class ImageIOError(TrinodesError):
    """An image cannot be read or written."""


class StructureError(TrinodesError):
    """A triangular structure is invalid for the way it is used."""


class NodeError(TrinodesError):
    """A node failed on its inputs at render time (named node, plain message; ``field``: the
    parameter it is about, named as validation names it: ``/nodes/NODE/params/FIELD``)."""

    def __init__(self, node: str, message: str, field: str | None = None):
        self.node = node
        where = f"/nodes/{node}" + (f"/params/{field}" if field else "")
        super().__init__(f"{where}: {message}")


class FrameError(TrinodesError):
    """A frame of a sequence render failed (named frame, the frame's one-line message)."""

    def __init__(self, frame: int, message: str):
        self.frame = frame
        self.message = message
        super().__init__(f"frame {frame}: {message}")

    def __reduce__(self):  # survives the trip back from a worker process
        return FrameError, (self.frame, self.message)


class PluginWarning(UserWarning):
    """A node plugin could not be loaded; it is skipped."""
