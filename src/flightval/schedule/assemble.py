"""From the nodes and pair checks of :func:`flightval.schedule.refine.refine_steps` to a
:class:`~flightval.schedule.records.ScheduleResult`: the gain table, the node and pair records,
the verdict and, when asked, the files of :mod:`flightval.schedule.plots`."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from flightval.analysis.verdict import BoundCheck
from flightval.schedule.gains import GainSchedule
from flightval.schedule.points import NOT_A_CONTROLLER, NodeStatus
from flightval.schedule.records import PairCheck, PointDesign, ScheduleResult
from flightval.schedule.refine import Node, Refined, adjacent_pairs, direction_passed, grid_keys
from flightval.schedule.settings import ScheduleSettings

__all__ = ["assemble", "pair_checks", "plain_model_form"]


def pair_checks(a: Node, b: Node, ax: str, res: dict, nonsquare_rule: str) -> list[PairCheck]:
    """Both directions of one :func:`flightval.schedule.check.check_pair` result as records."""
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
                segment_first_order=(
                    _verdict(bd["segment_first_order"]) if "segment_first_order" in bd else None
                ),
                segment_exact=_verdict(bd["segment_exact"]) if "segment_exact" in bd else None,
                neighbour=d["exact_neighbour"],
                midpoint=d["exact_midpoint"],
                midpoint_message=res["midpoint"]["message"],
                passed=direction_passed(d, nonsquare_rule),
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


def assemble(s: ScheduleSettings, refined: Refined, out_dir: str | Path | None) -> ScheduleResult:
    """The checked schedule over the final grid, its plots and JSON written to ``out_dir``
    (None: nothing written)."""
    vts, alts, rounds = refined.vts, refined.alts, refined.rounds
    nodes, node_round = refined.state.nodes, refined.state.node_round
    pairs, model_form = refined.state.pairs, refined.state.model_form
    unresolved = list(refined.unresolved)
    points = []
    gain_names: list[str] = []
    for key in grid_keys(vts, alts):
        res = nodes[key]
        for n in res.gains:
            if n not in gain_names:
                gain_names.append(n)
    table = {n: np.full((len(vts), len(alts)), np.nan) for n in gain_names}
    qbar = np.full((len(vts), len(alts)), np.nan)
    mach = np.full((len(vts), len(alts)), np.nan)
    for iv, v in enumerate(vts):
        for ia, a in enumerate(alts):
            res = nodes[(v, a)]
            trim = res.trim
            nominal = res.nominal or {}
            qbar[iv, ia] = res.qbar_psf
            mach[iv, ia] = res.mach
            if res.ok:
                for n, g in res.gains.items():
                    table[n][iv, ia] = g
            points.append(
                PointDesign(
                    vt_fps=v,
                    alt_ft=a,
                    ok=bool(res.ok),
                    message=res.message,
                    gains=dict(res.gains) if res.ok else {},
                    nominal_max_real=float(nominal.get("max_real", math.nan)),
                    nominal_disk_margin=float(nominal.get("disk_margin", math.nan)),
                    alpha_deg=math.degrees(trim["x"][1]) if trim else math.nan,
                    throttle=float(trim["u"][0]) if trim else math.nan,
                    elevator_deg=float(trim["u"][1]) if trim else math.nan,
                    model_form=plain_model_form(model_form.get((v, a)), s.nonsquare_rule),
                    round=node_round[(v, a)],
                )
            )
    checks: list[PairCheck] = []
    for ni, nj, ax in adjacent_pairs(vts, alts):
        if (ni, nj) in pairs:
            checks += pair_checks(ni, nj, ax, pairs[(ni, nj)], s.nonsquare_rule)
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
    estimator = bool(points) and all(
        nodes[key].status is NodeStatus.NOT_A_CONTROLLER for key in grid_keys(vts, alts)
    )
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
        nodes=tuple(nodes[k] for k in grid_keys(vts, alts)),
    )
    if out_dir is not None:
        from flightval.schedule.plots import write_outputs

        result = replace(result, plots=tuple(str(p) for p in write_outputs(result, out_dir)))
    return result


def plain_model_form(res: dict | None, nonsquare_rule: str) -> dict | None:
    """A model-form check result as JSON-ready data, with the rule its verdict uses."""
    if res is None:
        return None
    out: dict[str, Any] = {"nonsquare_rule": nonsquare_rule}
    for k, v in res.items():
        out[k] = np.asarray(v).tolist() if isinstance(v, np.ndarray) else v
    return out
