"""The main job: everything a scenario asks for, in the order of the chain.

``run_scenario`` takes a validated :class:`flightval.scenario.Scenario` and runs

1. trim and linearise every envelope point on every model asked for (points that cannot be
   trimmed are reported and left out);
2. design every ``[[design]]`` recipe at every trimmed point (CasADi linearisation);
3. the gain-schedule check (``flightval.schedule``) when ``[schedule] enabled``, on these
   designs; points its refinement adds join the run's points with their designs; its tasks go
   through the same executor choice as the Monte Carlo runs (``--workers N`` local processes
   or a ``--scheduler`` Dask cluster, ``flightval.executors``);
4. check every design at every point against the ``[bounds]`` and requirements
   (``flightval.checks``, ``flightval.requirements``), with the CasADi-vs-JSBSim model-form
   check where JSBSim trimmed, and the flying qualities;
5. closed-loop nonlinear simulations on each model, seed and chosen point, each logged to MCAP
   and replayed for metrics (``flightval.flightlog``, ``flightval.replay``), with the linear
   prediction of the gust RMS beside the measured one; Monte Carlo runs through an executor;
6. the report folder ``<log_dir>/<scenario>-<UTC time>/``: ``report.html`` (or ``.md``),
   ``results.json`` (what ``--json`` prints), figures and logs.

One ``flightval.models.session.ModelSession`` per run owns the models, trims and compiled
closed loops every stage shares; it is closed when the run ends, also when it is stopped.

A run passes when every point trims, every design is stable and meets its bounds, the schedule
check passes and no simulation departs. Each stage returns its result and its failures;
``run_scenario`` collects the failures in the order of the chain.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable, Sequence
from datetime import UTC, datetime
from pathlib import Path

from flightval.checks import PointChecks
from flightval.models.session import ModelSession
from flightval.pipeline.aborted import abort_results, partial_failures
from flightval.pipeline.check_stage import check_all, flying_qualities
from flightval.pipeline.design_stage import design_all
from flightval.pipeline.differences import model_differences
from flightval.pipeline.montecarlo_stage import monte_carlo
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import RunResult, SimRun
from flightval.pipeline.schedule_stage import gain_schedules
from flightval.pipeline.simulate_stage import simulate
from flightval.pipeline.trim_stage import trim_points
from flightval.pipeline.validate import check_scheduler, validate_before_work
from flightval.report.run_report import build_report, design_summary
from flightval.requirements.aircraft_loop import PointFlyingQualities
from flightval.requirements.verdict import RequirementVerdict
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable

__all__ = ["run_scenario"]


def _collect_verdicts(
    checks: Sequence[PointChecks],
    fq: Sequence[PointFlyingQualities],
    sims: Sequence[SimRun],
    schedule_verdicts: Iterable[RequirementVerdict] = (),
    monte_carlo_verdicts: Iterable[RequirementVerdict] = (),
) -> list[RequirementVerdict]:
    """Every requirement verdict of the run once, in the order of the chain."""
    seen: set[int] = set()
    out: list[RequirementVerdict] = []
    groups = [c.verdicts for c in checks] + [f.verdicts for f in fq]
    groups += [tuple(schedule_verdicts)] + [s.verdicts for s in sims]
    groups += [tuple(monte_carlo_verdicts)]
    for group in groups:
        for v in group:
            if id(v) not in seen:
                seen.add(id(v))
                out.append(v)
    return out


def _check_scheduler(sc: Scenario, address: str | None) -> None:
    """A ``--scheduler`` address well formed, and contacted before any work when the run will
    use it (the schedule check, or Monte Carlo runs: ``check_scheduler``).

    Raises
    ------
    InputError
        ``--scheduler ADDRESS: ...`` when it is malformed or nothing answers there.
    """
    if address is None:
        return
    from flightval.executors import check_scheduler_address, scheduler_host_port

    scheduler_host_port(address)
    if sc.config.schedule.enabled:
        check_scheduler_address(address)
    else:
        check_scheduler(sc, address)


def run_scenario(
    sc: Scenario,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    log_dir: str | Path | None = None,
    progress: bool = True,
) -> RunResult:
    """Run a validated scenario end to end (module docstring); write report and results.

    Parameters
    ----------
    sc : the scenario (``flightval.scenario.load_scenario``)
    workers : local worker processes [-] for the schedule check and the Monte Carlo runs
        (1: the schedule check in this process)
    scheduler : Dask scheduler address (e.g. 'tcp://127.0.0.1:8786') for the schedule check
        and the Monte Carlo runs instead of local processes; contacted before any work when
        the run uses it
    log_dir : overrides the scenario's ``output.log_dir``
    progress : progress bars on stderr

    Raises
    ------
    InputError
        Bad scenario content found before work starts, or no envelope point can be trimmed.
    """
    validate_before_work(sc)
    _check_scheduler(sc, scheduler)
    from flightval.paths import scenario_run_dir  # safe name, a new folder inside the base

    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    run_dir = scenario_run_dir(sc, log_dir, stamp=stamp)
    failures: list[str] = []
    timings: dict[str, float] = {}
    cfg = sc.config
    models = list(dict.fromkeys(["casadi", *cfg.envelope.models, *cfg.simulation.models]))
    try:
        with ModelSession() as session, RunProgress(progress) as prog:
            t0 = time.perf_counter()
            trimmed = trim_points(sc, models, prog, session)
            points = trimmed.points
            timings["trim_linearize"] = time.perf_counter() - t0
            failures += trimmed.failures
            if not any(p.trimmed for p in points):
                raise sc.error(
                    "envelope.vt_fps",
                    "no envelope point can be trimmed on the CasADi model "
                    f"({points[0].trims['casadi'].message})",
                    "flight conditions inside the F-16 envelope (e.g. vt_fps 300-900 at "
                    "alt_ft 0-30000)",
                )
            t0 = time.perf_counter()
            designed = design_all(sc, points, prog)
            designs = designed.designs
            failures += designed.failures
            timings["design"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            scheduled = gain_schedules(
                sc, points, designs, run_dir, workers, prog, session, scheduler
            )
            points = (*points, *scheduled.new_points)
            designs = {**designs, **scheduled.new_designs}
            failures += scheduled.failures
            timings["schedule"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            checked = check_all(sc, points, designs, run_dir, prog)
            checks = checked.checks
            failures += checked.failures
            timings["checks"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            qualities = flying_qualities(sc, points, designs, prog)
            fq = qualities.results
            failures += qualities.failures
            timings["flying_qualities"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            simulated = simulate(sc, points, designs, checks, run_dir, prog, session)
            sims = simulated.runs
            failures += simulated.failures
            timings["simulation"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            mc = monte_carlo(
                sc, points, designs, checks, run_dir, workers, scheduler, prog, session
            )
            failures += mc.failures
            timings["monte_carlo"] = time.perf_counter() - t0
        schedule_verdicts = scheduled.verdicts
        verdicts = _collect_verdicts(checks, fq, sims, schedule_verdicts, mc.verdicts)
        counted = (
            {id(v) for c in checks for v in c.failed}
            | {id(v) for f in fq for v in f.verdicts if v.fails_run}
            | {id(v) for v in schedule_verdicts}
        )
        failures += [v.summary() for v in verdicts if v.fails_run and id(v) not in counted]
        differences = model_differences(points, sims)
        recipes = [spec.recipe for spec in cfg.design]
        designs_by_recipe: dict[str, dict[str, dict]] = {}
        for di, recipe in enumerate(recipes):
            key = recipe if recipes.count(recipe) == 1 else f"{recipe}#{di}"
            designs_by_recipe[key] = {
                points[pi].label: design_summary(d) for (dj, pi), d in designs.items() if dj == di
            }
        results_path = run_dir / "results.json"
        result = RunResult(
            scenario=sc.name,
            run_dir=run_dir,
            passed=not failures,
            failures=tuple(failures),
            points=tuple(points),
            designs=designs_by_recipe,
            checks=tuple(checks),
            schedules=tuple(scheduled.schedules),
            simulations=tuple(sims),
            monte_carlo=mc.summary,
            report_path=None,
            results_path=results_path,
            timings_s=timings,
            model_differences=tuple(differences),
            flying_qualities=tuple(f.to_dict() for f in fq),
            verdicts=tuple(verdicts),
        )
        report_path = None
        kind = cfg.output.report
        if kind != "none":
            report_path = run_dir / ("report.html" if kind == "html" else "report.md")
            build_report(sc, result).write(report_path, kind=kind)
        result = RunResult(**{**result.__dict__, "report_path": report_path})
        results_path.write_text(json.dumps(to_jsonable(result.to_dict()), indent=1))
    except BaseException as exc:
        # a signal (RunAborted, KeyboardInterrupt), bad input found late or a crash, in a stage
        # or while writing the report: results.json marked aborted, the finished logs kept
        # (with the failures the interrupted stage had found so far)
        from flightval.abort import mark_stopping

        mark_stopping()
        abort_results(run_dir, sc, exc, [*failures, *partial_failures(exc)])
        raise
    return result
