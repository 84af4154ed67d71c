"""Value kinds registered from above, and the disk cache keeping the kinds that have a codec."""

import json

import pytest

import trinodes
from trinodes.color.image import Image, Mask
from trinodes.engine.cache import DiskCache
from trinodes.engine.kinds import IMAGE, MASK, accepts, codec, kind_of
from trinodes.method.structure import Structure

STRUCTURE = Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.3, 0.1], [0.2, 0.6, 0.2]])


def test_the_engine_knows_images_and_masks_and_the_nodes_add_structures():
    import numpy as np

    trinodes.load_builtin_nodes()
    assert kind_of(Image(np.zeros((2, 2, 3), np.float32), "ACEScg")) == IMAGE
    assert kind_of(Mask(np.zeros((2, 2), np.float32))) == MASK
    assert kind_of(STRUCTURE) == "structure" and codec("structure") is not None
    assert accepts(MASK, IMAGE) and not accepts(IMAGE, MASK) and not accepts("structure", IMAGE)
    with pytest.raises(TypeError, match="not a graph value"):
        kind_of(3.0)


def test_the_disk_cache_keeps_values_whose_kind_has_a_codec(tmp_path):
    trinodes.load_builtin_nodes()
    cache = DiskCache(str(tmp_path))
    assert cache.put("k1", {"structure": STRUCTURE})
    back = cache.get("k1")["structure"]
    assert back.to_dict() == STRUCTURE.to_dict()
    assert not cache.put("k2", {"value": 3.0}) and cache.get("k2") is None   # no kind
    entry = tmp_path / "k1.outputs.json"
    data = json.loads(entry.read_text())
    data["structure"]["kind"] = "no_such_kind"
    entry.write_text(json.dumps(data))
    assert cache.get("k1") is None                                           # a miss, no error
