"""Stage 5: closed-loop nonlinear simulations on each model, seed and chosen point.

Each run is logged to MCAP with its metadata (``log_metadata``) and replayed for metrics; a
calm-air run per point and model judges the command response, a gust-only run the gust
response and the linear prediction of the gust RMS (``flightval.simulate.linear_check``);
the α/gust estimator, when designed, runs over the signals (``run_estimator_on``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from flightval.design.estimator import Estimator
from flightval.design.result import Design
from flightval.errors import CheckFailed, InputError
from flightval.flightlog.schema import TOPIC_PREDICTION, TOPIC_STATE
from flightval.models.session import ModelSession
from flightval.pipeline.aborted import keep_failures
from flightval.pipeline.common import (
    flown_designs,
    gust_parameters,
    requirement_settings,
    scenario_commands,
    sim_config,
    sim_controller,
)
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import PointRun, SimRun, SimulateStage
from flightval.pipeline.run_logs import write_log
from flightval.requirements.policy import apply_policy
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable

if TYPE_CHECKING:
    pass

__all__ = ["log_metadata", "run_estimator_on", "simulate"]


def _sim_schedule(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Any],
    point_index: int,
    *,
    outer: bool = False,
):
    """The controllers of every grid node as a schedule on (vt, alt), or None.

    The grid is every VT and altitude of the run's points (the envelope and the nodes the
    schedule's refinement added); used when the scenario flies scheduled gains, at least one
    flown design is scheduled and every grid node was designed. The same
    ``flightval.schedule.flown.ControllerSchedule`` law is what the schedule check analysed.
    With ``outer`` (a transition flight), each node's controller with a 'q' reference gets the
    outer loops of ``[simulation.autopilot]`` (``common.outer_loops``), their gains from the
    node's CasADi linearisation: scheduled with the controller, blended by the same law.
    """
    flown = flown_designs(sc)
    cfg = sc.config
    if not cfg.simulation.scheduled or not any(cfg.design[d].scheduled for d in flown):
        return None
    from flightval.schedule.flown import ControllerSchedule

    index = {(p.condition.vt_fps, p.condition.alt_ft): p.index for p in points if p.trimmed}
    vts = sorted({v for v, _ in index})
    alts = sorted({a for _, a in index})
    if len(vts) * len(alts) < 2:
        return None
    if any((v, a) not in index for v in vts for a in alts):
        return None
    order = [index[(v, a)] for v in vts for a in alts]
    if any((di, i) not in designs for di in flown for i in order):
        return None
    return ControllerSchedule(
        tuple(vts),
        tuple(alts),
        tuple(
            sim_controller(
                sc,
                designs,
                point_index,
                i,
                {p.index: p.lins["casadi"] for p in points if p.trimmed} if outer else None,
            )
            for i in order
        ),
        tuple(points[i].trims["casadi"] for i in order),
    )


def _estimator(
    sc: Scenario, designs: Mapping[tuple[int, int], Design], point_index: int
) -> Estimator | None:
    """The estimator designed at a point (the first ``[[design]]`` that is one), or None."""
    for di in range(len(sc.config.design)):
        d = designs.get((di, point_index))
        if d is not None and d.estimator is not None:
            return d.estimator
    return None


def run_estimator_on(estimator: Estimator | Design, res, seed: int) -> dict:
    """Run the α/gust Kalman estimator as sampled software over a nonlinear run's signals.

    Parameters
    ----------
    estimator : the estimator (``Estimator``), or an estimator design carrying one
    res : the nonlinear run (``SimResult``)
    seed : seed of the measurement noise

    Measurements nz [g] and q [rad/s] (deviations from the calm-air trim) get white noise
    of the estimator's assumed intensities (continuous intensities, so the per-sample standard
    deviation is sqrt(R / dt)); the elevator input is the actuator command (the estimator
    models the actuator itself).
    Returns the RMS and peak of α̂ - α [rad] after the first second, and the estimator's
    predicted steady-state RMS of α̂ - α [rad].

    Raises
    ------
    ValueError
        For a design that is not an estimator design.
    """
    est = estimator.estimator if isinstance(estimator, Design) else estimator
    if est is None:
        raise ValueError(f"design {estimator.name!r} carries no estimator")
    if est.measurements != ("nz", "q") or est.known_inputs != ("elevator",):
        raise ValueError(
            f"estimator {est.name!r}: measurements {est.measurements} / known inputs "
            f"{est.known_inputs}; this harness feeds ('nz', 'q') / ('elevator',)"
        )
    ad, bd, cd, dd = est.discretize(res.dt_s)
    rng = np.random.default_rng(seed)
    nz_trim = res.trim_outputs[0] if res.trim_outputs is not None else res.y[0, 0]
    nz = res.y[:, 0] - nz_trim
    q = res.x[:, 7] - res.x[0, 7]
    de = res.u_cmd[:, 1] - res.u_cmd[0, 1]
    std = np.array(est.measurement_noise)
    meas = np.column_stack([nz, q]) + rng.standard_normal((len(nz), 2)) * std / math.sqrt(res.dt_s)
    v = np.column_stack([meas, de])
    xc = np.zeros(ad.shape[0])
    xhat = np.zeros((len(nz), cd.shape[0]))
    for k in range(len(nz)):
        xhat[k] = cd @ xc + dd @ v[k]
        xc = ad @ xc + bd @ v[k]
    alpha_err = xhat[:, est.estimates.index("alpha_hat")] - (res.x[:, 1] - res.x[0, 1])
    skip = round(1.0 / res.dt_s)
    tail = alpha_err[skip:] if len(alpha_err) > skip else alpha_err
    return {
        "alpha_error_rms_rad": float(np.sqrt(np.mean(tail**2))),
        "alpha_error_peak_rad": float(np.max(np.abs(tail))),
        "alpha_rms_rad": float(np.sqrt(np.mean((res.x[skip:, 1] - res.x[0, 1]) ** 2))),
        "predicted_alpha_error_rms_rad": est.predicted_rms("alpha_hat"),
    }


def log_metadata(sc: Scenario, p: PointRun, model_name: str, seed, dt_s: float, ctrl, checks):
    """The MCAP metadata records of one run: run, scenario, trim, linear model, controller,
    the robustness verdicts of its point."""
    from flightval.flightlog import run_metadata

    point_checks = [c.to_dict() for c in checks if c.point == p.label]
    lin = p.lins.get(model_name)
    return {
        "run": run_metadata(
            scenario=sc.name, point=p.label, model=model_name, seed=seed, dt_s=dt_s
        ),
        "scenario": {"toml": sc.text, "validated": sc.to_json()},
        "trim": {"json": json.dumps(to_jsonable(p.trims[model_name].to_dict()))},
        "linear_model": {"json": json.dumps(to_jsonable(lin.to_dict() if lin else None))},
        "controller": {"json": json.dumps(to_jsonable(ctrl.to_dict()))},
        "verdicts": {"json": json.dumps(to_jsonable(point_checks))},
    }


def _sim_model(sc: Scenario, name: str, cfg, session: ModelSession):
    """The model a run flies, built once in the run's session (JSBSim at the run's step)."""
    kw = {"dt_s": cfg.dt_s / cfg.jsbsim_substeps} if name == "jsbsim" else {}
    return session.model(name, sc.config.aircraft.name, **kw)


def _run_model(
    model,
    model_name: str,
    p: PointRun,
    controller,
    cfg,
    commands,
    gust,
    seed,
    session: ModelSession,
):
    """One closed-loop run of a model from its trim at the point (compiled loops reused from
    the run's ``session``)."""
    from flightval.simulate.runner import simulate_casadi, simulate_jsbsim

    if model_name == "casadi":
        return simulate_casadi(
            model,
            p.trims["casadi"],
            controller,
            cfg,
            commands=commands,
            gust=gust,
            seed=seed,
            session=session,
        )
    trim = p.trims.get("jsbsim")
    return simulate_jsbsim(
        model,
        p.condition,
        controller,
        cfg,
        commands=commands,
        gust=gust,
        seed=seed,
        trim=trim if trim is not None and trim.converged else None,
        session=session,
    )


def _linear_consistency(lin, ctrl, params, cfg, res) -> dict:
    """Gust-only RMS of alpha, q, nz: the linear closed loop's steady-state prediction
    (Lyapunov) beside what the nonlinear run measured (after the first 2 s).

    ``lin`` is the linearisation of the model that flew ``res`` at its point (JSBSim's for a
    JSBSim run: its gust inputs are the translational channels that run receives); the
    prediction names the model (``linear_model``) and its gust channels.
    """
    from flightval.simulate.linear_check import linear_gust_rms

    try:
        pred = linear_gust_rms(lin, ctrl, params, cfg)
    except (CheckFailed, InputError, ValueError, np.linalg.LinAlgError) as exc:
        return {"error": str(exc), "linear_model": lin.trim.model}
    t_from = min(2.0, cfg.duration_s / 2)
    measured = {s: float(res.rms_deviation(s, t_from_s=t_from)) for s in pred.rms}
    return {
        "predicted_rms": pred.rms,
        "measured_rms": measured,
        "gust_only": True,
        "linear_model": lin.trim.model,
        "gust_channels": list(pred.gust_channels),
    }


def _calm_response(
    sc: Scenario,
    p,
    model_name: str,
    model,
    flown,
    cfg,
    commands,
    run_dir,
    meta,
    session: ModelSession,
    ctrl,
):
    """The calm-air command response at a point: the scenario's commands, no gust, no sensor
    noise; logged beside the gusty runs with the linear prediction of the same response
    (/prediction/linear: ``ctrl``, the controller flown there, closed around the model's own
    linearisation), replayed for step metrics and judged against the ``[requirements]`` limits
    of every channel commanded by a step."""
    from flightval.flightlog import log_file_name
    from flightval.replay import analyze_log
    from flightval.requirements.response import command_response_verdicts
    from flightval.simulate.config import SensorSpec

    calm_cfg = replace(cfg, sensors=SensorSpec())
    res = _run_model(model, model_name, p, flown, calm_cfg, commands, None, 0, session)
    path = run_dir / "logs" / log_file_name(sc.name, p.label, model_name, "calm")
    channels = res.channels()
    n_samples = len(next(iter(channels[TOPIC_STATE].values())))
    prediction = _linear_prediction(p.lins[model_name], ctrl, calm_cfg, commands, n_samples)
    if prediction:
        channels[TOPIC_PREDICTION] = prediction
    written, log = write_log(
        path, sc.config.simulation.log, dt_s=cfg.dt_s, channels=channels,
        events=res.events, metadata=meta,
    )  # fmt: skip
    tracking = analyze_log(log).to_dict()["tracking"]
    steps = [
        _REFERENCE_FIELDS[c.channel]
        for c in sc.config.simulation.command
        if c.kind == "step" and c.amplitude != 0.0
    ]
    settings = requirement_settings(sc)
    verdicts = [
        apply_policy(v.at(point=p.label, model=model_name), settings)
        for v in command_response_verdicts(tracking, steps, settings)
    ]
    first: dict[str, Any] = next((m for m in tracking if m["channel"] in steps), {})
    return {
        "log": written,
        "departed": res.departed,
        **{k: first.get(k) for k in _RESPONSE_KEYS},
        "channels": {m["channel"]: {k: m.get(k) for k in _RESPONSE_KEYS} for m in tracking},
        "verdicts": verdicts,
    }


def _linear_prediction(lin, ctrl, cfg, commands, n_samples: int) -> dict[str, np.ndarray]:
    """The calm-air response predicted by the linear closed loop, as log fields (absolute
    values, one per logged sample); empty when the linear loop cannot be built."""
    from flightval.simulate.linear_check import linear_command_response

    try:
        pred = linear_command_response(lin, ctrl, cfg, commands)
    except (InputError, ValueError, np.linalg.LinAlgError):
        return {}
    return {
        _PREDICTION_FIELDS[s]: v[:n_samples] for s, v in pred.items() if s in _PREDICTION_FIELDS
    }


#: Linear-prediction signal -> its log field.
_PREDICTION_FIELDS = {"q": "q_rps", "alpha": "alpha_rad", "nz": "nz_g", "beta": "beta_rad",
                      "phi": "phi_rad"}  # fmt: skip
_RESPONSE_KEYS = ("rise_time_s", "overshoot_pct", "settling_time_s", "steady_state_error")
#: Scenario command channel -> the /reference field (and response field) it is logged as.
_REFERENCE_FIELDS = {"q": "q_rps", "phi": "phi_rad", "beta": "beta_rad", "nz": "nz_g",
                     "alpha": "alpha_rad"}  # fmt: skip


def _gust_response(res, cfg, p, model_name: str, sc: Scenario) -> list:
    """Verdicts of a gust-only run: RMS deviations (after the first 2 s) and surface peaks."""
    from flightval.requirements.response import gust_response_verdicts, surface_peaks

    surfaces = ("elevator", "aileron", "rudder")
    t_from = min(2.0, cfg.duration_s / 2)
    rms = {
        "alpha_rad": res.rms_deviation("alpha", t_from),
        "q_rps": res.rms_deviation("q", t_from),
        "nz_g": res.rms_deviation("nz", t_from),
    }
    peaks = surface_peaks(res.t_s, {s: res.surfaces_deg[:, k] for k, s in enumerate(surfaces)})
    limits = dict(zip(surfaces, cfg.actuators.limits_deg, strict=True))
    rates = dict(zip(surfaces, cfg.actuators.rate_limits_dps, strict=True))
    settings = requirement_settings(sc)
    return [
        apply_policy(v.at(point=p.label, model=model_name), settings)
        for v in gust_response_verdicts(rms, peaks, limits, rates, settings)
    ]


def simulate(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Any],
    checks: Sequence[Any],
    run_dir: Path,
    prog: RunProgress,
    session: ModelSession,
) -> SimulateStage:
    """Fly every chosen point on every model and seed (``[simulation]``), log and replay
    each run; ``failures`` names runs without a trim or controller and departures (in run
    order), then departed calm-air runs. Models and compiled loops come from the run's
    ``session``."""
    from flightval.flightlog import log_file_name
    from flightval.replay import analyze_log
    from flightval.simulate.runner import make_gust

    sim = sc.config.simulation
    if not sim.enabled:
        return SimulateStage()
    if sim.transition:
        from flightval.pipeline.transition_stage import transition_flights

        return transition_flights(sc, points, designs, run_dir, prog, session)
    chosen = list(sim.points) or [p.index for p in points if not p.refinement]
    commands = scenario_commands(sc)
    runs: list[SimRun] = []
    failures: list[str] = []
    jobs = [(pi, m, s) for pi in chosen for m in sim.models for s in sim.seeds]
    step = prog.stage("nonlinear simulation + log", len(jobs))
    models: dict[str, Any] = {}
    flown_at: dict[int, Any] = {}  # point index -> the controller or schedule flown there
    calm: dict[tuple[int, str], dict] = {}  # (point, model) -> calm-air command response
    with keep_failures(failures):
        for pi, model_name, seed in jobs:
            p = points[pi]
            if not p.trimmed or model_name not in p.lins:
                failures.append(f"simulation {model_name} at {p.label}: no trim to start from")
                step()
                continue
            try:
                ctrl = sim_controller(sc, designs, pi)
            except (ValueError, KeyError) as exc:
                failures.append(f"simulation at {p.label}: no controller ({exc})")
                step()
                continue
            if pi not in flown_at:
                schedule = _sim_schedule(sc, points, designs, pi)
                flown_at[pi] = schedule if schedule is not None else ctrl
            flown = flown_at[pi]
            cfg = sim_config(sc, ctrl.measurements)
            params = gust_parameters(sim, p.condition.alt_ft)
            gust = (
                make_gust(p.condition.vt_fps, p.condition.alt_ft, cfg, seed, params=params)
                if params is not None
                else None
            )
            if model_name not in models:
                models[model_name] = _sim_model(sc, model_name, cfg, session)
            meta = log_metadata(sc, p, model_name, seed, cfg.dt_s, ctrl, checks)
            if commands and (pi, model_name) not in calm:
                calm[(pi, model_name)] = _calm_response(
                    sc,
                    p,
                    model_name,
                    models[model_name],
                    flown,
                    cfg,
                    commands,
                    run_dir,
                    meta,
                    session,
                    ctrl,
                )
            res = _run_model(
                models[model_name], model_name, p, flown, cfg, commands, gust, seed, session
            )
            path = run_dir / "logs" / log_file_name(sc.name, p.label, model_name, seed)
            origin = sc.config.output.geodetic_origin
            written, log = write_log(
                path,
                sim.log,
                dt_s=cfg.dt_s,
                channels=res.channels(),
                events=res.events,
                metadata=meta,
                geodetic_origin=cast("tuple[float, float, float]", origin) if origin else None,
            )
            metrics = analyze_log(log).to_dict()
            linear = None
            gust_verdicts: list = []
            if params is not None and not res.departed:
                gust_only = res
                if commands:  # the consistency check is on the gust-only response
                    gust_only = _run_model(
                        models[model_name], model_name, p, flown, cfg, (), gust, seed, session
                    )
                linear = _linear_consistency(p.lins[model_name], ctrl, params, cfg, gust_only)
                gust_verdicts = _gust_response(gust_only, cfg, p, model_name, sc)
            est = _estimator(sc, designs, pi)
            est_result = run_estimator_on(est, res, seed) if est is not None else None
            if res.departed:
                failures.append(
                    f"simulation {model_name} at {p.label} seed {seed}: departed at "
                    f"{res.departure_time_s:.2f} s ({res.departure_reason})"
                )
            runs.append(
                SimRun(
                    p.label,
                    model_name,
                    seed,
                    written,
                    res.departed,
                    res.departure_reason,
                    metrics,
                    linear,
                    est_result,
                    res.wall_time_s,
                    command_response=calm.get((pi, model_name)),
                    gust_response=tuple(gust_verdicts),
                )
            )
            step()
        for (pi, calm_model), cr in calm.items():
            if cr["departed"]:
                failures.append(f"calm-air run {calm_model} at {points[pi].label}: departed")
    return SimulateStage(tuple(runs), tuple(failures))
