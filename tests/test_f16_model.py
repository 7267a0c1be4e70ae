"""The CasADi F-16 against the published Stevens & Lewis numbers and independent checks."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from flightval.aircraft import read_table, resolve_aircraft_dir
from flightval.errors import InputError
from flightval.models import get_model
from flightval.models.casadi_f16 import CasadiF16

# Stevens, Lewis & Johnson, 3rd ed., Table 3.5-2: state-derivative check case.
X_352 = [500, 0.5, -0.2, -1, 1, -1, 0.7, -0.8, 0.9, 1000, 900, 10000, 90]
U_352 = [0.9, 20, -15, -20]
XDOT_352 = [-75.23724, -0.8813491, -0.4759990, 2.505734, 0.3250820, 2.145926, 12.62679,
            0.9649671, 0.5809759, 342.4439, -266.7707, 248.1241, -58.68999]  # fmt: skip


def test_table_3_5_2_state_derivatives(f16):
    xdot, _ = f16.evaluate(X_352, U_352, xcg=0.4)
    # seven significant digits are printed: half a unit of the 7th digit is 5e-7 relative
    np.testing.assert_allclose(xdot, XDOT_352, rtol=1e-6, atol=0)


def test_function_signature(f16):
    f = f16.function
    assert f.name() == "f16"
    assert f.name_in() == ["x", "u", "wind", "xcg"]
    assert f.name_out() == ["xdot", "y"]
    assert [f.size1_in(i) for i in range(4)] == [13, 4, 6, 1]
    assert [f.size1_out(i) for i in range(2)] == [13, 4]
    assert f.class_name() == "SXFunction"


def test_outputs_match_definitions(f16):
    # nz = -qbar S CZ / (m g) and qbar = rho V^2 / 2 from the Stevens atmosphere
    # (docs/architecture.md)
    c = f16.constants
    x = np.array(X_352, float)
    _, y = f16.evaluate(x, U_352, xcg=0.4)
    tfac = 1 - 0.703e-5 * 10000
    rho = 2.377e-3 * tfac**4.14
    assert y[2] == pytest.approx(0.5 * rho * 500**2, rel=1e-12)
    assert y[3] == pytest.approx(500 / np.sqrt(1.4 * 1716.3 * 519 * tfac), rel=1e-12)
    # nz independently from the published derivatives: w-dot from vt, alpha, beta rates
    # (w = vt sin(alpha) cos(beta) differentiated), minus the non-aero terms of the w equation
    vt, a, b, phi, th, p, q = x[0], x[1], x[2], x[3], x[4], x[6], x[7]
    u_b, v_b = vt * np.cos(a) * np.cos(b), vt * np.sin(b)
    vtd, ad, bd = (XDOT_352[i] for i in range(3))
    wdot = vtd * np.sin(a) * np.cos(b) + vt * np.cos(a) * np.cos(b) * ad \
        - vt * np.sin(a) * np.sin(b) * bd  # fmt: skip
    z_aero_over_m = wdot - (q * u_b - p * v_b + c["g_fps2"] * np.cos(th) * np.cos(phi))
    # the published derivatives have 7 digits; their rounding limits this to ~1e-5
    assert y[0] == pytest.approx(-z_aero_over_m / c["g_fps2"], rel=1e-5)


def test_extrapolation_survives_expansion(f16):
    # beyond the alpha table edge (45 deg) the expanded SX function must extrapolate linearly,
    # like the MX interpolant it came from (a 'bspline' interpolant would return 0 there)
    t = read_table(resolve_aircraft_dir("f16") / "cz.csv")
    slope = (t.values[0, -1] - t.values[0, -2]) / 5.0
    cz_at = {}
    for alpha_deg in (45.0, 50.0, 55.0):
        x = np.array([300, alpha_deg / f16.constants["rtod"], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 10.0])
        y = f16.evaluate(x, [0.1, 0, 0, 0], xcg=0.35)[1]
        cz_at[alpha_deg] = -y[0] * f16.constants["mass_slug"] * f16.constants["g_fps2"] / (
            y[2] * f16.constants["s_ft2"])  # fmt: skip
    # CZ = CZ0(alpha) at beta = 0, el = 0, q = 0: linear with the end-interval slope
    assert cz_at[50.0] - cz_at[45.0] == pytest.approx(5 * slope, rel=1e-9)
    assert cz_at[55.0] - cz_at[50.0] == pytest.approx(5 * slope, rel=1e-9)


def test_cl_beta_nonzero_at_symmetric_point(f16):
    # the mirrored Cl0/Cn0 tables keep Cl_beta, Cn_beta in the exact Jacobian at beta = 0;
    # compare with a central difference of the same function (step 1e-4 rad stays in one cell)
    x = np.array([502, 0.0369, 0, 0, 0.0369, 0, 0, 0, 0, 0, 0, 0, 13.0])
    u = [0.14, -0.76, 0, 0]
    a = np.asarray(f16.jacobians(x, u, np.zeros(6), 0.35)[0])
    h = 1e-4
    e = np.zeros(13)
    e[2] = h
    fd = (f16.evaluate(x + e, u)[0] - f16.evaluate(x - e, u)[0]) / (2 * h)
    np.testing.assert_allclose(a[:, 2], fd, rtol=1e-6, atol=1e-8)
    # P-dot per rad of beta: about -17 at this point (docs/architecture.md, library facts)
    assert a[6, 2] < -10.0


def test_wind_is_air_relative(f16):
    # a body-axis wind equal to the body velocity leaves no air-relative speed change; here a
    # head wind u_w = -dV raises the airspeed seen by the aero exactly as a larger vt would,
    # so qbar follows (V + dV)^2 while the kinematic state stays
    x = np.array([500, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 20.0])
    _, y0 = f16.evaluate(x, [0.2, 0, 0, 0])
    _, y1 = f16.evaluate(x, [0.2, 0, 0, 0], wind=[-10, 0, 0, 0, 0, 0])
    assert y1[2] / y0[2] == pytest.approx((510 / 500) ** 2, rel=1e-12)
    # a downward wind w_w lowers the aerodynamic alpha: same nz as alpha reduced by atan(w/u)
    x_a = x.copy()
    x_a[1] = 0.05
    w_w = 500 * np.sin(0.05)
    _, y_w = f16.evaluate(x_a, [0.2, 0, 0, 0], wind=[500 * np.cos(0.05) - 500, 0, w_w, 0, 0, 0])
    assert y_w[0] == pytest.approx(y0[0], rel=1e-9)
    # a gust pitch rate q_w cancels the body pitch rate in the damping terms
    x_q = x.copy()
    x_q[7] = 0.1
    _, yq = f16.evaluate(x_q, [0.2, 0, 0, 0], wind=[0, 0, 0, 0, 0.1, 0])
    assert yq[0] == pytest.approx(y0[0], rel=1e-12)


def test_mass_override_and_registry():
    heavy = CasadiF16(mass_slug=700.0)
    assert heavy.constants["mass_slug"] == 700.0
    light = get_model("casadi", "f16")
    xd_h = heavy.evaluate(X_352, U_352, xcg=0.4)[0]
    xd_l = light.evaluate(X_352, U_352, xcg=0.4)[0]
    assert abs(xd_h[0] - xd_l[0]) > 0.5
    np.testing.assert_allclose(xd_h[3:6], xd_l[3:6], rtol=1e-12)  # kinematics unchanged
    with pytest.raises(InputError, match="casadi, jsbsim"):
        get_model("xplane")
    with pytest.raises(InputError, match="mass_slug"):
        CasadiF16(massslug=1.0)


def test_aircraft_folder_by_path(tmp_path, f16):
    # a user's own folder of the same format: a copy of the bundled one with a heavier mass
    import shutil

    folder = tmp_path / "myjet"
    shutil.copytree(resolve_aircraft_dir("f16"), folder)
    text = (folder / "constants.csv").read_text().replace("mass_slug,636.94268", "mass_slug,700")
    (folder / "constants.csv").write_text(text)
    mine = CasadiF16(folder)
    assert mine.constants["mass_slug"] == 700.0
    with pytest.raises(InputError, match="not a folder and not a bundled aircraft"):
        CasadiF16(tmp_path / "missing")


def test_symbolic_use(f16):
    # the same Function takes symbols: d(alpha-dot)/d(elevator) from it is finite and negative
    x = ca.SX.sym("x", 13)
    u = ca.SX.sym("u", 4)
    xdot, _ = f16.function(x, u, ca.DM.zeros(6), 0.35)
    dad_del = ca.Function("j", [x, u], [ca.jacobian(xdot[1], u[1])])
    val = float(dad_del([502, 0.0369, 0, 0, 0.0369, 0, 0, 0, 0, 0, 0, 0, 13], [0.14, -0.76, 0, 0]))
    assert val < 0
