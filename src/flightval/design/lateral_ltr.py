"""The lateral turn coordinator recipe: LQG/LTR recovered at the plant input.

Bank-angle tracking with sideslip held at zero: lateral airframe, aileron and rudder actuators
(commanded directly), integrators on the φ and β errors; the LQR loop at the actuators is
recovered by a Kalman filter and the recovery parameter is chosen by the stability margins at
the plant input and output (``flightval.requirements.margins``). Registered in
:mod:`flightval.design.recipes`.
"""

from __future__ import annotations

import warnings

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS
from flightval.design.compensator import (
    design_closed_loop,
    observer_controller,
    observer_feedback,
)
from flightval.design.lqr import lqr
from flightval.design.ltr import (
    LoopBounds,
    RecoveryLimitedWarning,
    ltr_input,
)
from flightval.design.plant import from_linearization
from flightval.design.result import Design
from flightval.errors import CheckFailed, InputError
from flightval.lti import loop_transfer
from flightval.requirements.margins import margin_requirements
from flightval.serialize import to_jsonable

__all__ = ["LATERAL_Q_WEIGHTS", "LATERAL_R_WEIGHTS", "lateral_ltr", "lateral_plant"]


def lateral_plant(lin, *, actuator_rps: float = ACTUATOR_POLE_RPS):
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
    actuator_rps: float = ACTUATOR_POLE_RPS,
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

    def accept(k, ell):
        g_phys, neg_k = loop_transfer(plant.physical, observer_controller(plant, k, ell), "output")
        return _margins_met(g_phys, neg_k, plant, requirements, disk_margin_alpha)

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
            to_jsonable(sweep),
        )
    k, ell = sweep.best.K, sweep.best.L
    return Design(
        name="lateral_ltr",
        method="lqg-ltr-input",
        plant=plant,
        gains={"K": k, "L": ell},
        controller=observer_controller(plant, k, ell, name="lateral turn coordinator, LQG/LTR"),
        closed_loop=design_closed_loop(plant, observer_feedback(plant, k, ell)),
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
            "sweep": to_jsonable(sweep),
            "target_poles": target.poles,
        },
        notes=tuple(notes),
    )
