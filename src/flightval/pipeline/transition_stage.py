"""Stage 5 for a flight across the envelope: the scheduled controllers (with the autopilot's
outer loops) flown from a start condition on each model, the limits monitored along the way and
judged (``[simulation.limits]``, group ``transition``), the path kept for the envelope map.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from flightval.errors import InputError
from flightval.models.session import ModelSession
from flightval.pipeline.aborted import keep_failures
from flightval.pipeline.common import (
    DEG,
    gust_parameters,
    point_label,
    requirement_settings,
    scenario_commands,
    sim_config,
)
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import PointRun, SimRun, SimulateStage
from flightval.pipeline.run_logs import write_log
from flightval.pipeline.simulate_stage import _sim_model, _sim_schedule, log_metadata
from flightval.requirements.policy import apply_policy
from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable

if TYPE_CHECKING:
    from flightval.simulate.monitor import LimitReport

__all__ = ["transition_flights", "transition_verdicts"]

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


def transition_flights(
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
    from flightval.flightlog import log_file_name
    from flightval.replay import analyze_log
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
    cfg = sim_config(sc, schedule.controllers[0].measurements)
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
                written, log = write_log(
                    path,
                    sim.log,
                    dt_s=cfg.dt_s,
                    channels=_transition_channels(res),
                    events=res.events,
                    metadata=meta,
                    geodetic_origin=cast("tuple[float, float, float]", origin) if origin else None,
                )
                metrics = analyze_log(log).to_dict()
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
                        written,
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
