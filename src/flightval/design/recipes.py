"""F-16 design recipes, each runnable at any envelope point from a ``Linearization``.

* ``pitch_rate_cas``: pitch-rate command augmentation by LQ output feedback (Stevens & Lewis,
  *Aircraft Control and Simulation*, sec. 5.5, the F-16 pitch-rate tracker): states α, q,
  elevator actuator, filtered α, integral of the pitch-rate error; y = [α_F deg, q deg/s, ε];
  u = -K y with K = [k_α, k_q, k_I].
* ``lateral_ltr``: bank-angle tracking with sideslip held at zero; lateral airframe, aileron and
  rudder actuators (commanded directly), integrators on φ and β errors; LQG/LTR with recovery
  at the plant input (target loop from the LQR), the recovery parameter chosen for the
  stability margins at the plant input and output.
* ``aoa_estimator``: Kalman filter for α and the vertical gust from nz and q, with the Dryden
  vertical-gust shaping filter in the state (and the horizontal gust and an nz bias; α̂ is the
  inertial α of the model state, the air-relative α is an extra output).

Every recipe returns a ``Design`` whose controller takes the measured outputs by their
``Linearization`` names (convention units, deviations from trim) and references, and outputs
surface commands in deg; the actuators are not in the controller.
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.conventions import DEG2RAD
from flightval.design.compensator import (
    observer_closed_loop,
    observer_controller,
    static_closed_loop,
    static_controller,
)
from flightval.design.controller import LinearController, controller_feedback
from flightval.design.lqr import lqr
from flightval.design.ltr import (
    LoopBounds,
    RecoveryLimitedWarning,
    ltr_input,
)
from flightval.design.observer import kalman
from flightval.design.output_feedback import lq_output_feedback
from flightval.design.plant import dryden_vertical_filter, from_linearization
from flightval.design.result import ClosedLoop, Design
from flightval.errors import CheckFailed, InputError
from flightval.requirements.margins import margin_requirements

__all__ = [
    "RECIPES",
    "RECIPE_COMMANDS",
    "RECIPE_REFERENCES",
    "aoa_estimator",
    "design_recipe",
    "lateral_ltr",
    "pitch_rate_cas",
    "pitch_rate_plant",
    "validate_recipe",
    "validate_scenario_designs",
]


def pitch_rate_plant(lin, *, actuator_rps: float = 20.2, alpha_filter_rps: float = 10.0):
    """The pitch-rate CAS design plant: x = [α, q, δe_act, α_F, ε], y = [α_F, q, ε] (deg)."""
    return (
        from_linearization(lin, ["alpha", "q"], ["elevator"], ["alpha", "q"])
        .with_actuators(pole_rps=actuator_rps)
        .in_degrees(["alpha", "q"])
        .with_filter("alpha", alpha_filter_rps)
        .with_integrator("q")
        .with_outputs(["alpha_filter", "q", "q_error_integral"])
    )


def pitch_rate_cas(
    lin,
    *,
    gains=None,
    Q=None,
    R: float = 2.0,
    time_weight: int = 3,
    step_deg_s: float = 1.0,
    actuator_rps: float = 20.2,
    alpha_filter_rps: float = 10.0,
    K0=None,
) -> Design:
    """Pitch-rate CAS by LQ output feedback (or evaluation of given gains).

    Parameters
    ----------
    lin : Linearization at the envelope point
    gains : (k_alpha, k_q, k_I) to evaluate instead of designing (u = -K y, y in deg, deg/s, deg·s)
    Q : (5, 5) state weight; default the squared pitch-rate error (deg/s)², HᵀH with H = C_q
    R : control weight [1/deg²]
    time_weight : k in the time-weighted index ½∫(t^k x̃ᵀQx̃ + ũᵀRũ)dt

    The defaults (R = 2, k = 3) were chosen against the default requirements
    (docs/requirements.md) over 400-600 ft/s and 0-10 000 ft: the pitch-rate LOES of the
    closed loop then has ωsp 3.7-5.5 rad/s, ζsp 0.92-0.94, CAP 1.3-1.8 g⁻¹s⁻² and τe 0.05 s
    (MIL-F-8785C Category A Level 1, near the middle of the ζ and CAP bands), with a phase
    margin of 57-61° at the elevator and at q. With k = 2 and R = 1 the loop is faster than
    Level 1 allows (CAP 4.0-4.9, Level 2); larger R alone overdamps it (ζsp > 1.3).
    step_deg_s : the step pitch-rate command the index is evaluated for [deg/s]
    K0 : starting gain for the design (default: the Stevens & Lewis gains below)
    """
    plant = pitch_rate_plant(lin, actuator_rps=actuator_rps, alpha_filter_rps=alpha_filter_rps)
    a, b, c = plant.A, plant.B, plant.C
    h = c[[plant.output_index("q")]]
    q = h.T @ h if Q is None else np.asarray(Q, float)
    r_step = np.array([step_deg_s * DEG2RAD])
    params = {
        "Q": q,
        "R": R,
        "time_weight": time_weight,
        "step_deg_s": step_deg_s,
        "actuator_rps": actuator_rps,
        "alpha_filter_rps": alpha_filter_rps,
    }
    if gains is not None:
        k = np.asarray(gains, float).reshape(1, 3)
        method = "fixed-gain"
        choice: dict[str, Any] = {"how": "gains given by the user"}
    else:
        k0 = np.array([[-0.0807, -0.475, 1.361]]) if K0 is None else np.reshape(K0, (1, 3))
        res = lq_output_feedback(
            a, b, c, q, np.atleast_2d(R), K0=k0, Br=plant.Br, r=r_step, time_weight=time_weight
        )
        if not res.converged:
            raise CheckFailed(
                f"pitch_rate_cas: output-feedback iteration did not converge "
                f"(gradient norm {res.grad_norm:.3g})",
                res.to_dict(),
            )
        k = res.K
        method = "lq-output-feedback"
        choice = {
            "how": "LQ output feedback, tracker form, time-weighted",
            "J": res.J,
            "J0": res.J0,
            "K0": res.K0,
            "grad_norm": res.grad_norm,
            "iterations": res.iterations,
        }
    named = {"k_alpha": float(k[0, 0]), "k_q": float(k[0, 1]), "k_I": float(k[0, 2])}
    design = Design(
        name="pitch_rate_cas",
        method=method,
        plant=plant,
        gains={"K": k},
        controller=static_controller(
            plant, k, name="pitch-rate CAS, LQ output feedback", gains=named
        ),
        closed_loop=static_closed_loop(plant, k),
        parameters=params,
        choice=choice,
    )
    return design


def lateral_plant(lin, *, actuator_rps: float = 20.2):
    """x = [β, φ, p, r, δa_act, δr_act, ε_φ, ε_β]; y = [φ, β (deg), ε_φ, ε_β (deg·s)].

    u = [aileron, rudder] actuator commands [deg] directly (no precompensator, so that the
    design's input loop is the loop at the actuators); measured (raw) outputs φ, β [rad]; the
    integrators ε' = r - y of the φ and β errors are software (in the controller) and also
    design outputs, so that the filter of the LTR design knows them exactly.
    """
    return (
        from_linearization(lin, ["beta", "phi", "p", "r"], ["aileron", "rudder"], ["phi", "beta"])
        .with_actuators(pole_rps=actuator_rps)
        .in_degrees(["phi", "beta"])
        .with_integrator("phi")
        .with_integrator("beta")
        .with_outputs(["phi", "beta", "phi_error_integral", "beta_error_integral"])
    )


#: Default LQR weights of ``lateral_ltr``: performance variables (deg, deg·s) and their weights.
LATERAL_Q_WEIGHTS: dict[str, float] = {
    "beta": 10.0,
    "phi_error_integral": 16.0,
    "beta_error_integral": 10.0,
}
#: Default LQR control weights of ``lateral_ltr`` [1/deg²]: aileron, rudder.
LATERAL_R_WEIGHTS: tuple[float, float] = (10.0, 1.0)


def _lateral_lqr_weights(plant, Q, R) -> tuple[np.ndarray, np.ndarray]:
    n, m = plant.A.shape[0], plant.B.shape[1]
    if Q is None:
        q = np.zeros((n, n))
        for name, weight in LATERAL_Q_WEIGHTS.items():
            i = plant.state_index(name)
            scale = 1.0 if name.endswith("_integral") else np.degrees(1.0)  # rad -> deg
            q[i, i] += weight * scale**2
    else:
        q = np.asarray(Q, float)
    r = np.diag(LATERAL_R_WEIGHTS) if R is None else np.asarray(R, float)
    if r.ndim < 2:
        r = np.diag(np.broadcast_to(r, (m,)).astype(float))
    if q.shape != (n, n) or r.shape != (m, m):
        raise InputError(
            f"lateral_ltr: Q is {q.shape}, R is {r.shape}; allowed: Q ({n}, {n}) over the states "
            f"{', '.join(plant.states)}, R ({m}, {m}) or {m} diagonal values"
        )
    return q, r


def _margins_met(g, k, plant, requirements, disk_alpha: float) -> tuple[bool, str, dict]:
    """Whether the loop (plant g, compensator k, u = -K y) meets the margin requirements at the
    plant input and output (``flightval.requirements.margins``, the verdicts the run judges):
    (passed, reason in words, {at: {'disk_alpha', 'channels': [{name, gain and phase
    margins}]}, 'verdicts': [...]})."""
    from flightval.requirements.margins import disk_margin_verdicts, margin_verdicts

    vs = list(margin_verdicts(g, k, plant.commands, plant.raw_outputs, requirements))
    vs += disk_margin_verdicts(g, k, alpha_required=disk_alpha)
    by_name = {v.name: v for v in vs}
    details: dict = {"verdicts": [v.to_dict() for v in vs]}
    for at, names in (("input", plant.commands), ("output", plant.raw_outputs)):
        disk = by_name[f"disk_margin_{at}_gain"]
        details[at] = {
            "disk_alpha": disk.details.get("alpha", 0.0),
            "channels": [
                {
                    "name": nm,
                    "gain_margin_db": by_name[f"margin_gain_{at}_{nm}"].measured,
                    "phase_margin_deg": by_name[f"margin_phase_{at}_{nm}"].measured,
                }
                for nm in names
            ],
        }
    bad = [v for v in vs if not v.passed]
    if bad:
        why = "; ".join(f"{v.name} {v.measured:.3g} {v.unit}" for v in bad)
        return False, f"margins not met: {why}", details
    worst = {
        at: (
            min(c["gain_margin_db"] for c in details[at]["channels"]),
            min(c["phase_margin_deg"] for c in details[at]["channels"]),
            details[at]["disk_alpha"],
        )
        for at in ("input", "output")
    }
    summary = "; ".join(
        f"{at} GM >= {gm:.3g} dB, PM >= {pm:.3g} deg, disk {a:.3g}"
        for at, (gm, pm, a) in worst.items()
    )
    return True, f"margins met: {summary}", details


def lateral_ltr(
    lin,
    *,
    r_f: float = 10.0,
    rhos=None,
    Q=None,
    R=None,
    M0=None,
    omega_rps=None,
    max_error: float = 0.25,
    gain_margin_db: float = 6.0,
    phase_margin_deg: float = 45.0,
    disk_margin_alpha: float = 0.667,
    actuator_rps: float = 20.2,
) -> Design:
    """Lateral turn coordinator by LQG/LTR with recovery at the plant input (the actuators).

    Bank angle φ tracks its reference, sideslip β is held at its reference (zero), with
    integrators on both errors; aileron and rudder commands [deg] go to the 20.2 rad/s
    actuators directly; φ and β are measured (``lateral_plant``).

    1. Target loop: LQR state feedback on the design plant, Q from ``LATERAL_Q_WEIGHTS``
       (β 10/deg², ∫φ error 16/(deg s)², ∫β error 10/(deg s)²), R = diag(10, 1)/deg²
       (aileron, rudder), or the given ``Q``, ``R``. With a diagonal R the state-feedback loop
       K Φ B at the actuators has the LQR guarantee in each channel and for independent
       simultaneous changes: gain [1/2, ∞), phase ±60°.
    2. Recovery (Doyle & Stein): Kalman filter with process noise ρ² M0 + B Bᵀ (M0 = I by
       default) and measurement noise ρ² r_f I on y = [φ, β, ∫φ err, ∫β err]; as ρ → 0 the
       loop at the actuators K(s)G(s) tends to K Φ B. The plant from the two commands to φ, β
       is square and minimum phase (one transmission zero, -63 to -94 1/s over the envelope),
       so recovery is possible.
    3. Choice: ρ swept over ``rhos`` (default 10⁰ … 10⁻⁴, 9 values) from large to small; the
       largest ρ is chosen whose closed loop is stable, whose loop at the actuators is within
       ``max_error`` of K Φ B over ``omega_rps`` (default 0.01-10 rad/s), and whose
       compensator, closed around the physical plant (actuator commands → measured φ, β),
       meets the margin requirements (``flightval.requirements.margins``, the same verdicts
       the run judges) at the plant input and at the output: loop-at-a-time gain
       margins ≥ ``gain_margin_db`` up and down and phase margins ≥ ``phase_margin_deg``, and
       a loop-independent disk margin ≥ ``disk_margin_alpha``. The margins of every ρ
       tested (from the largest down to the one chosen) are in ``choice['sweep']``;
       ``choice['margins']`` holds the chosen one's.

    Why so: the earlier design recovered at the plant OUTPUT behind a dc precompensator,
    which gives the output loops their margins but none at the actuators (aileron loop
    -5…-7.8 dB, 31-45°, full-complex input disk margin 0.09-0.18 at the six envelope points).
    Recovering at the input puts the LQR guarantee at the actuators, and without the
    precompensator the design input is the actuator command itself. Input recovery does not
    guarantee output margins, so they are part of the choice. The sweep (defaults, at each
    of the six points): ρ ≥ 10⁻² recovers poorly (error 0.41-0.77) and the φ output loop has
    41.6-45.2° of phase margin at ρ = 10⁻²; ρ = 10^-2.5 meets every margin but with as little
    as 1° to spare (φ output loop 46.0-49.5°) and is excluded by ``max_error`` (error
    0.27-0.33); ρ = 10⁻³ (error 0.18-0.20) is chosen; ρ = 10⁻⁴ adds a few degrees (input
    58-59°, output 54-57°) but the compensator, which estimates p and r by differentiating φ
    and β, then has σ_max K ≈ 7000 deg/rad above crossover (750 at 10^-2.5, 1600 at 10⁻³) and
    the loop sampled at 100 Hz with ZOH is unstable at 600 ft/s. Hence the largest acceptable
    ρ. Measuring p and r as well (rate gyros) would avoid the differentiation, but the plant
    is then 4x2, the loop-independent
    disk margin at the four outputs falls to about 0.4 (the φ loop broken alone, rate loops
    closed: about 37°), and the square-plant checks (reduced-model and model-form
    multiplicative bounds, schedule check) no longer apply.

    Measured with the defaults (CasADi model, xcg 0.35, level flight at VT 400/500/600 ft/s,
    0 and 10000 ft; ρ = 10⁻³ chosen at all six points): loop-at-a-time gain margins ≥ 18.7 dB
    upward and ≤ -20.1 dB downward (or none) at the actuators, ≥ 18.4 dB / ≤ -44 dB at φ, β;
    phase margins 53.8-64.0° at the actuators (aileron 53.8-54.9°) and 49.5-73.0° at the
    outputs (φ 49.5-52.7°); loop-independent disk margin 0.93-0.97 at the input and
    0.80-0.91 at the output (full-complex: 0.92-0.96 input, 0.54-0.59 output). Closed loop:
    Dutch roll ωd 3.4-4.8 rad/s, ζd 0.42-0.44, ζd ωd 1.4-2.1 rad/s; roll mode τR 0.19-0.32 s;
    no divergent mode (slowest pole -0.69…-0.76 1/s, the β integrator); φ reaches 63 % of a
    step in 0.64-0.89 s with 4-5 % overshoot. On JSBSim's linearisation (aileron power
    ∂ṗ/∂δa 3.7x smaller than the CasADi model's) the aileron loop keeps ≥ 12.5 dB but only
    27-30° of phase margin.

    Parameters
    ----------
    lin : Linearization at the envelope point
    r_f : measurement-noise intensity of the nominal Kalman filter relative to M0 (N = r_f I)
    rhos : recovery parameter values ρ > 0 to try (the largest acceptable one is chosen)
    Q, R : LQR weights (8 x 8 over ``lateral_plant`` states, 2 x 2 or 2 diagonal values)
    M0 : nominal process noise of the filter (8 x 8, default I)
    omega_rps : frequency grid of the recovery error [rad/s]
    max_error : bound on the recovery error max_ω σ(K G - K Φ B)/(1 + σ(K Φ B))
    gain_margin_db, phase_margin_deg, disk_margin_alpha : margin requirements (MIL-F-9490D;
        α = 0.667 is ±6 dB with ±36.9° in all loops at once)
    actuator_rps : first-order actuator pole [rad/s]
    """
    plant = lateral_plant(lin, actuator_rps=actuator_rps)
    a, b, c, d = plant.A, plant.B, plant.C, plant.D
    n, p = a.shape[0], c.shape[0]
    q, r = _lateral_lqr_weights(plant, Q, R)
    m0 = np.eye(n) if M0 is None else np.asarray(M0, float)
    if m0.shape != (n, n):
        raise InputError(f"lateral_ltr: M0 is {m0.shape}; allowed: ({n}, {n})")
    if not r_f > 0:
        raise InputError(f"lateral_ltr: r_f = {r_f!r}; allowed: > 0")
    target = lqr(a, b, q, r)
    rhos = np.logspace(0, -4, 9) if rhos is None else np.asarray(rhos, float)
    w = np.logspace(-2, 1, 100) if omega_rps is None else np.asarray(omega_rps, float)
    requirements = margin_requirements(gain_db=gain_margin_db, phase_deg=phase_margin_deg)
    g_phys = (plant.Ap, plant.Bp, plant.Cp, plant.Dp)

    def accept(k, ell):
        ctrl = observer_controller(plant, k, ell)
        ak, bk, ck, dk = controller_feedback(ctrl.to_dict())
        return _margins_met(g_phys, (ak, bk, -ck, -dk), plant, requirements, disk_margin_alpha)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RecoveryLimitedWarning)
        sweep = ltr_input(
            a,
            b,
            c,
            target.K,
            rhos,
            M0=m0,
            N=r_f * np.eye(p),
            D=d,
            omega_rps=w,
            bounds=LoopBounds(w, max_error=max_error),
            accept=accept,
        )
    notes = [str(x.message) for x in caught]
    if sweep.best is None:
        tried = "; ".join(f"rho={pt.parameter:.3g}: {pt.reason}" for pt in sweep.points)
        raise CheckFailed(
            "lateral_ltr: no recovery parameter meets the bounds and margins; " + tried,
            sweep.to_dict(),
        )
    k, ell = sweep.best.K, sweep.best.L
    return Design(
        name="lateral_ltr",
        method="lqg-ltr-input",
        plant=plant,
        gains={"K": k, "L": ell},
        controller=observer_controller(plant, k, ell, name="lateral turn coordinator, LQG/LTR"),
        closed_loop=observer_closed_loop(plant, k, ell),
        parameters={
            "r_f": r_f,
            "rhos": rhos,
            "Q": q,
            "R": r,
            "M0": m0,
            "max_error": max_error,
            "requirements": {**requirements.to_dict(), "disk_alpha": disk_margin_alpha},
            "actuator_rps": actuator_rps,
        },
        choice={
            "how": (
                "largest rho with a stable loop, recovery error <= max_error and the margin "
                "requirements met at the plant input and output"
            ),
            "rho": sweep.best.parameter,
            "error": sweep.best.error,
            "margins": sweep.best.details,
            "margins_summary": sweep.best.reason,
            "sweep": sweep.to_dict(),
            "target_poles": target.poles,
        },
        notes=tuple(notes),
    )


def _aoa_with_horizontal_gust(plant, sigma_fps: float, scale_ft: float):
    """Replace the wind input 'u_w' by the first-order Dryden filter state 'gust_u' [ft/s].

    H_u(s) = σ_u 2√τ / (1 + τ s), τ = L_u / V (``flightval.turbulence``, MIL-F-8785C), here
    realised with the state equal to u_w itself: x' = -x/τ + (2σ_u/√τ) n, u_w = x, driven by
    the white noise 'u_w_white' of intensity ``turbulence.NOISE_INTENSITY``.
    """
    import dataclasses

    j = plant.noise.index("u_w")
    tau = scale_ft / plant.vt_fps
    n = plant.n_phys
    ap = np.block([[plant.Ap, plant.Gp[:, [j]]], [np.zeros((1, n)), np.array([[-1.0 / tau]])]])
    bp = np.vstack([plant.Bp, np.zeros((1, plant.Bp.shape[1]))])
    cp = np.hstack([plant.Cp, plant.Dgp[:, [j]]])
    gp = np.vstack([plant.Gp, np.zeros((1, plant.Gp.shape[1]))])
    gp[:, j] = 0.0
    gp[n, j] = 2.0 * sigma_fps / np.sqrt(tau)
    dgp = plant.Dgp.copy()
    dgp[:, j] = 0.0
    noise = list(plant.noise)
    noise[j] = "u_w_white"
    units = dict(plant.units, gust_u="ft/s", u_w_white="ft/s per sqrt(rad/s)")
    return dataclasses.replace(
        plant,
        Ap=ap,
        Bp=bp,
        Cp=cp,
        Gp=gp,
        Dgp=dgp,
        noise=tuple(noise),
        phys_states=(*plant.phys_states, "gust_u"),
        units=units,
    )


def _aoa_with_nz_bias(plant):
    """Append a random-walk bias 'nz_bias' [g] on the nz output, driven by 'nz_bias_walk'."""
    import dataclasses

    n, nw = plant.n_phys, plant.Gp.shape[1]
    ap = np.block([[plant.Ap, np.zeros((n, 1))], [np.zeros((1, n + 1))]])
    bp = np.vstack([plant.Bp, np.zeros((1, plant.Bp.shape[1]))])
    cp = np.hstack([plant.Cp, np.zeros((plant.Cp.shape[0], 1))])
    cp[plant.raw_outputs.index("nz"), n] = 1.0
    gp = np.block([[plant.Gp, np.zeros((n, 1))], [np.zeros((1, nw)), np.ones((1, 1))]])
    dgp = np.hstack([plant.Dgp, np.zeros((plant.Dgp.shape[0], 1))])
    units = dict(plant.units, nz_bias="g", nz_bias_walk="g/sqrt(s)")
    return dataclasses.replace(
        plant,
        Ap=ap,
        Bp=bp,
        Cp=cp,
        Gp=gp,
        Dgp=dgp,
        noise=(*plant.noise, "nz_bias_walk"),
        phys_states=(*plant.phys_states, "nz_bias"),
        units=units,
    )


def aoa_plant(
    lin,
    *,
    sigma_fps: float = 10.0,
    scale_ft: float = 1750.0,
    actuator_rps: float = 20.2,
    horizontal_gust: bool = True,
    nz_bias: bool = True,
):
    """The α/gust estimator's model of the aircraft in turbulence.

    x = [α, q, δe_act, gust_w1, gust_w2, gust_u, nz_bias], y = [nz (g), q (rad/s)], noise
    inputs [w_w_white, u_w_white, nz_bias_walk]. α is the inertial angle of attack (the model
    state, docs/architecture.md "Wind"); the air-relative α that the aerodynamics and nz see is
    α - cos(α0) w_w / V + sin(α0) u_w / V. The horizontal gust (same σ and L as the vertical one,
    MIL-F-8785C above 2000 ft) is in the model because its dynamic-pressure effect on nz
    (∂nz/∂u_w ≈ -0.0026 g per ft/s at 502 ft/s, 10000 ft) otherwise reads as α. ``horizontal_gust``
    and ``nz_bias`` drop those states when False.
    """
    wind = ("w_w", "u_w") if horizontal_gust else ("w_w",)
    p = (
        from_linearization(lin, ["alpha", "q"], ["elevator"], ["nz", "q"], wind=wind)
        .with_actuators(pole_rps=actuator_rps)
        .with_vertical_gust(sigma_fps, scale_ft)
    )
    if horizontal_gust:
        p = _aoa_with_horizontal_gust(p, sigma_fps, scale_ft)
    return _aoa_with_nz_bias(p) if nz_bias else p


def aoa_estimator(
    lin,
    *,
    sigma_fps: float = 10.0,
    scale_ft: float = 1750.0,
    nz_noise_g: float = 0.01,
    q_noise_rps: float = 0.001,
    actuator_rps: float = 20.2,
    nz_bias_walk_g: float = 0.03,
    horizontal_gust: bool = True,
) -> Design:
    """Kalman filter for α and the gust from nz [g] and q [rad/s] (Stevens & Lewis sec. 5.8,
    Kalman filtering with coloured process noise: the Dryden shaping filters in the state).

    Parameters
    ----------
    sigma_fps, scale_ft : Dryden σ [ft/s] and scale length L [ft], used for w_w and u_w
    nz_noise_g, q_noise_rps : measurement-noise intensities, R = diag(nz_noise_g², q_noise_rps²)
        [g²/(rad/s), (rad/s)²/(rad/s)] (continuous white noise; per sample std √(R/dt))
    actuator_rps : elevator actuator pole [rad/s], modelled inside the estimator
    nz_bias_walk_g : random-walk intensity of the nz bias state [g/√s] (0: no bias state)
    horizontal_gust : model the u_w gust (first-order Dryden filter) as well

    Returns
    -------
    Design whose controller is the estimator: inputs 'nz' [g], 'q' [rad/s] and the elevator
    command (reference 'elevator' [deg]), deviations from the calm-air trim; outputs
    ``alpha_hat`` [rad] (inertial α, the state α of the models), ``w_w_hat`` [ft/s],
    ``alpha_air_hat`` [rad] (air-relative α, what an α vane would read), ``u_w_hat`` [ft/s]
    and ``nz_bias_hat`` [g] (the last two 0 when their states are dropped).

    Notes
    -----
    The filters are driven by white noise of intensity ``turbulence.NOISE_INTENSITY`` = 1/2
    (the simulator's convention, so that a record has RMS σ); with intensity 1 the model's gust
    would have RMS √2 σ. The nz bias state absorbs a constant offset of the nz deviation (an
    accelerometer bias, or deviations taken from a first sample that already contains a gust):
    without it such an offset is explained as a ramp of the inertial α against a ramp of w_w
    along the nearly unobservable mode (≈ -0.007 1/s), and α̂ drifts by tens of mrad.
    Inertial α is known from nz and q only through α' ≈ q - (g/V) Δnz, so its slow part
    comes from the gust model's prior; the air-relative α is observed directly by nz and is the
    better estimated of the two (``choice``).
    """
    from flightval.turbulence import NOISE_INTENSITY

    plant = aoa_plant(
        lin,
        sigma_fps=sigma_fps,
        scale_ft=scale_ft,
        actuator_rps=actuator_rps,
        horizontal_gust=horizontal_gust,
        nz_bias=nz_bias_walk_g > 0,
    )
    a, bu, c, d = plant.A, plant.B, plant.C, plant.D
    rn = np.diag([nz_noise_g**2, q_noise_rps**2])
    qn = np.diag(
        [nz_bias_walk_g**2 if nm == "nz_bias_walk" else NOISE_INTENSITY for nm in plant.noise]
    )
    kf = kalman(a, c, plant.G, qn, rn)
    ell = kf.L
    n = a.shape[0]
    states = plant.states
    ia = plant.state_index("alpha")
    iw = states.index("gust_w1")
    alpha0, vt = float(lin.trim.x[1]), plant.vt_fps
    cw = np.zeros((5, n))
    cw[0, ia] = 1.0
    cw[1, iw : iw + 2] = dryden_vertical_filter(sigma_fps, scale_ft, vt)[2][0]
    cw[2] = cw[0] - np.cos(alpha0) / vt * cw[1]
    if "gust_u" in states:
        cw[3, states.index("gust_u")] = 1.0
        cw[2] += np.sin(alpha0) / vt * cw[3]
    if "nz_bias" in states:
        cw[4, states.index("nz_bias")] = 1.0
    est = LinearController(
        A=a - ell @ c,
        B=np.hstack([ell, bu - ell @ d]),
        C=cw,
        D=np.zeros((5, 3)),
        measurements=("nz", "q"),
        references=("elevator",),
        commands=("alpha_hat", "w_w_hat", "alpha_air_hat", "u_w_hat", "nz_bias_hat"),
        state_names=tuple(f"{s}_hat" for s in states),
        name="alpha/gust Kalman estimator",
        gains={},
    )
    aerr = a - ell @ c
    cl = ClosedLoop(
        aerr,
        np.zeros((n, 0)),
        np.eye(n),
        np.zeros((n, 0)),
        tuple(f"{s}_error" for s in states),
        (),
        tuple(states),
    )
    rms = np.sqrt(np.einsum("ij,jk,ik->i", cw, kf.P, cw))
    return Design(
        name="aoa_estimator",
        method="kalman-estimator",
        plant=plant,
        gains={"L": ell, "P": kf.P},
        controller=est,
        closed_loop=cl,
        parameters={
            "sigma_fps": sigma_fps,
            "scale_ft": scale_ft,
            "nz_noise_g": nz_noise_g,
            "q_noise_rps": q_noise_rps,
            "actuator_rps": actuator_rps,
            "nz_bias_walk_g": nz_bias_walk_g,
            "horizontal_gust": horizontal_gust,
            "noise_intensity": np.diag(qn),
        },
        choice={
            "how": "steady-state Kalman filter",
            "alpha_rms_error_rad": float(rms[0]),
            "w_w_rms_error_fps": float(rms[1]),
            "alpha_air_rms_error_rad": float(rms[2]),
            "slowest_error_pole": float(np.max(np.linalg.eigvals(aerr).real)),
        },
        notes=("controller is an estimator: outputs are estimates, not actuator commands",),
    )


RECIPES: dict[str, Callable[..., Design]] = {
    "pitch_rate_cas": pitch_rate_cas,
    "lateral_ltr": lateral_ltr,
    "aoa_estimator": aoa_estimator,
}

#: The references each recipe's controller takes (what a simulation may command), checked
#: against the designed controllers by the tests.
RECIPE_REFERENCES: dict[str, tuple[str, ...]] = {
    "pitch_rate_cas": ("q",),
    "lateral_ltr": ("phi", "beta"),
    "aoa_estimator": (),
}
#: The surfaces each recipe's controller commands (two controllers flown together must command
#: different ones), checked against the designed controllers by the tests.
RECIPE_COMMANDS: dict[str, tuple[str, ...]] = {
    "pitch_rate_cas": ("elevator",),
    "lateral_ltr": ("aileron", "rudder"),
    "aoa_estimator": (),
}


@dataclass(frozen=True)
class ParamSpec:
    """What one recipe parameter accepts (checked by ``check_recipe_params`` before any work).

    Attributes
    ----------
    kind : 'float' (a number), 'int' (an integer), 'bool', or 'array' (a number, a list of
        numbers or a list of lists of numbers, read as a float array)
    shape : for 'array', the allowed shapes; ``None`` in a shape is any length >= 1
    min, max : inclusive range of the number or of every array entry
    positive : the number, or every array entry, > 0
    psd : a weight: a square matrix symmetric positive semidefinite, diagonal values >= 0
    pd : a weight: a square matrix symmetric positive definite, diagonal values > 0
    doc : what it is (shown after the allowed values)

    Every number must be finite (no NaN, no inf); a parameter whose recipe default is None
    also accepts None (Python API; TOML has no null).
    """

    kind: str
    shape: tuple[tuple[int | None, ...], ...] = ()
    min: float | None = None
    max: float | None = None
    positive: bool = False
    psd: bool = False
    pd: bool = False
    doc: str = ""


_GAINS3 = ((3,), (1, 3))
#: Every parameter of every recipe (the names are the recipe's keyword parameters, checked by
#: the tests), with what it accepts.
RECIPE_PARAMS: dict[str, dict[str, ParamSpec]] = {
    "pitch_rate_cas": {
        "gains": ParamSpec("array", _GAINS3, doc="(k_alpha, k_q, k_I) evaluated, not designed"),
        "Q": ParamSpec(
            "array", ((5, 5),), psd=True,
            doc="state weight over [alpha, q, elevator actuator, alpha filter, q error integral]",
        ),
        "R": ParamSpec("float", positive=True, doc="control weight [1/deg^2]"),
        "time_weight": ParamSpec("int", min=0, doc="k of the time weight t^k"),
        "step_deg_s": ParamSpec("float", positive=True, doc="step command of the index [deg/s]"),
        "actuator_rps": ParamSpec("float", positive=True, doc="actuator pole [rad/s]"),
        "alpha_filter_rps": ParamSpec("float", positive=True, doc="alpha filter pole [rad/s]"),
        "K0": ParamSpec("array", _GAINS3, doc="starting gain (k_alpha, k_q, k_I) of the design"),
    },
    "lateral_ltr": {
        "r_f": ParamSpec("float", positive=True, doc="measurement-noise intensity of the filter"),
        "rhos": ParamSpec("array", ((None,),), positive=True, doc="recovery parameters to try"),
        "Q": ParamSpec(
            "array", ((8, 8),), psd=True,
            doc="LQR state weight over [beta, phi, p, r, aileron act, rudder act, "
            "phi error integral, beta error integral]",
        ),
        "R": ParamSpec(
            "array", ((2, 2), (2,), ()), pd=True,
            doc="LQR control weight [1/deg^2], aileron and rudder",
        ),
        "M0": ParamSpec("array", ((8, 8),), psd=True, doc="nominal process noise of the filter"),
        "omega_rps": ParamSpec(
            "array", ((None,),), positive=True, doc="frequency grid of the recovery error [rad/s]"
        ),
        "max_error": ParamSpec("float", positive=True, doc="bound on the recovery error"),
        "gain_margin_db": ParamSpec("float", positive=True, doc="required gain margin [dB]"),
        "phase_margin_deg": ParamSpec(
            "float", positive=True, max=180.0, doc="required phase margin [deg]"
        ),
        "disk_margin_alpha": ParamSpec(
            "float", positive=True, max=2.0, doc="required disk margin alpha [-]"
        ),
        "actuator_rps": ParamSpec("float", positive=True, doc="actuator pole [rad/s]"),
    },
    "aoa_estimator": {
        "sigma_fps": ParamSpec("float", min=0.0, doc="Dryden gust intensity [ft/s]"),
        "scale_ft": ParamSpec("float", positive=True, doc="Dryden scale length [ft]"),
        "nz_noise_g": ParamSpec("float", positive=True, doc="nz measurement-noise intensity [g]"),
        "q_noise_rps": ParamSpec(
            "float", positive=True, doc="q measurement-noise intensity [rad/s]"
        ),
        "actuator_rps": ParamSpec("float", positive=True, doc="actuator pole [rad/s]"),
        "nz_bias_walk_g": ParamSpec(
            "float", min=0.0, doc="nz bias random-walk intensity [g/sqrt(s)] (0: no bias state)"
        ),
        "horizontal_gust": ParamSpec("bool", doc="model the horizontal gust too"),
    },
}  # fmt: skip


class RecipeParameterError(InputError):
    """A recipe parameter of the wrong type, shape or value (``param`` names it)."""

    def __init__(self, recipe: str, param: str, problem: str, allowed: str) -> None:
        super().__init__(
            f"design recipe {recipe!r}: parameter {param}: {problem}; allowed: {allowed}"
        )
        self.recipe, self.param, self.problem, self.allowed = recipe, param, problem, allowed


def _shape_text(shape: tuple[int | None, ...]) -> str:
    if shape == ():
        return "a number"
    if len(shape) == 1:
        return (
            "a non-empty list of numbers" if shape[0] is None else f"a list of {shape[0]} numbers"
        )
    n, m = shape
    rows = "one list" if n == 1 else f"{n} lists"
    return f"a {n} x {m} matrix (a list of {rows} of {m} numbers)"


def describe_param(spec: ParamSpec) -> str:
    """The allowed values of a recipe parameter in words."""
    if spec.kind == "array":
        parts = [" or ".join(_shape_text(s) for s in spec.shape)]
    else:
        parts = [{"float": "a number", "int": "an integer", "bool": "true or false"}[spec.kind]]
    if spec.kind in ("float", "array"):
        parts.append("finite")
    if spec.min is not None:
        parts.append(f">= {spec.min:g}")
    if spec.positive:
        parts.append("> 0" if spec.kind != "array" else "every entry > 0")
    if spec.max is not None:
        parts.append(f"<= {spec.max:g}")
    if spec.psd or spec.pd:
        which = "semidefinite" if spec.psd else "definite"
        parts.append(f"a matrix symmetric positive {which}")
        if any(len(s) < 2 for s in spec.shape):
            parts.append(f"numbers: the diagonal, each {'>= 0' if spec.psd else '> 0'}")
    return ", ".join(parts) + (f" ({spec.doc})" if spec.doc else "")


def _short(value: Any) -> str:
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(
        v, (bool, np.bool_)
    )


def _non_numbers(value: Any) -> list:
    """Entries of a (nested) list that are not numbers (bools, strings, tables...)."""
    if isinstance(value, np.ndarray):
        return [] if value.dtype.kind in "iuf" else [value.dtype]
    if isinstance(value, (list, tuple)):
        return [bad for v in value for bad in _non_numbers(v)]
    return [] if _is_number(value) else [value]


def check_param(spec: ParamSpec, value: Any) -> str | None:
    """What is wrong with ``value`` for a parameter of spec ``spec`` (None: nothing)."""
    if spec.kind == "bool":
        if isinstance(value, (bool, np.bool_)):
            return None
        return f"expected true or false, got {_short(value)}"
    if spec.kind == "int":
        if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
            return f"expected an integer, got {_short(value)}"
        arr = np.array(float(value))
    elif spec.kind == "float":
        if not _is_number(value):
            return f"expected a number, got {_short(value)}"
        arr = np.array(float(value))
    else:
        bad = _non_numbers(value)
        if bad:
            return f"expected numbers, got {_short(bad[0])} in {_short(value)}"
        try:
            arr = np.asarray(value, dtype=float)
        except ValueError:
            return f"rows of different lengths in {_short(value)}"
        fits = [
            s
            for s in spec.shape
            if len(s) == arr.ndim
            and all(n is None or n == k for n, k in zip(s, arr.shape, strict=True))
        ]
        if not fits or arr.size == 0:
            return f"shape {arr.shape} given ({_short(value)})"
    if not np.all(np.isfinite(arr)):
        return f"not finite: {_short(value)}"
    entries = "every entry " if spec.kind == "array" else ""
    if spec.min is not None and np.any(arr < spec.min):
        return f"{_short(value)} is below the minimum ({entries}>= {spec.min:g})"
    if spec.max is not None and np.any(arr > spec.max):
        return f"{_short(value)} is above the maximum ({entries}<= {spec.max:g})"
    if spec.positive and not np.all(arr > 0):
        return f"{_short(value)}: {entries}must be > 0" if entries else f"{value!r} must be > 0"
    if (spec.psd or spec.pd) and arr.ndim < 2 and not np.all(arr >= 0 if spec.psd else arr > 0):
        return f"{_short(value)}: diagonal weights must be {'>= 0' if spec.psd else '> 0'}"
    if (spec.psd or spec.pd) and arr.ndim == 2:
        scale = max(1.0, float(np.max(np.abs(arr))))
        if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12 * scale):
            return f"not symmetric: {_short(value)}"
        low = float(np.min(np.linalg.eigvalsh(arr)))
        if spec.psd and low < -1e-10 * scale:
            return f"not positive semidefinite (smallest eigenvalue {low:.3g}): {_short(value)}"
        if spec.pd and not low > 1e-12 * scale:
            return f"not positive definite (smallest eigenvalue {low:.3g}): {_short(value)}"
    return None


def check_recipe_params(name: str, params: Mapping[str, Any]) -> None:
    """Check the type, shape and values of every given parameter of a (known) recipe.

    Raises
    ------
    RecipeParameterError
        For the first parameter in error: its name, what is wrong and what is allowed.
    """
    specs = RECIPE_PARAMS.get(name, {})
    defaults = {
        k: p.default for k, p in inspect.signature(RECIPES[name]).parameters.items()
    } if name in RECIPES else {}  # fmt: skip
    for param, value in params.items():
        spec = specs.get(param)
        if spec is None or (value is None and defaults.get(param) is None):
            continue
        problem = check_param(spec, value)
        if problem:
            raise RecipeParameterError(name, param, problem, describe_param(spec))


def validate_recipe(name: str, params: Mapping[str, Any]) -> None:
    """Raise InputError for an unknown recipe or recipe parameter (before any work starts)."""
    if name not in RECIPES:
        raise InputError(f"design recipe {name!r}: unknown; allowed: {', '.join(RECIPES)}")
    allowed = [p for p in inspect.signature(RECIPES[name]).parameters if p != "lin"]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise InputError(
            f"design recipe {name!r}: unknown parameter(s) {', '.join(unknown)}; "
            f"allowed: {', '.join(allowed)}"
        )
    check_recipe_params(name, params)


def validate_scenario_designs(scenario) -> None:
    """Check every ``[[design]]`` of a loaded scenario before any work starts.

    Raises
    ------
    InputError
        ``FILE:LINE: key 'design[i].recipe'`` (unknown recipe) or ``FILE:LINE: key
        'design[i].params.NAME'`` at the line of the first unknown parameter NAME: what is
        wrong; allowed: ...
    """
    import re

    def param_line(index: int, name: str) -> int | None:
        """Line of parameter ``name`` of the ``index``-th ``[[design]]``: under its
        ``[design.params]`` header, in an inline ``params = {...}``, or ``params.NAME = ...``."""
        key = rf"[\"']?{re.escape(name)}[\"']?\s*="
        entry, in_entry, in_params = -1, False, False
        for lineno, line in enumerate(scenario.text.splitlines(), start=1):
            code = line.split("#", 1)[0].strip()
            header = re.fullmatch(r"(\[\[?)\s*([A-Za-z_\"'][\w\-.\"' ]*?)\s*\]\]?", code)
            if header:
                names = [s.strip().strip("\"'") for s in header.group(2).split(".")]
                if header.group(1) == "[[" and names == ["design"]:
                    entry += 1
                    in_entry, in_params = entry == index, False
                else:
                    in_params = in_entry and names == ["design", "params"]
                    in_entry = in_entry and names[0] == "design"
                continue
            if not in_entry:
                continue
            if in_params and re.match(key, code):
                return lineno
            if not in_params and (
                re.match(r"params\s*\.\s*" + key, code)
                or (re.match(r"params\s*=\s*\{", code) and re.search(r"[{,]\s*" + key, code))
            ):
                return lineno
        return None

    for i, spec in enumerate(scenario["design"]):
        try:
            validate_recipe(spec["recipe"], spec["params"])
        except RecipeParameterError as exc:  # wrong type, shape or value
            raise scenario.error(
                f"design[{i}].params.{exc.param}", exc.problem, exc.allowed
            ) from None
        except InputError as exc:
            problem, _, allowed = str(exc).partition("; allowed: ")
            key, line = f"design[{i}].recipe", None
            if spec["recipe"] in RECIPES:
                known = inspect.signature(RECIPES[spec["recipe"]]).parameters
                unknown = [p for p in spec["params"] if p not in known or p == "lin"]
                if unknown:
                    key = f"design[{i}].params.{unknown[0]}"
                    line = param_line(i, unknown[0])
            if line is None:
                raise scenario.error(key, problem, allowed) from None
            raise InputError(
                f"{scenario.path}:{line}: key '{key}': {problem}; allowed: {allowed}"
            ) from None


def design_recipe(name: str, lin, **params) -> Design:
    """Run a named recipe at the envelope point of ``lin``.

    Raises
    ------
    InputError : unknown recipe name or parameter
    """
    validate_recipe(name, params)
    return RECIPES[name](lin, **params)
