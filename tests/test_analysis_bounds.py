"""Bounds and verdicts on analytic loops: L = (g/s)·I has σ_i(L(jω)) = g/ω exactly."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest

from flightval.analysis.bounds import (
    check_bound,
    check_steady_state,
    gust_disturbance_bound,
    high_frequency_bound,
    low_frequency_bound,
    robust_stability_bound,
    robust_stability_check,
)
from flightval.analysis.examples import random_stable
from flightval.analysis.loops import loop_quantities
from flightval.analysis.uncertainty import flexible_mode
from flightval.analysis.verdict import compare, violating_ranges
from flightval.errors import InputError


def _integrator_loop(g: float) -> tuple:
    return (np.zeros((2, 2)), g * np.eye(2), np.eye(2), np.zeros((2, 2)))


W = np.logspace(-3, 3, 601)  # contains 0.01, 0.1, 1, 10, ... exactly (100 points per decade)


def test_low_frequency_bound_pass_and_fail_ranges() -> None:
    b = low_frequency_bound(0.1, attenuation=0.01)  # σ_min(L) ≥ 40 dB below 0.1 rad/s
    v = check_bound(b, loop_quantities(_integrator_loop(20.0), np.eye(2), W))
    assert v.passed and v.violating_ranges_rps == ()
    # Worst at ω_d: 20 log10((20/0.1)/100) = 6.02 dB.
    assert v.worst_margin_db == pytest.approx(20 * math.log10(2.0), rel=1e-9)
    assert v.worst_omega_rps == pytest.approx(0.1)
    v = check_bound(b, loop_quantities(_integrator_loop(5.0), np.eye(2), W))
    # g/ω < 100 ⇔ ω > 0.05: violated from the first grid point above 0.05 up to 0.1.
    assert not v.passed and len(v.violating_ranges_rps) == 1
    lo, hi = v.violating_ranges_rps[0]
    assert lo == pytest.approx(W[W > 0.05][0]) and hi == pytest.approx(0.1)
    assert v.worst_margin_db == pytest.approx(20 * math.log10(0.5), rel=1e-9)
    json.dumps(v.to_dict(), allow_nan=False)


def test_high_frequency_bound_with_slope() -> None:
    # Bound -20 dB at 10 rad/s falling 20 dB/dec: 0.1·(10/ω); L = g/ω ⇒ constant margin.
    b = high_frequency_bound(10.0, level_db=-20.0, slope_db_per_decade=-20.0)
    v = check_bound(b, loop_quantities(_integrator_loop(0.5), np.eye(2), W))
    assert v.passed
    assert v.worst_margin_db == pytest.approx(20 * math.log10(1.0 / 0.5), rel=1e-9)
    v = check_bound(b, loop_quantities(_integrator_loop(2.0), np.eye(2), W))
    assert not v.passed and v.violating_ranges_rps == ((10.0, 1000.0),)
    assert v.worst_margin_db == pytest.approx(20 * math.log10(0.5), rel=1e-9)


def test_robust_stability_verdict_and_perturbed_closed_loop() -> None:
    # L = (g/s)I ⇒ T = g/(s+g) I; m from a neglected mode (ωn = 20, ζ = 0.05). If
    # σ_max(T) < 1/m everywhere, G' = G F must give a stable closed loop (small-gain theorem).
    wn, zeta = 20.0, 0.05
    m = flexible_mode(wn, zeta, W)
    b = robust_stability_bound(W, m, source="flexible mode")
    for g, expect in ((0.5, True), (15.0, False)):
        lq = loop_quantities(_integrator_loop(g), np.eye(2), W)
        v = check_bound(b, lq)
        tw = g / np.abs(1j * W + g)
        assert v.worst_margin_db == pytest.approx(-20 * math.log10((tw * m).max()), rel=1e-9)
        assert v.passed is expect
        v2 = robust_stability_check(lq, m, source="flexible mode")
        assert v2.passed is expect
        assert v2.worst_margin_db == pytest.approx(v.worst_margin_db, rel=1e-12)
        if not expect:
            assert any(lo <= wn <= hi for lo, hi in v.violating_ranges_rps)
    f = control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2])
    loop = control.ss(_integrator_loop(0.5)[0], *_integrator_loop(0.5)[1:]) * control.append(f, f)
    cl = control.feedback(loop, control.ss([], [], [], np.eye(2)))
    assert np.all(np.linalg.eigvals(cl.A).real < 0)


def test_steady_state_error_check() -> None:
    # L = k/(s+1) I: σ_min(L(0)) = k, r/δ = 1/0.1 = 10.
    def lag(k: float) -> tuple:
        return (-np.eye(2), k * np.eye(2), np.eye(2), np.zeros((2, 2)))

    v = check_steady_state(lag(20.0), r=1.0, delta=0.1)
    assert v.passed and v.worst_margin_db == pytest.approx(20 * math.log10(2.0))
    v = check_steady_state(lag(5.0), r=1.0, delta=0.1)
    assert not v.passed and v.worst_margin_db == pytest.approx(20 * math.log10(0.5))
    v = check_steady_state(_integrator_loop(1.0), r=1.0, delta=0.1)
    assert v.passed and v.worst_margin_db == math.inf
    assert v.to_dict()["worst_margin_db"] is None
    with pytest.raises(InputError, match="need both > 0"):
        check_steady_state(lag(1.0), r=1.0, delta=0.0)


def test_gust_bound_from_filter_equals_bound_from_spectrum() -> None:
    # docs/architecture.md vertical gust filter (σ = 10 ft/s, L = 1750/502 s) realises the spectrum
    # 2Lσ²(1 + 3L²ω²)/(1 + L²ω²)²; the bound through filter or spectrum must agree (to the
    # 4-5 digits of the published coefficients), and equal σ_max(CΦBw)|H_w|/e computed densely.
    filt = control.ss([[0.0, 1.0], [-0.0823, -0.5737]], [[0.0], [1.0]], [[2.1728, 13.1192]], 0)
    lt, sig = 1750.0 / 502.0, 10.0

    def psd(w: np.ndarray) -> np.ndarray:
        return 2 * lt * sig**2 * (1 + 3 * (lt * w) ** 2) / (1 + (lt * w) ** 2) ** 2

    p = random_stable(51, 4, 2, 1)
    a, bw, c = p.A, p.B, p.C
    b1 = gust_disturbance_bound(a, bw, c, 2.0, allowed_error=0.5, gust_filter=filt)
    b2 = gust_disturbance_bound(a, bw, c, 2.0, allowed_error=0.5, gust_psd=psd)
    w = np.logspace(-2, np.log10(2.0), 40)
    np.testing.assert_allclose(b1.evaluate(w), b2.evaluate(w), rtol=2e-3)
    ref = []
    for wk in w:
        d = c @ np.linalg.solve(1j * wk * np.eye(4) - a, bw)
        hw = (2.1728 + 13.1192j * wk) / ((1j * wk) ** 2 + 0.5737j * wk + 0.0823)
        ref.append(np.linalg.norm(d, 2) * abs(hw) / 0.5)
    np.testing.assert_allclose(b1.evaluate(w), ref, rtol=1e-10)
    assert np.isnan(b1.evaluate([3.0])[0])  # outside ω ≤ ω_d
    json.dumps(b1.to_dict(), allow_nan=False)


def test_compare_and_ranges_on_synthetic_data() -> None:
    w = np.array([1.0, 2, 3, 4, 5, 6])
    q = np.array([2.0, 0.5, 0.5, 2.0, 0.1, 2.0])
    v = compare("x", w, q, 1.0, "lower", "q > 1")
    assert v.violating_ranges_rps == ((2.0, 3.0), (5.0, 5.0))
    assert v.worst_omega_rps == 5.0 and v.worst_margin_db == pytest.approx(-20.0)
    assert violating_ranges(w, np.zeros(6, bool)) == ()
    v = compare("y", w, q, 1.0, "upper", "q < 1", mask=w >= 5)
    assert v.violating_ranges_rps == ((6.0, 6.0),)
    assert v.worst_margin_db == pytest.approx(-20 * math.log10(2.0))
    d = v.to_dict()
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    with pytest.raises(InputError, match="exactly one of level_db or attenuation"):
        low_frequency_bound(1.0, level_db=20.0, attenuation=0.1)
