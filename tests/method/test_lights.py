"""Tests of trinodes.method.lights on spheres under two lights (tests/lights_scenes.py).

The figures of issue 16's "Done when", measured on fixed seeds, are printed (``pytest -s``) and
named in the assertion messages.
"""

import json

import numpy as np
import pytest
from lights_scenes import (
    COOL,
    MATERIALS,
    WARM,
    render_lit_spheres,
    rotate_hue,
    unit_luminance,
)

from trinodes.errors import TrinodesError, ValidationError
from trinodes.method.edit import edit_structure
from trinodes.method.fit import fit_structure
from trinodes.method.frame import Frame
from trinodes.method.lights import (
    REC709_LUMINANCE,
    Lights,
    balance,
    fit_illuminants,
    illuminant_map,
    relight,
)
from trinodes.method.recolor import recolor

NOISE = 0.001
#: (name, lights, seed, sphere size): a warm and a cool light about 25° apart, a pair about 12°
#: apart, and the first pair on spheres half the size
PAIRS = [("25deg", (WARM, COOL), 1, 84), ("12deg", ((1.0, 0.85, 0.7), (0.85, 0.9, 1.0)), 2, 84),
         ("25deg-small", (WARM, COOL), 3, 42)]


def angle_deg(a, b):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    cos = (a * b).sum(-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def lit_mask(scene, share=0.01):
    """Pixels receiving at least ``share`` of the scene's largest irradiance."""
    total = scene.irradiance.sum(-1)
    return total >= share * total.max()


@pytest.fixture(scope="module", params=PAIRS, ids=[p[0] for p in PAIRS])
def pair(request):
    name, lights, seed, size = request.param
    scene = render_lit_spheres(lights=lights, noise=NOISE, seed=seed, size=size)
    return name, seed, scene, fit_illuminants(scene.image)


# ---- the synthetic scenes --------------------------------------------------------------------


def test_scene_is_the_sum_of_its_lights_and_diffuse_part_is_rho_times_the_mixture():
    s = render_lit_spheres(size=32)
    np.testing.assert_allclose(s.per_light.sum(0), s.image, atol=1e-6)
    d = render_lit_spheres(size=32, specular=None)
    on = s.labels >= 0
    expected = (s.irradiance.sum(-1)[..., None] * s.materials[np.clip(s.labels, 0, None)]
                * (s.weights @ s.lights))
    np.testing.assert_allclose(d.image[on], expected[on], rtol=1e-5, atol=1e-6)
    lit = s.irradiance.sum(-1) > 0
    assert np.allclose(s.weights[lit].sum(-1), 1.0) and np.all(s.weights[~lit] == 0)
    # each light is seen alone somewhere, and the two mix elsewhere
    alpha = s.weights[lit_mask(s)][:, 0]
    assert (alpha > 0.999).any() and (alpha < 0.001).any() and ((alpha > 0.2) & (alpha < 0.8)).any()
    np.testing.assert_allclose(s.lights @ REC709_LUMINANCE, 1.0)


def test_an_edit_rerenders_only_that_material():
    a = render_lit_spheres(size=32, noise=0.01, seed=5)
    b = render_lit_spheres(size=32, noise=0.01, seed=5, edit=(2, rotate_hue(MATERIALS[2], 40)))
    changed = np.abs(a.image - b.image).max(-1) > 0
    assert changed.any() and np.all(a.labels[changed] == 2)


def test_rotate_hue_turns_like_edit_structure():
    from trinodes.method.structure import Structure

    s = Structure((0, 0, 0), (1, 1, 1), [MATERIALS[0]])
    t = edit_structure(s, [{"triangle": 0, "rotate_deg": 40}])
    np.testing.assert_allclose(rotate_hue(MATERIALS[0], 40), t.vertices[0], atol=1e-12)


# ---- the Lights value and its JSON form -------------------------------------------------------


def test_lights_have_unit_luminance_and_round_trip_through_json():
    lights = Lights([[2.0, 1.6, 1.2], [0.3, 0.4, 0.5]], working_space="lin_rec709_srgb")
    np.testing.assert_allclose(lights.colors @ REC709_LUMINANCE, 1.0)
    d = json.loads(json.dumps(lights.to_dict()))
    assert d["trinodes_lights"] == 1 and d["working_space"] == "lin_rec709_srgb"
    assert Lights.from_dict(d) == lights
    white = Lights([[1.0, 1.0, 1.0]])
    assert white.colors.tolist() == [[1.0, 1.0, 1.0]]  # already unit: kept exactly


def test_luminance_weights_of_the_working_space_set_the_scale():
    ap1 = (0.2722287, 0.6740818, 0.0536895)
    lights = Lights([[1.0, 0.8, 0.6]], luminance_weights=ap1)
    assert lights.colors[0] @ np.array(ap1) == pytest.approx(1.0)


@pytest.mark.parametrize("colors, where", [
    ([[1.0, 0.0, 0.5]], "lights[0][1]: component must be > 0"),
    ([[1.0, 1.0, 1.0], [0.5, -0.1, 0.2]], "lights[1][1]: component must be > 0"),
    ([[1.0, float("nan"), 1.0]], "lights[0][1]: non-finite number"),
    ([[1.0, 1.0]], "lights[0]: expected 3 numbers"),
    ([], "lights: expected a non-empty array"),
    ([[1.0, "a", 1.0]], "lights[0][1]: expected a number, got string"),
])
def test_a_bad_light_is_a_validation_error_naming_the_field(colors, where):
    with pytest.raises(ValidationError, match=r"^" + where.replace("[", r"\[").replace("]", r"\]")):
        Lights(colors)
    assert issubclass(ValidationError, TrinodesError)  # the command line's exit status 2


def test_from_dict_collects_every_problem_and_names_the_file():
    with pytest.raises(ValidationError) as info:
        Lights.from_dict({"trinodes_lights": 2, "lights": [[1, 1, 0]], "extra": 1,
                          "working_space": 3}, source="lights.json")
    text = str(info.value)
    for part in ("lights.json: trinodes_lights: unsupported version 2", "extra: unknown key",
                 "working_space: expected a string", "lights[0][2]: component must be > 0"):
        assert part in text
    with pytest.raises(ValidationError, match="lights: missing required key"):
        Lights.from_dict({"trinodes_lights": 1})
    with pytest.raises(ValidationError, match="expected a JSON object"):
        Lights.from_dict([1, 2])


# ---- balance and relight ----------------------------------------------------------------------


def test_balance_then_relight_without_override_is_the_identity(pair):
    name, seed, scene, fit = pair
    back = relight(balance(scene.image, fit.lights, fit.weights), fit.lights, fit.weights)
    err = float(np.abs(back - scene.image).max())
    print(f"\n[{name}, seed {seed}] balance -> relight max error {err:.2e}")
    assert err <= 1e-6, f"balance -> relight differs by {err:.2e}"


def test_one_white_light_is_the_identity():
    scene = render_lit_spheres(size=32, noise=NOISE, seed=3)
    fit = fit_illuminants(scene.image, given_lights=[[1.0, 1.0, 1.0]])
    assert fit.weights.shape == scene.image.shape[:2] + (1,) and np.all(fit.weights == 1.0)
    assert np.array_equal(balance(scene.image, fit.lights, fit.weights), scene.image)
    assert np.array_equal(relight(scene.image, fit.lights, fit.weights), scene.image)


def test_relighting_one_light_changes_only_where_it_falls():
    lights = Lights([WARM, COOL])
    w = np.zeros((4, 4, 2))
    w[:2, :, 0], w[2:, :, 1] = 1.0, 1.0
    w[3, 3] = (0.5, 0.5)
    rgb = np.full((4, 4, 3), 0.3, np.float32)
    out = relight(rgb, lights, w, lights_override=[None, (1.0, 1.0, 1.0)])
    assert np.array_equal(out[:2], relight(rgb, lights, w)[:2])  # light 1 does not fall there
    assert not np.allclose(out[2:], relight(rgb, lights, w)[2:])
    np.testing.assert_allclose(out[2, 0], 0.3, rtol=1e-6)          # white, unit luminance


def test_weights_that_do_not_fit_the_lights_are_errors():
    lights = Lights([WARM, COOL])
    rgb = np.ones((2, 2, 3), np.float32)
    with pytest.raises(ValidationError, match="weights: expected shape"):
        balance(rgb, lights, np.ones((2, 2, 3)))
    with pytest.raises(ValidationError, match="weights: 1 pixels have weights that are negative"):
        balance(rgb, lights, np.array([[[1, 0], [0, 1]], [[0.5, 0.5], [-1, 2]]]))
    with pytest.raises(ValidationError, match="all zero"):
        illuminant_map(lights, np.zeros((1, 2)))


# ---- fit_illuminants: the figures -----------------------------------------------------


def test_estimated_lights_and_weights_match_the_truth(pair):
    """Light colours within 2° of the truth, weights within 0.05 mean absolute error over the
    pixels receiving at least 1 % of the largest irradiance, lights at least 10° apart."""
    name, seed, scene, fit = pair
    separation = float(angle_deg(scene.lights[0], scene.lights[1]))
    assert separation >= 10.0
    errors = angle_deg(fit.lights.colors, scene.lights)  # estimated warmest first, as rendered
    lit = lit_mask(scene)
    mae = float(np.abs(fit.weights[lit] - scene.weights[lit]).mean())
    given = fit_illuminants(scene.image, given_lights=scene.lights)
    mae_given = float(np.abs(given.weights[lit] - scene.weights[lit]).mean())
    print(f"\n[{name}, seed {seed}, noise {NOISE}] lights {separation:.1f}° apart: light errors "
          f"{errors[0]:.3f}° / {errors[1]:.3f}° ({fit.lights.meta['fit']['white']}); weights MAE "
          f"{mae:.4f} estimated, {mae_given:.4f} with the lights given ({int(lit.sum())} pixels)")
    assert errors.max() <= 2.0, f"light errors {errors.round(3)}° (limit 2°)"
    assert mae <= 0.05, f"weights MAE {mae:.4f} with estimated lights (limit 0.05)"
    assert mae_given <= 0.05, f"weights MAE {mae_given:.4f} with given lights (limit 0.05)"
    assert fit.weights.dtype == np.float32 and np.all(fit.weights >= 0)
    np.testing.assert_allclose(fit.weights.sum(-1), 1.0, atol=1e-6)


def _nearest_vertex(structure, colors):
    frame = Frame.from_axis(structure.black, structure.white)
    theta = frame.to_cylindrical(colors.astype(np.float64).mean(0)[None])[0][0]
    gap = np.abs((structure.angles() - theta + np.pi) % (2 * np.pi) - np.pi)
    return int(np.argmin(gap))


def _rotate_material(rgb, material_pixels, k, degrees, white):
    structure = fit_structure(rgb, k=k, white=white)
    i = _nearest_vertex(structure, rgb[material_pixels])
    target = edit_structure(structure, [{"triangle": i, "rotate_deg": degrees}])
    return recolor(rgb, structure, target)


@pytest.mark.parametrize("material", [0, 4])
def test_a_hue_edit_through_balance_matches_the_rerendered_truth(material):
    """balance -> fit -> rotate 40° -> recolor -> relight against the scene re-rendered with that
    material's reflectance turned 40°, and against the same edit with one structure fitted on the
    image as it is (axis: the scene's mean illuminant)."""
    seed = 1
    scene = render_lit_spheres(noise=NOISE, seed=seed)
    truth = render_lit_spheres(noise=NOISE, seed=seed,
                               edit=(material, rotate_hue(MATERIALS[material], 40.0))).image
    fit = fit_illuminants(scene.image)
    k = MATERIALS.shape[0]
    mine, others = scene.labels == material, (scene.labels >= 0) & (scene.labels != material)

    balanced = balance(scene.image, fit.lights, fit.weights)
    ours = relight(_rotate_material(balanced, mine, k, 40.0, (1.0, 1.0, 1.0)), fit.lights,
                   fit.weights)
    lit = scene.irradiance.sum(-1) > 0
    mean_light = (scene.weights[lit] @ scene.lights).mean(0)
    one = _rotate_material(scene.image, mine, k, 40.0, mean_light)

    ours_mae = float(np.abs(ours[mine] - truth[mine]).mean())
    one_mae = float(np.abs(one[mine] - truth[mine]).mean())
    moved = float(np.abs(ours[others] - scene.image[others]).mean())
    print(f"\n[material {material}, seed {seed}, noise {NOISE}] edit MAE {ours_mae:.5f} through "
          f"balance vs {one_mae:.5f} with one structure ({one_mae / ours_mae:.1f}x); other "
          f"materials moved {moved:.5f}")
    assert one_mae >= 2.0 * ours_mae, f"{ours_mae:.5f} is not twice better than {one_mae:.5f}"
    assert moved <= 0.01, f"other materials moved {moved:.5f} on average (limit 0.01)"


def test_two_given_lights_of_one_colour_equal_one_light():
    scene = render_lit_spheres(noise=NOISE, seed=4)
    light = unit_luminance([WARM])[0]
    one = fit_illuminants(scene.image, given_lights=[light])
    two = fit_illuminants(scene.image, given_lights=[light, light])
    assert two.weights.shape[-1] == 2
    b1, b2 = (balance(scene.image, f.lights, f.weights) for f in (one, two))
    k = MATERIALS.shape[0]
    e1, e2 = (_rotate_material(b, scene.labels == 0, k, 40.0, (1, 1, 1)) for b in (b1, b2))
    r1 = relight(e1, one.lights, one.weights, [[1.0, 1.0, 1.0]])
    r2 = relight(e2, two.lights, two.weights, [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    for a, b in ((b1, b2), (e1, e2), (r1, r2)):
        err = float(np.abs(a - b).max())
        assert err <= 1e-4, f"K=2 differs from K=1 by {err:.2e}"


def test_one_estimated_light_under_one_light():
    scene = render_lit_spheres(lights=(WARM,), positions=((-7.0, 3.0, 4.0),), noise=NOISE, seed=2)
    fit = fit_illuminants(scene.image, count=1)
    assert fit.lights.k == 1 and np.all(fit.weights == 1.0)
    assert angle_deg(fit.lights.colors[0], scene.lights[0]) <= 1.0


def test_unlit_pixels_take_the_weights_of_the_nearest_lit_pixel():
    lights = Lights([WARM, COOL])
    alpha = np.linspace(0.0, 1.0, 8)[None, :, None]
    mix = alpha * lights.colors[0] + (1.0 - alpha) * lights.colors[1]
    rgb = np.zeros((8, 16, 3), np.float32)
    rgb[:4, :8] = 0.5 * np.array([0.7, 0.3, 0.2]) * mix
    rgb[4:, :8] = 0.3 * np.array([0.2, 0.4, 0.6]) * mix
    w = fit_illuminants(rgb, given_lights=lights, smoothness=0).weights
    np.testing.assert_allclose(w[:, :8, 0], np.broadcast_to(alpha[..., 0], (8, 8)), atol=1e-3)
    np.testing.assert_allclose(w[:, 8:, 0], 1.0, atol=1e-3)  # black: as the lit column beside


def test_fit_is_deterministic_and_checks_its_parameters():
    scene = render_lit_spheres(size=48, noise=NOISE, seed=6)
    a, b = fit_illuminants(scene.image), fit_illuminants(scene.image)
    assert np.array_equal(a.weights, b.weights) and a.lights == b.lights
    with pytest.raises(ValidationError, match="count: expected 1 or 2"):
        fit_illuminants(scene.image, count=3)
    with pytest.raises(ValidationError, match="given_lights: 3 lights of different colours"):
        fit_illuminants(scene.image, given_lights=[WARM, COOL, (1, 1, 1)])
    with pytest.raises(ValidationError, match="smoothness"):
        fit_illuminants(scene.image, smoothness=-1)
    with pytest.raises(ValidationError, match="no pixel has light"):
        fit_illuminants(np.zeros((4, 4, 3), np.float32))
