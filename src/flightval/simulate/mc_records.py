"""Monte Carlo cases, records and results: the plain, picklable data of a sweep.

A ``MonteCarloCase`` goes to a worker, a ``MonteCarloRecord`` comes back (one per case, ok or
failed with its error), and ``MonteCarloResult`` collects them in case order. The JSON form of
a record (``MonteCarloRecord.to_dict``, used by ``flightval.serialize.to_jsonable``) has the
keys of a successful run or of a failure only, as in results.json.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from flightval.design.controller import LinearController
from flightval.models.protocol import AircraftModel
from flightval.schedule.flown import ControllerSchedule
from flightval.simulate.commands import Command
from flightval.simulate.config import SimConfig
from flightval.trim import FlightCondition, TrimResult
from flightval.turbulence import DrydenParameters, child_seed

#: A picklable ``(model, trim) -> LinearController`` design recipe (any model backend).
ControllerFactory = Callable[[AircraftModel, TrimResult], LinearController]


@dataclass(frozen=True)
class MonteCarloCase:
    """One run of a sweep (plain, picklable data).

    A case that carries its ``trim`` and a built controller (a ``LinearController`` or a
    ``ControllerSchedule``, frozen dataclasses of arrays) flies without trimming or designing
    in the worker: the run pipeline's cases carry the trim of its trim stage and the
    controller or schedule its deterministic runs fly. Cases sent in one batch share these
    objects, and pickle memoises them, so a batch carries each trim and schedule once.

    Attributes
    ----------
    case_id : label of the case (kept in its result)
    condition : flight condition (its xcg is the plant's centre of gravity)
    controller : a LinearController or ControllerSchedule, flown as given; or a picklable
        callable ``(model, trim) -> LinearController`` (a module-level function, e.g. a design
        recipe), called in the worker (on the CasADi model's trim for a JSBSim case)
    seed : the run seed: int or ``numpy.random.SeedSequence`` (gust and noise are spawned from it)
    model : 'casadi' or 'jsbsim'
    overrides : CasADi model constant overrides (e.g. {'mass_slug': 670.0})
    turbulence : 'light' / 'moderate' / 'severe', DrydenParameters, or None (calm)
    commands : reference commands
    config : simulation settings
    log_path : write the run's MCAP log here (None: no log, the record only)
    log_metadata : MCAP metadata records of that log ({name: {key: str}})
    trim : the case model's trim at ``condition`` (``TrimResult.model`` equal to ``model``, and
        of the model with ``overrides``), flown from as given; None: trimmed in the worker,
        once per worker, model and condition (the worker session's ``trim``). A JSBSim run
        still initialises its FDM by JSBSim's own trim at the condition
        (``JSBSimF16.session``), as the deterministic runs do.
    aircraft : bundled aircraft name or aircraft folder of the model (as ``ModelSession.model``)
    """

    case_id: str
    condition: FlightCondition
    controller: LinearController | ControllerSchedule | ControllerFactory
    seed: object = 0
    model: str = "casadi"
    overrides: dict = field(default_factory=dict)
    turbulence: str | DrydenParameters | None = "moderate"
    commands: tuple[Command, ...] = ()
    config: SimConfig = field(default_factory=SimConfig)
    log_path: str | None = None
    log_metadata: dict = field(default_factory=dict)
    trim: TrimResult | None = None
    aircraft: str = "f16"

    def __post_init__(self) -> None:
        if self.trim is not None and self.trim.model != self.model:
            raise ValueError(
                f"Monte Carlo case {self.case_id!r}: a {self.trim.model!r} trim for a "
                f"{self.model!r} run"
            )


@dataclass(frozen=True)
class MonteCarloRecord:
    """The outcome of one case (plain, picklable data).

    Attributes
    ----------
    case_id : label of the case
    ok : the run finished (departed or not); False: it failed with ``error``
    model : 'casadi' or 'jsbsim'
    condition : the case's flight condition (``FlightCondition.to_dict``)
    overrides : CasADi model constant overrides
    seed_spawn_key : spawn key of the run seed (ok runs)
    departed : the run departed (ok runs)
    departure_reason : why it departed, or None
    departure_time_s : when it departed [s], or None
    rms_deviation : RMS deviation from the trim per signal (``SimResult.to_dict``)
    max_abs_surface_deg : peak surface deflection per surface [deg]
    final_state : state at the end of the run
    wall_time_s : wall time of the run [s]
    log_path : the run's MCAP log, if one was written
    error : why the case failed (failed runs)
    traceback : the last frames of the failure's traceback (failures inside a run)
    """

    case_id: str
    ok: bool
    model: str
    condition: dict
    overrides: dict
    seed_spawn_key: tuple[int, ...] = ()
    departed: bool | None = None
    departure_reason: str | None = None
    departure_time_s: float | None = None
    rms_deviation: dict | None = None
    max_abs_surface_deg: dict | None = None
    final_state: dict | None = None
    wall_time_s: float | None = None
    log_path: str | None = None
    error: str | None = None
    traceback: str | None = None

    @classmethod
    def failed(
        cls, case: MonteCarloCase, error: str, traceback: str | None = None
    ) -> MonteCarloRecord:
        """The record of a case that failed with ``error``."""
        return cls(
            case_id=case.case_id,
            ok=False,
            model=case.model,
            condition=case.condition.to_dict(),
            overrides=dict(case.overrides),
            error=error,
            traceback=traceback,
        )

    def to_dict(self) -> dict:
        """JSON form: the keys of a finished run, or of a failure (``error``, ``traceback``)."""
        out: dict[str, Any] = {
            "case_id": self.case_id,
            "ok": self.ok,
            "model": self.model,
            "condition": self.condition,
            "overrides": self.overrides,
        }
        if self.ok:
            out.update(
                seed_spawn_key=list(self.seed_spawn_key),
                departed=self.departed,
                departure_reason=self.departure_reason,
                departure_time_s=self.departure_time_s,
                rms_deviation=self.rms_deviation,
                max_abs_surface_deg=self.max_abs_surface_deg,
                final_state=self.final_state,
                wall_time_s=self.wall_time_s,
            )
            if self.log_path is not None:
                out["log_path"] = self.log_path
        else:
            out["error"] = self.error
            if self.traceback is not None:
                out["traceback"] = self.traceback
        return out


@dataclass(frozen=True)
class MonteCarloResult:
    """Outcome of a sweep: one record per case, in case order."""

    records: tuple[MonteCarloRecord, ...]
    wall_time_s: float
    executor: str
    workers: int | None

    @property
    def n_ok(self) -> int:
        return sum(1 for r in self.records if r.ok)

    @property
    def failures(self) -> list[MonteCarloRecord]:
        return [r for r in self.records if not r.ok]

    @property
    def runs_per_s(self) -> float:
        return len(self.records) / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def to_dict(self) -> dict:
        """Kept: ``flightval.pipeline.montecarlo_stage`` calls it; adds counts (``n_cases``...)."""
        return {
            "n_cases": len(self.records),
            "n_ok": self.n_ok,
            "n_failed": len(self.failures),
            "wall_time_s": self.wall_time_s,
            "runs_per_s": self.runs_per_s,
            "executor": self.executor,
            "workers": self.workers,
            "records": [r.to_dict() for r in self.records],
        }


def make_cases(
    conditions: list[FlightCondition],
    controller,
    n_seeds: int,
    root_seed: int = 0,
    perturbations: list[dict] | None = None,
    **common,
) -> list[MonteCarloCase]:
    """Cases over conditions x seeds x perturbations, each with its own spawned seed.

    A perturbation is a dict with optional 'xcg' (replaces the condition's) and CasADi constant
    overrides (e.g. {'mass_slug': 670.0}).
    """
    perturbations = perturbations or [{}]
    n = len(conditions) * n_seeds * len(perturbations)
    seeds = [child_seed(root_seed, i) for i in range(n)]
    cases = []
    i = 0
    for ci, cond in enumerate(conditions):
        for pi, pert in enumerate(perturbations):
            pert = dict(pert)
            c = cond.with_(xcg=pert.pop("xcg")) if "xcg" in pert else cond
            for s in range(n_seeds):
                cases.append(
                    MonteCarloCase(
                        f"c{ci}-p{pi}-s{s}", c, controller, seeds[i], overrides=pert, **common
                    )
                )
                i += 1
    return cases
