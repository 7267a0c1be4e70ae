"""Stage 4: the gain-schedule checks (``flightval.schedule``) when ``[schedule] enabled``."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from flightval.pipeline.aborted import keep_failures
from flightval.pipeline.common import requirement_settings
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import ScheduleStage
from flightval.requirements.policy import apply_policy
from flightval.requirements.verdict import RequirementVerdict
from flightval.scenario import Scenario

__all__ = ["gain_schedules"]


def gain_schedules(sc: Scenario, run_dir: Path, workers: int, prog: RunProgress) -> ScheduleStage:
    """The gain-schedule checks, and one verdict per schedule: every neighbour pair's ΔA/ΔB/ΔC
    bound (first order and exact) met, i.e. the worst pair margin >= 0 dB."""
    if not sc.config.schedule.enabled:
        return ScheduleStage()
    from flightval.requirements.verdict import judge
    from flightval.schedule.run import run_schedule, scheduled_settings

    out: list[dict] = []
    verdicts: list[RequirementVerdict] = []
    failures: list[str] = []
    settings = requirement_settings(sc)
    chosen = scheduled_settings(sc)
    step = prog.stage("gain-schedule check", len(chosen))
    with keep_failures(failures):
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
    return ScheduleStage(tuple(out), tuple(verdicts), tuple(failures))
