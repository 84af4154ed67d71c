"""Point operators: identity at defaults, parameters change output and key, and agreement with
PyOpenColorIO and oiiotool."""

import os
import subprocess
import sys

import numpy as np
import PyOpenColorIO as ocio
import pytest
from image_files import read_image as read_exr
from image_files import write_image as write_exr

from trinodes.color.config import CPU_OPTIMIZATION, ColorContext, shipped_configs
from trinodes.engine import Graph, registry
from trinodes.engine.node import RenderContext
from trinodes.engine.params import Params
from trinodes.nodes.point import luma_weights

OIIOTOOL = os.path.join(os.path.dirname(sys.executable), "oiiotool")
REC709 = {"config": "trinodes://rec709"}

#: op -> parameters that change the result.
CHANGED = {
    "exposure": {"stops": 0.75},
    "cdl": {"slope": [1.1, 1.0, 0.9], "offset": [0.01, 0.0, -0.02], "power": [1.0, 1.2, 0.9],
            "saturation": 0.8},
    "saturation": {"saturation": 1.4},
    "contrast": {"contrast": 1.3},
    "grade": {"lift": [0.02, 0.0, 0.0], "gamma": [1.0, 1.2, 1.0], "gain": [1.1, 1.0, 0.9]},
    "clamp": {"min": 0.0, "max": 1.0},
}


def oiiotool(*args):
    result = subprocess.run([OIIOTOOL, *map(str, args)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return result


def sample(seed=0, shape=(12, 16, 3), lo=-0.2, hi=1.6):
    rng = np.random.default_rng(seed)
    return (rng.random(shape) * (hi - lo) + lo).astype(np.float32)


def graph_for(path, op=None, color=None, **params):
    g = Graph(color=color or {}, path=os.path.join(os.path.dirname(str(path)), "graph.json"))
    g.add("src", "read", path=str(path))
    if op:
        g.add("n", op, inputs={"image": "src"}, **params)
    return g


def run(tmp_path, op, pixels, color=None, channels=None, **params):
    path = write_exr(tmp_path / "in.exr", pixels, channels)
    return graph_for(path, op, color, **params).evaluate("n")


# -- defaults and parameters -------------------------------------------------------------------

@pytest.mark.parametrize("op", sorted(CHANGED))
def test_defaults_pass_the_input_through_bit_for_bit(tmp_path, op):
    px = sample()
    px[0, 0] = [np.nan, np.inf, -np.inf]
    px[0, 1] = [-3.0, 1e6, 0.0]
    rgba = np.concatenate([px, np.linspace(0, 1, px.size // 3).reshape(px.shape[:2] + (1,))],
                          axis=-1)
    for pixels, channels in ((px, None), (rgba, ["R", "G", "B", "A"])):
        g = graph_for(write_exr(tmp_path / "in.exr", pixels, channels), op)
        before, after = g.evaluate("src"), g.evaluate("n")
        assert after.pixels.tobytes() == before.pixels.tobytes()
        assert after.colorspace == before.colorspace


@pytest.mark.parametrize("op", sorted(CHANGED))
def test_a_changed_parameter_changes_output_and_key(tmp_path, op):
    g = graph_for(write_exr(tmp_path / "in.exr", sample()), op)
    key = g.render(targets=["n"]).keys["n"]
    neutral = g.evaluate("n").pixels
    changed = g.with_overrides({f"n.{k}": v for k, v in CHANGED[op].items()})
    assert changed.render(targets=["n"]).keys["n"] != key
    assert not np.array_equal(changed.evaluate("n").pixels, neutral)


@pytest.mark.parametrize("op", sorted(CHANGED))
def test_point_operators_are_one_ocio_transform(tmp_path, op):
    """Every point operator returns an OCIO transform (so the engine may fuse chains)."""
    g = graph_for(write_exr(tmp_path / "in.exr", sample()), op, **CHANGED[op])
    color = g.check()
    cls = registry.get(op)
    params = {p.name: p.default for p in cls.all_params()} | CHANGED[op]
    src = g.evaluate("src")
    t = cls().transform({"image": src}, Params(params), RenderContext(color, g.base_dir, "n"))
    assert isinstance(t, ocio.Transform)
    expected = color.apply(color.transform_processor(t), src.rgb)
    np.testing.assert_array_equal(g.evaluate("n").rgb, expected)


def test_a_fused_chain_equals_the_chain_node_by_node(tmp_path):
    g = graph_for(write_exr(tmp_path / "in.exr", sample()))
    names = [g.add(f"n{i}", op, inputs={"image": f"n{i - 1}" if i else "src"}, **CHANGED[op])
             for i, op in enumerate(sorted(CHANGED))]
    fused = g.render(targets=[names[-1]])
    assert not set(names[:-1]) & set(fused.evaluated)  # one fused processor ran
    one_by_one = Graph.from_dict(g.to_dict()).render(targets=[names[-1]], fuse=False)
    assert set(names) <= set(one_by_one.evaluated)
    np.testing.assert_allclose(fused.outputs[names[-1]]["image"].rgb,
                               one_by_one.outputs[names[-1]]["image"].rgb, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("op, params, where", [
    ("cdl", {"slope": [1.0, 1.0]}, "slope"),
    ("cdl", {"power": [1.0, 0.0, 1.0]}, "power/1"),
    ("cdl", {"slope": [-1.0, 1.0, 1.0]}, "slope/0"),
    ("cdl", {"clamp": "soft"}, "clamp"),
    ("exposure", {"stops": "one"}, "stops"),
    ("grade", {"gamma": [1.0, 0.0, 1.0]}, "gamma/1"),
    ("saturation", {"saturation": -1.0}, "saturation"),
    ("contrast", {"pivot": 0.0}, "pivot"),
    ("clamp", {"min": "zero"}, "min"),
    ("clamp", {"min": 1.0, "max": 0.0}, "min"),
])
def test_bad_parameters_are_reported(tmp_path, op, params, where):
    issues = graph_for(tmp_path / "in.exr", op, **params).validate()
    assert [i.location for i in issues] == [f"/nodes/n/params/{where}"], issues


# -- exposure ----------------------------------------------------------------------------------

@pytest.mark.parametrize("stops", [1.0, -2.5, 0.3])
def test_exposure_matches_oiiotool_mulc(tmp_path, stops):
    px = sample()
    out = run(tmp_path, "exposure", px, stops=stops)
    oiiotool(tmp_path / "in.exr", "--mulc", repr(2.0 ** stops), "-d", "float", "-o",
             tmp_path / "ref.exr")
    np.testing.assert_array_equal(out.rgb, read_exr(tmp_path / "ref.exr"))


# -- cdl ---------------------------------------------------------------------------------------

CC = """<?xml version="1.0" encoding="UTF-8"?>
<ColorCorrection id="{id}">
  <SOPNode><Slope>{slope}</Slope><Offset>0.02 -0.01 0.03</Offset><Power>0.9 1.1 1.2</Power>
  </SOPNode>
  <SatNode><Saturation>0.8</Saturation></SatNode>
</ColorCorrection>
"""


def write_ccc(path, ids_slopes):
    body = "".join(CC.format(id=i, slope=s).split("?>", 1)[1] for i, s in ids_slopes)
    path.write_text(f'<?xml version="1.0" encoding="UTF-8"?>\n'
                    f'<ColorCorrectionCollection xmlns="urn:ASC:CDL:v1.01">{body}'
                    f'</ColorCorrectionCollection>\n')
    return path


def asc_cdl(x, slope, offset, power, sat):
    """The ASC CDL v1.2 formulas (clamped) in float64."""
    y = np.clip(x.astype(np.float64) * slope + offset, 0.0, 1.0) ** np.asarray(power)
    luma = y @ np.array([0.2126, 0.7152, 0.0722])
    return np.clip(luma[..., None] + sat * (y - luma[..., None]), 0.0, 1.0)


@pytest.mark.parametrize("clamp, style", [("none", ocio.CDL_NO_CLAMP), ("asc", ocio.CDL_ASC)])
def test_cdl_matches_pyopencolorio_cdltransform(tmp_path, clamp, style):
    px = sample()
    values = dict(slope=[1.2, 0.9, 1.1], offset=[0.02, -0.01, 0.03], power=[0.9, 1.1, 1.2])
    out = run(tmp_path, "cdl", px, saturation=0.8, clamp=clamp, **values)
    t = ocio.CDLTransform(sat=0.8, **values)
    t.setStyle(style)
    config = ocio.Config.CreateFromFile("ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4")
    proc = config.getProcessor(t).getOptimizedCPUProcessor(CPU_OPTIMIZATION)
    ref = px.copy()
    proc.applyRGB(ref.reshape(-1))
    np.testing.assert_array_equal(out.rgb, ref)
    if clamp == "asc":  # and the ASC's own formulas, independently of OCIO
        formula = asc_cdl(px, values["slope"], values["offset"], values["power"], 0.8)
        np.testing.assert_allclose(out.rgb, formula, atol=2e-6)
        assert out.rgb.min() >= 0.0 and out.rgb.max() <= 1.0
    else:
        assert out.rgb.max() > 1.0 and out.rgb.min() < 0.0


def test_cdl_file_matches_oiiotool_ociofiletransform(tmp_path):
    cc = tmp_path / "grade.cc"
    cc.write_text(CC.format(id="shot1", slope="1.2 0.9 1.1"))
    px = sample()
    out = run(tmp_path, "cdl", px, file="grade.cc")
    oiiotool(tmp_path / "in.exr", "--ociofiletransform", cc, "-d", "float", "-o",
             tmp_path / "ref.exr")
    # oiiotool's processor uses OCIO's fast pow approximation; trinodes computes pow exactly
    np.testing.assert_allclose(out.rgb, read_exr(tmp_path / "ref.exr"), rtol=5e-5, atol=5e-5)
    same = run(tmp_path, "cdl", px, slope=[1.2, 0.9, 1.1], offset=[0.02, -0.01, 0.03],
               power=[0.9, 1.1, 1.2], saturation=0.8)
    np.testing.assert_array_equal(out.rgb, same.rgb)


def test_cdl_reads_ccc_and_cdl_files_with_a_cccid(tmp_path):
    px = sample()
    write_ccc(tmp_path / "shots.ccc", [("a", "1.0 1.0 1.0"), ("b", "1.5 1.5 1.5")])
    a = run(tmp_path, "cdl", px, file="shots.ccc", cccid="a")
    b = run(tmp_path, "cdl", px, file="shots.ccc", cccid="b")
    direct = run(tmp_path, "cdl", px, slope=[1.5, 1.5, 1.5], offset=[0.02, -0.01, 0.03],
                 power=[0.9, 1.1, 1.2], saturation=0.8)
    np.testing.assert_array_equal(b.rgb, direct.rgb)
    assert not np.array_equal(a.rgb, b.rgb)
    cdl = (tmp_path / "shots.ccc").read_text().replace("ColorCorrectionCollection",
                                                       "ColorDecisionList")
    cdl = cdl.replace("<ColorCorrection ", "<ColorDecision><ColorCorrection ")
    cdl = cdl.replace("</ColorCorrection>", "</ColorCorrection></ColorDecision>")
    (tmp_path / "shots.cdl").write_text(cdl)
    np.testing.assert_array_equal(run(tmp_path, "cdl", px, file="shots.cdl", cccid="b").rgb,
                                  direct.rgb)


def test_cdl_file_errors_are_validation_issues(tmp_path):
    write_ccc(tmp_path / "shots.ccc", [("a", "1.0 1.0 1.0")])
    path = write_exr(tmp_path / "in.exr", sample())
    cases = [({"file": "missing.cc"}, "file", "not found"),
             ({"file": "shots.ccc", "cccid": "zz"}, "file", "zz"),
             ({"file": "shots.ccc", "slope": [2.0, 1.0, 1.0]}, "slope", "not both"),
             ({"cccid": "a"}, "cccid", "needs a file")]
    for params, where, text in cases:
        issues = graph_for(path, "cdl", **params).validate()
        assert len(issues) == 1 and issues[0].location == f"/nodes/n/params/{where}", issues
        assert text in issues[0].message


def test_cdl_key_follows_the_file(tmp_path):
    cc = tmp_path / "grade.cc"
    cc.write_text(CC.format(id="x", slope="1.2 0.9 1.1"))
    g = graph_for(write_exr(tmp_path / "in.exr", sample()), "cdl", file=str(cc))
    key = g.render(targets=["n"]).keys["n"]
    cc.write_text(CC.format(id="x", slope="1.3 0.9 1.1"))
    os.utime(cc, ns=(1, 10 ** 18))
    assert g.render(targets=["n"]).keys["n"] != key


# -- saturation --------------------------------------------------------------------------------

def test_luma_weights_come_from_the_working_space():
    rec709 = ColorContext.from_sources(graph={"color": REC709}, env={})
    # the exact Y row of the sRGB matrix; BT.709 rounds it to 0.2126, 0.7152, 0.0722
    np.testing.assert_allclose(luma_weights(rec709), [0.212639, 0.715169, 0.072192], atol=1e-6)
    pinned = ColorContext.from_sources(env={})
    w = luma_weights(pinned)  # ACEScg, through the config's Bradford-adapted XYZ-D65
    assert abs(w.sum() - 1.0) < 1e-12
    np.testing.assert_allclose(w, [0.2722, 0.6741, 0.0537], atol=0.006)
    np.testing.assert_allclose(luma_weights(pinned, "Linear Rec.709 (sRGB)"),
                               luma_weights(rec709), atol=1e-6)


def test_luma_weights_fall_back_to_the_config_default():
    config = ocio.Config.CreateRaw()
    space = ocio.ColorSpace(name="lin")
    config.addColorSpace(space)
    config.setRole("scene_linear", "lin")
    config.setDefaultLumaCoefs([0.3, 0.6, 0.1])
    ctx = ColorContext(config, "custom")
    np.testing.assert_allclose(luma_weights(ctx), [0.3, 0.6, 0.1])


def test_saturation_matches_oiiotool_saturate(tmp_path):
    px = sample(lo=0.0, hi=1.0)
    out = run(tmp_path, "saturation", px, color=REC709, saturation=0.4)
    oiiotool(tmp_path / "in.exr", "--saturate", 0.4, "-d", "float", "-o", tmp_path / "ref.exr")
    # oiiotool uses the rounded BT.709 weights: within (1 - s) * 4e-5 of the exact ones
    np.testing.assert_allclose(out.rgb, read_exr(tmp_path / "ref.exr"), atol=3e-5)


def test_saturation_zero_gives_working_space_luma_and_keeps_greys(tmp_path):
    px = sample()
    px[0, :4] = [[0.5, 0.5, 0.5], [2.0, 2.0, 2.0], [0.0, 0.0, 0.0], [-0.1, -0.1, -0.1]]
    out = run(tmp_path, "saturation", px, saturation=0.0)
    w = luma_weights(ColorContext.from_sources(env={}))
    np.testing.assert_allclose(out.rgb, np.repeat((px @ w)[..., None], 3, -1), atol=2e-6)
    np.testing.assert_allclose(out.rgb[0, :4], px[0, :4], atol=1e-6)


# -- contrast ----------------------------------------------------------------------------------

@pytest.mark.parametrize("contrast, pivot", [(1.5, 0.18), (0.7, 0.5)])
def test_contrast_is_the_pivot_formula(tmp_path, contrast, pivot):
    px = sample()
    px[0, 0] = [pivot, -pivot, 0.0]
    out = run(tmp_path, "contrast", px, contrast=contrast, pivot=pivot)
    x = px.astype(np.float64)
    ref = np.sign(x) * pivot * (np.abs(x) / pivot) ** contrast
    np.testing.assert_allclose(out.rgb, ref, rtol=3e-5, atol=1e-7)
    np.testing.assert_allclose(out.rgb[0, 0], [pivot, -pivot, 0.0], rtol=3e-5)


# -- grade -------------------------------------------------------------------------------------

def test_grade_is_lift_gamma_gain(tmp_path):
    px = sample()
    lift, gamma, gain = [0.02, -0.01, 0.0], [1.2, 0.8, 1.0], [1.1, 0.9, 1.3]
    out = run(tmp_path, "grade", px, lift=lift, gamma=gamma, gain=gain)
    y = (np.array(gain) - np.array(lift)) * px.astype(np.float64) + np.array(lift)
    ref = np.where(y > 0, np.abs(y) ** (1.0 / np.array(gamma)), y)
    np.testing.assert_allclose(out.rgb, ref, rtol=2e-6, atol=2e-7)


def test_grade_matches_oiiotool_mulc_addc_powc(tmp_path):
    px = sample(lo=0.0, hi=1.5)
    lift, gamma, gain = [0.02, 0.01, 0.0], [1.2, 0.8, 1.0], [1.1, 0.9, 1.3]
    out = run(tmp_path, "grade", px, lift=lift, gamma=gamma, gain=gain)
    csv = lambda v: ",".join(repr(float(x)) for x in v)  # noqa: E731
    oiiotool(tmp_path / "in.exr", "--mulc", csv(np.subtract(gain, lift)), "--addc", csv(lift),
             "--powc", csv(1.0 / np.array(gamma)), "-d", "float", "-o", tmp_path / "ref.exr")
    np.testing.assert_allclose(out.rgb, read_exr(tmp_path / "ref.exr"), rtol=2e-6, atol=2e-7)


# -- clamp -------------------------------------------------------------------------------------

@pytest.mark.parametrize("bounds, args", [({"min": 0.0, "max": 1.0}, "min=0:max=1"),
                                          ({"min": 0.1}, "min=0.1"),
                                          ({"max": 0.8}, "max=0.8")])
def test_clamp_matches_oiiotool_clamp(tmp_path, bounds, args):
    px = sample()
    out = run(tmp_path, "clamp", px, **bounds)
    oiiotool(tmp_path / "in.exr", f"--clamp:{args}", "-d", "float", "-o", tmp_path / "ref.exr")
    np.testing.assert_array_equal(out.rgb, read_exr(tmp_path / "ref.exr"))


# -- colorspace looks and LUTs -----------------------------------------------------------------

SHOT = str(shipped_configs()["trinodes://shot"])


def test_colorspace_look_matches_oiiotool_ociolook(tmp_path):
    px = sample(lo=0.0, hi=1.0)
    path = write_exr(tmp_path / "in.exr", px)
    g = Graph(color={"config": SHOT, "context": {"SHOT": "warm"}})
    g.add("src", "read", path=path)
    g.add("n", "colorspace", inputs={"image": "src"}, look="Shot Grade")
    out = g.evaluate("n")
    space = "Linear Rec.709 (sRGB)"
    oiiotool("--colorconfig", SHOT, path, f"--ociolook:from={space}:to={space}:key=SHOT:value=warm",
             "Shot Grade", "-d", "float", "-o", tmp_path / "ref.exr")
    ref = read_exr(tmp_path / "ref.exr")
    assert np.abs(ref - px).max() > 1e-3  # the warm grade does something
    np.testing.assert_allclose(out.rgb, ref, atol=2e-5)


def test_colorspace_lut_file_matches_oiiotool_ociofiletransform(tmp_path):
    lut = os.path.join(os.path.dirname(SHOT), "luts", "warm.cube")
    px = sample(lo=0.0, hi=1.0)
    out = run(tmp_path, "colorspace", px, color={"config": SHOT}, file=lut)
    oiiotool("--colorconfig", SHOT, tmp_path / "in.exr", "--ociofiletransform", lut,
             "-d", "float", "-o", tmp_path / "ref.exr")
    np.testing.assert_allclose(out.rgb, read_exr(tmp_path / "ref.exr"), atol=2e-5)
