"""Stage 1: trim and linearise every envelope point on every model asked for."""

from __future__ import annotations

from collections.abc import Sequence

from flightval.linearize import Linearization
from flightval.models.session import ModelSession
from flightval.pipeline.common import DEG, point_label
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import PointRun, TrimStage
from flightval.scenario import Scenario
from flightval.trim import FlightCondition, TrimResult

__all__ = ["trim_points"]


def trim_points(
    sc: Scenario, models: Sequence[str], prog: RunProgress, session: ModelSession
) -> TrimStage:
    """Trim and linearise every envelope point on every model in ``models`` (built once in
    the run's ``session``).

    Points that cannot be trimmed are kept (``PointRun.trimmed`` is False for a failed
    CasADi trim); every trim that did not converge is named in ``failures``.
    """
    from flightval.trim import trim_grid

    env = sc.config.envelope
    xcg = sc.config.aircraft.xcg
    gamma_rad = env.gamma_deg * DEG
    vts, alts = list(env.vt_fps), list(env.alt_ft)
    conditions = [FlightCondition(vt, alt, xcg, gamma_rad) for alt in alts for vt in vts]
    step = prog.stage("trim + linearise", len(conditions) * len(models))
    trims: dict[str, list[TrimResult]] = {}
    lins: dict[str, list[Linearization | None]] = {}
    for name in models:
        model = session.model(name, sc.config.aircraft.name)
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
                label=point_label(cond.vt_fps, cond.alt_ft),
                condition=cond,
                trims={m: trims[m][i] for m in models},
                lins={m: lin for m in models if (lin := lins[m][i]) is not None},
            )
        )
    failures = [
        f"trim {m} at {p.label}: cannot trim: {t.message}"
        for p in points
        for m, t in p.trims.items()
        if not t.converged
    ]
    return TrimStage(tuple(points), tuple(failures))
