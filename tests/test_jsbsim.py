"""JSBSim F-16 backend: trims, mapping to our conventions, bare-airframe driving, pitfalls.

References: the trim angles of attack noted in docs/architecture.md, "Library facts the code relies
on" (checked with jsbsim
1.3.3: about 2.1 deg at 500 ft/s near sea level, 3.3 deg at 10 000 ft); JSBSim's own properties
converted independently (degrees, body velocities); analytic kinematics (coordinated turn,
pull-up, gust angle of attack).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

os.environ.setdefault("JSBSIM_DEBUG", "0")

import jsbsim

from flightval.models.jsbsim_f16 import (
    AILERON_DEG_PER_NORM,
    JSBSimF16,
    throttle_from_jsbsim,
    throttle_to_jsbsim,
)
from flightval.trim import FlightCondition

D2R = math.pi / 180.0


@pytest.fixture(scope="module")
def model() -> JSBSimF16:
    return JSBSimF16()


@pytest.fixture(scope="module")
def trim_10k(model):
    return model.trim(FlightCondition(vt_fps=500.0, alt_ft=10000.0))


@pytest.mark.parametrize(
    ("vt", "alt", "alpha_deg_ref", "hold_s"),
    # At 800 ft/s, 10 000 ft the bare airframe has a real unstable longitudinal root near
    # +0.1 1/s (test_800fps_bare_airframe_divergent_root): a 30 s open-loop hold is not
    # possible there, so the hold is 10 s (about one time constant).
    [(500.0, 1000.0, 2.1, 30.0), (500.0, 10000.0, 3.3, 30.0), (800.0, 10000.0, None, 10.0)],
)
def test_trim_and_hold(model, vt, alt, alpha_deg_ref, hold_s):
    res = model.trim(FlightCondition(vt_fps=vt, alt_ft=alt))
    assert res.converged, res.message
    assert res.model == "jsbsim"
    assert res.cost < 1e-4
    assert res.x[0] == pytest.approx(vt, abs=1e-6)
    assert res.x[11] == pytest.approx(alt, abs=1e-6)
    # reference alpha: docs/architecture.md, "Library facts the code relies on" (+-0.15 deg)
    if alpha_deg_ref is not None:
        assert res.x[1] / D2R == pytest.approx(alpha_deg_ref, abs=0.15)
    # level flight: theta = alpha (gamma = 0, wings level)
    assert res.x[4] == pytest.approx(res.x[1], abs=1e-6)
    ses = model.session(res)
    ses.set_controls(res.u)
    ses.step(round(hold_s / ses.dt_s))
    x = ses.state()
    assert ses.time_s == pytest.approx(hold_s, abs=ses.dt_s)
    assert abs(x[0] - vt) < 3.0  # a few ft/s
    assert abs(x[11] - alt) < 40.0  # a few tens of ft
    assert x[9] == pytest.approx(vt * hold_s, rel=0.01)  # flew north at about vt
    assert abs(x[10]) < 5.0


def test_state_and_controls_equal_jsbsim_properties(model, trim_10k):
    ses = model.session(trim_10k)
    u = trim_10k.u.copy()
    u[2] += 3.0  # aileron and rudder so that every lateral state is non-zero
    u[3] -= 4.0
    ses.set_controls(u)
    ses.step(120)
    x = ses.state()
    f = ses.fdm
    # state vt, alpha, beta: the inertial ones, from the Earth-relative body velocity
    u, v, w = f["velocities/u-fps"], f["velocities/v-fps"], f["velocities/w-fps"]
    vt = math.sqrt(u**2 + v**2 + w**2)
    assert abs(x[6]) > 0.05 and abs(x[8]) > 1e-3 and abs(x[2]) > 1e-4
    np.testing.assert_allclose(x[0], vt, rtol=1e-12)
    np.testing.assert_allclose(x[1], math.atan2(w, u), atol=1e-12)
    np.testing.assert_allclose(x[2], math.asin(v / vt), atol=1e-12)
    # no wind: they equal JSBSim's air-relative ones (to rounding, 1e-9)
    ua, va, wa = f["velocities/u-aero-fps"], f["velocities/v-aero-fps"], f["velocities/w-aero-fps"]
    vta = math.sqrt(ua**2 + va**2 + wa**2)
    np.testing.assert_allclose(x[0], f["velocities/vt-fps"], rtol=1e-12)
    np.testing.assert_allclose(x[0], vta, rtol=1e-12)
    np.testing.assert_allclose(x[1], math.atan2(wa, ua), atol=1e-9)
    np.testing.assert_allclose(x[2], math.asin(va / vta), atol=1e-9)
    np.testing.assert_allclose(x[1:3], [f["aero/alpha-rad"], f["aero/beta-rad"]], atol=1e-9)
    for i, prop in ((1, "aero/alpha-deg"), (2, "aero/beta-deg"), (3, "attitude/phi-deg"),
                    (4, "attitude/theta-deg"), (5, "attitude/psi-deg")):  # fmt: skip
        ref = f[prop] * D2R
        if i == 5:
            ref = math.remainder(ref, 2 * math.pi)
        np.testing.assert_allclose(x[i], ref, atol=1e-9, err_msg=prop)
    np.testing.assert_allclose(x[6:9], [f["velocities/p-rad_sec"], f["velocities/q-rad_sec"],
                                        f["velocities/r-rad_sec"]], atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(x[11], f["position/h-sl-ft"], atol=1e-9)
    # surfaces: our signs (aileron opposite to JSBSim's), degrees of the rad properties
    s = ses.surfaces_deg()
    np.testing.assert_allclose(s[0], f["fcs/elevator-pos-rad"] / D2R, atol=1e-9)
    np.testing.assert_allclose(s[1], -f["fcs/aileron-pos-rad"] / D2R, atol=1e-9)
    np.testing.assert_allclose(s[2], f["fcs/rudder-pos-rad"] / D2R, atol=1e-9)
    # throttle: JSBSim's position is twice its command; military = 0.5 cmd = our 0.77
    assert 2 * f["fcs/throttle-cmd-norm"] == pytest.approx(f["fcs/throttle-pos-norm"])
    assert throttle_to_jsbsim(0.77) == pytest.approx(0.5)
    assert throttle_to_jsbsim(1.0) == pytest.approx(1.0)
    for t in (0.0, 0.3, 0.77, 0.9, 1.0):
        assert throttle_from_jsbsim(throttle_to_jsbsim(t)) == pytest.approx(t)
    # outputs: nz from the aerodynamic Z force, qbar and mach are JSBSim's own
    y = ses.outputs()
    np.testing.assert_allclose(y[0], -f["forces/fbz-aero-lbs"] / f["inertia/weight-lbs"])
    np.testing.assert_allclose(y[2:], [f["aero/qbar-psf"], f["velocities/mach"]])


def test_trim_outputs_level_flight(trim_10k, model):
    ses = model.session(trim_10k)
    nz, ny, qbar, mach = ses.outputs()
    # level flight: aerodynamic lift carries the weight less the thrust component (< 1 %)
    assert nz == pytest.approx(1.0, abs=0.01)
    assert abs(ny) < 1e-6
    # qbar = 0.5 rho V^2 with the standard-atmosphere density at 10 000 ft, 0.0017556 slug/ft^3
    assert qbar == pytest.approx(0.5 * 0.0017556 * 500.0**2, rel=2e-3)
    assert mach == pytest.approx(500.0 / 1077.4, rel=2e-3)  # a = 1077.4 ft/s at 10 000 ft


@pytest.mark.parametrize(
    ("index", "delta_deg", "rate_index", "expected_sign"),
    [(1, 2.0, 7, -1.0), (2, 2.0, 6, -1.0), (3, 3.0, 8, -1.0)],
    ids=["elevator+ nose down", "aileron+ left roll", "rudder+ nose left"],
)
def test_control_sign_conventions(model, trim_10k, index, delta_deg, rate_index, expected_sign):
    """docs/architecture.md / Stevens & Lewis signs: +elevator nose down, +aileron left, +rudder
    nose left."""
    ses = model.session(trim_10k)
    u = trim_10k.u.copy()
    u[index] += delta_deg
    ses.set_controls(u)
    ses.step(24)  # 0.2 s: the surface has moved, the attitude barely
    x = ses.state()
    moment = {1: "moments/m-aero-lbsft", 2: "moments/l-aero-lbsft", 3: "moments/n-aero-lbsft"}
    assert np.sign(x[rate_index]) == expected_sign
    assert np.sign(ses.fdm[moment[index]]) == expected_sign


def test_commanded_surface_reaches_surface(model, trim_10k):
    ses = model.session(trim_10k)
    u = np.array([trim_10k.u[0], -5.0, 6.0, -8.0])
    ses.set_controls(u)
    ses.step(60)  # 0.5 s > full-travel time of the kinematic actuators
    # the aircraft is rolling and yawing: an active roll or yaw damper would move the surfaces
    x = ses.state()
    assert abs(x[6]) > 0.1 and abs(x[8]) > 1e-3
    np.testing.assert_allclose(ses.surfaces_deg(), u[1:], atol=1e-9)
    # elevator command plus trim is clipped at 0.44 of 24.98 deg (trailing edge down)
    ses.set_controls(np.array([trim_10k.u[0], 20.0, 0.0, 0.0]))
    ses.step(60)
    assert ses.surfaces_deg()[0] == pytest.approx(0.44 * 0.436 / D2R, rel=1e-9)


def test_shipped_fbw_override_does_not_bypass_roll():
    """Why the backend patches f16.xml: with the shipped file, fbw-override = 1 still lets the
    roll-rate PID drive the aerodynamic aileron (fcs/aileron-pos-rad)."""
    f = jsbsim.FGFDMExec(None)
    f.set_debug_level(0)
    f.load_model("f16")
    f.set_dt(1 / 120)
    for k, v in {"ic/h-sl-ft": 10000, "ic/vt-fps": 500, "gear/gear-cmd-norm": 0,
                 "propulsion/engine[0]/set-running": 1, "fcs/fbw-override": 1}.items():  # fmt: skip
        f[k] = v
    f.run_ic()
    f.do_trim(1)
    f["fcs/aileron-cmd-norm"] = 0.2
    for _ in range(60):
        f.run()
    commanded_rad = 0.2 * AILERON_DEG_PER_NORM * D2R
    assert abs(f["fcs/aileron-pos-rad"] - commanded_rad) > 0.2 * commanded_rad


def test_pitfalls_engine_running_and_gear(model, trim_10k):
    # Without set-running the shipped model trims, then its thrust collapses.
    f = jsbsim.FGFDMExec(None)
    f.set_debug_level(0)
    f.load_model("f16")
    f.set_dt(1 / 120)
    for k, v in {"ic/h-sl-ft": 10000, "ic/vt-fps": 500, "fcs/fbw-override": 1}.items():
        f[k] = v
    f.run_ic()
    assert f["gear/gear-pos-norm"] == 1.0  # default: gear down
    f.do_trim(1)
    for _ in range(600):
        f.run()
    assert f["propulsion/engine/thrust-lbs"] < 100.0
    # Ours: gear up, engine running, thrust holds over 5 s.
    ses = model.session(trim_10k)
    thrust0 = ses.fdm["propulsion/engine/thrust-lbs"]
    assert ses.fdm["gear/gear-pos-norm"] == 0.0
    assert ses.fdm["propulsion/engine/set-running"] == 1.0
    ses.set_controls(trim_10k.u)
    ses.step(600)
    assert ses.fdm["propulsion/engine/thrust-lbs"] == pytest.approx(thrust0, rel=0.05)
    # power 0..100 % follows N2 as 50 N2norm^2 (below military)
    n2n = (ses.fdm["propulsion/engine/n2"] - 53.0) / 47.0
    assert ses.state()[12] == pytest.approx(50 * n2n**2, rel=1e-12)


def test_turn_and_pull_up_trims(model, trim_10k):
    rate = 3.0 * D2R
    turn = model.trim(FlightCondition(vt_fps=500.0, alt_ft=10000.0, turn_rate_rps=rate))
    assert turn.converged, turn.message
    psi_dot = turn.xdot[5]
    assert psi_dot == pytest.approx(rate, rel=0.02)
    # coordinated turn (Stevens & Lewis eq. 3.6-7, gamma = 0): tan(phi) ~ psidot V / g
    assert math.tan(turn.x[3]) == pytest.approx(rate * 500.0 / 32.174, rel=0.02)
    pull = model.trim(FlightCondition(vt_fps=500.0, alt_ft=10000.0, pull_up_rate_rps=rate))
    assert pull.converged, pull.message
    assert pull.x[7] == pytest.approx(rate, rel=0.02)
    # both need more nose-up (negative) elevator than level flight at the same point
    assert pull.u[1] < trim_10k.u[1] - 0.3 and turn.u[1] < trim_10k.u[1] - 0.3


def test_cannot_trim_outside_envelope(model):
    res = model.trim(FlightCondition(vt_fps=250.0, alt_ft=40000.0))
    assert not res.converged
    assert "cannot trim" in res.message and "250" in res.message and "40000" in res.message


def test_stdout_stays_clean():
    """JSBSim's banner and trim diagnostics must not reach stdout (the --json contract)."""
    code = (
        "from flightval.models.jsbsim_f16 import JSBSimF16\n"
        "from flightval.trim import FlightCondition\n"
        "m = JSBSimF16()\n"
        "m.trim(FlightCondition(250.0, 40000.0))\n"
        "m.trim(FlightCondition(500.0, 10000.0))\n"
    )
    env = {**os.environ, "JSBSIM_DEBUG": "1"}  # even with JSBSim's messages switched on
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=60, check=True)  # fmt: skip
    assert out.stdout == ""


def test_gust_body_axis_lowers_alpha(model, trim_10k, lin_10k):
    """A constant body-axis gust w_w = +10 ft/s (air mass moving along +z body) from t0 on:
    the state alpha (inertial, docs/architecture.md "Wind") is continuous across the onset and then
    moves
    at the rate the linearisation's Bw gives, while JSBSim's air-relative aero/alpha-rad drops
    at once by atan(10 / V) (2 %)."""
    w_w = 10.0
    ses = model.session(trim_10k)
    ses.set_controls(trim_10k.u)
    ses.step(60)
    alpha, aero_gap = [ses.state()[1]], []
    for _ in range(8):
        ses.set_gust_body_fps(0.0, 0.0, w_w)  # NED gust re-aimed at the current attitude
        ses.step()
        x = ses.state()
        f = ses.fdm
        alpha.append(x[1])
        aero_gap.append(f["aero/alpha-rad"] - x[1])
        # the aerodynamics see the air-relative velocity: body velocity minus the gust
        assert f["velocities/w-aero-fps"] == pytest.approx(f["velocities/w-fps"] - w_w, abs=0.01)
        assert x[1] == pytest.approx(math.atan2(f["velocities/w-fps"], f["velocities/u-fps"]))
    steps = np.diff(alpha)
    # reference: alpha' = Bw[alpha, w_w] w_w from the central-difference linearisation (about
    # 1.3e-4 rad per step), 150 times smaller than the air-relative jump
    rate_step = lin_10k.Bw[1, 2] * w_w * ses.dt_s
    assert 0.0 < rate_step < 0.01 * math.atan(w_w / 500.0)
    # continuous: no step larger than 2 rate steps (the Adams-Bashforth start gives 1.5)
    assert np.abs(steps).max() < 2.0 * rate_step
    # from the third step on, JSBSim's integrator runs at the gust-induced alpha' (5 %)
    np.testing.assert_allclose(steps[3:], rate_step, rtol=0.05)
    # air-relative alpha lower by atan(w_w / V) (2 %) at every step after the onset
    np.testing.assert_allclose(aero_gap, -math.atan(w_w / trim_10k.x[0]), rtol=0.02)


def test_psi_wrapped_through_south(model):
    """A 6 deg/s turn flown open loop for 40 s turns through 180 deg: psi stays in (-pi, pi],
    jumps once from near +pi to near -pi, and unwrapped it advances at the turn rate (2 %);
    it equals JSBSim's attitude/psi-rad modulo 2 pi."""
    rate = 6.0 * D2R
    res = model.trim(FlightCondition(vt_fps=500.0, alt_ft=10000.0, turn_rate_rps=rate))
    assert res.converged, res.message
    ses = model.session(res)
    ses.set_controls(res.u)
    psi = []
    for _ in range(160):
        ses.step(30)
        x = ses.state()
        psi.append(x[5])
        assert math.remainder(x[5] - ses.fdm["attitude/psi-rad"], 2 * math.pi) == pytest.approx(
            0.0, abs=1e-12
        )
    psi = np.array(psi)
    assert psi.max() <= math.pi and psi.min() > -math.pi
    jumps = np.flatnonzero(np.abs(np.diff(psi)) > math.pi)
    assert jumps.size == 1 and psi[jumps[0]] > 3.0 and psi[jumps[0] + 1] < -3.0
    slope = np.polyfit(np.arange(psi.size) * 30 * ses.dt_s, np.unwrap(psi), 1)[0]
    assert slope == pytest.approx(rate, rel=0.02)


def test_milspec_turbulence_seeded(model, trim_10k):
    runs = []
    for seed in (1, 1, 2):
        ses = model.session(trim_10k)
        ses.set_controls(trim_10k.u)
        ses.enable_turbulence(severity=4, seed=seed)
        ses.step(240)
        runs.append(ses.state())
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.abs(runs[0][1:9] - runs[2][1:9]).max() > 1e-5
    assert np.abs(runs[0][1] - trim_10k.x[1]) > 1e-5


@pytest.fixture(scope="module")
def lin_10k(model, trim_10k):
    return model.linearize(trim_10k)


def test_linearize_names_units_and_signs(lin_10k, trim_10k):
    lin = lin_10k
    assert lin.states == ("vt", "alpha", "beta", "phi", "theta", "psi", "p", "q", "r",
                          "north", "east", "alt")  # fmt: skip
    assert lin.inputs == ("throttle", "elevator", "aileron", "rudder")
    assert lin.outputs[-4:] == ("nz", "ny", "qbar", "mach")
    assert lin.A.shape == (12, 12) and lin.B.shape == (12, 4)
    assert lin.C.shape == (16, 12) and lin.D.shape == (16, 4) and lin.Bw.shape == (12, 3)
    s = {n: i for i, n in enumerate(lin.states)}
    # kinematics in our units: theta' = q, alt' = V (theta - alpha), north' = V at psi = 0
    assert lin.A[s["theta"], s["q"]] == pytest.approx(1.0, abs=1e-3)
    assert lin.A[s["alt"], s["theta"]] == pytest.approx(500.0, rel=1e-3)
    assert lin.A[s["alt"], s["alpha"]] == pytest.approx(-500.0, rel=1e-3)
    assert lin.A[s["north"], s["vt"]] == pytest.approx(1.0, rel=1e-3)
    # per degree of surface, our signs
    assert lin.B[s["q"], 1] < 0 and lin.B[s["p"], 2] < 0 and lin.B[s["r"], 3] < 0
    assert lin.B[s["vt"], 0] > 0
    # qbar row: d qbar / d vt = rho V (rho = qbar / (V^2 / 2))
    qbar = 0.5 * 0.0017556 * 500.0**2
    assert lin.C[14, s["vt"]] == pytest.approx(2 * qbar / 500.0, rel=5e-3)


def test_gust_matrix_consistent_with_state_matrix(lin_10k, trim_10k):
    """Independent check of Bw (our gust differences) against A (FGLinearization): an air-mass
    velocity w_w changes the relative velocity, so on the force/moment rows
    Bw[:, w_w] = -(A[:, alpha] cos(alpha) / V + A[:, vt] sin(alpha))."""
    lin = lin_10k
    alpha, vt = trim_10k.x[1], trim_10k.x[0]
    expected = -(lin.A[:, 1] * math.cos(alpha) / vt + lin.A[:, 0] * math.sin(alpha))
    for row in (0, 1, 7):  # vt, alpha, q
        assert lin.Bw[row, 2] == pytest.approx(expected[row], rel=0.05)
    expected_v = -lin.A[:, 2] / vt  # beta = asin(v / V)
    for row in (2, 6, 8):  # beta, p, r
        assert lin.Bw[row, 1] == pytest.approx(expected_v[row], rel=0.05)


def test_gust_matrix_against_casadi_model(model):
    """Bw of the two models at the nominal point (502 ft/s, sea level, level flight): both in
    flightval's wind convention (inertial states, aerodynamics on the air-relative velocity).

    References: (1) in each model, an air-mass velocity acts on the aerodynamics like the
    opposite body velocity, so Bw[:, u_w] = -(A[:, vt] cos(alpha) - A[:, alpha] sin(alpha) / V)
    and Bw[:, w_w] = -(A[:, alpha] cos(alpha) / V + A[:, vt] sin(alpha)) on the vt, alpha and q
    rows (exact for the CasADi Jacobian; 1 % for JSBSim's differences), and a gust changes no
    kinematic rate at the instant (phi, theta, psi, north, east, alt rows zero); (2) the
    dominant entries agree in sign and within a factor 2 between the Stevens & Lewis and the
    JSBSim F-16. q' per w_w has opposite signs because the Stevens & Lewis F-16 at
    xcg = 0.35 is statically unstable (Cm_alpha > 0: A[q, alpha] > 0) and JSBSim's is stable:
    each model's sign follows its own A[q, alpha]. vt' per w_w is a small difference of the
    lift tilt and the drag slope and is only checked through (1).
    """
    from flightval.models.casadi_f16 import CasadiF16

    cond = FlightCondition(vt_fps=502.0, alt_ft=0.0)
    j_trim = model.trim(cond)
    c_model = CasadiF16()
    c_trim = c_model.trim(cond)
    assert j_trim.converged and c_trim.converged
    lins = {"jsbsim": model.linearize(j_trim), "casadi": c_model.linearize(c_trim)}
    bw = {}
    for name, lin in lins.items():
        assert lin.wind_inputs[:3] == ("u_w", "v_w", "w_w")
        rows = [lin.states.index(n) for n in ("vt", "alpha", "beta", "p", "q", "r")]
        vt, alpha = lin.trim.x[0], lin.trim.x[1]
        a, b = lin.A, lin.Bw[:, :3]
        tol = 1e-9 if name == "casadi" else 0.01
        for r in (rows[0], rows[1], rows[4]):
            u_ref = -(a[r, 0] * math.cos(alpha) - a[r, 1] * math.sin(alpha) / vt)
            w_ref = -(a[r, 1] * math.cos(alpha) / vt + a[r, 0] * math.sin(alpha))
            assert b[r, 0] == pytest.approx(u_ref, rel=tol), (name, lin.states[r])
            assert b[r, 2] == pytest.approx(w_ref, rel=tol), (name, lin.states[r])
        kin = [lin.states.index(n) for n in ("phi", "theta", "psi", "north", "east", "alt")]
        np.testing.assert_allclose(b[kin], 0.0, atol=1e-9, err_msg=name)
        q = rows[4]
        assert np.sign(b[q, 2]) == -np.sign(a[q, 1]), name
        bw[name] = b[rows]
    j, c = bw["jsbsim"], bw["casadi"]
    # (row, column) in (vt, alpha, beta, p, q, r) x (u_w, v_w, w_w)
    for r, col in ((0, 0), (1, 0), (1, 2), (2, 1), (3, 1), (5, 1)):
        assert np.sign(j[r, col]) == np.sign(c[r, col]) != 0, (r, col)
        assert 0.5 < j[r, col] / c[r, col] < 2.0, (r, col, j[r, col], c[r, col])
    # the two static margins really differ in sign (see docstring)
    assert lins["casadi"].A[7, 1] > 0 > lins["jsbsim"].A[7, 1]


def test_800fps_bare_airframe_divergent_root(model):
    """The open-loop divergence seen at 800 ft/s is in the linear model too: one real
    eigenvalue between 0.05 and 0.2 1/s, and the nonlinear run leaves trim at that rate."""
    res = model.trim(FlightCondition(vt_fps=800.0, alt_ft=10000.0))
    lam = np.linalg.eigvals(model.linearize(res).A)
    unstable = lam[(lam.real > 0.05) & (np.abs(lam.imag) < 1e-9)]
    assert unstable.size == 1 and unstable[0].real < 0.2
    ses = model.session(res)
    ses.set_controls(res.u)
    ses.step(1200)
    q10 = abs(ses.state()[7])
    ses.step(600)
    q15 = abs(ses.state()[7])
    # growth over 5 s within a factor 1.5 of exp(5 lambda) (nonlinear vs linear)
    ratio = q15 / q10
    assert ratio == pytest.approx(math.exp(5 * unstable[0].real), rel=0.5)


def test_linearize_modes(lin_10k):
    names = {m.name for m in lin_10k.modes}
    assert {"short period", "phugoid", "roll", "spiral", "dutch roll"} <= names
    # each mode is an eigenvalue of A
    lam = np.linalg.eigvals(lin_10k.A)
    for m in lin_10k.modes:
        assert np.min(np.abs(lam - complex(m.real, m.imag))) < 1e-6 * max(1.0, m.wn)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flightval", *args], capture_output=True,
                          text=True, timeout=120)  # fmt: skip


def test_cli_trim_jsbsim_cannot_trim_exit_1():
    out = _cli("trim", "--model", "jsbsim", "--vt", "250", "--alt", "40000", "--json")
    assert out.returncode == 1, out.stderr
    d = json.loads(out.stdout)  # exactly one JSON object: no JSBSim banner on stdout
    assert d["converged"] is False
    assert "cannot trim" in d["message"] and "Traceback" not in out.stderr


def test_cli_linearize_jsbsim_json():
    out = _cli("linearize", "--model", "jsbsim", "--vt", "500", "--alt", "10000", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["model"] == "jsbsim" and d["converged"] is True
    assert "nz" in d["outputs"] and len(d["A"]) == len(d["states"]) == 12
    assert len(d["B"][0]) == 4 and len(d["wind_inputs"]["Bw"]) == 12
    assert {"short period", "dutch roll"} <= {m["name"] for m in d["modes"]}


def test_own_central_differences_match_fglinearization(model, trim_10k, lin_10k):
    """Independent check: our IC-based central differences (used for turns) against JSBSim's
    FGLinearization at the same level trim (1 % or 0.01 absolute per entry)."""
    model.trim(trim_10k.condition)
    fd = model.central_differences()
    np.testing.assert_allclose(fd["A"], lin_10k.A, rtol=0.01, atol=0.01)
    np.testing.assert_allclose(fd["B"], lin_10k.B, rtol=0.01, atol=1e-3)
    lam_fg = np.sort_complex(np.linalg.eigvals(lin_10k.A))
    lam_fd = np.sort_complex(np.linalg.eigvals(fd["A"]))
    np.testing.assert_allclose(lam_fd, lam_fg, atol=2e-3)


def test_steep_turn_linearizes(model):
    res = model.trim(FlightCondition(vt_fps=500.0, alt_ft=10000.0, turn_rate_rps=0.1))
    assert res.converged, res.message
    assert res.x[3] / D2R == pytest.approx(57.0, abs=1.5)  # tan(phi) ~ 0.1 * 500 / 32.17
    lin = model.linearize(res)
    assert {"short period", "dutch roll", "roll"} <= {m.name for m in lin.modes}
    assert lin.B[7, 1] < 0  # elevator still pitches nose down


def test_turn_trim_holds(model):
    """A 3 deg/s coordinated turn flown open loop for 5 s keeps its bank, sideslip and speed
    (this fails when a yaw damper still drives the rudder)."""
    res = model.trim(FlightCondition(vt_fps=500.0, alt_ft=10000.0, turn_rate_rps=3.0 * D2R))
    ses = model.session(res)
    ses.set_controls(res.u)
    ses.step(600)
    x = ses.state()
    assert abs(x[3] - res.x[3]) < 0.5 * D2R
    assert abs(x[2]) < 0.1 * D2R
    assert abs(x[0] - 500.0) < 0.5
    assert x[5] == pytest.approx(3.0 * D2R * 5.0, rel=0.02)  # heading advanced psidot * t


def test_trim_does_not_depend_on_history(trim_10k):
    """Bit-identical results whatever was trimmed before (parallel workers rely on it)."""
    other = JSBSimF16()
    other.trim(FlightCondition(vt_fps=400.0, alt_ft=20000.0, turn_rate_rps=0.05))
    again = other.trim(trim_10k.condition)
    np.testing.assert_array_equal(again.x, trim_10k.x)
    np.testing.assert_array_equal(again.u, trim_10k.u)
