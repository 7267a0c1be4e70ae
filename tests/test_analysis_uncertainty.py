"""Multiplicative uncertainty bounds m(ω): analytic values and independent computations."""

from __future__ import annotations

import control
import numpy as np
import pytest

from flightval.analysis.examples import random_stable
from flightval.analysis.sigma import freqresp
from flightval.analysis.uncertainty import (
    SingularPlantError,
    flexible_mode,
    from_function,
    multiplicative_from_additive,
    multiplicative_from_models,
    parameter_variation,
)
from flightval.errors import InputError


def _plant() -> control.StateSpace:
    return random_stable(11, 6, 2, 2)


def test_multiplicative_from_models_matches_dense_formula() -> None:
    # Reference: σ_max((G1 - G0) G0^-1) with numpy inv at each frequency.
    g0 = _plant()
    g1 = control.ss(g0.A * 1.05, g0.B, g0.C, g0.D)
    w = np.logspace(-2, 2, 30)
    m = multiplicative_from_models(g0, g1, w)
    r0, r1 = freqresp(g0, w), freqresp(g1, w)
    ref = [np.linalg.norm((r1[k] - r0[k]) @ np.linalg.inv(r0[k]), 2) for k in range(w.size)]
    np.testing.assert_allclose(m, ref, rtol=1e-10)
    np.testing.assert_allclose(multiplicative_from_additive(g0, r1 - r0, w), ref, rtol=1e-10)


def test_flexible_mode_in_series_equals_formula() -> None:
    # G' = G F with the second-order mode: m from two models equals |F - 1| (docs/architecture.md).
    g = _plant()
    f = control.tf([25.0], [1.0, 2 * 0.1 * 5.0, 25.0])
    gf = control.ss(g * control.append(f, f))
    w = np.logspace(-1, 2, 40)
    np.testing.assert_allclose(
        multiplicative_from_models(g, gf, w), flexible_mode(5.0, 0.1, w), rtol=1e-8
    )
    # Analytic value at ω = ωn: |F - 1| = |(-ωn² + 2jζωn²)/(2jζωn²)| = √(1 + 1/(4ζ²)).
    assert flexible_mode(5.0, 0.1, [5.0])[0] == pytest.approx(np.sqrt(1 + 1 / 0.04), rel=1e-12)


def test_non_square_and_singular_errors() -> None:
    w = np.array([0.1, 1.0])
    ns = random_stable(1, 3, 2, 1)
    with pytest.raises(SingularPlantError, match="non-square"):
        multiplicative_from_models(ns, ns, w)
    # Rank-one C: G(jω) singular at every ω.
    sing = (np.diag([-1.0, -2.0]), np.eye(2), np.ones((2, 2)), np.zeros((2, 2)))
    with pytest.raises(SingularPlantError, match=r"singular at ω=0.1 rad/s") as exc:
        multiplicative_from_models(sing, _plant(), w)
    assert exc.value.omega_rps == pytest.approx(0.1)
    assert isinstance(exc.value, InputError)


def test_user_function_and_transfer_function() -> None:
    # (s+2)/20 at s = jω has magnitude √(ω² + 4)/20.
    w = np.array([0.0, 1.0, 10.0, 100.0])
    np.testing.assert_allclose(
        from_function(control.tf([1.0, 2.0], [20.0]), w), np.sqrt(w**2 + 4) / 20, rtol=1e-14
    )
    np.testing.assert_allclose(from_function(lambda om: 0.1 * om, w), 0.1 * w)
    with pytest.raises(InputError, match="callable returned"):
        from_function(lambda om: -om, w)


def test_first_order_delta_g_is_second_order_accurate() -> None:
    # Exact G_j - G_i minus the first-order formula is O(ε²): halving ε quarters it.
    g = _plant()
    rng = np.random.default_rng(5)
    da, db, dc = (rng.standard_normal(s) for s in ((6, 6), (6, 2), (2, 6)))
    w = np.logspace(-1, 1, 25)
    errs, sizes = [], []
    for eps in (1e-3, 5e-4, 2.5e-4):
        gj = control.ss(g.A + eps * da, g.B + eps * db, g.C + eps * dc, g.D)
        pv = parameter_variation(g, gj, w)
        errs.append(np.abs(pv.delta_g_first_order - pv.delta_g_exact).max())
        sizes.append(np.abs(pv.delta_g_exact).max())
        assert pv.m_exact is not None and pv.m_first_order is not None
        np.testing.assert_allclose(pv.m_first_order, pv.m_exact, rtol=50 * eps)
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.05)
    assert errs[0] < 1e-2 * sizes[0]
