"""
Render progress
===============

A progress bar on stderr while a render runs when stderr is a terminal; otherwise (a render farm's
log file) timestamped progress lines: one per frame of a shot, and one each 10 % of a single
frame's nodes. Then one summary line. Nothing at all when quiet.

Public API: :class:`Progress`, :data:`LOG_LEVELS`, :func:`compiling_notice`.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "LOG_LEVELS", "compiling_notice", "COMPILING"]

#: Log levels of the command line, least verbose first: ``error`` is ``--quiet`` (errors only),
#: ``warning`` adds warnings, ``info`` (the default) progress, the summary and the written files,
#: ``debug`` (``--verbose``) per-node timings and the colour set-up.
LOG_LEVELS = ("error", "warning", "info", "debug")

#: What :func:`compiling_notice` prints.
COMPILING = "compiling kernels for this machine, first run only"

_noticed = False


def _stamp() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S")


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
        Draw a live bar; default: whether ``stream`` is a terminal. Otherwise each step that is a
        frame (its label starts with ``"frame"``), and the first step past each tenth of the
        total, is a timestamped line.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> p = Progress(out)
    >>> p(0, 2, "fit"); p(1, 2, "write"); p.finish("2 nodes")
    >>> lines = out.getvalue().splitlines()
    >>> [line.split(" ", 1)[1] for line in lines[:2]]
    ['progress   0% 0/2 fit', 'progress  50% 1/2 write']
    >>> lines[-1].startswith("rendered 2 nodes in ")
    True
    """

    def __init__(self, stream=None, quiet: bool = False, interactive: bool | None = None):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.interactive = (not quiet) and (isatty() if interactive is None else interactive)
        self.start = time.perf_counter()
        self._width = 0
        self._decile = -1

    def __call__(self, done: int, total: int, label: str = "") -> None:
        if self.quiet:
            return
        if self.interactive:
            self._bar(done, total, label)
            return
        decile = 10 * done // max(total, 1)
        if decile > self._decile or label.startswith("frame"):
            self._decile = max(decile, self._decile)
            percent = 100 * done // max(total, 1)
            self.stream.write(f"{_stamp()} progress {percent:3d}% {done}/{total} {label}\n")
            self.stream.flush()

    def _bar(self, done, total, label):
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
