"""``run_worst_case``: the worst-case search of a scenario, end to end.

1. checks before any work: the scenario (``flightval.pipeline.validate``), the
   ``[worst_case]`` table (:func:`flightval.worstcase.setup.validate_worst_case`) and the Dask
   scheduler when one is given;
2. a run folder ``<log_dir>/worst_case_<scenario>-<UTC time>/`` (nothing is written outside
   it);
3. trims and designs at the envelope points, the controllers flown
   (:func:`flightval.worstcase.setup.build_problem`);
4. the search (differential evolution, or uniform samples with ``optimizer = "random"``) and
   the Monte Carlo of as many evaluations, on the executor of ``--workers`` /
   ``--scheduler`` (``flightval.executors.open_executor``; pool workers build their models
   once, :func:`warm_worker`);
5. the worst case found flown again here, judged, logged to MCAP (``write_run_log``), and
   optionally flown on JSBSim; ``worst_case.json`` (what ``--json`` prints).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from flightval.models.session import ModelSession
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable
from flightval.worstcase.problem import WorstCaseProblem
from flightval.worstcase.space import WorstCase

__all__ = ["WORST_CASE_FORMAT_VERSION", "WorstCaseResult", "run_worst_case", "warm_worker"]

#: ``format_version`` of ``worst_case.json``.
WORST_CASE_FORMAT_VERSION = 1


def warm_worker(problem: WorstCaseProblem) -> None:
    """Pool initializer: the worker's signal set-up, a new worker session, then a one-sample
    run of the case at the centre of the box (model built, closed loop compiled once)."""
    import os
    from dataclasses import replace

    from flightval.abort import RunAborted, install_worker_handlers, worker_busy
    from flightval.models.session import set_worker_session

    os.environ.setdefault("JSBSIM_DEBUG", "0")
    install_worker_handlers()
    session = set_worker_session()
    short = replace(problem, config=replace(problem.config, duration_s=problem.config.dt_s))
    centre = [(d.lower + d.upper) / 2 for d in problem.space.dimensions]
    try:
        with worker_busy():
            short.run(problem.space.decode(centre), session)
    except RunAborted:
        pass


@dataclass(frozen=True)
class WorstCaseResult:
    """What ``flightval worst-case`` found (``worst_case.json``).

    Attributes
    ----------
    scenario : scenario name
    run_dir : the run folder
    passed : the worst case found meets every requirement that fails a run
    worst : the worst case: margin [-], requirement, case, log, verdicts
    monte_carlo_worst : the Monte Carlo's worst (margin [-], requirement, case), or None
    evaluations : evaluations of the search [-]
    search : the optimiser's outcome (``SearchOutcome.to_dict``)
    space : the searched dimensions
    executor : where the evaluations ran
    jsbsim : the worst case flown on JSBSim (verdicts, log), or None
    timings_s : wall time per step [s]
    """

    scenario: str
    run_dir: Path
    passed: bool
    worst: dict
    monte_carlo_worst: dict | None
    evaluations: int
    search: dict
    space: list
    executor: str
    seed: int
    jsbsim: dict | None = None
    timings_s: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format_version": WORST_CASE_FORMAT_VERSION,
            "scenario": self.scenario,
            "passed": self.passed,
            "worst": self.worst,
            "monte_carlo_worst": self.monte_carlo_worst,
            "evaluations": self.evaluations,
            "seed": self.seed,
            "search": self.search,
            "space": self.space,
            "executor": self.executor,
            "jsbsim": self.jsbsim,
            "run_dir": str(self.run_dir),
            "results": str(self.run_dir / "worst_case.json"),
            "timings_s": self.timings_s,
        }


def _log_metadata(sc: Scenario, case: WorstCase, label: str, model: str, dt_s: float, verdicts):
    from flightval.flightlog import run_metadata

    return {
        "run": run_metadata(scenario=sc.name, point=label, model=model, seed="worst", dt_s=dt_s),
        "scenario": {"toml": sc.text, "validated": sc.to_json()},
        "worst_case": {"json": json.dumps(to_jsonable(case.to_dict()))},
        "verdicts": {"json": json.dumps(to_jsonable([v.to_dict() for v in verdicts]))},
    }


def _write_log(path: Path, res, metadata) -> Path:
    from flightval.flightlog import write_run_log

    return write_run_log(
        path, dt_s=res.dt_s, channels=res.channels(), events=res.events, metadata=metadata
    )


def _jsbsim_check(sc, problem, case, run_dir, label, session) -> dict:
    """The worst case flown on JSBSim (translational gust), judged and logged."""
    from flightval.flightlog import log_file_name
    from flightval.simulate.runner import simulate_jsbsim
    from flightval.trim import FlightCondition
    from flightval.worstcase.margins import case_verdicts, worst_of

    cond = FlightCondition(case.vt_fps, case.alt_ft, case.xcg, problem.gamma_rad)
    ctrl = problem.schedule or problem.controllers[problem.nearest_node(case.vt_fps, case.alt_ft)]
    cmds = problem.case_commands(case)
    try:
        jsb = None
        if case.parameters:
            # JSBSim takes what it exposes (mass, xcg_shift); the rest is reported as skipped
            from flightval.models.jsbsim_f16 import JSBSimF16
            from flightval.models.jsbsim_f16.parameters import APPLIED

            applied = {k: v for k, v in case.parameters.items() if k in APPLIED}
            jsb = JSBSimF16(dt_s=problem.config.jsbsim_step_s, session=session, parameters=applied)
        res = simulate_jsbsim(
            jsb,
            cond,
            ctrl,
            problem.case_config(case),  # the simulation-side parameters: the same loop law
            commands=cmds,
            gust=problem.gust(case),
            session=session,
        )
    except Exception as exc:  # JSBSim may not trim where CasADi does: reported, not fatal
        return {"error": f"{type(exc).__name__}: {exc}"}
    verdicts = case_verdicts(res, cmds, problem.settings, nominal=problem.commands)
    (margin, name), _ = worst_of(verdicts)
    path = run_dir / "logs" / log_file_name(sc.name, label, "jsbsim", "worst")
    meta = _log_metadata(sc, case, label, "jsbsim", res.dt_s, verdicts)
    from flightval.models.jsbsim_f16.parameters import APPLIED
    from flightval.models.parameters import parameter

    return {
        "margin": margin,
        "requirement": name,
        "log": str(_write_log(path, res, meta)),
        "verdicts": [v.to_dict() for v in verdicts],
        "parameters_applied": {k: v for k, v in case.parameters.items() if k in APPLIED},
        "simulation_parameters_applied": {
            k: v for k, v in case.parameters.items() if parameter(k).where == "simulation"
        },
        "parameters_not_applied": sorted(
            k for k in case.parameters if k not in APPLIED and parameter(k).where == "casadi"
        ),
    }


def _summary(ev, case: WorstCase) -> dict:
    return {
        "margin": ev.margin,
        "requirement": ev.requirement,
        "passed": ev.passed,
        "case": case.to_dict(),
        "failure": ev.failure or None,
    }


def run_worst_case(
    sc: Scenario,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    log_dir: str | Path | None = None,
    progress: bool = True,
) -> WorstCaseResult:
    """Run the worst-case search of a validated scenario (module docstring).

    Parameters
    ----------
    sc : the scenario (``flightval.scenario.load_scenario``)
    workers : local worker processes [-] (1: every evaluation in this process)
    scheduler : Dask scheduler address instead of local processes
    log_dir : overrides the scenario's ``output.log_dir``
    progress : progress bars on stderr

    Raises
    ------
    InputError
        Bad scenario content or scheduler, found before any work.
    """
    from flightval.executors import check_scheduler_address, open_executor
    from flightval.flightlog import log_file_name
    from flightval.paths import scenario_run_dir
    from flightval.pipeline.common import point_label
    from flightval.pipeline.progress import RunProgress
    from flightval.pipeline.validate import validate_before_work
    from flightval.worstcase.search import (
        Evaluator,
        ExecutorMap,
        de_evaluations,
        differential_evolution_search,
        monte_carlo_search,
    )
    from flightval.worstcase.setup import build_problem, validate_worst_case

    validate_before_work(sc)
    validate_worst_case(sc)
    if scheduler is not None:
        check_scheduler_address(scheduler)
    wc = sc.config.worst_case
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    run_dir = scenario_run_dir(sc, log_dir, prefix="worst_case_", stamp=stamp)
    timings: dict[str, float] = {}
    with ModelSession() as session:
        t0 = time.perf_counter()
        problem = build_problem(sc, session, progress)
        timings["trim_design"] = time.perf_counter() - t0
        n_dims = len(problem.space.dimensions)
        budget = de_evaluations(max(n_dims, 1), wc.popsize, wc.maxiter)
        init = warm_worker if scheduler is None else None
        with (
            open_executor(workers, scheduler, init, (problem,)) as choice,
            RunProgress(progress) as prog,
        ):
            t0 = time.perf_counter()
            step = prog.stage(f"worst-case search ({wc.optimizer})", budget)

            def advance(k: int) -> None:
                for _ in range(k):
                    step()

            mapper = ExecutorMap(choice.executor, choice.n_workers, on_done=advance)
            if wc.optimizer == "differential_evolution":
                outcome = differential_evolution_search(
                    Evaluator(problem, session=session),
                    problem.space,
                    mapper,
                    seed=wc.seed,
                    maxiter=wc.maxiter,
                    popsize=wc.popsize,
                    tol=wc.tol,
                )
            else:
                outcome, _ = monte_carlo_search(
                    problem, mapper, budget, wc.seed, stream=0, session=session, method="random"
                )
            timings["search"] = time.perf_counter() - t0
            mc = None
            if wc.monte_carlo:
                t0 = time.perf_counter()
                step = prog.stage("Monte Carlo (same evaluations)", outcome.evaluations)
                mc_outcome, mc_evals = monte_carlo_search(
                    problem, mapper, outcome.evaluations, wc.seed, session=session
                )
                timings["monte_carlo"] = time.perf_counter() - t0
                k = mc_outcome.margins.index(mc_outcome.margin) if mc_evals else 0
                mc_case = problem.space.decode(mc_outcome.x) if mc_evals else None
                mc = {
                    **(_summary(mc_evals[k], mc_case) if mc_case is not None else {}),
                    "margin": mc_outcome.margin,
                    "evaluations": mc_outcome.evaluations,
                    "failed_evaluations": mc_outcome.failed,
                }
            executor_kind = choice.kind
        t0 = time.perf_counter()
        case = problem.space.decode(outcome.x)
        ev, res, verdicts = problem.run(case, session)
        label = point_label(round(case.vt_fps, 1), round(case.alt_ft))
        log = None
        if res is not None:
            path = run_dir / "logs" / log_file_name(sc.name, label, "casadi", "worst")
            meta = _log_metadata(sc, case, label, "casadi", res.dt_s, verdicts)
            log = str(_write_log(path, res, meta))
        jsb = _jsbsim_check(sc, problem, case, run_dir, label, session) if wc.jsbsim_check else None
        timings["worst_case_log"] = time.perf_counter() - t0
    worst = {
        **_summary(ev, case),
        "log": log,
        "x": list(outcome.x),
        "search_margin": outcome.margin,
        "reproduced": math.isclose(ev.margin, outcome.margin, rel_tol=1e-9, abs_tol=1e-9),
        "verdicts": [v.to_dict() for v in verdicts],
    }
    result = WorstCaseResult(
        scenario=sc.name,
        run_dir=run_dir,
        passed=bool(ev.passed and not ev.failed),
        worst=worst,
        monte_carlo_worst=mc,
        evaluations=outcome.evaluations,
        search=outcome.to_dict(),
        space=problem.space.describe(),
        executor=executor_kind,
        seed=wc.seed,
        jsbsim=jsb,
        timings_s=timings,
    )
    (run_dir / "worst_case.json").write_text(json.dumps(to_jsonable(result.to_dict()), indent=1))
    return result
