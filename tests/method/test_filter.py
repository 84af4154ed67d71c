"""Tests of trinodes.method.filter: METHOD.md "Structural filtering".

Tolerance: kernel against reference 1e-5 absolute; in ``nearest`` mode colours whose two nearest
triangles are equally near to float32 rounding (squared distances within 3 ROUNDING |c - b|^2)
are left out of the comparison, since there the choice may legitimately differ. Exact ties
(closest points on the shared axis) are computed canonically and checked exactly.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trinodes.errors import StructureError
from trinodes.method.distance import nearest_triangle, triangle_distance
from trinodes.method.filter import (
    FILTER_MODES,
    closest_on_triangles,
    nearest_index,
    nearest_index_reference,
    structural_filter,
    structural_filter_reference,
)
from trinodes.method.frame import Frame
from trinodes.method.structure import Structure

TOL = 1e-5
ROUNDING = 1e-6  # float32 rounding of squared distances, relative to |c - b|^2 (with margin)
PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")


def ring(k, offset_deg=10.0, r=0.3, black=(0, 0, 0), white=(1, 1, 1), heights=None, seed=0):
    fr = Frame.from_axis(black, white)
    rng = np.random.default_rng(seed)
    angles = offset_deg + 360.0 / k * np.arange(k) + rng.uniform(-10, 10, k)
    h = fr.L * (rng.uniform(0.3, 0.8, k) if heights is None else np.asarray(heights))
    radii = r * rng.uniform(0.6, 1.4, k)
    return Structure(black, white, fr.from_cylindrical(np.radians(angles), radii, h))


def distances(c, s):
    c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
    return np.stack([triangle_distance(c, s.black, s.white, t)[0] for t in s.vertices])


def clear_of_ties(c, s, margin=3.0):
    """Colours whose nearest triangle is not within the tie band of another."""
    c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
    d2 = np.sort(distances(c, s) ** 2, axis=0)
    if s.k == 1:
        return np.ones(len(c), bool)
    band = margin * ROUNDING * np.einsum("nc,nc->n", c - s.black, c - s.black)
    return d2[1] - d2[0] > band


# --------------------------------------------------------------------------------------------
# the closest-point kernel


@pytest.mark.parametrize("s", [
    ring(3),
    ring(5, black=(0.02, 0.01, 0.0), white=(1.0, 0.9, 0.8), seed=3),
    Structure((0, 0, 0), (1, 1, 1), [[0.5, 0.5, 0.5], [1.3, 1.3, 1.3], [-0.2, -0.2, -0.2],
                                     [0.9, 0.1, 0.1], [2.0, -0.5, 0.3], [0.0, 0.0, 0.0]]),
], ids=["ring3", "coloured-axis", "flat-and-odd"])
def test_closest_point_matches_exact_distance(s):
    rng = np.random.default_rng(1)
    c = rng.uniform(-0.5, 1.5, (3000, 3)).astype(np.float32)
    P, d = closest_on_triangles(c, s)
    for j, t in enumerate(s.vertices):
        dr, Pr = triangle_distance(c.astype(np.float64), s.black, s.white, t)
        assert np.abs(P[j] - Pr).max() <= 1e-9 and np.abs(d[j] - dr).max() <= 1e-9


def test_nearest_index_matches_distance_module():
    s = ring(4, seed=7)
    c = np.random.default_rng(2).uniform(0, 1, (5000, 3)).astype(np.float32)
    idx = nearest_index(c, s)
    ref_idx, _ = nearest_triangle(c.astype(np.float64), s)
    ok = clear_of_ties(c, s)
    assert np.array_equal(idx[ok], ref_idx[ok])
    assert np.array_equal(idx[ok], nearest_index_reference(c, s)[ok])
    # exact ties (colours nearest to the shared axis: below black, above white) go to index 0
    below = np.array([[-0.3, -0.3, -0.3], [1.4, 1.5, 1.6]], np.float32)
    assert nearest_index(below, s).tolist() == [0, 0]
    assert nearest_index_reference(below, s).tolist() == [0, 0]


# --------------------------------------------------------------------------------------------
# ties: exact ties to the lowest index, no tolerance band


def test_colour_on_a_triangle_keeps_it_next_to_a_lower_index():
    """A colour on triangle 1, 1e-4..2e-3 in front of triangle 0, belongs to triangle 1."""
    from trinodes.method.layers import structure_layers, structure_layers_reference

    fr = Frame.from_axis()
    s = Structure((0, 0, 0), (1, 1, 1), fr.from_cylindrical(np.radians([0.0, 60.0]),
                                                            np.full(2, 0.4), np.full(2, 1.2)))
    c = fr.from_cylindrical(np.radians(60.0), np.array([1e-4, 5e-4, 1e-3, 2e-3]), 1.0)
    c32 = c.astype(np.float32)
    assert distances(c32, s)[1].max() < 1e-7 and distances(c32, s)[0].min() > 8e-5
    assert nearest_index(c32, s).tolist() == [1, 1, 1, 1]
    assert nearest_index_reference(c32, s).tolist() == [1, 1, 1, 1]
    assert nearest_triangle(c32, s)[0].tolist() == [1, 1, 1, 1]
    assert np.abs(structural_filter(c32, s, 0.0) - c32).max() <= 1e-6      # already on it
    assert np.abs(structural_filter_reference(c32, s, 0.0) - c32).max() <= 1e-7
    assert structure_layers(c32, s, 1, mode="nearest").tolist() == [1.0] * 4
    assert structure_layers_reference(c32, s, 1, mode="nearest").tolist() == [1.0] * 4


def behind_both(n=20000, seed=0):
    """Two triangles 90 degrees apart and colours behind both (closest points on the axis)."""
    fr = Frame.from_axis()
    s = Structure((0, 0, 0), (1, 1, 1), fr.from_cylindrical(np.radians([0.0, 90.0]),
                                                            np.array([0.3, 0.45]),
                                                            np.array([0.6, 1.1])))
    rng = np.random.default_rng(seed)
    c = fr.from_cylindrical(np.radians(rng.uniform(181, 269, n)), rng.uniform(0.01, 0.3, n),
                            rng.uniform(-0.3, 2.0, n))
    return s, c


def beyond_the_ends(k, n=4000, seed=0):
    """``k`` triangles and colours below black and above white (closest points black, white)."""
    s = ring(k, seed=k, heights=np.linspace(0.2, 0.8, k))
    fr = s.frame
    rng = np.random.default_rng(seed)
    h = np.where(rng.random(n) < 0.5, rng.uniform(-1.0, -0.2, n), fr.L + rng.uniform(0.2, 1.0, n))
    c = fr.from_cylindrical(rng.uniform(-np.pi, np.pi, n), rng.uniform(0.0, 0.05, n), h)
    return s, c


def greys(k, n=4000, seed=0):
    """``k`` triangles and exact float32 greys (r = g = b): on the axis, so on every triangle."""
    s = ring(k, seed=k + 10)
    v = np.random.default_rng(seed).uniform(0.0, 1.0, n) ** 3      # many dark ones
    return s, np.repeat(v[:, None], 3, axis=1).astype(np.float32)


@pytest.mark.parametrize("case", ["behind-2", "ends-3", "ends-6", "ends-9", "greys-4", "greys-9"])
def test_exact_ties_go_to_index_zero_in_every_path(case):
    from trinodes.method.distance import assign_accumulate
    from trinodes.method.layers import structure_layers, structure_layers_reference

    make = {"behind": lambda k: behind_both(), "ends": beyond_the_ends, "greys": greys}
    s, c = make[case.split("-")[0]](int(case[-1]))
    c32 = c.astype(np.float32)
    n = len(c)
    assert np.abs(distances(c32, s) - distances(c32, s)[0]).max() < 1e-12   # ties indeed
    zero = np.zeros(n, dtype=int)
    for pts in (c, c32):
        np.testing.assert_array_equal(nearest_triangle(pts, s)[0], zero)
        np.testing.assert_array_equal(nearest_index(pts, s), zero)
        np.testing.assert_array_equal(nearest_index_reference(pts, s), zero)
        labels = assign_accumulate(pts, np.ones(n), s.black, s.white, s.vertices)[0]
        np.testing.assert_array_equal(labels, zero)
    # the filter moves every colour with triangle 0's factor
    f = [0.25] + [3.0] * (s.k - 1)
    np.testing.assert_array_equal(structural_filter(c32, s, f), structural_filter(c32, s, 0.25))
    np.testing.assert_allclose(structural_filter_reference(c32, s, f),
                               structural_filter_reference(c32, s, 0.25), atol=1e-12)
    np.testing.assert_array_equal(structure_layers(c32, s, 0, mode="nearest"), np.ones(n))
    np.testing.assert_array_equal(structure_layers_reference(c32, s, 0, mode="nearest"),
                                  np.ones(n))


# --------------------------------------------------------------------------------------------
# factor 1 is the identity, factor 0 projects, factor f scales distances


@pytest.mark.parametrize("mode", sorted(FILTER_MODES))
@pytest.mark.parametrize("name", PHOTOS)
def test_factor_one_is_identity(photo, name, mode):
    img = photo(name, 8)
    s = ring(3, seed=len(name))
    assert np.array_equal(structural_filter(img, s, 1.0, mode), img)
    assert np.array_equal(structural_filter(img, s, [1.0, 1.0, 1.0], mode), img)


@pytest.mark.parametrize("k", [1, 2, 3, 6, 9])
def test_factor_zero_puts_colours_on_their_triangle(photo, k):
    img = photo("astronaut.png", 8).reshape(-1, 3)
    s = ring(k, seed=k)
    out = structural_filter(img, s, 0.0)
    _, d = nearest_triangle(out.astype(np.float64), s)
    assert d.max() <= TOL
    # each colour lands on (the closest point of) its own nearest triangle
    idx = nearest_index(img, s)
    P, _ = closest_on_triangles(img, s)
    ok = clear_of_ties(img, s)
    chosen = np.take_along_axis(P, idx[None, :, None], axis=0)[0]
    assert np.abs(out[ok] - chosen[ok]).max() <= TOL


def test_factor_scales_the_distance():
    s = ring(3, seed=4)
    c = np.random.default_rng(3).uniform(0, 1, (2000, 3)).astype(np.float32)
    idx = nearest_index(c, s)
    d = distances(c, s)
    for f in (0.5, 2.0, 3.0):
        out = structural_filter(c, s, f)
        d_out = distances(out, s)
        mine = np.take_along_axis(d_out, idx[None], 0)[0]
        np.testing.assert_allclose(mine, f * np.take_along_axis(d, idx[None], 0)[0], atol=TOL)


def test_per_triangle_factors():
    s = ring(3, seed=5)
    c = np.random.default_rng(4).uniform(0, 1, (3000, 3)).astype(np.float32)
    idx = nearest_index(c, s)
    f = [0.0, 1.0, 2.0]
    out = structural_filter(c, s, f)
    np.testing.assert_array_equal(out[idx == 1], c[idx == 1])           # factor 1 there
    for j in range(3):
        np.testing.assert_allclose(out[idx == j], structural_filter(c, s, f[j])[idx == j],
                                   atol=1e-6)


# --------------------------------------------------------------------------------------------
# kernel against the reference


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), k=st.sampled_from([1, 2, 3, 4, 5, 8, 9]),
       mode=st.sampled_from(sorted(FILTER_MODES)), per_triangle=st.booleans(),
       coloured_axis=st.booleans())
def test_kernel_matches_reference(seed, k, mode, per_triangle, coloured_axis):
    rng = np.random.default_rng(seed)
    axis = ((0.02, 0.0, 0.01), (1.1, 0.9, 0.8)) if coloured_axis else ((0, 0, 0), (1, 1, 1))
    s = ring(k, seed=seed % 1000, black=axis[0], white=axis[1])
    factor = rng.uniform(-0.5, 2.5, k).tolist() if per_triangle else float(rng.uniform(0, 2.5))
    sigma = float(rng.uniform(0.01, 0.2))
    c = rng.uniform(-0.2, 1.2, (800, 3)).astype(np.float32)
    out = structural_filter(c, s, factor, mode, sigma)
    ref = structural_filter_reference(c, s, factor, mode, sigma)
    ok = clear_of_ties(c, s) if mode == "nearest" else np.ones(len(c), bool)
    assert ok.mean() > 0.9
    assert np.abs(out[ok] - ref[ok]).max() <= TOL


# --------------------------------------------------------------------------------------------
# soft mode is continuous, nearest is not


def test_soft_is_continuous_where_nearest_jumps():
    s = ring(3, offset_deg=0.0, seed=6)
    fr = s.frame

    def sweep(n, mode):
        th = np.linspace(-math.pi, math.pi, n, endpoint=False)
        c = fr.from_cylindrical(th, np.full(n, 0.35), np.full(n, 0.9)).astype(np.float32)
        out = structural_filter(c, s, 0.2, mode, sigma=0.05)
        return np.linalg.norm(np.diff(out, axis=0), axis=1).max()

    soft = sweep(1000, "soft") / sweep(2000, "soft")
    nearest = sweep(1000, "nearest") / sweep(2000, "nearest")
    assert 1.7 <= soft <= 2.3
    assert nearest < 1.3                                    # a jump does not shrink


def test_soft_tends_to_nearest_for_small_sigma():
    s = ring(3, seed=8)
    c = np.random.default_rng(5).uniform(0, 1, (2000, 3)).astype(np.float32)
    d = np.sort(distances(c, s), axis=0)
    clear = d[1] - d[0] > 0.02
    a = structural_filter(c, s, 0.3, "soft", sigma=1e-3)
    b = structural_filter(c, s, 0.3, "nearest")
    assert np.abs(a[clear] - b[clear]).max() <= 1e-5


# --------------------------------------------------------------------------------------------
# contract


def test_parameters_are_checked():
    s = ring(3)
    c = np.zeros((4, 3), np.float32)
    with pytest.raises(StructureError, match="factor: expected one number or 3"):
        structural_filter(c, s, [1.0, 2.0])
    with pytest.raises(ValueError, match="factor"):
        structural_filter(c, s, float("nan"))
    with pytest.raises(ValueError, match="sigma"):
        structural_filter(c, s, 0.5, "soft", sigma=0.0)
    with pytest.raises(ValueError, match="mode"):
        structural_filter(c, s, 0.5, "nearest-ish")


def test_input_untouched_and_layouts(photo):
    img = np.array(photo("chelsea.png", 8))
    before = img.copy()
    s = ring(3)
    view = img[::2, ::3]
    out = structural_filter(view, s, 0.4)
    assert np.array_equal(img, before) and out.shape == view.shape and out.dtype == np.float32
    np.testing.assert_array_equal(out, structural_filter(np.ascontiguousarray(view), s, 0.4))
    assert structural_filter(np.zeros((0, 3)), s, 0.4).shape == (0, 3)
    nan = structural_filter(np.array([[np.nan, 0.1, 0.2]], np.float32), s, 0.4)
    assert np.isnan(nan).any()
