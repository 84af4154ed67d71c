"""Tests of trinodes.method.distance against independent brute-force references."""

import numpy as np
import pytest

from trinodes.method.distance import (
    assign_accumulate,
    nearest_margins,
    nearest_triangle,
    structure_params,
    triangle_distance,
)
from trinodes.method.frame import Frame
from trinodes.method.structure import Structure

RNG = np.random.default_rng(1234)


# ---- references ------------------------------------------------------------------------------


def _segment(p, a, b):
    e = b - a
    ee = e @ e
    t = 0.0 if ee == 0 else np.clip((p - a) @ e / ee, 0.0, 1.0)
    return a + t * e


def reference(p, a, b, c):
    """Closest point by candidates: the plane projection if it falls inside, and three edges."""
    p, a, b, c = (np.asarray(x, dtype=np.float64) for x in (p, a, b, c))
    candidates = [_segment(p, a, b), _segment(p, b, c), _segment(p, c, a)]
    n = np.cross(b - a, c - a)
    if n @ n > 1e-24 * max((b - a) @ (b - a), 1e-300) * max((c - a) @ (c - a), 1e-300):
        q = p - ((p - a) @ n) / (n @ n) * n
        uv = np.linalg.lstsq(np.stack([b - a, c - a], axis=1), q - a, rcond=None)[0]
        if uv.min() >= 0 and uv.sum() <= 1:
            candidates.append(q)
    d = [np.linalg.norm(p - q) for q in candidates]
    i = int(np.argmin(d))
    return d[i], candidates[i]


def dense_distance(p, a, b, c, n=400):
    """Distance to a dense barycentric sampling of the triangle (an upper bound)."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = i + j <= n
    u, v = i[keep] / n, j[keep] / n
    pts = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    return np.sqrt(((pts - p) ** 2).sum(axis=1)).min()


def barycentric(P, a, b, c):
    uv = np.linalg.lstsq(np.stack([b - a, c - a], axis=1), P - a, rcond=None)[0]
    return np.array([1 - uv.sum(), uv[0], uv[1]])


TRIANGLES = [
    ((0, 0, 0), (1, 1, 1), (0.9, 0.2, 0.1)),
    ((0, 0, 0), (1, 0.8, 0.6), (0.2, 0.7, 0.1)),
    ((0.05, 0.02, 0.0), (2.0, 2.0, 2.0), (0.1, 0.2, 3.5)),  # vertex above the white point
    ((0, 0, 0), (1, 1, 1), (0.01, 0.0, 0.0)),                # skinny: vertex near black
]


# ---- triangle_distance -----------------------------------------------------------------------


@pytest.mark.parametrize("tri", TRIANGLES)
def test_random_points_match_reference(tri):
    a, b, c = (np.array(x, dtype=np.float64) for x in tri)
    pts = RNG.uniform(-1.0, 2.5, (400, 3))
    d, P = triangle_distance(pts, a, b, c)
    for p, di, Pi in zip(pts, d, P, strict=False):
        dr, Pr = reference(p, a, b, c)
        assert di == pytest.approx(dr, abs=1e-12)
        np.testing.assert_allclose(Pi, Pr, atol=1e-9)


def test_dense_sampling_agrees():
    a, b, c = (np.array(x, dtype=np.float64) for x in TRIANGLES[1])
    pts = RNG.uniform(-0.5, 1.5, (12, 3))
    d, _ = triangle_distance(pts, a, b, c)
    for p, di in zip(pts, d, strict=False):
        dd = dense_distance(p, a, b, c)
        assert di <= dd + 1e-12
        assert dd - di < 2.0 / 400  # within the sampling step


def _region_points(a, b, c):
    """Points whose closest feature is known: (point, feature) with feature a vertex index,
    an edge (i, j) or "face"."""
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    corners = [a, b, c]
    centroid = (a + b + c) / 3
    out = []
    for i, q in enumerate(corners):
        for off in (0.0, 0.3, -0.3):
            out.append((q + 0.5 * (q - centroid) + off * n, i))
    for i, j in ((0, 1), (1, 2), (2, 0)):
        mid = (corners[i] + corners[j]) / 2
        edge = corners[j] - corners[i]
        outward = np.cross(edge, n)
        outward /= np.linalg.norm(outward)
        if outward @ (mid - centroid) < 0:
            outward = -outward
        for off in (0.0, 0.2, -0.2):
            out.append((mid + 0.2 * outward + off * n, (i, j)))
    for off in (0.0, 0.1, -0.4):
        out.append((centroid + off * n, "face"))
    return out


@pytest.mark.parametrize("tri", TRIANGLES[:3])
def test_every_voronoi_region(tri):
    a, b, c = (np.array(x, dtype=np.float64) for x in tri)
    cases = _region_points(a, b, c)
    pts = np.array([p for p, _ in cases])
    d, P = triangle_distance(pts, a, b, c)
    for (p, feature), di, Pi in zip(cases, d, P, strict=False):
        lam = barycentric(Pi, a, b, c)
        if feature == "face":
            assert lam.min() > 1e-6
        elif isinstance(feature, tuple):
            other = 3 - sum(feature)
            assert abs(lam[other]) < 1e-9 and lam[list(feature)].min() > 1e-6
        else:
            assert lam[feature] == pytest.approx(1.0, abs=1e-9)
        assert di == pytest.approx(reference(p, a, b, c)[0], abs=1e-12)


def test_points_on_the_triangle_have_zero_distance():
    a, b, c = (np.array(x, dtype=np.float64) for x in TRIANGLES[0])
    lam = RNG.dirichlet((1, 1, 1), 50)
    pts = lam @ np.stack([a, b, c])
    d, P = triangle_distance(pts, a, b, c)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)
    np.testing.assert_allclose(P, pts, atol=1e-12)
    d, _ = triangle_distance(np.stack([a, b, c]), a, b, c)
    np.testing.assert_array_equal(d, 0.0)


@pytest.mark.parametrize("tri", [
    ((0, 0, 0), (1, 1, 1), (0.5, 0.5, 0.5)),      # vertex on the axis: a segment
    ((0, 0, 0), (1, 1, 1), (2.0, 2.0, 2.0)),      # on the axis line, beyond white
    ((0, 0, 0), (1, 1, 1), (0, 0, 0)),            # vertex at black
    ((0, 0, 0), (1, 1, 1), (1, 1, 1)),            # vertex at white
    ((0.3, 0.3, 0.3), (0.3, 0.3, 0.3), (0.3, 0.3, 0.3)),  # a single point
    ((0, 0, 0), (0, 0, 0), (1, 0, 0)),            # black == white
])
def test_degenerate_triangles(tri):
    a, b, c = (np.array(x, dtype=np.float64) for x in tri)
    pts = RNG.uniform(-1, 2, (200, 3))
    d, P = triangle_distance(pts, a, b, c)
    assert np.all(np.isfinite(d)) and np.all(np.isfinite(P))
    for p, di in zip(pts, d, strict=False):
        assert di == pytest.approx(reference(p, a, b, c)[0], abs=1e-12)


def test_dtypes_and_shapes():
    a, b, c = TRIANGLES[0]
    img = RNG.random((4, 5, 3)).astype(np.float32)
    d, P = triangle_distance(img, a, b, c)
    assert d.shape == (4, 5) and P.shape == (4, 5, 3)
    assert d.dtype == np.float32 and P.dtype == np.float32
    d64, _ = triangle_distance(img.astype(np.float64), a, b, c)
    np.testing.assert_allclose(d, d64, rtol=1e-6)
    d_int, _ = triangle_distance(np.array([[1, 0, 1]]), a, b, c)
    assert d_int.dtype == np.float64
    with pytest.raises(ValueError):
        triangle_distance(np.zeros((3, 2)), a, b, c)


# ---- nearest_triangle ------------------------------------------------------------------------


def _brute_nearest(points, s):
    ds = np.stack([triangle_distance(points, s.black, s.white, t)[0] for t in s.vertices])
    Ps = np.stack([triangle_distance(points, s.black, s.white, t)[1] for t in s.vertices])
    idx = ds.argmin(axis=0)
    return idx, ds.min(axis=0), Ps[idx, np.arange(len(points))]


STRUCTURES = [
    Structure((0, 0, 0), (1, 1, 1), [[0.9, 0.2, 0.1], [0.2, 0.8, 0.2], [0.1, 0.2, 0.9]]),
    Structure((0, 0, 0), (1.0, 0.8, 0.6), [[0.9, 0.3, 0.1], [0.3, 0.7, 0.1], [0.2, 0.3, 0.9],
                                            [0.8, 0.2, 0.7], [0.5, 0.4, 0.3]]),
    Structure((0.02, 0.01, 0.0), (1.5, 1.5, 1.4), [[1.0, 0.1, 2.0]]),
    Structure((0, 0, 0), (1, 1, 1), [[0.9, 0.2, 0.1], [0.5, 0.5, 0.5]]),  # a vertex on the axis
]


@pytest.mark.parametrize("s", STRUCTURES)
def test_nearest_matches_brute_force(s):
    pts = RNG.uniform(-0.5, 2.0, (3000, 3))
    idx, d, P = nearest_triangle(pts, s, return_point=True)
    bi, bd, bP = _brute_nearest(pts, s)
    np.testing.assert_allclose(d, bd, atol=1e-12)
    clear = np.sort(np.stack([triangle_distance(pts, s.black, s.white, t)[0]
                              for t in s.vertices]), axis=0)
    unambiguous = (clear[1] - clear[0] > 1e-9) if s.k > 1 else np.ones(len(pts), bool)
    np.testing.assert_array_equal(idx[unambiguous], bi[unambiguous])
    np.testing.assert_allclose(P[unambiguous], bP[unambiguous], atol=1e-9)
    idx2, d2 = nearest_triangle(pts, s)
    np.testing.assert_array_equal(idx2, idx)
    np.testing.assert_array_equal(d2, d)


def test_nearest_ties_go_to_lowest_index():
    t = [0.9, 0.2, 0.1]
    s = Structure((0, 0, 0), (1, 1, 1), [[0.1, 0.2, 0.9], t, t, [0.2, 0.9, 0.1], t])
    pts = np.array([[0.8, 0.25, 0.1], [0.9, 0.2, 0.1], [2.0, 0.0, -1.0]])
    idx, d = nearest_triangle(pts, s)
    assert idx.tolist() == [1, 1, 1]
    # black is exactly on every triangle
    idx, d = nearest_triangle(np.array([[0.0, 0.0, 0.0]]), s)
    assert idx.tolist() == [0] and d[0] == 0
    # other axis points are too, up to rounding
    _, d = nearest_triangle(np.array([[0.3, 0.3, 0.3], [1, 1, 1]]), s)
    assert np.all(d < 1e-15)


def test_axis_ties_are_exact_and_go_to_index_zero():
    """Colours behind both triangles: closest points on the axis, canonical distances."""
    fr = Frame.from_axis()
    s = Structure((0, 0, 0), (1, 1, 1), fr.from_cylindrical(np.radians([0.0, 90.0]),
                                                            np.full(2, 0.3), np.full(2, 0.6)))
    rng = np.random.default_rng(0)
    n = 20000
    c = fr.from_cylindrical(np.radians(rng.uniform(181, 269, n)), rng.uniform(0.01, 0.3, n),
                            rng.uniform(0.05, 1.6, n))
    idx, d = nearest_triangle(c, s)
    assert idx.max() == 0
    labels = assign_accumulate(c, np.ones(n), s.black, s.white, s.vertices)[0]
    assert labels.max() == 0
    _, r, h = fr.to_cylindrical(c)
    np.testing.assert_allclose(d, np.hypot(r, h - np.clip(h, 0, fr.L)), rtol=1e-12)


def test_nearest_image_shape_and_dtype():
    s = STRUCTURES[0]
    img = RNG.random((6, 7, 3)).astype(np.float32)
    idx, d, P = nearest_triangle(img, s, return_point=True)
    assert idx.shape == (6, 7) and d.shape == (6, 7) and P.shape == (6, 7, 3)
    assert d.dtype == np.float32 and P.dtype == np.float32
    flat_idx, flat_d = nearest_triangle(img.reshape(-1, 3), s)
    np.testing.assert_array_equal(flat_idx, idx.ravel())


def test_degenerate_axis_is_a_structure_error():
    from trinodes.errors import StructureError

    s = Structure((0.5, 0.5, 0.5), (0.5, 0.5, 0.5), [[1, 0, 0]])
    with pytest.raises(StructureError, match="white"):
        nearest_triangle(np.zeros((1, 3)), s)


def test_non_finite_points():
    s = STRUCTURES[0]
    pts = np.array([[np.nan, 0, 0], [np.inf, 0, 0], [0.5, 0.2, 0.1]])
    idx, d, P = nearest_triangle(pts, s, return_point=True)
    assert np.isnan(d[:2]).all() and np.isnan(P[:2]).all() and idx[:2].tolist() == [0, 0]
    assert np.isfinite(d[2]) and np.isfinite(P[2]).all()
    d, P = triangle_distance(pts, s.black, s.white, s.vertices[0])
    assert np.isnan(d[0]) and np.isfinite(d[2])


def test_structure_params():
    fp, tp = structure_params((0, 0, 0), (1, 1, 1), [[1, 0, 0], [0.5, 0.5, 0.5]])
    assert fp[12] == pytest.approx(np.sqrt(3))
    assert tp[0, 0] == pytest.approx(1.0) and tp[0, 1] == pytest.approx(0.0, abs=1e-15)
    assert tp[:, 5].tolist() == [0.0, 1.0]


def test_assign_accumulate_matches_nearest():
    s = STRUCTURES[1]
    pts = RNG.random((5000, 3)).astype(np.float32)
    w = RNG.random(5000)
    labels, sc, sw, sd = assign_accumulate(pts, w, s.black, s.white, s.vertices)
    idx, d = nearest_triangle(pts, s)
    np.testing.assert_array_equal(labels, idx)
    for i in range(s.k):
        sel = idx == i
        assert sw[i] == pytest.approx(w[sel].sum())
        np.testing.assert_allclose(sc[i], (w[sel, None] * pts[sel]).sum(axis=0), rtol=1e-9)
        assert sd[i] == pytest.approx((w[sel] * d[sel]).sum(), rel=1e-6)


def test_triangle_distances_match_triangle_distance():
    from trinodes.method.distance import triangle_distances
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.3, 1.3, (2000, 3))
    verts = np.array([[0.9, 0.2, 0.1], [0.1, 0.8, 0.2], [0.5, 0.5, 0.5], [1.4, 1.2, 1.3]])
    d = triangle_distances(pts, (0, 0, 0), (1, 1, 1), verts)
    for i, v in enumerate(verts):
        np.testing.assert_allclose(d[i], triangle_distance(pts, (0, 0, 0), (1, 1, 1), v)[0],
                                   rtol=0, atol=1e-12)


def test_nearest_margins_are_angular_margins():
    from trinodes.method.distance import triangle_distances
    rng = np.random.default_rng(5)
    pts = rng.uniform(-0.2, 1.2, (3000, 3))
    pts[0] = (0.4, 0.4, 0.4)          # on the axis, which every triangle holds: a tie
    verts = np.array([[0.9, 0.2, 0.1], [0.1, 0.8, 0.2], [0.2, 0.3, 0.9]])
    slack = 1e-6
    labels, margins = nearest_margins(pts, (0, 0, 0), (1, 1, 1), verts, slack)
    np.testing.assert_array_equal(labels, assign_accumulate(pts, np.ones(len(pts)), (0, 0, 0),
                                                            (1, 1, 1), verts)[0])
    d = np.sort(triangle_distances(pts, (0, 0, 0), (1, 1, 1), verts), axis=0)
    _, rho, _ = Frame.from_axis().to_cylindrical(pts)
    expected = np.maximum(d[1, 1:] - d[0, 1:] - slack, 0.0) / rho[1:]
    np.testing.assert_allclose(margins[1:], expected, rtol=1e-6, atol=1e-9)
    assert margins[0] == 0.0
    one = nearest_margins(pts, (0, 0, 0), (1, 1, 1), verts[:1], slack)[1]
    assert np.all(one == np.inf)


def test_a_colour_keeps_its_triangle_while_no_vertex_turns_by_half_its_margin():
    rng = np.random.default_rng(6)
    pts = rng.uniform(0.0, 1.0, (20000, 3))
    f = Frame.from_axis()
    theta, r, h = np.array([0.3, 2.1, 4.0]), np.array([0.5, 0.4, 0.6]), np.array([0.9, 0.8, 1.0])
    labels, margins = nearest_margins(pts, f.black, f.white, f.from_cylindrical(theta, r, h))
    for turn in (1e-3, 1e-2, 0.05):
        turned = theta + turn * np.array([1.0, -1.0, 0.5])
        now = assign_accumulate(pts, np.ones(len(pts)), f.black, f.white,
                                f.from_cylindrical(turned, r, h))[0]
        keep = margins > 2.0 * turn
        assert keep.sum() > 0.5 * len(pts)
        np.testing.assert_array_equal(now[keep], labels[keep])
        assert np.any(now != labels)   # (some colours nearer a tie do change)


def test_assign_accumulate_skips_points_of_weight_zero():
    s = STRUCTURES[1]
    pts = RNG.random((1000, 3)).astype(np.float32)
    w = RNG.random(1000)
    w[::3] = 0.0
    labels, sc, sw, sd = assign_accumulate(pts, w, s.black, s.white, s.vertices)
    assert np.all(labels[::3] == -1)
    keep = w > 0
    ref = assign_accumulate(pts[keep], w[keep], s.black, s.white, s.vertices)
    np.testing.assert_array_equal(labels[keep], ref[0])
    np.testing.assert_allclose(sc, ref[1], rtol=1e-12)
    np.testing.assert_allclose(sw, ref[2], rtol=1e-12)
    np.testing.assert_allclose(sd, ref[3], rtol=1e-12)
    no_d = assign_accumulate(pts, w, s.black, s.white, s.vertices, distances=False)
    np.testing.assert_array_equal(no_d[0], labels)
    np.testing.assert_array_equal(no_d[2], sw)
    assert np.all(no_d[3] == 0)


@pytest.mark.parametrize("slack", [-1.0, float("nan")])
def test_nearest_margins_refuses_a_negative_slack(slack):
    s = STRUCTURES[1]
    with pytest.raises(ValueError, match="slack"):
        nearest_margins(np.zeros((2, 3)), s.black, s.white, s.vertices, slack)
