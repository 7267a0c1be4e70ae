"""What the pipeline's stages return, and what a run found (``RunResult``).

Every stage of ``flightval.pipeline.run.run_scenario`` returns one of the frozen dataclasses
below; stages that find failures return them as a ``failures`` tuple, which ``run_scenario``
collects in the order of the chain.

``results.json`` (and ``flightval run --json``) starts with ``"format_version":
RESULTS_FORMAT_VERSION``, also in the results of an aborted run
(``flightval.pipeline.aborted``). Bump it when a key is renamed or removed (or its meaning or
unit changes); adding a key does not bump it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from flightval.requirements.verdict import RequirementVerdict
from flightval.serialize import to_jsonable

if TYPE_CHECKING:
    from flightval.checks import PointChecks
    from flightval.design import Design
    from flightval.linearize import Linearization
    from flightval.requirements.aircraft_loop import PointFlyingQualities
    from flightval.trim import FlightCondition, TrimResult

__all__ = [
    "RESULTS_FORMAT_VERSION",
    "CheckStage",
    "DesignStage",
    "FlyingQualitiesStage",
    "MonteCarloStage",
    "PointRun",
    "RunResult",
    "ScheduleStage",
    "SimRun",
    "SimulateStage",
    "TrimStage",
]


#: Version of the layout of results.json (its top-level ``format_version``): bumped when a key
#: is renamed or removed, not when one is added. 2: ``monte_carlo.records`` (every record) gave
#: way to ``monte_carlo.records_path`` (the JSON-lines file), ``statistics`` and ``worst_cases``.
RESULTS_FORMAT_VERSION: int = 2


@dataclass(frozen=True)
class PointRun:
    """One envelope point: its trims and linearisations per model."""

    index: int
    label: str
    condition: FlightCondition
    trims: dict[str, TrimResult]
    lins: dict[str, Linearization]
    #: added by the schedule's refinement (a node between envelope points): checked and flown
    #: by the schedule, not simulated on its own
    refinement: bool = False

    @property
    def trimmed(self) -> bool:
        return "casadi" in self.lins

    def to_dict(self) -> dict:
        return {
            "index": self.index,
            "label": self.label,
            "condition": self.condition.to_dict(),
            "trims": {m: t.to_dict() for m, t in self.trims.items()},
            "modes": {m: [md.to_dict() for md in lin.modes] for m, lin in self.lins.items()},
            "refinement": self.refinement,
        }


@dataclass(frozen=True)
class SimRun:
    """One closed-loop nonlinear run and what replay measured in its log."""

    point: str
    model: str
    seed: int
    #: the run's MCAP log (None with ``simulation.log = "none"``)
    log_path: str | None
    departed: bool
    departure_reason: str | None
    metrics: dict
    linear_rms: dict | None
    estimator: dict | None
    wall_time_s: float
    command_response: dict | None = None
    gust_response: tuple[RequirementVerdict, ...] = ()
    #: a transition flight across the envelope (``simulation.start_vt_fps`` > 0): the limits
    #: monitored along it (``flightval.simulate.monitor.LimitReport`` as plain data, angles
    #: [rad]), the limits applied, the commanded change per channel and the flown path
    #: (``path``: t_s [s], vt_fps [ft/s], alt_ft [ft] every 0.5 s); None for a run at a point
    limits: dict | None = None
    #: the verdicts of those limits (group 'transition')
    limit_verdicts: tuple[RequirementVerdict, ...] = ()

    @property
    def verdicts(self) -> tuple[RequirementVerdict, ...]:
        """Requirement verdicts of this run: its point's calm-air command response (judged
        once per point and model and shared by its seeds; the run collects it once), its gust
        response and, for a transition flight, its limits."""
        calm = tuple(self.command_response["verdicts"]) if self.command_response else ()
        return calm + self.gust_response + self.limit_verdicts

    def to_dict(self) -> dict:
        return to_jsonable(dict(self.__dict__))


@dataclass(frozen=True)
class RunResult:
    """Everything a run found (``to_dict`` is what ``flightval run --json`` prints)."""

    scenario: str
    run_dir: Path
    passed: bool
    failures: tuple[str, ...]
    points: tuple[PointRun, ...]
    designs: dict[str, dict[str, dict]]
    checks: tuple[PointChecks, ...]
    schedules: tuple[dict, ...]
    simulations: tuple[SimRun, ...]
    monte_carlo: dict | None
    report_path: Path | None
    results_path: Path
    timings_s: dict[str, float] = field(default_factory=dict)
    model_differences: tuple[dict, ...] = ()
    flying_qualities: tuple[dict, ...] = ()
    verdicts: tuple[RequirementVerdict, ...] = ()

    @property
    def failed_requirements(self) -> tuple[RequirementVerdict, ...]:
        return tuple(v for v in self.verdicts if v.fails_run)

    @property
    def warned_requirements(self) -> tuple[RequirementVerdict, ...]:
        return tuple(v for v in self.verdicts if not v.passed and v.severity == "warn")

    def to_dict(self) -> dict:
        return {
            "format_version": RESULTS_FORMAT_VERSION,
            "scenario": self.scenario,
            "passed": self.passed,
            "failures": list(self.failures),
            "n_verdicts": len(self.verdicts),
            "failed_requirements": [v.to_dict() for v in self.failed_requirements],
            "warned_requirements": [v.to_dict() for v in self.warned_requirements],
            "verdicts": [v.to_dict() for v in self.verdicts],
            "flying_qualities": to_jsonable(list(self.flying_qualities)),
            "run_dir": str(self.run_dir),
            "report": str(self.report_path) if self.report_path else None,
            "results": str(self.results_path),
            "points": [p.to_dict() for p in self.points],
            "designs": self.designs,
            "checks": [c.to_dict() for c in self.checks],
            "schedules": list(self.schedules),
            "simulations": [s.to_dict() for s in self.simulations],
            "monte_carlo": self.monte_carlo,
            "model_differences": list(self.model_differences),
            "logs": [s.log_path for s in self.simulations if s.log_path is not None],
            "timings_s": self.timings_s,
        }


@dataclass(frozen=True)
class TrimStage:
    """Trim and linearisation of every envelope point; ``failures`` names the trims that did
    not converge (per point, then per model)."""

    points: tuple[PointRun, ...]
    failures: tuple[str, ...] = ()


@dataclass(frozen=True)
class DesignStage:
    """Every recipe designed at every trimmed point, keyed by (design index, point index);
    ``failures`` names designs that failed or whose closed loop is unstable."""

    designs: dict[tuple[int, int], Design]
    failures: tuple[str, ...] = ()


@dataclass(frozen=True)
class CheckStage:
    """Robustness checks and margins of every controller design, and the summaries of their
    failed verdicts."""

    checks: tuple[PointChecks, ...]
    failures: tuple[str, ...] = ()


@dataclass(frozen=True)
class FlyingQualitiesStage:
    """Flying qualities of the augmented aircraft per point and model, and the summaries of
    the verdicts that fail the run."""

    results: tuple[PointFlyingQualities, ...]
    failures: tuple[str, ...] = ()


@dataclass(frozen=True)
class ScheduleStage:
    """The gain-schedule checks (``to_dict`` of each), one verdict per schedule, and the
    summaries of the verdicts that fail the run."""

    schedules: tuple[dict, ...] = ()
    verdicts: tuple[RequirementVerdict, ...] = ()
    failures: tuple[str, ...] = ()
    #: points the refinement added (trimmed and linearised on CasADi), and their designs by
    #: (design index, point index): they join the run's points, are checked and are flown by
    #: the schedule
    new_points: tuple[PointRun, ...] = ()
    new_designs: dict[tuple[int, int], Design] = field(default_factory=dict)


@dataclass(frozen=True)
class SimulateStage:
    """The closed-loop nonlinear runs; ``failures`` names runs that could not start or
    departed (in run order), then departed calm-air runs."""

    runs: tuple[SimRun, ...] = ()
    failures: tuple[str, ...] = ()


@dataclass(frozen=True)
class MonteCarloStage:
    """The Monte Carlo summary (``None``: not asked for) and the runs that failed or
    departed.

    The summary (results.json ``monte_carlo``, ``MonteCarloResult.to_dict``): ``n_cases``,
    ``n_ok``, ``n_failed``, ``n_departed``, ``wall_time_s`` [s], ``runs_per_s``, ``executor``,
    ``workers``, ``records_path`` (the records, one JSON line per run,
    ``flightval.simulate.montecarlo.read_records``), ``statistics`` (per point and model: per
    metric n, mean, std, p5, p50, p95, p99 and the probability of exceeding each limit with
    its 95 % Clopper-Pearson interval; departures, failed runs; per group the
    ``dispersions`` applied) and ``worst_cases``; with ``[uncertainty]`` dispersions also
    ``robustness`` (``flightval.pipeline.robustness``: the linear parameter box beside the
    nonlinear runs, per point, design and model, with the agreement statement).
    """

    summary: dict | None = None
    failures: tuple[str, ...] = ()
    verdicts: tuple[RequirementVerdict, ...] = ()
