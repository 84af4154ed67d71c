"""Tests of trinodes.method.gamut: METHOD.md "Gamut reprojection".

Tolerances: kernel against reference 1e-5; theta and h of moved colours kept to 1e-4.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trinodes.method.frame import Frame
from trinodes.method.gamut import (
    GAMUT_METHODS,
    gamut_reproject,
    gamut_reproject_reference,
    in_gamut,
    register_gamut_method,
)

AXES = [((0, 0, 0), (1, 1, 1)), ((0.02, 0.01, 0.0), (1.0, 0.9, 0.8)),
        ((0.0, 0.0, 0.0), (0.7, 0.8, 1.0)), ((0, 0, 0), (1.2, 1.0, 0.9))]


def colours(seed, n=20000, lo=-0.6, hi=1.6):
    rng = np.random.default_rng(seed)
    c = rng.uniform(lo, hi, (n, 3))
    c[: n // 4] = rng.uniform(0, 1, (n // 4, 3))            # some already inside
    c[n // 4: n // 4 + 8] = [[1, 1, 1], [0, 0, 0], [1, 0, 0], [1.5, 1.5, 1.5], [-1, -1, -1],
                             [1.0000001, 0.5, 0.5], [0.5, -1e-7, 0.5], [3, 0.2, -0.4]]
    return c.astype(np.float32)


@pytest.mark.parametrize("hdr", [False, True])
@pytest.mark.parametrize("method", ["clip", "preserve_hue"])
@pytest.mark.parametrize("axis", AXES, ids=["default", "coloured", "blue-light", "bright-white"])
def test_in_gamut_unchanged_and_out_of_gamut_inside(axis, method, hdr):
    c = colours(1)
    out = gamut_reproject(c, *axis, method=method, hdr=hdr)
    assert out.dtype == np.float32 and out.shape == c.shape
    assert in_gamut(out, hdr).all()
    inside = in_gamut(c, hdr)
    assert inside.sum() > 1000
    assert np.array_equal(out[inside].view(np.uint32), c[inside].view(np.uint32))  # bit for bit
    if hdr:
        assert np.array_equal(out[(c > 1).any(axis=1) & inside], c[(c > 1).any(axis=1) & inside])


@pytest.mark.parametrize("axis", AXES[:3], ids=["default", "coloured", "blue-light"])
def test_preserve_hue_keeps_theta_and_h(axis):
    c = colours(2)
    fr = Frame.from_axis(*axis)
    out = gamut_reproject(c, *axis)
    th0, r0, h0 = fr.to_cylindrical(c.astype(np.float64))
    th1, r1, h1 = fr.to_cylindrical(out.astype(np.float64))
    moved = ~in_gamut(c)
    keep = moved & (h0 >= 0) & (h0 <= fr.L)
    assert keep.sum() > 1000
    np.testing.assert_allclose(h1[keep], h0[keep], atol=1e-4)
    hue = keep & (r1 > 1e-3)                                 # theta is defined
    dth = np.angle(np.exp(1j * (th1[hue] - th0[hue])))
    assert np.abs(dth).max() <= 1e-4
    assert (r1[keep] <= r0[keep] + 1e-6).all()               # moved towards the axis
    # brighter colours move towards the white point, on the axis at h = L (with the default axis,
    # whose white is the cube's corner, they end there)
    bright = moved & (h0 > fr.L)
    assert bright.sum() > 100 and (h1[bright] <= h0[bright] + 1e-6).all()
    if axis == AXES[0]:
        np.testing.assert_allclose(h1[bright], fr.L, atol=1e-4)


def test_preserve_hue_hdr_moves_only_negatives():
    c = colours(3)
    fr = Frame.from_axis((0, 0, 0), (1, 1, 1))
    out = gamut_reproject(c, hdr=True)
    moved = (c < 0).any(axis=1)
    assert np.array_equal(out[~moved], c[~moved])
    assert (out >= 0).all() and (out[moved] > 1).any()       # values above 1 are allowed
    th0, _, h0 = fr.to_cylindrical(c[moved].astype(np.float64))
    th1, r1, h1 = fr.to_cylindrical(out[moved].astype(np.float64))
    ok = h0 >= 0
    np.testing.assert_allclose(h1[ok], h0[ok], atol=1e-4)
    hue = ok & (r1 > 1e-3)
    assert np.abs(np.angle(np.exp(1j * (th1[hue] - th0[hue])))).max() <= 1e-4


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), axis=st.sampled_from(AXES), hdr=st.booleans(),
       method=st.sampled_from(["clip", "preserve_hue"]))
def test_kernel_matches_reference(seed, axis, hdr, method):
    c = colours(seed, n=2000)
    out = gamut_reproject(c, *axis, method=method, hdr=hdr)
    ref = gamut_reproject_reference(c, *axis, method=method, hdr=hdr)
    assert np.abs(out - ref).max() <= 1e-5


def test_closed_form_example():
    # g = (5/6) (1, 1, 1); the red channel limits: s = (1 - 5/6) / (1.5 - 5/6) = 1/4
    out = gamut_reproject(np.array([[1.5, 0.5, 0.5]], np.float32))
    np.testing.assert_allclose(out, [[1.0, 0.75, 0.75]], atol=1e-6)
    np.testing.assert_array_equal(gamut_reproject(np.array([[1.5, 0.5, 0.5]]), method="clip"),
                                  [[1.0, 0.5, 0.5]])


def test_nan_and_inf_policy():
    c = np.array([[np.nan, 0.5, 2.0], [np.inf, 0.5, 0.5], [-np.inf, 0.5, 2.0],
                  [np.inf, -np.inf, 0.2]], np.float32)
    out = gamut_reproject(c)
    assert np.array_equal(out[0], c[0], equal_nan=True)         # NaN passes through
    np.testing.assert_array_equal(out[1:], np.clip(c[1:], 0, 1))  # inf: clamped channel-wise
    hdr = gamut_reproject(c, hdr=True)
    np.testing.assert_array_equal(hdr[1:], np.maximum(c[1:], 0))
    ref = gamut_reproject_reference(c)
    assert np.array_equal(out, ref.astype(np.float32), equal_nan=True)


def test_registry_and_errors():
    assert {"clip", "preserve_hue"} <= set(GAMUT_METHODS)
    register_gamut_method("halve_test", lambda px, b, w, hdr: px * 0.5)
    try:
        np.testing.assert_array_equal(gamut_reproject(np.ones((2, 3)), method="halve_test"),
                                      0.5 * np.ones((2, 3)))
    finally:
        del GAMUT_METHODS["halve_test"]
    with pytest.raises(ValueError, match="method"):
        gamut_reproject(np.ones((2, 3)), method="aces_rgc_missing")
    with pytest.raises(ValueError):
        gamut_reproject(np.ones((2, 3)), black=(1, 1, 1), white=(1, 1, 1))
    with pytest.raises(TypeError):
        register_gamut_method("bad", 3)


def test_input_untouched_and_layouts():
    c = colours(4, n=600).reshape(20, 30, 3)
    before = c.copy()
    view = c[:, ::2]
    out = gamut_reproject(view)
    assert np.array_equal(c, before) and out.shape == view.shape
    np.testing.assert_array_equal(out, gamut_reproject(np.ascontiguousarray(view)))
    assert gamut_reproject(np.zeros((0, 3))).shape == (0, 3)
