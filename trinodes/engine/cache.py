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
import os
from collections import OrderedDict

from ..errors import TrinodesError
from ..files import atomic_write_text, stat_identity
from .kinds import codec, kind_of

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
    """A least-recently-used map of content key → node outputs, bounded in bytes.

    Outputs larger than ``max_item_bytes`` are not kept: a whole-frame image held here would
    outlive its last consumer in the render (which the executor frees) and count in the peak
    memory of every large graph; re-rendering recomputes it. The default keeps a 2K float32
    frame (25 MiB) and structures, not a UHD one (95 MiB).
    """

    def __init__(self, max_bytes: int = 1 << 30, max_item_bytes: int = 64 << 20):
        self.max_bytes = max_bytes
        self.max_item_bytes = max_item_bytes
        self._items: OrderedDict = OrderedDict()
        self._sizes: dict = {}

    def get(self, key):
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key]
        return None

    def put(self, key, outputs: dict) -> None:
        size = sum(value_nbytes(v) for v in outputs.values())
        if size > min(self.max_bytes, self.max_item_bytes):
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
      structure), so a later render, even in another process, does not recompute them; values
      of a kind registered with a codec (:func:`~trinodes.engine.kinds.register_kind`), each
      stored with its kind's name;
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
        self.folder = os.path.abspath(folder)
        try:
            os.makedirs(self.folder, exist_ok=True)
        except OSError as exc:
            raise TrinodesError(f"cache folder {folder}: cannot make it: "
                                f"{exc.strerror or exc}") from None

    def _path(self, key: str, kind: str) -> str:
        return os.path.join(self.folder, f"{key}.{kind}.json")

    def _read(self, key, kind):
        try:
            with open(self._path(key, kind), encoding="utf-8") as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return None

    def _write(self, key, kind, data) -> None:
        atomic_write_text(self._path(key, kind), json.dumps(data))

    # -- node outputs --------------------------------------------------------------------------
    def get(self, key):
        """Outputs stored under ``key``, or ``None``."""
        data = self._read(key, "outputs")
        if not isinstance(data, dict):
            return None
        try:
            return {port: codec(entry["kind"]).decode(entry["value"])
                    for port, entry in data.items()}
        except Exception:  # a damaged entry, or one of a kind not registered, is a miss
            return None

    def put(self, key, outputs: dict) -> bool:
        """Store outputs whose kinds all have a codec; returns whether they were stored."""
        kinds = {}
        for port, value in outputs.items():
            try:
                kinds[port] = kind_of(value)
            except TypeError:
                return False
        if not outputs or any(codec(k) is None for k in kinds.values()):
            return False
        self._write(key, "outputs", {port: {"kind": kinds[port],
                                            "value": codec(kinds[port]).encode(value)}
                                     for port, value in outputs.items()})
        return True

    # -- sinks ---------------------------------------------------------------------------------
    def record_sink(self, key: str, paths) -> None:
        """Remember that the sink with ``key`` wrote ``paths`` (as they are now)."""
        self._write(key, "sink", {p: stat_identity(p) for p in paths})

    def sink_is_current(self, key: str) -> bool:
        """Whether a sink with ``key`` already wrote files that are still unchanged."""
        data = self._read(key, "sink")
        return bool(data) and all(stat_identity(p) == ident for p, ident in data.items())
