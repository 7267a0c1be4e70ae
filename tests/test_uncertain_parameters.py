"""Uncertain aircraft data (issue #18, linear part): the CasADi parameter vector, its exact
linear sensitivities, the parameter box and its largest scale, JSBSim's mass/c.g. mapping.

Tolerances: the nominal parameterised model equals the model before the parameter vector to
1e-12 (relative, max(1, |value|)); the exact sensitivities of A, B, C, D equal central
differences of the relinearised model (step 1e-5) to 1e-6 relative to the largest entry of
each matrix (measured 8e-10); the bisection scale matches a brute-force grid within one grid
step plus the bisection tolerance.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from flightval.analysis.sigma import freqresp
from flightval.lti import LinearSystem
from flightval.models.parameters import (
    CASADI_PARAMETERS,
    PARAMETER_NAMES,
    casadi_index,
    nominal_vector,
    parameter_vector,
)
from flightval.models.sensitivity import linear_sensitivities, linearize_at
from flightval.trim import FlightCondition
from flightval.uncertainty.box import SCALE_RTOL, box_bound, largest_scale, vertex_signs

REFERENCE = Path(__file__).parent / "data" / "casadi_f16_nominal_reference.json"


def test_parameter_list_names_units_and_vector():
    assert len(set(PARAMETER_NAMES)) == len(PARAMETER_NAMES)
    assert all(p.unit for p in CASADI_PARAMETERS)
    p0 = nominal_vector()
    assert p0[casadi_index("mass")] == 1.0 and p0[casadi_index("xcg_shift")] == 0.0
    p = parameter_vector({"mass": 1.05, "xcg_shift": 0.01})
    assert p[casadi_index("mass")] == 1.05 and p[casadi_index("xcg_shift")] == 0.01
    with pytest.raises(Exception, match="simulation"):
        casadi_index("actuator_delay_s")
    from typing import get_args

    from flightval.scenario.choices import ParameterName

    assert get_args(ParameterName) == PARAMETER_NAMES  # the scenario's allowed names


def test_nominal_model_equals_the_model_before_the_parameter_vector(f16):
    """Reference values written by the model before issue #18 at 12 random points."""
    ref = json.loads(REFERENCE.read_text())["points"]
    for pt in ref:
        xdot, y = f16.evaluate(pt["x"], pt["u"], pt["wind"], pt["xcg"])
        for got, want in ((xdot, pt["xdot"]), (y, pt["y"])):
            want = np.asarray(want)
            assert np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want))) < 1e-12
        jac = f16.jacobians(pt["x"], pt["u"], pt["wind"], pt["xcg"])
        for got, want in zip(jac, pt["jac"], strict=True):
            got, want = np.asarray(got), np.asarray(want)
            assert np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want))) < 1e-12
        # the parameterised function at the nominal p is the same function
        xd_p, _ = f16.function_p(pt["x"], pt["u"], pt["wind"], pt["xcg"], f16.p_nominal)
        assert np.array_equal(np.asarray(xd_p).ravel(), xdot)


def test_xcg_shift_is_the_same_as_moving_the_condition_xcg(f16, nominal_trim):
    x, u = nominal_trim.x, nominal_trim.u
    shifted = f16.evaluate(x, u, None, 0.35, p=parameter_vector({"xcg_shift": 0.02}))
    moved = f16.evaluate(x, u, None, 0.37)
    np.testing.assert_allclose(shifted[0], moved[0], rtol=0, atol=1e-12)


def test_inertia_multiplier_matches_an_inertia_override(nominal_trim):
    """jyy = 1.1 scales C5..C7 by the exact ratio; the override recomputes the exact C's
    (which differ from the rounded data constants by < 0.3 %)."""
    from flightval.models.casadi_f16 import CasadiF16

    base = CasadiF16()
    over = CasadiF16(jyy_slugft2=55814.0 * 1.1)
    x = nominal_trim.x.copy()
    x[6:9] = [0.2, 0.1, -0.1]  # rates so that every inertia term acts
    u = nominal_trim.u
    got = base.evaluate(x, u, p=parameter_vector({"jyy": 1.1}))[0]
    want = over.evaluate(x, u)[0]
    np.testing.assert_allclose(got[6:9], want[6:9], rtol=3e-3, atol=1e-6)


def test_trim_at_dispersed_mass_holds_for_that_model(f16):
    cond = FlightCondition(vt_fps=502.0, alt_ft=10000.0)
    p = parameter_vector({"mass": 1.1})
    nominal, heavy = f16.trim(cond), f16.trim(cond, p=p)
    assert nominal.converged and heavy.converged
    assert heavy.x[1] > nominal.x[1] + math.radians(0.05)  # more lift needed: more alpha
    xdot, _ = f16.evaluate(heavy.x, heavy.u, None, cond.xcg, p=p)
    assert np.max(np.abs(xdot[[0, 1, 2, 6, 7, 8]])) < 1e-8
    lin = f16.linearize(heavy, p=p)
    assert lin.A.shape == (13, 13)


@pytest.fixture(scope="module")
def trim_10k(f16):
    return f16.trim(FlightCondition(vt_fps=502.0, alt_ft=10000.0, xcg=0.3))


def test_sensitivities_match_central_differences_of_the_nonlinear_model(f16, trim_10k):
    """∂A/∂p_i .. ∂D/∂p_i (exact, CasADi) against (J(p + h e_i) - J(p - h e_i)) / 2h of the
    Jacobians at the same (x0, u0), h = 1e-5, every CasADi parameter."""
    sens = linear_sensitivities(f16, trim_10k)
    assert sens.dA.shape == (len(CASADI_PARAMETERS), 13, 13)
    assert sens.dC.shape == (len(CASADI_PARAMETERS), 17, 13)
    h = 1e-5
    for i in range(len(CASADI_PARAMETERS)):
        up, down = f16.p_nominal.copy(), f16.p_nominal.copy()
        up[i] += h
        down[i] -= h
        lin_up, lin_down = linearize_at(f16, trim_10k, up), linearize_at(f16, trim_10k, down)
        for name in ("A", "B", "C", "D", "Bw", "Dw"):
            fd = (getattr(lin_up, name) - getattr(lin_down, name)) / (2 * h)
            exact = getattr(sens, f"d{name}")[i]
            scale = max(np.max(np.abs(exact)), np.max(np.abs(fd)), 1e-12)
            assert np.max(np.abs(fd - exact)) <= 1e-6 * scale, (CASADI_PARAMETERS[i].name, name)
    # a few entries that must move: Cm static on M_alpha, mass on Z_alpha, elevator on M_de
    q, alpha = 7, 1
    assert abs(sens.dA[sens.index("cm_static"), q, alpha]) > 0.1
    assert abs(sens.dA[sens.index("mass"), alpha, alpha]) > 0.1
    assert abs(sens.dB[sens.index("elevator_effectiveness"), q, 1]) > 0.01
    assert np.all(sens.dA[sens.index("aileron_effectiveness")] == 0.0)


def test_first_order_shift_is_the_sensitivity(f16, trim_10k):
    sens = linear_sensitivities(f16, trim_10k)
    lin = f16.linearize(trim_10k)
    delta = np.zeros(len(CASADI_PARAMETERS))
    delta[sens.index("damping_pitch")] = 0.3
    moved = sens.shifted(lin, delta)
    exact = linearize_at(f16, trim_10k, f16.p_nominal + delta)
    np.testing.assert_allclose(moved.A, exact.A, atol=1e-12)  # A is affine in the damping


# -- the box on a small case --------------------------------------------------------------


def _first_order_loop():
    """G(s) = b/(s + a) with a = 1 + p1, b = 2 (1 + p2), controller u = -k y, k = 3."""
    a, b, k = 1.0, 2.0, 3.0

    def plant(d1: float = 0.0, d2: float = 0.0) -> LinearSystem:
        return LinearSystem(
            np.array([[-(a + d1)]]), np.array([[b * (1 + d2)]]), np.eye(1), np.zeros((1, 1))
        )

    w = np.logspace(-2, 2, 200)
    g = freqresp(plant(), w)[:, 0, 0]
    sigma_t = np.abs(g * k / (1 + g * k))
    directions = [
        (np.array([[-1.0]]), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1))),
        (np.zeros((1, 1)), np.array([[b]]), np.zeros((1, 1)), np.zeros((1, 1))),
    ]
    return plant, w, g, sigma_t, directions


def test_largest_scale_bisection_tolerance():
    for s_star in (0.0137, 0.7, 3.3):
        s, capped, calls = largest_scale(lambda s, s_star=s_star: s < s_star, 16.0, guess=1.0)
        assert not capped and s < s_star and s >= s_star * (1 - 2 * SCALE_RTOL)
        assert calls < 25
    assert largest_scale(lambda s: True, 4.0)[:2] == (4.0, True)


def test_largest_joint_box_matches_a_brute_force_grid():
    plant, w, g, sigma_t, directions = _first_order_loop()
    half = np.array([0.4, 0.5])
    bb = box_bound(
        plant(), sigma_t, "multiplicative", directions, half, w, names=["a", "b"],
        plant_at=lambda d: plant(*d), s_max=16.0,
    )  # fmt: skip
    assert bb.first_order_method == "vertices" and bb.n_vertices_first_order == 4

    def m_first(d1, d2):
        dg = first_order(d1, d2)
        return np.abs(dg / g)

    def first_order(d1, d2):
        # ΔG = C Φ ΔB + C Φ ΔA Φ B for the scalar plant
        phi = 1.0 / (1j * w + 1.0)
        return phi * (2.0 * d2) + phi * (-d1) * phi * 2.0

    def m_exact(d1, d2):
        return np.abs((freqresp(plant(d1, d2), w)[:, 0, 0] - g) / g)

    # first-order m over the box is its maximum over the vertices (convexity): check on a grid
    grid = np.linspace(-1, 1, 9)
    m_grid = np.max([m_first(x * half[0], y * half[1]) for x in grid for y in grid], axis=0)
    np.testing.assert_allclose(bb.m_first_order, m_grid, rtol=1e-12)
    # brute force over scales: the first failing scale of each bound on a grid of step 0.01
    step = 0.01
    scales = np.arange(step, 16.0, step)

    def first_fail(m_at):
        for s in scales:
            peak = max(np.max(sigma_t * m_at(s * v[0] * half[0], s * v[1] * half[1]))
                       for v in vertex_signs(2))  # fmt: skip
            if peak >= 1.0:
                return s
        return math.inf

    s1, se = first_fail(m_first), first_fail(m_exact)
    assert s1 - step <= bb.scale_first_order < s1
    assert se - step - SCALE_RTOL * se <= bb.scale_exact < se
    # per parameter: the same with the other nominal
    per = {p.name: p for p in bb.per_parameter}
    for name, i in (("a", 0), ("b", 1)):

        def m_one(d1, d2, i=i):
            return m_exact(d1 if i == 0 else 0.0, d2 if i == 1 else 0.0)

        s_i = first_fail(m_one)
        assert s_i - step - SCALE_RTOL * s_i <= per[name].scale_exact < s_i


def test_parameter_without_effect_leaves_the_box():
    plant, w, _, sigma_t, directions = _first_order_loop()
    zero = tuple(np.zeros((1, 1)) for _ in range(4))
    bb = box_bound(plant(), sigma_t, "multiplicative", [directions[0], zero], [0.3, 0.3], w,
                   names=["a", "none"], plant_at=lambda d: plant(d[0], 0.0))  # fmt: skip
    assert bb.n_vertices_first_order == 2 and "none" in bb.note
    assert bb.per_parameter[1].scale_first_order == bb.scale_max
    json.dumps(bb.to_dict())


def test_total_sensitivities_match_central_differences_of_retrimmed_models(f16, trim_10k):
    """Total dA/dp .. dD/dp (the trim shift by the implicit function theorem) against
    re-trimming and relinearising at p ± h (h = 1e-4, trim tolerance 1e-9): within 1e-5
    relative to the largest entry, with an absolute floor of 1e-8 for matrices whose
    sensitivity is zero (measured 4e-8 relative)."""
    from flightval.models.sensitivity import total_sensitivities

    cond = trim_10k.condition
    total = total_sensitivities(f16, trim_10k)
    assert total.total and total.dx0 is not None and total.du0 is not None
    h = 1e-4
    for i in range(len(CASADI_PARAMETERS)):
        up, down = f16.p_nominal.copy(), f16.p_nominal.copy()
        up[i] += h
        down[i] -= h
        t_up = f16.trim(cond, warm_start=trim_10k, p=up)
        t_down = f16.trim(cond, warm_start=trim_10k, p=down)
        assert t_up.converged and t_down.converged
        np.testing.assert_allclose(total.dx0[:, i], (t_up.x - t_down.x) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(total.du0[:, i], (t_up.u - t_down.u) / (2 * h), atol=1e-6)
        l_up, l_down = f16.linearize(t_up, p=up), f16.linearize(t_down, p=down)
        for name in ("A", "B", "C", "D"):
            fd = (getattr(l_up, name) - getattr(l_down, name)) / (2 * h)
            exact = getattr(total, f"d{name}")[i]
            scale = max(np.max(np.abs(exact)), np.max(np.abs(fd)), 1e-3)
            err = np.max(np.abs(fd - exact))
            assert err <= max(1e-5 * scale, 1e-8), (CASADI_PARAMETERS[i].name, name, err)
    # a heavier aircraft trims at a larger alpha: d alpha0 / d mass > 0
    assert total.dx0[1, total.index("mass")] > 0.0
