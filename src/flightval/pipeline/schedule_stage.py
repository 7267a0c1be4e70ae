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
from concurrent.futures import Executor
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
from flightval.schedule.records import ScheduleResult

__all__ = ["MAX_GRID_PASSES", "gain_schedules"]

#: Re-checks of the flown schedules on their common grid, at most (each adds the grid lines
#: another recipe's refinement found necessary).
MAX_GRID_PASSES = 3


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
            out[node.key] = replace(node, jsbsim_lin=p.lins.get("jsbsim"))
    return out


def gain_schedules(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Design],
    run_dir: Path,
    workers: int,
    prog: RunProgress,
    session: ModelSession,
    scheduler: str | None = None,
) -> ScheduleStage:
    """The gain-schedule checks, and one verdict per schedule: every neighbour pair's ΔA/ΔB/ΔC
    bound (first order and exact) met and the exact checks stable, i.e. the worst pair margin
    >= 0 dB; plus the points refinement added, with their designs.

    The designs at new nodes and the checks run in this process (``workers`` 1), in one spawn
    process pool of ``workers`` processes, or on the Dask cluster at ``scheduler``
    (``flightval.schedule.executor.schedule_executor``), made once for every schedule."""
    if not sc.config.schedule.enabled:
        return ScheduleStage()
    from flightval.schedule.executor import schedule_executor
    from flightval.schedule.run import scheduled_settings, worker_models

    chosen = scheduled_settings(sc)
    with schedule_executor(
        workers, scheduler, str(sc.config.aircraft.name), worker_models(chosen)
    ) as choice:
        return _gain_schedules(sc, points, designs, run_dir, choice.executor, prog, session)


def _gain_schedules(
    sc: Scenario,
    points: Sequence[PointRun],
    designs: Mapping[tuple[int, int], Design],
    run_dir: Path,
    executor: Executor | None,
    prog: RunProgress,
    session: ModelSession,
) -> ScheduleStage:
    """:func:`gain_schedules` with its executor made (None: in this process)."""
    from flightval.requirements.verdict import judge
    from flightval.schedule.run import run_schedule, scheduled_settings

    verdicts: list[RequirementVerdict] = []
    failures: list[str] = []
    new_points: list[PointRun] = []
    new_designs: dict[tuple[int, int], Design] = {}
    by_key = {(p.condition.vt_fps, p.condition.alt_ft): p for p in points}
    settings = requirement_settings(sc)
    chosen = scheduled_settings(sc)
    xcg = sc.config.aircraft.xcg
    flown = {k for k, s in enumerate(chosen) if s.xcg == xcg and s.design_index >= 0}
    grid_vt = sorted({float(v) for v in sc.config.envelope.vt_fps})
    grid_alt = sorted({float(a) for a in sc.config.envelope.alt_ft})
    results: dict[int, ScheduleResult] = {}
    step = prog.stage("gain-schedule check", len(chosen))

    def check(k: int) -> None:
        s = chosen[k]
        known: dict = {}
        lins: dict = {}
        if k in flown:
            # the flown schedules share one grid: a line one recipe's refinement added is
            # designed and checked for every flown recipe (its trims reused)
            s = replace(s, vt_fps=tuple(grid_vt), alt_ft=tuple(grid_alt))
            every = {**designs, **new_designs}
            known = _known_nodes(sc, s.design_index, [*points, *new_points], every, session)
            lins = {key: p.lins["casadi"] for key, p in by_key.items() if p.trimmed}
        res = run_schedule(
            s,
            executor=executor,
            out_dir=run_dir / "schedule" / s.name,
            known_nodes=known,
            known_lins=lins,
        )
        results[k] = res
        if k not in flown:
            return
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

    out: list[dict] = []
    with keep_failures(failures):
        for k in range(len(chosen)):
            check(k)
            step()
        for _ in range(MAX_GRID_PASSES):
            grids = {k: results[k].schedule for k in flown}
            union_vt = sorted({float(v) for g in grids.values() for v in g.vt_fps})
            union_alt = sorted({float(a) for g in grids.values() for a in g.alt_ft})
            behind = [
                k
                for k, g in grids.items()
                if [float(v) for v in g.vt_fps] != union_vt
                or [float(a) for a in g.alt_ft] != union_alt
            ]
            if not behind:
                break
            grid_vt, grid_alt = union_vt, union_alt
            for k in behind:
                check(k)
        for k, s in enumerate(chosen):
            d = results[k].to_dict()
            out.append(d)
            margins = [p["worst_margin_db"] for p in d["pairs"] if p["worst_margin_db"] is not None]
            unresolved = "; ".join(d["unresolved"])
            v = judge(
                f"schedule_pairs_{s.recipe}",
                min(margins) if margins else math.nan,
                0.0,
                ">=",
                "dB",
                f"gain schedule of {s.recipe}: every plant between neighbouring nodes stable "
                "with each node's controller (σ bound σ_max(T_i) < 1/m, or the segment test "
                "ρ(T_i Δ) < 1, for first-order and exact ΔG), exact neighbour and midpoint loops "
                f"stable; worst margin >= 0 dB ({d['n_pairs'] - d['n_pairs_failed']} of "
                f"{d['n_pairs']} pairs pass)",
                "Stevens & Lewis, Aircraft Control and Simulation, parameter-variation bound "
                "(ΔA/ΔB/ΔC between schedule points); generalised Nyquist segment test",
                note=f"unresolved: {unresolved}" if unresolved else "",
                details={"n_pairs": d["n_pairs"], "n_pairs_failed": d["n_pairs_failed"]},
            )
            pairs_ok = (bool(d["note"]) and d["passed"]) or (
                d["n_points"] > 0
                and d["n_points_designed"] == d["n_points"]
                and d["n_pairs_failed"] == 0
                and not d["unresolved"]
            )
            v = apply_policy(replace(v, passed=bool(pairs_ok)), settings)
            mf = [p for p in d["points"] if p.get("model_form") is not None]
            mf_failed = [p for p in mf if p["model_form"].get("passed") is False]
            more = [v]
            if mf:
                more.append(
                    apply_policy(
                        judge(
                            f"model_form_schedule_{s.recipe}",
                            float(len(mf_failed)),
                            0.0,
                            "<=",
                            "nodes",
                            f"gain schedule of {s.recipe}: at every node the JSBSim plant inside "
                            "the robustness bound of the node's controller (CasADi vs JSBSim "
                            "model form)",
                            "scenario [bounds] model_form",
                            note=", ".join(
                                f"{p['vt_fps']:g} ft/s {p['alt_ft']:g} ft" for p in mf_failed
                            ),
                            details={"n_nodes": len(mf), "n_failed": len(mf_failed)},
                        ),
                        settings,
                    )
                )
            for w in more:
                verdicts.append(w)
                if w.fails_run:
                    failures.append(w.summary())
    return ScheduleStage(
        tuple(out), tuple(verdicts), tuple(failures), tuple(new_points), new_designs
    )
