"""Trim of the CasADi F-16 against Stevens & Lewis Tables 3.6-2 and 3.6-3 (3rd ed.)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flightval.errors import InputError
from flightval.trim import (
    FlightCondition,
    coordinated_turn_phi,
    rate_of_climb_theta,
    trim_grid,
)


def _deg(rad: float) -> float:
    return math.degrees(rad)


# Table 3.6-3 (VT 502 ft/s, h 0): xcg -> (throttle, elevator deg, alpha rad); tolerances are half
# a unit of the last printed digit
@pytest.mark.parametrize(
    ("xcg", "throttle", "elevator", "alpha"),
    [(0.35, 0.1385, -0.7588, 0.03691), (0.30, 0.1485, -1.931, 0.03936),
     (0.38, 0.1325, -0.05590, 0.03544)],
)  # fmt: skip
def test_table_3_6_3_level(f16, xcg, throttle, elevator, alpha):
    res = f16.trim(FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=xcg))
    assert res.converged, res.message
    assert res.u[0] == pytest.approx(throttle, abs=5e-5)
    el_digits = 5e-6 if abs(elevator) < 0.1 else (5e-5 if abs(elevator) < 1 else 5e-4)
    assert res.u[1] == pytest.approx(elevator, abs=el_digits)
    assert res.x[1] == pytest.approx(alpha, abs=5e-6)
    # wings level, symmetric: theta = alpha (rate-of-climb constraint with gamma = 0)
    assert res.x[4] == pytest.approx(res.x[1], abs=1e-14)
    np.testing.assert_allclose(res.u[2:], 0.0, atol=1e-10)
    assert res.x[2] == pytest.approx(0.0, abs=1e-12)


def test_table_3_6_3_coordinated_turn(f16):
    res = f16.trim(FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.30, turn_rate_rps=0.3))
    assert res.converged, res.message
    x, u = res.x, res.u
    # printed values; half a unit of the last digit
    assert x[1] == pytest.approx(0.2485, abs=5e-5)
    assert x[2] == pytest.approx(4.8e-4, abs=5e-6)
    assert x[3] == pytest.approx(1.367, abs=5e-4)
    assert x[4] == pytest.approx(0.05185, abs=5e-6)
    assert x[6] == pytest.approx(-0.01555, abs=5e-6)
    assert x[7] == pytest.approx(0.2934, abs=5e-5)
    assert x[8] == pytest.approx(0.06071, abs=5e-6)
    assert u[0] == pytest.approx(0.8499, abs=5e-5)
    assert u[1] == pytest.approx(-6.256, abs=5e-4)
    # the lateral trim is nearly singular; the book's search stopped at 0.09891 while the exact
    # solution is 0.098893 (docs/architecture.md "How close a trim can get"): 2e-5 allowed
    assert u[2] == pytest.approx(0.09891, abs=2e-5)
    assert u[3] == pytest.approx(-0.4218, abs=5e-5)
    # the body rates satisfy the turn kinematics: psi-dot = 0.3, theta-dot = 0, phi-dot = 0
    assert res.xdot[5] == pytest.approx(0.3, abs=1e-12)
    assert res.xdot[3] == pytest.approx(0.0, abs=1e-12)
    assert res.xdot[4] == pytest.approx(0.0, abs=1e-12)


def _printed(text: str) -> tuple[float, float]:
    """A printed number and half a unit of its last printed digit."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return float(text), 0.5 * 10.0**-decimals


# Table 3.6-2, h 0, xcg 0.35: VT -> (throttle, alpha deg, elevator deg) as printed
@pytest.mark.parametrize(
    ("vt", "throttle", "alpha_deg", "elevator"),
    [(130, "0.816", "45.6", "20.1"), (200, "0.287", "19.7", "0.723"),
     (300, "0.122", "8.49", "-0.591"), (500, "0.137", "2.14", "-0.756"),
     (800, "0.378", "-0.045", "-0.943")],
)  # fmt: skip
def test_table_3_6_2_level(f16, vt, throttle, alpha_deg, elevator):
    res = f16.trim(FlightCondition(vt_fps=float(vt), alt_ft=0.0, xcg=0.35))
    assert res.converged, res.message
    for value, text in ((res.u[0], throttle), (_deg(res.x[1]), alpha_deg), (res.u[1], elevator)):
        printed, tol = _printed(text)
        assert value == pytest.approx(printed, abs=tol)


def test_130_fps_lies_beyond_the_alpha_table(f16):
    # 45.6 deg is beyond the last alpha breakpoint (45): reproducing the book needs extrapolation
    res = f16.trim(FlightCondition(vt_fps=130.0, alt_ft=0.0, xcg=0.35))
    assert res.converged and _deg(res.x[1]) > 45.0


def test_residuals_vanish_independently(f16, nominal_trim):
    # re-evaluate the model at the trim state and controls (not the solver's own numbers)
    xdot, y = f16.evaluate(nominal_trim.x, nominal_trim.u, xcg=0.35)
    np.testing.assert_allclose(xdot[[0, 1, 2, 6, 7, 8, 12]], 0.0, atol=1e-9)
    assert nominal_trim.cost < 1e-18
    # level flight at sea level: altitude rate zero, north rate = vt (psi = 0, gamma = 0)
    assert xdot[11] == pytest.approx(0.0, abs=1e-9)
    assert xdot[9] == pytest.approx(502.0, rel=1e-12)
    np.testing.assert_allclose(y, nominal_trim.y, rtol=1e-14)


def test_pull_up_needs_throttle_above_one(f16):
    # published pull-up at 0.3 rad/s, xcg 0.30 needs throttle 1.023 (docs/architecture.md "Trim
    # constraints")
    cond = FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.30, pull_up_rate_rps=0.3)
    res = f16.trim(cond.with_(allow_throttle_above_one=True))
    assert res.converged, res.message
    assert res.u[0] == pytest.approx(1.023, abs=5e-4)
    assert res.x[7] == pytest.approx(0.3, abs=1e-15)
    assert res.x[4] == pytest.approx(res.x[1], abs=1e-15)  # theta = alpha + gamma
    capped = f16.trim(cond)
    assert not capped.converged
    assert "throttle at its upper limit 1" in capped.message
    assert "residual" in capped.message


def test_infeasible_point_is_reported_not_converged(f16):
    res = f16.trim(FlightCondition(vt_fps=100.0, alt_ft=0.0, xcg=0.35))
    assert not res.converged
    assert res.cost > 1e-6
    assert "largest residual" in res.message and "limit" in res.message
    # the reported residual is the model's own derivative at the returned point
    xdot, _ = f16.evaluate(res.x, res.u, xcg=0.35)
    assert np.max(np.abs(xdot[[0, 1, 2, 6, 7, 8]])) > 1e-4


def test_climb_and_turn_constraints(f16):
    gamma = math.radians(5.0)
    res = f16.trim(FlightCondition(vt_fps=502.0, alt_ft=5000.0, xcg=0.35, gamma_rad=gamma))
    assert res.converged, res.message
    assert res.x[4] - res.x[1] == pytest.approx(gamma, abs=1e-12)
    xdot, _ = f16.evaluate(res.x, res.u, xcg=0.35)
    assert xdot[11] == pytest.approx(502.0 * math.sin(gamma), rel=1e-9)  # h-dot = V sin(gamma)
    # constraint formulas reduce to the textbook special cases for phi = beta = 0
    assert rate_of_climb_theta(0.1, 0.0, 0.0, 0.05) == pytest.approx(0.15, abs=1e-14)
    # coordinated level turn with beta = 0: tan(phi) = G cos(beta)/cos(alpha) ... = G/cos(alpha)
    big_g = 0.1 * 500.0 / 32.17
    phi = coordinated_turn_phi(0.1, 0.0, 0.0, 0.1, 500.0, 32.17)
    assert math.tan(phi) == pytest.approx(big_g / math.cos(0.1), rel=1e-12)


def test_warm_start_and_grid(f16, nominal_trim):
    cold = f16.trim(FlightCondition(vt_fps=520.0, alt_ft=1000.0, xcg=0.35))
    warm = f16.trim(FlightCondition(vt_fps=520.0, alt_ft=1000.0, xcg=0.35),
                    warm_start=nominal_trim)  # fmt: skip
    assert warm.converged and cold.converged
    np.testing.assert_allclose(warm.u, cold.u, atol=1e-9)
    assert warm.iterations <= cold.iterations
    vts, alts = [400.0, 500.0, 600.0], [0.0, 10000.0]
    grid = trim_grid(f16, vts, alts, 0.35)
    assert len(grid) == 6
    for i, res in enumerate(grid):
        assert res.converged, res.message
        assert res.condition.alt_ft == alts[i // 3] and res.condition.vt_fps == vts[i % 3]
        single = f16.trim(res.condition)
        np.testing.assert_allclose(res.u, single.u, atol=1e-8)


def test_bad_conditions_raise(f16):
    with pytest.raises(InputError, match="vt_fps"):
        f16.trim(FlightCondition(vt_fps=-1.0, alt_ft=0.0))
    with pytest.raises(InputError, match="xcg"):
        f16.trim(FlightCondition(vt_fps=500.0, alt_ft=0.0, xcg=1.5))


def test_trim_prints_nothing(f16, capfd):
    f16.trim(FlightCondition(vt_fps=100.0, alt_ft=0.0))  # includes the least-squares fallback
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_to_dict_is_plain_json(nominal_trim):
    import json

    d = json.loads(json.dumps(nominal_trim.to_dict(), allow_nan=False))
    assert d["converged"] is True
    assert set(d["controls"]) == {"throttle", "elevator", "aileron", "rudder"}
    assert d["state"]["alpha"] == pytest.approx(0.03691, abs=5e-6)
    assert d["units"]["vt"] == "ft/s"
