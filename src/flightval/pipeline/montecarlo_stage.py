"""Stage 6: Monte Carlo runs through an executor (local processes or a Dask scheduler)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flightval.models.session import ModelSession
from flightval.pipeline.common import (
    gust_parameters,
    scenario_commands,
    sim_config,
    sim_controller,
)
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import MonteCarloStage, PointRun
from flightval.pipeline.simulate_stage import _sim_schedule, log_metadata
from flightval.scenario import Scenario

if TYPE_CHECKING:
    from flightval.simulate.mc_records import MonteCarloCase

__all__ = ["monte_carlo", "monte_carlo_cases"]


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
    (``child_seed(1000 + point index, k)``).
    """
    from flightval.flightlog import log_file_name
    from flightval.simulate.mc_records import MonteCarloCase
    from flightval.turbulence import child_seed

    sim = sc.config.simulation
    n = sim.monte_carlo_runs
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
        cfg = sim_config(sc, ctrl.measurements)
        params = gust_parameters(sim, p.condition.alt_ft)
        for model_name in sim.models:
            trim = p.trims.get(model_name)
            if trim is None or not trim.converged or model_name not in p.lins:
                continue
            for k in range(n):
                name = log_file_name(sc.name, f"{p.label}-montecarlo", model_name, k)
                cases.append(
                    MonteCarloCase(
                        f"{p.label}-{model_name}-mc{k}",
                        p.condition,
                        flown,
                        child_seed(1000 + pi, k),
                        model=model_name,
                        turbulence=params,
                        commands=commands,
                        config=cfg,
                        log_path=str(run_dir / "logs" / "montecarlo" / name),
                        log_metadata=log_metadata(
                            sc, p, model_name, f"mc{k}", cfg.dt_s, ctrl, checks
                        ),
                        trim=trim,
                        aircraft=str(sc.config.aircraft.name),
                    )
                )
    return cases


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
    seed and logged (``monte_carlo_cases``: what the deterministic runs fly, from the run's
    trims); ``failures`` names the runs that failed, then those that departed.
    Cases run in this process (``workers`` = 0) use the run's ``session``; worker processes
    have their own.
    """
    from flightval.simulate.montecarlo import run_monte_carlo

    sim = sc.config.simulation
    if not sim.enabled or sim.monte_carlo_runs == 0:
        return MonteCarloStage()
    cases = monte_carlo_cases(sc, points, designs, checks, run_dir)
    prog.say(f"Monte Carlo: {len(cases)} runs on {workers} worker(s)")
    res = run_monte_carlo(
        cases, workers=workers, scheduler=scheduler, progress=prog.enabled, session=session
    )
    out = res.to_dict()
    # records are ``MonteCarloRecord``s: a failed one always carries its ``error``
    failures = [f"Monte Carlo run {r.case_id}: {r.error}" for r in res.failures]
    departed = [r for r in res.records if r.departed]
    failures += [f"Monte Carlo run {r.case_id} departed" for r in departed]
    return MonteCarloStage(out, tuple(failures))
