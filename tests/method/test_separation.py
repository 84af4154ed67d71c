"""Tests of trinodes.method.separation (near-coincident triangles) and of the automatic k."""

import colorsys

import numpy as np
import pytest
from synthetic import render_spheres

from trinodes.method.fit import fit_structure
from trinodes.method.separation import coincident_pairs, merge_coincident

#: (materials, seed) of the synthetic scenes of the automatic-k test: 2 to 6 materials, 10 seeds
#: each.
SCENES = [(n, 100 * n + seed) for n in range(2, 7) for seed in range(10)]


def _hues_apart(n, rng, gap=30.0):
    while True:
        hues = np.sort(rng.uniform(0.0, 360.0, n))
        if np.diff(np.concatenate([hues, [hues[0] + 360.0]])).min() >= gap:
            return hues


def sphere_scene(n, seed, size=40):
    """``n`` shaded spheres, hues at least 30 degrees apart, random saturation and value, 2 %
    noise (clipped at 0, as a camera would)."""
    rng = np.random.default_rng(seed)
    colors = [colorsys.hsv_to_rgb(h / 360.0, rng.uniform(0.35, 0.95), rng.uniform(0.6, 0.95))
              for h in _hues_apart(n, rng)]
    image, _, _ = render_spheres(np.array(colors) ** 2.2, size=size, noise=0.02, seed=seed)
    return np.clip(image, 0.0, None)


def test_auto_k_counts_the_materials_of_most_scenes():
    found = {(n, seed): fit_structure(sphere_scene(n, seed), k=None).k for n, seed in SCENES}
    right = [key for key, k in found.items() if k == key[0]]
    assert len(right) >= 0.9 * len(SCENES), {key: k for key, k in found.items() if k != key[0]}


def test_auto_k_says_why():
    s = fit_structure(sphere_scene(3, 300), k=None)
    auto = s.meta["fit"]["auto_k"]
    assert auto["k"] == s.k == 3 and auto["threshold"] == 0.1
    prominences = [p["prominence"] for p in auto["peaks"]]
    assert prominences[0] == 1.0 and prominences == sorted(prominences, reverse=True)
    assert sum(p >= 0.1 for p in prominences) == 3
    assert "auto_k" not in fit_structure(sphere_scene(3, 300), k=3).meta["fit"]


def _one_population(seed=0, spread=4.0):
    rng = np.random.default_rng(seed)
    hue = np.radians(rng.normal(20.0, spread, 4000))
    u, v = np.array([2.0, -1.0, -1.0]) / 6 ** 0.5, np.array([0.0, 1.0, -1.0]) / 2 ** 0.5
    return (0.4 + 0.2 * (np.cos(hue)[:, None] * u + np.sin(hue)[:, None] * v)).astype(np.float32)


def test_a_population_split_in_three_is_found_and_merged():
    rgb = _one_population()
    s = fit_structure(rgb, k=3)
    pairs = coincident_pairs(rgb, s)
    # the vertices at about 15, 20 and 25 deg: both neighbouring pairs coincide (the every-pixel
    # fit, which the binned one follows; the histogram of old found only the first)
    assert [0, 1] in [p["pair"] for p in pairs] and all(p["separation_deg"] < 5.0 for p in pairs)
    merged = merge_coincident(rgb, s)
    assert merged.k < s.k and coincident_pairs(rgb, merged) == []
    assert merged.meta["fit"]["coincident_merged"][0]["separation_deg"] < 5.0


def test_two_close_but_separate_populations_are_kept():
    a, b = _one_population(1, spread=0.4), _one_population(2, spread=0.4)
    turn = np.radians(4.0)   # b turned 4 degrees about the grey axis
    axis = np.ones(3) / 3 ** 0.5
    k_mat = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + np.sin(turn) * k_mat + (1 - np.cos(turn)) * k_mat @ k_mat
    rgb = np.concatenate([a, (b - 0.4) @ rot.T + 0.4]).astype(np.float32)
    s = fit_structure(rgb, k=2)
    gap = abs(np.degrees(np.diff(s.angles()))[0])
    assert gap < 5.0
    assert coincident_pairs(rgb, s) == []


def test_the_threshold_decides_which_vertices_are_candidates():
    rgb = _one_population()
    s = fit_structure(rgb, k=2)                      # about 6.4 degrees apart
    assert coincident_pairs(rgb, s) == []
    assert [p["pair"] for p in coincident_pairs(rgb, s, min_separation_deg=10.0)] == [[0, 1]]


@pytest.mark.parametrize("weights", [None, "half"])
def test_weights_are_honoured(weights):
    rgb = _one_population()
    w = None if weights is None else np.where(np.arange(len(rgb)) % 2 == 0, 1.0, 0.0)
    s = fit_structure(rgb, k=3, weights=w)
    assert coincident_pairs(rgb, s, weights=w)
