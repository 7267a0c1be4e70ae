"""F-16 design recipes at the nominal point (502 ft/s, sea level, xcg 0.35) and elsewhere."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.signal

from flightval.design import recipes
from flightval.design.aoa_estimator import aoa_plant
from flightval.design.controller import LinearController
from flightval.design.lqg import match_eigenvalues
from flightval.errors import InputError
from flightval.trim import FlightCondition
from stevens_lewis import SL_A, SL_B, SL_C, SL_GAINS


@pytest.fixture(scope="module")
def lin(f16, nominal_trim):
    return f16.linearize(nominal_trim)


def _physical_loop(lin, ctrl: LinearController, states, actuated, actuator_rps=20.2):
    """Close ``ctrl`` around the airframe (states picked from lin) plus first-order actuators.

    Built here from the Linearization directly, independently of design.plant: actuator states
    d' = a (u_cmd - d); y_raw = C x (D of the picked outputs is zero for alpha, q, beta, phi).
    """
    si = [lin.states.index(s) for s in states]
    ii = [lin.inputs.index(u) for u in actuated]
    oi = [lin.outputs.index(y) for y in ctrl.measurements]
    n, m = len(si), len(ii)
    a_air = lin.A[np.ix_(si, si)]
    b_air = lin.B[np.ix_(si, ii)]
    c_raw = lin.C[np.ix_(oi, si)]
    assert not lin.D[np.ix_(oi, ii)].any()
    ap = np.block([[a_air, b_air], [np.zeros((m, n)), -actuator_rps * np.eye(m)]])
    bp = np.vstack([np.zeros((n, m)), actuator_rps * np.eye(m)])
    cp = np.hstack([c_raw, np.zeros((len(oi), m))])
    cmd = [ctrl.commands.index(u) for u in actuated]
    ny = len(ctrl.measurements)
    dy = ctrl.D[cmd][:, :ny]
    cc = ctrl.C[cmd]
    by = ctrl.B[:, :ny]
    return np.block([[ap + bp @ dy @ cp, bp @ cc], [by @ cp, ctrl.A]])


def test_pitch_rate_plant_matches_the_book(lin):
    # The assembled plant against Stevens & Lewis' printed matrices (alpha in rad there and
    # here; the alpha_F row differs only in the unit of alpha_F, a similarity transform).
    p = recipes.pitch_rate_plant(lin)
    np.testing.assert_allclose(p.A[:3, :3], SL_A[:3, :3], atol=1e-4)
    np.testing.assert_allclose(p.A[4], SL_A[4], atol=1e-4)
    assert p.states == ("alpha", "q", "elevator_actuator", "alpha_filter", "q_error_integral")
    assert p.units["q"] == "deg/s" and p.units["alpha_filter"] == "deg"
    assert p.raw_units == {"alpha": "rad", "q": "rad/s"}


def test_pitch_rate_fixed_gains_reproduce_the_book_closed_loop(lin):
    # Closed-loop poles with the book's gains: our plant vs the printed one (independent).
    d = recipes.design_recipe("pitch_rate_cas", lin, gains=SL_GAINS)
    k = np.array([SL_GAINS])
    ref = np.linalg.eigvals(SL_A - SL_B @ k @ SL_C)
    assert d.method == "fixed-gain" and d.stable
    assert match_eigenvalues(d.poles, ref) < 5e-3


def test_pitch_rate_design_step_and_controller(lin):
    """LQ output-feedback design; the default index is the t²-weighted squared pitch-rate error.

    Reference for the gains: the necessary conditions (gradient ~ 0, checked by the solver's
    gradient norm) starting from the Stevens & Lewis gains (-0.0807, -0.475, 1.361), with J not
    above the starting J. (These weights give K ≈ [-0.046, -1.07, 3.38]; we could not check
    that against the book's printed example here, so it is not asserted.)
    """
    d = recipes.design_recipe("pitch_rate_cas", lin)
    assert d.method == "lq-output-feedback" and d.stable
    assert d.choice["J"] <= d.choice["J0"]
    assert d.choice["grad_norm"] < 1e-6 * max(1.0, d.choice["J"])
    cl = d.closed_loop
    iq = cl.outputs.index("q")
    # Step of 1 deg/s = pi/180 rad/s in the reference: q (deg/s) settles at 1 exactly.
    t = np.linspace(0.0, 20.0, 4001)
    r = np.full_like(t, np.pi / 180.0)
    _, y, _ = scipy.signal.lsim((cl.A, cl.B, cl.C[[iq]], cl.D[[iq]]), r, t)
    assert abs(y[-1] - 1.0) < 1e-4
    dc = (cl.C[iq] @ np.linalg.solve(-cl.A, cl.B) + cl.D[iq])[0] * np.pi / 180.0
    assert dc == pytest.approx(1.0, abs=1e-12)
    # The controller the simulator runs reproduces the design closed-loop poles.
    ctrl = d.controller
    assert ctrl.measurements == ("alpha", "q") and ctrl.references == ("q",)
    assert ctrl.commands == ("elevator",)
    assert set(ctrl.gains) == {"k_alpha", "k_q", "k_I"}
    acl = _physical_loop(lin, ctrl, ["alpha", "q"], ["elevator"])
    assert match_eigenvalues(np.linalg.eigvals(acl), d.poles) < 1e-8
    json.dumps(d.to_dict())


def test_lateral_ltr_nominal(lin):
    d = recipes.design_recipe("lateral_ltr", lin)
    assert d.method == "lqg-ltr-input" and d.stable
    sweep = d.choice["sweep"]
    assert sweep["side"] == "input"
    rhos, errs = np.array(sweep["parameters"]), np.array(sweep["errors"])
    assert np.all(np.diff(rhos) < 0)
    # Recovery: the loop at the actuators approaches the LQR loop as rho falls.
    assert np.all(np.diff(errs) < 0)
    chosen = sweep["chosen"]
    assert sweep["points"][chosen]["meets_bounds"]
    assert errs[chosen] <= d.parameters["max_error"]
    # The largest acceptable rho is taken; the first (rho = 1) recovers poorly and is rejected.
    assert chosen > 0
    assert not any(pt["meets_bounds"] for pt in sweep["points"][:chosen])
    assert "margins met" in sweep["points"][chosen]["reason"]
    # K is the LQR gain (input recovery keeps it): with R = diag(r) the return difference
    # at the plant input obeys (I + KΦB)ᴴ R (I + KΦB) >= R (Kalman's inequality).
    p, k, r = d.plant, d.gains["K"], d.parameters["R"]
    for w in (0.1, 1.0, 3.0, 10.0, 100.0):
        rd = np.eye(2) + k @ np.linalg.solve(1j * w * np.eye(p.A.shape[0]) - p.A, p.B)
        assert np.linalg.eigvalsh(rd.conj().T @ r @ rd - r).min() > -1e-9 * np.abs(r).max()
    assert np.allclose(p.P, np.eye(2))  # no precompensator: u are the actuator commands
    cl = d.closed_loop
    # Bank-angle step: phi follows with zero steady-state error, beta goes to zero
    # (integrators in both channels); dc gain of the closed loop from the phi reference.
    ip = d.plant.state_index("phi")
    ib = d.plant.state_index("beta")
    x_ss = np.linalg.solve(-cl.A, cl.B[:, cl.inputs.index("phi")])
    assert x_ss[ip] == pytest.approx(1.0, abs=1e-9)
    assert abs(x_ss[ib]) < 1e-9
    ctrl = d.controller
    assert ctrl.measurements == ("phi", "beta") and ctrl.references == ("phi", "beta")
    assert ctrl.commands == ("aileron", "rudder")
    acl = _physical_loop(lin, ctrl, ["beta", "phi", "p", "r"], ["aileron", "rudder"])
    assert match_eigenvalues(np.linalg.eigvals(acl), d.poles) < 1e-6
    json.dumps(d.to_dict())


def _stable(a) -> bool:
    return bool(np.max(np.linalg.eigvals(np.asarray(a, float)).real) < 0)


@pytest.mark.parametrize("vt_fps", [400.0, 600.0])
def test_lateral_ltr_meets_margins_at_input_and_output(f16, vt_fps):
    """MIL-F-9490D margins of the turn coordinator on the physical loop (actuator commands to
    measured phi, beta), checked with python-control independently of the recipe's own sweep
    test: each loop broken alone (others closed) at the plant input and at the output has gain
    margins >= 6 dB up and down and a phase margin >= 45 deg; the loop-independent disk margin
    (``control.disk_margins``, diagonal complex perturbation) is >= 0.667 at both points."""
    import control

    from flightval.analysis.margins import broken_loop
    from flightval.checks import design_loop

    lin = f16.linearize(f16.trim(FlightCondition(vt_fps=vt_fps, alt_ft=0.0, xcg=0.35)))
    d = recipes.design_recipe("lateral_ltr", lin)
    g, k = design_loop(d)
    gs, ks = control.ss(*g), control.ss(*k)
    w = np.logspace(-3, 3, 2000)
    for at, loop in (("input", ks * gs), ("output", gs * ks)):
        assert _stable(control.feedback(loop, np.eye(2)).A)
        alpha, _, _ = control.disk_margins(loop, w)
        assert alpha >= 0.667, (at, alpha)
        recorded = d.choice["margins"][at]
        assert recorded["disk_alpha"] == pytest.approx(alpha, rel=0.02)
        for i in range(2):
            li = broken_loop(loop, i)
            gm, pm, *_ = control.stability_margins(control.frd(li, w), returnall=True)
            gm, pm = np.atleast_1d(gm), np.atleast_1d(pm)
            assert np.all((gm >= 10 ** (6 / 20)) | (gm <= 10 ** (-6 / 20))), (at, i, gm)
            assert pm.size and np.min(np.abs(pm)) >= 45.0, (at, i, pm)
            assert recorded["channels"][i]["phase_margin_deg"] == pytest.approx(
                np.min(np.abs(pm)), abs=0.5
            )
            # every real gain factor in [1/2, 2] in this loop alone keeps the loop stable
            for factor in np.geomspace(0.5, 2.0, 9):
                e = np.eye(2)
                e[i, i] = factor
                gain = control.ss([], [], [], e)
                kk = gain * ks if at == "input" else ks * gain
                assert _stable(control.feedback(gs, kk).A), (at, i, factor)


@pytest.mark.parametrize("vt_fps", [400.0, 600.0])
def test_lateral_ltr_flying_qualities(f16, vt_fps):
    """MIL-F-8785C Class IV Cat A Level 1 lateral modes of the airframe closed by the turn
    coordinator: Dutch roll ζd >= 0.19, ζd ωd >= 0.35 rad/s, ωd >= 1 rad/s; roll mode τR <= 1 s
    and a bank step reaching 63 % within 1 s; no spiral divergence (a 20 deg bank
    disturbance decays instead of doubling within 12 s)."""
    from flightval.checks import design_loop
    from flightval.lti import close_loop
    from flightval.requirements.aircraft_loop import augmented_aircraft
    from flightval.requirements.flying_qualities import identify_flying_modes

    lin = f16.linearize(f16.trim(FlightCondition(vt_fps=vt_fps, alt_ft=0.0, xcg=0.35)))
    d = recipes.design_recipe("lateral_ltr", lin)
    ac = augmented_aircraft(lin, d.controller)
    modes = identify_flying_modes(ac.A, ac.states)
    dr, roll = modes.dutch_roll, modes.roll
    assert dr.found and dr.oscillatory
    assert dr.wn_rps >= 1.0 and dr.zeta >= 0.19 and dr.zeta * dr.wn_rps >= 0.35
    assert roll.found and 0.0 < roll.tau_s <= 1.0
    # Spiral: the lateral airframe with actuators closed by the controller (references zero).
    g, _ = design_loop(d)
    acl = close_loop(g, d.controller).A
    assert _stable(acl)
    iphi = d.plant.phys_states.index("phi")
    phi_12s = scipy.linalg.expm(12.0 * acl)[iphi, iphi] * np.radians(20.0)
    assert abs(phi_12s) < 0.01 * np.radians(20.0)
    cl = d.closed_loop
    t = np.linspace(0.0, 5.0, 2001)
    ip = d.plant.state_index("phi")
    c_phi = np.eye(cl.A.shape[0])[[ip]]
    _, y, _ = scipy.signal.lsim((cl.A, cl.B[:, [0]], c_phi, [[0.0]]), np.ones_like(t), t)
    assert cl.inputs[0] == "phi" and t[np.argmax(y >= 0.632)] <= 1.0


def test_aoa_estimator_nominal(lin):
    d = recipes.design_recipe("aoa_estimator", lin)
    assert d.stable
    p = d.plant
    assert p.states == (
        "alpha", "q", "elevator_actuator", "gust_w1", "gust_w2", "gust_u", "nz_bias"
    )  # fmt: skip
    assert p.outputs == ("nz", "q")
    est = d.controller
    assert est.commands[:2] == ("alpha_hat", "w_w_hat")
    # Truth = the design model without the bias state (a bias-free sensor). Error dynamics
    # A - LC; the estimator driven by the true plant's outputs: the interconnection's
    # eigenvalues are eig(A_truth) and eig(A - LC) (separation of the error).
    a, bu, c, d_ = p.A, p.B, p.C, p.D
    n, nt = a.shape[0], a.shape[0] - 1
    at, bt, ct = a[:nt, :nt], bu[:nt], c[:, :nt]
    big = np.block([[at, np.zeros((nt, n))], [est.B[:, :2] @ ct, est.A]])
    want = np.concatenate([np.linalg.eigvals(at), np.linalg.eigvals(a - d.gains["L"] @ c)])
    assert match_eigenvalues(np.linalg.eigvals(big), want) < 1e-8
    # Unbiased at dc: a constant elevator step, plant and estimator from rest, agree at the end.
    bb = np.vstack([bt, est.B[:, :2] @ d_ + est.B[:, 2:]])
    x_ss = np.linalg.solve(-big, bb[:, 0])
    alpha_true = x_ss[p.state_index("alpha")]
    alpha_hat = (est.C @ x_ss[nt:])[0]
    assert alpha_hat == pytest.approx(alpha_true, rel=1e-9)
    # A constant nz offset (sensor bias, or deviations taken from a gusty first sample) goes
    # into the bias state: analytically x_hat = (0, ..., 0, offset) solves the estimator's
    # steady state (the bias column of A is zero and the residual vanishes), so the dc gain
    # from nz to alpha_hat is exactly 0 and to nz_bias_hat exactly 1.
    dc = -est.C @ np.linalg.solve(est.A, est.B[:, 0])
    assert abs(dc[0]) < 1e-9 and dc[est.commands.index("nz_bias_hat")] == pytest.approx(1.0)
    json.dumps(d.to_dict())


def test_aoa_estimator_is_an_estimator(lin):
    # The estimator design carries an Estimator (the stages tell estimators from controllers by
    # this alone); a controller design carries none. The Estimator is the same filter as the
    # design's controller form, its predicted error RMS the Kalman covariance's.
    from flightval.design.estimator import Estimator

    d = recipes.design_recipe("aoa_estimator", lin, nz_noise_g=0.02, q_noise_rps=0.002)
    est = d.estimator
    assert isinstance(est, Estimator)
    assert recipes.design_recipe("pitch_rate_cas", lin).estimator is None
    assert est.measurements == ("nz", "q") and est.known_inputs == ("elevator",)
    assert est.system.inputs == ("nz", "q", "elevator")
    assert est.estimates == d.controller.commands
    assert est.estimates[:3] == ("alpha_hat", "w_w_hat", "alpha_air_hat")
    for m in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(est.system, m), getattr(d.controller, m))
    assert est.measurement_noise == (0.02, 0.002)
    np.testing.assert_array_equal(est.process_noise, d.parameters["noise_intensity"])
    assert est.predicted_rms("alpha_hat") == d.choice["alpha_rms_error_rad"]
    assert est.predicted_rms("w_w_hat") == d.choice["w_w_rms_error_fps"]
    assert est.predicted_rms("alpha_air_hat") == d.choice["alpha_air_rms_error_rad"]
    # the same predictions from the error covariance P: sqrt(c P c') per estimate
    p_err = d.gains["P"]
    want = np.sqrt(np.einsum("ij,jk,ik->i", est.system.C, p_err, est.system.C))
    np.testing.assert_allclose(est.predicted_error_rms, want, rtol=1e-12)
    # sampled as software: the controller form's ZOH discretisation, exactly
    from flightval.simulate.config import discretize_controller

    zoh = discretize_controller(d.controller, 0.01, "zoh")
    for got, ref in zip(est.discretize(0.01), zoh, strict=True):
        np.testing.assert_array_equal(got, ref)
    with pytest.raises(KeyError, match="not an estimate"):
        est.predicted_rms("q_hat")
    with pytest.raises(ValueError, match="measurements then the known inputs"):
        Estimator(est.system, ("q", "nz"), ("elevator",), (0.1, 0.1), (), (0.0,) * 5)


def test_aoa_gust_model_has_the_dryden_variance(lin):
    # Driven by white noise of the simulator's intensity (turbulence.NOISE_INTENSITY), the
    # estimator's gust states give w_w and u_w with variance sigma^2: the Dryden spectra
    # integrate to sigma^2 (MIL-F-8785C); an intensity of 1 would give 2 sigma^2.
    import scipy.linalg

    d = recipes.design_recipe("aoa_estimator", lin, sigma_fps=10.0, scale_ft=1750.0)
    p, est = d.plant, d.controller
    ig = [p.state_index(s) for s in ("gust_w1", "gust_w2", "gust_u")]
    ag = p.A[np.ix_(ig, ig)]
    gq = p.G[ig] @ np.diag(d.parameters["noise_intensity"]) @ p.G[ig].T
    x = scipy.linalg.solve_continuous_lyapunov(ag, -gq)
    cw = est.C[est.commands.index("w_w_hat"), ig]
    cu = est.C[est.commands.index("u_w_hat"), ig]
    assert np.sqrt(cw @ x @ cw) == pytest.approx(10.0, rel=1e-9)
    assert np.sqrt(cu @ x @ cu) == pytest.approx(10.0, rel=1e-9)


def _air_alpha(x, gust):
    """Air-relative alpha [rad] of state rows x under body wind rows gust (docs/architecture.md
    "Wind")."""
    cb = np.cos(x[:, 2])
    ub, wb = x[:, 0] * np.cos(x[:, 1]) * cb, x[:, 0] * np.sin(x[:, 1]) * cb
    return np.arctan2(wb - gust[:, 2], ub - gust[:, 0])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_aoa_estimator_on_nonlinear_gust_run(f16, seed):
    # The pitch-rate CAS flies the CasADi F-16 through 15 s of Dryden gust (sigma 10 ft/s, all
    # three translational components) at 502 ft/s, 10000 ft; the estimator runs as sampled
    # software (ZOH, 100 Hz) through the lead's harness run_estimator_on (measurements as
    # deviations from the first sample, plus white noise of the design intensities).
    from flightval.run import run_estimator_on
    from flightval.simulate.config import SimConfig, discretize_controller
    from flightval.simulate.runner import make_gust, simulate_casadi
    from flightval.turbulence import dryden_parameters

    trim = f16.trim(FlightCondition(vt_fps=502.0, alt_ft=10000.0, xcg=0.35))
    lin10 = f16.linearize(trim)
    cas = recipes.design_recipe("pitch_rate_cas", lin10)
    est = recipes.design_recipe("aoa_estimator", lin10, sigma_fps=10.0, scale_ft=1750.0)
    cfg = SimConfig(duration_s=15.0, dt_s=0.01)
    gust = make_gust(
        502.0, 10000.0, cfg, seed, params=dryden_parameters(10000.0, None, sigma_fps=10.0),
        rotational=False,
    )  # fmt: skip
    res = simulate_casadi(f16, trim, cas.controller, cfg, gust=gust, seed=seed)
    r = run_estimator_on(est, res, seed)
    assert run_estimator_on(est.estimator, res, seed) == r  # the Estimator itself, or its design
    # Tolerances, from a linear Monte Carlo of the estimator's own design model (120 records of
    # 15 s starting at trim with stationary gusts, noise as here): the inertial-alpha error over
    # sqrt(P_aa) has median 0.66, 95th percentile 1.37, 99th 1.87 (inertial alpha is seen by nz
    # and q only through alpha' ~ q - (g/V) dnz, its slow part comes from the gust prior);
    # 1.5 sqrt(P_aa) is the bound. The original filter (gust noise intensity 1, no u_w gust,
    # no nz bias) gave 3.3-3.8 sqrt(P_aa) here (0.041 rad on seed 2), its own P 10x below.
    # The error is also compared with the RMS of alpha about trim (the quantity estimated; the
    # harness's alpha_rms_rad is a std about the record's mean): estimating 0 would give 1.
    # The design model's 15 s records give 0.69-1.21 (10th-90th percentile); nonlinear seeds
    # 1-4 give 0.52-0.65 here, so 0.75 is a regression bound for these seeds, not a property.
    alpha_dev_rms = np.sqrt(np.mean((res.x[100:, 1] - trim.x[1]) ** 2))
    assert r["alpha_error_rms_rad"] <= 1.5 * r["predicted_alpha_error_rms_rad"]
    assert r["alpha_error_rms_rad"] <= 0.75 * alpha_dev_rms
    # The air-relative alpha, observed directly by nz, against the exact one from state and
    # gust; deviations from the calm-air trim (the controller contract). Design-model records:
    # error / prediction 0.95 median, 1.10 at the 99th percentile; on the nonlinear model up to
    # 1.21 on these seeds (model mismatch: the speed drifts with the elevator-only CAS and the
    # lateral gust rolls the aircraft), so 1.5 is the tolerance.
    ad, bd, cd, dd = discretize_controller(est.controller, res.dt_s, "zoh")
    v = np.column_stack(
        [res.y[:, 0] - trim.y[0], res.x[:, 7] - trim.x[7], res.u_cmd[:, 1] - trim.u[1]]
    )
    xc, a_air = np.zeros(ad.shape[0]), np.zeros(len(v))
    k_air = est.controller.commands.index("alpha_air_hat")
    for k in range(len(v)):
        a_air[k] = cd[k_air] @ xc + dd[k_air] @ v[k]
        xc = ad @ xc + bd @ v[k]
    true_air = _air_alpha(res.x, res.gust) - _air_alpha(trim.x[None, :], np.zeros((1, 6)))[0]
    err = (a_air - true_air)[100:]
    assert np.sqrt(np.mean(err**2)) <= 1.5 * est.choice["alpha_air_rms_error_rad"]


def test_pitch_rate_other_envelope_point(f16):
    trim = f16.trim(FlightCondition(vt_fps=700.0, alt_ft=10000.0, xcg=0.35))
    d = recipes.design_recipe("pitch_rate_cas", f16.linearize(trim))
    assert d.stable and d.choice["J"] <= d.choice["J0"]


def test_unknown_recipe_and_parameter(lin):
    with pytest.raises(InputError, match="allowed: pitch_rate_cas, lateral_ltr, aoa_estimator"):
        recipes.design_recipe("yaw_damper", lin)
    with pytest.raises(InputError, match=r"unknown parameter.*bogus"):
        recipes.design_recipe("pitch_rate_cas", lin, bogus=1)


def test_output_feedback_design_on_f16_plant_keeps_fixed_gain(lin):
    from flightval.design.output_feedback import design_output_feedback

    plant = recipes.pitch_rate_plant(lin)
    h = plant.C[[plant.output_index("q")]]
    fixed = np.array([[True, False, False]])
    d = design_output_feedback(
        plant,
        h.T @ h,
        np.eye(1),
        K0=np.array([[0.0, -0.475, 1.361]]),
        fixed=fixed,
        step=[np.pi / 180.0],
        time_weight=1,
    )
    assert d.gains["K"][0, 0] == 0.0 and d.stable
    assert d.choice["J"] <= d.choice["J0"]
    acl = _physical_loop(lin, d.controller, ["alpha", "q"], ["elevator"])
    assert match_eigenvalues(np.linalg.eigvals(acl), d.poles) < 1e-8


def test_gust_shaping_filter_in_the_aoa_plant(lin):
    # Transfer from the unit white noise to nz: (C Φ Bw + Dw) of the airframe times the Dryden
    # filter H(s), computed here from the Linearization and the filter separately.
    from flightval.design.plant import dryden_vertical_filter

    p = aoa_plant(lin, sigma_fps=10.0, scale_ft=1750.0)
    si = [lin.states.index(s) for s in ("alpha", "q")]
    iw = lin.wind_inputs.index("w_w")
    inz = lin.outputs.index("nz")
    aw, bw, cw = dryden_vertical_filter(10.0, 1750.0, float(lin.trim.x[0]))
    a_air = lin.A[np.ix_(si, si)]
    for s in (0.1j, 1.0j, 4.0j):
        h = (cw @ np.linalg.solve(s * np.eye(2) - aw, bw))[0, 0]
        g_air = lin.C[inz, si] @ np.linalg.solve(s * np.eye(2) - a_air, lin.Bw[si, iw])
        want = (g_air + lin.Dw[inz, iw]) * h
        n = p.A.shape[0]
        got = (p.C @ np.linalg.solve(s * np.eye(n) - p.A, p.G) + p.Dg)[p.output_index("nz"), 0]
        assert got == pytest.approx(want, rel=1e-10)


def test_reduced_lateral_compensator_rechecked(lin):
    import control

    from flightval.design.reduction import reduce_design

    d = recipes.design_recipe("lateral_ltr", lin)
    full_order = d.gains["L"].shape[0]
    red = reduce_design(d, keep=lambda lam: abs(lam) < 30.0)
    assert red.compensator.A.shape[0] < full_order
    # Independent closure with python-control: plant G with negative feedback K_r.
    p = d.plant
    g = control.ss(p.A, p.B, p.C, p.D)
    kr = control.ss(red.compensator.A, red.compensator.B, red.compensator.C, red.compensator.D)
    cl = control.feedback(g, kr)
    ev = np.linalg.eigvals(cl.A)
    assert match_eigenvalues(ev, red.poles) < 1e-6 * max(1.0, np.abs(ev).max())
    assert red.stable == bool(ev.real.max() < 0)
    json.dumps(red.to_dict())
    with pytest.raises(InputError, match="no observer"):
        reduce_design(recipes.design_recipe("pitch_rate_cas", lin), keep=2)


def test_lqg_design_on_a_plant_closes_the_loop():
    from flightval.design.lqg import design_lqg
    from flightval.design.plant import from_matrices

    a = np.array([[-1.0, -1, 0, 0], [1, -1, 0, 0], [0, 0, -2, 6], [0, 0, -6, -2]])
    b = np.array([[1.0, 0], [0, 0], [0, 1], [0, 0]])
    c = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0]])
    plant = from_matrices(a, b, c, G=np.eye(4))
    d = design_lqg(plant, np.eye(4), np.eye(2), np.eye(4), 0.1 * np.eye(2))
    assert d.stable and d.choice["separation_error"] < 1e-10
    ctrl = d.controller
    acl = np.block([[a + b @ ctrl.D @ c, b @ ctrl.C], [ctrl.B @ c, ctrl.A]])
    assert match_eigenvalues(np.linalg.eigvals(acl), d.poles) < 1e-8
