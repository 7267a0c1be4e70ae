"""CasADi vs JSBSim at each point: trim differences and differences of the logged runs."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from flightval.conventions import STATE_INDEX
from flightval.pipeline.common import DEG
from flightval.pipeline.results import PointRun, SimRun

_ALPHA, _THETA = STATE_INDEX["alpha"], STATE_INDEX["theta"]

__all__ = ["model_differences"]


def model_differences(points: Sequence[PointRun], sims: Sequence[SimRun]) -> list[dict]:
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
                "alpha_deg": (tj.x[_ALPHA] - tc.x[_ALPHA]) / DEG,
                "theta_deg": (tj.x[_THETA] - tc.x[_THETA]) / DEG,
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
            logs = [pair[m].log_path for m in ("casadi", "jsbsim") if m in pair]
            cas, jsb = [*logs, None, None][:2]
            if cas is not None and jsb is not None:  # both logged (simulation.log not none)
                cmp = compare_logs(read_log(cas), read_log(jsb))
                entry["runs"].append({"seed": seed, **cmp.to_dict()})
        out.append(entry)
    return out
