"""Tests of trinodes.method.recolor: METHOD.md "Recoloring" and its required properties.

Tolerances: the numba kernel computes in float32 and agrees with the float64 reference to
1e-5 absolute (colours in [0, 1]); identities hold to 1e-5 as well.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trinodes.errors import StructureError
from trinodes.method.edit import edit_structure
from trinodes.method.frame import Frame
from trinodes.method.recolor import (
    KMAX,
    bracket,
    recolor,
    recolor_reference,
    recolor_warnings,
    vertex_rotations,
)
from trinodes.method.structure import Structure

PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")
TOL = 1e-5


def ring(k, offset_deg=10.0, r=0.3, h=None, black=(0, 0, 0), white=(1, 1, 1), spread=None):
    """A structure with ``k`` vertices at (optionally uneven) angles around the axis."""
    fr = Frame.from_axis(black, white)
    step = 360.0 / k
    angles = offset_deg + step * np.arange(k)
    if spread is not None:
        angles = angles + spread * step * np.sin(np.arange(k) * 2.3)
    h = 0.5 * fr.L if h is None else h
    verts = fr.from_cylindrical(np.radians(angles), np.full(k, r), np.full(k, h))
    return Structure(black, white, verts)


def rotate_about_axis(c, deg, frame):
    """Rotate colours about the axis of ``frame`` (Rodrigues)."""
    th, r, h = frame.to_cylindrical(c)
    return frame.from_cylindrical(th + math.radians(deg), r, h)


def polar(frame, n_theta, radii, h):
    """Colours on circles of the given radii at height ``h``: shape (len(radii), n_theta, 3)."""
    th = -math.pi + 2 * math.pi * np.arange(n_theta) / n_theta
    T, R = np.meshgrid(th, radii)
    return frame.from_cylindrical(T, R, np.full_like(T, h)).astype(np.float32), th


def max_jump(out, axis):
    """Largest distance between neighbouring outputs along ``axis`` (cyclic on the hue axis)."""
    d = np.diff(out, axis=axis, append=np.take(out, [0], axis=axis))
    return np.linalg.norm(d, axis=-1)


# --------------------------------------------------------------------------------------------
# identity


@pytest.mark.parametrize("name", PHOTOS)
@pytest.mark.parametrize("k", [1, 2, 3, 6])
def test_identity_on_photos(photo, name, k):
    img = photo(name, 8)
    s = ring(k, offset_deg=17.0 * k, spread=0.2)
    out = recolor(img, s, s)
    assert out.dtype == np.float32 and out.shape == img.shape
    assert np.abs(out - img).max() <= TOL
    sub = img[::4, ::4]
    assert np.abs(recolor_reference(sub, s, s) - sub).max() <= 1e-9


def test_identity_with_coloured_axis(photo):
    img = photo("oranges.jpg", 8)
    s = ring(3, black=(0.01, 0.02, 0.0), white=(1.1, 0.9, 0.7), r=0.2)
    assert np.abs(recolor(img, s, s) - img).max() <= TOL


# --------------------------------------------------------------------------------------------
# kernel against the reference


def random_pair(rng, k, axis_edit=False):
    s = ring(k, offset_deg=rng.uniform(-180, 180), r=rng.uniform(0.1, 0.4), spread=0.3,
             black=rng.uniform(0, 0.05, 3) if axis_edit else (0, 0, 0))
    edits = [{"triangle": i, "rotate_deg": float(rng.uniform(-0.3, 0.3) * 360 / k),
              "scale_radius": float(rng.uniform(0.0, 1.8)),
              "scale_height": float(rng.uniform(0.7, 1.3))} for i in range(k)]
    if axis_edit:
        edits.append({"white": rng.uniform(0.7, 1.2, 3).tolist()})
    return s, edit_structure(s, edits)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), k=st.sampled_from([1, 2, 3, 4, 6, KMAX, KMAX + 2]),
       axis_edit=st.booleans())
def test_kernel_matches_reference(seed, k, axis_edit):
    rng = np.random.default_rng(seed)
    s, t = random_pair(rng, k, axis_edit)
    c = rng.uniform(-0.1, 1.1, (500, 3)).astype(np.float32)
    assert np.abs(recolor(c, s, t) - recolor_reference(c, s, t)).max() <= TOL


def test_reference_follows_method_step_by_step():
    """One colour worked by hand from METHOD.md's formulas (steps 1-5)."""
    s = ring(3, offset_deg=0.0, r=0.4)
    t = edit_structure(s, [{"triangle": 0, "rotate_deg": 20, "scale_radius": 0.5},
                           {"triangle": 1, "scale_height": 1.2}])
    fs, ft = s.frame, t.frame
    c = fs.from_cylindrical(np.radians(50.0), 0.2, 0.7)
    th_v, r_v, h_v = fs.to_cylindrical(s.vertices)
    _, r_t, h_t = ft.to_cylindrical(t.vertices)
    alpha = 50.0 / 120.0                                     # between vertex 0 (0) and 1 (120)
    lam_t0, lam_t1 = 0.2 / r_v[0], 0.2 / r_v[1]
    r0, r1 = lam_t0 * r_t[0], lam_t1 * r_t[1]
    h0 = (0.7 - lam_t0 * h_v[0]) / fs.L * ft.L + lam_t0 * h_t[0]
    h1 = (0.7 - lam_t1 * h_v[1]) / fs.L * ft.L + lam_t1 * h_t[1]
    theta = math.radians(0 + 20 + alpha * (120 + 0 - 20))
    expected = ft.from_cylindrical(theta, (1 - alpha) * r0 + alpha * r1,
                                   (1 - alpha) * h0 + alpha * h1)
    np.testing.assert_allclose(recolor_reference(c[None], s, t)[0], expected, atol=1e-12)
    np.testing.assert_allclose(recolor(c[None].astype(np.float32), s, t)[0], expected,
                               atol=TOL)


# --------------------------------------------------------------------------------------------
# rotating every vertex = rotating every colour


@pytest.mark.parametrize("deg", [30.0, -100.0, 190.0, 400.0])
@pytest.mark.parametrize("k", [1, 2, 3, 6])
def test_uniform_rotation_rotates_colours(photo, deg, k):
    img = photo("coffee.png", 8)
    s = ring(k, offset_deg=5.0 * k, spread=0.2)
    t = edit_structure(s, [{"triangle": i, "rotate_deg": deg} for i in range(k)])
    expected = rotate_about_axis(img.astype(np.float64), deg, s.frame)
    assert np.abs(recolor(img, s, t) - expected).max() <= TOL
    assert np.abs(recolor_reference(img, s, t) - expected).max() <= 1e-9


# --------------------------------------------------------------------------------------------
# continuity: halving the sampling step halves the largest jump


EDITS = [{"triangle": 0, "rotate_deg": 40, "scale_radius": 1.6},
         {"triangle": 1, "rotate_deg": -25, "scale_radius": 0.0},   # onto the axis
         {"triangle": 2, "rotate_deg": 70, "scale_radius": 0.7, "scale_height": 1.3}]


def edited(k=3, edits=EDITS):
    s = ring(k, offset_deg=-35.0, r=0.3, spread=0.25)
    return s, edit_structure(s, edits[:k] if k <= 3 else edits)


def jump_ratio(fn, n):
    coarse, fine = fn(n), fn(2 * n)
    return coarse / fine


@pytest.mark.parametrize("k", [1, 2, 3])
def test_continuity_in_hue_everywhere_and_around_vertices(k):
    s, t = edited(k, [{"triangle": 0, "rotate_deg": 40, "scale_radius": 1.6},
                      {"triangle": 1, "rotate_deg": -25, "scale_radius": 0.0},
                      {"triangle": 2, "rotate_deg": 70, "scale_radius": 0.7}][:k])
    fr = s.frame
    h = 0.5 * fr.L

    def jumps(n, window=None):
        c, th = polar(fr, n, [0.05, 0.25], h)
        d = max_jump(recolor(c, s, t), axis=1)             # pair (j, j+1), cyclic
        if window is None:
            return d.max()
        centre = th + math.pi / n                          # the middle of each pair
        near = np.abs(np.angle(np.exp(1j * (centre - window)))) < 3 * 2 * math.pi / 720
        return d[:, near].max()

    assert 1.7 <= jump_ratio(jumps, 720) <= 2.3
    for th_i in s.angles():                                # at and around every vertex angle
        assert 1.7 <= jump_ratio(lambda n, th_i=th_i: jumps(n, th_i), 720) <= 2.3
    # across the wrap-around (theta = +-pi): the pair (last, first)
    def wrap(n):
        return max_jump(recolor(polar(fr, n, [0.25], h)[0], s, t), axis=1)[0, -1]
    assert 1.7 <= jump_ratio(wrap, 720) <= 2.3


def test_vertex_limits_from_both_sides():
    """At every theta_i the colour tends to the edited projection p'_i from both sides."""
    s, t = edited()
    fr = s.frame
    for th_i in s.angles():
        for r in (0.1, 0.3):
            c = fr.from_cylindrical(th_i + np.array([-1e-4, 0.0, 1e-4]), r, 0.6)
            out = recolor_reference(c, s, t)
            assert np.abs(out[0] - out[1]).max() < 1e-3 and np.abs(out[2] - out[1]).max() < 1e-3


def test_continuity_through_the_axis():
    """On the axis r = 0 maps to lambda_b b' + lambda_w w' whatever theta, continuously."""
    s, t = edited()
    fr = s.frame
    h = 0.4 * fr.L
    for direction in np.radians([0.0, 37.0, 101.0, -150.0]):
        def jumps(n, direction=direction):
            x = np.linspace(-0.2, 0.2, n + 1)              # a line through the axis
            e = math.cos(direction) * fr.u + math.sin(direction) * fr.v
            c = (fr.black + h * fr.a + x[:, None] * e).astype(np.float32)
            return max_jump(recolor(c, s, t), axis=0)[:-1].max()
        assert 1.7 <= jump_ratio(jumps, 400) <= 2.3
    # radius sweep down to 0, all hues
    def radial(n):
        c, _ = polar(fr, 360, np.linspace(0.0, 0.2, n + 1), h)
        return max_jump(recolor(c, s, t), axis=0)[:-1].max()
    assert 1.7 <= jump_ratio(radial, 200) <= 2.3
    axis_points = polar(fr, 360, [0.0], h)[0]
    out = recolor(axis_points, s, t)
    expected = t.black + (h / fr.L) * (t.white - t.black)  # lambda_b b' + lambda_w w'
    assert np.abs(out - expected).max() <= TOL


# --------------------------------------------------------------------------------------------
# turns_deg, folding, warnings


def test_turns_make_190_differ_from_minus_170():
    s = ring(3, offset_deg=0.0)
    t190 = edit_structure(s, [{"triangle": 0, "rotate_deg": 190}])
    t170 = edit_structure(s, [{"triangle": 0, "rotate_deg": -170}])
    np.testing.assert_allclose(t190.vertices, t170.vertices, atol=1e-12)   # same place
    assert np.degrees(vertex_rotations(s, t190))[0] == pytest.approx(190.0)
    assert np.degrees(vertex_rotations(s, t170))[0] == pytest.approx(-170.0)
    bare = t190.replace(turns_deg=None)                    # without turns: the short way
    assert np.degrees(vertex_rotations(s, bare))[0] == pytest.approx(-170.0)
    c, _ = polar(s.frame, 360, [0.2], 0.8)
    out190, out170 = recolor(c, s, t190), recolor(c, s, t170)
    assert np.abs(out190 - out170).max() > 0.05
    assert np.abs(recolor(c, s, bare) - out170).max() <= TOL
    assert np.abs(out190 - recolor_reference(c, s, t190)).max() <= TOL


def test_rotation_animates_smoothly_through_180():
    s = ring(1, offset_deg=0.0)
    c, _ = polar(s.frame, 360, [0.2], 0.8)
    outs = [recolor(c, s, edit_structure(s, [{"triangle": 0, "rotate_deg": d}]))
            for d in (179.0, 180.0, 181.0)]
    assert np.abs(outs[0] - outs[1]).max() < 0.01 and np.abs(outs[2] - outs[1]).max() < 0.01


def test_turns_of_a_whole_turn():
    s = ring(2, offset_deg=0.0)
    t = edit_structure(s, [{"triangle": 0, "rotate_deg": 360}, {"triangle": 1, "rotate_deg": 360}])
    assert np.degrees(vertex_rotations(s, t)).tolist() == pytest.approx([360.0, 360.0])
    img = polar(s.frame, 90, [0.2], 0.8)[0]
    np.testing.assert_allclose(recolor(img, s, t), img, atol=TOL)


@pytest.mark.parametrize("turns", [[360.0, 0.0, 0.0], [720.0, -360.0, 0.0]])
def test_source_with_whole_turns_is_its_own_identity(turns):
    """S' = S is the identity for every S, also one whose turns_deg are whole turns."""
    s0 = ring(3, offset_deg=10.0)
    s1 = edit_structure(s0, [{"triangle": i, "rotate_deg": t} for i, t in enumerate(turns)])
    np.testing.assert_allclose(s1.turns_deg, turns)
    np.testing.assert_allclose(s1.vertices, s0.vertices, atol=1e-12)
    assert np.abs(vertex_rotations(s1, s1)).max() <= 1e-12
    c = np.random.default_rng(0).uniform(0, 1, (10000, 3)).astype(np.float32)
    assert np.abs(recolor(c, s1, s1) - c).max() <= TOL
    assert np.abs(recolor_reference(c, s1, s1) - c).max() <= 1e-9
    # a trivial edit of such a structure is still the identity against it
    trivial = edit_structure(s1, [{"triangle": 1, "scale_height": 1.0}])
    assert np.abs(recolor(c, s1, trivial) - c).max() <= TOL
    # a structure file's turns without the edit history give the same result
    loaded = s0.replace(turns_deg=turns)
    assert np.abs(recolor(c, loaded, loaded) - c).max() <= TOL


def test_turns_are_relative_to_the_source():
    s0 = ring(3, offset_deg=10.0)
    c = np.random.default_rng(1).uniform(0, 1, (5000, 3)).astype(np.float32)
    # rotate 190, then 10 more from the edited structure: 10 degrees relative to it
    s1 = edit_structure(s0, [{"triangle": 0, "rotate_deg": 190}])
    s2 = edit_structure(s1, [{"triangle": 0, "rotate_deg": 10}])
    np.testing.assert_allclose(np.degrees(vertex_rotations(s0, s1)), [190, 0, 0], atol=1e-9)
    np.testing.assert_allclose(np.degrees(vertex_rotations(s1, s2)), [10, 0, 0], atol=1e-9)
    np.testing.assert_allclose(np.degrees(vertex_rotations(s0, s2)), [200, 0, 0], atol=1e-9)
    out1 = recolor(c, s0, s1)
    out2 = recolor(out1, s1, s2)
    assert np.abs(out2 - recolor_reference(out1, s1, s2)).max() <= TOL
    assert np.isfinite(out2).all() and np.abs(out2 - out1).max() < 0.2     # a small step
    # uniform rotations compose exactly: 190 then 10 is 200
    u1 = edit_structure(s0, [{"triangle": i, "rotate_deg": 190} for i in range(3)])
    u2 = edit_structure(u1, [{"triangle": i, "rotate_deg": 10} for i in range(3)])
    expected = rotate_about_axis(c.astype(np.float64), 200.0, s0.frame)
    assert np.abs(recolor(recolor(c, s0, u1), u1, u2) - expected).max() <= 2 * TOL
    assert np.abs(recolor(c, s0, u2) - expected).max() <= TOL
    # a whole turn first, then 10 degrees: the same as 10 degrees from the original
    w1 = edit_structure(s0, [{"triangle": 0, "rotate_deg": 360}])
    w2 = edit_structure(w1, [{"triangle": 0, "rotate_deg": 10}])
    direct = edit_structure(s0, [{"triangle": 0, "rotate_deg": 10}])
    np.testing.assert_allclose(np.degrees(vertex_rotations(w1, w2)), [10, 0, 0], atol=1e-9)
    assert np.abs(recolor(c, w1, w2) - recolor(c, s0, direct)).max() <= TOL
    # a target without turns: the short way round, whatever the source's turns
    assert np.degrees(vertex_rotations(s1, s1.replace(turns_deg=None)))[0] == pytest.approx(0.0)


@pytest.mark.parametrize("offset", [0.0, 90.0, 175.0])
def test_kernel_accuracy_for_large_sector_amplification(offset):
    """The documented bound: 1e-5 against the reference for |Q| = |1 + drho/delta| up to 50."""
    fr = Frame.from_axis()
    s = Structure((0, 0, 0), (1, 1, 1), fr.from_cylindrical(
        np.radians([offset, offset + 1.0, offset - 120.0]), np.full(3, 0.4), np.full(3, 0.8)))
    t = edit_structure(s, [{"triangle": 1, "rotate_deg": 49.0}])            # Q = 50
    rng = np.random.default_rng(2)
    th = np.radians(offset + rng.uniform(-0.1, 1.1, 20000))
    c = fr.from_cylindrical(th, rng.uniform(0.05, 0.5, th.size),
                            rng.uniform(0.0, 1.5, th.size)).astype(np.float32)
    assert np.abs(recolor(c, s, t) - recolor_reference(c, s, t)).max() <= TOL


def test_folding_warns_and_stays_continuous():
    s = ring(3, offset_deg=0.0)
    assert recolor_warnings(s, s) == []
    mild = edit_structure(s, [{"triangle": 0, "rotate_deg": 60}])
    assert recolor_warnings(s, mild) == []
    folded = edit_structure(s, [{"triangle": 0, "rotate_deg": 150}])  # past vertex 1 at 120
    warnings = recolor_warnings(s, folded)
    assert len(warnings) == 1 and "fold" in warnings[0] and "vertex 0" in warnings[0]
    named = s.replace(names=["red", "green", "blue"])
    assert "'red'" in recolor_warnings(named, folded.replace(names=named.names))[0]
    fr = s.frame
    def jumps(n):
        return max_jump(recolor(polar(fr, n, [0.25], 0.8)[0], s, folded), axis=1).max()
    assert 1.7 <= jump_ratio(jumps, 720) <= 2.3


def test_on_axis_target_vertex_desaturates():
    s = ring(3, offset_deg=0.0)
    t = edit_structure(s, [{"triangle": 0, "scale_radius": 0.0}])
    assert vertex_rotations(s, t)[0] == 0.0
    fr = s.frame
    c = fr.from_cylindrical(s.angles()[0], 0.2, 0.8)[None].astype(np.float32)
    out = recolor(c, s, t)
    _, r, _ = t.frame.to_cylindrical(out.astype(np.float64))
    assert r[0] <= TOL


# --------------------------------------------------------------------------------------------
# contract: errors, dtypes, shapes, input untouched


def test_errors():
    s = ring(3)
    with pytest.raises(StructureError, match="target.vertices: expected 3 vertices"):
        recolor(np.zeros((2, 3), np.float32), s, ring(2))
    grey = Structure((0, 0, 0), (1, 1, 1), [[0.9, 0.2, 0.2], [0.5, 0.5, 0.5]])
    with pytest.raises(StructureError, match=r"vertices\[1\]"):
        recolor(np.zeros((2, 3), np.float32), grey, grey)
    close = Structure((0, 0, 0), (1, 1, 1), [[0.9, 0.2, 0.2], [0.9, 0.2, 0.2001]])
    with pytest.raises(StructureError):
        recolor(np.zeros((2, 3), np.float32), close, close)
    with pytest.raises(ValueError):
        recolor(np.zeros((2, 4), np.float32), s, s)


def test_input_untouched_noncontiguous_and_dtypes(photo):
    img = np.array(photo("pigs.jpg", 8))
    before = img.copy()
    s, t = edited()
    view = img[:, ::2]                                       # non-contiguous
    out = recolor(view, s, t)
    assert np.array_equal(img, before)
    assert out.shape == view.shape and out.dtype == np.float32
    np.testing.assert_array_equal(out, recolor(np.ascontiguousarray(view), s, t))
    out64 = recolor(view.astype(np.float64), s, t)
    assert out64.dtype == np.float32
    np.testing.assert_array_equal(out64, out)
    assert recolor(np.zeros((0, 3), np.float32), s, t).shape == (0, 3)
    assert recolor(np.array([0.2, 0.3, 0.4]), s, t).shape == (3,)


def test_nan_gives_nan():
    s, t = edited()
    out = recolor(np.array([[np.nan, 0.2, 0.3], [0.2, 0.3, 0.4]], np.float32), s, t)
    assert np.isnan(out[0]).any() and np.isfinite(out[1]).all()


def test_bracket():
    i0, i1, alpha, delta = bracket(np.radians([10.0, 130.0, -100.0, 0.0]),
                                   np.radians([0.0, 120.0, 240.0 - 360.0]))
    assert i0.tolist() == [0, 1, 2, 0] and i1.tolist() == [1, 2, 0, 1]
    np.testing.assert_allclose(alpha, [10 / 120, 10 / 120, 20 / 120, 0.0])
    np.testing.assert_allclose(delta, np.radians([120.0] * 4))
    i0, i1, alpha, delta = bracket([1.0, -1.0], [0.5])
    assert i0.tolist() == i1.tolist() == [0, 0]
    np.testing.assert_allclose(delta, 2 * np.pi)
    np.testing.assert_allclose(alpha, [0.5 / (2 * np.pi), (2 * np.pi - 1.5) / (2 * np.pi)])
