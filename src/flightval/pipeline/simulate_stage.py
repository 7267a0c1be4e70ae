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
from flightval.models.session import ModelSession
from flightval.pipeline.aborted import keep_failures
from flightval.pipeline.common import (
    DEG,
    flown_designs,
    gust_parameters,
    point_label,
    requirement_settings,
    scenario_commands,
    sim_controller,
)
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import PointRun, SimRun, SimulateStage
from flightval.requirements.policy import apply_policy
from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable

if TYPE_CHECKING:
    from flightval.simulate.monitor import LimitReport

__all__ = ["log_metadata", "run_estimator_on", "simulate", "transition_verdicts"]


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
    return simulate_jsbsim(
        model,
        p.condition,
        controller,
        cfg,
        commands=commands,
        gust=gust,
        seed=seed,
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
):
    """The calm-air command response at a point: the scenario's commands, no gust, no sensor
    noise; logged beside the gusty runs, replayed for step metrics and judged against the
    ``[requirements]`` limits of every channel commanded by a step."""
    from flightval.flightlog import log_file_name, read_log, write_run_log
    from flightval.replay import analyze_log
    from flightval.requirements.response import command_response_verdicts
    from flightval.simulate.config import SensorSpec

    calm_cfg = replace(cfg, sensors=SensorSpec())
    res = _run_model(model, model_name, p, flown, calm_cfg, commands, None, 0, session)
    path = run_dir / "logs" / log_file_name(sc.name, p.label, model_name, "calm")
    write_run_log(path, dt_s=cfg.dt_s, channels=res.channels(), events=res.events, metadata=meta)
    tracking = analyze_log(read_log(path)).to_dict()["tracking"]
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
        "log": str(path),
        "departed": res.departed,
        **{k: first.get(k) for k in _RESPONSE_KEYS},
        "channels": {m["channel"]: {k: m.get(k) for k in _RESPONSE_KEYS} for m in tracking},
        "verdicts": verdicts,
    }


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
    from flightval.flightlog import log_file_name, read_log, write_run_log
    from flightval.replay import analyze_log
    from flightval.simulate.config import SensorSpec, SimConfig
    from flightval.simulate.runner import make_gust

    sim = sc.config.simulation
    if not sim.enabled:
        return SimulateStage()
    if sim.transition:
        return _transition_flights(sc, points, designs, run_dir, prog, session)
    chosen = list(sim.points) or [p.index for p in points if not p.refinement]
    noise = {"alpha": 0.1 * DEG, "q": 0.05 * DEG, "nz": 0.01} if sim.sensor_noise else {}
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
            cfg = SimConfig(
                duration_s=sim.duration_s,
                dt_s=1.0 / sim.controller_rate_hz,
                sensors=SensorSpec(
                    noise_std={k: v for k, v in noise.items() if k in ctrl.measurements}
                ),
            )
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
                )
            res = _run_model(
                models[model_name], model_name, p, flown, cfg, commands, gust, seed, session
            )
            path = run_dir / "logs" / log_file_name(sc.name, p.label, model_name, seed)
            origin = sc.config.output.geodetic_origin
            write_run_log(
                path,
                dt_s=cfg.dt_s,
                channels=res.channels(),
                events=res.events,
                metadata=meta,
                geodetic_origin=cast("tuple[float, float, float]", origin) if origin else None,
            )
            metrics = analyze_log(read_log(path)).to_dict()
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
                    str(path),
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


#: Unit of each command channel's signal (tracking errors are in it).
_CHANNEL_UNITS = {"vt": "ft/s", "alt": "ft", "gamma": "rad", "q": "rad/s", "phi": "rad",
                  "beta": "rad", "nz": "g", "alpha": "rad"}  # fmt: skip
#: Sample spacing of the flown path kept in results.json [s].
_PATH_STEP_S = 0.5


def transition_verdicts(
    report: LimitReport, changes: Mapping[str, float], sc: Scenario
) -> list[RequirementVerdict]:
    """The verdicts of a transition flight's limits (group 'transition', docs/requirements.md),
    each naming the ``[simulation.limits]`` key it checks.

    Parameters
    ----------
    report : the flight's ``flightval.simulate.monitor.LimitReport``
    changes : commanded change per channel, the sum of the absolute amplitudes of its
        commands [signal units]; channels with a change get tracking verdicts
    sc : the scenario (``[simulation.limits]``)
    """
    lim = sc.config.simulation.limits
    dur = report.duration_s
    flown = report.departure_time_s if report.departed else dur
    out = [
        judge(
            "transition_departure_s",
            float(flown if flown is not None else 0.0),
            dur,
            ">=",
            "s",
            "transition flight: flown without departure (data range, ground, Mach, lowest "
            "speed) for the whole run >= duration_s"
            + (f"; departed: {report.departure_reason}" if report.departed else ""),
            "simulation.duration_s (flightval.simulate.config.DepartureLimits)",
        ),
        judge(
            "transition_alpha_max_deg",
            math.degrees(report.alpha_max_rad),
            lim.alpha_max_deg,
            "<=",
            "deg",
            "transition flight: highest angle of attack <= the limit",
            "simulation.limits.alpha_max_deg",
        ),
        judge(
            "transition_alpha_min_deg",
            math.degrees(report.alpha_min_rad),
            lim.alpha_min_deg,
            ">=",
            "deg",
            "transition flight: lowest angle of attack >= the limit",
            "simulation.limits.alpha_min_deg",
        ),
        judge(
            "transition_nz_max_g",
            report.nz_max_g,
            lim.nz_max_g,
            "<=",
            "g",
            "transition flight: highest load factor <= the limit",
            "simulation.limits.nz_max_g",
        ),
        judge(
            "transition_nz_min_g",
            report.nz_min_g,
            lim.nz_min_g,
            ">=",
            "g",
            "transition flight: lowest load factor >= the limit",
            "simulation.limits.nz_min_g",
        ),
    ]
    sat = [
        *((f"position_saturation_s_{k}", v, f"{k} at its position limit")
          for k, v in report.position_saturation_s.items()),
        *((f"rate_saturation_s_{k}", v, f"{k} moving at its rate limit")
          for k, v in report.rate_saturation_s.items()),
        ("throttle_saturation_s", report.throttle_saturation_s, "throttle command at 0 or 1"),
    ]  # fmt: skip
    out += [
        judge(
            f"transition_{name}",
            value,
            lim.saturation_max_s,
            "<=",
            "s",
            f"transition flight: time with the {what} <= the time allowed",
            "simulation.limits.saturation_max_s",
        )
        for name, value, what in sat
    ]
    for t in report.tracking:
        change = changes.get(t.channel, 0.0)
        if change <= 0.0:
            continue
        unit = _CHANNEL_UNITS.get(t.channel, "")
        for stat, value, frac, key in (
            ("max", t.max_abs, lim.tracking_max_fraction, "tracking_max_fraction"),
            ("rms", t.rms, lim.tracking_rms_fraction, "tracking_rms_fraction"),
        ):
            out.append(
                judge(
                    f"transition_tracking_{stat}_{t.channel}",
                    value,
                    frac * change,
                    "<=",
                    unit,
                    f"transition flight: {'max |r - y|' if stat == 'max' else 'RMS of r - y'} "
                    f"of {t.channel} <= {frac:g} x its commanded change {change:g} {unit}",
                    f"simulation.limits.{key}",
                    details={"fraction": frac, "change": change},
                )
            )
    return out


#: Topic of the rate feed-forward references of a transition flight's log ('alt_rate' [ft/s],
#: 'vt_rate' [ft/s^2]: the derivatives of the commands, no response of their own).
TOPIC_REFERENCE_RATE = "/reference/rate"


def _transition_channels(res) -> dict[str, dict[str, np.ndarray]]:
    """The log channels of a transition flight: the run's (``SimResult.channels``) with the
    flight-path angle gamma = theta - alpha [rad] (wings level, as
    ``flightval.simulate.monitor.response`` takes it) in /aircraft/outputs, the response of a
    'gamma' reference, and the rate feed-forward references on :data:`TOPIC_REFERENCE_RATE`
    instead of /reference (every /reference field has a response the replay tracks)."""
    from flightval.simulate.commands import RATE_SUFFIX
    from flightval.simulate.monitor import response

    ch = {k: dict(v) for k, v in res.channels().items()}
    ref = ch.get("/reference", {})
    rates = {k: ref.pop(k) for k in list(ref) if k.endswith(RATE_SUFFIX)}
    if rates:
        ch[TOPIC_REFERENCE_RATE] = rates
    if "gamma" in ref:
        ch["/aircraft/outputs"]["gamma"] = np.asarray(response(res, "gamma"), float)
    return ch


def _transition_flights(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Any],
    run_dir: Path,
    prog: RunProgress,
    session: ModelSession,
) -> SimulateStage:
    """A transition flight across the envelope on every model and seed (``[simulation]``
    start_vt_fps > 0): trimmed at the start condition on each model, the gain schedule of the
    run's points and designs flown (``_sim_schedule``, with the outer loops of
    ``[simulation.autopilot]`` composed at each node), JSBSim's stations per
    ``jsbsim_node_trims``, in the run's gusts (the Dryden filter at ``gust_vt_fps`` /
    ``gust_alt_ft``, else at the start), logged to MCAP and replayed like every run, its
    limits monitored (``flightval.simulate.monitor.monitor_run``) and judged
    (:func:`transition_verdicts`). The calm-air and gust-only runs of the points are not flown
    (the commands are the transition's, the points are the schedule's nodes)."""
    from flightval.flightlog import log_file_name, read_log, write_run_log
    from flightval.replay import analyze_log
    from flightval.simulate.config import SensorSpec, SimConfig
    from flightval.simulate.monitor import FlightLimits, monitor_run
    from flightval.simulate.runner import make_gust, simulate_casadi, simulate_jsbsim
    from flightval.trim import FlightCondition

    cfg_sc = sc.config
    sim = cfg_sc.simulation
    cond = FlightCondition(
        sim.start_vt_fps, sim.start_alt_ft, cfg_sc.aircraft.xcg, cfg_sc.envelope.gamma_deg * DEG
    )
    label = f"transition_from_{point_label(cond.vt_fps, cond.alt_ft)}"
    runs: list[SimRun] = []
    failures: list[str] = []
    step = prog.stage("transition flight + log", len(sim.models) * len(sim.seeds))
    near = [p for p in points if p.trimmed and not p.refinement]
    if not near:
        return SimulateStage((), (f"transition flight {label}: no trimmed point",))
    pi = min(
        near,
        key=lambda p: (
            abs(p.condition.vt_fps - cond.vt_fps) / 100.0
            + abs(p.condition.alt_ft - cond.alt_ft) / 10000.0
        ),
    ).index
    try:
        schedule = _sim_schedule(sc, points, designs, pi, outer=True)
    except (ValueError, KeyError, InputError) as exc:
        return SimulateStage((), (f"transition flight {label}: no controller schedule ({exc})",))
    if schedule is None:
        return SimulateStage(
            (), (f"transition flight {label}: no controller schedule (a grid node not designed)",)
        )
    commands = scenario_commands(sc)
    changes: dict[str, float] = {}  # commanded change per channel (amplitudes)
    for c in sim.command:
        if c.kind != "none" and c.amplitude != 0.0:
            changes[c.channel] = changes.get(c.channel, 0.0) + abs(c.amplitude)
    lim = sim.limits
    limits = FlightLimits(
        lim.alpha_min_deg * DEG, lim.alpha_max_deg * DEG, lim.nz_min_g, lim.nz_max_g
    )
    noise = {"alpha": 0.1 * DEG, "q": 0.05 * DEG, "nz": 0.01} if sim.sensor_noise else {}
    ctrl0 = schedule.controllers[0]
    cfg = SimConfig(
        duration_s=sim.duration_s,
        dt_s=1.0 / sim.controller_rate_hz,
        sensors=SensorSpec(noise_std={k: v for k, v in noise.items() if k in ctrl0.measurements}),
    )
    gust_vt, gust_alt = (
        (sim.gust_vt_fps, sim.gust_alt_ft) if sim.gust_vt_fps > 0 else (cond.vt_fps, cond.alt_ft)
    )
    params = gust_parameters(sim, gust_alt)
    settings = requirement_settings(sc)
    start_ctrl = schedule.controller_at(cond.vt_fps, cond.alt_ft, cfg.dt_s)
    # JSBSim's own node trims: those of the trim stage when every node has one (each trim
    # computed once per run), else trimmed by the run ('own')
    by_node = {(p.condition.vt_fps, p.condition.alt_ft): p for p in points}
    node_trims: Any = sim.jsbsim_node_trims
    if node_trims == "own":
        known = [
            by_node[(v, a)].trims.get("jsbsim") if (v, a) in by_node else None
            for v in schedule.vt_grid_fps
            for a in schedule.alt_grid_ft
        ]
        if all(t is not None and t.converged for t in known):
            node_trims = tuple(known)
    with keep_failures(failures):
        for model_name in sim.models:
            model = _sim_model(sc, model_name, cfg, session)
            trim = session.trim(model, cond, (model_name, str(cfg_sc.aircraft.name)))
            if not trim.converged:
                failures.append(
                    f"transition flight {model_name} at {label}: cannot trim: {trim.message}"
                )
                for _ in sim.seeds:
                    step()
                continue
            start = PointRun(-1, label, cond, {model_name: trim}, {})
            for seed in sim.seeds:
                gust = (
                    make_gust(gust_vt, gust_alt, cfg, seed, params=params)
                    if params is not None
                    else None
                )
                if model_name == "casadi":
                    res = simulate_casadi(
                        model,
                        trim,
                        schedule,
                        cfg,
                        commands=commands,
                        gust=gust,
                        seed=seed,
                        session=session,
                    )
                else:
                    res = simulate_jsbsim(
                        model,
                        cond,
                        schedule,
                        cfg,
                        commands=commands,
                        gust=gust,
                        seed=seed,
                        trim=trim,
                        session=session,
                        node_trims=node_trims,
                    )
                meta = log_metadata(sc, start, model_name, seed, cfg.dt_s, start_ctrl, ())
                path = run_dir / "logs" / log_file_name(sc.name, label, model_name, seed)
                origin = cfg_sc.output.geodetic_origin
                write_run_log(
                    path,
                    dt_s=cfg.dt_s,
                    channels=_transition_channels(res),
                    events=res.events,
                    metadata=meta,
                    geodetic_origin=cast("tuple[float, float, float]", origin) if origin else None,
                )
                metrics = analyze_log(read_log(path)).to_dict()
                report = monitor_run(res, tuple(changes), limits, cfg.actuators)
                verdicts = [
                    apply_policy(v.at(point=label, model=model_name), settings)
                    for v in transition_verdicts(report, changes, sc)
                ]
                every = max(1, round(_PATH_STEP_S / cfg.dt_s))
                flown_path = {
                    "t_s": res.t_s[::every],
                    "vt_fps": res.signal("vt")[::every],
                    "alt_ft": res.signal("alt")[::every],
                }
                if res.departed:
                    failures.append(
                        f"transition flight {model_name} from {label} seed {seed}: departed at "
                        f"{res.departure_time_s:.2f} s ({res.departure_reason})"
                    )
                runs.append(
                    SimRun(
                        label,
                        model_name,
                        seed,
                        str(path),
                        res.departed,
                        res.departure_reason,
                        metrics,
                        None,
                        None,
                        res.wall_time_s,
                        limits={
                            **to_jsonable(report),
                            "within_limits": report.within_limits,
                            "start": cond.to_dict(),
                            "changes": changes,
                            "path": to_jsonable(flown_path),
                        },
                        limit_verdicts=tuple(verdicts),
                    )
                )
                step()
    return SimulateStage(tuple(runs), tuple(failures))
