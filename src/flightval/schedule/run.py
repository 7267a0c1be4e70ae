"""Design a gain schedule over the envelope, check it between neighbours, refine where it fails.

Flow (one design recipe, one c.g.):

1. grid ``vt_fps × alt_ft``; at each node trim (warm-started along each VT column), linearise
   and design (:func:`flightval.schedule.points.design_batch`); failed nodes are reported and
   left out;
2. every pair of adjacent designed nodes (along VT and along altitude) is checked in both
   directions (:func:`flightval.schedule.check.check_pair`), and, when asked, every node against
   JSBSim (:func:`flightval.schedule.check.model_form_point`);
3. refinement: where a pair fails, the midpoint value of that axis is added to the grid (a new
   VT column or altitude row, so the schedule stays a tensor table) while the new spacing is at
   least the minimum; new nodes are designed and the new pairs checked; repeat.

Work is sent through ``concurrent.futures.Executor.submit`` (pair and model-form checks as soon
as their nodes are designed) in tasks whose content depends only on the grid and earlier results,
never on the number of workers, the executor or the completion order: everything computed from
the CasADi model is identical for any ``workers`` and on a Dask cluster. Several schedules
(:func:`run_schedules`) share one executor, their tasks interleaved (one thread drives them all,
:func:`flightval.schedule.refine.drive_all`), so no schedule waits for another's serial tail.
JSBSim's trim and linearisation have been seen to differ at the 1e-12 level with the history of
the process that runs them, so the model-form numbers agree to that level only.

Modules: :mod:`~flightval.schedule.settings` (what to do), :mod:`~flightval.schedule.points`
and :mod:`~flightval.schedule.check` (work at nodes and pairs, in worker processes),
:mod:`~flightval.schedule.executor` (where the work runs), :mod:`~flightval.schedule.refine`
(the rounds), :mod:`~flightval.schedule.assemble` and :mod:`~flightval.schedule.records` (the
result).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from flightval.design.recipes import validate_recipe
from flightval.errors import InputError
from flightval.executors import blas_threads
from flightval.schedule.assemble import assemble
from flightval.schedule.executor import Serial, make_executor, schedule_executor
from flightval.schedule.points import NodeResult
from flightval.schedule.records import PairCheck, PointDesign, ScheduleResult
from flightval.schedule.refine import Refined, drive_all, refine_steps, run_steps
from flightval.schedule.settings import (
    ScheduleSettings,
    default_omega,
    scheduled_settings,
    settings_from_scenario,
)

__all__ = [
    "PairCheck",
    "PointDesign",
    "ScheduleResult",
    "ScheduleSettings",
    "default_omega",
    "make_executor",
    "run_schedule",
    "run_schedules",
    "schedule_executor",
    "scheduled_settings",
    "settings_from_scenario",
]


def worker_models(settings: Sequence[ScheduleSettings]) -> tuple[str, ...]:
    """The model backends the workers of these schedules build ('jsbsim' for a model-form
    check)."""
    return ("casadi", "jsbsim") if any(s.model_form for s in settings) else ("casadi",)


def run_schedule(
    settings: ScheduleSettings,
    workers: int = 1,
    executor: Executor | None = None,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    known_nodes: Mapping[tuple[float, float], NodeResult] | None = None,
    known_lins: Mapping[tuple[float, float], Any] | None = None,
    scheduler: str | None = None,
) -> ScheduleResult:
    """Design, check and refine a gain schedule (module docstring).

    Parameters
    ----------
    settings : what to schedule
    workers : local worker processes [-] when no executor is given (1: in this process)
    executor : any ``concurrent.futures.Executor`` whose workers can import flightval (e.g. a
        Dask ``Client.get_executor()``); the caller keeps ownership
    out_dir : where to write the plots and ``schedule.json`` (None: nothing written)
    progress : called with one-line progress messages
    known_nodes : nodes already designed, by (vt_fps [ft/s], alt_ft [ft]): checked as they
        are, not designed again (``flightval run`` passes its own designs at the envelope
        points)
    known_lins : CasADi linearisations already made, by (vt_fps, alt_ft): a node designed here
        uses them instead of trimming again
    scheduler : Dask scheduler address (e.g. 'tcp://127.0.0.1:8786') to use when no executor
        is given

    Returns
    -------
    ScheduleResult
    """
    return run_schedules(
        [settings],
        workers=workers,
        executor=executor,
        out_dir=out_dir,
        progress=progress,
        known_nodes=[known_nodes],
        known_lins=[known_lins],
        scheduler=scheduler,
    )[0]


def run_schedules(
    settings: Sequence[ScheduleSettings],
    workers: int = 1,
    executor: Executor | None = None,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    known_nodes: Sequence[Mapping[tuple[float, float], NodeResult] | None] | None = None,
    known_lins: Sequence[Mapping[tuple[float, float], Any] | None] | None = None,
    scheduler: str | None = None,
) -> list[ScheduleResult]:
    """Design, check and refine several independent gain schedules at once, through one
    executor (their tasks interleaved, so that no schedule waits for another's last tasks);
    the results are those of :func:`run_schedule` on each, in order.

    Parameters
    ----------
    settings : what to schedule, one entry per schedule
    workers, executor, out_dir, progress, scheduler : as for :func:`run_schedule` (progress
        messages are prefixed with the schedule's label when there are several)
    known_nodes, known_lins : per schedule (None: none), as for :func:`run_schedule`

    Returns
    -------
    list of ScheduleResult
    """
    if workers < 1:
        raise InputError(f"--workers {workers}: must be at least 1")
    for s in settings:
        validate_recipe(s.recipe, s.params)
    if executor is None and (workers > 1 or scheduler is not None):
        with schedule_executor(
            workers, scheduler, settings[0].aircraft if settings else "f16", worker_models(settings)
        ) as choice:
            return run_schedules(
                settings, 1, choice.executor, out_dir, progress, known_nodes, known_lins
            )
    say = progress or (lambda _msg: None)
    n = len(settings)
    nodes = list(known_nodes or [None] * n)
    lins = list(known_lins or [None] * n)
    pool: Executor | Serial = executor if executor is not None else Serial()

    def said(s: ScheduleSettings) -> Callable[[str], None]:
        return say if n == 1 else lambda msg: say(f"{s.label}: {msg}")

    if executor is None:  # in this process, one schedule after the other, one BLAS thread
        with blas_threads(1):  # as in a worker process: the same results wherever tasks run
            refined: list[Refined] = [
                run_steps(refine_steps(s, pool, said(s), nodes[k], lins[k]))
                for k, s in enumerate(settings)
            ]
    else:
        refined = drive_all(
            [refine_steps(s, pool, said(s), nodes[k], lins[k]) for k, s in enumerate(settings)]
        )
    return [assemble(s, r, out_dir) for s, r in zip(settings, refined, strict=True)]
