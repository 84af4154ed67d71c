"""
Render progress on the terminal
===============================

A progress bar on stderr while a render runs, when stderr is a terminal; otherwise a single
summary line at the end; nothing when quiet.

Public API: :class:`Progress`, :func:`compiling_notice`.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "compiling_notice", "COMPILING"]

#: What :func:`compiling_notice` prints.
COMPILING = "compiling kernels for this machine, first run only"

_noticed = False


def compiling_notice(stream=None) -> None:
    """Say once per process, on stderr, that kernels are being compiled (called by the kernels).

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> compiling_notice(out)
    >>> compiling_notice(out)
    >>> out.getvalue().count(COMPILING) <= 1
    True
    """
    global _noticed
    if _noticed:
        return
    _noticed = True
    stream = stream or sys.stderr
    stream.write(COMPILING + "\n")
    stream.flush()


class Progress:
    """Report ``(done, total, label)`` steps of a render.

    Parameters
    ----------
    stream
        Where to write (default ``sys.stderr``).
    quiet
        Write nothing at all.
    interactive
        Draw a live bar; default: whether ``stream`` is a terminal.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> p = Progress(out)
    >>> p(0, 2, "fit"); p(1, 2, "write"); p.finish("2 nodes")
    >>> out.getvalue().startswith("rendered 2 nodes in ")
    True
    """

    def __init__(self, stream=None, quiet: bool = False, interactive: bool | None = None):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.interactive = (not quiet) and (isatty() if interactive is None else interactive)
        self.start = time.perf_counter()
        self._width = 0

    def __call__(self, done: int, total: int, label: str = "") -> None:
        if not self.interactive:
            return
        width = 30
        filled = int(width * done / max(total, 1))
        line = f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label}"[:120]
        self._width = max(self._width, len(line))
        self.stream.write(line.ljust(self._width))
        self.stream.flush()

    def finish(self, summary: str) -> None:
        """End the bar and print the one-line summary."""
        if self.quiet:
            return
        if self.interactive:
            self.stream.write("\r" + " " * self._width + "\r")
        seconds = time.perf_counter() - self.start
        self.stream.write(f"rendered {summary} in {seconds:.2f} s\n")
        self.stream.flush()
