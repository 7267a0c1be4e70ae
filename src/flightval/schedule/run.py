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
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flightval.analysis.verdict import BoundCheck
from flightval.design.recipes import validate_recipe
from flightval.errors import InputError
from flightval.schedule.check import check_pair, model_form_point
from flightval.schedule.gains import GainSchedule
from flightval.schedule.points import NOT_A_CONTROLLER, design_batch, init_worker

__all__ = [
    "PairCheck",
    "PointDesign",
    "ScheduleResult",
    "ScheduleSettings",
    "default_omega",
    "make_executor",
    "run_schedule",
    "settings_from_scenario",
]


def default_omega(n: int = 80) -> np.ndarray:
    """Default frequency grid: n points log-spaced from 0.01 to 1000 rad/s."""
    return np.logspace(-2.0, 3.0, n)


@dataclass(frozen=True)
class ScheduleSettings:
    """What to schedule and check.

    Attributes
    ----------
    vt_fps, alt_ft : initial grid [ft/s], [ft]
    recipe, params : design recipe and its keyword parameters
    xcg : c.g. [fraction cbar];  gamma_rad : flight-path angle [rad]
    aircraft : bundled aircraft name or folder
    refine : add midpoints where a pair fails
    min_spacing_vt_fps, min_spacing_alt_ft : refinement never makes a spacing smaller [ft/s], [ft]
    model_form : also check CasADi vs JSBSim at every node
    omega_rps : frequency grid of the bounds [rad/s]
    max_rounds : refinement rounds at most
    name : label of this schedule, used as the stem of its output files (default
        'schedule_<recipe>')
    nonsquare_rule : verdict of a pair whose plant is non-square (or G_i singular on the grid):
        'exact' (the exact closed-loop checks decide; the additive bound is reported) or
        'additive' (the additive small-gain bound must pass as well)
    """

    vt_fps: tuple[float, ...]
    alt_ft: tuple[float, ...]
    recipe: str
    params: dict = field(default_factory=dict)
    xcg: float = 0.35
    gamma_rad: float = 0.0
    aircraft: str = "f16"
    refine: bool = True
    min_spacing_vt_fps: float = 25.0
    min_spacing_alt_ft: float = 2500.0
    model_form: bool = False
    omega_rps: tuple[float, ...] = tuple(default_omega())
    max_rounds: int = 8
    nonsquare_rule: str = "exact"
    name: str = ""

    @property
    def label(self) -> str:
        return self.name or f"schedule_{self.recipe}"

    def __post_init__(self) -> None:
        if self.nonsquare_rule not in ("exact", "additive"):
            raise InputError(
                f"nonsquare_rule {self.nonsquare_rule!r}: unknown; allowed: exact, additive"
            )
        if not self.vt_fps or not self.alt_ft:
            raise InputError("schedule: vt_fps and alt_ft need at least one value each")

    def to_dict(self) -> dict:
        return {
            "vt_fps": list(self.vt_fps),
            "alt_ft": list(self.alt_ft),
            "recipe": self.recipe,
            "params": dict(self.params),
            "xcg": self.xcg,
            "gamma_rad": self.gamma_rad,
            "aircraft": self.aircraft,
            "refine": self.refine,
            "min_spacing_vt_fps": self.min_spacing_vt_fps,
            "min_spacing_alt_ft": self.min_spacing_alt_ft,
            "model_form": self.model_form,
            "n_omega": len(self.omega_rps),
            "omega_min_rps": min(self.omega_rps),
            "omega_max_rps": max(self.omega_rps),
            "max_rounds": self.max_rounds,
            "nonsquare_rule": self.nonsquare_rule,
            "name": self.label,
        }


def settings_from_scenario(scenario, omega_rps: Iterable[float] | None = None) -> list:
    """One :class:`ScheduleSettings` per ``[[design]]`` entry and c.g. of a loaded scenario.

    The c.g. values are ``schedule.xcg`` (one schedule each, files named
    ``schedule_<recipe>_xcg<value>``), or ``aircraft.xcg`` when that list is empty.

    Raises
    ------
    InputError
        When the scenario has no ``[[design]]`` entry (naming the file).
    """
    cfg = scenario.config
    env, sch, bounds = cfg["envelope"], cfg["schedule"], cfg["bounds"]
    if not cfg["design"]:
        raise InputError(
            f"{scenario.path}: key 'design': a schedule needs at least one [[design]] table; "
            "allowed: [[design]] with recipe = 'pitch_rate_cas' | 'lateral_ltr' | ..."
        )
    w = tuple(float(x) for x in (default_omega() if omega_rps is None else omega_rps))
    xcgs = [float(x) for x in sch.get("xcg") or [cfg["aircraft"]["xcg"]]]
    out = []
    for d, xcg in ((d, x) for d in cfg["design"] for x in xcgs):
        out.append(
            ScheduleSettings(
                vt_fps=tuple(sorted(set(env["vt_fps"]))),
                alt_ft=tuple(sorted(set(env["alt_ft"]))),
                recipe=d["recipe"],
                params=dict(d.get("params", {})),
                xcg=xcg,
                name=f"schedule_{d['recipe']}" + (f"_xcg{xcg:g}" if len(xcgs) > 1 else ""),
                gamma_rad=math.radians(env["gamma_deg"]),
                aircraft=cfg["aircraft"]["name"],
                refine=bool(sch["refine"]),
                min_spacing_vt_fps=float(sch["min_spacing_vt_fps"]),
                min_spacing_alt_ft=float(sch["min_spacing_alt_ft"]),
                model_form=bool(bounds["model_form"]) or "jsbsim" in env["models"],
                omega_rps=w,
                nonsquare_rule=sch.get("nonsquare_rule", "exact"),
            )
        )
    return out


def scheduled_settings(scenario, omega_rps: Iterable[float] | None = None) -> list:
    """The schedules a scenario asks to check: its ``[[design]]`` entries with
    ``scheduled = true`` that are controllers (an estimator has no loop), one per c.g."""
    settings = settings_from_scenario(scenario, omega_rps)
    designs = scenario.config["design"]
    per_design = len(settings) // len(designs)
    return [
        s
        for i, s in enumerate(settings)
        if designs[i // per_design]["scheduled"]
        and designs[i // per_design]["recipe"] != "aoa_estimator"
    ]


# ---- results --------------------------------------------------------------------------------


@dataclass(frozen=True)
class PointDesign:
    """One envelope node: designed or not, and why.

    Attributes
    ----------
    vt_fps, alt_ft : the node [ft/s], [ft]
    ok : trimmed, linearised and designed with a stable nominal loop
    message : why not, or ''
    gains : scheduled gains by name
    nominal_max_real : largest real part of the nominal closed-loop eigenvalues [1/s]
    nominal_disk_margin : disk margin α of the nominal loop at the plant input [-]
    alpha_deg, throttle, elevator_deg : trim values (NaN when not trimmed)
    model_form : CasADi-vs-JSBSim result (plain data) or None when not asked
    round : refinement round that added the node (0: initial grid)
    """

    vt_fps: float
    alt_ft: float
    ok: bool
    message: str
    gains: dict[str, float]
    nominal_max_real: float
    nominal_disk_margin: float
    alpha_deg: float
    throttle: float
    elevator_deg: float
    model_form: dict | None = None
    round: int = 0

    @property
    def model_form_passed(self) -> bool | None:
        """None when not checked (not asked or JSBSim did not trim), else the verdict."""
        mf = self.model_form
        if not mf or not mf.get("trimmed") or "check" not in mf:
            return None
        if mf["kind"] != "multiplicative" and mf.get("nonsquare_rule", "exact") == "exact":
            return bool(mf["exact"]["stable"])
        return bool(mf["check"]["passed"] and mf["exact"]["stable"])

    def to_dict(self) -> dict:
        mf = None
        if self.model_form is not None:
            mf = {k: v for k, v in self.model_form.items() if k not in ("m", "sigma_Q")}
            if "exact" in mf:
                mf["exact"] = {k: v for k, v in mf["exact"].items() if k != "eigenvalues"}
            mf["passed"] = self.model_form_passed
        return {
            "vt_fps": self.vt_fps,
            "alt_ft": self.alt_ft,
            "ok": self.ok,
            "message": self.message,
            "gains": dict(self.gains),
            "nominal_max_real": self.nominal_max_real,
            "nominal_disk_margin": self.nominal_disk_margin,
            "alpha_deg": self.alpha_deg,
            "throttle": self.throttle,
            "elevator_deg": self.elevator_deg,
            "model_form": mf,
            "round": self.round,
        }


@dataclass(frozen=True)
class PairCheck:
    """Controller of node i checked against neighbour j.

    Attributes
    ----------
    i, j : nodes (vt_fps, alt_ft)
    axis : 'vt' or 'alt' (the axis along which they are neighbours)
    kind : 'multiplicative' (σ_max(T_i) < 1/m_ij) or 'additive' (fallback, non-square/singular)
    note : why the fallback was used, or ''
    first_order, exact : bound verdicts (``flightval.analysis.verdict.BoundCheck``) with ΔG to
        first order and exact
    neighbour, midpoint : exact checks {'stable', 'max_real', 'disk_margin', 'gain_margin_db',
        'phase_margin_deg'}; midpoint None when it could not be trimmed
    passed : the verdict (exact checks stable, and for the multiplicative kind both bounds)
    omega_rps, sigma_q, m_first_order, m_exact : curves for the plots (not in to_dict)
    """

    i: tuple[float, float]
    j: tuple[float, float]
    axis: str
    kind: str
    note: str
    first_order: BoundCheck
    exact: BoundCheck
    neighbour: dict
    midpoint: dict | None
    midpoint_message: str
    passed: bool
    omega_rps: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    sigma_q: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    m_first_order: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    m_exact: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    @property
    def worst_margin_db(self) -> float:
        """The smaller of the first-order and exact-ΔG bound margins [dB]."""
        return min(self.first_order.worst_margin_db, self.exact.worst_margin_db)

    def to_dict(self) -> dict:
        def strip(d):
            return None if d is None else {k: v for k, v in d.items() if k != "eigenvalues"}

        return {
            "i": {"vt_fps": self.i[0], "alt_ft": self.i[1]},
            "j": {"vt_fps": self.j[0], "alt_ft": self.j[1]},
            "axis": self.axis,
            "kind": self.kind,
            "note": self.note,
            "first_order": self.first_order.to_dict(),
            "exact": self.exact.to_dict(),
            "neighbour": strip(self.neighbour),
            "midpoint": strip(self.midpoint),
            "midpoint_message": self.midpoint_message,
            "passed": self.passed,
            "worst_margin_db": self.worst_margin_db,
        }


@dataclass(frozen=True)
class ScheduleResult:
    """A checked gain schedule.

    Attributes
    ----------
    settings : what was asked
    schedule : the gain table over the final grid
    points : every node of the final grid (designed or not)
    pairs : every checked neighbour pair, both directions
    rounds : refinement rounds run
    unresolved : failing cells that refinement could not fix (min spacing reached), as text
    passed : every pair check (and model-form check, when asked) passed (an estimator recipe,
        with no loop to check, passes with a note)
    plots : files written
    note : why nothing was checked, or ''
    """

    settings: ScheduleSettings
    schedule: GainSchedule
    points: tuple[PointDesign, ...]
    pairs: tuple[PairCheck, ...]
    rounds: int
    unresolved: tuple[str, ...]
    passed: bool
    plots: tuple[str, ...] = ()
    note: str = ""

    @property
    def failed_pairs(self) -> tuple[PairCheck, ...]:
        return tuple(p for p in self.pairs if not p.passed)

    def worst_pairs(self, n: int = 3) -> tuple[PairCheck, ...]:
        """The n pairs with the smallest bound margin."""
        return tuple(sorted(self.pairs, key=lambda p: p.worst_margin_db)[:n])

    def to_dict(self) -> dict:
        return {
            "recipe": self.settings.recipe,
            "name": self.settings.label,
            "xcg": self.settings.xcg,
            "passed": self.passed,
            "settings": self.settings.to_dict(),
            "grid": {
                "vt_fps": self.schedule.vt_fps.tolist(),
                "alt_ft": self.schedule.alt_ft.tolist(),
            },
            "rounds": self.rounds,
            "unresolved": list(self.unresolved),
            "note": self.note,
            "n_points": len(self.points),
            "n_points_designed": sum(p.ok for p in self.points),
            "n_pairs": len(self.pairs),
            "n_pairs_failed": len(self.failed_pairs),
            "points": [p.to_dict() for p in self.points],
            "pairs": [p.to_dict() for p in self.pairs],
            "schedule": self.schedule.to_dict(),
            "plots": list(self.plots),
        }


# ---- execution ------------------------------------------------------------------------------


class _Serial:
    """In-process stand-in for an executor (workers=1): ``submit`` runs the task at once."""

    def submit(self, fn: Callable, *args) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except Exception as exc:  # re-raised by fut.result(), as an executor would
            fut.set_exception(exc)
        return fut


def make_executor(workers: int, aircraft: str = "f16", models=("casadi",)) -> Executor:
    """A spawn ``ProcessPoolExecutor`` whose workers build the model backends once."""
    ctx = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(
        max_workers=int(workers),
        mp_context=ctx,
        initializer=init_worker,
        initargs=(aircraft, tuple(models)),
    )


def _midpoint_insertions(grid: list[float], failing: set[int], min_spacing: float) -> tuple:
    """Midpoints of the failing intervals (grid[k], grid[k+1]) that keep spacing ≥ min."""
    new, blocked = [], []
    for k in sorted(failing):
        half = 0.5 * (grid[k + 1] - grid[k])
        if half >= min_spacing - 1e-9:
            new.append(0.5 * (grid[k] + grid[k + 1]))
        else:
            blocked.append(k)
    return new, blocked


def run_schedule(
    settings: ScheduleSettings,
    workers: int = 1,
    executor: Executor | None = None,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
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
    pool = executor if executor is not None else _Serial()
    try:
        return _run(settings, pool, out_dir, say)
    finally:
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)


def _base_spec(s: ScheduleSettings) -> dict:
    return {
        "aircraft": s.aircraft,
        "recipe": s.recipe,
        "params": dict(s.params),
        "xcg": s.xcg,
        "gamma_rad": s.gamma_rad,
    }


@dataclass
class _State:
    """What is known so far (keys: nodes (vt_fps, alt_ft), pairs (node_i, node_j))."""

    nodes: dict
    node_round: dict
    pairs: dict
    model_form: dict


def _round_tasks(pool, s: ScheduleSettings, vts, alts, st: _State, rounds: int, say) -> None:
    """Design the nodes of the grid not designed yet (one task per VT column, warm-started along
    it); check each node against JSBSim (when asked) and each adjacent pair as soon as its nodes
    are designed. Tasks depend only on the grid and earlier results, never on their order."""
    base = _base_spec(s)
    omega = np.asarray(s.omega_rps, float)
    adjacent = _adjacent_pairs(vts, alts)
    pending: dict[Future, tuple[str, Any]] = {}
    submitted: set = set()
    n_design = 0
    for vt in vts:
        missing = [(vt, a) for a in alts if (vt, a) not in st.nodes]
        if missing:
            warm = _nearest_trim(st.nodes, vt, missing[0][1])
            pending[pool.submit(design_batch, {**base, "points": missing, "warm": warm})] = (
                "design",
                None,
            )
            n_design += len(missing)
    if n_design:
        say(f"round {rounds}: designing {n_design} points")
    counts = {"model_form": 0, "pair": 0}
    while True:
        ready = {k for k, r in st.nodes.items() if r["ok"]}
        if s.model_form:
            for k in _grid_keys(vts, alts):
                if k in ready and k not in st.model_form and k not in submitted:
                    spec = {**base, "omega_rps": omega, "point": st.nodes[k]}
                    pending[pool.submit(model_form_point, spec)] = ("model_form", k)
                    submitted.add(k)
                    counts["model_form"] += 1
        for a, b, _ in adjacent:
            if (a, b) not in st.pairs and (a, b) not in submitted and {a, b} <= ready:
                spec = {**base, "omega_rps": omega, "i": st.nodes[a], "j": st.nodes[b]}
                pending[pool.submit(check_pair, spec)] = ("pair", (a, b))
                submitted.add((a, b))
                counts["pair"] += 1
        if not pending:
            break
        done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
        for fut in done:
            kind, key = pending.pop(fut)
            res = fut.result()
            if kind == "design":
                for r in res:
                    st.nodes[(r["vt_fps"], r["alt_ft"])] = r
                    st.node_round[(r["vt_fps"], r["alt_ft"])] = rounds
            elif kind == "model_form":
                st.model_form[key] = res
            else:
                st.pairs[key] = res
    if counts["model_form"]:
        say(f"round {rounds}: model-form check at {counts['model_form']} points (JSBSim)")
    if counts["pair"]:
        say(f"round {rounds}: checked {counts['pair']} neighbour pairs")


def _run(s: ScheduleSettings, pool, out_dir, say) -> ScheduleResult:
    vts = sorted(float(v) for v in s.vt_fps)
    alts = sorted(float(a) for a in s.alt_ft)
    nodes: dict[tuple[float, float], dict] = {}
    node_round: dict[tuple[float, float], int] = {}
    pairs: dict[tuple, dict] = {}
    model_form: dict[tuple[float, float], dict] = {}
    unresolved: list[str] = []
    rounds = 0
    while True:
        # 1-2. design the new nodes, check nodes against JSBSim and adjacent pairs
        adjacent = _adjacent_pairs(vts, alts)
        state = _State(nodes, node_round, pairs, model_form)
        _round_tasks(pool, s, vts, alts, state, rounds, say)
        # 3. refine where a current pair fails
        failing_vt: set[int] = set()
        failing_alt: set[int] = set()
        for a, b, ax in adjacent:
            if (a, b) in pairs and not _pair_passed(pairs[(a, b)], s.nonsquare_rule):
                if ax == "vt":
                    failing_vt.add(vts.index(a[0]))
                else:
                    failing_alt.add(alts.index(a[1]))
        if not (failing_vt or failing_alt) or not s.refine or rounds >= s.max_rounds:
            if failing_vt or failing_alt:
                why = "refinement off" if not s.refine else f"{rounds} rounds reached"
                unresolved += [
                    f"VT {vts[k]:g}-{vts[k + 1]:g} ft/s: {why}" for k in sorted(failing_vt)
                ]
                unresolved += [
                    f"alt {alts[k]:g}-{alts[k + 1]:g} ft: {why}" for k in sorted(failing_alt)
                ]
            break
        new_vt, blocked_vt = _midpoint_insertions(vts, failing_vt, s.min_spacing_vt_fps)
        new_alt, blocked_alt = _midpoint_insertions(alts, failing_alt, s.min_spacing_alt_ft)
        if not (new_vt or new_alt):
            unresolved += [
                f"VT {vts[k]:g}-{vts[k + 1]:g} ft/s: minimum spacing "
                f"{s.min_spacing_vt_fps:g} ft/s reached"
                for k in blocked_vt
            ]
            unresolved += [
                f"alt {alts[k]:g}-{alts[k + 1]:g} ft: minimum spacing "
                f"{s.min_spacing_alt_ft:g} ft reached"
                for k in blocked_alt
            ]
            break
        rounds += 1
        say(f"round {rounds}: refining, new VT {new_vt}, new altitudes {new_alt}")
        vts = sorted(vts + new_vt)
        alts = sorted(alts + new_alt)
    return _assemble(
        s, vts, alts, nodes, node_round, pairs, model_form, rounds, unresolved, out_dir
    )


def _grid_keys(vts, alts):
    return [(v, a) for v in vts for a in alts]


def _adjacent_pairs(vts, alts) -> list[tuple]:
    out = []
    for a in alts:
        out += [((vts[k], a), (vts[k + 1], a), "vt") for k in range(len(vts) - 1)]
    for v in vts:
        out += [((v, alts[k]), (v, alts[k + 1]), "alt") for k in range(len(alts) - 1)]
    return out


def _nearest_trim(nodes: dict, vt: float, alt: float) -> dict | None:
    """Trim data of the nearest designed node (for a warm start), or None."""
    best, best_d = None, math.inf
    for (v, a), res in sorted(nodes.items()):
        if "trim" not in res:
            continue
        d = abs(v - vt) / 100.0 + abs(a - alt) / 10000.0
        if d < best_d:
            best, best_d = res["trim"], d
    return best


def _direction_passed(res: dict, nonsquare_rule: str) -> bool:
    exact_ok = res["exact_neighbour"]["stable"] and (
        res["exact_midpoint"] is None or res["exact_midpoint"]["stable"]
    )
    b = res["bound"]
    if b["kind"] != "multiplicative" and nonsquare_rule == "exact":
        return bool(exact_ok)
    return bool(exact_ok and b["first_order"]["passed"] and b["exact"]["passed"])


def _pair_passed(res: dict, nonsquare_rule: str) -> bool:
    return _direction_passed(res["ij"], nonsquare_rule) and _direction_passed(
        res["ji"], nonsquare_rule
    )


def _pair_checks(a, b, ax, res, nonsquare_rule: str) -> list[PairCheck]:
    out = []
    for name, i, j in (("ij", a, b), ("ji", b, a)):
        d = res[name]
        bd = d["bound"]
        out.append(
            PairCheck(
                i=i,
                j=j,
                axis=ax,
                kind=bd["kind"],
                note=bd["note"],
                first_order=_verdict(bd["first_order"]),
                exact=_verdict(bd["exact"]),
                neighbour=d["exact_neighbour"],
                midpoint=d["exact_midpoint"],
                midpoint_message=res["midpoint"]["message"],
                passed=_direction_passed(d, nonsquare_rule),
                omega_rps=np.asarray(bd["omega_rps"]),
                sigma_q=np.asarray(bd["sigma_Q"]),
                m_first_order=np.asarray(bd["m_first_order"]),
                m_exact=np.asarray(bd["m_exact"]),
            )
        )
    return out


def _verdict(data: dict) -> BoundCheck:
    ranges = tuple(tuple(r) for r in data["violating_ranges_rps"])
    return BoundCheck(**{**data, "violating_ranges_rps": ranges})


def _assemble(s, vts, alts, nodes, node_round, pairs, model_form, rounds, unresolved, out_dir):
    points = []
    gain_names: list[str] = []
    for key in _grid_keys(vts, alts):
        res = nodes[key]
        for n in res.get("gains", {}):
            if n not in gain_names:
                gain_names.append(n)
    table = {n: np.full((len(vts), len(alts)), np.nan) for n in gain_names}
    qbar = np.full((len(vts), len(alts)), np.nan)
    mach = np.full((len(vts), len(alts)), np.nan)
    for iv, v in enumerate(vts):
        for ia, a in enumerate(alts):
            res = nodes[(v, a)]
            trim = res.get("trim")
            qbar[iv, ia] = res.get("qbar_psf", math.nan)
            mach[iv, ia] = res.get("mach", math.nan)
            if res["ok"]:
                for n, g in res["gains"].items():
                    table[n][iv, ia] = g
            points.append(
                PointDesign(
                    vt_fps=v,
                    alt_ft=a,
                    ok=bool(res["ok"]),
                    message=res["message"],
                    gains=dict(res.get("gains", {})) if res["ok"] else {},
                    nominal_max_real=float(res.get("nominal", {}).get("max_real", math.nan)),
                    nominal_disk_margin=float(res.get("nominal", {}).get("disk_margin", math.nan)),
                    alpha_deg=math.degrees(trim["x"][1]) if trim else math.nan,
                    throttle=float(trim["u"][0]) if trim else math.nan,
                    elevator_deg=float(trim["u"][1]) if trim else math.nan,
                    model_form=_plain_model_form(model_form.get((v, a)), s.nonsquare_rule),
                    round=node_round[(v, a)],
                )
            )
    checks: list[PairCheck] = []
    for a, b, ax in _adjacent_pairs(vts, alts):
        if (a, b) in pairs:
            checks += _pair_checks(a, b, ax, pairs[(a, b)], s.nonsquare_rule)
    schedule = GainSchedule(
        recipe=s.recipe,
        vt_fps=np.array(vts),
        alt_ft=np.array(alts),
        gains=table,
        xcg=s.xcg,
        params=dict(s.params),
        qbar_psf=qbar,
        mach=mach,
    )
    estimator = bool(points) and all(p.message.startswith(NOT_A_CONTROLLER) for p in points)
    passed = estimator or (
        bool(points)
        and all(p.ok for p in points)
        and all(c.passed for c in checks)
        and all(p.model_form_passed is not False for p in points)
    )
    note = ""
    if estimator:
        note = f"{s.recipe}: {NOT_A_CONTROLLER} (an estimator); nothing to schedule-check"
    elif not any(p.ok for p in points):
        unresolved = [*unresolved, "no envelope point could be designed"]
    else:
        # A point that cannot be trimmed or designed leaves a hole in the schedule that no
        # pair check covers: the schedule fails there, as `flightval run` does.
        unresolved = [
            *unresolved,
            *(f"point vt {p.vt_fps:g} ft/s, alt {p.alt_ft:g} ft not designed: {p.message}"
              for p in points if not p.ok),
        ]  # fmt: skip
    result = ScheduleResult(
        settings=s,
        schedule=schedule,
        points=tuple(points),
        pairs=tuple(checks),
        rounds=rounds,
        unresolved=tuple(unresolved),
        passed=bool(passed),
        note=note,
    )
    if out_dir is not None:
        from dataclasses import replace

        from flightval.schedule.plots import write_outputs

        result = replace(result, plots=tuple(str(p) for p in write_outputs(result, out_dir)))
    return result


def _plain_model_form(res: dict | None, nonsquare_rule: str) -> dict | None:
    if res is None:
        return None
    out: dict[str, Any] = {"nonsquare_rule": nonsquare_rule}
    for k, v in res.items():
        out[k] = np.asarray(v).tolist() if isinstance(v, np.ndarray) else v
    return out
