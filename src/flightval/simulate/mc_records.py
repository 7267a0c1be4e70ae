"""Monte Carlo cases, records and results: the plain, picklable data of a sweep.

A ``MonteCarloCase`` goes to a worker, a ``MonteCarloRecord`` comes back (one per case, ok or
failed with its error); the sweep streams them to a JSON-lines file (:class:`RecordsWriter`,
one line per case as it completes, read back by :func:`read_records`) and into the statistics
(``flightval.simulate.mc_statistics``); ``MonteCarloResult`` has the counts, the statistics
and, when asked for, the records in case order. The JSON form of a record
(``MonteCarloRecord.to_dict``, used by ``flightval.serialize.to_jsonable``) has the keys of a
successful run or of a failure only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np

from flightval.design.controller import LinearController
from flightval.models.protocol import AircraftModel
from flightval.schedule.flown import ControllerSchedule
from flightval.serialize import to_jsonable
from flightval.simulate.commands import Command
from flightval.simulate.config import SimConfig, with_delay_capacity
from flightval.simulate.mc_statistics import MonteCarloStatistics
from flightval.trim import FlightCondition, TrimResult
from flightval.turbulence import DrydenParameters, child_seed

if TYPE_CHECKING:
    from flightval.uncertainty.dispersions import Dispersion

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
    point : label of the envelope point the statistics group the run under ('': from the
        condition, ``vt<VT>_h<ALT>``)
    log_mode : what the log at ``log_path`` holds: 'full' or 'summary'
        (``flightval.flightlog.write_run_log(mode=...)``)
    parameters : the case's sample of the dispersed parameters, name -> value [its unit]
        (:func:`case_parameters`; empty: the nominal aircraft). A CasADi run trims the
        dispersed aircraft (warm-started from ``trim``) and flies it with the same parameter
        vector; a JSBSim run applies ``mass`` and ``xcg_shift``; the simulation-side values
        act through ``with_simulation_parameters`` on ``config``.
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
    point: str = ""
    log_mode: Literal["full", "summary"] = "full"
    parameters: Mapping[str, float] = field(default_factory=dict)

    @property
    def group(self) -> str:
        """The point label of the case's statistics group."""
        return self.point or f"vt{self.condition.vt_fps:g}_h{self.condition.alt_ft:g}"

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
    log_path : the run's MCAP log (None: none was written)
    error : why the case failed (failed runs)
    traceback : the last frames of the failure's traceback (failures inside a run)
    point : the case's point label (``MonteCarloCase.group``)
    metrics : the run's metrics for the statistics (``mc_worker.run_metrics``: peaks,
        RMS deviations, saturation times, tracking errors; units in the names)
    parameters : the case's parameter sample, name -> value [its unit] (empty: nominal)
    parameters_not_applied : the sampled parameters the model flown does not take (JSBSim:
        every CasADi parameter but ``mass`` and ``xcg_shift``)
    trim_point : the trim the run started from: ``alpha_deg`` [deg], ``elevator_deg``
        [deg], ``throttle`` [-] (ok runs; in the JSON form of dispersed runs only: the
        dispersed aircraft's own trim)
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
    point: str = ""
    metrics: dict[str, float] | None = None
    parameters: dict[str, float] = field(default_factory=dict)
    parameters_not_applied: tuple[str, ...] = ()
    trim_point: dict[str, float] | None = None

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
            point=case.group,
            parameters=dict(case.parameters),
        )

    def to_dict(self) -> dict:
        """JSON form: the keys of a finished run, or of a failure (``error``, ``traceback``)."""
        out: dict[str, Any] = {
            "case_id": self.case_id,
            "ok": self.ok,
            "point": self.point,
            "model": self.model,
            "condition": self.condition,
            "overrides": self.overrides,
        }
        if self.parameters:  # compact: name -> value, and the dispersed aircraft's trim
            out["parameters"] = dict(self.parameters)
            out["parameters_not_applied"] = list(self.parameters_not_applied)
            if self.ok:
                out["trim_point"] = self.trim_point
        if self.ok:
            out.update(
                seed_spawn_key=list(self.seed_spawn_key),
                departed=self.departed,
                departure_reason=self.departure_reason,
                departure_time_s=self.departure_time_s,
                rms_deviation=self.rms_deviation,
                max_abs_surface_deg=self.max_abs_surface_deg,
                final_state=self.final_state,
                metrics=self.metrics,
                wall_time_s=self.wall_time_s,
                log_path=self.log_path,  # None: no log (simulation.monte_carlo_log = "none")
            )
        else:
            out["error"] = self.error
            if self.traceback is not None:
                out["traceback"] = self.traceback
        return out


@dataclass(frozen=True)
class MonteCarloResult:
    """Outcome of a sweep: counts and statistics of every case, the records file, and the
    records themselves in case order when the sweep kept them (``keep_records``)."""

    records: tuple[MonteCarloRecord, ...]
    wall_time_s: float
    executor: str
    workers: int | None
    statistics: MonteCarloStatistics = field(default_factory=MonteCarloStatistics)
    records_path: str | None = None

    @property
    def n_cases(self) -> int:
        return sum(g.n_runs for g in self.statistics.groups)

    @property
    def n_ok(self) -> int:
        return sum(g.n_ok for g in self.statistics.groups)

    @property
    def n_failed(self) -> int:
        return sum(g.n_failed for g in self.statistics.groups)

    @property
    def n_departed(self) -> int:
        return sum(g.departure.k for g in self.statistics.groups)

    @property
    def failures(self) -> list[MonteCarloRecord]:
        """The failed records kept (``keep_records``; else the statistics list them)."""
        return [r for r in self.records if not r.ok]

    @property
    def runs_per_s(self) -> float:
        return self.n_cases / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def to_dict(self) -> dict:
        """What results.json keeps of a sweep (``flightval.pipeline.montecarlo_stage``): the
        counts, the statistics, the worst run of each limit and the path of the records file
        (not the records)."""
        return {
            "n_cases": self.n_cases,
            "n_ok": self.n_ok,
            "n_failed": self.n_failed,
            "n_departed": self.n_departed,
            "wall_time_s": self.wall_time_s,
            "runs_per_s": self.runs_per_s,
            "executor": self.executor,
            "workers": self.workers,
            "records_path": self.records_path,
            "statistics": self.statistics.to_dict(),
            "worst_cases": self.statistics.worst_cases(),
        }


class RecordsWriter:
    """A sweep's records as JSON lines, one per case as it completes (``{"index": case index,
    **record.to_dict()}``, non-finite numbers as null), flushed after every batch.

    Parameters
    ----------
    path : the file (its folder is made; an existing file is replaced)
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[str] | None = self.path.open("w", encoding="utf-8")

    def write(self, index: int, record: MonteCarloRecord) -> None:
        if self._file is None:
            raise ValueError(f"{self.path}: the records file is closed")
        line = json.dumps({"index": index, **to_jsonable(record.to_dict())}, allow_nan=False)
        self._file.write(line + "\n")

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> RecordsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def iter_records(path: str | Path) -> Iterator[dict[str, Any]]:
    """The records of a records file in file (completion) order, one dict at a time; a last
    line cut short (a sweep killed while writing it) is skipped."""
    with Path(path).open(encoding="utf-8") as f:
        for line in f:
            if not line.endswith("\n"):
                break
            yield json.loads(line)


def read_records(path: str | Path) -> list[dict[str, Any]]:
    """Every record of a records file (:class:`RecordsWriter`), sorted by case index."""
    return sorted(iter_records(path), key=lambda r: r["index"])


#: The child of a case's seed its parameter sample is drawn from (0 and 1 are the gust and
#: the sensor noise, ``flightval.simulate.runner.run_seeds``).
PARAMETER_SEED_CHILD: int = 2


def case_parameters(
    dispersions: Sequence[Dispersion],
    seed: int | np.random.SeedSequence | None,
    coverage_sigma: float = 3.0,
) -> dict[str, float]:
    """The parameter sample of a case: ``sample_parameters`` from the case seed's child
    :data:`PARAMETER_SEED_CHILD` (computed, the seed is not changed), so the sample depends
    only on the case's seed and the dispersions, never on workers or scheduling.

    Parameters
    ----------
    dispersions : the scenario's dispersions (``flightval.uncertainty.dispersions``)
    seed : the case's run seed (int or ``SeedSequence``)
    coverage_sigma : half-width of a Gaussian's box [σ]

    Returns
    -------
    dict
        parameter name -> value [its unit]; empty without dispersions
    """
    if not dispersions:
        return {}
    from flightval.uncertainty.sampling import sample_parameters

    return sample_parameters(
        dispersions,
        child_seed(seed, PARAMETER_SEED_CHILD),
        coverage_sigma,
    )


def sweep_config(
    cfg: SimConfig, dispersions: Sequence[Dispersion], coverage_sigma: float = 3.0
) -> SimConfig:
    """The settings of a dispersed sweep: ``ActuatorSpec.max_delay_s`` [s] at the longest
    delay of the ``actuator_delay_s`` box (``delay_s`` + its upper bound), set once, so that
    one compiled loop flies every sample; ``cfg`` unchanged without a delay dispersion."""
    top = [d.value_bounds(coverage_sigma)[1] for d in dispersions if d.name == "actuator_delay_s"]
    return with_delay_capacity(cfg, top[0]) if top else cfg


def make_cases(
    conditions: list[FlightCondition],
    controller,
    n_seeds: int,
    root_seed: int = 0,
    perturbations: list[dict] | None = None,
    *,
    dispersions: Sequence[Dispersion] = (),
    coverage_sigma: float = 3.0,
    **common,
) -> list[MonteCarloCase]:
    """Cases over conditions x seeds x perturbations, each with its own spawned seed.

    A perturbation is a dict with optional 'xcg' (replaces the condition's) and CasADi constant
    overrides (e.g. {'mass_slug': 670.0}). With ``dispersions`` every case carries its own
    parameter sample (:func:`case_parameters` of its seed) and the settings' delay line is
    sized for the box (:func:`sweep_config`).
    """
    if dispersions:
        common["config"] = sweep_config(
            common.get("config") or SimConfig(), dispersions, coverage_sigma
        )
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
                        f"c{ci}-p{pi}-s{s}", c, controller, seeds[i], overrides=pert,
                        parameters=case_parameters(dispersions, seeds[i], coverage_sigma),
                        **common,
                    )
                )  # fmt: skip
                i += 1
    return cases
