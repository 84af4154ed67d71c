"""Tests of trinodes.method.edit: edit_structure and its validation."""

import copy
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trinodes.errors import StructureError
from trinodes.method.edit import TRIANGLE_OPS, edit_structure, resolve_triangle
from trinodes.method.frame import Frame
from trinodes.method.recolor import recolor, vertex_rotations
from trinodes.method.structure import Structure


def base(**kw):
    fr = Frame.from_axis((0, 0, 0), (1, 1, 1))
    verts = fr.from_cylindrical(np.radians([0.0, 120.0, 240.0]), np.array([0.3, 0.25, 0.35]),
                                np.array([0.8, 0.9, 0.7]))
    args = dict(names=["red", "green", "blue"], meta={"fit": {"iterations": 3}},
                working_space="ACEScg")
    args.update(kw)
    return Structure((0, 0, 0), (1, 1, 1), verts, **args)


def cyl(s):
    return s.frame.to_cylindrical(s.vertices)


# --------------------------------------------------------------------------------------------
# triangle operations


def test_rotate_turns_red_towards_yellow_and_accumulates():
    s = base()
    t = edit_structure(s, [{"triangle": "red", "rotate_deg": 60}])
    th, r, h = cyl(t)
    th0, r0, h0 = cyl(s)
    assert math.degrees(th[0]) == pytest.approx(60.0)
    np.testing.assert_allclose([r[0], h[0]], [r0[0], h0[0]])
    rgb = t.vertices[0]
    assert rgb[0] > rgb[2] and rgb[1] > rgb[2] and abs(rgb[0] - rgb[1]) < 1e-9   # yellowish
    np.testing.assert_array_equal(t.vertices[1:], s.vertices[1:])
    assert t.turns_deg.tolist() == [60.0, 0.0, 0.0]
    t2 = edit_structure(t, [{"triangle": 0, "rotate_deg": 100}, {"triangle": 0, "rotate_deg": 30}])
    assert t2.turns_deg.tolist() == [190.0, 0.0, 0.0]
    assert math.degrees(cyl(t2)[0][0]) == pytest.approx(-170.0)
    assert math.degrees(vertex_rotations(s, t2)[0]) == pytest.approx(190.0)


def test_scale_radius_and_height():
    s = base()
    t = edit_structure(s, [{"triangle": 1, "scale_radius": 1.5, "scale_height": 0.5}])
    th, r, h = cyl(t)
    th0, r0, h0 = cyl(s)
    assert r[1] == pytest.approx(1.5 * r0[1]) and h[1] == pytest.approx(0.5 * h0[1])
    assert th[1] == pytest.approx(th0[1])
    grey = edit_structure(s, [{"triangle": 2, "scale_radius": 0}])
    assert cyl(grey)[1][2] == pytest.approx(0.0, abs=1e-12)      # on the axis: a valid target
    rotated = edit_structure(grey, [{"triangle": 2, "rotate_deg": 45}])
    np.testing.assert_array_equal(rotated.vertices[2], grey.vertices[2])
    assert rotated.turns_deg[2] == 45.0
    with pytest.raises(StructureError, match=r"edits\[0\].scale_radius: expected a number >= 0"):
        edit_structure(s, [{"triangle": 0, "scale_radius": -1}])


def test_set_vertex_updates_turns_by_the_wrapped_change():
    s = base()
    target = s.frame.from_cylindrical(np.radians(-150.0), 0.2, 0.6)
    t = edit_structure(s, [{"triangle": "red", "set_vertex": target.tolist()}])
    np.testing.assert_allclose(t.vertices[0], target)
    assert t.turns_deg[0] == pytest.approx(-150.0)
    # operations of one edit apply in a fixed order: set_vertex first
    t = edit_structure(s, [{"rotate_deg": 10, "set_vertex": target.tolist(), "triangle": 0}])
    assert math.degrees(cyl(t)[0][0]) == pytest.approx(-140.0)
    assert t.turns_deg[0] == pytest.approx(-140.0)
    assert list(TRIANGLE_OPS) == ["set_vertex", "scale_height", "scale_radius", "rotate_deg"]


# --------------------------------------------------------------------------------------------
# axis edits


def test_white_edit_scales_vertices_von_kries():
    s = base()
    w = [1.0, 0.9, 0.7]
    t = edit_structure(s, [{"white": w}])
    np.testing.assert_allclose(t.white, w)
    np.testing.assert_allclose(t.vertices, s.vertices * np.array(w))
    kept = edit_structure(s, [{"white": w, "keep_vertices": True}])
    np.testing.assert_array_equal(kept.vertices, s.vertices)
    black = edit_structure(s, [{"black": [0.02, 0.02, 0.03]}])
    np.testing.assert_array_equal(black.vertices, s.vertices)
    np.testing.assert_allclose(black.black, [0.02, 0.02, 0.03])


@pytest.mark.parametrize("edits", [
    [{"white": [1.0, 0.8, 0.6]}],
    [{"white": [0.6, 0.8, 1.0], "keep_vertices": True}],
    [{"black": [0.05, 0.0, 0.02]}, {"triangle": 0, "rotate_deg": 170},
     {"white": [1.0, 0.9, 0.9]}, {"triangle": 0, "rotate_deg": 20}],
])
def test_turns_track_the_target_angle_through_axis_edits(edits):
    s = base()
    t = edit_structure(s, edits)
    th_t, _, _ = t.frame.to_cylindrical(t.vertices)
    dth = np.angle(np.exp(1j * (s.angles() + np.radians(t.turns_deg) - th_t)))
    assert np.abs(dth).max() < 1e-9
    rho = vertex_rotations(s, t)
    np.testing.assert_allclose(rho, np.radians(t.turns_deg), atol=1e-9)


# --------------------------------------------------------------------------------------------
# validation


@pytest.mark.parametrize("edits, message", [
    ([{"triangle": 0, "rotate_deg": 10}, {"triangle": 1, "rotate_deg": "x"}],
     r"edits\[1\].rotate_deg: expected a number"),
    ([{"triangle": 0, "rotate_deg": True}], r"edits\[0\].rotate_deg: expected a number"),
    ([{"triangle": 0, "rotate_deg": float("inf")}], r"edits\[0\].rotate_deg: expected a finite"),
    ([{"triangle": 0, "spin": 3}], r"edits\[0\].spin: unknown key"),
    ([{"white": [1, 1, 1], "triangle_x": 1}], r"edits\[0\].triangle_x: unknown key"),
    ([{"triangle": "purple", "rotate_deg": 3}], r"edits\[0\].triangle: unknown triangle name"),
    ([{"triangle": 3, "rotate_deg": 3}], r"edits\[0\].triangle: index 3 out of range for k=3"),
    ([{"triangle": -1, "rotate_deg": 3}], r"edits\[0\].triangle: index -1 out of range"),
    ([{"triangle": 1.0, "rotate_deg": 3}], r"edits\[0\].triangle: expected a triangle index"),
    ([{"triangle": 0}], r"edits\[0\]: a triangle edit needs at least one of"),
    ([{"triangle": 0, "set_vertex": [1, 2]}], r"edits\[0\].set_vertex: expected 3 numbers"),
    ([{"triangle": 0, "set_vertex": [1, "a", 0]}], r"edits\[0\].set_vertex\[1\]"),
    ([{"white": [1, 1]}], r"edits\[0\].white: expected 3 numbers"),
    ([{"white": [1, 1, 1], "keep_vertices": "yes"}], r"edits\[0\].keep_vertices: expected true"),
    ([{"keep_vertices": True}], r"edits\[0\]: an axis edit needs white or black"),
    ([{"black": [0, 0, 0], "keep_vertices": True}], r"edits\[0\].keep_vertices: only applies"),
    ([{"black": [1, 1, 1]}], r"edits\[0\]: black and white coincide"),
    ([{"white": [0, 0, 1]}, {"white": [1, 1, 1]}], r"edits\[1\].white: von Kries"),
    ([3], r"edits\[0\]: expected an object"),
    ({"triangle": 0}, r"edits: expected a list"),
])
def test_invalid_edits_are_named(edits, message):
    with pytest.raises(StructureError, match=message):
        edit_structure(base(), edits)


def test_validation_happens_before_anything_is_applied():
    s = base()
    snapshot = copy.deepcopy(s)
    with pytest.raises(StructureError, match=r"edits\[2\]"):
        edit_structure(s, [{"triangle": 0, "rotate_deg": 10}, {"white": [1, 0.9, 0.8]},
                           {"triangle": 9, "rotate_deg": 1}])
    assert s == snapshot


def test_names_need_names():
    s = base(names=None)
    with pytest.raises(StructureError, match="has no names"):
        resolve_triangle(s, "red", "edits[0].triangle")


# --------------------------------------------------------------------------------------------
# result


def test_result_is_new_and_keeps_metadata():
    s = base()
    snapshot = copy.deepcopy(s)
    t = edit_structure(s, [{"triangle": 0, "rotate_deg": 10}, {"white": [1, 0.9, 0.8]}])
    assert s == snapshot and t is not s
    assert t.names == s.names and t.working_space == s.working_space and t.meta == s.meta
    t.meta["fit"]["iterations"] = 99
    assert s.meta["fit"]["iterations"] == 3
    assert edit_structure(s, []) == s.replace(turns_deg=np.zeros(3))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2), st.floats(-400, 400)), min_size=1, max_size=6))
def test_rotations_accumulate(rotations):
    s = base()
    t = edit_structure(s, [{"triangle": i, "rotate_deg": d} for i, d in rotations])
    expected = np.zeros(3)
    for i, d in rotations:
        expected[i] += d
    np.testing.assert_allclose(t.turns_deg, expected, atol=1e-9)
    np.testing.assert_allclose(vertex_rotations(s, t), np.radians(expected), atol=1e-9)
    np.testing.assert_allclose(cyl(t)[1], cyl(s)[1], atol=1e-12)


def test_edit_then_recolor_moves_the_vertex_colour():
    s = base()
    t = edit_structure(s, [{"triangle": "green", "rotate_deg": 30, "scale_radius": 1.2}])
    out = recolor(s.vertices.astype(np.float32), s, t)
    np.testing.assert_allclose(out, t.vertices, atol=1e-5)
