"""Stage 3: the gain-schedule checks (``flightval.schedule``) when ``[schedule] enabled``.

The schedule of the flown c.g. is checked on the run's own designs (nodes are never designed
twice); where refinement adds a grid line, the new nodes are trimmed, linearised and designed
once, by the schedule, and join the run's points (:class:`~flightval.pipeline.results.PointRun`
with ``refinement = True``): the later stages check them and the simulations fly them as part of
the schedule. A schedule at another c.g. (``schedule.xcg``) designs its own nodes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

from flightval.design import Design
from flightval.models.session import ModelSession
from flightval.pipeline.aborted import keep_failures
from flightval.pipeline.common import point_label, requirement_settings
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import PointRun, ScheduleStage
from flightval.requirements.policy import apply_policy
from flightval.requirements.verdict import RequirementVerdict
from flightval.scenario import Scenario

__all__ = ["gain_schedules"]


def _known_nodes(
    sc: Scenario,
    di: int,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Design],
    session: ModelSession,
) -> dict:
    """The run's designs of ``[[design]]`` ``di`` as schedule nodes, by (vt_fps, alt_ft)."""
    from flightval.schedule.points import node_from_design

    model = session.model("casadi", sc.config.aircraft.name)
    xcg = sc.config.aircraft.xcg
    out = {}
    for p in points:
        d = designs.get((di, p.index))
        if d is not None and p.trimmed:
            node = node_from_design(model, xcg, p.lins["casadi"], d)
            out[node.key] = node
    return out


def gain_schedules(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Design],
    run_dir: Path,
    workers: int,
    prog: RunProgress,
    session: ModelSession,
) -> ScheduleStage:
    """The gain-schedule checks, and one verdict per schedule: every neighbour pair's ΔA/ΔB/ΔC
    bound (first order and exact) met and the exact checks stable, i.e. the worst pair margin
    >= 0 dB; plus the points refinement added, with their designs."""
    if not sc.config.schedule.enabled:
        return ScheduleStage()
    from flightval.requirements.verdict import judge
    from flightval.schedule.run import run_schedule, scheduled_settings

    out: list[dict] = []
    verdicts: list[RequirementVerdict] = []
    failures: list[str] = []
    new_points: list[PointRun] = []
    new_designs: dict[tuple[int, int], Design] = {}
    by_key = {(p.condition.vt_fps, p.condition.alt_ft): p for p in points}
    settings = requirement_settings(sc)
    chosen = scheduled_settings(sc)
    step = prog.stage("gain-schedule check", len(chosen))
    with keep_failures(failures):
        for s in chosen:
            flown_cg = s.xcg == sc.config.aircraft.xcg and s.design_index >= 0
            known = _known_nodes(sc, s.design_index, points, designs, session) if flown_cg else {}
            res = run_schedule(
                s, workers=workers, out_dir=run_dir / "schedule" / s.name, known_nodes=known
            )
            if flown_cg:
                for node in res.nodes:
                    if node.key in known or node.design is None or node.lin is None:
                        continue
                    p = by_key.get(node.key)
                    if p is None:
                        p = PointRun(
                            index=len(points) + len(new_points),
                            label=point_label(*node.key),
                            condition=node.lin.trim.condition,
                            trims={"casadi": node.lin.trim},
                            lins={"casadi": node.lin},
                            refinement=True,
                        )
                        by_key[node.key] = p
                        new_points.append(p)
                    new_designs[(s.design_index, p.index)] = node.design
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
                f"gain schedule of {s.recipe}: every neighbour pair's plant variation (first "
                f"order and exact) inside the robustness bound of each design, worst margin "
                f">= 0 dB ({d['n_pairs'] - d['n_pairs_failed']} of {d['n_pairs']} pairs pass)",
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
    return ScheduleStage(
        tuple(out), tuple(verdicts), tuple(failures), tuple(new_points), new_designs
    )
