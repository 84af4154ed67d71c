"""Tests of trinodes.method.structure: the Structure value, its JSON form and its validation."""

import copy
import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trinodes.errors import StructureError, TrinodesError
from trinodes.method.frame import Frame
from trinodes.method.structure import Structure

EXAMPLE = {  # the example of METHOD.md, verbatim
    "trinodes_structure": 1, "working_space": "ACEScg",
    "black": [0, 0, 0], "white": [1, 1, 1],
    "vertices": [[0.8, 0.2, 0.1], [0.1, 0.6, 0.2], [0.1, 0.2, 0.7]],
    "names": ["orange", "green", "blue"],
    "turns_deg": [0, 0, 0],
    "meta": {"fit": {"iterations": 7, "converged": True, "share": [0.5, 0.3, 0.2]}},
}


def example(**changes):
    d = copy.deepcopy(EXAMPLE)
    for key, value in changes.items():
        if value is KeyError:
            d.pop(key, None)
        else:
            d[key] = value
    return d


def rgb_at(theta_deg, r=0.3, h=0.8):
    return Frame.from_axis().from_cylindrical(np.radians(theta_deg), r, h)


# ---- the value type --------------------------------------------------------------------------


def test_example_parses():
    s = Structure.from_dict(EXAMPLE)
    assert s.k == 3
    assert s.names == ["orange", "green", "blue"]
    assert s.working_space == "ACEScg"
    assert s.vertices.dtype == np.float64 and s.vertices.shape == (3, 3)
    assert s.turns_deg.tolist() == [0.0, 0.0, 0.0]
    assert s.meta["fit"]["iterations"] == 7


def test_cylindrical_properties_match_frame():
    s = Structure.from_dict(EXAMPLE)
    theta, r, h = Frame.from_axis(s.black, s.white).to_cylindrical(s.vertices)
    np.testing.assert_array_equal(s.angles(), theta)
    np.testing.assert_array_equal(s.radii(), r)
    np.testing.assert_array_equal(s.heights(), h)
    assert s.frame.L == pytest.approx(math.sqrt(3))


def test_coloured_axis_frame():
    s = Structure((0.01, 0.0, 0.02), (1.0, 0.8, 0.6), [[0.9, 0.3, 0.1]])
    expected = np.linalg.norm(np.subtract((1.0, 0.8, 0.6), (0.01, 0.0, 0.02)))
    assert s.frame.L == pytest.approx(expected)
    assert s.radii()[0] > 0


def test_with_angles_keeps_radius_and_height():
    s = Structure.from_dict(EXAMPLE)
    turned = s.with_angles(s.angles() + 0.5)
    np.testing.assert_allclose(turned.radii(), s.radii(), atol=1e-12)
    np.testing.assert_allclose(turned.heights(), s.heights(), atol=1e-12)
    np.testing.assert_allclose(np.cos(turned.angles() - s.angles()), math.cos(0.5), atol=1e-12)
    assert turned.names == s.names


def test_with_vertices_and_replace():
    s = Structure.from_dict(EXAMPLE)
    same_k = s.with_vertices(s.vertices * 0.5)
    assert same_k.names == s.names and same_k.turns_deg is not None
    other_k = s.with_vertices(s.vertices[:2])
    assert other_k.k == 2 and other_k.names is None and other_k.turns_deg is None
    renamed = s.replace(names=["a", "b", "c"])
    assert renamed.names == ["a", "b", "c"] and s.names == ["orange", "green", "blue"]
    with pytest.raises(StructureError, match="names"):
        s.replace(names=["a"])


def test_single_vertex_row_is_accepted():
    assert Structure((0, 0, 0), (1, 1, 1), [1, 0, 0]).k == 1


@pytest.mark.parametrize("kwargs, field", [
    ({"black": [0, 0]}, "black"),
    ({"white": [[1, 1, 1]]}, "white"),
    ({"vertices": np.zeros((2, 4))}, "vertices"),
    ({"vertices": np.zeros((0, 3))}, "vertices"),
    ({"names": ["a"]}, "names"),
    ({"turns_deg": [0.0]}, "turns_deg"),
])
def test_constructor_checks_shapes(kwargs, field):
    args = {"black": (0, 0, 0), "white": (1, 1, 1), "vertices": [[1, 0, 0], [0, 1, 0]]}
    args.update(kwargs)
    with pytest.raises(StructureError, match=rf"^{field}"):
        Structure(**args)


def test_constructor_rejects_non_numbers():
    with pytest.raises(StructureError):
        Structure("abc", (1, 1, 1), [[1, 0, 0]])


def test_equality():
    a, b = Structure.from_dict(EXAMPLE), Structure.from_dict(EXAMPLE)
    assert a == b
    assert a != a.with_angles(a.angles() + 0.1)
    assert a != a.replace(working_space=None)
    assert a != "not a structure"


# ---- JSON round trip -------------------------------------------------------------------------


def test_dict_round_trip():
    s = Structure.from_dict(EXAMPLE)
    d = s.to_dict()
    assert d["trinodes_structure"] == 1
    assert Structure.from_dict(d) == s
    assert Structure.from_dict(json.loads(json.dumps(d))) == s


def test_minimal_dict_round_trip():
    s = Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.2, 0.1]])
    d = s.to_dict()
    assert "names" not in d and "turns_deg" not in d and "meta" not in d
    assert d["working_space"] is None
    assert Structure.from_dict(d) == s


def test_meta_with_numpy_values_is_json_clean():
    s = Structure((0, 0, 0), (1, 1, 1), [[0.8, 0.2, 0.1]],
                  meta={"fit": {"share": np.array([1.0]), "n": np.int64(3), "ok": np.bool_(True),
                                "bad": float("nan")}})
    text = json.dumps(s.to_dict(), allow_nan=False)
    assert json.loads(text)["meta"]["fit"] == {"share": [1.0], "n": 3, "ok": True, "bad": None}


def test_save_load_round_trip(tmp_path):
    s = Structure.from_dict(EXAMPLE)
    path = tmp_path / "s.json"
    s.save(path)
    assert Structure.load(path) == s
    assert json.loads(path.read_text())["trinodes_structure"] == 1
    s2 = s.with_angles(s.angles() + 1.0)
    s2.save(str(path))  # overwrite
    assert Structure.load(str(path)) == s2
    assert os.listdir(tmp_path) == ["s.json"]  # no temporary file left behind


def test_save_refuses_invalid(tmp_path):
    s = Structure((0, 0, 0), (0, 0, 0), [[1, 0, 0]])
    with pytest.raises(StructureError, match="white"):
        s.save(tmp_path / "bad.json")
    assert os.listdir(tmp_path) == []


def test_save_is_atomic_on_failure(tmp_path, monkeypatch):
    path = tmp_path / "s.json"
    Structure.from_dict(EXAMPLE).save(path)
    before = path.read_text()

    def boom(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(StructureError, match="disk full"):
        Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]]).save(path)
    assert path.read_text() == before
    assert os.listdir(tmp_path) == ["s.json"]


def test_save_makes_folders_refuses_a_folder_and_follows_the_umask(tmp_path):
    s = Structure.from_dict(EXAMPLE)
    deep = tmp_path / "a" / "b" / "s.json"
    s.save(deep)
    assert Structure.load(deep) == s
    umask = os.umask(0o022)
    os.umask(umask)
    assert (deep.stat().st_mode & 0o777) == (0o666 & ~umask)
    with pytest.raises(StructureError, match="is a folder"):
        s.save(tmp_path / "a")


def test_load_errors(tmp_path):
    with pytest.raises(StructureError, match="cannot read"):
        Structure.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(StructureError, match="not valid JSON"):
        Structure.load(bad)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps(example(black=[0, 0])))
    with pytest.raises(StructureError, match=rf"^{wrong}: black: expected 3 numbers"):
        Structure.load(wrong)


def test_load_nan_constant_is_a_field_error(tmp_path):
    p = tmp_path / "nan.json"
    p.write_text(json.dumps(EXAMPLE).replace('"white": [1, 1, 1]', '"white": [1, NaN, 1]'))
    with pytest.raises(StructureError, match=r"white\[1\]: non-finite number"):
        Structure.load(p)


# ---- from_dict errors: one per problem, each naming its field -------------------------------


@pytest.mark.parametrize("d, message", [
    ([1, 2], r"^expected a JSON object, got array"),
    (None, r"^expected a JSON object, got null"),
    (example(trinodes_structure=2), r"^trinodes_structure: unsupported version 2"),
    (example(trinodes_structure="1"), r"^trinodes_structure: unsupported version"),
    (example(trinodes_structure=1.0), r"^trinodes_structure: unsupported version"),
    (example(trinodes_structure=True), r"^trinodes_structure: unsupported version"),
    (example(trinodes_structure=KeyError), r"^trinodes_structure: missing required key"),
    (example(black=KeyError), r"^black: missing required key"),
    (example(white=KeyError), r"^white: missing required key"),
    (example(vertices=KeyError), r"^vertices: missing required key"),
    (example(colour=[1]), r"^colour: unknown key"),
    (example(**{"a\nb": 1}), r"^'a\\nb': unknown key"),
    (example(black="0 0 0"), r"^black: expected an array of numbers, got string"),
    (example(black=[0, 0]), r"^black: expected 3 numbers, got 2"),
    (example(white=[1, "1", 1]), r"^white\[1\]: expected a number, got string"),
    (example(white=[1, True, 1]), r"^white\[1\]: expected a number, got boolean"),
    (example(white=[1, None, 1]), r"^white\[1\]: expected a number, got null"),
    (example(black=[0, float("nan"), 0]), r"^black\[1\]: non-finite number"),
    (example(white=[1, 1, float("inf")]), r"^white\[2\]: non-finite number"),
    (example(white=[1, 1, 10 ** 400]), r"^white\[2\]: non-finite number"),
    (example(vertices={"0": [1, 0, 0]}), r"^vertices: expected an array of vertices, got object"),
    (example(vertices=[]), r"^vertices: expected at least one vertex \(k >= 1\)"),
    (example(vertices=[[1, 0, 0], [1, 0], [0, 0, 1]], names=KeyError, turns_deg=KeyError),
     r"^vertices\[1\]: expected 3 numbers, got 2"),
    (example(vertices=[[1, 0, 0], 5, [0, 0, 1]]), r"^vertices\[1\]: expected an array of numbers"),
    (example(vertices=[[1, 0, 0], [0, 1, -float("inf")], [0, 0, 1]]),
     r"^vertices\[1\]\[2\]: non-finite number"),
    (example(names="abc"), r"^names: expected an array of strings, got string"),
    (example(names=["a", "b"]), r"^names: expected 3 names \(one per vertex\), got 2"),
    (example(names=["a", 2, "c"]), r"^names\[1\]: expected a string, got int"),
    (example(turns_deg=[0, 0]), r"^turns_deg: expected 3 numbers \(one per vertex\)"),
    (example(turns_deg=[0, "x", 0]), r"^turns_deg\[1\]: expected a number, got string"),
    (example(turns_deg=[0, float("nan"), 0]), r"^turns_deg\[1\]: non-finite number"),
    (example(turns_deg=7), r"^turns_deg: expected an array of numbers, got int"),
    (example(meta=[1]), r"^meta: expected an object, got array"),
    (example(working_space=3), r"^working_space: expected a string, got int"),
    (example(black=[0.5, 0.5, 0.5], white=[0.5, 0.5, 0.5]), r"^white: degenerate illuminant axis"),
])
def test_from_dict_errors(d, message):
    with pytest.raises(StructureError, match=message) as info:
        Structure.from_dict(d)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, TrinodesError)
    assert info.value.issues


def test_from_dict_reports_every_problem_with_source():
    d = example(black=[0, 0], names=["a"], meta=3)
    with pytest.raises(StructureError) as info:
        Structure.from_dict(d, source="look.json")
    text = str(info.value)
    assert text.startswith("look.json: ")
    for field in ("black:", "names:", "meta:"):
        assert field in text
    assert sorted(i.location for i in info.value.issues) == ["black", "meta", "names"]


def test_optional_null_values_are_absent():
    s = Structure.from_dict(example(names=None, turns_deg=None, meta=None, working_space=None))
    assert s.names is None and s.turns_deg is None and s.meta == {} and s.working_space is None


def test_from_dict_accepts_tuples_and_arrays():
    s = Structure.from_dict(example(black=(0, 0, 0), vertices=np.array(EXAMPLE["vertices"])))
    assert s.k == 3


# ---- validate() ------------------------------------------------------------------------------


def test_validate_target_accepts_vertex_on_axis():
    s = Structure((0, 0, 0), (1, 1, 1), [[0.5, 0.5, 0.5], [1, 0, 0]])
    assert s.validate("target") is s


def test_validate_source_vertex_on_axis():
    s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0.5, 0.5, 0.5]])
    with pytest.raises(StructureError,
                       match=r"^vertices\[1\]: vertex lies on the illuminant axis$"):
        s.validate("source")


def test_validate_source_vertex_on_coloured_axis():
    white = np.array([1.0, 0.8, 0.6])
    s = Structure((0, 0, 0), white, [[1, 0, 0], 0.3 * white])
    with pytest.raises(StructureError, match=r"vertices\[1\]: vertex lies on the illuminant axis"):
        s.validate("source")


@pytest.mark.parametrize("angles, close", [
    ((10.0, 10.05, 200.0), (1, 0)),
    ((359.95, 120.0, 0.02), (2, 0)),  # cyclically 0.07° apart
    ((0.0, 90.0, 90.0), (2, 1)),
])
def test_validate_source_angles_too_close(angles, close):
    s = Structure((0, 0, 0), (1, 1, 1), [rgb_at(a) for a in angles])
    i, j = close
    with pytest.raises(StructureError, match=rf"vertices\[{i}\]: vertex angle is within 0.1° of "
                                             rf"vertices\[{j}\]"):
        s.validate("source")
    s.validate("target")  # targets may do this


def test_validate_source_ok():
    s = Structure((0, 0, 0), (1, 1, 1), [rgb_at(a) for a in (0.0, 0.11, 180.0)])
    assert s.validate("source") is s


def test_validate_non_finite_and_degenerate():
    s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]], turns_deg=[0.0])
    s.vertices[0, 1] = np.nan
    with pytest.raises(StructureError, match=r"^vertices\[0\]\[1\]: non-finite number"):
        s.validate()
    s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]], turns_deg=[np.inf])
    with pytest.raises(StructureError, match=r"^turns_deg\[0\]: non-finite number"):
        s.validate()
    s = Structure((0.2, 0.2, 0.2), (0.2, 0.2, 0.2 + 1e-12), [[1, 0, 0]])
    with pytest.raises(StructureError, match=r"^white: degenerate illuminant axis"):
        s.validate()
    with pytest.raises(StructureError, match=r"^white: degenerate"):
        _ = s.frame


def test_validate_shapes_after_mutation():
    s = Structure((0, 0, 0), (1, 1, 1), [[1, 0, 0]])
    s.names = ["a", "b"]
    with pytest.raises(StructureError, match=r"^names: expected 1 names"):
        s.validate()


def test_validate_working_space():
    s = Structure.from_dict(EXAMPLE)
    s.validate(working_space="ACEScg")
    with pytest.raises(StructureError, match=r"^working_space: structure is in 'ACEScg' but the "
                                             r"working space is 'Linear Rec.709 \(sRGB\)'"):
        s.validate(working_space="Linear Rec.709 (sRGB)")
    s.replace(working_space=None).validate(working_space="anything")


def test_validate_unknown_role():
    with pytest.raises(ValueError):
        Structure.from_dict(EXAMPLE).validate("sauce")


# ---- hypothesis: from_dict raises only StructureError -----------------------------------------

json_leaves = (st.none() | st.booleans() | st.integers() | st.just(10 ** 400)
               | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=5))
json_values = st.recursive(
    json_leaves,
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=5), children,
                                                                      max_size=5),
    max_leaves=25)
field_values = {
    "trinodes_structure": st.just(1) | json_values,
    "working_space": st.text(max_size=8) | st.none() | json_values,
    "black": st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3)
    | json_values,
    "white": st.lists(st.floats(-2, 2) | json_leaves, min_size=2, max_size=4) | json_values,
    "vertices": st.lists(st.lists(st.floats(-2, 2) | json_leaves, min_size=2, max_size=4),
                         max_size=4) | json_values,
    "names": st.lists(st.text(max_size=3) | json_leaves, max_size=4) | json_values,
    "turns_deg": st.lists(st.floats() | json_leaves, max_size=4) | json_values,
    "meta": st.dictionaries(st.text(max_size=3), json_values, max_size=3) | json_values,
}
near_valid = st.fixed_dictionaries({}, optional={**field_values, "extra": json_values})


def _parse(d):
    try:
        s = Structure.from_dict(d)
    except StructureError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert isinstance(s, Structure)
    s.validate("target")
    assert Structure.from_dict(json.loads(json.dumps(s.to_dict(), allow_nan=False))) == s


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(json_values)
def test_random_json_raises_only_structure_error(d):
    _parse(d)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(near_valid)
def test_near_valid_json_raises_only_structure_error(d):
    _parse(d)


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(sorted(EXAMPLE)), json_values)
def test_one_bad_field_raises_only_structure_error(key, value):
    _parse(example(**{key: value}))
