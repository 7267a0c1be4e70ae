"""The parameter box of one design at one envelope point, and its verdicts.

The loop is the design's physical plant G and controller K (``flightval.checks.design_loop``;
the loop broken at the plant output, as the schedule check: ``schedule.check.loop_responses``).
The box is the scenario's dispersions (``flightval.uncertainty.dispersions``) of the CasADi
model parameters; its plant directions are the exact sensitivities ∂A/∂p_i, ∂B/∂p_i,
∂C/∂p_i, ∂D/∂p_i of the CasADi linearisation at the point's trim
(``flightval.models.sensitivity``), carried through the design's physical-plant assembly
(actuators, selected states and outputs). The exact check relinearises the CasADi model at the
vertex parameters at the same trim (not re-trimmed). Formulation and caveats:
``flightval.uncertainty.box`` and docs/uncertainty.md.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from flightval.analysis.bounds import robust_stability_check
from flightval.analysis.verdict import BoundCheck, compare
from flightval.checks import bound_verdict, physical_plant_at
from flightval.design.result import Design
from flightval.linearize import Linearization
from flightval.lti import LinearSystem
from flightval.models.parameters import casadi_index, parameter
from flightval.models.sensitivity import linear_sensitivities, linearize_at
from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.schedule.check import loop_responses, segment_checks
from flightval.uncertainty.box import SCALE_MAX, SCALE_RTOL, BoxBound, box_bound, with_note
from flightval.uncertainty.dispersions import MIN_MULTIPLIER, Dispersion

__all__ = ["SOURCE", "parameter_box", "parameter_box_verdicts", "point_verdicts"]

#: The source every parameter-box verdict states.
SOURCE = "robustness to parameter dispersions (σ̄(T)·m < 1, Doyle & Stein 1981)"


def _directions(design: Design, lin: Linearization, sens, idx: Sequence[int], g0: LinearSystem):
    """(∂A, ∂B, ∂C, ∂D) of the physical plant per unit of each parameter: the plant assembly
    is affine in the linearisation, so the difference of two assemblies is its linear part."""
    out = []
    for i in idx:
        unit = np.zeros(sens.p.size)
        unit[i] = 1.0
        gi = physical_plant_at(design, sens.shifted(lin, unit))
        out.append((gi.A - g0.A, gi.B - g0.B, gi.C - g0.C, gi.D - g0.D))
    return out


def parameter_box(
    design: Design,
    lin: Linearization,
    dispersions: Sequence[Dispersion],
    model: Any,
    *,
    coverage_sigma: float = 3.0,
    omega_rps: np.ndarray | None = None,
) -> tuple[BoxBound, dict[str, Any]]:
    """The box bound of a design's loop for the CasADi-model dispersions.

    Parameters
    ----------
    design : the design at this point (its plant was built from ``lin``)
    lin : the CasADi linearisation at the point's trim
    dispersions : the scenario's dispersions; simulation-side parameters are skipped (noted)
    model : the ``CasadiF16`` the linearisation came from
    coverage_sigma : k of the Gaussian dispersions' box half-width k·σ [-]
    omega_rps : frequency grid [rad/s] (default: that of ``flightval.checks``)

    Returns
    -------
    (BoxBound, loops) : the bound, and the loop responses (``schedule.check.loop_responses``)
    """
    from flightval.checks import DEFAULT_OMEGA_RPS

    w = DEFAULT_OMEGA_RPS if omega_rps is None else np.asarray(omega_rps, float)
    used = [d for d in dispersions if parameter(d.name).where == "casadi"]
    skipped = [d.name for d in dispersions if parameter(d.name).where != "casadi"]
    idx = [casadi_index(d.name) for d in used]
    h = np.array([d.box_half_width(coverage_sigma) for d in used], float)
    g = design.plant.physical
    loops = loop_responses(g, design.controller, w)
    square = loops["loop"] is not None
    g0 = physical_plant_at(design, lin)
    sens = linear_sensitivities(model, lin.trim)
    p0 = sens.p

    def plant_at(delta: np.ndarray) -> LinearSystem:
        p = p0.copy()
        p[idx] += delta
        return physical_plant_at(design, linearize_at(model, lin.trim, p))

    mult = [hi for d, hi in zip(used, h, strict=True) if parameter(d.name).kind == "multiplier"]
    s_max = min([SCALE_MAX, *((1.0 - MIN_MULTIPLIER) / hi for hi in mult)])
    bb = box_bound(
        g0,
        loops["sigma_T"] if square else loops["sigma_KS"],
        "multiplicative" if square else "additive",
        _directions(design, lin, sens, idx, g0),
        h,
        w,
        names=[d.name for d in used],
        plant_at=plant_at,
        s_max=s_max,
    )
    if skipped:
        bb = with_note(bb, f"simulation-side parameters not in the linear box: {skipped}")
    return bb, loops


def _worst(checks: list[BoundCheck]) -> BoundCheck:
    return min(checks, key=lambda c: c.worst_margin_db)


def parameter_box_verdicts(
    bb: BoxBound, loops: dict[str, Any], coverage_sigma: float = 3.0
) -> list[RequirementVerdict]:
    """Verdicts of a box bound: the σ bound (first order and exact), the segment test (square
    plants) and the largest joint scale (first order and exact; ≥ 1 covers the dispersions)."""
    w = bb.omega_rps
    box = ", ".join(f"{n} ±{h:g}" for n, h in zip(bb.parameters, bb.half_widths, strict=True))
    checks: dict[str, BoundCheck] = {}
    if bb.kind == "multiplicative":
        lq = loops["loop"]
        checks["first_order"] = robust_stability_check(
            lq, bb.m_first_order, f"first-order ΔG G^-1 over the box ({bb.first_order_method})"
        )
        if bb.m_exact is not None:
            checks["exact"] = robust_stability_check(
                lq, bb.m_exact, "exact G(p) - G(p0) at the box vertices, same trim"
            )
        if bb.segments:
            seg = [segment_checks(lq, loops["G"], pv, w) for pv in bb.segments]
            for key in ("first_order", "exact"):
                checks[f"segment_{key}"] = _worst([s[f"segment_{key}"] for s in seg])
    else:
        for key, m in (("first_order", bb.m_first_order), ("exact", bb.m_exact)):
            if m is None:
                continue
            with np.errstate(divide="ignore"):
                checks[key] = compare(
                    "additive",
                    w,
                    loops["sigma_KS"],
                    1.0 / m,
                    "upper",
                    f"sigma_max(K S) < 1/sigma_max(ΔG), {key.replace('_', '-')} ΔG over the box "
                    "(additive small gain, non-square plant)",
                )
    out = [
        bound_verdict(dataclasses.replace(c, name=f"parameter_box_{key}"), SOURCE)
        for key, c in checks.items()
    ]
    per = {
        p.name: {
            "half_width": p.half_width,
            "scale_first_order": p.scale_first_order,
            "scale_exact": p.scale_exact,
            "peak_first_order": p.peak_first_order,
        }
        for p in bb.per_parameter
    }
    base = {
        "parameters": list(bb.parameters),
        "half_widths": list(bb.half_widths),
        "coverage_sigma": coverage_sigma,
        "kind": bb.kind,
        "first_order_method": bb.first_order_method,
        "n_vertices_first_order": bb.n_vertices_first_order,
        "n_vertices_exact": bb.n_vertices_exact,
        "scale_max": bb.scale_max,
        "scale_rtol": SCALE_RTOL,
        "per_parameter": per,
    }
    for key, scale, peak, worst in (
        ("first_order", bb.scale_first_order, bb.peak_first_order, bb.worst_vertex_first_order),
        ("exact", bb.scale_exact, bb.peak_exact, bb.worst_vertex_exact),
    ):
        if key == "exact" and bb.m_exact is None:
            continue
        how = "closed form" if key == "first_order" else f"bisection, rtol {SCALE_RTOL:g}"
        out.append(
            judge(
                f"parameter_box_scale_{key}",
                scale,
                1.0,
                ">=",
                "-",
                f"largest joint scale s on the dispersions ({box}) with σ̄(Q)·m < 1, "
                f"{key.replace('_', '-')} ΔG ({how}): scale >= 1, the stated dispersions "
                "are covered",
                SOURCE,
                note=bb.note,
                details={**base, "peak_at_scale_1": peak, "worst_vertex": list(worst)},
            )
        )
    return out


def point_verdicts(
    design: Design,
    lin: Linearization,
    uncertainty: Any,
    model: Any,
    omega_rps: np.ndarray | None = None,
) -> list[RequirementVerdict]:
    """The parameter-box verdicts of one design at one point for a scenario's
    ``[uncertainty]`` (``UncertaintyConfig``), as ``flightval.checks.check_design`` adds them.

    ``model`` None: the CasADi F-16 of this process's worker session (bundled data).
    """
    from flightval.uncertainty.dispersions import dispersions

    if model is None:
        from flightval.models import cached_model

        model = cached_model("casadi")
    disp = dispersions(uncertainty)
    if not any(parameter(d.name).where == "casadi" for d in disp):
        return []
    k = float(uncertainty.coverage_sigma)
    bb, loops = parameter_box(design, lin, disp, model, coverage_sigma=k, omega_rps=omega_rps)
    return parameter_box_verdicts(bb, loops, k)
