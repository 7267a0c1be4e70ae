"""Robustness checks of a design at one point (flightval.checks) on the real F-16 model."""

from __future__ import annotations

import numpy as np
import pytest

from flightval.analysis.sigma import freqresp
from flightval.checks import check_design, design_loop
from flightval.design.recipes import design_recipe

#: Stevens & Lewis pitch-rate CAS gains (k_alpha, k_q, k_I), evaluated instead of designed.
BOOK_GAINS = (-0.0807, -0.475, 1.361)


@pytest.fixture(scope="module")
def nominal_lin(f16, nominal_trim):
    return f16.linearize(nominal_trim)


def _direct_response(sys, w):
    a, b, c, d = sys
    return c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b) + d


def test_loop_is_plant_times_controller(nominal_lin):
    """K(jw) G(jw) from freqresp equals an independent evaluation by direct solves."""
    design = design_recipe("pitch_rate_cas", nominal_lin, gains=BOOK_GAINS)
    g, k = design_loop(design)
    w = np.array([0.1, 1.0, 10.0])
    kg = freqresp(k, w) @ freqresp(g, w)
    for i, wi in enumerate(w):
        np.testing.assert_allclose(
            kg[i], _direct_response(k, wi) @ _direct_response(g, wi), rtol=1e-10
        )
    # The controller realises u = -K y with y = [alpha_F deg, q deg/s, eps]: at high frequency
    # the q path is the static gain k_q (deg/deg), times 180/pi from rad/s to deg/s.
    assert k.D[0, 1] == pytest.approx(BOOK_GAINS[1] * 180 / np.pi, rel=1e-12)


def test_book_gains_pass_flex_and_gust_bounds(nominal_lin, tmp_path):
    design = design_recipe("pitch_rate_cas", nominal_lin, gains=BOOK_GAINS)
    bounds = {
        "flex_wn_rps": 40.0,
        "flex_zeta": 0.3,
        "gust_sigma_fps": 10.0,
        "gust_scale_ft": 1750.0,
        "gust_output": "q",
        "gust_allowed_error": 0.05,
    }
    pc = check_design(design, nominal_lin, bounds, point="nominal", plot_dir=tmp_path)
    names = {v.name for v in pc.verdicts}
    assert pc.loop_at == "input"  # one elevator, two measurements: only the input loop is square
    assert {"closed_loop_stability", "flexible_mode_input", "gust_attenuation_q_input"} <= names
    assert pc.passed, [v.to_dict() for v in pc.failed]
    assert all(f.exists() and f.stat().st_size > 10_000 for f in pc.figures)
    flex = next(v for v in pc.verdicts if v.name == "flexible_mode_input")
    # Independent recomputation of min over w of -20 log10(|T| m) with the analytic
    # m(w) = |F - 1|, F = wn^2/(s^2 + 2 zeta wn s + wn^2) (docs/architecture.md).
    g, k = design_loop(design)
    w = np.logspace(-2, 3, 300)
    # design_loop returns K for u = -K y, so the input loop gain is L = K G.
    ell = np.array([(_direct_response(k, wi) @ _direct_response(g, wi))[0, 0] for wi in w])
    t = np.abs(ell / (1 + ell))
    wn, z = 40.0, 0.3
    f = wn**2 / ((1j * w) ** 2 + 2 * z * wn * 1j * w + wn**2)
    expected = np.min(-20 * np.log10(t * np.abs(f - 1)))
    assert flex.measured == pytest.approx(expected, abs=1e-6)
    assert flex.unit == "dB" and flex.required == 0.0 and flex.margin == flex.measured


def test_too_large_uncertainty_fails_with_its_frequency(nominal_lin):
    """m = 2 at all frequencies: |T| -> 1 at low frequency (integral action), so |T| < 1/2 fails."""
    design = design_recipe("pitch_rate_cas", nominal_lin, gains=BOOK_GAINS)
    bounds = {"multiplicative_num": [2.0], "multiplicative_den": [1.0]}
    pc = check_design(design, nominal_lin, bounds)
    verdict = next(v for v in pc.verdicts if v.name.startswith("multiplicative_bound"))
    assert not verdict.passed and not pc.passed
    assert verdict.measured < 0 and verdict.margin < 0 and verdict.severity == "fail"
    assert verdict.details["violating_ranges_rps"][0][0] == pytest.approx(0.01)


def test_reduced_model_bound_on_square_lateral_loop(nominal_lin):
    design = design_recipe("lateral_ltr", nominal_lin)
    g, _ = design_loop(design)
    pc = check_design(design, nominal_lin, {"reduced_model_keep_below_rps": 10.0})
    assert pc.loop_at == "output"
    red = next(v for v in pc.verdicts if v.name.startswith("reduced_model"))
    # The partial-fraction reduction keeps the dc gain: m(0) = 0, so the bound cannot be
    # violated at the lowest frequency of the grid.
    assert all(lo > 0.01 for lo, _ in red.details["violating_ranges_rps"])
    assert g.A.shape[0] == 6  # four lateral airframe states and two actuators
