"""The rounds of a schedule check: design the new nodes, check pairs, refine where one fails.

Each round designs the nodes of the grid not designed yet (one task per VT column,
warm-started along it), checks each node against JSBSim when asked, and each adjacent pair as
soon as its nodes are designed (:func:`round_steps`). Where a pair fails, the midpoint of
that axis is added to the grid while the new spacing stays at least the minimum
(:func:`midpoint_insertions`); :func:`refine_steps` repeats until every pair passes, refinement
is off, the round limit is reached or no midpoint can be added.

Both are step generators that yield the futures they wait on: :func:`drive_all` drives several
schedules from one thread through one executor, :func:`run_steps` one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.schedule.check import check_pair, model_form_point
from flightval.schedule.points import NodeResult, design_batch
from flightval.schedule.settings import ScheduleSettings

__all__ = [
    "GridState",
    "Refined",
    "adjacent_pairs",
    "direction_passed",
    "drive_all",
    "grid_keys",
    "midpoint_insertions",
    "nearest_trim",
    "pair_passed",
    "refine_steps",
    "round_steps",
    "run_steps",
]

#: A node (vt_fps [ft/s], alt_ft [ft]).
Node = tuple[float, float]


@dataclass(frozen=True)
class GridState:
    """What is known so far (keys: nodes (vt_fps, alt_ft), pairs (node_i, node_j)).

    Attributes
    ----------
    nodes : node result of every designed node
    node_round : refinement round that added each node (0: initial grid)
    pairs : :func:`flightval.schedule.check.check_pair` result of each checked pair
    model_form : :func:`flightval.schedule.check.model_form_point` result of each node
    """

    nodes: dict[Node, NodeResult]
    node_round: dict[Node, int]
    pairs: dict[tuple[Node, Node], dict]
    model_form: dict[Node, dict]


@dataclass(frozen=True)
class Refined:
    """The outcome of :func:`refine_steps`.

    Attributes
    ----------
    vts, alts : the final grid [ft/s], [ft], ascending
    state : everything designed and checked
    rounds : refinement rounds run
    unresolved : failing cells that refinement could not fix, as text
    """

    vts: list[float]
    alts: list[float]
    state: GridState
    rounds: int
    unresolved: list[str]


def base_spec(s: ScheduleSettings) -> dict:
    """The task fields every design and check shares."""
    return {
        "aircraft": s.aircraft,
        "recipe": s.recipe,
        "params": dict(s.params),
        "xcg": s.xcg,
        "gamma_rad": s.gamma_rad,
        "controller_dt_s": s.controller_dt_s,
        "discretisation": s.discretisation,
    }


def grid_keys(vts: list[float], alts: list[float]) -> list[Node]:
    """Every node of the grid, VT-major."""
    return [(v, a) for v in vts for a in alts]


def adjacent_pairs(vts: list[float], alts: list[float]) -> list[tuple[Node, Node, str]]:
    """Adjacent nodes (i, j, axis): along VT ('vt') for each altitude, then along altitude
    ('alt') for each VT."""
    out = []
    for a in alts:
        out += [((vts[k], a), (vts[k + 1], a), "vt") for k in range(len(vts) - 1)]
    for v in vts:
        out += [((v, alts[k]), (v, alts[k + 1]), "alt") for k in range(len(alts) - 1)]
    return out


def nearest_trim(nodes: dict[Node, NodeResult], vt: float, alt: float) -> dict | None:
    """Trim data of the nearest designed node (for a warm start), or None."""
    best, best_d = None, math.inf
    for (v, a), res in sorted(nodes.items(), key=lambda item: item[0]):
        if res.trim is None:
            continue
        d = abs(v - vt) / 100.0 + abs(a - alt) / 10000.0
        if d < best_d:
            best, best_d = res.trim, d
    return best


def direction_passed(res: dict, nonsquare_rule: str) -> bool:
    """Verdict of one direction of a pair check: exact closed loops stable, and the bounds
    (for the multiplicative kind, or every kind with ``nonsquare_rule`` 'additive').

    The multiplicative kind passes with either sufficient condition, first-order and exact ΔG
    alike: the σ bound σ_max(T_i) < 1/m, or the segment test ρ(T_i Δ) < 1
    (:func:`flightval.schedule.check.segment_checks`)."""
    exact_ok = res["exact_neighbour"]["stable"] and (
        res["exact_midpoint"] is None or res["exact_midpoint"]["stable"]
    )
    b = res["bound"]
    if b["kind"] != "multiplicative" and nonsquare_rule == "exact":
        return bool(exact_ok)
    sigma_ok = b["first_order"]["passed"] and b["exact"]["passed"]
    segment_ok = "segment_exact" in b and (
        b["segment_first_order"]["passed"] and b["segment_exact"]["passed"]
    )
    return bool(exact_ok and (sigma_ok or segment_ok))


def pair_passed(res: dict, nonsquare_rule: str) -> bool:
    """Verdict of a pair check: both directions passed."""
    return direction_passed(res["ij"], nonsquare_rule) and direction_passed(
        res["ji"], nonsquare_rule
    )


def midpoint_insertions(
    grid: list[float], failing: set[int], min_spacing: float
) -> tuple[list[float], list[int]]:
    """Midpoints of the failing intervals (grid[k], grid[k+1]) that keep spacing ≥ min.

    Returns
    -------
    (new grid values, indices k of the intervals too small to split)
    """
    new, blocked = [], []
    for k in sorted(failing):
        half = 0.5 * (grid[k + 1] - grid[k])
        if half >= min_spacing - 1e-9:
            new.append(0.5 * (grid[k] + grid[k + 1]))
        else:
            blocked.append(k)
    return new, blocked


#: A step generator: yields the futures it waits on (resumed once one of them is done),
#: returns its result.
Steps = Generator[list[Future], None, Any]


def run_steps(steps: Steps) -> Any:
    """Drive one step generator to its end (waiting on its futures); its return value."""
    return drive_all([steps])[0]


def drive_all(all_steps: list[Steps]) -> list[Any]:
    """Drive several step generators at once, in this thread, each resumed when one of the
    futures it waits on is done; their return values in order.

    Independent schedules sent through one executor this way keep its workers busy together:
    no schedule waits for another's last tasks (the serial tail of each).
    """
    out: list[Any] = [None] * len(all_steps)
    waiting: dict[int, list[Future]] = {}

    def advance(i: int) -> None:
        try:
            waiting[i] = next(all_steps[i])
        except StopIteration as stop:
            waiting.pop(i, None)
            out[i] = stop.value

    for i in range(len(all_steps)):
        advance(i)
    while waiting:
        union = [f for futs in waiting.values() for f in futs]
        wait(union, return_when=FIRST_COMPLETED)
        for i in sorted(waiting):
            if any(f.done() for f in waiting[i]):
                advance(i)
    return out


def round_steps(
    pool: Any,
    s: ScheduleSettings,
    vts: list[float],
    alts: list[float],
    st: GridState,
    rounds: int,
    say: Callable[[str], None],
    lins: Mapping[Node, Any] | None = None,
) -> Steps:
    """One round as a step generator (yields the futures it waits on, for :func:`drive_all`):
    design the nodes of the grid not designed yet (one task per VT column, warm-started along
    it); check each node against JSBSim (when asked) and each adjacent pair as soon as its
    nodes are designed. Tasks depend only on the grid and earlier results, never on their
    order."""
    base = base_spec(s)
    omega = np.asarray(s.omega_rps, float)
    adjacent = adjacent_pairs(vts, alts)
    pending: dict[Future, tuple[str, Any]] = {}
    submitted: set = set()
    n_design = 0
    # midpoints the pair checks already trimmed and linearised, reused as nodes
    trimmed_mid = dict(lins or {})
    trimmed_mid.update(
        {
            (r["midpoint"]["vt_fps"], r["midpoint"]["alt_ft"]): r["midpoint"]["lin"]
            for r in st.pairs.values()
            if r["midpoint"].get("lin") is not None
        }
    )
    for vt in vts:
        missing = [(vt, a) for a in alts if (vt, a) not in st.nodes]
        if missing:
            warm = nearest_trim(st.nodes, vt, missing[0][1])
            lins = {k: trimmed_mid[k] for k in missing if k in trimmed_mid}
            spec = {**base, "points": missing, "warm": warm, "lins": lins}
            pending[pool.submit(design_batch, spec)] = ("design", None)
            n_design += len(missing)
    if n_design:
        say(f"round {rounds}: designing {n_design} points")
    counts = {"model_form": 0, "pair": 0}
    while True:
        ready = {k for k, r in st.nodes.items() if r.ok}
        if s.model_form:
            for k in grid_keys(vts, alts):
                if k in ready and k not in st.model_form and k not in submitted:
                    spec = {**base, "omega_rps": omega, "point": st.nodes[k].point_data()}
                    pending[pool.submit(model_form_point, spec)] = ("model_form", k)
                    submitted.add(k)
                    counts["model_form"] += 1
        for a, b, _ in adjacent:
            if (a, b) not in st.pairs and (a, b) not in submitted and {a, b} <= ready:
                spec = {
                    **base,
                    "omega_rps": omega,
                    "i": st.nodes[a].point_data(),
                    "j": st.nodes[b].point_data(),
                }
                pending[pool.submit(check_pair, spec)] = ("pair", (a, b))
                submitted.add((a, b))
                counts["pair"] += 1
        if not pending:
            break
        yield list(pending)
        for fut in [f for f in pending if f.done()]:
            kind, key = pending.pop(fut)
            res = fut.result()
            if kind == "design":
                for r in res:
                    st.nodes[r.key] = r
                    st.node_round[r.key] = rounds
            elif kind == "model_form":
                st.model_form[key] = res
            else:
                st.pairs[key] = res
    if counts["model_form"]:
        say(f"round {rounds}: model-form check at {counts['model_form']} points (JSBSim)")
    if counts["pair"]:
        say(f"round {rounds}: checked {counts['pair']} neighbour pairs")


def refine_steps(
    s: ScheduleSettings,
    pool: Any,
    say: Callable[[str], None],
    known: Mapping[Node, NodeResult] | None = None,
    lins: Mapping[Node, Any] | None = None,
) -> Steps:
    """Rounds of :func:`round_steps` and midpoint refinement (module docstring) as a step
    generator (for :func:`drive_all`): yields the futures it waits on, returns the
    :class:`Refined` outcome.

    Parameters
    ----------
    s : what to schedule
    pool : anything with an executor's ``submit``
    say : called with one-line progress messages
    known : nodes already designed (e.g. the run's own designs at the envelope points): used as
        they are, never designed again
    lins : linearisations already made at some nodes (e.g. by another recipe's refinement):
        a node designed here uses them instead of trimming again
    """
    vts = sorted(float(v) for v in s.vt_fps)
    alts = sorted(float(a) for a in s.alt_ft)
    given = dict(known or {})
    state = GridState(nodes=given, node_round=dict.fromkeys(given, 0), pairs={}, model_form={})
    made = dict(lins or {})
    pairs = state.pairs
    unresolved: list[str] = []
    rounds = 0
    while True:
        # 1-2. design the new nodes, check nodes against JSBSim and adjacent pairs
        adjacent = adjacent_pairs(vts, alts)
        yield from round_steps(pool, s, vts, alts, state, rounds, say, made)
        # 3. refine where a current pair fails
        failing_vt: set[int] = set()
        failing_alt: set[int] = set()
        for a, b, ax in adjacent:
            if (a, b) in pairs and not pair_passed(pairs[(a, b)], s.nonsquare_rule):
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
        new_vt, blocked_vt = midpoint_insertions(vts, failing_vt, s.min_spacing_vt_fps)
        new_alt, blocked_alt = midpoint_insertions(alts, failing_alt, s.min_spacing_alt_ft)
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
    return Refined(vts=vts, alts=alts, state=state, rounds=rounds, unresolved=unresolved)
