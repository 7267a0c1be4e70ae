"""The main job: everything a scenario asks for, in the order of the chain.

``run_scenario`` takes a validated :class:`flightval.scenario.Scenario` and runs

1. trim and linearise every envelope point on every model asked for (points that cannot be
   trimmed are reported and left out);
2. design every ``[[design]]`` recipe at every trimmed point (CasADi linearisation);
3. check every design against the ``[bounds]`` (``flightval.checks``), with the CasADi-vs-JSBSim
   model-form check where JSBSim trimmed;
4. the gain-schedule check (``flightval.schedule``) when ``[schedule] enabled``;
5. closed-loop nonlinear simulations on each model, seed and chosen point, each logged to MCAP
   and replayed for metrics (``flightval.flightlog``, ``flightval.replay``), with the linear
   prediction of the gust RMS beside the measured one; Monte Carlo runs through an executor;
6. the report folder ``<log_dir>/<scenario>-<UTC time>/``: ``report.html`` (or ``.md``),
   ``results.json`` (what ``--json`` prints), figures and logs.

A run passes when every point trims, every design is stable and meets its bounds, the schedule
check passes and no simulation departs.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from flightval.checks import PointChecks, check_design
from flightval.design.controller import combine_controllers
from flightval.errors import CheckFailed, InputError
from flightval.linearize import Linearization
from flightval.report import Report, ReportSection, ReportTable, text_table
from flightval.requirements.policy import RequirementSettings, apply_policy
from flightval.requirements.verdict import RequirementVerdict
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable
from flightval.trim import FlightCondition, TrimResult

__all__ = ["PointRun", "RunResult", "SimRun", "run_scenario"]

DEG = math.pi / 180.0
#: Scenario command channels → the reference they drive and the unit of the amplitude.
_CHANNEL_UNITS = {"q": "rad/s", "phi": "rad", "beta": "rad", "nz": "g", "alpha": "rad"}


@dataclass(frozen=True)
class PointRun:
    """One envelope point: its trims and linearisations per model."""

    index: int
    label: str
    condition: FlightCondition
    trims: dict[str, TrimResult]
    lins: dict[str, Linearization]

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
        }


@dataclass(frozen=True)
class SimRun:
    """One closed-loop nonlinear run and what replay measured in its log."""

    point: str
    model: str
    seed: int
    log_path: str
    departed: bool
    departure_reason: str | None
    metrics: dict
    linear_rms: dict | None
    estimator: dict | None
    wall_time_s: float
    command_response: dict | None = None
    gust_response: tuple[RequirementVerdict, ...] = ()

    @property
    def verdicts(self) -> tuple[RequirementVerdict, ...]:
        """Requirement verdicts of this run: its point's calm-air command response (judged
        once per point and model and shared by its seeds; the run collects it once) and its gust
        response."""
        calm = tuple(self.command_response["verdicts"]) if self.command_response else ()
        return calm + self.gust_response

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
            "logs": [s.log_path for s in self.simulations],
            "timings_s": self.timings_s,
        }


class _Progress:
    """Progress on stderr: a rich bar per stage (quiet when disabled)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._progress = None
        if enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

            self._progress = Progress(
                "[progress.description]{task.description}",
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )

    def __enter__(self) -> _Progress:
        if self._progress is not None:
            self._progress.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def stage(self, name: str, total: int) -> Callable[[], None]:
        """A progress stage; its step function also stops the run when a signal came whose
        exception was lost (``flightval.abort.raise_if_aborted``)."""
        from flightval.abort import raise_if_aborted

        raise_if_aborted()
        if self._progress is None:
            return raise_if_aborted
        progress = self._progress
        task = progress.add_task(name, total=max(total, 1))
        if total == 0:
            progress.update(task, completed=1)

        def step() -> None:
            progress.advance(task)
            raise_if_aborted()

        return step

    def say(self, text: str) -> None:
        if self._progress is not None:
            self._progress.console.print(text)

    def warn(self, text: str) -> None:
        """A warning on stderr, shown with or without progress bars."""
        if self._progress is not None:
            self._progress.console.print(f"warning: {text}", markup=False)
        else:
            print(f"flightval: warning: {text}", file=sys.stderr)


def _settings(sc: Scenario) -> RequirementSettings:
    """The scenario's ``[requirements]`` as typed settings."""
    return RequirementSettings.from_tables(sc["requirements"], sc["bounds"])


def _point_label(vt_fps: float, alt_ft: float) -> str:
    return f"vt{vt_fps:g}_h{alt_ft:g}"


def _validate_aircraft(sc: Scenario) -> None:
    """The scenario's aircraft exists, its data files read (``aircraft.name``), and a JSBSim
    model is asked for only with the f16."""
    from flightval.aircraft import check_aircraft_data

    name = sc["aircraft"]["name"]
    try:
        check_aircraft_data(name)
    except InputError as exc:
        problem, _, allowed = str(exc).partition("; allowed: ")
        raise sc.error(
            "aircraft.name", problem, allowed or "a well-formed aircraft folder"
        ) from None
    models = {*sc["envelope"]["models"], *sc["simulation"]["models"]}
    if "jsbsim" in models and Path(str(name)).name != "f16":
        key = "envelope.models" if "jsbsim" in sc["envelope"]["models"] else "simulation.models"
        raise sc.error(
            key,
            f"the JSBSim model flies only the f16, not aircraft.name = {name!r}",
            "casadi (with any aircraft folder), or aircraft.name = 'f16' for jsbsim",
        )


def _validate_sim_memory(sc: Scenario) -> None:
    """Refuse a run whose estimated memory (``SIM_BYTES_PER_SAMPLE`` per controller sample) is
    above ``SIM_MEMORY_LIMIT_BYTES``, naming the key that made it so."""
    from flightval.scenario import SIM_BYTES_PER_SAMPLE, SIM_MEMORY_LIMIT_BYTES

    sim = sc["simulation"]
    duration, rate = sim["duration_s"], sim["controller_rate_hz"]
    samples = math.ceil(duration * rate)
    estimate = samples * SIM_BYTES_PER_SAMPLE
    if estimate <= SIM_MEMORY_LIMIT_BYTES:
        return
    max_samples = SIM_MEMORY_LIMIT_BYTES // SIM_BYTES_PER_SAMPLE
    rate_only = (
        "simulation.controller_rate_hz" in sc.overrides
        and "simulation.duration_s" not in sc.overrides
    )
    key = "simulation.controller_rate_hz" if rate_only else "simulation.duration_s"
    raise sc.error(
        key,
        f"simulation.duration_s {duration:g} s x simulation.controller_rate_hz {rate:g} Hz = "
        f"{samples:,} samples per run, estimated {estimate / 1e9:.1f} GB of memory "
        f"(~{SIM_BYTES_PER_SAMPLE / 1000:g} kB per sample: the run's arrays, its log and the "
        f"replay of the log), above the limit of {SIM_MEMORY_LIMIT_BYTES / 1024**3:g} GiB per run",
        f"duration_s x controller_rate_hz <= {max_samples:,} samples (e.g. "
        f"{max_samples / rate:.0f} s at {rate:g} Hz, or {max_samples / duration:.0f} Hz for "
        f"{duration:g} s)",
    )


def check_scheduler(sc: Scenario, address: str | None, timeout_s: float = 5.0) -> None:
    """Contact the Dask scheduler ``address`` before any work starts, when the scenario will
    use it (simulation enabled and ``simulation.monte_carlo_runs`` > 0; otherwise it is not
    contacted): a TCP connect, then a ``distributed.Client`` handshake, each within
    ``timeout_s``, then closed.

    Raises
    ------
    InputError
        ``--scheduler ADDRESS: ...`` when the address is malformed or nothing answers there.
    """
    from urllib.parse import urlsplit

    sim = sc["simulation"]
    if address is None or not sim["enabled"] or sim["monte_carlo_runs"] == 0:
        return
    allowed = (
        "the address of a running Dask scheduler, tcp://HOST:PORT (the 'dask scheduler' command "
        "prints it), or no --scheduler for local worker processes"
    )
    text = address.strip()
    parts = urlsplit(text if "://" in text else f"tcp://{text}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if parts.scheme in ("tcp", "tls"):
        if not host or port is None:
            raise InputError(
                f"--scheduler {address!r}: not a HOST:PORT address; allowed: {allowed}"
            )
        import socket

        try:
            socket.create_connection((host, port), timeout=timeout_s).close()
        except OSError as exc:
            raise InputError(
                f"--scheduler {address!r}: cannot reach {host}:{port} within {timeout_s:g} s "
                f"({exc}); allowed: {allowed}"
            ) from None
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            f"--scheduler {address!r}: needs the 'distributed' package (pip install distributed)"
            f"; allowed: {allowed}"
        ) from None
    try:
        Client(text, timeout=timeout_s).close()
    except Exception as exc:  # any failure to connect is a bad address
        raise InputError(
            f"--scheduler {address!r}: no Dask scheduler answered within {timeout_s:g} s "
            f"({type(exc).__name__}: {str(exc)[:100]}); allowed: {allowed}"
        ) from None


def _validate_before_work(sc: Scenario) -> None:
    """Recipe names and parameters, the aircraft data, and simulation choices and size,
    checked before any work starts (the Dask scheduler: ``check_scheduler``)."""
    from flightval.design.recipes import RECIPE_REFERENCES, validate_scenario_designs

    validate_scenario_designs(sc)
    _validate_aircraft(sc)
    sim = sc["simulation"]
    n_designs = len(sc["design"])
    n_points = len(sc["envelope"]["vt_fps"]) * len(sc["envelope"]["alt_ft"])
    bad_designs = [d for d in sim["designs"] if d >= n_designs]
    if bad_designs:
        raise sc.error(
            "simulation.designs",
            f"indices {bad_designs} beyond the {n_designs} [[design]] entries",
            f"0..{n_designs - 1}",
        )
    bad = [p for p in sim["points"] if p >= n_points]
    if bad:
        raise sc.error(
            "simulation.points",
            f"indices {bad} beyond the {n_points} envelope points",
            f"0..{n_points - 1}",
        )
    if not sim["enabled"]:
        return
    for key, what in (("models", "models to fly"), ("seeds", "seeds (one run each)")):
        if not sim[key]:
            raise sc.error(
                f"simulation.{key}",
                "empty list while the simulation is enabled (nothing would run)",
                f"at least one of the {what}, or simulation.enabled = false",
            )
    _validate_sim_memory(sc)
    if not _flown_designs(sc):
        raise sc.error(
            "simulation.enabled",
            "simulations need a controller design",
            "a [[design]] with recipe pitch_rate_cas or lateral_ltr, or enabled = false",
        )
    clash = _command_clash(sc, _flown_designs(sc))
    if clash:
        i, j, surface = clash
        raise sc.error(
            "simulation.designs",
            f"design[{i}] and design[{j}] ({sc['design'][i]['recipe']}) both command the "
            f"{surface}; controllers flown together must command different surfaces",
            "indices of [[design]] entries with distinct surfaces, e.g. "
            f"simulation.designs = [{i}] (empty: all, when they do not clash)",
        )
    offered = {
        r for di in _flown_designs(sc) for r in RECIPE_REFERENCES[sc["design"][di]["recipe"]]
    }
    for i, c in enumerate(sim["command"]):
        if c["kind"] != "none" and c["channel"] not in offered:
            raise sc.error(
                f"simulation.command[{i}].channel",
                f"{c['channel']!r} is not a reference of the controllers flown",
                ", ".join(sorted(offered)),
            )


def _trim_points(sc: Scenario, models: list[str], prog: _Progress) -> list[PointRun]:
    from flightval.models import get_model
    from flightval.trim import trim_grid

    env = sc["envelope"]
    xcg = sc["aircraft"]["xcg"]
    gamma_rad = env["gamma_deg"] * DEG
    vts, alts = env["vt_fps"], env["alt_ft"]
    conditions = [FlightCondition(vt, alt, xcg, gamma_rad) for alt in alts for vt in vts]
    step = prog.stage("trim + linearise", len(conditions) * len(models))
    trims: dict[str, list[TrimResult]] = {}
    lins: dict[str, list[Linearization | None]] = {}
    for name in models:
        model = get_model(name, aircraft=sc["aircraft"]["name"])
        if name == "casadi":
            trims[name] = trim_grid(model, vts, alts, xcg, gamma_rad=gamma_rad)
        else:
            trims[name] = [model.trim(c) for c in conditions]
        lins[name] = []
        for t in trims[name]:
            lins[name].append(model.linearize(t) if t.converged else None)
            for w in getattr(t, "warnings", ()):
                c = t.condition
                prog.warn(f"{name} trim at vt {c.vt_fps:g} ft/s, alt {c.alt_ft:g} ft: {w}")
            step()
    points = []
    for i, cond in enumerate(conditions):
        points.append(
            PointRun(
                index=i,
                label=_point_label(cond.vt_fps, cond.alt_ft),
                condition=cond,
                trims={m: trims[m][i] for m in models},
                lins={m: lin for m in models if (lin := lins[m][i]) is not None},
            )
        )
    return points


def _design_all(sc: Scenario, points: list[PointRun], prog: _Progress, failures: list[str]):
    from flightval.design.recipes import design_recipe

    designs: dict[tuple[int, int], Any] = {}
    step = prog.stage("design", len(sc["design"]) * len(points))
    for di, spec in enumerate(sc["design"]):
        for p in points:
            if p.trimmed:
                try:
                    d = design_recipe(spec["recipe"], p.lins["casadi"], **spec["params"])
                except (CheckFailed, ValueError, np.linalg.LinAlgError) as exc:
                    failures.append(f"design {spec['recipe']} at {p.label}: {exc}")
                else:
                    designs[(di, p.index)] = d
                    if not d.stable:
                        worst = float(np.max(d.poles.real))
                        failures.append(
                            f"design {spec['recipe']} at {p.label}: closed loop unstable "
                            f"(max Re(pole) = {worst:.4g} 1/s)"
                        )
            step()
    return designs


def _check_all(sc, points, designs, run_dir: Path, prog, failures) -> list[PointChecks]:
    checks = []
    plots = sc["output"]["plots"]
    settings = _settings(sc)
    loops = {key: d for key, d in designs.items() if d.method != "kalman-estimator"}
    step = prog.stage("robustness checks + margins", len(loops))
    for (_, pi), design in loops.items():
        p = points[pi]
        pc = check_design(
            design,
            p.lins["casadi"],
            sc["bounds"],
            point=p.label,
            jsbsim_lin=p.lins.get("jsbsim"),
            plot_dir=run_dir / "figures" if plots else None,
            requirements=settings,
        )
        checks.append(pc)
        failures += [v.summary() for v in pc.failed]
        step()
    return checks


def _flying_qualities(sc: Scenario, points, designs, prog, failures) -> list:
    """Flying qualities of the augmented aircraft at every designed point, on each model's
    linearisation: the controllers flown there, closed around that model's airframe
    (``flightval.requirements.aircraft_loop``), judged against MIL-F-8785C."""
    from flightval.design.controller import combine_controllers
    from flightval.requirements.aircraft_loop import point_flying_qualities

    settings = _settings(sc)
    flown = _flown_designs(sc)
    # Designs that clash (e.g. a sweep of one recipe with the simulation off) are judged one by
    # one; otherwise the controllers flown together are judged together.
    groups = [flown] if _command_clash(sc, flown) is None else [[di] for di in flown]
    out = []
    todo = [
        (p, m, g)
        for p in points
        for g in groups
        if p.trimmed and g and all((di, p.index) in designs for di in g)
        for m in p.lins
    ]
    step = prog.stage("flying qualities", len(todo))
    for p, model_name, group in todo:
        ctrl = combine_controllers([designs[(di, p.index)].controller for di in group])
        fq = point_flying_qualities(
            p.lins[model_name], ctrl, settings, point=p.label, model=model_name
        )
        if len(groups) > 1:
            label = f"{sc['design'][group[0]]['recipe']}#{group[0]}"
            fq = fq.with_verdicts(tuple(v.at(design=label) for v in fq.verdicts))
        fq = fq.with_verdicts(tuple(apply_policy(v, settings) for v in fq.verdicts))
        failures += [v.summary() for v in fq.verdicts if v.fails_run]
        out.append(fq)
        step()
    return out


def _collect_verdicts(checks, fq, sims, schedule_verdicts=()) -> list[RequirementVerdict]:
    """Every requirement verdict of the run once, in the order of the chain."""
    seen: set[int] = set()
    out: list[RequirementVerdict] = []
    groups = [c.verdicts for c in checks] + [f.verdicts for f in fq]
    groups += [tuple(schedule_verdicts)] + [s.verdicts for s in sims]
    for group in groups:
        for v in group:
            if id(v) not in seen:
                seen.add(id(v))
                out.append(v)
    return out


def _schedules(sc, run_dir: Path, workers: int, prog, failures) -> tuple[list[dict], list]:
    """The gain-schedule checks, and one verdict per schedule: every neighbour pair's ΔA/ΔB/ΔC
    bound (first order and exact) met, i.e. the worst pair margin >= 0 dB."""
    if not sc["schedule"]["enabled"]:
        return [], []
    from flightval.requirements.verdict import judge
    from flightval.schedule.run import run_schedule, scheduled_settings

    out, verdicts = [], []
    settings = _settings(sc)
    chosen = scheduled_settings(sc)
    step = prog.stage("gain-schedule check", len(chosen))
    for s in chosen:
        res = run_schedule(s, workers=workers, out_dir=run_dir / "schedule" / s.name)
        d = res.to_dict()
        out.append(d)
        margins = [p["worst_margin_db"] for p in d["pairs"] if p["worst_margin_db"] is not None]
        unresolved = "; ".join(d["unresolved"])
        v = judge(
            f"schedule_pairs_{s.recipe}",
            min(margins) if margins else math.nan,
            0.0,
            ">=",
            "dB",
            f"gain schedule of {s.recipe}: every neighbour pair's plant variation (first order "
            f"and exact) inside the robustness bound of each design, worst margin >= 0 dB "
            f"({d['n_pairs'] - d['n_pairs_failed']} of {d['n_pairs']} pairs pass)",
            "Stevens & Lewis, Aircraft Control and Simulation, parameter-variation bound "
            "(ΔA/ΔB/ΔC between schedule points)",
            note=f"unresolved: {unresolved}" if unresolved else "",
            details={"n_pairs": d["n_pairs"], "n_pairs_failed": d["n_pairs_failed"]},
        )
        v = apply_policy(replace(v, passed=bool(d["passed"])), settings)
        verdicts.append(v)
        if v.fails_run:
            failures.append(v.summary())
        step()
    return out, verdicts


def _commands(sc: Scenario) -> list:
    from flightval.simulate import commands as cmd

    out: list[cmd.Command] = []
    for c in sc["simulation"]["command"]:
        kind, sig, amp = c["kind"], c["channel"], c["amplitude"]
        if kind == "none" or amp == 0.0:
            continue
        if kind == "step":
            out.append(cmd.Step(sig, amp, c["start_s"]))
        elif kind == "doublet":
            out.append(cmd.Doublet(sig, amp, c["start_s"], c["width_s"]))
        elif kind == "ramp":
            out.append(cmd.Ramp(sig, amp / c["width_s"], c["start_s"], c["start_s"] + c["width_s"]))
        elif kind == "bank_to_bank":
            out.append(cmd.BankToBank(sig, amp, c["start_s"], c["width_s"]))
    return out


def _command_clash(sc: Scenario, indices) -> tuple[int, int, str] | None:
    """The first two designs among ``indices`` that command the same surface, or None."""
    from flightval.design.recipes import RECIPE_COMMANDS

    owner: dict[str, int] = {}
    for di in indices:
        for surface in RECIPE_COMMANDS[sc["design"][di]["recipe"]]:
            if surface in owner:
                return owner[surface], di, surface
            owner[surface] = di
    return None


def _flown_designs(sc: Scenario) -> list[int]:
    """Indices of the [[design]] entries whose controllers fly together in simulations."""
    chosen = sc["simulation"]["designs"] or range(len(sc["design"]))
    return [di for di in chosen if sc["design"][di]["recipe"] != "aoa_estimator"]


def _sim_controller(sc: Scenario, designs: dict, point_index: int, node_index=None):
    """The controllers flown at a point, side by side.

    With ``node_index``, scheduled designs take the controller of that grid node and the
    others keep the point's own (the blend of a schedule then only moves the scheduled ones).
    """
    ctrls = []
    for di in _flown_designs(sc):
        scheduled = sc["design"][di]["scheduled"] and node_index is not None
        ctrls.append(designs[(di, node_index if scheduled else point_index)].controller)
    return combine_controllers(ctrls)


def _sim_schedule(sc: Scenario, points: list[PointRun], designs: dict, point_index: int):
    """The controllers of every grid node as a schedule on (vt, alt), or None.

    Used when the scenario flies scheduled gains, at least one flown design is scheduled and
    every grid node was designed.
    """
    flown = _flown_designs(sc)
    if not sc["simulation"]["scheduled"] or not any(sc["design"][d]["scheduled"] for d in flown):
        return None
    from flightval.simulate.config import ControllerSchedule

    vts, alts = sc["envelope"]["vt_fps"], sc["envelope"]["alt_ft"]
    if len(vts) * len(alts) < 2 or sorted(vts) != list(vts) or sorted(alts) != list(alts):
        return None
    if any((di, p.index) not in designs for di in flown for p in points):
        return None
    index = {(p.condition.vt_fps, p.condition.alt_ft): p.index for p in points}
    order = [index[(v, a)] for v in vts for a in alts]
    return ControllerSchedule(
        tuple(vts),
        tuple(alts),
        tuple(_sim_controller(sc, designs, point_index, i) for i in order),
        tuple(points[i].trims["casadi"] for i in order),
    )


def _estimator(sc: Scenario, designs: dict, point_index: int):
    for di, spec in enumerate(sc["design"]):
        if spec["recipe"] == "aoa_estimator" and (di, point_index) in designs:
            return designs[(di, point_index)]
    return None


def run_estimator_on(est_design, res, seed: int) -> dict:
    """Run the α/gust Kalman estimator as sampled software over a nonlinear run's signals.

    Measurements nz [g] and q [rad/s] (deviations from the calm-air trim) get white noise
    of the estimator's assumed intensities (continuous intensities, so the per-sample standard
    deviation is sqrt(R / dt)); the elevator input is the actuator command (the estimator
    models the actuator itself).
    Returns the RMS and peak of α̂ - α [rad] after the first second.
    """
    from flightval.simulate.config import discretize_controller

    ctrl = est_design.controller
    ad, bd, cd, dd = discretize_controller(ctrl, res.dt_s, "zoh")
    rng = np.random.default_rng(seed)
    nz_trim = res.trim_outputs[0] if res.trim_outputs is not None else res.y[0, 0]
    nz = res.y[:, 0] - nz_trim
    q = res.x[:, 7] - res.x[0, 7]
    de = res.u_cmd[:, 1] - res.u_cmd[0, 1]
    std = np.array([est_design.parameters["nz_noise_g"], est_design.parameters["q_noise_rps"]])
    meas = np.column_stack([nz, q]) + rng.standard_normal((len(nz), 2)) * std / math.sqrt(res.dt_s)
    v = np.column_stack([meas, de])
    xc = np.zeros(ad.shape[0])
    est = np.zeros((len(nz), cd.shape[0]))
    for k in range(len(nz)):
        est[k] = cd @ xc + dd @ v[k]
        xc = ad @ xc + bd @ v[k]
    alpha_err = est[:, 0] - (res.x[:, 1] - res.x[0, 1])
    skip = round(1.0 / res.dt_s)
    tail = alpha_err[skip:] if len(alpha_err) > skip else alpha_err
    return {
        "alpha_error_rms_rad": float(np.sqrt(np.mean(tail**2))),
        "alpha_error_peak_rad": float(np.max(np.abs(tail))),
        "alpha_rms_rad": float(np.sqrt(np.mean((res.x[skip:, 1] - res.x[0, 1]) ** 2))),
        "predicted_alpha_error_rms_rad": est_design.choice.get("alpha_rms_error_rad"),
    }


def _log_metadata(sc: Scenario, p: PointRun, model_name: str, seed, dt_s: float, ctrl, checks):
    """The MCAP metadata records of one run: run, scenario, trim, linear model, controller,
    the robustness verdicts of its point."""
    from flightval.flightlog import run_metadata

    point_checks = [c.to_dict() for c in checks if c.point == p.label]
    lin = p.lins.get(model_name)
    return {
        "run": run_metadata(
            scenario=sc.name, point=p.label, model=model_name, seed=seed, dt_s=dt_s
        ),
        "scenario": {"toml": sc.text, "validated": sc.to_json()},
        "trim": {"json": json.dumps(to_jsonable(p.trims[model_name].to_dict()))},
        "linear_model": {"json": json.dumps(to_jsonable(lin.to_dict() if lin else None))},
        "controller": {"json": json.dumps(to_jsonable(ctrl.to_dict()))},
        "verdicts": {"json": json.dumps(to_jsonable(point_checks))},
    }


def _gust_parameters(sim: dict, alt_ft: float):
    """Dryden parameters of a run from the scenario's [simulation] table (None: calm air)."""
    from flightval.turbulence import dryden_parameters

    if sim["gust"] == "none" and sim["gust_sigma_fps"] == 0:
        return None
    return dryden_parameters(
        max(alt_ft, 0.0),
        None if sim["gust_sigma_fps"] > 0 else sim["gust"],
        sigma_fps=sim["gust_sigma_fps"] or None,
        length_ft=sim["gust_scale_ft"] or None,
    )


def _sim_model(sc: Scenario, name: str, cfg):
    """The model a run flies, built once per process (JSBSim at the run's step)."""
    from flightval.models import cached_model

    kw = {"dt_s": cfg.dt_s / cfg.jsbsim_substeps} if name == "jsbsim" else {}
    return cached_model(name, sc["aircraft"]["name"], **kw)


def _run_model(model, model_name: str, p: PointRun, controller, cfg, commands, gust, seed):
    """One closed-loop run of a model from its trim at the point."""
    from flightval.simulate.runner import simulate_casadi, simulate_jsbsim

    if model_name == "casadi":
        return simulate_casadi(
            model, p.trims["casadi"], controller, cfg, commands=commands, gust=gust, seed=seed
        )
    return simulate_jsbsim(
        model, p.condition, controller, cfg, commands=commands, gust=gust, seed=seed
    )


def _linear_consistency(lin, ctrl, params, cfg, res) -> dict:
    """Gust-only RMS of alpha, q, nz: the linear closed loop's steady-state prediction
    (Lyapunov) beside what the nonlinear run measured (after the first 2 s)."""
    from flightval.simulate.linear_check import linear_gust_rms

    try:
        pred = linear_gust_rms(lin, ctrl, params, cfg)
    except (CheckFailed, InputError, ValueError, np.linalg.LinAlgError) as exc:
        return {"error": str(exc)}
    t_from = min(2.0, cfg.duration_s / 2)
    measured = {s: float(res.rms_deviation(s, t_from_s=t_from)) for s in pred.rms}
    return {"predicted_rms": pred.rms, "measured_rms": measured, "gust_only": True}


def _calm_response(sc: Scenario, p, model_name: str, model, flown, cfg, commands, run_dir, meta):
    """The calm-air command response at a point: the scenario's commands, no gust, no sensor
    noise; logged beside the gusty runs, replayed for step metrics and judged against the
    ``[requirements]`` limits of every channel commanded by a step."""
    from flightval.flightlog import log_file_name, read_log, write_run_log
    from flightval.replay import analyze_log
    from flightval.requirements.response import command_response_verdicts
    from flightval.simulate.config import SensorSpec

    calm_cfg = replace(cfg, sensors=SensorSpec())
    res = _run_model(model, model_name, p, flown, calm_cfg, commands, None, 0)
    path = run_dir / "logs" / log_file_name(sc.name, p.label, model_name, "calm")
    write_run_log(path, dt_s=cfg.dt_s, channels=res.channels(), events=res.events, metadata=meta)
    tracking = analyze_log(read_log(path)).to_dict()["tracking"]
    steps = [
        _REFERENCE_FIELDS[c["channel"]]
        for c in sc["simulation"]["command"]
        if c["kind"] == "step" and c["amplitude"] != 0.0
    ]
    settings = _settings(sc)
    verdicts = [
        apply_policy(v.at(point=p.label, model=model_name), settings)
        for v in command_response_verdicts(tracking, steps, settings)
    ]
    first: dict[str, Any] = next((m for m in tracking if m["channel"] in steps), {})
    return {
        "log": str(path),
        "departed": res.departed,
        **{k: first.get(k) for k in _RESPONSE_KEYS},
        "channels": {m["channel"]: {k: m.get(k) for k in _RESPONSE_KEYS} for m in tracking},
        "verdicts": verdicts,
    }


_RESPONSE_KEYS = ("rise_time_s", "overshoot_pct", "settling_time_s", "steady_state_error")
#: Scenario command channel -> the /reference field (and response field) it is logged as.
_REFERENCE_FIELDS = {"q": "q_rps", "phi": "phi_rad", "beta": "beta_rad", "nz": "nz_g",
                     "alpha": "alpha_rad"}  # fmt: skip


def _gust_response(res, cfg, p, model_name: str, sc: Scenario) -> list:
    """Verdicts of a gust-only run: RMS deviations (after the first 2 s) and surface peaks."""
    from flightval.requirements.response import gust_response_verdicts, surface_peaks

    surfaces = ("elevator", "aileron", "rudder")
    t_from = min(2.0, cfg.duration_s / 2)
    rms = {
        "alpha_rad": res.rms_deviation("alpha", t_from),
        "q_rps": res.rms_deviation("q", t_from),
        "nz_g": res.rms_deviation("nz", t_from),
    }
    peaks = surface_peaks(res.t_s, {s: res.surfaces_deg[:, k] for k, s in enumerate(surfaces)})
    limits = dict(zip(surfaces, cfg.actuators.limits_deg, strict=True))
    rates = dict(zip(surfaces, cfg.actuators.rate_limits_dps, strict=True))
    settings = _settings(sc)
    return [
        apply_policy(v.at(point=p.label, model=model_name), settings)
        for v in gust_response_verdicts(rms, peaks, limits, rates, settings)
    ]


def _simulate(sc: Scenario, points, designs, checks, run_dir: Path, prog, failures) -> list[SimRun]:
    from flightval.flightlog import log_file_name, read_log, write_run_log
    from flightval.replay import analyze_log
    from flightval.simulate.config import SensorSpec, SimConfig
    from flightval.simulate.runner import make_gust

    sim = sc["simulation"]
    if not sim["enabled"]:
        return []
    chosen = sim["points"] or [p.index for p in points]
    noise = {"alpha": 0.1 * DEG, "q": 0.05 * DEG, "nz": 0.01} if sim["sensor_noise"] else {}
    commands = _commands(sc)
    runs: list[SimRun] = []
    jobs = [(pi, m, s) for pi in chosen for m in sim["models"] for s in sim["seeds"]]
    step = prog.stage("nonlinear simulation + log", len(jobs))
    models: dict[str, Any] = {}
    flown_at: dict[int, Any] = {}  # point index -> the controller or schedule flown there
    calm: dict[tuple[int, str], dict] = {}  # (point, model) -> calm-air command response
    for pi, model_name, seed in jobs:
        p = points[pi]
        if not p.trimmed or model_name not in p.lins:
            failures.append(f"simulation {model_name} at {p.label}: no trim to start from")
            step()
            continue
        try:
            ctrl = _sim_controller(sc, designs, pi)
        except (ValueError, KeyError) as exc:
            failures.append(f"simulation at {p.label}: no controller ({exc})")
            step()
            continue
        if pi not in flown_at:
            schedule = _sim_schedule(sc, points, designs, pi)
            flown_at[pi] = schedule if schedule is not None else ctrl
        flown = flown_at[pi]
        cfg = SimConfig(
            duration_s=sim["duration_s"],
            dt_s=1.0 / sim["controller_rate_hz"],
            sensors=SensorSpec(
                noise_std={k: v for k, v in noise.items() if k in ctrl.measurements}
            ),
        )
        params = _gust_parameters(sim, p.condition.alt_ft)
        gust = (
            make_gust(p.condition.vt_fps, p.condition.alt_ft, cfg, seed, params=params)
            if params is not None
            else None
        )
        if model_name not in models:
            models[model_name] = _sim_model(sc, model_name, cfg)
        meta = _log_metadata(sc, p, model_name, seed, cfg.dt_s, ctrl, checks)
        if commands and (pi, model_name) not in calm:
            calm[(pi, model_name)] = _calm_response(
                sc, p, model_name, models[model_name], flown, cfg, commands, run_dir, meta
            )
        res = _run_model(models[model_name], model_name, p, flown, cfg, commands, gust, seed)
        path = run_dir / "logs" / log_file_name(sc.name, p.label, model_name, seed)
        origin = sc["output"]["geodetic_origin"]
        write_run_log(
            path,
            dt_s=cfg.dt_s,
            channels=res.channels(),
            events=res.events,
            metadata=meta,
            geodetic_origin=tuple(origin) if origin else None,
        )
        metrics = analyze_log(read_log(path)).to_dict()
        linear = None
        gust_verdicts: list = []
        if params is not None and not res.departed:
            gust_only = res
            if commands:  # the consistency check is on the gust-only response
                gust_only = _run_model(
                    models[model_name], model_name, p, flown, cfg, (), gust, seed
                )
            linear = _linear_consistency(p.lins["casadi"], ctrl, params, cfg, gust_only)
            gust_verdicts = _gust_response(gust_only, cfg, p, model_name, sc)
        est = _estimator(sc, designs, pi)
        est_result = run_estimator_on(est, res, seed) if est is not None else None
        if res.departed:
            failures.append(
                f"simulation {model_name} at {p.label} seed {seed}: departed at "
                f"{res.departure_time_s:.2f} s ({res.departure_reason})"
            )
        runs.append(
            SimRun(
                p.label,
                model_name,
                seed,
                str(path),
                res.departed,
                res.departure_reason,
                metrics,
                linear,
                est_result,
                res.wall_time_s,
                command_response=calm.get((pi, model_name)),
                gust_response=tuple(gust_verdicts),
            )
        )
        step()
    for (pi, model_name), cr in calm.items():
        if cr["departed"]:
            failures.append(f"calm-air run {model_name} at {points[pi].label}: departed")
    return runs


def _monte_carlo(
    sc, points, designs, checks, run_dir: Path, workers, scheduler, prog, failures
) -> dict | None:
    sim = sc["simulation"]
    n = sim["monte_carlo_runs"]
    if not sim["enabled"] or n == 0:
        return None
    from flightval.flightlog import log_file_name
    from flightval.simulate.config import SimConfig
    from flightval.simulate.montecarlo import MonteCarloCase, run_monte_carlo
    from flightval.turbulence import child_seed

    chosen = sim["points"] or [p.index for p in points]
    cfg = SimConfig(duration_s=sim["duration_s"], dt_s=1.0 / sim["controller_rate_hz"])
    cases = []
    for pi in chosen:
        p = points[pi]
        if not p.trimmed:
            continue
        ctrl = _sim_controller(sc, designs, pi)
        commands = tuple(c for c in _commands(sc) if c.signal in ctrl.references)
        for model_name in sim["models"]:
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
                        turbulence=_gust_parameters(sim, p.condition.alt_ft),
                        commands=commands,
                        config=cfg,
                        log_path=str(run_dir / "logs" / "montecarlo" / name),
                        log_metadata=_log_metadata(
                            sc, p, model_name, f"mc{k}", cfg.dt_s, ctrl, checks
                        ),
                    )
                )
    prog.say(f"Monte Carlo: {len(cases)} runs on {workers} worker(s)")
    res = run_monte_carlo(cases, workers=workers, scheduler=scheduler, progress=prog.enabled)
    out = res.to_dict()
    for r in res.failures:
        failures.append(f"Monte Carlo run {r.get('case_id')}: {r.get('error', 'failed')}")
    departed = [r for r in res.records if r.get("departed")]
    failures += [f"Monte Carlo run {r['case_id']} departed" for r in departed]
    return out


def model_differences(points: list[PointRun], sims: list[SimRun]) -> list[dict]:
    """CasADi vs JSBSim at each point: trim differences and, per seed, the differences of the
    two nonlinear runs' logged responses (JSBSim minus CasADi)."""
    from flightval.flightlog import read_log
    from flightval.replay import compare_logs

    out = []
    for p in points:
        tc, tj = p.trims.get("casadi"), p.trims.get("jsbsim")
        if tc is None or tj is None or not (tc.converged and tj.converged):
            continue
        entry: dict[str, Any] = {
            "point": p.label,
            "trim": {
                "alpha_deg": (tj.x[1] - tc.x[1]) / DEG,
                "theta_deg": (tj.x[4] - tc.x[4]) / DEG,
                "elevator_deg": tj.u[1] - tc.u[1],
                "throttle": tj.u[0] - tc.u[0],
            },
            "runs": [],
        }
        by_seed: dict[int, dict[str, SimRun]] = {}
        for s in sims:
            if s.point == p.label:
                by_seed.setdefault(s.seed, {})[s.model] = s
        for seed, pair in sorted(by_seed.items()):
            if {"casadi", "jsbsim"} <= set(pair):
                cmp = compare_logs(
                    read_log(pair["casadi"].log_path), read_log(pair["jsbsim"].log_path)
                )
                entry["runs"].append({"seed": seed, **cmp.to_dict()})
        out.append(entry)
    return out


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
    workers : processes for the schedule check and Monte Carlo runs
    scheduler : Dask scheduler address for Monte Carlo runs (e.g. 'tcp://127.0.0.1:8786')
    log_dir : overrides the scenario's ``output.log_dir``
    progress : progress bars on stderr

    Raises
    ------
    InputError
        Bad scenario content found before work starts, or no envelope point can be trimmed.
    """
    _validate_before_work(sc)
    check_scheduler(sc, scheduler)
    from flightval.paths import scenario_run_dir  # safe name, a new folder inside the base

    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    run_dir = scenario_run_dir(sc, log_dir, stamp=stamp)
    failures: list[str] = []
    timings: dict[str, float] = {}
    models = list(dict.fromkeys(["casadi", *sc["envelope"]["models"], *sc["simulation"]["models"]]))
    try:
        with _Progress(progress) as prog:
            t0 = time.perf_counter()
            points = _trim_points(sc, models, prog)
            timings["trim_linearize"] = time.perf_counter() - t0
            for p in points:
                for m, t in p.trims.items():
                    if not t.converged:
                        failures.append(f"trim {m} at {p.label}: cannot trim: {t.message}")
            if not any(p.trimmed for p in points):
                raise sc.error(
                    "envelope.vt_fps",
                    "no envelope point can be trimmed on the CasADi model "
                    f"({points[0].trims['casadi'].message})",
                    "flight conditions inside the F-16 envelope (e.g. vt_fps 300-900 at "
                    "alt_ft 0-30000)",
                )
            t0 = time.perf_counter()
            designs = _design_all(sc, points, prog, failures)
            timings["design"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            checks = _check_all(sc, points, designs, run_dir, prog, failures)
            timings["checks"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            fq = _flying_qualities(sc, points, designs, prog, failures)
            timings["flying_qualities"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            schedules, schedule_verdicts = _schedules(sc, run_dir, workers, prog, failures)
            timings["schedule"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            sims = _simulate(sc, points, designs, checks, run_dir, prog, failures)
            timings["simulation"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            mc = _monte_carlo(
                sc, points, designs, checks, run_dir, workers, scheduler, prog, failures
            )
            timings["monte_carlo"] = time.perf_counter() - t0
        verdicts = _collect_verdicts(checks, fq, sims, schedule_verdicts)
        counted = (
            {id(v) for c in checks for v in c.failed}
            | {id(v) for f in fq for v in f.verdicts if v.fails_run}
            | {id(v) for v in schedule_verdicts}
        )
        failures += [v.summary() for v in verdicts if v.fails_run and id(v) not in counted]
        differences = model_differences(points, sims)
        recipes = [spec["recipe"] for spec in sc["design"]]
        design_summary: dict[str, dict[str, dict]] = {}
        for di, recipe in enumerate(recipes):
            key = recipe if recipes.count(recipe) == 1 else f"{recipe}#{di}"
            design_summary[key] = {
                points[pi].label: _design_summary(d) for (dj, pi), d in designs.items() if dj == di
            }
        results_path = run_dir / "results.json"
        result = RunResult(
            scenario=sc.name,
            run_dir=run_dir,
            passed=not failures,
            failures=tuple(failures),
            points=tuple(points),
            designs=design_summary,
            checks=tuple(checks),
            schedules=tuple(schedules),
            simulations=tuple(sims),
            monte_carlo=mc,
            report_path=None,
            results_path=results_path,
            timings_s=timings,
            model_differences=tuple(differences),
            flying_qualities=tuple(f.to_dict() for f in fq),
            verdicts=tuple(verdicts),
        )
        report_path = None
        if sc["output"]["report"] != "none":
            kind = sc["output"]["report"]
            report_path = run_dir / ("report.html" if kind == "html" else "report.md")
            build_report(sc, result).write(report_path, kind=kind)
        result = RunResult(**{**result.__dict__, "report_path": report_path})
        results_path.write_text(json.dumps(to_jsonable(result.to_dict()), indent=1))
    except BaseException as exc:
        # a signal (RunAborted, KeyboardInterrupt), bad input found late or a crash, in a stage
        # or while writing the report: results.json marked aborted, the finished logs kept
        from flightval.abort import mark_stopping

        mark_stopping()
        _abort_results(run_dir, sc, exc, failures)
        raise
    return result


def _abort_results(run_dir: Path, sc: Scenario, exc: BaseException, failures: list[str]) -> None:
    """``_write_aborted``, never masking the exception that stopped the run."""
    try:
        _write_aborted(run_dir, sc, exc, failures)
    except Exception as err:  # the original exception goes on; say why no results.json
        import sys

        sys.stderr.write(f"flightval: could not write the aborted results.json: {err}\n")


def _log_state(path: Path) -> str:
    """'complete', 'interrupted' (finished early: an error event 'run aborted' closes it) or
    'unfinished' (no summary/footer: salvage with ``flightval log recover``)."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            if reader.get_summary() is None:
                return "unfinished"
            for _, _, msg in reader.iter_messages(topics=["/events"]):
                if b"run aborted" in msg.data:
                    return "interrupted"
    except Exception:  # any damage (McapError, zstd, truncation): not readable as is
        return "unfinished"
    return "complete"


def _write_aborted(run_dir: Path, sc: Scenario, exc: BaseException, failures: list[str]) -> None:
    """results.json of a run that stopped early (bad input found late, SIGINT/SIGTERM, a crash):
    what failed so far and the logs already finished, so that nothing done is lost.

    ``aborted`` is the signal's name ('SIGINT', 'SIGTERM') for a run stopped by a signal, else
    'ExceptionType: message'. ``logs`` are the readable logs (``interrupted_logs`` among them:
    runs cut short, closed with a 'run aborted' error event); ``unfinished_logs`` have no
    footer (``flightval log recover``). The payload is also set on the exception
    (``exc.results``, ``exc.run_dir``) for the CLI to print.
    """
    from flightval.abort import EXIT_CODES, abort_signal_name

    signal_name = abort_signal_name(exc)
    found = sorted((run_dir / "logs").rglob("*.mcap")) if run_dir.exists() else []
    states = {str(p): _log_state(p) for p in found}
    unfinished = [p for p, st in states.items() if st == "unfinished"]
    payload = {
        "scenario": sc.name,
        "passed": False,
        "aborted": signal_name or f"{type(exc).__name__}: {exc}",
        "exit_code": EXIT_CODES.get(signal_name) if signal_name else None,
        "run_dir": str(run_dir),
        "results": str(run_dir / "results.json"),
        "failures": list(failures),
        "logs": [p for p, st in states.items() if st != "unfinished"],
        "interrupted_logs": [p for p, st in states.items() if st == "interrupted"],
        "unfinished_logs": unfinished,
    }
    mc = getattr(exc, "monte_carlo", None)
    if mc is not None:
        payload["monte_carlo"] = mc
    if unfinished:
        payload["note"] = (
            "unfinished logs have no footer; salvage their complete chunks with "
            "`flightval log recover BROKEN.mcap -o FIXED.mcap`"
        )
    if run_dir.exists():
        (run_dir / "results.json").write_text(json.dumps(to_jsonable(payload), indent=1))
    try:
        exc.results = payload  # type: ignore[attr-defined]
        exc.run_dir = run_dir  # type: ignore[attr-defined]
    except AttributeError:  # an exception type without attributes: the file is enough
        pass


def _design_summary(d) -> dict:
    return {
        "method": d.method,
        "stable": d.stable,
        "gains": {k: float(v) for k, v in d.controller.gains.items()},
        "max_real_pole_1ps": float(np.max(d.poles.real)) if d.poles.size else None,
        "poles": [{"real": float(z.real), "imag": float(z.imag)} for z in np.sort_complex(d.poles)],
        "choice": to_jsonable(d.choice),
        "notes": list(d.notes),
    }


def _verdict_row(v: RequirementVerdict) -> tuple:
    return (
        v.status,
        v.name,
        v.point or "-",
        v.design or "-",
        v.model or "-",
        v.measured,
        f"{v.comparison} {v.required:.4g}",
        v.unit,
        v.margin,
        v.source,
    )


_VERDICT_HEADERS = (
    "status",
    "requirement",
    "point",
    "design",
    "model",
    "measured",
    "required",
    "unit",
    "margin",
    "source",
)


def requirement_tables(result: RunResult) -> dict[str, ReportTable]:
    """The requirement tables: failed and warned verdicts, the envelope map, and every verdict."""
    attention = [*result.failed_requirements, *result.warned_requirements]
    tables = {
        "attention": ReportTable(
            _VERDICT_HEADERS,
            tuple(_verdict_row(v) for v in attention),
            caption=f"Requirements not met: {len(result.failed_requirements)} FAIL (fail the "
            f"run), {len(result.warned_requirements)} WARN (reported only), of "
            f"{len(result.verdicts)} judged",
        ),
        "map": envelope_map(result),
        "all": ReportTable(
            _VERDICT_HEADERS,
            tuple(_verdict_row(v) for v in result.verdicts),
            caption="Every requirement verdict (margin: distance to the requirement, positive "
            "when met)",
        ),
    }
    return tables


def envelope_map(result: RunResult) -> ReportTable:
    """Per point and model: the flying-qualities Level reached, the worst loop-at-a-time gain
    and phase margins, the worst disk margin, and how many requirements failed or warned."""
    rows = []
    for p in result.points:
        for model in p.trims:
            here = [v for v in result.verdicts if v.point == p.label and v.model == model]
            if not here:
                continue

            def worst(prefix: str, vs=here) -> float:
                vals = [v.measured for v in vs if v.name.startswith(prefix)]
                return min(vals) if vals else math.nan

            level = next((v.measured for v in here if v.name == "fq_level"), math.nan)
            rows.append(
                (
                    p.label,
                    model,
                    f"Level {level:.0f}" if math.isfinite(level) else "-",
                    worst("margin_gain_"),
                    worst("margin_phase_"),
                    worst("disk_margin_input_gain"),
                    worst("disk_margin_output_gain"),
                    sum(v.fails_run for v in here),
                    sum(not v.passed and v.severity == "warn" for v in here),
                )
            )
    return ReportTable(
        (
            "point",
            "model",
            "flying qualities",
            "worst GM dB",
            "worst PM deg",
            "disk input dB",
            "disk output dB",
            "FAIL",
            "WARN",
        ),
        tuple(rows),
        caption="Envelope map: Level and worst margins per point and model",
    )


def summary_tables(result: RunResult) -> list[ReportTable]:
    """The tables of the terminal summary: requirements not met, the envelope map, trims,
    simulations and the CasADi-vs-JSBSim differences (the report adds every verdict)."""
    req = requirement_tables(result)
    trims = ReportTable(
        ("point", "model", "converged", "alpha deg", "theta deg", "throttle", "elevator deg"),
        tuple(
            (p.label, m, "yes" if t.converged else "NO", t.x[1] / DEG, t.x[4] / DEG, t.u[0], t.u[1])
            for p in result.points
            for m, t in p.trims.items()
        ),
        caption="Trim per point and model",
    )
    tables = [req["attention"], req["map"], trims]
    if result.simulations:
        rows = []
        for s in result.simulations:
            stats = {st["name"]: st for st in s.metrics.get("signals", [])}
            rms = {k: v.get("rms_deviation") for k, v in stats.items()}
            calm = s.command_response or {}
            rows.append(
                (
                    s.point,
                    s.model,
                    s.seed,
                    "DEPARTED" if s.departed else "ok",
                    calm.get("rise_time_s"),
                    calm.get("overshoot_pct"),
                    calm.get("settling_time_s"),
                    rms.get("alpha_rad"),
                    rms.get("nz_g"),
                    Path(s.log_path).name,
                )
            )
        tables.append(
            ReportTable(
                (
                    "point",
                    "model",
                    "seed",
                    "status",
                    "calm rise s",
                    "calm overshoot %",
                    "calm settling s",
                    "alpha rms rad",
                    "nz rms g",
                    "log",
                ),
                tuple(rows),
                caption="Closed-loop nonlinear runs: step metrics of the calm-air run (scenario "
                "commands, no gust), RMS of the gusty run (metrics from the replayed MCAP logs)",
            )
        )
    if result.model_differences:
        diff_rows = []
        for d in result.model_differences:
            t = d["trim"]
            diffs: dict[str, float] = {}
            for run in d["runs"]:
                for sd in run["differences"]:
                    key = sd["name"]
                    diffs[key] = max(diffs.get(key, 0.0), sd["rms_difference"] or 0.0)
            diff_rows.append(
                (
                    d["point"],
                    t["alpha_deg"],
                    t["theta_deg"],
                    t["elevator_deg"],
                    t["throttle"],
                    diffs.get("q_rps"),
                    diffs.get("alpha_rad"),
                    diffs.get("nz_g"),
                )
            )
        tables.append(
            ReportTable(
                (
                    "point",
                    "d alpha deg",
                    "d theta deg",
                    "d elevator deg",
                    "d throttle",
                    "rms d q rad/s",
                    "rms d alpha rad",
                    "rms d nz g",
                ),
                tuple(diff_rows),
                caption="JSBSim minus CasADi: trims, and RMS differences of the closed-loop runs",
            )
        )
    return tables


def build_report(sc: Scenario, result: RunResult) -> Report:
    """The run report: verdict, tables, σ-plots, schedule plots, time histories."""
    from flightval.flightlog import read_log
    from flightval.replay import plot_history, plot_overlay

    n_fail, n_warn = len(result.failed_requirements), len(result.warned_requirements)
    verdict = (
        f"PASS: all {len(result.verdicts)} requirements that fail the run are met"
        + (f"; {n_warn} WARN" if n_warn else "")
        if result.passed
        else f"FAIL: {len(result.failures)} failure(s), {n_fail} requirement(s) not met"
        + (f", {n_warn} WARN" if n_warn else "")
    )
    tables = summary_tables(result)
    req = requirement_tables(result)
    other = [f for f in result.failures if not f.startswith(("FAIL ", "WARN "))]
    sections = [
        ReportSection(
            "Scenario",
            (sc["scenario"]["description"] or sc.name, f"Scenario file: {sc.path}"),
        ),
        ReportSection(
            "Requirements not met",
            (
                "FAIL verdicts fail the run; WARN verdicts are reported only (requirements."
                "fail_on and requirements.judged_models say which are which).",
                *(f"Other failure: {f}" for f in other),
            ),
            tables=(req["attention"],),
        ),
        ReportSection(
            "Envelope map",
            ("Flying-qualities Level (MIL-F-8785C) and worst margins per point and model.",),
            tables=(req["map"],),
            figures=tuple(_envelope_figures(result)),
        ),
        ReportSection("Trim", tables=(tables[2],)),
        ReportSection("Designs", tables=(_design_table(result),)),
        ReportSection(
            "Requirement verdicts",
            tables=(req["all"],),
            figures=tuple(f for c in result.checks for f in c.figures),
        ),
    ]
    for s in result.schedules:
        figs = tuple(Path(f) for f in s.get("plots", []) if Path(f).exists())
        sections.append(
            ReportSection(
                f"Gain schedule: {s.get('recipe', '')}",
                (
                    f"{'PASS' if s['passed'] else 'FAIL'}: {s['n_pairs'] - s['n_pairs_failed']} "
                    f"of {s['n_pairs']} neighbour checks pass on a {len(s['grid']['vt_fps'])} x "
                    f"{len(s['grid']['alt_ft'])} grid after {s['rounds']} refinement round(s).",
                    *(f"unresolved: {u}" for u in s["unresolved"]),
                ),
                figures=figs,
            )
        )
    if result.simulations:
        fig_dir = result.run_dir / "figures"
        sim_figs: list[Path] = []
        logs = [read_log(s.log_path) for s in result.simulations[:4]]
        for log in logs[:2]:
            sim_figs.append(plot_history(log, fig_dir))
        if len(logs) > 1:
            sim_figs.append(plot_overlay(logs, fig_dir))
        consistency = [
            f"{s.point} {s.model} seed {s.seed}: linear predicted RMS "
            f"{_fmt(s.linear_rms.get('predicted_rms'))}, nonlinear measured "
            f"{_fmt(s.linear_rms.get('measured_rms'))}"
            for s in result.simulations
            if s.linear_rms and "predicted_rms" in s.linear_rms
        ]
        estimator = [
            f"{s.point} {s.model} seed {s.seed}: alpha estimation error RMS "
            f"{s.estimator['alpha_error_rms_rad'] / DEG:.3g} deg (Kalman prediction "
            f"{(s.estimator['predicted_alpha_error_rms_rad'] or math.nan) / DEG:.3g} deg)"
            for s in result.simulations
            if s.estimator
        ]
        sections.append(
            ReportSection(
                "Nonlinear simulation",
                tuple(consistency + estimator),
                tables=(tables[3],),
                figures=tuple(sim_figs),
            )
        )
    diff_tables = tuple(t for t in tables if t.caption.startswith("JSBSim minus"))
    if diff_tables:
        sections.append(
            ReportSection(
                "CasADi vs JSBSim",
                (
                    "The two models differ in aerodynamic data, engine deck and mass model; "
                    "the model-form checks above turn the difference of their linearisations "
                    "into an uncertainty bound m(w).",
                ),
                tables=diff_tables,
            )
        )
    if result.monte_carlo:
        mc = result.monte_carlo
        sections.append(
            ReportSection(
                "Monte Carlo",
                (
                    f"{mc['n_ok']} of {mc['n_cases']} runs completed, "
                    f"{mc['runs_per_s']:.2f} runs/s "
                    f"on {mc['workers']} worker(s) ({mc['executor']})",
                ),
            )
        )
    return Report(f"flightval run: {sc.name}", verdict, tuple(sections))


def _design_table(result: RunResult) -> ReportTable:
    """Each design at each point: method, named gains and closed-loop poles of the design loop."""

    def pole(z: dict) -> str:
        re_, im = z["real"], z["imag"]
        if im < 0:
            return ""
        return f"{re_:.3g}" if im == 0 else f"{re_:.3g} ± {im:.3g}j"

    rows = []
    for name, by_point in result.designs.items():
        for label, d in by_point.items():
            gains = ", ".join(f"{k} {v:.4g}" for k, v in d["gains"].items())
            poles = ", ".join(p for p in (pole(z) for z in d.get("poles", [])) if p)
            rows.append((name, label, d["method"], gains or "-", poles))
    return ReportTable(
        ("design", "point", "method", "gains", "closed-loop poles 1/s"),
        tuple(rows),
        caption="Designs per point (poles of the design loop: design plant and controller)",
    )


def _envelope_figures(result: RunResult) -> list[Path]:
    """Envelope maps (VT x altitude) of the Level and worst phase margin, one per model."""
    if not result.verdicts or not result.points:
        return []
    from flightval.requirements.plots import plot_envelope_map

    fig_dir = result.run_dir / "figures"
    return [
        plot_envelope_map(result.points, result.verdicts, model, fig_dir)
        for model in dict.fromkeys(v.model for v in result.verdicts if v.model)
    ]


def _fmt(d: dict | None) -> str:
    if not d:
        return "-"
    return ", ".join(f"{k} {v:.3g}" for k, v in d.items())


def terminal_summary(result: RunResult) -> str:
    """The summary printed at the end of ``flightval run``."""
    tables = "\n\n".join(text_table(t) for t in summary_tables(result))
    n_warn = len(result.warned_requirements)
    status = "PASS" if result.passed else f"FAIL ({len(result.failures)} failures)"
    status += f", {len(result.verdicts)} requirements judged" + (
        f", {n_warn} WARN (see the first table)" if n_warn else ""
    )
    lines = [f"result: {status}"]
    lines += [f"  - {f}" for f in result.failures[:20]]
    if len(result.failures) > 20:
        lines.append(f"  ... {len(result.failures) - 20} more in results.json")
    lines.append(f"report: {result.report_path}")
    lines.append(f"results: {result.results_path}")
    lines += [f"log: {s.log_path}" for s in result.simulations]
    return tables + "\n\n" + "\n".join(lines)
