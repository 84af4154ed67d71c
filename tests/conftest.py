"""Test setup: ``tests/`` on ``sys.path`` (for ``synthetic``) and the ``photo`` fixture."""

import functools
import os
import sys

import numpy as np
import pytest

TESTS = os.path.dirname(os.path.abspath(__file__))
if TESTS not in sys.path:
    sys.path.insert(0, TESTS)

from synthetic import srgb_to_linear  # noqa: E402

DATA = os.path.join(TESTS, "data")
PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")


@functools.lru_cache(maxsize=None)
def _load_photo(name, step):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(os.path.join(DATA, name))
    if inp is None:
        raise FileNotFoundError(name)
    try:
        pixels = inp.read_image(0, 0, 0, 3, "uint8")
    finally:
        inp.close()
    linear = srgb_to_linear(pixels[..., :3] / 255.0)
    h, w = (linear.shape[0] // step) * step, (linear.shape[1] // step) * step
    # box downsampling in linear light
    small = linear[:h, :w].reshape(h // step, step, w // step, step, 3).mean(axis=(1, 3))
    small = np.ascontiguousarray(small, dtype=np.float32)
    small.flags.writeable = False
    return small


@pytest.fixture
def photo():
    """``photo(name, step=1)``: a test photograph as linear float32 ``(H, W, 3)``, read-only.

    ``step`` box-downsamples by an integer factor (in linear light) to keep tests fast.
    """
    return _load_photo
