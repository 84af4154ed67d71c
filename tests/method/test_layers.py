"""Tests of trinodes.method.layers: METHOD.md "Layers".

Tolerance: kernel against reference 1e-5 (soft), exact 0/1 agreement away from ties (nearest).
"""

import math

import numpy as np
import pytest

from trinodes.errors import StructureError
from trinodes.method.filter import nearest_index
from trinodes.method.frame import Frame
from trinodes.method.layers import LAYER_MODES, all_layers, structure_layers, structure_layers_reference
from trinodes.method.recolor import KMAX
from trinodes.method.structure import Structure

PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")


def ring(k, offset_deg=10.0, r=0.3, names=None, black=(0, 0, 0), white=(1, 1, 1)):
    fr = Frame.from_axis(black, white)
    angles = offset_deg + 360.0 / k * np.arange(k) + 7.0 * np.sin(np.arange(k))
    return Structure(black, white, fr.from_cylindrical(np.radians(angles), np.full(k, r),
                                                       np.full(k, 0.5 * fr.L)), names=names)


@pytest.mark.parametrize("name", PHOTOS)
@pytest.mark.parametrize("k", [1, 2, 3, 6])
def test_soft_layers_sum_to_one(photo, name, k):
    img = photo(name, 8)
    s = ring(k, offset_deg=11.0 * k)
    layers = all_layers(img, s)
    assert layers.shape == img.shape[:-1] + (k,) and layers.dtype == np.float32
    assert layers.min() >= -1e-6 and layers.max() <= 1 + 1e-6
    np.testing.assert_allclose(layers.sum(axis=-1), 1.0, atol=1e-5)
    assert (np.count_nonzero(layers > 1e-6, axis=-1) <= 2).all()      # at most i0 and i1
    np.testing.assert_allclose(structure_layers(img, s), 1.0, atol=1e-6)


@pytest.mark.parametrize("k", [1, 2, 3, 5, KMAX + 1])
@pytest.mark.parametrize("ramp", [False, True])
def test_soft_kernel_matches_reference(k, ramp):
    s = ring(k, black=(0.01, 0.0, 0.02), white=(1.0, 0.95, 0.85))
    c = np.random.default_rng(k).uniform(-0.1, 1.1, (3000, 3)).astype(np.float32)
    for triangles in (None, 0, [0, k - 1], list(range(0, k, 2))):
        a = structure_layers(c, s, triangles, chroma_ramp=ramp, min_chroma=0.05)
        b = structure_layers_reference(c, s, triangles, chroma_ramp=ramp, min_chroma=0.05)
        assert np.abs(a - b).max() <= 1e-5


@pytest.mark.parametrize("offset", [0.0, 90.0, 178.0, -178.0])
def test_soft_kernel_accuracy_for_narrow_sectors(offset):
    """The documented bound: 1e-5 for sectors of 15 degrees, colours 0.02 L off the axis."""
    fr = Frame.from_axis()
    s = Structure((0, 0, 0), (1, 1, 1), fr.from_cylindrical(
        np.radians([offset, offset + 15.0, offset - 120.0]), np.full(3, 0.4), np.full(3, 0.8)))
    rng = np.random.default_rng(3)
    th = np.radians(offset + rng.uniform(-1.5, 16.5, 20000))
    c = fr.from_cylindrical(th, rng.uniform(0.02 * fr.L, 0.5, th.size),
                            rng.uniform(0.0, 1.5, th.size)).astype(np.float32)
    assert np.abs(structure_layers(c, s, 1) - structure_layers_reference(c, s, 1)).max() <= 1e-5


def test_soft_layers_follow_the_bracketing():
    s = ring(3, offset_deg=0.0)
    fr = s.frame
    th = s.angles()
    order = np.argsort(th)
    a, b = th[order[0]], th[order[1]]
    c = fr.from_cylindrical(a + np.array([0.0, 0.25, 0.5, 0.999]) * (b - a), 0.2, 0.8)
    layers = all_layers(c.astype(np.float32), s)
    np.testing.assert_allclose(layers[:, order[0]], [1.0, 0.75, 0.5, 0.001], atol=1e-5)
    np.testing.assert_allclose(layers[:, order[1]], [0.0, 0.25, 0.5, 0.999], atol=1e-5)


def test_soft_layers_are_continuous():
    s = ring(3)
    fr = s.frame

    def jump(n):
        t = np.linspace(-math.pi, math.pi, n, endpoint=False)
        c = fr.from_cylindrical(t, np.full(n, 0.2), np.full(n, 0.8)).astype(np.float32)
        m = all_layers(c, s)
        return np.abs(np.diff(m, axis=0, append=m[:1])).max()

    assert 1.7 <= jump(720) / jump(1440) <= 2.3


def test_nearest_layers_are_the_hard_assignment(photo):
    img = photo("oranges.jpg", 8).reshape(-1, 3)
    s = ring(4)
    layers = all_layers(img, s, mode="nearest")
    assert set(np.unique(layers)) <= {0.0, 1.0}
    np.testing.assert_array_equal(layers.sum(axis=-1), 1.0)
    np.testing.assert_array_equal(layers.argmax(axis=-1), nearest_index(img, s))
    ref = structure_layers_reference(img, s, [1, 2], mode="nearest")
    np.testing.assert_array_equal(structure_layers(img, s, [1, 2], mode="nearest"), ref)


def test_chroma_ramp_spares_greys():
    s = ring(3)
    fr = s.frame
    r_min = 0.05 * fr.L
    radii = np.array([0.0, 0.25, 0.5, 1.0, 2.0]) * r_min
    c = fr.from_cylindrical(np.full(5, s.angles()[0]), radii, np.full(5, 0.8)).astype(np.float32)
    for mode in sorted(LAYER_MODES):
        m = structure_layers(c, s, 0, mode=mode, chroma_ramp=True, min_chroma=0.05)
        np.testing.assert_allclose(m, [0.0, 0.25, 0.5, 1.0, 1.0], atol=1e-5)


def test_selection_by_name_and_errors():
    s = ring(3, names=["orange", "green", "blue"])
    c = np.random.default_rng(0).uniform(0, 1, (100, 3)).astype(np.float32)
    np.testing.assert_array_equal(structure_layers(c, s, ["orange", 2]),
                                  structure_layers(c, s, [0, "blue"]))
    with pytest.raises(StructureError, match=r"triangles\[0\]: unknown triangle name 'red'"):
        structure_layers(c, s, "red")
    with pytest.raises(StructureError, match=r"triangles\[1\]: index 3 out of range for k=3"):
        structure_layers(c, s, [0, 3])
    with pytest.raises(ValueError, match="mode"):
        structure_layers(c, s, mode="fuzzy")
    with pytest.raises(ValueError, match="min_chroma"):
        structure_layers(c, s, chroma_ramp=True, min_chroma=0)
    grey = Structure((0, 0, 0), (1, 1, 1), [[0.9, 0.1, 0.1], [0.5, 0.5, 0.5]])
    with pytest.raises(StructureError):
        structure_layers(c, grey)                            # soft needs a valid source
    assert structure_layers(c, grey, 1, mode="nearest").shape == (100,)


def test_input_untouched_and_layouts(photo):
    img = np.array(photo("pigs.jpg", 8))
    before = img.copy()
    s = ring(3)
    view = img[:, ::2]
    m = structure_layers(view, s, 1)
    assert np.array_equal(img, before) and m.shape == view.shape[:-1]
    np.testing.assert_array_equal(m, structure_layers(np.ascontiguousarray(view), s, 1))
    assert structure_layers(np.zeros((0, 3)), s).shape == (0,)
