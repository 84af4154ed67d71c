"""
Render progress
===============

A progress bar on stderr while a render runs when stderr is a terminal; otherwise (a render farm's
log file) timestamped progress lines: one per frame of a shot, and one each 10 % of a single
frame's nodes. Then one summary line. Nothing at all when quiet. :class:`Log` is what a command
prints at a log level (:data:`LOG_LEVELS`): errors, warnings, progress and results, debug details.

Public API: :class:`Progress`, :class:`Log`, :data:`LOG_LEVELS`, :func:`compiling_notice`,
:func:`quiet_notices`.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "Log", "LOG_LEVELS", "compiling_notice", "quiet_notices", "COMPILING"]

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


def quiet_notices() -> None:
    """No :func:`compiling_notice` in this process from now on (a command below ``info``)."""
    global _noticed
    _noticed = True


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


class Log:
    """What a command prints at log level ``level`` (one of :data:`LOG_LEVELS`).

    Warnings (``warning: ...``), information and debug lines go to stderr (``stream``, default
    ``sys.stderr`` when written); :meth:`output` (a written file's path) goes to stdout (``out``,
    default ``sys.stdout``) at ``info`` and ``debug``. Errors are the command line's to print,
    at every level.

    Examples
    --------
    >>> import io
    >>> err, out = io.StringIO(), io.StringIO()
    >>> log = Log("warning", err, out)
    >>> log.warning("clipped"); log.info("3 nodes"); log.output("out.exr")
    >>> err.getvalue(), out.getvalue()
    ('warning: clipped\\n', '')
    >>> Log("debug").enabled("info"), Log("error").enabled("warning")
    (True, False)
    """

    def __init__(self, level: str = "info", stream=None, out=None):
        if level not in LOG_LEVELS:
            raise ValueError(f"unknown log level {level!r} (expected one of {', '.join(LOG_LEVELS)})")
        self.level = level
        self._stream = stream
        self._out = out

    @property
    def stream(self):
        return self._stream or sys.stderr

    def enabled(self, level: str) -> bool:
        """Whether messages of ``level`` are printed."""
        return LOG_LEVELS.index(level) <= LOG_LEVELS.index(self.level)

    def _write(self, level, text, stream) -> None:
        if self.enabled(level):
            stream.write(text + "\n")
            stream.flush()

    def warning(self, message: str) -> None:
        self._write("warning", f"warning: {message}", self.stream)

    def info(self, message: str) -> None:
        self._write("info", message, self.stream)

    def debug(self, message: str) -> None:
        self._write("debug", message, self.stream)

    def output(self, path: str) -> None:
        """A file the command wrote, on stdout (one path a line)."""
        self._write("info", str(path), self._out or sys.stdout)

    def progress(self) -> Progress:
        """The render's :class:`Progress`: silent below ``info``."""
        return Progress(self.stream, quiet=not self.enabled("info"))
