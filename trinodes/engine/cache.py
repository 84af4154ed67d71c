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
