"""Stage 6: Monte Carlo runs through an executor (local processes or a Dask scheduler)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from flightval.models.session import ModelSession
from flightval.pipeline.common import gust_parameters, scenario_commands, sim_controller
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import MonteCarloStage, PointRun
from flightval.pipeline.simulate_stage import log_metadata
from flightval.scenario import Scenario

__all__ = ["monte_carlo"]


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
    seed and logged; ``failures`` names the runs that failed, then those that departed.
    Cases run in this process (``workers`` = 0) use the run's ``session``; worker processes
    have their own.
    """
    sim = sc.config.simulation
    n = sim.monte_carlo_runs
    if not sim.enabled or n == 0:
        return MonteCarloStage()
    from flightval.flightlog import log_file_name
    from flightval.simulate.config import SimConfig
    from flightval.simulate.montecarlo import MonteCarloCase, run_monte_carlo
    from flightval.turbulence import child_seed

    chosen = list(sim.points) or [p.index for p in points if not p.refinement]
    cfg = SimConfig(duration_s=sim.duration_s, dt_s=1.0 / sim.controller_rate_hz)
    cases = []
    for pi in chosen:
        p = points[pi]
        if not p.trimmed:
            continue
        ctrl = sim_controller(sc, designs, pi)
        commands = tuple(c for c in scenario_commands(sc) if c.signal in ctrl.references)
        for model_name in sim.models:
            if model_name not in p.trims or not p.trims[model_name].converged:
                continue
            for k in range(n):
                name = log_file_name(sc.name, f"{p.label}-montecarlo", model_name, k)
                cases.append(
                    MonteCarloCase(
                        f"{p.label}-{model_name}-mc{k}",
                        p.condition,
                        ctrl,
                        child_seed(1000 + pi, k),
                        model=model_name,
                        turbulence=gust_parameters(sim, p.condition.alt_ft),
                        commands=commands,
                        config=cfg,
                        log_path=str(run_dir / "logs" / "montecarlo" / name),
                        log_metadata=log_metadata(
                            sc, p, model_name, f"mc{k}", cfg.dt_s, ctrl, checks
                        ),
                    )
                )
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
