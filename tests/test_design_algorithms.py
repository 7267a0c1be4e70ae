"""Generic design algorithms on textbook plants (docs/architecture.md "Public reference
examples")."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from flightval.design.checks import transmission_zeros
from flightval.design.lqg import lqg, separation_error
from flightval.design.lqr import dlqr, lqr
from flightval.design.ltr import RecoveryLimitedWarning, ltr_input, ltr_output
from flightval.design.observer import ackermann_observer, kalman, place_observer
from flightval.design.output_feedback import (
    lq_output_feedback,
    necessary_conditions,
    of_cost,
)
from flightval.design.plant import dryden_vertical_filter, from_matrices
from flightval.errors import CheckFailed, InputError
from stevens_lewis import SL_A, SL_B, SL_C

A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
B2 = np.array([[0.0], [1.0]])
C2 = np.array([[1.0, 0.0]])


def test_double_integrator_observer_reference():
    # docs/architecture.md: zeta = 1/sqrt(2), omega = 1 gives L = [sqrt(2), 1]^T.
    poles = np.roots([1.0, math.sqrt(2.0), 1.0])
    for obs in (ackermann_observer(A2, C2, poles), place_observer(A2, C2, poles)):
        np.testing.assert_allclose(obs.L.ravel(), [math.sqrt(2.0), 1.0], atol=1e-12)


@pytest.mark.parametrize(("q_d", "q_v"), [(1.0, 1.0), (0.5, 3.0), (4.0, 0.2)])
def test_double_integrator_filter_are_reference(q_d, q_v):
    # docs/architecture.md: R = 1, Q = diag(q_d, q_v^2) gives L = [sqrt(2 (q_v + q_d/2)), q_v]^T.
    kf = kalman(A2, C2, np.eye(2), np.diag([q_d, q_v**2]), 1.0)
    np.testing.assert_allclose(kf.L.ravel(), [math.sqrt(2 * (q_v + q_d / 2)), q_v], rtol=1e-10)
    # The ARE residual itself (independent of the closed form).
    p = kf.P
    res = A2 @ p + p @ A2.T + np.diag([q_d, q_v**2]) - p @ C2.T @ C2 @ p
    assert np.abs(res).max() < 1e-10


def test_multi_output_placement_places_the_poles():
    a = np.array([[-1.0, -1, 0, 0], [1, -1, 0, 0], [0, 0, -2, 6], [0, 0, -6, -2]])
    c = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0]])
    want = np.array([-5.0, -6.0, -7.0 + 2j, -7.0 - 2j])
    obs = place_observer(a, c, want)
    got = np.linalg.eigvals(a - obs.L @ c)
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(want), atol=1e-8)


def test_kalman_rejects_singular_noise_and_undetectable_pairs():
    with pytest.raises(InputError, match="singular"):
        kalman(A2, np.eye(2), np.eye(2), np.eye(2), np.diag([1.0, 0.0]))
    # Only velocity measured: the position (a double pole at 0) is not detectable.
    with pytest.raises(CheckFailed, match="not detectable"):
        kalman(A2, np.array([[0.0, 1.0]]), np.eye(2), np.eye(2), 1.0)


def test_lqr_double_integrator_analytic_and_checks():
    # Q = I, R = 1 on the double integrator: K = [1, sqrt(3)] (closed form of the ARE).
    res = lqr(A2, B2, np.eye(2), 1.0)
    np.testing.assert_allclose(res.K.ravel(), [1.0, math.sqrt(3.0)], rtol=1e-10)
    # Uncontrollable unstable mode: a second integrator the input cannot reach.
    a = np.diag([1.0, -1.0])
    with pytest.raises(CheckFailed, match=r"not stabilisable.*1"):
        lqr(a, np.array([[0.0], [1.0]]), np.eye(2), 1.0)
    with pytest.raises(CheckFailed, match="not detectable"):
        lqr(a, np.array([[1.0], [1.0]]), np.diag([0.0, 1.0]), 1.0)
    with pytest.raises(InputError, match="positive definite"):
        lqr(A2, B2, np.eye(2), 0.0)


def test_dlqr_matches_python_control():
    # Independent computation: python-control's c2d (zoh) and dlqr.
    dt = 0.05
    res = dlqr(A2, B2, np.eye(2), 1.0, dt)
    sysd = control.c2d(control.ss(A2, B2, C2, 0), dt, "zoh")
    k_ref, _, _ = control.dlqr(sysd.A, sysd.B, np.eye(2), 1.0)
    np.testing.assert_allclose(res.K, k_ref, rtol=1e-8)
    assert np.all(np.abs(res.poles) < 1)


def test_lqg_separation_and_compensator():
    a = np.array([[-1.0, -1, 0, 0], [1, -1, 0, 0], [0, 0, -2, 6], [0, 0, -6, -2]])
    b = np.array([[1.0, 0], [0, 0], [0, 1], [0, 0]])
    c = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0]])
    res = lqg(a, b, c, np.eye(4), np.eye(2), np.eye(4), np.eye(4), 0.1 * np.eye(2))
    assert res.separation_error < 1e-10
    assert separation_error(a, b, c, res.K, res.L) < 1e-10
    # K(s) = K (sI - (A - BK - LC))^-1 L evaluated directly at s = 2j.
    s = 2j
    k_direct = res.K @ np.linalg.solve(s * np.eye(4) - (a - b @ res.K - res.L @ c), res.L)
    comp = res.compensator
    k_ss = comp.C @ np.linalg.solve(s * np.eye(4) - comp.A, comp.B)
    np.testing.assert_allclose(k_ss, k_direct, atol=1e-12)
    assert np.max(res.poles.real) < 0


def _minimum_phase_plant():
    # Two-input two-output example of docs/architecture.md; its zeros are all in the left half
    # plane.
    a = np.array([[-1.0, -1, 0, 0], [1, -1, 0, 0], [0, 0, -2, 6], [0, 0, -6, -2]])
    b = np.array([[1.0, 0], [0, 0], [0, 1], [0, 0]])
    c = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0]])
    return a, b, c


def test_ltr_input_error_decreases_monotonically():
    a, b, c = _minimum_phase_plant()
    assert np.all(transmission_zeros(a, b, c, np.zeros((2, 2))).real < 0)
    k = lqr(a, b, np.eye(4), np.eye(2)).K
    nus = np.logspace(0, -4, 9)
    sweep = ltr_input(a, b, c, k, nus, omega_rps=np.logspace(-2, 3, 150))
    err = sweep.errors
    assert np.all(np.diff(err) < 0), err
    assert err[-1] < 0.01
    assert all(p.stable for p in sweep.points)


def test_ltr_output_error_decreases_and_choice_meets_bound():
    from flightval.design.ltr import LoopBounds

    a, b, c = _minimum_phase_plant()
    ell = kalman(a, c, np.eye(4), np.eye(4), 0.1 * np.eye(2)).L
    rhos = np.logspace(1, -4, 11)
    w = np.logspace(-2, 3, 150)
    sweep = ltr_output(a, b, c, ell, rhos, bounds=LoopBounds(w, max_error=0.05))
    assert np.all(np.diff(sweep.errors) < 0), sweep.errors
    best = sweep.best
    assert best is not None and best.error <= 0.05
    # Largest rho meeting the bound: the next larger one fails it.
    i = list(sweep.parameters).index(best.parameter)
    assert i == 0 or sweep.points[i - 1].error > 0.05


def test_ltr_warns_on_rhp_zero():
    # G(s) = (1 - s) / ((s + 1)(s + 2)) in controllable canonical form: zero at +1.
    a = np.array([[0.0, 1.0], [-2.0, -3.0]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[1.0, -1.0]])
    k = lqr(a, b, np.eye(2), 1.0).K
    with pytest.warns(RecoveryLimitedWarning, match="right-half-plane"):
        sweep = ltr_input(a, b, c, k, [1.0, 0.1])
    np.testing.assert_allclose(sweep.rhp_zeros, [1.0], atol=1e-9)


def test_output_feedback_necessary_conditions_full_structure():
    q = np.diag([1.0, 1.0, 0.0, 0.0, 1.0])
    x = np.eye(5)
    k0 = np.array([[-0.0807, -0.475, 1.361]])
    res = lq_output_feedback(SL_A, SL_B, SL_C, q, np.eye(1), x, K0=k0)
    assert res.converged
    nc = necessary_conditions(SL_A, SL_B, SL_C, res.K, q, np.eye(1), x)
    assert max(nc.values()) < 1e-6, nc
    assert res.J <= res.J0 + 1e-12
    assert np.max(res.poles.real) < 0
    # J = tr(P X)/2 from an independent Lyapunov solve (python-control).
    acl = SL_A - SL_B @ res.K @ SL_C
    w = q + SL_C.T @ res.K.T @ res.K @ SL_C
    p = control.lyap(acl.T, 0.5 * (w + w.T))
    assert res.J == pytest.approx(0.5 * np.trace(p @ x), rel=1e-8)


def test_output_feedback_fixed_entries_and_gradient():
    q = np.diag([1.0, 1.0, 0.0, 0.0, 1.0])
    k0 = np.array([[0.0, -0.475, 1.361]])
    fixed = np.array([[True, False, False]])
    res = lq_output_feedback(SL_A, SL_B, SL_C, q, np.eye(1), K0=k0, fixed=fixed)
    assert res.K[0, 0] == 0.0
    assert res.converged and res.grad_norm < 1e-7 * res.J
    assert res.J <= res.J0
    # Gradient on the free entries by central differences (independent of the exact formula).
    h = 1e-6
    for j in (1, 2):
        kp, km = res.K.copy(), res.K.copy()
        kp[0, j] += h
        km[0, j] -= h
        jp = of_cost(SL_A, SL_B, SL_C, kp, q, np.eye(1))[0]
        jm = of_cost(SL_A, SL_B, SL_C, km, q, np.eye(1))[0]
        assert abs((jp - jm) / (2 * h)) < 1e-5 * res.J


def test_output_feedback_exact_gradient_tracker_time_weighted():
    # Tracker with a step reference into the integrator and t^2 weighting: exact gradient
    # against central differences.
    br = np.array([[0.0], [0], [0], [0], [1.0]])
    h_q = SL_C[[1]]
    k = np.array([[-0.0807, -0.475, 1.361]])
    _, g = of_cost(SL_A, SL_B, SL_C, k, h_q.T @ h_q, np.eye(1), Br=br, r=[1.0], time_weight=2)
    for i in range(3):
        kp, km = k.copy(), k.copy()
        kp[0, i] += 1e-6
        km[0, i] -= 1e-6
        fd = (
            of_cost(SL_A, SL_B, SL_C, kp, h_q.T @ h_q, np.eye(1), Br=br, r=[1.0], time_weight=2)[0]
            - of_cost(SL_A, SL_B, SL_C, km, h_q.T @ h_q, np.eye(1), Br=br, r=[1.0], time_weight=2)[
                0
            ]
        ) / 2e-6
        assert fd == pytest.approx(g[0, i], rel=1e-5, abs=1e-9)


def test_output_feedback_no_stabilising_start():
    # Unstable double pole the measured output cannot see: no output gain stabilises it.
    a = np.array([[1.0, 0.0], [0.0, -1.0]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[0.0, 1.0]])
    with pytest.raises(CheckFailed, match="no stabilising start"):
        lq_output_feedback(a, b, c, np.eye(2), np.eye(1))


def test_dryden_vertical_filter_reference():
    # docs/architecture.md: sigma = 10 ft/s, L = 1750 ft at 502 ft/s.
    a, b, c = dryden_vertical_filter(10.0, 1750.0, 502.0)
    np.testing.assert_allclose(a, [[0, 1], [-0.0823, -0.5737]], atol=5e-5)
    np.testing.assert_allclose(c, [[2.1728, 13.1192]], atol=5e-4)
    # Spectrum 2 L sigma^2 (1 + 3 L^2 w^2) / (1 + L^2 w^2)^2 with L in seconds.
    lt = 1750.0 / 502.0
    w = np.array([0.01, 0.3, 1.0, 5.0])
    h = np.array([(c @ np.linalg.solve(1j * x * np.eye(2) - a, b))[0, 0] for x in w])
    phi = 2 * lt * 100 * (1 + 3 * lt**2 * w**2) / (1 + lt**2 * w**2) ** 2
    np.testing.assert_allclose(np.abs(h) ** 2, phi, rtol=1e-12)


def test_dc_precompensator_reference_and_assembly():
    # docs/architecture.md two-input example: P = diag(2, 20) for gamma = 1.
    a, b, c = _minimum_phase_plant()
    p = from_matrices(a, b, c, units={"y1": "rad", "y2": "rad/s"}).with_dc_precompensator()
    np.testing.assert_allclose(p.P, np.diag([2.0, 20.0]), atol=1e-12)
    h0 = p.C @ np.linalg.solve(-p.A, p.B)
    np.testing.assert_allclose(h0, np.eye(2), atol=1e-12)
    # Units, actuator, filter and integrator: dc gains follow from the blocks in series.
    q = p.in_degrees(["y1"]).with_actuators(pole_rps=20.2).with_filter("y1", 10.0)
    q = q.with_integrator("y2")
    assert q.units["y1"] == "deg" and q.units["y2_error_integral"] == "rad/s*s"
    assert q.states[-2:] == ("y1_filter", "y2_error_integral")
    i = q.output_index("y1_filter")
    # With the integrator removed the dc gain to the filtered output is 180/pi (deg) times P.
    sub = slice(0, q.A.shape[0] - 1)
    h0f = q.C[i, sub] @ np.linalg.solve(-q.A[sub, sub], q.B[sub])
    np.testing.assert_allclose(h0f, [180 / math.pi, 0.0], atol=1e-9)
    with pytest.raises(InputError, match="allowed"):
        q.with_filter("nope")


def test_reduced_compensator_keeps_dc_gain_and_rechecks_loop():
    from flightval.analysis.sigma import freqresp
    from flightval.design.reduction import reduce_compensator

    a, b, c = _minimum_phase_plant()
    res = lqg(a, b, c, np.eye(4), np.eye(2), np.eye(4), np.eye(4), 0.1 * np.eye(2))
    # Keeping every mode reproduces the LQG closed loop (separation poles).
    full = reduce_compensator(a, b, c, res.K, res.L, keep=lambda lam: True)
    from flightval.design.lqg import match_eigenvalues

    assert match_eigenvalues(full.poles, res.poles) < 1e-8
    # Keep the two slowest modes: dc gain unchanged (partial fractions), loop re-checked.
    red = reduce_compensator(a, b, c, res.K, res.L, keep=2)
    assert red.compensator.A.shape[0] < 4
    k0_full = freqresp(red.full, [0.0])[0]
    k0_red = freqresp(red.compensator, [0.0])[0]
    np.testing.assert_allclose(k0_red, k0_full, atol=1e-10)
    # Independent re-check of the closed loop with python-control's feedback.
    g = control.ss(a, b, c, 0)
    kr = control.ss(red.compensator.A, red.compensator.B, red.compensator.C, red.compensator.D)
    cl = control.feedback(g, kr)
    assert match_eigenvalues(np.linalg.eigvals(cl.A), red.poles) < 1e-8
    assert red.stable == bool(np.max(np.linalg.eigvals(cl.A).real) < 0)


def test_ltr_choice_with_loop_bounds_uses_verdicts():
    from flightval.design.ltr import LoopBounds

    a, b, c = _minimum_phase_plant()
    ell = kalman(a, c, np.eye(4), np.eye(4), 0.1 * np.eye(2)).L
    w = np.logspace(-2, 3, 150)
    target = singular_values_of_target(a, c, ell, w)
    # Lower bound at low frequency: 80 % of the target's sigma_min; upper: 3x its sigma_max.
    lower = np.where(w <= 0.5, 0.8 * target[:, -1], np.nan)
    upper = np.where(w >= 50.0, 3.0 * target[:, 0], np.nan)
    bounds = LoopBounds(w, lower=lower, upper=upper)
    sweep = ltr_output(a, b, c, ell, np.logspace(1, -4, 11), bounds=bounds)
    best = sweep.best
    assert best is not None and best.meets_bounds
    assert all(v.passed for v in best.verdicts)
    # Independent check of the bounds on the chosen loop's singular values.
    assert np.all(best.loop_sv[w <= 0.5, -1] >= lower[w <= 0.5])
    assert np.all(best.loop_sv[w >= 50.0, 0] <= upper[w >= 50.0])
    i = list(sweep.parameters).index(best.parameter)
    assert i > 0 and not sweep.points[i - 1].meets_bounds


def singular_values_of_target(a, c, ell, w):
    return np.array(
        [
            np.linalg.svd(
                c @ np.linalg.solve(1j * x * np.eye(a.shape[0]) - a, ell), compute_uv=False
            )
            for x in w
        ]
    )


def test_design_ltr_input_on_a_plant_gives_a_runnable_controller():
    from flightval.design.lqg import match_eigenvalues
    from flightval.design.ltr import LoopBounds, design_ltr

    a, b, c = _minimum_phase_plant()
    plant = from_matrices(a, b, c)
    w = np.logspace(-2, 3, 120)
    d = design_ltr(
        plant,
        "input",
        np.logspace(0, -4, 9),
        Q=np.eye(4),
        R=np.eye(2),
        bounds=LoopBounds(w, max_error=0.02),
    )
    assert d.stable and d.choice["sweep"]["errors"][d.choice["sweep"]["chosen"]] <= 0.02
    ctrl = d.controller
    # Close the LinearController around the plant directly: u = C_c x_c + D_c y.
    acl = np.block([[a + b @ ctrl.D @ c, b @ ctrl.C], [ctrl.B @ c, ctrl.A]])
    assert match_eigenvalues(np.linalg.eigvals(acl), d.poles) < 1e-8
    with pytest.raises(InputError, match="allowed: input, output"):
        design_ltr(plant, "middle", [1.0], Q=np.eye(4), R=np.eye(2))


def test_washout_blocks_dc_and_passes_high_frequency():
    # First-order plant 1/(s+1) with a washout s/(s + 1/tau) on its output: the series
    # transfer is s / ((s + 1)(s + 1/tau)), evaluated directly.
    tau = 2.0
    p = from_matrices([[-1.0]], [[1.0]], [[1.0]], units={"y1": "rad"}).with_washout("y1", tau)
    p = p.with_outputs(["y1_washout"])
    assert p.states == ("x1", "y1_washout_state")
    for s in (0.0, 0.5j, 3.0j, 50.0j):
        g = (p.C @ np.linalg.solve(s * np.eye(2) - p.A, p.B) + p.D)[0, 0]
        assert g == pytest.approx(s / ((s + 1) * (s + 1 / tau)), abs=1e-12)
