"""Exact linearisation of the CasADi F-16: published linear model, finite differences, modes."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from flightval.conventions import LATERAL_STATES, LONGITUDINAL_STATES, STATE_NAMES
from flightval.errors import InputError
from flightval.linearize import identify_modes
from flightval.trim import FlightCondition


@pytest.fixture(scope="module")
def lin(f16, nominal_trim):
    return f16.linearize(nominal_trim)


def test_published_longitudinal_model(lin):
    # Stevens & Lewis, 502 ft/s, h 0, xcg 0.35, states [vt, alpha, theta, q], elevator in deg:
    # A row 1 and the B column as printed (5 significant digits -> 1e-4 relative)
    lon = lin.select(["vt", "alpha", "theta", "q"], ["elevator"])
    np.testing.assert_allclose(lon.A[0], [-1.9311e-2, 8.8158, -32.17, -0.57499], rtol=1e-4)
    np.testing.assert_allclose(lon.B[:, 0], [0.17370, -2.1499e-3, 0.0, -0.17555], rtol=1e-4,
                               atol=1e-12)  # fmt: skip


def _central_difference(f16, x0, u0, w0, xcg, which, h):
    base = {"x": x0, "u": u0, "w": w0}
    cols_f, cols_y = [], []
    for k in range(len(base[which])):
        args_p = {n: v.copy() for n, v in base.items()}
        args_m = {n: v.copy() for n, v in base.items()}
        args_p[which][k] += h[k]
        args_m[which][k] -= h[k]
        fp, yp = f16.evaluate(args_p["x"], args_p["u"], args_p["w"], xcg)
        fm, ym = f16.evaluate(args_m["x"], args_m["u"], args_m["w"], xcg)
        cols_f.append((fp - fm) / (2 * h[k]))
        cols_y.append((yp - ym) / (2 * h[k]))
    return np.array(cols_f).T, np.array(cols_y).T


@pytest.mark.parametrize("condition", [
    FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.35),
    FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.30, turn_rate_rps=0.3),
])  # fmt: skip
def test_jacobians_match_central_differences(f16, condition):
    trim = f16.trim(condition)
    lin = f16.linearize(trim)
    x0, u0, w0 = trim.x.copy(), trim.u.copy(), np.zeros(6)
    # steps small enough to stay inside one table cell, large enough for rounding (~1e-10)
    hx = 1e-6 * np.maximum(1.0, np.abs(x0))
    hu = np.full(4, 1e-6)
    hw = np.full(6, 1e-6)
    for which, h, jf, jy in (("x", hx, lin.A, lin.C[13:]), ("u", hu, lin.B, lin.D[13:]),
                             ("w", hw, lin.Bw, lin.Dw[13:])):  # fmt: skip
        fd_f, fd_y = _central_difference(f16, x0, u0, w0, condition.xcg, which, h)
        np.testing.assert_allclose(jf, fd_f, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(jy, fd_y, rtol=1e-5, atol=1e-6)


@pytest.fixture(scope="module")
def lin_no_hx():
    # the same aircraft without engine angular momentum (hx = 0)
    from flightval.models.casadi_f16 import CasadiF16

    model = CasadiF16(hx_slugft2ps=0.0)
    return model.linearize(model.trim(FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.35)))


def test_lateral_longitudinal_decoupling_at_symmetric_trim(lin, lin_no_hx):
    lon = [STATE_NAMES.index(s) for s in LONGITUDINAL_STATES]
    lat = [STATE_NAMES.index(s) for s in LATERAL_STATES]
    # without the engine's gyroscopic moment the blocks decouple exactly
    assert np.max(np.abs(lin_no_hx.A[np.ix_(lat, lon)])) < 1e-12
    assert np.max(np.abs(lin_no_hx.A[np.ix_(lon, lat)])) < 1e-12
    # with hx = 160 slug ft^2/s the only couplings are the gyroscopic terms of the C-constant
    # moment equations: dP'/dQ = C4 hx, dR'/dQ = C9 hx, dQ'/dR = -C7 hx
    c = {"hx": 160.0, "c4": 1.642e-6, "c7": 1.792e-5, "c9": 1.587e-5}
    gyro = np.zeros((13, 13))
    p_, q_, r_ = (STATE_NAMES.index(n) for n in ("p", "q", "r"))
    gyro[p_, q_], gyro[r_, q_], gyro[q_, r_] = c["c4"] * c["hx"], c["c9"] * c["hx"], -c["c7"] * c[
        "hx"]  # fmt: skip
    np.testing.assert_allclose(lin.A[np.ix_(lat, lon)], gyro[np.ix_(lat, lon)], atol=1e-12)
    np.testing.assert_allclose(lin.A[np.ix_(lon, lat)], gyro[np.ix_(lon, lat)], atol=1e-12)
    assert np.max(np.abs(lin.B[np.ix_(lon, [2, 3])])) < 1e-12  # aileron, rudder
    assert np.max(np.abs(lin.B[np.ix_(lat, [0, 1])])) < 1e-12  # throttle, elevator
    # and the lateral coupling that must be there: Cl_beta, Cn_beta at beta = 0
    assert lin.A[STATE_NAMES.index("p"), STATE_NAMES.index("beta")] < -10.0
    assert lin.A[STATE_NAMES.index("r"), STATE_NAMES.index("beta")] > 1.0


def test_wind_input_matrix_is_air_relative(lin, nominal_trim):
    # nz, qbar, mach depend on the air data only. A body-axis w_w acts on the air-relative
    # alpha and speed: d alpha_air/d w_w = -cos(alpha)/vt and d vt_air/d w_w = -sin(alpha)
    # (beta = 0), so Dw[:, w_w] = C[:, alpha] * (-cos a / vt) + C[:, vt] * (-sin a).
    vt, a = nominal_trim.x[0], nominal_trim.x[1]
    rows = [lin.outputs.index(o) for o in ("nz", "qbar", "mach")]
    expected = lin.C[rows, 1] * (-np.cos(a) / vt) + lin.C[rows, 0] * (-np.sin(a))
    np.testing.assert_allclose(lin.Dw[rows, 2], expected, rtol=1e-10, atol=1e-14)
    # same for u_w: d alpha_air/d u_w = sin(alpha)/vt, d vt_air/d u_w = -cos(alpha)
    expected_u = lin.C[rows, 1] * (np.sin(a) / vt) + lin.C[rows, 0] * (-np.cos(a))
    np.testing.assert_allclose(lin.Dw[rows, 0], expected_u, rtol=1e-10, atol=1e-14)
    assert lin.Bw.shape == (13, 6)


def test_shapes_and_names(lin):
    assert lin.C.shape == (17, 13) and lin.D.shape == (17, 4)
    assert lin.outputs[:13] == STATE_NAMES and lin.outputs[13:] == ("nz", "ny", "qbar", "mach")
    np.testing.assert_array_equal(lin.C[:13], np.eye(13))
    # B per degree of surface: elevator column in 1/s^2 per deg (Q-dot row about -0.176)
    assert lin.B[7, 1] == pytest.approx(-0.17555, rel=1e-4)


def test_modes_are_the_eigenvalues(lin):
    eig = np.linalg.eigvals(lin.A)
    listed = []
    for m in lin.modes:
        listed.append(complex(m.real, m.imag))
        if m.imag > 0:
            listed.append(complex(m.real, -m.imag))
    assert len(listed) == 13
    for ev in eig:
        assert min(abs(ev - v) for v in listed) < 1e-6 * max(1.0, abs(ev))
    names = {m.name for m in lin.modes}
    assert {"short period", "phugoid", "roll", "spiral", "dutch roll", "engine",
            "heading"} <= names  # fmt: skip
    for m in lin.modes:
        if m.wn > 0:
            assert m.wn == pytest.approx(abs(complex(m.real, m.imag)), rel=1e-12)
            assert m.zeta == pytest.approx(-m.real / m.wn, rel=1e-12)


def test_classic_modes_at_forward_cg(f16):
    # xcg 0.30 (statically stable): both longitudinal modes oscillate; the short period is the
    # fast one, the phugoid the slow one; dutch roll oscillates, roll fast, spiral slow
    lin = f16.linearize(f16.trim(FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.30)))
    sp, ph = lin.mode("short period"), lin.mode("phugoid")
    assert sp.imag > 0 and ph.imag > 0 and sp.wn > 5 * ph.wn
    roll, spiral, dr = lin.mode("roll"), lin.mode("spiral"), lin.mode("dutch roll")
    assert roll.imag == 0 and spiral.imag == 0 and dr.imag > 0
    assert abs(roll.real) > 10 * abs(spiral.real)
    # the same modes from an A in another state order (as a JSBSim-like backend gives it)
    order = ["vt", "alpha", "theta", "q", "beta", "phi", "p", "psi", "r", "north", "east", "alt",
             "power"]  # fmt: skip
    idx = [STATE_NAMES.index(s) for s in order]
    other = identify_modes(lin.A[np.ix_(idx, idx)], [s.capitalize() for s in order])
    for name in ("short period", "phugoid", "roll", "spiral", "dutch roll"):
        a = sorted(complex(m.real, m.imag) for m in lin.modes if m.name == name)
        b = sorted(complex(m.real, m.imag) for m in other if m.name == name)
        np.testing.assert_allclose(a, b, rtol=1e-8)


def test_select_longitudinal_lateral(lin, lin_no_hx):
    lon = lin.longitudinal()
    assert lon.states == LONGITUDINAL_STATES and lon.inputs == ("throttle", "elevator")
    assert "nz" in lon.outputs and "beta" not in lon.outputs
    idx = [STATE_NAMES.index(s) for s in LONGITUDINAL_STATES]
    np.testing.assert_array_equal(lon.A, lin.A[np.ix_(idx, idx)])
    lat = lin.lateral()
    assert lat.states == LATERAL_STATES and lat.inputs == ("aileron", "rudder")
    # decoupled at symmetric trim (hx = 0): the split keeps every eigenvalue
    lon0, lat0 = lin_no_hx.longitudinal(), lin_no_hx.lateral()
    ev_full = np.sort_complex(np.linalg.eigvals(lin_no_hx.A))
    ev_split = np.sort_complex(np.r_[np.linalg.eigvals(lon0.A), np.linalg.eigvals(lat0.A),
                                     0.0, 0.0])  # north, east  # fmt: skip
    np.testing.assert_allclose(ev_split, ev_full, atol=1e-9)
    with pytest.raises(InputError, match="allowed"):
        lin.select(states=["vt", "gamma"])


def test_ss_frequency_response(lin):
    lon = lin.select(["vt", "alpha", "theta", "q"], ["elevator"], ["q", "nz"])
    sys = lon.ss()
    assert isinstance(sys, control.StateSpace)
    assert sys.input_labels == ["elevator"] and sys.output_labels == ["q", "nz"]
    s = 1j * 2.0
    g_direct = lon.C @ np.linalg.solve(s * np.eye(4) - lon.A, lon.B) + lon.D
    np.testing.assert_allclose(sys(s), g_direct, rtol=1e-12)


def test_to_dict_contract(lin):
    # plain JSON data (the zero eigenvalues' undefined zeta are None, not NaN)
    d = json.loads(json.dumps(lin.to_dict(), allow_nan=False))
    for key in ("converged", "cost", "state", "controls", "units", "condition", "states",
                "inputs", "outputs", "A", "B", "C", "D", "wind_inputs", "modes"):  # fmt: skip
        assert key in d
    assert "nz" in d["outputs"]
    assert np.array(d["A"]).shape == (13, 13) and np.array(d["C"]).shape == (17, 13)
    assert np.array(d["wind_inputs"]["Bw"]).shape == (13, 6)
    assert d["wind_inputs"]["names"][:3] == ["u_w", "v_w", "w_w"]
    assert {"name", "real", "imag", "wn", "zeta"} <= set(d["modes"][0])
    # the trim's output values stay beside the names of the output rows
    trim = lin.trim.to_dict()["outputs"]
    assert d["trim_outputs"] == pytest.approx(trim)
    # level flight: lift carries the weight less the thrust's share (T sin(alpha)), so nz
    # (aerodynamic force only) is just below 1 g
    assert 0.99 < d["trim_outputs"]["nz"] < 1.0
    assert d["outputs"] == list(lin.outputs)
