"""Robustness checks between schedule points on named systems (runs in worker processes).

For a design point i and a neighbour j (docs/architecture.md, "Sources of m(ω)": plant parameter
variation; the multiplicative test of Doyle & Stein, IEEE TAC 26(1), 1981; the additive form is
the small-gain theorem, Zhou, Doyle & Glover, *Robust and Optimal Control*, 1996, ch. 9):

* parameter-variation bound: ΔA = A_j - A_i, ΔB, ΔC → ΔG, both to first order
  (CΦΔB + ΔCΦB + CΦΔAΦB, Φ = (jωI - A_i)^-1) and exactly (G_j - G_i), from
  :func:`flightval.analysis.uncertainty.parameter_variation`. For a square plant the output
  multiplicative m_ij(ω) = σ_max(ΔG G_i^-1) is tested against σ_max(T_i(jω)) < 1/m_ij(ω),
  T_i = L (I + L)^-1 with L = -G_i K_i (the controller gives u = K_i y). For a non-square plant,
  or a G_i singular on the grid, the multiplicative form does not exist: that is said, and the
  additive small-gain form σ_max(ΔG) < 1/σ_max(K_i (I - G_i K_i)^-1) is reported instead; the
  exact check below decides.
* exact check: the point-i controller closed around the plant at j and at the trimmed and
  linearised midpoint: closed-loop eigenvalues, and disk margins at the plant input.

The margin of a bound is ``-20 log10(max_ω σ_max(Q) m)`` in dB, Q = T or K S: positive passes.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from flightval.design.controller import LinearController
from flightval.design.plant import physical_plant
from flightval.lti import LinearSystem, close_loop, loop_transfer
from flightval.schedule.flown import blend_controllers
from flightval.schedule.nodes import (
    get_cached_model,
    stability_summary,
    trim_and_linearize,
)
from flightval.schedule.nodes import (
    trim_from_data as _trim_from_data,
)

__all__ = ["bound_check", "check_pair", "exact_check", "loop_responses", "model_form_point"]


def _loop(plant: LinearSystem, ctrl: LinearController) -> tuple[LinearSystem, LinearController]:
    """(plant, controller), checked to be the named systems the checks close.

    Raises
    ------
    TypeError
        When either is not a named system (plain A..D data is no longer accepted).
    """
    if not isinstance(plant, LinearSystem) or not isinstance(ctrl, LinearController):
        raise TypeError(
            "schedule check: need a LinearSystem plant and a LinearController; got "
            f"{type(plant).__name__}, {type(ctrl).__name__}"
        )
    return plant, ctrl


def loop_responses(plant: LinearSystem, ctrl: LinearController, omega_rps: np.ndarray) -> dict:
    """Loop at the plant output (``analysis.loops.loop_quantities``) and σ_max(K S_o).

    Returns
    -------
    dict with 'G' (n, p, m), 'loop' (LoopQuantities at the output, square plants only, else
    None), 'sigma_T' (n,) or None, 'sigma_KS' (n,)
    """
    from flightval.analysis.loops import loop_quantities
    from flightval.analysis.sigma import freqresp, singular_values

    w = np.asarray(omega_rps, float)
    p_sys, neg_k = loop_transfer(*_loop(plant, ctrl), at="output")
    g = freqresp(p_sys, w)
    k = freqresp(neg_k, w)
    p, m = g.shape[1:]
    lq = loop_quantities(g, k, w, at="output")
    ks = k @ lq.S
    square = p == m
    return {
        "G": g,
        "loop": lq if square else None,
        "sigma_T": lq.sigma("T").max if square else None,
        "sigma_KS": singular_values(ks)[:, 0],
    }


def segment_checks(lq: Any, g_i: np.ndarray, pv: Any, omega_rps: np.ndarray) -> dict:
    """Spectral-radius test of the plant segment between two nodes, ρ(T_i Δ(jω)) < 1.

    With ``Δ = ΔG G_i^-1`` the plants ``G_t = (I + t Δ) G_i``, t in [0, 1], close with
    controller i as ``det(I + G_t K_i) = det(I + t Δ T_i) det(I + G_i K_i)``; a closed-loop pole
    can reach the imaginary axis along the segment only where ``-1/t`` is an eigenvalue of
    ``Δ T_i``, so ``ρ(T_i Δ) < 1`` at every frequency keeps every plant of the segment stable
    (generalised Nyquist; the same assumptions as the σ bound: Δ stable, i.e. G_i minimum phase
    and both plants stable). Since ``ρ(T Δ) <= σ_max(T) σ_max(Δ)`` it is never more
    conservative than the σ bound, and much less for an ill-conditioned plant, where the σ
    bound takes the worst direction of Δ against the worst direction of T (Skogestad &
    Postlethwaite, Multivariable Feedback Control, 2nd ed., sec. 8.5 and 8.10).

    Returns
    -------
    dict with 'segment_first_order' and 'segment_exact' (BoundCheck data, margin
    -20 log10 ρ [dB]) for the first-order and the exact ΔG
    """
    from flightval.analysis.verdict import compare

    g_inv = np.linalg.inv(g_i)
    out = {}
    for key, dg, what in (
        ("first_order", pv.delta_g_first_order, "first-order ΔG"),
        ("exact", pv.delta_g_exact, "exact G_j - G_i"),
    ):
        rho = np.max(np.abs(np.linalg.eigvals(lq.T @ (dg @ g_inv))), axis=1)
        out[f"segment_{key}"] = compare(
            f"parameter_variation_segment_{key}",
            omega_rps,
            rho,
            1.0,
            "upper",
            f"spectral radius rho(T_i ΔG G_i^-1) < 1, {what}: every plant between the nodes "
            "stable with controller i",
        )
    return out


def _verdict_data(v) -> dict:
    """A BoundCheck as plain data (non-finite numbers kept; rebuilt with ``BoundCheck(**d)``)."""
    return dataclasses.asdict(v)


def bound_check(
    plant_i: LinearSystem, ctrl_i: LinearController, plant_j: LinearSystem, omega_rps: np.ndarray
) -> dict:
    """Parameter-variation bound of controller i for the plant change i → j (module doc)."""
    from flightval.analysis.bounds import robust_stability_check
    from flightval.analysis.sigma import singular_values
    from flightval.analysis.uncertainty import SingularPlantError, parameter_variation
    from flightval.analysis.verdict import compare

    w = np.asarray(omega_rps, float)
    loops = loop_responses(plant_i, ctrl_i, w)
    pv = parameter_variation(_loop(plant_i, ctrl_i)[0], _loop(plant_j, ctrl_i)[0], w)
    out: dict[str, Any] = {"omega_rps": w, "note": ""}
    try:
        if pv.m_first_order is None:
            p, m = loops["G"].shape[1:]
            raise SingularPlantError(
                f"plant is non-square ({p} measurements x {m} commands): no output "
                "multiplicative form; additive bound reported"
            )
        # parameter_variation forms ΔG G_i^-1 and raises on a singular G_i
        out["kind"] = "multiplicative"
        out["m_first_order"] = pv.m_first_order
        out["m_exact"] = pv.m_exact
        out["sigma_Q"] = loops["sigma_T"]
        lq = loops["loop"]
        out["first_order"] = robust_stability_check(lq, pv.m_first_order, "first-order ΔG G_i^-1")
        out["exact"] = robust_stability_check(lq, pv.m_exact, "exact (G_j - G_i) G_i^-1")
        out.update(segment_checks(lq, loops["G"], pv, w))
    except SingularPlantError as exc:
        out["kind"] = "additive"
        out["note"] = str(exc)
        out["m_first_order"] = singular_values(pv.delta_g_first_order)[:, 0]
        out["m_exact"] = singular_values(pv.delta_g_exact)[:, 0]
        out["sigma_Q"] = loops["sigma_KS"]
        with np.errstate(divide="ignore"):
            for key, what in (("first_order", "first-order ΔG"), ("exact", "exact G_j - G_i")):
                out[key] = compare(
                    f"parameter_variation_additive_{key}",
                    w,
                    out["sigma_Q"],
                    1.0 / out[f"m_{key}"],
                    "upper",
                    f"sigma_max(K_i S_i) < 1/sigma_max(ΔG), {what} (additive small gain)",
                )
    for key in ("first_order", "exact", "segment_first_order", "segment_exact"):
        if key in out:
            out[key] = _verdict_data(out[key])
    return out


def exact_check(plant: LinearSystem, ctrl: LinearController) -> dict:
    """Controller closed around a plant: eigenvalues, stability, disk margin at the plant input.

    The disk margin is ``flightval.analysis.margins.disk_margin`` (exact H∞ peak of the
    balanced sensitivity at the plant input).
    """
    from flightval.analysis.margins import disk_margin

    p_sys, k = _loop(plant, ctrl)
    out = stability_summary(close_loop(p_sys, k).A)
    if out["stable"]:
        dm = disk_margin(*loop_transfer(p_sys, k, "output"), at="input")
        lo, hi = dm.gain_margin_db
        out.update(disk_margin=dm.alpha, disk_margin_omega_rps=dm.omega_rps,
                   gain_margin_db=[lo, hi], phase_margin_deg=dm.phase_margin_deg)  # fmt: skip
    else:
        out.update(disk_margin=0.0, disk_margin_omega_rps=math.nan, gain_margin_db=[0.0, 0.0],
                   phase_margin_deg=0.0)  # fmt: skip
    return out


def check_pair(spec: dict) -> dict:
    """Both directions of a neighbour pair (i → j and j → i), with the shared midpoint.

    Parameters
    ----------
    spec : dict with 'aircraft', 'xcg', 'gamma_rad', 'omega_rps', 'controller_dt_s',
        'discretisation', 'i', 'j' (design-point data from
        :func:`flightval.schedule.points.design_batch`)

    Each direction holds the bound of node i's controller for the plant change i → j, node i's
    controller closed around the plant at j (``exact_neighbour``), and the scheduled controller
    at the trimmed midpoint closed around the midpoint plant (``exact_midpoint``: the controller
    the simulator flies there, :func:`flightval.schedule.flown.blend_controllers`).
    """
    w = np.asarray(spec["omega_rps"], float)
    pi, pj = spec["i"], spec["j"]
    mid_vt = 0.5 * (pi["vt_fps"] + pj["vt_fps"])
    mid_alt = 0.5 * (pi["alt_ft"] + pj["alt_ft"])
    model = get_cached_model("casadi", spec["aircraft"])
    warm = _trim_from_data(pi.get("trim"), "casadi")
    _, lin_mid, msg = trim_and_linearize(
        model, mid_vt, mid_alt, spec["xcg"], spec["gamma_rad"], warm
    )
    result = {
        "midpoint": {
            "vt_fps": mid_vt,
            "alt_ft": mid_alt,
            "trimmed": lin_mid is not None,
            "message": msg,
            # reused when refinement makes this midpoint a node (each trim made once)
            "lin": lin_mid,
        }
    }
    # The controller flown at the midpoint: the schedule's blend of the two node controllers
    # (an edge midpoint has weight 1/2 on each end; ControllerSchedule.controller_at).
    scheduled = blend_controllers(
        [pi["controller"], pj["controller"]],
        [0.5, 0.5],
        float(spec.get("controller_dt_s", 0.01)),
        spec.get("discretisation", "zoh"),
    )
    for name, a, b in (("ij", pi, pj), ("ji", pj, pi)):
        res: dict[str, Any] = {"bound": bound_check(a["plant"], a["controller"], b["plant"], w)}
        res["exact_neighbour"] = exact_check(b["plant"], a["controller"])
        if lin_mid is not None:
            plant_mid = physical_plant(lin_mid, a["template"])
            res["exact_midpoint"] = exact_check(plant_mid, scheduled)
        else:
            res["exact_midpoint"] = None
        result[name] = res
    return result


def model_form_point(spec: dict) -> dict:
    """CasADi vs JSBSim at one design point: m(ω) of the JSBSim plant about the CasADi one.

    The JSBSim plant is built with the point's template from its own trim and linearisation
    (the run's, ``point['jsbsim_lin']``, when the node came from the run's own points);
    the bound (``flightval.analysis.model_form.model_form_error``, rule 'additive' for a
    non-square plant) is tested against the point's controller like a parameter variation
    (exact ΔG).
    """
    w = np.asarray(spec["omega_rps"], float)
    p = spec["point"]
    lin, msg = p.get("jsbsim_lin"), ""
    if lin is None:
        # A fresh JSBSim instance per point (~10 ms): JSBSim's trim depends on the FDM's
        # history at the 1e-11 level, and results must not depend on which worker ran which
        # point. (A run's own JSBSim linearisation at the point is used when it has one.)
        from flightval.models import get_model

        get_cached_model("jsbsim", spec["aircraft"])  # the first build per process loads data
        model = get_model("jsbsim", aircraft=spec["aircraft"])
        _, lin, msg = trim_and_linearize(
            model, p["vt_fps"], p["alt_ft"], spec["xcg"], spec["gamma_rad"], None
        )
    if lin is None:
        return {"trimmed": False, "message": f"JSBSim: {msg}"}
    try:
        plant_j = physical_plant(lin, p["template"])
    except ValueError as exc:
        return {"trimmed": True, "message": f"JSBSim plant: {exc}"}
    from flightval.analysis.bounds import robust_stability_check
    from flightval.analysis.model_form import model_form_error
    from flightval.analysis.verdict import compare

    loops = loop_responses(p["plant"], p["controller"], w)
    g_i = _loop(p["plant"], p["controller"])[0]
    mf = model_form_error(g_i, _loop(plant_j, p["controller"])[0], w, nonsquare="additive")
    if mf.kind == "multiplicative":
        sigma_q = loops["sigma_T"]
        check = robust_stability_check(loops["loop"], mf.m, "exact (G_j - G_i) G_i^-1")
    else:
        assert mf.m is not None  # the 'additive' rule always gives a bound
        sigma_q = loops["sigma_KS"]
        with np.errstate(divide="ignore"):
            check = compare(
                "parameter_variation_additive_exact",
                w,
                sigma_q,
                1.0 / mf.m,
                "upper",
                "sigma_max(K_i S_i) < 1/sigma_max(ΔG), exact G_j - G_i (additive small gain)",
            )
    return {
        "trimmed": True,
        "message": "",
        "kind": mf.kind,
        "note": mf.note,
        "m": mf.m,
        "sigma_Q": sigma_q,
        "check": _verdict_data(check),
        "exact": exact_check(plant_j, p["controller"]),
    }
