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
never on the number of workers or the completion order: everything computed from the CasADi
model is identical for any ``workers``. JSBSim's trim and linearisation have been seen to differ
at the 1e-12 level with the history of the process that runs them, so the model-form numbers
agree to that level only.

Modules: :mod:`~flightval.schedule.settings` (what to do), :mod:`~flightval.schedule.points`
and :mod:`~flightval.schedule.check` (work at nodes and pairs, in worker processes),
:mod:`~flightval.schedule.executor` (where the work runs), :mod:`~flightval.schedule.refine`
(the rounds), :mod:`~flightval.schedule.assemble` and :mod:`~flightval.schedule.records` (the
result).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from flightval.design.recipes import validate_recipe
from flightval.errors import InputError
from flightval.schedule.assemble import assemble
from flightval.schedule.executor import Serial, make_executor
from flightval.schedule.points import NodeResult
from flightval.schedule.records import PairCheck, PointDesign, ScheduleResult
from flightval.schedule.refine import refine_grid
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
    "scheduled_settings",
    "settings_from_scenario",
]


def run_schedule(
    settings: ScheduleSettings,
    workers: int = 1,
    executor: Executor | None = None,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    known_nodes: Mapping[tuple[float, float], NodeResult] | None = None,
    known_lins: Mapping[tuple[float, float], Any] | None = None,
) -> ScheduleResult:
    """Design, check and refine a gain schedule (module docstring).

    Parameters
    ----------
    settings : what to schedule
    workers : processes to use when no executor is given (1: in this process)
    executor : any ``concurrent.futures.Executor`` whose workers can import flightval (e.g. a
        Dask ``Client.get_executor()``); the caller keeps ownership
    out_dir : where to write the plots and ``schedule.json`` (None: nothing written)
    progress : called with one-line progress messages
    known_nodes : nodes already designed, by (vt_fps, alt_ft): checked as they are, not
        designed again (``flightval run`` passes its own designs at the envelope points)
    known_lins : CasADi linearisations already made, by (vt_fps, alt_ft): a node designed here
        uses them instead of trimming again

    Returns
    -------
    ScheduleResult
    """
    if workers < 1:
        raise InputError(f"--workers {workers}: must be at least 1")
    validate_recipe(settings.recipe, settings.params)
    say = progress or (lambda _msg: None)
    own = None
    if executor is None and workers > 1:
        models = ("casadi", "jsbsim") if settings.model_form else ("casadi",)
        executor = own = make_executor(workers, settings.aircraft, models)
    pool: Executor | Serial = executor if executor is not None else Serial()
    try:
        refined = refine_grid(settings, pool, say, known_nodes, known_lins)
        return assemble(settings, refined, out_dir)
    finally:
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)
