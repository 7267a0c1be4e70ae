"""Stage 2: every ``[[design]]`` recipe at every trimmed point (CasADi linearisation)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flightval.errors import CheckFailed
from flightval.pipeline.aborted import keep_failures
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.results import DesignStage, PointRun
from flightval.scenario import Scenario
from flightval.scenario.config import to_plain

__all__ = ["design_all"]


def design_all(sc: Scenario, points: Sequence[PointRun], prog: RunProgress) -> DesignStage:
    """Design every recipe at every trimmed point.

    A recipe that fails at a point is left out there; it and every unstable closed loop
    (largest real part of the poles [1/s]) are named in ``failures``.
    """
    from flightval.design.recipes import design_recipe

    designs: dict[tuple[int, int], Any] = {}
    failures: list[str] = []
    specs = sc.config.design
    step = prog.stage("design", len(specs) * len(points))
    with keep_failures(failures):
        for di, spec in enumerate(specs):
            params = to_plain(spec.params)
            for p in points:
                if p.trimmed:
                    try:
                        d = design_recipe(spec.recipe, p.lins["casadi"], **params)
                    except (CheckFailed, ValueError, np.linalg.LinAlgError) as exc:
                        failures.append(f"design {spec.recipe} at {p.label}: {exc}")
                    else:
                        designs[(di, p.index)] = d
                        if not d.stable:
                            worst = float(np.max(d.poles.real))
                            failures.append(
                                f"design {spec.recipe} at {p.label}: closed loop unstable "
                                f"(max Re(pole) = {worst:.4g} 1/s)"
                            )
                step()
    return DesignStage(designs, tuple(failures))
