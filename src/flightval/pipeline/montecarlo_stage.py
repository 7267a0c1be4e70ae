"""Stage 6: Monte Carlo runs through an executor (local processes or a Dask scheduler).

The records stream to ``<run folder>/monte_carlo/records.jsonl`` (one line per run as it
completes, ``flightval.simulate.montecarlo.read_records``); results.json keeps the counts, the
statistics per point, model and metric with the probability of exceeding each limit
(:func:`monte_carlo_limits`), the departures and failures, the worst runs and the path of the
records file. Each run's log is ``simulation.monte_carlo_log`` ('summary' by default).

With ``[uncertainty]`` dispersions every run carries its own parameter sample (drawn from its
seed, ``flightval.simulate.mc_records.case_parameters``), the delay line is sized for the
box's longest delay once per sweep (``sweep_config``), and results.json's
``monte_carlo.robustness`` puts the linear parameter-box verdict of each design and point
beside the nonlinear runs over the same dispersions (``flightval.pipeline.robustness``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flightval.models.session import ModelSession
from flightval.pipeline.common import (
    gust_parameters,
    requirement_settings,
    scenario_commands,
    sim_config,
    sim_controller,
)
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import MonteCarloStage, PointRun
from flightval.pipeline.simulate_stage import _sim_schedule, log_metadata
from flightval.requirements.policy import apply_policy
from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.scenario import Scenario
from flightval.simulate.mc_statistics import metric_unit

if TYPE_CHECKING:
    from flightval.simulate.mc_records import MonteCarloCase
    from flightval.simulate.mc_statistics import MetricLimit, MonteCarloStatistics

__all__ = [
    "RECORDS_FILE",
    "monte_carlo",
    "monte_carlo_cases",
    "monte_carlo_limits",
    "scenario_dispersions",
]

#: The records file of a run's Monte Carlo runs, in its run folder.
RECORDS_FILE = "monte_carlo/records.jsonl"
#: Command kinds whose tracking errors are judged (no jump in the reference).
_SMOOTH_COMMANDS = ("ramp", "transition")
#: Failure lines per kind (failed, departed) in the run's failures; the rest are counted.
_MAX_FAILURE_LINES = 20


def monte_carlo_cases(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Any],
    checks: Sequence[Any],
    run_dir: Path,
) -> list[MonteCarloCase]:
    """The Monte Carlo cases of a run: ``simulation.monte_carlo_runs`` per chosen point and
    model, each flying what the deterministic runs fly there.

    Each case carries the trim stage's trim of its model (no trim in the workers), the
    controller flown (the ``ControllerSchedule`` of ``simulate_stage._sim_schedule`` when the
    scenario flies a schedule, else the point's controller), the same settings (controller
    rate, sensor noise), gust parameters and commands; only the seed differs
    (``child_seed(1000 + point index, k)``), and with ``[uncertainty]`` the parameter sample
    drawn from it (``case_parameters``; the settings' delay line sized by ``sweep_config``).
    Each writes its log as ``simulation.monte_carlo_log`` says ('none': no log); the cases of
    a point and model share one set of log metadata records but the "run" record.
    """
    from flightval.flightlog import log_file_name, run_metadata
    from flightval.simulate.mc_records import MonteCarloCase, case_parameters, sweep_config
    from flightval.turbulence import child_seed

    disp, coverage = scenario_dispersions(sc)
    sim = sc.config.simulation
    n = sim.monte_carlo_runs
    log = sim.monte_carlo_log
    chosen = list(sim.points) or [p.index for p in points if not p.refinement]
    commands_all = scenario_commands(sc)
    cases: list[MonteCarloCase] = []
    for pi in chosen:
        p = points[pi]
        if not p.trimmed:
            continue
        ctrl = sim_controller(sc, designs, pi)
        schedule = _sim_schedule(sc, points, designs, pi)
        flown = schedule if schedule is not None else ctrl
        commands = tuple(commands_all)
        cfg = sweep_config(sim_config(sc, ctrl.measurements), disp, coverage)
        params = gust_parameters(sim, p.condition.alt_ft)
        for model_name in sim.models:
            trim = p.trims.get(model_name)
            if trim is None or not trim.converged or model_name not in p.lins:
                continue
            shared = log_metadata(sc, p, model_name, "mc0", cfg.dt_s, ctrl, checks)
            for k in range(n):
                seed = child_seed(1000 + pi, k)
                name = log_file_name(sc.name, f"{p.label}-montecarlo", model_name, k)
                meta = dict(shared)
                meta["run"] = run_metadata(
                    scenario=sc.name, point=p.label, model=model_name, seed=f"mc{k}", dt_s=cfg.dt_s
                )
                cases.append(
                    MonteCarloCase(
                        f"{p.label}-{model_name}-mc{k}",
                        p.condition,
                        flown,
                        seed,
                        model=model_name,
                        turbulence=params,
                        commands=commands,
                        config=cfg,
                        log_path=None
                        if log == "none"
                        else str(run_dir / "logs" / "montecarlo" / name),
                        log_metadata=meta if log != "none" else {},
                        trim=trim,
                        aircraft=str(sc.config.aircraft.name),
                        point=p.label,
                        log_mode="full" if log == "full" else "summary",
                        parameters=case_parameters(disp, seed, coverage),
                    )
                )
    return cases


def scenario_dispersions(sc: Scenario) -> tuple[tuple[Any, ...], float]:
    """(the ``[uncertainty]`` dispersions, ``coverage_sigma`` [σ]); no dispersions without
    the section's parameters."""
    unc = getattr(sc.config, "uncertainty", None)
    if unc is None or not getattr(unc, "parameter", ()):
        return (), 3.0
    from flightval.uncertainty.dispersions import dispersions

    return dispersions(unc), float(unc.coverage_sigma)


def monte_carlo_limits(sc: Scenario) -> list[MetricLimit]:
    """The requirement limits on the Monte Carlo runs' metrics
    (``flightval.simulate.mc_worker.run_metrics``), each naming its scenario key.

    ``[simulation.limits]`` (as a transition flight is judged): alpha and nz extremes, time at
    a surface position or rate limit and of the throttle at 0 or 1, and per channel commanded
    by a ramp or transition the max and RMS tracking error (fraction x the channel's commanded
    change, the sum of its absolute amplitudes; a step, doublet or bank-to-bank jumps, which no
    response follows at once: its tracking errors are in the statistics, without a limit).
    When the runs fly no command (gust only, as the deterministic gust-response run): the
    ``[requirements]`` gust RMS limits that are set (> 0) and the surface peaks against the
    fractions of actuator travel and rate.
    """
    from flightval.simulate.config import SURFACES, ActuatorSpec
    from flightval.simulate.mc_statistics import MetricLimit
    from flightval.simulate.result import field_name

    sim = sc.config.simulation
    lim = sim.limits
    src = "simulation.limits."
    out = [
        MetricLimit("alpha_max_deg", "alpha_max_deg", lim.alpha_max_deg, "<=", "deg",
                    src + "alpha_max_deg"),
        MetricLimit("alpha_min_deg", "alpha_min_deg", lim.alpha_min_deg, ">=", "deg",
                    src + "alpha_min_deg"),
        MetricLimit("nz_max_g", "nz_max_g", lim.nz_max_g, "<=", "g", src + "nz_max_g"),
        MetricLimit("nz_min_g", "nz_min_g", lim.nz_min_g, ">=", "g", src + "nz_min_g"),
    ]  # fmt: skip
    sat = [f"{kind}_saturation_{s}_s" for s in SURFACES for kind in ("position", "rate")]
    out += [
        MetricLimit(m, m, lim.saturation_max_s, "<=", "s", src + "saturation_max_s")
        for m in (*sat, "throttle_saturation_s")
    ]
    changes: dict[str, float] = {}  # of the commands a response can follow (no jump)
    for c in sim.command:
        if c.kind in _SMOOTH_COMMANDS and c.amplitude != 0.0:
            changes[c.channel] = changes.get(c.channel, 0.0) + abs(c.amplitude)
    for ch, change in changes.items():
        f = field_name(ch)
        for stat, frac, key in (
            ("max", lim.tracking_max_fraction, "tracking_max_fraction"),
            ("rms", lim.tracking_rms_fraction, "tracking_rms_fraction"),
        ):
            m = f"tracking_{stat}_{f}"
            out.append(MetricLimit(m, m, frac * change, "<=", metric_unit(m), src + key))
    if any(c.kind != "none" and c.amplitude != 0.0 for c in sim.command):
        return out
    req = requirement_settings(sc)
    for m, value, unit, key in (
        ("rms_alpha_rad", req.gust_rms_alpha_max_rad, "rad", "gust_rms_alpha_max_rad"),
        ("rms_q_rps", req.gust_rms_q_max_rps, "rad/s", "gust_rms_q_max_rps"),
        ("rms_nz_g", req.gust_rms_nz_max_g, "g", "gust_rms_nz_max_g"),
    ):
        if value > 0:
            out.append(MetricLimit(m, f"gust_{m}", value, "<=", unit, f"requirements.{key}"))
    act = ActuatorSpec()
    for i, s in enumerate(SURFACES):
        out.append(
            MetricLimit(f"{s}_peak_deg", f"surface_position_{s}_deg",
                        act.limits_deg[i] * req.surface_position_max_frac, "<=", "deg",
                        "requirements.surface_position_max_frac")
        )  # fmt: skip
        out.append(
            MetricLimit(f"{s}_peak_rate_dps", f"surface_rate_{s}_dps",
                        act.rate_limits_dps[i] * req.surface_rate_max_frac, "<=", "deg/s",
                        "requirements.surface_rate_max_frac")
        )  # fmt: skip
    return out


def _failure_lines(stats: MonteCarloStatistics) -> list[str]:
    """The run's failure lines: failed Monte Carlo runs, then departed ones (the first
    ``_MAX_FAILURE_LINES`` of each by case index, the rest counted)."""
    failed = [f for g in stats.groups for f in g.failed]
    departed = [d for g in stats.groups for d in g.departures]
    n_failed = sum(g.n_failed for g in stats.groups)
    n_departed = sum(g.departure.k for g in stats.groups)
    out = [f"Monte Carlo run {f['case_id']}: {f['error']}" for f in failed[:_MAX_FAILURE_LINES]]
    if n_failed > len(out):
        out.append(f"Monte Carlo: {n_failed - len(out)} more runs failed (records file)")
    dep = [f"Monte Carlo run {d['case_id']} departed" for d in departed[:_MAX_FAILURE_LINES]]
    if n_departed > len(dep):
        dep.append(f"Monte Carlo: {n_departed - len(dep)} more runs departed (records file)")
    return out + dep


def monte_carlo(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Any],
    checks: Sequence[Any],
    run_dir: Path,
    workers: int,
    scheduler: str | None,
    prog: RunProgress,
    session: ModelSession,
) -> MonteCarloStage:
    """``simulation.monte_carlo_runs`` runs per chosen point and model, each from its own
    seed (``monte_carlo_cases``: what the deterministic runs fly, from the run's trims); the
    records streamed to :data:`RECORDS_FILE` and the statistics accumulated from them
    (limits: :func:`monte_carlo_limits`); ``failures`` names the runs that failed, then those
    that departed. Cases run in this process (``workers`` = 0) use the run's ``session``;
    worker processes have their own.
    """
    from flightval.simulate.montecarlo import run_monte_carlo

    sim = sc.config.simulation
    if not sim.enabled or sim.monte_carlo_runs == 0:
        return MonteCarloStage()
    cases = monte_carlo_cases(sc, points, designs, checks, run_dir)
    where = f"the Dask cluster at {scheduler}" if scheduler else f"{workers} worker(s)"
    prog.say(f"Monte Carlo: {len(cases)} runs on {where}")
    limits = monte_carlo_limits(sc)
    res = run_monte_carlo(
        cases,
        workers=workers,
        scheduler=scheduler,
        progress=prog.enabled,
        session=session,
        records_path=run_dir / RECORDS_FILE,
        limits=limits,
        keep_records=False,
    )
    summary = res.to_dict()
    disp, coverage = scenario_dispersions(sc)
    if disp:  # linear parameter box beside the nonlinear runs of the same dispersions
        from flightval.pipeline.robustness import robustness

        summary["robustness"] = robustness(
            checks, res.records_path, limits, [d.name for d in disp], coverage
        )
    verdicts = exceedance_verdicts(res.statistics, requirement_settings(sc))
    return MonteCarloStage(summary, tuple(_failure_lines(res.statistics)), verdicts)


def exceedance_verdicts(stats: Any, settings: Any) -> tuple[RequirementVerdict, ...]:
    """With ``requirements.monte_carlo_p_exceed_max`` = P > 0, per point and model: the upper
    end of the exact (Clopper–Pearson) 95 % interval of P(departure) and of P(beyond each
    limit) at most P (``monte_carlo_departure``, ``monte_carlo_<limit>``). The upper bound is
    judged, not the estimate k/n: the requirement is met only when the runs show, at 95 %
    confidence, that the probability is below P (k = 0 needs n >= ln(0.025)/ln(1 - P) runs)."""
    p_max = float(settings.monte_carlo_p_exceed_max)
    if p_max <= 0.0:
        return ()
    src = "scenario [requirements].monte_carlo_p_exceed_max; Clopper-Pearson 95 % upper bound"
    out = []
    for g in stats.groups:
        items = [("departure", "a departure", g.departure, src)]
        for ex in g.limits:
            lim = ex.limit
            what = f"a run beyond {lim.metric} {lim.op} {lim.value:g} {lim.unit}"
            items.append((lim.name, what, ex.exceed, f"{src}; limit: {lim.source}"))
        for name, what, prop, source in items:
            v = judge(
                f"monte_carlo_{name}",
                prop.ci95[1],
                p_max,
                "<=",
                "-",
                f"P({what}): upper 95 % bound <= {p_max:g} ({prop.k} of {prop.n} runs)",
                source,
                details={"k": prop.k, "n": prop.n, "p": prop.p, "ci95": list(prop.ci95)},
            )
            out.append(apply_policy(v.at(point=g.point, model=g.model), settings))
    return tuple(out)
