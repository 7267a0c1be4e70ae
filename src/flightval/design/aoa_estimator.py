"""The α / gust estimator recipe: a Kalman filter for the angle of attack and the vertical
gust from nz and q, with the Dryden shaping filters in the state (Stevens & Lewis sec. 5.8).
Registered in :mod:`flightval.design.recipes`.
"""

from __future__ import annotations

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS, STATE_INDEX
from flightval.design.controller import LinearController
from flightval.design.estimator import Estimator
from flightval.design.observer import kalman
from flightval.design.plant import dryden_vertical_filter, from_linearization
from flightval.design.result import Design
from flightval.lti import LinearSystem

__all__ = ["aoa_estimator", "aoa_plant"]


def _aoa_with_horizontal_gust(plant, sigma_fps: float, scale_ft: float):
    """Replace the wind input 'u_w' by the first-order Dryden filter state 'gust_u' [ft/s].

    H_u(s) = σ_u 2√τ / (1 + τ s), τ = L_u / V (``flightval.turbulence``, MIL-F-8785C), here
    realised with the state equal to u_w itself: x' = -x/τ + (2σ_u/√τ) n, u_w = x, driven by
    the white noise 'u_w_white' of intensity ``turbulence.NOISE_INTENSITY``.
    """
    tau = scale_ft / plant.vt_fps
    return plant.with_wind_filter(
        "u_w", [[-1.0 / tau]], [[2.0 * sigma_fps / np.sqrt(tau)]], [[1.0]], ("gust_u",),
        "u_w_white", {"gust_u": "ft/s", "u_w_white": "ft/s per sqrt(rad/s)"},
    )  # fmt: skip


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
    actuator_rps: float = ACTUATOR_POLE_RPS,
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
    actuator_rps: float = ACTUATOR_POLE_RPS,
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
    Design whose ``estimator`` (:class:`flightval.design.estimator.Estimator`) is the filter:
    inputs 'nz' [g], 'q' [rad/s] and the elevator command 'elevator' [deg], deviations from
    the calm-air trim; estimates ``alpha_hat`` [rad] (inertial α, the state α of the models),
    ``w_w_hat`` [ft/s], ``alpha_air_hat`` [rad] (air-relative α, what an α vane would read),
    ``u_w_hat`` [ft/s] and ``nz_bias_hat`` [g] (the last two 0 when their states are
    dropped). Its ``controller`` is the same filter in controller form (the elevator as the
    reference 'elevator', the estimates as commands): it commands no plant input.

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
    alpha0, vt = float(lin.trim.x[STATE_INDEX["alpha"]]), plant.vt_fps
    cw = np.zeros((5, n))
    cw[0, ia] = 1.0
    cw[1, iw : iw + 2] = dryden_vertical_filter(sigma_fps, scale_ft, vt)[2][0]
    cw[2] = cw[0] - np.cos(alpha0) / vt * cw[1]
    if "gust_u" in states:
        cw[3, states.index("gust_u")] = 1.0
        cw[2] += np.sin(alpha0) / vt * cw[3]
    if "nz_bias" in states:
        cw[4, states.index("nz_bias")] = 1.0
    estimates = ("alpha_hat", "w_w_hat", "alpha_air_hat", "u_w_hat", "nz_bias_hat")
    hat_states = tuple(f"{s}_hat" for s in states)
    aerr = a - ell @ c
    rms = np.sqrt(np.einsum("ij,jk,ik->i", cw, kf.P, cw))
    estimator = Estimator(
        system=LinearSystem(
            aerr,
            np.hstack([ell, bu - ell @ d]),
            cw,
            np.zeros((5, 3)),
            hat_states,
            ("nz", "q", "elevator"),
            estimates,
        ),
        measurements=("nz", "q"),
        known_inputs=("elevator",),
        measurement_noise=(float(nz_noise_g), float(q_noise_rps)),
        process_noise=tuple(float(v) for v in np.diag(qn)),
        predicted_error_rms=tuple(float(v) for v in rms),
        name="alpha/gust Kalman estimator",
    )
    # The same filter in controller form (its "commands" are the estimates, its reference the
    # known elevator input): ``Design.controller`` of an estimator design, flown by no stage.
    est = LinearController(
        A=estimator.system.A,
        B=estimator.system.B,
        C=estimator.system.C,
        D=estimator.system.D,
        measurements=estimator.measurements,
        references=estimator.known_inputs,
        commands=estimates,
        state_names=hat_states,
        name=estimator.name,
        gains={},
    )
    cl = LinearSystem(
        aerr,
        np.zeros((n, 0)),
        np.eye(n),
        np.zeros((n, 0)),
        tuple(f"{s}_error" for s in states),
        (),
        tuple(states),
    )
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
        estimator=estimator,
    )
