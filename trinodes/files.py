"""
Files: atomic replacement, identity and JSON reading
====================================================

Outputs are written to a temporary file beside the target (same extension, so writers that pick a
format by extension still work) and renamed over it only when complete: a failed render never leaves
a partial file nor destroys an existing one. A file's *identity* (its size and modification time)
goes into content keys and cache records, so an edited input is never served from a cache.

Public API: :func:`atomic_path`, :func:`atomic_write_text`, :func:`temp_name`,
:func:`file_identity`, :func:`stat_identity`, :func:`read_json`, :func:`write_json`.
"""

from __future__ import annotations

import contextlib
import json
import os
import uuid

from .errors import TrinodesError

__all__ = ["atomic_path", "atomic_write_text", "temp_name", "file_identity", "stat_identity",
           "read_json", "write_json"]


def temp_name(path: str) -> str:
    """A unique hidden temporary name beside ``path`` that keeps its extension."""
    folder, base = os.path.split(os.path.abspath(path))
    stem, ext = os.path.splitext(base)
    return os.path.join(folder, f".{stem}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}{ext}")


@contextlib.contextmanager
def atomic_path(path: str):
    """Yield a temporary path to write; on success it replaces ``path``, on error it is removed.

    Missing folders of ``path`` are made first (like ``mkdir -p``); an ``OSError`` says when
    they cannot be.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(str(target)) as tmp:
    ...     _ = pathlib.Path(tmp).write_text("done")
    >>> target.read_text()
    'done'
    """
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = temp_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise


def atomic_write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def file_identity(path: str) -> str:
    """Path, size and modification time of a file as one text (``PATH|missing`` when absent).

    Examples
    --------
    >>> file_identity("/no/such/file")
    '/no/such/file|missing'
    """
    try:
        st = os.stat(path)
    except OSError:
        return f"{path}|missing"
    return f"{os.path.abspath(path)}|{st.st_size}|{st.st_mtime_ns}"


def stat_identity(path: str):
    """``[size, mtime_ns]`` of a file, or ``None`` when it cannot be read (a JSON-able record).

    Examples
    --------
    >>> stat_identity("/no/such/file") is None
    True
    """
    try:
        st = os.stat(path)
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def read_json(path, what: str = "file", error=TrinodesError):
    """The JSON value in file ``path``; a file that does not read, or is not JSON, raises
    ``error`` (a :class:`~trinodes.errors.TrinodesError` class) with one line naming it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.json"
    >>> _ = target.write_text("[1,")
    >>> read_json(str(target), "lights file")
    Traceback (most recent call last):
    ...
    trinodes.errors.TrinodesError: ...a.json: not valid JSON: ...
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {exc.strerror}") from None
    except (ValueError, RecursionError) as exc:
        raise error(f"{path}: not valid JSON: {exc}") from None


def write_json(path, value, what: str = "file", error=TrinodesError) -> None:
    """Write ``value`` as indented JSON to ``path`` atomically, its folder made if needed; a
    folder in the way or a failed write raises ``error`` with one line naming ``what``.

    Examples
    --------
    >>> import tempfile, os
    >>> target = os.path.join(tempfile.mkdtemp(), "sub", "a.json")
    >>> write_json(target, {"a": 1}, "lights file")
    >>> read_json(target)
    {'a': 1}
    """
    text = json.dumps(value, indent=2, allow_nan=False) + "\n"
    path = os.fspath(path)
    if os.path.isdir(path):
        raise error(f"{path}: is a folder, not a {what}")
    try:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        atomic_write_text(path, text)
    except OSError as exc:
        raise error(f"{path}: cannot write the {what}: {exc.strerror or exc}") from None
