"""Dryden turbulence: reference filter, spectra, RMS, seeds, altitude laws (MIL-F-8785C)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from flightval.conventions import WIND_NAMES
from flightval.errors import InputError
from flightval.turbulence import (
    KT_TO_FPS,
    DrydenParameters,
    dryden_filter,
    dryden_parameters,
    generate_gusts,
    low_altitude_laws,
    vertical_filter_ccf,
)

V = 502.0


def _params(sigma=10.0, length=1750.0) -> DrydenParameters:
    return dryden_parameters(10000.0, sigma_fps=sigma, length_ft=length)


def test_vertical_filter_matches_design_reference():
    # docs/architecture.md public reference: sigma = 10 ft/s, L = 1750 ft / 502 ft/s.
    A, B, C = vertical_filter_ccf(10.0, 1750.0, V)
    np.testing.assert_allclose(A, [[0.0, 1.0], [-0.0823, -0.5737]], atol=6e-5)
    np.testing.assert_allclose(C, [[2.1728, 13.1192]], atol=6e-5)
    np.testing.assert_array_equal(B, [[0.0], [1.0]])
    # The combined filter carries the same w block.
    f = dryden_filter(_params(), V)
    np.testing.assert_allclose(f.A[3:5, 3:5], A)
    np.testing.assert_allclose(f.C[2, 3:5], C[0])


def test_spectrum_is_the_design_form_and_integrates_to_sigma_squared():
    f = dryden_filter(_params(), V)
    tau = 1750.0 / V
    fr = np.logspace(-4, 2, 400)
    w = 2 * np.pi * fr
    psd = f.psd_one_sided_per_hz(fr)
    # docs/architecture.md spectrum 2 L sigma^2 (1 + 3 L^2 w^2) / (1 + L^2 w^2)^2, L in seconds,
    # read as
    # the one-sided PSD per Hz at w = 2 pi f.
    analytic_w = 2 * tau * 100.0 * (1 + 3 * tau**2 * w**2) / (1 + tau**2 * w**2) ** 2
    np.testing.assert_allclose(psd[2], analytic_w, rtol=1e-10)
    analytic_u = 4 * tau * 100.0 / (1 + tau**2 * w**2)  # MIL-F-8785C 2L/pi form times 2 pi
    np.testing.assert_allclose(psd[0], analytic_u, rtol=1e-10)
    # Normalisation: integral over f of the one-sided PSD is sigma^2 (analytic quadrature).
    for i in range(3):
        val, _ = scipy.integrate.quad(
            lambda x, i=i: f.psd_one_sided_per_hz([x])[i, 0], 0, np.inf, limit=400
        )
        assert val == pytest.approx(100.0, rel=1e-5)


def test_roll_gust_rms_matches_the_standard_closed_form():
    # MIL-F-8785C: Phi_p(Om) = sigma_w^2 / L_w * 0.8 (pi L_w / 4b)^(1/3) / (1 + (4 b Om/pi)^2),
    # integrated in closed form: sigma_p^2 = sigma_w^2 0.8 pi^2/(8 L_w b) (pi L_w/4b)^(1/3).
    p = _params()
    f = dryden_filter(p, V)
    b, lw = p.wingspan_ft, p.L_w_ft
    sigma_p = 10.0 * math.sqrt(
        0.8 * math.pi**2 / (8 * lw * b) * (math.pi * lw / (4 * b)) ** (1 / 3)
    )
    assert math.sqrt(f.output_covariance()[3, 3]) == pytest.approx(sigma_p, rel=1e-9)
    # and MIL-HDBK-1797's approximation 1.9 sigma_w / sqrt(L_w b) is within 2 %
    assert sigma_p == pytest.approx(1.9 * 10.0 / math.sqrt(lw * b), rel=0.02)


def test_exact_discretisation_keeps_the_stationary_covariance():
    # Van Loan's Q_d must satisfy P = A_d P A_d^T + Q_d for the continuous stationary P.
    f = dryden_filter(_params(), V)
    ad, qd = f.discretize(0.01)
    P = f.state_covariance()
    np.testing.assert_allclose(ad @ P @ ad.T + qd, P, rtol=1e-9, atol=1e-12)
    # A_d against the eigen-decomposition-free Pade expm of scipy (independent routine: series).
    series = sum(np.linalg.matrix_power(f.A * 0.01, k) / math.factorial(k) for k in range(12))
    np.testing.assert_allclose(ad, series, rtol=1e-12, atol=1e-14)


@pytest.mark.slow
def test_long_record_rms_and_welch_psd():
    p = _params()
    f = dryden_filter(p, V)
    cov = f.output_covariance()
    # Translational channels: 20 000 s at 20 Hz (correlation time ~3.5 s); rate channels
    # (time constants ~0.06 s): 2 000 s at 100 Hz so that aliasing stays below 1 % up to 2 Hz.
    slow = generate_gusts(f, 0.05, 400_000, seed=2024)
    fast = generate_gusts(f, 0.01, 200_000, seed=2025)
    for rec, idx in ((slow, (0, 1, 2)), (fast, (3, 4, 5))):
        rms = rec.rms()
        # ~100 averaged segments each: per-bin scatter about 10 %.
        nper = 8192 if rec is slow else 4096
        fr, pxx = scipy.signal.welch(rec.values, fs=1 / rec.dt_s, nperseg=nper, axis=0)
        for i in idx:
            name = WIND_NAMES[i]
            # RMS = sigma (rates: the analytic stationary variance, Lyapunov) within 3 %,
            # about 3 standard errors for these record lengths.
            assert rms[name] == pytest.approx(math.sqrt(cov[i, i]), rel=0.03), name
            if i < 3:
                assert rms[name] == pytest.approx(10.0, rel=0.03), name
            # Welch (one-sided, per Hz) on the analytic spectrum; the rate spectra rise like f^2
            # at low f, where the Hann window's leakage dominates, so their band starts higher.
            band = (fr > (0.01 if i < 3 else 0.1)) & (fr < 2.0)
            ratio = pxx[band, i] / f.psd_one_sided_per_hz(fr[band])[i]
            assert np.mean(ratio) == pytest.approx(1.0, abs=0.05), name
            assert np.all(np.abs(np.log(ratio)) < 0.6), name


def test_gust_rate_signs_follow_the_frozen_field():
    # q_w = -(1/V) dw/dt and r_w = +(1/V) dv/dt below the span filters: a central difference over
    # +-0.1 s correlates about +0.62 with the rate of the right sign (-0.62 with the wrong one).
    f = dryden_filter(_params(), V)
    g = generate_gusts(f, 0.01, 30_000, seed=5)
    h, w, v = 10, g.column("w_w"), g.column("v_w")
    dw = (w[2 * h :] - w[: -2 * h]) / (2 * h * 0.01) / V
    dv = (v[2 * h :] - v[: -2 * h]) / (2 * h * 0.01) / V
    assert np.corrcoef(g.column("q_w")[h:-h], -dw)[0, 1] > 0.5
    assert np.corrcoef(g.column("r_w")[h:-h], dv)[0, 1] > 0.5


def test_same_seed_same_record_and_spawned_seeds_differ():
    f = dryden_filter(dryden_parameters(10000.0, "moderate"), V)
    a = generate_gusts(f, 0.01, 2000, seed=42)
    b = generate_gusts(f, 0.01, 2000, seed=np.random.SeedSequence(42))
    np.testing.assert_array_equal(a.values, b.values)
    kids = np.random.SeedSequence(42).spawn(2)
    c = generate_gusts(f, 0.01, 2000, seed=kids[0])
    d = generate_gusts(f, 0.01, 2000, seed=kids[1])
    assert not np.allclose(c.values, d.values)
    np.testing.assert_array_equal(c.values, generate_gusts(f, 0.01, 2000, seed=kids[0]).values)
    assert a.values.shape == (2000, 6) and a.names == WIND_NAMES
    with pytest.raises(ValueError):
        a.values[0, 0] = 1.0  # frozen record
    assert np.all(a.without_rotation().values[:, 3:] == 0)


def test_low_altitude_laws_at_500_ft():
    # MIL-F-8785C 3.7.3 by hand at h = 500 ft: 0.177 + 0.000823*500 = 0.5885.
    k = 0.5885
    p = dryden_parameters(500.0, "moderate")
    sigma_w = 0.1 * 30.0 * KT_TO_FPS
    assert KT_TO_FPS == pytest.approx(1.68781, rel=1e-5)
    assert p.L_w_ft == pytest.approx(500.0)
    assert p.L_u_ft == pytest.approx(500.0 / k**1.2, rel=1e-12)
    assert p.L_u_ft == pytest.approx(944.66, abs=0.01)
    assert p.sigma_w_fps == pytest.approx(sigma_w, rel=1e-12)
    assert p.sigma_u_fps == pytest.approx(sigma_w / k**0.4, rel=1e-12)
    assert p.sigma_u_fps == p.sigma_v_fps and p.L_u_ft == p.L_v_ft
    assert low_altitude_laws(5.0, 10.0)[3] == 10.0  # clipped at 10 ft
    light = dryden_parameters(500.0, "light")
    assert light.sigma_w_fps == pytest.approx(0.1 * 15.0 * KT_TO_FPS)


def test_medium_high_altitude_chart_and_transition():
    # Probability-of-exceedance chart at 10 000 ft (docs/architecture.md, "Library facts the code
    # relies on": about 6.0, 9.4, 23 ft/s;
    # severe 1e-5 read off the chart rows: 23.1 = 23.6 - (23.6 - 22.1) / 3).
    assert dryden_parameters(10000.0, "light").sigma_w_fps == pytest.approx(6.0, abs=0.05)
    assert dryden_parameters(10000.0, "moderate").sigma_w_fps == pytest.approx(9.4, abs=0.05)
    assert dryden_parameters(10000.0, "severe").sigma_w_fps == pytest.approx(23.1, abs=0.05)
    assert dryden_parameters(10000.0, probability=1e-3).sigma_w_fps == pytest.approx(9.4, abs=0.05)
    hi = dryden_parameters(30000.0, "moderate")
    assert hi.L_u_ft == hi.L_w_ft == 1750.0
    # Continuous across 1000 and 2000 ft.
    for h in (1000.0, 2000.0):
        lo, up = dryden_parameters(h - 1e-6, "moderate"), dryden_parameters(h + 1e-6, "moderate")
        assert lo.sigma_w_fps == pytest.approx(up.sigma_w_fps, abs=1e-4)
        assert lo.L_u_ft == pytest.approx(up.L_u_ft, abs=1e-3)
    mid = dryden_parameters(1500.0, "moderate")
    assert mid.L_w_ft == pytest.approx(0.5 * (1000.0 + 1750.0))


def test_bad_input_names_the_allowed_values():
    with pytest.raises(InputError, match="light, moderate, severe"):
        dryden_parameters(5000.0, "stormy")
    with pytest.raises(InputError, match="probability"):
        dryden_parameters(5000.0, probability=0.9)
    with pytest.raises(InputError):
        dryden_parameters(5000.0, sigma_fps=(1.0, 2.0))
