"""Tests of trinodes.method.fit on synthetic spheres with a known structure and on photographs."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from synthetic import noisy_frame, render_spheres

import trinodes.method.fit as fit_module
from trinodes.errors import StructureError
from trinodes.method.distance import triangle_distance
from trinodes.method.fit import color_histogram, fit_structure
from trinodes.method.frame import Frame
from trinodes.method.structure import Structure

PHOTOS = ("astronaut.png", "chelsea.png", "coffee.png", "oranges.jpg", "pigs.jpg",
          "starry_night.jpg")
HUES = {  # diffuse colours of distinct hue
    3: [[0.8, 0.2, 0.1], [0.2, 0.7, 0.2], [0.15, 0.25, 0.85]],
    5: [[0.8, 0.2, 0.1], [0.2, 0.7, 0.2], [0.15, 0.25, 0.85], [0.8, 0.7, 0.1], [0.7, 0.2, 0.7]],
}


def angle_error_deg(a, b):
    return np.abs((np.degrees(np.asarray(a) - np.asarray(b)) + 180.0) % 360.0 - 180.0)


def true_angles(vertices, white, black=(0.0, 0.0, 0.0)):
    return Frame.from_axis(black, white).to_cylindrical(vertices)[0]


def assert_one_vertex_per_hue(structure, truth, tol_deg=1.0):
    """Every true hue has its own fitted vertex within ``tol_deg``."""
    assert structure.k == len(truth)
    err = angle_error_deg(structure.angles()[:, None], np.asarray(truth)[None, :])
    match = err.argmin(axis=0)
    assert len(set(match.tolist())) == len(truth), err
    assert err[match, np.arange(len(truth))].max() < tol_deg, err


# ---- synthetic spheres -----------------------------------------------------------------------


@pytest.mark.parametrize("specular", [(1.0, 1.0, 1.0), None])
def test_rendered_spheres_lie_on_their_true_triangles(specular):
    light = (1.0, 0.8, 0.6)
    img, verts, white, labels = render_spheres(HUES[3], light=light, specular=specular, size=32,
                                               return_labels=True)
    assert img.dtype == np.float32 and img.shape == (64, 64, 3)
    np.testing.assert_allclose(verts, np.asarray(HUES[3]) * light)
    np.testing.assert_allclose(white, (1.0, 0.8, 0.6))
    for i in range(3):
        d, _ = triangle_distance(img[labels == i], (0, 0, 0), white, verts[i])
        assert d.max() < 1e-6
    assert np.all(img[labels == -1] == 0)
    noisy, _, _ = render_spheres(HUES[3], size=32, noise=0.01, seed=1, background=(0.2, 0.2, 0.2))
    assert 0.005 < np.std(noisy[:4, :4]) < 0.02
    assert np.array_equal(noisy, render_spheres(HUES[3], size=32, noise=0.01, seed=1,
                                                background=(0.2, 0.2, 0.2))[0])


SCENES = [  # (name, hues, light, specular, noise)
    ("white light, specular", 3, (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), 0.0),
    ("white light, matte, noise", 5, (1.0, 1.0, 1.0), None, 0.01),
    ("warm light, specular, noise", 5, (1.0, 0.8, 0.6), (1.0, 1.0, 1.0), 0.01),
    ("cool light, tinted specular, noise", 3, (0.7, 0.9, 1.0), (1.0, 0.9, 0.8), 0.005),
    ("warm light, matte", 3, (1.0, 0.75, 0.5), None, 0.0),
]


@pytest.mark.parametrize("name, n, light, specular, noise", SCENES, ids=[s[0] for s in SCENES])
def test_auto_init_finds_every_sphere_hue(name, n, light, specular, noise):
    img, verts, white = render_spheres(HUES[n], light=light, specular=specular, noise=noise,
                                       size=72, seed=3)
    s = fit_structure(img, k=n, white=white)
    assert_one_vertex_per_hue(s, true_angles(verts, white))
    np.testing.assert_array_equal(s.white, white)
    assert s.meta["fit"]["init"] == "auto"
    assert s.meta["fit"]["empty"] == [] and s.meta["fit"]["merged"] == []


@pytest.mark.parametrize("name, n, light, specular, noise", SCENES[1:4],
                         ids=[s[0] for s in SCENES[1:4]])
def test_user_init_converges_to_every_sphere_hue(name, n, light, specular, noise):
    img, verts, white = render_spheres(HUES[n], light=light, specular=specular, noise=noise,
                                       size=72, seed=4)
    truth = true_angles(verts, white)
    start = Structure((0, 0, 0), white, verts).with_angles(truth + np.radians(8.0))
    s = fit_structure(img, init=start.vertices, white=white)
    assert s.meta["fit"]["init"] == "user"
    assert s.meta["fit"]["converged"]
    np.testing.assert_allclose(angle_error_deg(s.angles(), truth), 0.0, atol=1.0)
    # r and h of the user's vertices are kept
    np.testing.assert_allclose(s.radii(), start.radii(), rtol=1e-9)
    np.testing.assert_allclose(s.heights(), start.heights(), rtol=1e-9)


def test_unbinned_reference_on_spheres():
    img, verts, white = render_spheres(HUES[3], light=(1.0, 0.8, 0.6), noise=0.01, size=64)
    sb = fit_structure(img, k=3, white=white)
    su = fit_structure(img, k=3, white=white, binned=False)
    assert_one_vertex_per_hue(su, true_angles(verts, white))
    assert angle_error_deg(sb.angles(), su.angles()).max() < 0.5
    assert su.meta["fit"]["binned"] is False and su.meta["fit"]["bins"] is None
    assert su.meta["fit"]["points"] > sb.meta["fit"]["points"]


def test_auto_k_counts_the_spheres():
    img, verts, white = render_spheres(HUES[5], noise=0.005, size=64)
    s = fit_structure(img)
    assert_one_vertex_per_hue(s, true_angles(verts, white))


def test_fit_extent_spans_each_sphere():
    img, verts, white = render_spheres(HUES[3], specular=None, size=96)
    start = Structure((0, 0, 0), white, verts * 0.3)
    s = fit_structure(img, init=start, fit_extent=True)
    truth = Structure((0, 0, 0), white, verts)
    np.testing.assert_allclose(angle_error_deg(s.angles(), truth.angles()), 0.0, atol=0.1)
    # the 95th percentile of a shaded sphere's radii is most of the true vertex radius
    assert np.all(s.radii() > 0.85 * truth.radii()) and np.all(s.radii() <= truth.radii() + 1e-6)
    # matte sphere: colours lie on the ray black -> c_d, so the vertex does too
    np.testing.assert_allclose(s.heights() / s.radii(), truth.heights() / truth.radii(), rtol=0.02)


def test_weights_select_colours():
    img, verts, white, labels = render_spheres(HUES[3], size=48, return_labels=True)
    truth = true_angles(verts, white)
    for i in range(3):
        s = fit_structure(img, k=1, weights=(labels == i).astype(np.float32))
        assert angle_error_deg(s.angles()[0], truth[i]) < 0.1
    s2 = fit_structure(img, k=1, weights=(labels == 1)[..., None].astype(np.float32))
    assert angle_error_deg(s2.angles()[0], truth[1]) < 0.1


def test_non_finite_pixels_are_ignored():
    img, verts, white = render_spheres(HUES[3], noise=0.01, size=48)
    bad = img.copy()
    bad[::7, ::5, 0] = np.nan
    bad[3::11, ::3, 2] = np.inf
    bad[5::13, 1::4, 1] = -np.inf
    keep = np.all(np.isfinite(bad), axis=-1).astype(np.float32)
    s_bad = fit_structure(bad, k=3)
    s_mask = fit_structure(img, k=3, weights=keep)
    np.testing.assert_array_equal(s_bad.vertices, s_mask.vertices)
    assert np.all(np.isfinite(s_bad.vertices))
    # non-finite or negative mask values weigh nothing
    w = keep.copy()
    w[0, 0], w[0, 1], w[0, 2] = np.nan, -1.0, np.inf
    assert np.all(np.isfinite(fit_structure(img, k=3, weights=w).vertices))


def test_deterministic():
    img, _, white = render_spheres(HUES[5], light=(1.0, 0.8, 0.6), noise=0.02, size=48, seed=9)
    a = fit_structure(img, k=5, white=white)
    b = fit_structure(img.copy(), k=5, white=white)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert a.meta == b.meta


def test_flat_input_and_float64():
    img, _, _ = render_spheres(HUES[3], size=32)
    a = fit_structure(img, k=3)
    b = fit_structure(img.reshape(-1, 3).astype(np.float64), k=3)
    np.testing.assert_allclose(angle_error_deg(a.angles(), b.angles()), 0.0, atol=1e-6)


def test_meta_and_json():
    img, _, _ = render_spheres(HUES[3], noise=0.01, size=32)
    s = fit_structure(img, k=3, working_space="ACEScg")
    fit = s.meta["fit"]
    assert set(fit) >= {"iterations", "converged", "share", "mean_distance", "empty", "merged",
                        "init"}
    assert 1 <= fit["iterations"] <= 100 and isinstance(fit["converged"], bool)
    assert sum(fit["share"]) == pytest.approx(1.0) and len(fit["share"]) == 3
    assert all(d >= 0 for d in fit["mean_distance"])
    assert s.working_space == "ACEScg"
    s.validate("source", working_space="ACEScg")
    assert Structure.from_dict(json.loads(json.dumps(s.to_dict(), allow_nan=False))) == s


def test_init_structure_supplies_axis_names_and_meta():
    white = np.array([1.0, 0.8, 0.6])
    img, verts, _ = render_spheres(HUES[3], light=white, size=40)
    init = Structure((0, 0, 0), white, verts, names=["r", "g", "b"], meta={"note": "x"},
                     working_space="ACEScg")
    s = fit_structure(img, init=init)
    np.testing.assert_array_equal(s.white, white)
    assert s.names == ["r", "g", "b"] and s.meta["note"] == "x" and s.working_space == "ACEScg"
    np.testing.assert_allclose(angle_error_deg(s.angles(), init.angles()), 0.0, atol=0.05)


def test_empty_triangle_keeps_its_vertex():
    img, verts, white = render_spheres(HUES[3][:2], size=48)
    extra = Frame.from_axis().from_cylindrical(np.radians(240.0), 0.3, 0.6)
    init = np.vstack([verts, extra])
    s = fit_structure(img, init=init)
    assert s.meta["fit"]["empty"] == [2]
    assert s.meta["fit"]["share"][2] == 0.0 and s.meta["fit"]["mean_distance"][2] is None
    np.testing.assert_allclose(s.vertices[2], extra, atol=1e-12)


def test_merged_user_vertices_are_reported():
    img, verts, _ = render_spheres(HUES[3][:1], size=48)
    s = fit_structure(img, init=np.vstack([verts, verts]))
    assert s.meta["fit"]["merged"] == [[0, 1]]
    with pytest.raises(StructureError, match="within 0.1°"):
        s.validate("source")


def test_auto_init_keeps_vertices_apart():
    img, verts, white = render_spheres(HUES[3][:2], noise=0.01, size=48)
    s = fit_structure(img, k=4)
    assert s.meta["fit"]["merged"] == []
    s.validate("source")  # vertices at least 0.1° apart and off the axis
    assert_one_vertex_per_hue(s.with_vertices(s.vertices[np.argsort(s.meta["fit"]["share"])[-2:]]),
                              true_angles(verts, white))


def test_iteration_limit():
    img, verts, white = render_spheres(HUES[3], noise=0.01, size=48)
    start = Structure((0, 0, 0), white, verts).with_angles(true_angles(verts, white) + 0.3)
    s = fit_structure(img, init=start.vertices, max_iterations=1)
    assert s.meta["fit"]["iterations"] == 1 and s.meta["fit"]["converged"] is False


# ---- errors ----------------------------------------------------------------------------------


@pytest.mark.parametrize("colors, message", [
    (np.zeros((0, 3), np.float32), "empty"),
    (np.zeros((8, 8, 3), np.float32), "no chromatic pixels"),
    (np.full((8, 8, 3), 0.4, np.float32), "no chromatic pixels"),
    (np.full((8, 8, 3), np.nan, np.float32), "no chromatic pixels"),
    (np.zeros((8, 8, 4), np.float32), "colors: expected"),
    (np.zeros(3, np.float32), "colors: expected"),
])
def test_fit_errors(colors, message):
    with pytest.raises(StructureError, match=message):
        fit_structure(colors, k=2)


def test_grey_on_a_coloured_axis_has_no_chroma():
    white = np.array([1.0, 0.8, 0.6])
    img = (np.linspace(0, 1, 64)[:, None] * white).astype(np.float32)
    with pytest.raises(StructureError, match="no chromatic pixels"):
        fit_structure(img, k=1, white=white)
    fit_structure(img, k=1)  # against the default axis these are chromatic


def test_fully_masked_is_an_error():
    img, _, _ = render_spheres(HUES[3], size=16)
    with pytest.raises(StructureError, match="no chromatic pixels"):
        fit_structure(img, k=3, weights=np.zeros(img.shape[:2], np.float32))
    with pytest.raises(StructureError, match=f"weights: expected {img.shape[0] * img.shape[1]} "):
        fit_structure(img, k=3, weights=np.ones(10, np.float32))


@pytest.mark.parametrize("kwargs, message", [
    ({"init": np.zeros((2, 2))}, "init: expected a"),
    ({"init": [[1, 0, 0], [np.nan, 0, 0]]}, r"init.vertices\[1\]: non-finite"),
    ({"init": [[1, 0, 0], [0.5, 0.5, 0.5]]}, r"init.vertices\[1\]: vertex lies on the illuminant"),
    ({"init": [[1, 0, 0]], "k": 2}, "k: 2 does not match"),
    ({"k": 0}, "k: invalid"),
    ({"k": 2.5}, "k: invalid"),
    ({"max_iterations": 0}, "max_iterations: invalid"),
    ({"tolerance_deg": -1}, "tolerance_deg: invalid"),
    ({"min_chroma": float("nan")}, "min_chroma: invalid"),
    ({"white": (0, 0, 0)}, "axis: white: degenerate"),
    ({"bins": (10, 0, 10)}, "bins: expected positive"),
    ({"bins": 100000}, "bins: .* cells"),
])
def test_parameter_errors(kwargs, message):
    img, _, _ = render_spheres(HUES[3], size=16)
    with pytest.raises(StructureError, match=message):
        fit_structure(img, **{"k": None, **kwargs})


def test_bins_as_tuple():
    img, verts, white = render_spheres(HUES[3], size=40)
    s = fit_structure(img, k=3, bins=(360, 16, 16))
    assert s.meta["fit"]["bins"] == [360, 16, 16]
    assert fit_structure(img, k=3).meta["fit"]["bins"] == [720, 32, 32]   # concentrated colours
    assert fit_structure(noisy_frame(64, 48, 1), k=3).meta["fit"]["bins"] == [360, 16, 8]
    assert_one_vertex_per_hue(s, true_angles(verts, white))


def test_color_histogram_conserves_weight():
    img, _, _ = render_spheres(HUES[3], noise=0.01, size=40)
    means, w = color_histogram(img)
    f = Frame.from_axis()
    _, r, _ = f.to_cylindrical(img.reshape(-1, 3))
    expected = np.minimum(1.0, r / (0.02 * f.L))
    assert w.sum() == pytest.approx(expected.sum(), rel=1e-9)
    np.testing.assert_allclose((means * w[:, None]).sum(axis=0),
                               (img.reshape(-1, 3) * expected[:, None]).sum(axis=0), rtol=1e-6)


# ---- photographs: binned against the every-pixel reference ---------------------------------


@pytest.mark.parametrize("name", PHOTOS)
def test_binned_matches_unbinned_on_photos(photo, name):
    img = photo(name, 4)
    sb = fit_structure(img, k=3)
    su = fit_structure(img, k=3, binned=False)
    assert angle_error_deg(sb.angles(), su.angles()).max() < 0.5


# ---- determinism: bitwise the same whatever the thread count --------------------------------

_THREADS_SCRIPT = """
import json, os, sys
import numba
sys.path.insert(0, {tests!r})
from conftest import _load_photo
from trinodes.method.fit import fit_structure
img = _load_photo("starry_night.jpg", 4)
out = {{}}
for t in {threads!r}:
    numba.set_num_threads(t)
    assert numba.get_num_threads() == t
    for binned in (True, False):
        s = fit_structure(img, k=3, binned=binned)
        out[str(t) + str(binned)] = json.dumps(s.to_dict(), allow_nan=False)
print(json.dumps(out))
"""


def _start_fit(env_threads, threads):
    """A Python process fitting with ``NUMBA_NUM_THREADS`` set before numba is imported."""
    tests = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, NUMBA_NUM_THREADS=str(env_threads))
    code = _THREADS_SCRIPT.format(tests=tests, threads=list(threads))
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _result(proc):
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    return json.loads(out.strip().splitlines()[-1])


def test_fit_is_bitwise_independent_of_the_thread_count(photo):
    procs = [_start_fit(1, [1]), _start_fit(3, [2, 3])]    # 3 threads even on 2 cores
    one, more = (_result(p) for p in procs)
    for binned in ("True", "False"):
        assert one["1" + binned] == more["2" + binned] == more["3" + binned]
        here = fit_structure(photo("starry_night.jpg", 4), k=3, binned=binned == "True")
        assert json.dumps(here.to_dict(), allow_nan=False) == one["1" + binned]


# ---- the plain METHOD.md iteration is not changed where it converges -------------------------


def spec_fit(colors, init, tol_deg=0.01, max_iterations=100, min_chroma=0.02):
    """METHOD.md "Fitting", float64, undamped: ``(angles, iterations, converged)``."""
    fr = Frame.from_axis()
    c = np.asarray(colors, dtype=np.float64).reshape(-1, 3)
    _, r, _ = fr.to_cylindrical(c)
    w = np.minimum(1.0, r / (min_chroma * fr.L))
    th, rv, hv = fr.to_cylindrical(np.asarray(init, dtype=np.float64))
    for it in range(max_iterations):
        verts = fr.from_cylindrical(th, rv, hv)
        labels = np.argmin([triangle_distance(c, fr.black, fr.white, t)[0] for t in verts], 0)
        new = th.copy()
        for i in range(len(th)):
            sel = labels == i
            if w[sel].sum() > 0:
                new[i] = fr.to_cylindrical((w[sel, None] * c[sel]).sum(0) / w[sel].sum())[0]
        move = np.abs(angle_error_deg(new, th)).max()
        th = new
        if move < tol_deg:
            return th, it + 1, True
    return th, max_iterations, False


def _auto_init_vertices(img, k):
    """The automatic initial vertices of ``fit_structure`` (default axis and bins)."""
    fr = Frame.from_axis()
    binned = fit_module.Binned(*fit_module._flatten(img, None), fr, 0.02, fit_module.DEFAULT_BINS)
    cloud = binned.cells if binned.spread else binned.whole()
    th, r, h = fit_module._auto_init(cloud, fr, k, fit_module._HueHistogram(cloud, fr))
    return fr.from_cylindrical(th, r, h)


@pytest.mark.parametrize("name, init", [
    ("starry_night.jpg", "user4"),   # 19 plain iterations; the old safeguard gave up at 26
    ("chelsea.png", "auto5"),        # 25 plain iterations; the old safeguard stopped at 20
    ("coffee.png", "auto5"),
])
def test_fit_follows_the_plain_iteration_where_it_converges(photo, name, init):
    img = photo(name, 8)
    fr = Frame.from_axis()
    if init == "user4":
        start = fr.from_cylindrical(np.radians([0, 90, 180, 270]), np.full(4, 0.4),
                                    np.full(4, 0.8))
    else:
        start = _auto_init_vertices(img, int(init[-1]))
    theta, iterations, converged = spec_fit(img, start)
    assert converged
    s = fit_structure(img, init=start, binned=False)
    assert s.meta["fit"]["converged"]
    assert abs(s.meta["fit"]["iterations"] - iterations) <= 1
    assert angle_error_deg(s.angles(), theta).max() < 0.01


def test_a_detected_cycle_is_damped_and_runs_to_the_limit(monkeypatch):
    """A plain iteration that 2-cycles: damped once the assignment repeats, never given up."""
    fr = Frame.from_axis()
    a = math.radians(0.5)

    def fake_assign(cloud, frame, state, distances=True):   # one vertex; its "mean": -a above 0, +a below
        label = int(state.theta[0] > 0)
        mean = fr.from_cylindrical(-a if label else a, 0.3, 0.8)
        n = cloud.points.shape[0]
        return (np.full(n, label, np.int32), mean[None] * 2.0, np.array([2.0]), np.array([0.1]))

    monkeypatch.setattr(fit_module, "_assign", fake_assign)
    thetas = []
    real_moves = fit_module._moves

    def moves(cloud, frame, state):
        thetas.append(float(state.theta[0]))
        return real_moves(cloud, frame, state)

    monkeypatch.setattr(fit_module, "_moves", moves)
    img = fr.from_cylindrical(np.zeros(4), np.full(4, 0.3), np.full(4, 0.8)).astype(np.float32)
    start = fr.from_cylindrical(math.radians(0.1), 0.3, 0.8)[None]
    s = fit_structure(img, init=start, binned=False, max_iterations=60)
    assert s.meta["fit"]["converged"] is False and s.meta["fit"]["iterations"] == 60
    np.testing.assert_allclose(thetas[:3], [math.radians(0.1), -a, a])   # plain: a 2-cycle
    assert thetas[3] == pytest.approx(a + 0.5 * (-2 * a))                # then halved steps
    assert abs(thetas[-1]) < 0.1 * a                                     # towards the boundary


# ---- the binned fit on noisy content: cells split into pixels near the boundaries -------------


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_binned_follows_the_every_pixel_fit_on_noisy_content(seed):
    img = noisy_frame(480, 270, seed)
    sb = fit_structure(img, k=3)
    su = fit_structure(img, k=3, binned=False)
    assert angle_error_deg(sb.angles(), su.angles()).max() < 0.005
    assert sb.meta["fit"]["points"] < 0.5 * su.meta["fit"]["points"]   # mostly cells
    np.testing.assert_allclose(sb.meta["fit"]["share"], su.meta["fit"]["share"], atol=1e-5)


def test_binned_noisy_fit_is_bitwise_independent_of_the_thread_count():
    import numba

    img = noisy_frame(480, 270, 2)
    before = numba.get_num_threads()
    out = []
    try:
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            for kw in ({"k": 3}, {"k": 3, "fit_extent": True}, {"k": None}):
                out.append(json.dumps(fit_structure(img, **kw).to_dict(), allow_nan=False))
    finally:
        numba.set_num_threads(before)
    assert out[:3] == out[3:]


def test_binned_cells_split_back_into_every_pixel():
    img = noisy_frame(300, 200, 1)
    fr = Frame.from_axis()
    px, mask = fit_module._flatten(img, None)
    binned = fit_module.Binned(px, mask, fr, 0.02, fit_module.DEFAULT_BINS)
    assert binned.spread and binned.shape.tolist() == [360, 16, 8]
    every = fit_module._pixel_cloud(px, mask, fr, 0.02)
    pixels, owner = binned.pixels(np.ones(binned.cells.points.shape[0], bool), True)
    assert pixels.points.shape == every.points.shape
    assert pixels.weights.sum() == pytest.approx(every.weights.sum(), rel=1e-12)
    np.testing.assert_array_equal(np.sort(pixels.points.view(np.uint32).ravel()),
                                  np.sort(every.points.view(np.uint32).ravel()))
    # each cell's mean is that of the pixels fetched for it
    w = np.bincount(owner[owner >= 0], pixels.weights[owner >= 0],
                    minlength=binned.cells.weights.shape[0])
    np.testing.assert_allclose(w, binned.cells.weights, rtol=1e-9)
    assert binned.has_outside == bool(np.any(owner < 0))


def test_color_histogram_counts_pixels_outside_the_sampled_range():
    rng = np.random.default_rng(0)
    img = rng.uniform(0.2, 0.6, (1 << 18, 3)).astype(np.float32)
    img[12345] = (3.0, 0.1, 0.1)           # far outside: the range sample misses it
    img[54321] = (0.05, 0.05, 2.5)
    means, w = color_histogram(img)
    f = Frame.from_axis()
    _, r, _ = f.to_cylindrical(img.astype(np.float64))
    expected = np.minimum(1.0, r / (0.02 * f.L))
    assert w.sum() == pytest.approx(expected.sum(), rel=1e-9)
    np.testing.assert_allclose((means * w[:, None]).sum(axis=0),
                               (img * expected[:, None]).sum(axis=0), rtol=1e-6)


def _taken_rows(cloud):
    """The colours a cloud takes (weight > 0) as sorted ``(r, g, b, w)`` rows."""
    keep = cloud.weights > 0
    rows = np.column_stack([cloud.points[keep].astype(np.float64), cloud.weights[keep]])
    return rows[np.lexsort(rows.T[::-1])]


def test_refined_cloud_is_the_cells_not_split_and_the_pixels_of_those_split():
    """The kept-up-to-date cloud (corners from a reference, cells checked again only where a
    corner changed triangle, weights 0 for what is not taken) equals the one built afresh, through
    fine and coarse iterates, changes of the vertices' r and h, and pixels outside the grid."""
    from trinodes.method.distance import assign_accumulate

    img = noisy_frame(1024, 600, 2)
    flat = img.reshape(-1, 3)
    flat[1], flat[3], flat[5] = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)  # (unsampled)
    fr = Frame.from_axis()
    px, mask = fit_module._flatten(img, None)
    binned = fit_module.Binned(px, mask, fr, 0.02, fit_module.DEFAULT_BINS)
    assert binned.has_outside
    refined = fit_module._Refined(binned)
    s = fit_structure(img, k=3)
    theta, r, h = fr.to_cylindrical(s.vertices)
    corners, at = binned.corners()
    steps = [(0.0, 1.0, 0.0), (0.2, 1.0, 0.0), (0.5, 1.0, 0.0), (3.0, 1.0, 2.0), (0.3, 1.0, 0.0),
             (-0.4, 1.0, 0.0), (0.1, 1.05, 0.0), (0.9, 1.05, 0.0), (0.0, 1.0, 0.0)]
    for turn, scale, move in steps:   # degrees, a scale of r, the move that led there (degrees)
        state = fit_module._State(theta + np.radians(turn) * np.array([1.0, -0.5, 0.7]),
                                  r * scale, h)
        cloud = refined.cloud_at(fr, state, np.radians(move))
        if move > 1.0:
            assert refined.coarse and cloud is binned.cells
            continue
        np.testing.assert_array_equal(_taken_rows(cloud), _taken_rows(
            fit_module._Refined(binned).cloud_at(fr, state, 0.0)))
        verts = fr.from_cylindrical(state.theta, state.r, h)
        labels = assign_accumulate(corners, np.ones(len(corners)), fr.black, fr.white, verts)[0]
        split = np.any(labels[at] != labels[at[:, :1]], axis=1) & refined.splittable
        pixels, _ = binned.pixels(split, True)
        whole = ~split
        expected_w = binned.cells.weights[whole].sum() + pixels.weights.sum()
        expected_c = ((binned.cells.points[whole] * binned.cells.weights[whole, None]).sum(axis=0)
                      + (pixels.points * pixels.weights[:, None]).sum(axis=0))
        assert split.any()
        assert cloud.weights.sum() == pytest.approx(expected_w, rel=1e-12)
        np.testing.assert_allclose((cloud.points * cloud.weights[:, None]).sum(axis=0),
                                   expected_c, rtol=1e-12)
        assert np.count_nonzero(cloud.weights) == np.count_nonzero(whole) + len(pixels.weights)
