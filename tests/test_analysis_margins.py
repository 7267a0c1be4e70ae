"""Margins: LQR return difference, disk margins (analytic SISO), loop-at-a-time margins."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from flightval.analysis.examples import random_stable, two_input_example
from flightval.analysis.loops import loop_quantities
from flightval.analysis.margins import (
    broken_loop,
    disk_margin,
    disk_margin_from_loop,
    disk_margin_to_gain_phase,
    loop_at_a_time_margins,
    lqr_guarantee_check,
)
from flightval.analysis.shaping import add_integrators, with_precompensator


def test_lqr_loop_satisfies_return_difference_inequality() -> None:
    # Kalman's inequality: σ_min(I + KΦB) ≥ 1 for an LQR gain with R = ρI (docs/architecture.md,
    # "LQR";
    # for a general R only (I + KΦB)ᴴR(I + KΦB) ≥ R holds).
    g = random_stable(31, 6, 2, 2)
    a = g.A + 1.0 * np.eye(6)  # make it open-loop unstable: the guarantee still holds
    k, _, _ = control.lqr(a, g.B, np.diag([1.0, 2, 3, 4, 5, 6]), 0.7 * np.eye(2))
    w = np.logspace(-3, 3, 600)
    v = lqr_guarantee_check(a, g.B, k, w)
    assert v.passed, v.to_dict()
    assert v.details["min_sigma_min"] >= 1.0 - 1e-9
    # Independent: a gain that is not optimal for any diagonal weighting of this problem
    # (LQR gain scaled by 0.2) violates it somewhere.
    v_bad = lqr_guarantee_check(a, g.B, 0.2 * k, w)
    assert not v_bad.passed and v_bad.worst_margin_db < 0 and v_bad.violating_ranges_rps


def test_disk_margin_of_known_siso_loop_is_analytic() -> None:
    # L = 4/(s+1)²: |S - T| = |1 - L|/|1 + L|, |.|² = (x² + 10x + 9)/(x² - 6x + 25), x = ω²,
    # maximal at x = 1 + √20; α = 2/max|S - T| (balanced disk margin, Seiler et al. 2020).
    loop = control.ss(control.tf([4.0], [1.0, 2.0, 1.0]))
    x = 1 + math.sqrt(20.0)
    alpha = 2.0 / math.sqrt((x * x + 10 * x + 9) / (x * x - 6 * x + 25))
    dm = disk_margin_from_loop(loop)
    assert dm.alpha == pytest.approx(alpha, rel=1e-9)
    assert dm.omega_rps == pytest.approx(math.sqrt(x), rel=1e-6)
    assert dm.phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(alpha / 2)), rel=1e-12)
    assert dm.gain_lo == pytest.approx((2 - alpha) / (2 + alpha), rel=1e-12)
    # Cross-check with python-control's grid-based disk margin (upper bound on a grid).
    dm_c, _, pm_c = control.disk_margins(loop, np.logspace(-2, 2, 4001))
    assert dm.alpha <= dm_c <= dm.alpha * (1 + 1e-4)
    assert pm_c == pytest.approx(dm.phase_margin_deg, rel=1e-4)


def test_disk_margin_mimo_matches_python_control_for_decoupled_loop() -> None:
    # A diagonal loop: the full-block disk margin is the worst channel's SISO margin, and it
    # equals python-control's (structured) MIMO disk margin on a dense grid.
    g = add_integrators(with_precompensator(two_input_example(), np.diag([2.0, 20.0])))
    k = 3.0 * np.eye(2)
    dm_in = disk_margin(g, k, "input")
    dm_out = disk_margin(g, k, "output")
    assert dm_in.alpha == pytest.approx(dm_out.alpha, rel=1e-9)  # diagonal: GK = KG
    assert 0.1 < dm_in.alpha < 1.9  # a finite peak, not the α = 2 of |S - T| → 1 at ∞
    per_loop = loop_at_a_time_margins(g, k, "input").disk_alpha
    assert dm_in.alpha == pytest.approx(min(per_loop), rel=1e-9)
    dm_c, _, _ = control.disk_margins(
        control.ss(g * control.ss([], [], [], k)), np.logspace(-2, 2, 4001)
    )
    assert dm_in.alpha <= dm_c <= dm_in.alpha * (1 + 1e-4)


def test_loop_at_a_time_classical_margins_known_loop() -> None:
    # Channel i: k_i/(s(s+1)(s+2)); phase crossover at √2, gain margin 6/k_i (Routh).
    num = [[[1.0], [0.0]], [[0.0], [1.0]]]
    den = [[[1.0, 3.0, 2.0, 0.0], [1.0]], [[1.0], [1.0, 3.0, 2.0, 0.0]]]
    g = control.ss(control.tf(num, den))
    m = loop_at_a_time_margins(g, np.diag([1.0, 3.0]), "output")
    assert m.classical[0].gain_margin == pytest.approx(6.0, rel=1e-8)
    assert m.classical[1].gain_margin == pytest.approx(2.0, rel=1e-8)
    assert m.classical[0].omega_phase_cross_rps == pytest.approx(math.sqrt(2), rel=1e-8)
    # Phase margin from the gain crossover |L(jω)| = 1 solved independently.
    wc = m.classical[0].omega_gain_cross_rps
    lw = 1.0 / (1j * wc * (1j * wc + 1) * (1j * wc + 2))
    assert abs(lw) == pytest.approx(1.0, rel=1e-8)
    assert m.classical[0].phase_margin_deg == pytest.approx(
        180 + math.degrees(np.angle(lw)), abs=1e-6
    )


def test_broken_loop_with_other_loop_closed() -> None:
    # l_1 = L11 - L12 (1 + L22)^-1 L21 for a 2x2 loop (Schur complement), evaluated pointwise.
    big = random_stable(41, 4, 2, 2)
    l1 = broken_loop(big, 0)
    w = np.array([0.3, 2.0])
    lw = np.moveaxis(np.asarray(big(1j * w)), -1, 0)
    ref = lw[:, 0, 0] - lw[:, 0, 1] * lw[:, 1, 0] / (1 + lw[:, 1, 1])
    np.testing.assert_allclose(np.asarray(l1(1j * w)).ravel(), ref, rtol=1e-9)


def test_disk_to_gain_phase_limits() -> None:
    # α = 2 (balanced) covers gains (0, ∞) and 90° of phase.
    lo, hi, pm = disk_margin_to_gain_phase(2.0)
    assert lo == 0.0 and hi == math.inf and pm == pytest.approx(90.0)


def test_full_block_disk_margin_is_conservative_for_coupled_loop() -> None:
    # For a coupled loop the full complex-block margin 1/‖S - I/2‖∞ can only be smaller than
    # python-control's structured (diagonal, μ-based) multiloop disk margin.
    gi = add_integrators(with_precompensator(two_input_example(), np.diag([2.0, 20.0])))
    k = np.array([[3.0, 1.0], [-0.5, 2.0]])
    dm = disk_margin(gi, k, "input")
    ls = control.ss(control.ss([], [], [], k) * gi)
    dm_c, _, _ = control.disk_margins(ls, np.logspace(-2, 2, 2001))
    assert 0.1 < dm.alpha <= dm_c
    # And it is exact for the full-block problem: a grid over ω never goes below it.
    w = np.logspace(-2, 2, 4001)
    lq = loop_quantities(gi, k, w, "input")
    grid_alpha = 1.0 / np.linalg.norm(lq.S - 0.5 * np.eye(2), ord=2, axis=(1, 2)).max()
    assert dm.alpha <= grid_alpha <= dm.alpha * (1 + 1e-4)
