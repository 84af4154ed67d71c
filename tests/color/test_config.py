"""Tests of trinodes.color.config: config resolution, ColorContext, shipped OCIO configs."""

from __future__ import annotations

import filecmp
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import PyOpenColorIO as ocio
import pytest

from trinodes.color.config import PINNED_CONFIG, ColorContext, resolve_config, shipped_configs
from trinodes.errors import ColorError

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "trinodes" / "data" / "ocio"
TOP_LEVEL = REPO / "ocio_configs"
REC709 = "trinodes://rec709"
SHOT = "trinodes://shot"


def _tool(name):
    found = shutil.which(name) or str(Path(sys.executable).with_name(name))
    if not os.path.exists(found):
        pytest.skip(f"{name} not found")
    return found


@pytest.fixture(scope="module")
def pinned():
    return ColorContext.from_sources(env={})


@pytest.fixture(scope="module")
def rec709():
    return ColorContext.from_sources(cli=REC709, env={})


def _rgb(n=64, seed=0, low=-0.1, high=1.5):
    return np.random.default_rng(seed).uniform(low, high, (n, 3)).astype(np.float32)


# -- resolution order -------------------------------------------------------------------------

def test_pinned_config_when_nothing_given():
    config, name = resolve_config(env={})
    assert name == PINNED_CONFIG
    assert config.getName() == "cg-config-v2.2.0_aces-v1.3_ocio-v2.4"


@pytest.mark.parametrize("cli, graph, env, expected", [
    (REC709, SHOT, PINNED_CONFIG, REC709),
    (None, SHOT, REC709, REC709),
    (None, SHOT, None, SHOT),
    (None, None, REC709, REC709),
    (None, {"color": {"config": SHOT}}, REC709, REC709),
    (None, {"color": {"config": SHOT}}, None, SHOT),
    (None, {"color": {}}, REC709, REC709),
    (None, {"nodes": {}}, None, PINNED_CONFIG),
    ("", "", "", PINNED_CONFIG),
])
def test_resolution_order(cli, graph, env, expected):
    environ = {} if env is None else {"OCIO": env}
    assert resolve_config(cli, graph, environ)[1] == expected


def test_ocio_environment_variable(monkeypatch):
    path = SHIPPED / "trinodes-rec709.ocio"
    monkeypatch.setenv("OCIO", str(path))
    config, name = resolve_config()
    assert name == str(path)
    assert config.getName() == "trinodes-rec709"
    assert resolve_config(cli=SHOT)[1] == SHOT
    monkeypatch.delenv("OCIO")
    assert resolve_config()[1] == PINNED_CONFIG


def test_file_path_resolved_to_absolute(monkeypatch):
    monkeypatch.chdir(SHIPPED)
    name = resolve_config(cli="trinodes-shot.ocio", env={})[1]
    assert name == str(SHIPPED / "trinodes-shot.ocio")


def test_floating_builtin_name_is_recorded_versioned():
    name = resolve_config(cli="ocio://default", env={})[1]
    assert name.startswith("ocio://cg-config-v") and name != "ocio://default"


@pytest.mark.parametrize("kind", ["missing", "garbage", "invalid", "shipped", "builtin"])
@pytest.mark.parametrize("source", ["--ocio", "color.config", "$OCIO"])
def test_bad_config_names_its_source(tmp_path, kind, source):
    bad = {
        "missing": str(tmp_path / "nope.ocio"),
        "garbage": str(tmp_path / "garbage.ocio"),
        "invalid": str(tmp_path / "invalid.ocio"),
        "shipped": "trinodes://nope",
        "builtin": "ocio://no-such-config",
    }[kind]
    (tmp_path / "garbage.ocio").write_text("this: [is not an ocio config\n")
    # Parses, but a role names a colour space that does not exist.
    text = (SHIPPED / "trinodes-rec709.ocio").read_text()
    (tmp_path / "invalid.ocio").write_text(text.replace("data: Raw", "data: Missing Space"))
    args = {"--ocio": (bad, None, {}), "color.config": (None, bad, {}),
            "$OCIO": (None, None, {"OCIO": bad})}[source]
    with pytest.raises(ColorError) as err:
        resolve_config(*args)
    message = str(err.value)
    assert message.startswith(f"{source}: ") and "\n" not in message


def test_shipped_configs_listed():
    assert set(shipped_configs()) == {REC709, SHOT}


# -- shipped configs --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["trinodes-rec709.ocio", "trinodes-shot.ocio"])
def test_shipped_config_passes_ociocheck(name):
    result = subprocess.run([_tool("ociocheck"), "--iconfig", str(SHIPPED / name)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "WARNING" not in result.stdout and "ERROR" not in result.stdout, result.stdout


def test_top_level_configs_identical_to_package_copies():
    def files(root):
        return {p.relative_to(root) for p in root.rglob("*") if p.is_file()}

    package, top = files(SHIPPED), files(TOP_LEVEL) - {Path("README.md")}
    assert package == top
    for rel in package:
        assert filecmp.cmp(SHIPPED / rel, TOP_LEVEL / rel, shallow=False), rel


@pytest.mark.parametrize("space", ["Linear Rec.2020", "ACEScg", "ACES2065-1", "ACEScct",
                                   "sRGB Encoded Rec.709 (sRGB)", "Gamma 2.2 Encoded Rec.709",
                                   "Gamma 2.4 Encoded Rec.709", "sRGB - Display", "Raw"])
def test_rec709_config_matches_cg_config(pinned, rec709, space):
    rgb = _rgb()
    ours = rec709.convert(rgb, "lin_rec709_scene", space)
    reference = pinned.convert(rgb, "lin_rec709_scene", space)
    np.testing.assert_allclose(ours, reference, atol=1e-6)


def test_rec709_roles(rec709):
    roles = {r: rec709.config.getRoleColorSpace(r) for r in rec709.config.getRoleNames()}
    assert roles["scene_linear"] == "Linear Rec.709 (sRGB)"
    assert roles["data"] == "Raw"
    assert {"default", "color_picking", "matte_paint", "texture_paint",
            "compositing_log"} <= set(roles)
    assert rec709.default_display_view() == ("sRGB - Display", "Standard")
    assert "Raw" in rec709.config.getViews("sRGB - Display")


# -- ColorContext -----------------------------------------------------------------------------

def test_working_space_is_canonical(pinned, rec709):
    assert pinned.working_space == "ACEScg"
    assert rec709.working_space == "Linear Rec.709 (sRGB)"
    ctx = ColorContext(pinned.config, pinned.config_name, working_space="lin_ap1_scene")
    assert ctx.working_space == "ACEScg"
    assert ctx.same_space("scene_linear", "ACES - ACEScg")


def test_unknown_working_space():
    with pytest.raises(ColorError, match=r"^color\.working_space: unknown colour space 'ACEScgx'"):
        ColorContext.from_sources(env={}, working_space="ACEScgx")


def test_unknown_space_suggests_close_names(pinned):
    with pytest.raises(ColorError) as err:
        pinned.resolve_space("AcesCGG", field="/nodes/read/colorspace")
    message = str(err.value)
    assert message.startswith("/nodes/read/colorspace: unknown colour space 'AcesCGG' in config "
                              f"{PINNED_CONFIG}")
    assert "did you mean 'ACEScg'" in message
    with pytest.raises(ColorError, match=r"unknown colour space 'zzzz' in config [^;]*$"):
        pinned.resolve_space("zzzz")


def test_space_queries(pinned):
    assert pinned.has_space("srgb_tx") and not pinned.has_space("nope") and not pinned.has_space("")
    assert pinned.is_linear("ACEScg") and pinned.is_linear("lin_rec709_scene")
    assert not pinned.is_linear("ACEScct") and not pinned.is_linear("sRGB - Display")
    assert not pinned.is_linear("Raw")
    assert pinned.is_data("data") and not pinned.is_data("scene_linear")


def test_convert_known_values(pinned):
    lin = pinned.convert(np.array([[0.0, 0.5, 1.0]], np.float64),
                         "sRGB Encoded Rec.709 (sRGB)", "lin_rec709_scene")
    assert lin.dtype == np.float32
    np.testing.assert_allclose(lin, [[0.0, 0.214041, 1.0]], atol=1e-6)


def test_convert_same_space_is_a_copy(pinned):
    rgb = _rgb().reshape(4, 16, 3)
    out = pinned.convert(rgb, "scene_linear", "ACEScg")
    assert out is not rgb and np.array_equal(out, rgb) and out.shape == rgb.shape


def test_convert_leaves_input_untouched(pinned):
    rgb = _rgb()
    before = rgb.copy()
    pinned.convert(rgb, "ACEScg", "ACEScct")
    assert np.array_equal(rgb, before)


def test_convert_rejects_non_rgb(pinned):
    with pytest.raises(ValueError):
        pinned.convert(np.zeros((4, 4)), "ACEScg", "ACEScct")


def test_processor_cached_by_resolved_names(pinned):
    assert pinned.processor("ACEScg", "ACEScct") is pinned.processor("lin_ap1_scene",
                                                                     "compositing_log")
    assert pinned.processor("ACEScg", "ACEScct") is not pinned.processor("ACEScg", "ACEScct",
                                                                         direction="inverse")


def test_inverse_processor_undoes_forward(pinned):
    rgb = _rgb(low=0.0, high=1.0)
    fwd = pinned.apply(pinned.processor("ACEScg", "sRGB Encoded Rec.709 (sRGB)"), rgb)
    back = pinned.apply(pinned.processor("ACEScg", "sRGB Encoded Rec.709 (sRGB)",
                                         direction=ocio.TRANSFORM_DIR_INVERSE), fwd)
    np.testing.assert_allclose(back, rgb, atol=1e-5)
    with pytest.raises(ColorError, match="direction"):
        pinned.processor("ACEScg", "ACEScct", direction="sideways")


def test_look_with_context_variables():
    neutral = ColorContext.from_sources(cli=SHOT, env={})
    warm = ColorContext.from_sources(cli=SHOT, env={}, context_vars={"SHOT": "warm"})
    assert neutral.cache_id != warm.cache_id
    grey = np.full((1, 3), 0.5, np.float32)
    proc = "lin_rec709_scene", "lin_rec709_scene"
    np.testing.assert_allclose(neutral.apply(neutral.processor(*proc, look="Shot Grade"), grey),
                               grey, atol=1e-6)
    np.testing.assert_allclose(warm.apply(warm.processor(*proc, look="Shot Grade"), grey),
                               [[0.55, 0.5, 0.45]], atol=1e-6)
    with pytest.raises(ColorError, match="unknown look 'Shot Grad'.*did you mean 'Shot Grade'"):
        warm.processor(*proc, look="Shot Grad")


def test_cache_id_stable_for_same_inputs():
    a = ColorContext.from_sources(cli=SHOT, env={}, context_vars={"SHOT": "warm"})
    b = ColorContext.from_sources(cli=SHOT, env={}, context_vars={"SHOT": "warm"})
    assert a.cache_id == b.cache_id


def _write_cube(path, gain):
    path.write_text("LUT_1D_SIZE 2\n0 0 0\n" + " ".join(str(g) for g in gain) + "\n")
    return path


def test_lut_file_processor(tmp_path, pinned):
    lut = _write_cube(tmp_path / "half.cube", (0.5, 0.5, 0.5))
    rgb = _rgb(low=0.0, high=1.0)
    same = pinned.apply(pinned.processor("ACEScct", "ACEScct", file=lut), rgb)
    np.testing.assert_allclose(same, rgb * 0.5, atol=1e-6)
    # Applied in ACEScct between ACEScg and ACEScg.
    graded = pinned.apply(pinned.processor("ACEScg", "ACEScg", file=lut, file_space="ACEScct"),
                          rgb)
    expected = pinned.convert(pinned.convert(rgb, "ACEScg", "ACEScct") * 0.5, "ACEScct", "ACEScg")
    np.testing.assert_allclose(graded, expected, atol=1e-5)


def test_lut_file_through_context_variable(tmp_path):
    ctx = ColorContext.from_sources(cli=SHOT, env={}, context_vars={"SHOT": "warm"})
    out = ctx.apply(ctx.processor("scene_linear", "scene_linear", file="$SHOT.cube"),
                    np.full((1, 3), 0.5, np.float32))
    np.testing.assert_allclose(out, [[0.55, 0.5, 0.45]], atol=1e-6)


def test_lut_file_errors(tmp_path, pinned):
    with pytest.raises(ColorError, match="LUT file '.*missing.cube' not found"):
        pinned.processor("ACEScg", "ACEScg", file=tmp_path / "missing.cube")
    (tmp_path / "lut.txt").write_text("x")
    with pytest.raises(ColorError, match=r"unsupported format '\.txt'"):
        pinned.processor("ACEScg", "ACEScg", file=tmp_path / "lut.txt")
    lut = _write_cube(tmp_path / "a.cube", (1, 1, 1))
    with pytest.raises(ColorError, match="not both"):
        pinned.processor("ACEScg", "ACEScg", file=lut,
                         look="ACES 1.3 Reference Gamut Compression")


def test_display_processor(pinned, rec709):
    assert pinned.default_display_view() == ("sRGB - Display", "ACES 1.0 - SDR Video")
    grey = np.full((1, 3), 0.18, np.float32)
    out = rec709.apply(rec709.display_processor("scene_linear"), grey)
    np.testing.assert_allclose(out, [[0.461355] * 3], atol=1e-5)
    raw = rec709.apply(rec709.display_processor("scene_linear", view="Raw"), grey)
    np.testing.assert_allclose(raw, grey)
    with pytest.raises(ColorError, match="unknown display 'sRGB'.*did you mean 'sRGB - Display'"):
        pinned.display_processor("ACEScg", display="sRGB")
    with pytest.raises(ColorError, match="unknown view 'Rawx'.*did you mean 'Raw'"):
        pinned.display_processor("ACEScg", view="Rawx")


@pytest.mark.parametrize("oiio_name, pinned_space, rec709_space", [
    ("srgb_rec709_scene", "sRGB Encoded Rec.709 (sRGB)", "sRGB Encoded Rec.709 (sRGB)"),
    ("sRGB", "sRGB Encoded Rec.709 (sRGB)", "sRGB Encoded Rec.709 (sRGB)"),
    ("lin_rec709_scene", "Linear Rec.709 (sRGB)", "Linear Rec.709 (sRGB)"),
    ("linear", "ACEScg", "Linear Rec.709 (sRGB)"),
    ("scene_linear", "ACEScg", "Linear Rec.709 (sRGB)"),
    ("lin_ap1_scene", "ACEScg", "ACEScg"),
    ("ACEScg", "ACEScg", "ACEScg"),
    ("Rec709", "Gamma 2.4 Encoded Rec.709", "Gamma 2.4 Encoded Rec.709"),
    ("ocio:acescct_ap1_scene", "ACEScct", "ACEScct"),
    ("ocio:g24_rec709_scene", "Gamma 2.4 Encoded Rec.709", "Gamma 2.4 Encoded Rec.709"),
    ("lin_rec2020_scene", "Linear Rec.2020", "Linear Rec.2020"),
    ("data", "Raw", "Raw"),
    ("srgb_rec709_display", "sRGB - Display", "sRGB - Display"),
    ("g18_rec709_scene", "Gamma 1.8 Encoded Rec.709", None),
    ("not a space", None, None),
    ("", None, None),
])
def test_map_interop_name(pinned, rec709, oiio_name, pinned_space, rec709_space):
    assert pinned.map_interop_name(oiio_name) == pinned_space
    assert rec709.map_interop_name(oiio_name) == rec709_space


def test_a_config_is_loaded_once_and_again_when_its_file_changes(tmp_path):
    path = tmp_path / "mine.ocio"
    shutil.copy(SHIPPED / "trinodes-rec709.ocio", path)
    first, _ = resolve_config(cli=str(path))
    assert resolve_config(cli=str(path))[0] is first
    text = path.read_text().replace("name: trinodes-rec709", "name: changed")
    path.write_text(text)
    os.utime(path, ns=(os.stat(path).st_atime_ns, os.stat(path).st_mtime_ns + 10**9))
    changed, _ = resolve_config(cli=str(path))
    assert changed is not first and changed.getName() == "changed"


def test_a_cached_config_follows_the_environment_it_reads(monkeypatch):
    monkeypatch.setenv("SHOT", "sh010")
    a = ColorContext.from_sources(cli=SHOT, env={})
    monkeypatch.setenv("SHOT", "sh020")
    b = ColorContext.from_sources(cli=SHOT, env={})
    assert a.context.resolveStringVar("$SHOT") == "sh010"
    assert b.context.resolveStringVar("$SHOT") == "sh020"
    assert a.cache_id != b.cache_id


def test_a_config_without_an_environment_section_follows_the_variables_it_uses(tmp_path,
                                                                               monkeypatch):
    # no `environment:` section: OCIO reads every variable, here $GRADE in a LUT's file name
    text = (SHIPPED / "trinodes-shot.ocio").read_text()
    text = text.replace("environment:\n  SHOT: neutral\n", "").replace("$SHOT", "$GRADE")
    text = text.replace("search_path: luts", f"search_path: {SHIPPED / 'luts'}")
    path = tmp_path / "grade.ocio"
    path.write_text(text)
    monkeypatch.setenv("GRADE", "neutral")
    neutral = ColorContext.from_sources(cli=str(path), env={})
    monkeypatch.setenv("GRADE", "warm")
    warm = ColorContext.from_sources(cli=str(path), env={})
    assert neutral.cache_id != warm.cache_id
    rgb = np.array([[0.3, 0.3, 0.3]], np.float32)
    look = {"look": "Shot Grade"}
    a = neutral.apply(neutral.processor("scene_linear", "scene_linear", **look), rgb)
    b = warm.apply(warm.processor("scene_linear", "scene_linear", **look), rgb)
    np.testing.assert_allclose(a, rgb, atol=1e-6)
    assert not np.allclose(b, rgb, atol=1e-3)


def test_transforms_that_print_alike_get_their_own_processors():
    # OCIO's processor cache would key both on the printed (6-digit) transform
    ctx = ColorContext.from_sources(env={})
    a, b = (ctx.transform_processor(ocio.ExposureContrastTransform(exposure=e))
            for e in (10.123451, 10.123459))
    rgb = np.array([[1.0, 1.0, 1.0]], np.float32)
    assert ctx.apply(a, rgb)[0, 0] != ctx.apply(b, rgb)[0, 0]
