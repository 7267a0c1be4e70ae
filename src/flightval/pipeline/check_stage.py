"""Stage 3: robustness checks and margins of every controller design against the
``[bounds]``, and the flying qualities of the augmented aircraft."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flightval.checks import PointChecks, check_design
from flightval.pipeline.aborted import keep_failures
from flightval.pipeline.common import command_clash, flown_designs, requirement_settings
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import CheckStage, FlyingQualitiesStage, PointRun
from flightval.requirements.policy import apply_policy
from flightval.scenario import Scenario
from flightval.scenario.config import to_plain

if TYPE_CHECKING:
    from flightval.design.result import Design

__all__ = ["check_all", "flying_qualities"]


def check_all(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Design],
    run_dir: Path,
    prog: RunProgress,
) -> CheckStage:
    """Check every controller design (estimators have no loop) at its point, with the
    CasADi-vs-JSBSim model-form check where JSBSim trimmed and, with an ``[uncertainty]``
    section, the parameter-box verdicts (``flightval.uncertainty.point``); σ-plots go to
    ``<run_dir>/figures`` when ``output.plots``."""
    checks: list[PointChecks] = []
    failures: list[str] = []
    plots = sc.config.output.plots
    bounds = to_plain(sc.config.bounds)
    settings = requirement_settings(sc)
    loops = {key: d for key, d in designs.items() if d.estimator is None}
    uncertainty = sc.config.uncertainty if sc.config.uncertainty.parameter else None
    model = None
    if uncertainty is not None:  # the CasADi model of the run's points (parameter box)
        from flightval.models import cached_model

        model = cached_model("casadi", sc.config.aircraft.name)
    step = prog.stage("robustness checks + margins", len(loops))
    with keep_failures(failures):
        for (_, pi), design in loops.items():
            p = points[pi]
            pc = check_design(
                design,
                p.lins["casadi"],
                bounds,
                point=p.label,
                jsbsim_lin=p.lins.get("jsbsim"),
                plot_dir=run_dir / "figures" if plots else None,
                requirements=settings,
                uncertainty=uncertainty,
                model=model,
            )
            checks.append(pc)
            failures += [v.summary() for v in pc.failed]
            step()
    return CheckStage(tuple(checks), tuple(failures))


def flying_qualities(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Any],
    prog: RunProgress,
) -> FlyingQualitiesStage:
    """Flying qualities of the augmented aircraft at every designed point, on each model's
    linearisation: the controllers flown there, closed around that model's airframe
    (``flightval.requirements.aircraft_loop``), judged against MIL-F-8785C."""
    from flightval.design.controller import combine_controllers
    from flightval.requirements.aircraft_loop import point_flying_qualities

    settings = requirement_settings(sc)
    flown = flown_designs(sc)
    # Designs that clash (e.g. a sweep of one recipe with the simulation off) are judged one by
    # one; otherwise the controllers flown together are judged together.
    groups = [flown] if command_clash(sc, flown) is None else [[di] for di in flown]
    out = []
    failures: list[str] = []
    todo = [
        (p, m, g)
        for p in points
        for g in groups
        if p.trimmed and g and all((di, p.index) in designs for di in g)
        for m in p.lins
    ]
    step = prog.stage("flying qualities", len(todo))
    with keep_failures(failures):
        for p, model_name, group in todo:
            ctrl = combine_controllers([designs[(di, p.index)].controller for di in group])
            fq = point_flying_qualities(
                p.lins[model_name], ctrl, settings, point=p.label, model=model_name
            )
            if len(groups) > 1:
                label = f"{sc.config.design[group[0]].recipe}#{group[0]}"
                fq = fq.with_verdicts(tuple(v.at(design=label) for v in fq.verdicts))
            fq = fq.with_verdicts(tuple(apply_policy(v, settings) for v in fq.verdicts))
            failures += [v.summary() for v in fq.verdicts if v.fails_run]
            out.append(fq)
            step()
    return FlyingQualitiesStage(tuple(out), tuple(failures))
