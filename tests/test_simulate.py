"""Closed-loop nonlinear simulation on the CasADi and JSBSim F-16 (flightval.simulate)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from flightval.conventions import STATE_NAMES
from flightval.simulate import (
    BankToBank,
    ControllerSchedule,
    DepartureLimits,
    Doublet,
    Ramp,
    SensorSpec,
    SimConfig,
    Step,
    Tabulated,
    make_gust,
    simulate_casadi,
    simulate_jsbsim,
)
from flightval.simulate.casadi_loop import CompiledLoop, loop_dims, pack_parameters
from flightval.simulate.handmade import pitch_rate_pi
from flightval.simulate.linear_check import linear_gust_rms
from flightval.simulate.runner import _stations_for
from flightval.turbulence import GustHistory, dryden_filter, dryden_parameters, generate_gusts

CTRL = pitch_rate_pi()
ALPHA, Q, THETA, VT = (STATE_NAMES.index(n) for n in ("alpha", "q", "theta", "vt"))


def _linear_closed_loop(lin, k_alpha=15.0, k_q=25.0, k_i=25.0, omega=20.2):
    """Continuous linear closed loop (vt, alpha, theta, q, elevator, xi) of the hand PI, built
    directly from the Linearization: an independent computation of the expected response."""
    idx = [lin.states.index(s) for s in ("vt", "alpha", "theta", "q")]
    a = np.zeros((6, 6))
    a[:4, :4] = lin.A[np.ix_(idx, idx)]
    a[:4, 4] = lin.B[idx, lin.inputs.index("elevator")]
    a[4, 4] = -omega
    a[4, 1] += omega * k_alpha
    a[4, 3] += omega * k_q
    a[4, 5] = -omega * k_i
    a[5, 3] = -1.0
    b = np.zeros((6, 1))
    b[5, 0] = 1.0  # xi' = q_ref - q
    c = np.zeros((1, 6))
    c[0, 3] = 1.0
    return scipy.signal.StateSpace(a, b, c, np.zeros((1, 1)))


def test_holds_trim_without_gust(f16, nominal_trim):
    r = simulate_casadi(f16, nominal_trim, CTRL, SimConfig(duration_s=10.0))
    assert not r.departed and r.n == 1000
    # The trim is an equilibrium (cost ~1e-20): the state must stay put.
    drift = np.abs(r.x - nominal_trim.x)
    assert np.max(drift[:, [ALPHA, THETA, Q]]) < 1e-8
    assert np.max(drift[:, VT]) < 1e-6
    # north grows at vt cos(gamma) = 502 ft/s
    assert r.x[-1, STATE_NAMES.index("north")] == pytest.approx(502.0 * r.t_s[-1], rel=1e-6)
    assert r.events[-1][2] == "end" and r.events[0][1] == "info"


def test_tracks_a_pitch_rate_step_like_the_linear_closed_loop(f16, nominal_trim):
    lin = f16.linearize(nominal_trim)
    step = 0.01  # rad/s, small enough for the linear model
    cfg = SimConfig(duration_s=6.0)
    r = simulate_casadi(f16, nominal_trim, CTRL, cfg, commands=[Step("q", step, 1.0)])
    t_lin = r.t_s[r.t_s >= 1.0] - 1.0
    _, y_lin = scipy.signal.step(_linear_closed_loop(lin), T=t_lin)
    q_nl = r.signal("q")[r.t_s >= 1.0]
    # Sampled controller (100 Hz) and nonlinear plant vs the continuous linear loop: within
    # 5 % of the step everywhere; the reference channel holds the absolute command.
    assert np.max(np.abs(q_nl - step * y_lin)) < 0.05 * step
    assert q_nl[-1] == pytest.approx(step * y_lin[-1], rel=0.05)
    assert r.reference[-1, 0] == pytest.approx(step)
    assert any("command step q" in e[2] for e in r.events)


def test_gusts_raise_alpha_rms(f16, nominal_trim):
    cfg = SimConfig(duration_s=20.0)
    calm = simulate_casadi(f16, nominal_trim, CTRL, cfg)
    params = dryden_parameters(10000.0, "moderate")  # medium/high-altitude law: sigma 9.4 ft/s
    gust = make_gust(502.0, 0.0, cfg, seed=4, params=params)
    rough = simulate_casadi(f16, nominal_trim, CTRL, cfg, gust=gust)
    assert not rough.departed
    assert calm.rms_deviation("alpha") < 1e-9
    # w_w RMS 9.4 ft/s at 502 ft/s is ~1 deg of air-relative alpha: the inertial alpha moves by
    # a sizeable fraction of that.
    assert rough.rms_deviation("alpha") > 1e-3
    np.testing.assert_array_equal(rough.gust, gust.values[: rough.n])


@pytest.mark.slow
def test_casadi_and_jsbsim_fly_the_same_gust_and_noise(f16, nominal_trim):
    cfg = SimConfig(duration_s=10.0, sensors=SensorSpec({"q": 5e-4, "alpha": 2e-4}, 2))
    gust = make_gust(502.0, 0.0, cfg, seed=9, params=dryden_parameters(10000.0, "light"))
    cmd = [Doublet("q", 0.03, 2.0, 1.0)]
    rc = simulate_casadi(f16, nominal_trim, CTRL, cfg, commands=cmd, gust=gust, seed=9)
    rj = simulate_jsbsim(None, nominal_trim.condition, CTRL, cfg, commands=cmd, gust=gust, seed=9)
    assert not rc.departed and not rj.departed
    assert rc.n == rj.n == cfg.n_steps
    np.testing.assert_array_equal(rc.noise, rj.noise)
    np.testing.assert_array_equal(rc.gust[:, :3], rj.gust[:, :3])
    assert np.all(rj.gust[:, 3:] == 0.0) and np.any(rc.gust[:, 3:] != 0.0)
    assert any("rotational gusts" in e[2] and "CasADi model only" in e[2] for e in rj.events)
    # Two different F-16 models under the same law: same order of response (factor 2) in the
    # inertial signals (JSBSim's state alpha and vt are air-relative, CasADi's inertial).
    for s in ("q", "nz", "theta"):
        ratio = rj.rms_deviation(s) / rc.rms_deviation(s)
        assert 0.5 < ratio < 2.0, (s, ratio)
    assert np.all(np.isfinite(rj.x)) and np.all(np.isfinite(rj.surfaces_deg))


def test_departure_stops_cleanly_and_freezes_the_state(f16, nominal_trim):
    cfg = SimConfig(duration_s=30.0)
    hard = pitch_rate_pi(k_i=300.0)  # drives the elevator into its limits
    r = simulate_casadi(f16, nominal_trim, hard, cfg, commands=[Step("q", 1.0, 0.5)])
    assert r.departed and r.n < cfg.n_steps
    assert r.departure_reason in ("alpha beyond data range", "underspeed (vt below limit)")
    assert r.departure_time_s == pytest.approx(r.t_s[-1])
    assert np.all(np.isfinite(r.x))
    assert r.events[-2][1] == "error" and "departure" in r.events[-2][2]
    assert any("elevator saturated" in e[2] for e in r.events)
    assert any("elevator rate limited" in e[2] for e in r.events)
    assert np.max(np.abs(r.surfaces_deg[:, 0])) <= 25.0 + 1e-9
    assert np.max(np.abs(np.diff(r.surfaces_deg[:, 0]))) / cfg.dt_s <= 60.0 * (1 + 1e-6)
    # A NaN in the input stream: the loop freezes the last finite state, reason recorded.
    g = np.zeros((cfg.n_steps, 6))
    g[250:, 2] = np.nan
    nan_gust = GustHistory(np.arange(cfg.n_steps) * cfg.dt_s, g, cfg.dt_s)
    r2 = simulate_casadi(f16, nominal_trim, CTRL, cfg, gust=nan_gust)
    assert r2.departed and r2.departure_reason.startswith("non-finite")
    assert r2.departure_time_s == pytest.approx(2.5) and np.all(np.isfinite(r2.x))
    # Ground contact with the ground put above the start point: stops at t = 0.
    lim = SimConfig(duration_s=1.0, limits=DepartureLimits(alt_min_ft=1.0))
    r3 = simulate_casadi(f16, nominal_trim, CTRL, lim)
    assert r3.departed and r3.departure_time_s == 0.0 and "ground" in r3.departure_reason


def test_jsbsim_departure_is_detected(nominal_trim):
    # alpha limit below JSBSim's trim alpha (about 2 deg): departs at the first sample.
    cfg = SimConfig(duration_s=1.0, limits=DepartureLimits(alpha_max_rad=0.01))
    r = simulate_jsbsim(None, nominal_trim.condition, CTRL, cfg)
    assert r.departed and r.departure_reason == "alpha beyond data range"
    assert r.n == 1 and r.departure_time_s == 0.0


@pytest.mark.slow
def test_linear_lyapunov_rms_matches_nonlinear_rms_for_small_gusts(f16, nominal_trim):
    lin = f16.linearize(nominal_trim)
    cfg = SimConfig(duration_s=600.0)
    params = dryden_parameters(0.0, sigma_fps=2.0, length_ft=1750.0)
    pred = linear_gust_rms(lin, CTRL, params, cfg)
    g = generate_gusts(dryden_filter(params, 502.0), cfg.dt_s, cfg.n_steps, seed=11)
    v = np.array(g.values)
    v[:, [1, 3, 5]] = 0.0  # the longitudinal channels u_w, w_w, q_w of the linear check
    r = simulate_casadi(f16, nominal_trim, CTRL, cfg, gust=GustHistory(np.array(g.t_s), v, 0.01))
    assert not r.departed
    # 600 s is ~170 correlation times of the gust (L/V = 3.5 s): RMS scatter ~5 %; small gust,
    # so the nonlinearity adds little. Stated tolerance 12 %.
    for s in ("alpha", "q", "nz"):
        measured = r.rms_deviation(s)
        assert measured == pytest.approx(pred.rms[s], rel=0.12), (s, measured, pred.rms[s])
    assert len(pred.marginal_modes) == 1  # the equilibrium family of the q integrator


def test_jit_fallback_runs_the_same_loop(f16, nominal_trim, capfd):
    cfg = SimConfig(duration_s=2.0)
    st = _stations_for(lambda t: f16.evaluate(t.x, t.u, None, 0.35)[1], CTRL, nominal_trim, cfg)
    dims = loop_dims(st, cfg)
    vm = CompiledLoop(f16.function, dims, True, "no-such-cc-flightval", chunk=100)
    assert not vm.jit
    assert "not found" in capfd.readouterr().err
    jit = CompiledLoop(f16.function, dims, None, "gcc", chunk=100)
    assert jit.jit  # gcc is present in the test environment: the JIT path must work
    par = pack_parameters(st, cfg, 0.35, dims)
    z0 = np.zeros(dims.n_carry)
    z0[:13], z0[13:16], z0[16] = nominal_trim.x, nominal_trim.u[1:], nominal_trim.u[0]
    seq = np.zeros((dims.n_seq, cfg.n_steps))
    seq[2, 50:] = 3.0  # a 3 ft/s vertical gust step
    a, na = vm.run(z0, seq, par)
    b, nb = jit.run(z0, seq, par)
    assert na == nb == cfg.n_steps
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
    assert np.ptp(a[ALPHA]) > 1e-4


def test_channels_follow_the_log_contract(f16, nominal_trim):
    cfg = SimConfig(duration_s=1.0, sensors=SensorSpec({"q": 1e-3}))
    r = simulate_casadi(f16, nominal_trim, CTRL, cfg, commands=[Step("q", 0.01, 0.5)], seed=3)
    ch = r.channels()
    # the log contract: flightval.flightlog.schema (README, "Log format")
    expected = {
        "/aircraft/state": [
            "vt_fps",
            "alpha_rad",
            "beta_rad",
            "phi_rad",
            "theta_rad",
            "psi_rad",
            "p_rps",
            "q_rps",
            "r_rps",
            "north_ft",
            "east_ft",
            "alt_ft",
            "power_pct",
        ],
        "/aircraft/outputs": ["nz_g", "ny_g", "qbar_psf", "mach"],
        "/controls/command": ["throttle", "elevator_deg", "aileron_deg", "rudder_deg"],
        "/controls/surface": ["elevator_deg", "aileron_deg", "rudder_deg"],
        "/controller/state": ["q_error_integral"],
        "/controller/gains": ["k_alpha", "k_i", "k_q"],
        "/reference": ["q_rps"],
        "/gust": ["u_w_fps", "v_w_fps", "w_w_fps", "p_w_rps", "q_w_rps", "r_w_rps"],
        "/sensors/measured": ["alpha_rad", "q_rps"],
        "/sensors/noise": ["alpha_rad", "q_rps"],
    }
    assert list(ch) == list(expected)
    for topic, fields in expected.items():
        assert sorted(ch[topic]) == sorted(fields), topic
        for arr in ch[topic].values():
            assert arr.shape == (r.n,) and arr.dtype == float
    # measured = true + noise (no delay); reference is absolute; gains are the controller's
    np.testing.assert_allclose(
        ch["/sensors/measured"]["q_rps"],
        ch["/aircraft/state"]["q_rps"] + ch["/sensors/noise"]["q_rps"],
        atol=1e-15,
    )
    assert np.std(ch["/sensors/noise"]["q_rps"]) == pytest.approx(1e-3, rel=0.2)
    assert np.all(ch["/controller/gains"]["k_q"] == 25.0)
    d = r.to_dict()
    assert d["n_samples"] == r.n and d["departed"] is False and isinstance(d["events"], list)


def test_commands_sample_as_specified():
    t = np.arange(0.0, 10.0, 0.5)
    assert Step("q", 2.0, 1.0).sample(t)[t >= 1.0].min() == 2.0
    d = Doublet("q", 1.0, 1.0, 2.0).sample(t)
    assert d[t == 2.0] == 1.0 and d[t == 3.5] == -1.0 and d[t == 5.0] == 0.0
    np.testing.assert_allclose(
        Ramp("nz", 0.5, 2.0, 4.0).sample(np.array([1.0, 3.0, 9.0])), [0.0, 0.5, 1.0]
    )
    b = BankToBank("phi", 0.5, 1.0, 2.0, 2).sample(np.array([0.5, 1.0, 3.5, 5.0, 7.5]))
    np.testing.assert_allclose(b, [0.0, 0.5, -0.5, 0.5, 0.0])
    tab = Tabulated("q", (0.0, 2.0, 4.0), (0.0, 1.0, 0.0)).sample(np.array([1.0, 3.0, 5.0]))
    np.testing.assert_allclose(tab, [0.5, 0.5, 0.0])


def test_sensor_delay_shifts_the_controller_response(f16, nominal_trim):
    base = simulate_casadi(f16, nominal_trim, CTRL, SimConfig(duration_s=1.0), gust=_gust_step(50))
    late = simulate_casadi(
        f16,
        nominal_trim,
        CTRL,
        SimConfig(duration_s=1.0, sensors=SensorSpec(delay_samples=5)),
        gust=_gust_step(50),
    )
    u0 = nominal_trim.u[1]

    def first_move(r):
        return int(np.argmax(np.abs(r.u_cmd[:, 1] - u0) > 1e-9))

    # a 5 ft/s vertical gust step at sample 50; alpha and q are inertial states
    assert first_move(base) == 51  # the state responds one plant step after the gust
    assert first_move(late) == first_move(base) + 5


def _gust_step(k: int, n: int = 100) -> GustHistory:
    g = np.zeros((n, 6))
    g[k:, 2] = 5.0
    return GustHistory(np.arange(n) * 0.01, g, 0.01)


def test_schedule_blends_gains_on_airspeed(f16, nominal_trim):
    t_lo = f16.trim(nominal_trim.condition.with_(vt_fps=480.0))
    t_hi = f16.trim(nominal_trim.condition.with_(vt_fps=520.0))
    sched = ControllerSchedule(
        (480.0, 520.0), (0.0,), (pitch_rate_pi(k_q=20.0), pitch_rate_pi(k_q=30.0)), (t_lo, t_hi)
    )
    cfg = SimConfig(duration_s=3.0)
    r = simulate_casadi(f16, nominal_trim, sched, cfg, commands=[Step("q", 0.02, 0.5)])
    assert not r.departed
    vt = r.signal("vt")
    # independent: linear interpolation of k_q on the recorded airspeed
    expect = np.interp(vt, [480.0, 520.0], [20.0, 30.0])
    k_q = r.channels()["/controller/gains"]["k_q"]
    np.testing.assert_allclose(k_q, expect, rtol=1e-9)
    assert k_q[0] == pytest.approx(25.5, abs=1e-6)  # 502 ft/s: 20 + 10 * 22/40


def test_tustin_and_zoh_agree_at_100_hz(f16, nominal_trim):
    cmd = [Step("q", 0.01, 0.5)]
    a = simulate_casadi(f16, nominal_trim, CTRL, SimConfig(duration_s=3.0), commands=cmd)
    b = simulate_casadi(
        f16, nominal_trim, CTRL, SimConfig(duration_s=3.0, discretisation="tustin"), commands=cmd
    )
    # both approximate the same continuous PI; differences O(dt) of a 0.01 rad/s step
    assert np.max(np.abs(a.signal("q") - b.signal("q"))) < 2e-4
