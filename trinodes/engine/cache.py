"""
Caches of node results
======================

Results are keyed by *content keys*: a hash of a node's op, resolved parameters, the keys of its
upstream nodes, the OCIO config's cache id and the working space. Equal keys mean equal results, so a
repeated sub-graph is computed once and an unchanged upstream node is not recomputed when only a
downstream parameter changed.

Public API: :class:`MemoryCache`, :func:`content_key`, :func:`value_nbytes`.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict

__all__ = ["MemoryCache", "content_key", "value_nbytes"]


def content_key(op: str, params: dict, upstream: dict, color_id: str, extra: str = "") -> str:
    """A stable hex digest of everything a node's result depends on.

    Examples
    --------
    >>> a = content_key("exposure", {"stops": 1}, {"image": "k0"}, "cfg")
    >>> a == content_key("exposure", {"stops": 1}, {"image": "k0"}, "cfg"), a == content_key(
    ...     "exposure", {"stops": 2}, {"image": "k0"}, "cfg")
    (True, False)
    """
    blob = json.dumps({"op": op, "params": params, "up": upstream, "color": color_id, "x": extra},
                      sort_keys=True, default=repr)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def value_nbytes(value) -> int:
    """Approximate memory held by a graph value."""
    for attr in ("pixels", "values"):
        arr = getattr(value, attr, None)
        if arr is not None and hasattr(arr, "nbytes"):
            return int(arr.nbytes)
    return 1024


class MemoryCache:
    """A least-recently-used map of content key → node outputs, bounded in bytes."""

    def __init__(self, max_bytes: int = 1 << 30):
        self.max_bytes = max_bytes
        self._items: OrderedDict = OrderedDict()
        self._sizes: dict = {}

    def get(self, key):
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key]
        return None

    def put(self, key, outputs: dict) -> None:
        size = sum(value_nbytes(v) for v in outputs.values())
        if size > self.max_bytes:
            return
        self._items[key] = outputs
        self._sizes[key] = size
        self._items.move_to_end(key)
        while sum(self._sizes.values()) > self.max_bytes:
            old, _ = self._items.popitem(last=False)
            self._sizes.pop(old)

    def __contains__(self, key):
        return key in self._items

    def __len__(self):
        return len(self._items)

    def clear(self):
        self._items.clear()
        self._sizes.clear()


class DiskCache:
    """A folder of results keyed by content keys, shared between renders and processes.

    Two kinds of entry, both plain JSON (never pickles):

    - the outputs of nodes that are expensive and small (``Node.disk_cache = True``, e.g. a fitted
      structure), so a later render, even in another process, does not recompute them;
    - a record for each sink (``write``) of the files it wrote and their size and time, so that
      re-rendering an unchanged graph skips sinks whose files are still as written, and with them
      everything upstream.

    Examples
    --------
    >>> import tempfile
    >>> cache = DiskCache(tempfile.mkdtemp())
    >>> cache.sink_is_current("k1")
    False
    """

    def __init__(self, folder: str):
        import os

        self.folder = os.path.abspath(folder)
        os.makedirs(self.folder, exist_ok=True)

    def _path(self, key: str, kind: str) -> str:
        import os

        return os.path.join(self.folder, f"{key}.{kind}.json")

    def _read(self, key, kind):
        try:
            with open(self._path(key, kind), encoding="utf-8") as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return None

    def _write(self, key, kind, data) -> None:
        from ..color.atomic import atomic_write_text

        atomic_write_text(self._path(key, kind), json.dumps(data))

    # -- node outputs --------------------------------------------------------------------------
    def get(self, key):
        """Outputs stored under ``key`` (structures only), or ``None``."""
        data = self._read(key, "outputs")
        if not isinstance(data, dict):
            return None
        from ..method.structure import Structure

        try:
            return {port: Structure.from_dict(value) for port, value in data.items()}
        except Exception:  # a damaged entry is a miss, never an error
            return None

    def put(self, key, outputs: dict) -> bool:
        """Store outputs that are all structures; returns whether they were stored."""
        from ..method.structure import Structure

        if not outputs or not all(isinstance(v, Structure) for v in outputs.values()):
            return False
        self._write(key, "outputs", {port: v.to_dict() for port, v in outputs.items()})
        return True

    # -- sinks ---------------------------------------------------------------------------------
    @staticmethod
    def _identity(path):
        import os

        try:
            st = os.stat(path)
        except OSError:
            return None
        return [st.st_size, st.st_mtime_ns]

    def record_sink(self, key: str, paths) -> None:
        """Remember that the sink with ``key`` wrote ``paths`` (as they are now)."""
        self._write(key, "sink", {p: self._identity(p) for p in paths})

    def sink_is_current(self, key: str) -> bool:
        """Whether a sink with ``key`` already wrote files that are still unchanged."""
        data = self._read(key, "sink")
        return bool(data) and all(self._identity(p) == ident for p, ident in data.items())
