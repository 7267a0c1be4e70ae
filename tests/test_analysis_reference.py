"""Public reference examples of docs/architecture.md: two-input plant and Jordan-form reduction."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

from flightval.analysis.examples import jordan_plant, two_input_example
from flightval.analysis.reduction import modal_reduction
from flightval.analysis.shaping import (
    add_integrators,
    dc_balancing_precompensator,
    with_precompensator,
)
from flightval.analysis.sigma import freqresp, sigma_response


def test_two_input_characteristic_polynomial_and_precompensator() -> None:
    # docs/architecture.md: s⁴ + 6s³ + 50s² + 88s + 80 and P = diag(2, 20) for γ = 1.
    g = two_input_example()
    np.testing.assert_allclose(np.poly(g.A), [1, 6, 50, 88, 80], rtol=1e-12)
    np.testing.assert_allclose(
        dc_balancing_precompensator(g, 1.0), np.diag([2.0, 20.0]), atol=1e-12
    )
    np.testing.assert_allclose(
        dc_balancing_precompensator(g, 3.0), np.diag([6.0, 60.0]), atol=1e-11
    )


def test_two_input_singular_values_cross_between_1_and_10() -> None:
    # The balanced plant GP is diagonal, so its singular values are the two channel gains; they
    # cross (σ_max = σ_min) at one frequency between 1 and 10 rad/s (docs/architecture.md).
    gp = with_precompensator(two_input_example(), np.diag([2.0, 20.0]))

    def gap(w: float) -> float:
        r = freqresp(gp, [w])[0]
        return abs(r[0, 0]) - abs(r[1, 1])

    assert gap(1.0) > 0 > gap(10.0)
    w_x = scipy.optimize.brentq(gap, 1.0, 10.0, xtol=1e-12)
    sv = sigma_response(gp, [w_x]).sv[0]
    assert sv[0] == pytest.approx(sv[1], rel=1e-9)
    # Away from the crossing they differ (so the equality above is not trivial).
    sv3 = sigma_response(gp, [1.0, 10.0]).sv
    assert np.all(sv3[:, 0] / sv3[:, 1] > 1.1)


def test_balanced_integrated_plant_has_equal_sv_and_minus_20_db_per_decade() -> None:
    # After P and integrators: G(s) P / s → I/s at low ω, so σ_max = σ_min = 1/ω.
    gi = add_integrators(with_precompensator(two_input_example(), np.diag([2.0, 20.0])))
    w = np.array([1e-4, 1e-3, 1e-2])
    sv = sigma_response(gi, w).sv
    np.testing.assert_allclose(sv[:, 0], sv[:, 1], rtol=2e-2)  # O(ω) departure from I/s
    np.testing.assert_allclose(sv[:, 0] * w, 1.0, rtol=1e-2)
    slope = 20 * np.diff(np.log10(sv), axis=0) / np.diff(np.log10(w))[:, None]
    np.testing.assert_allclose(slope, -20.0, atol=0.01)
    # Tighter as ω → 0: relative spread of the singular values shrinks ~ linearly with ω.
    spread = (sv[:, 0] - sv[:, 1]) / sv[:, 0]
    assert spread[0] < 1e-3 and spread[0] < spread[1] < spread[2]


def test_jordan_form_reduction_d_matrix_and_multiplicative_error() -> None:
    # docs/architecture.md: keep -1 and -2 → D = [[0,0],[0.2,0]], m(ω) = 0.2 ω √(ω²+1)/√(ω²+100).
    full = jordan_plant()
    red = modal_reduction(full, [-1.0, -2.0])
    np.testing.assert_allclose(red.D, [[0.0, 0.0], [0.2, 0.0]], atol=1e-14)
    assert red.system.nstates == 2
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(red.system.A).real), [-2.0, -1.0])
    w = np.logspace(-2, 3, 200)
    m = red.multiplicative_error(full, w)
    np.testing.assert_allclose(m, 0.2 * w * np.sqrt(w**2 + 1) / np.sqrt(w**2 + 100), rtol=1e-10)
    # m = 1 ⇔ 0.04x² - 0.96x - 100 = 0 with x = ω²: ω = 7.9637..., "near 8.0 rad/s".
    w1 = scipy.optimize.brentq(lambda x: red.multiplicative_error(full, [x])[0] - 1.0, 1.0, 50.0)
    x = (0.96 + math.sqrt(0.96**2 + 16.0)) / 0.08
    assert w1 == pytest.approx(math.sqrt(x), rel=1e-9)
    assert abs(w1 - 8.0) < 0.05
