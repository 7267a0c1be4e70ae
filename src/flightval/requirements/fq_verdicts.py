"""Flying-qualities verdicts of MIL-F-8785C / MIL-HDBK-1797 (Class IV) for a required Level.

Split out of :mod:`flightval.requirements.flying_qualities`, which re-exports every name.
Units: frequencies [rad/s], times [s], n/α [g/rad], CAP [1/(g s²)] (``"g^-1 s^-2"``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from flightval.requirements.fq_levels import (
    _LEVELS,
    EQUIVALENT_DELAY_MAX_S,
    PHUGOID_LIMITS,
    ROLL_MODE_TAU_MAX_S,
    SHORT_PERIOD_LIMITS,
    SPIRAL_T_DOUBLE_MIN_S,
    Category,
    Interval,
    RequiredLevel,
    _check_category,
    _check_level,
    cap_level,
    control_anticipation_parameter,
    dutch_roll_limits,
    dutch_roll_wn_level,
    dutch_roll_zeta_level,
    dutch_roll_zeta_wn_level,
    equivalent_delay_level,
    phugoid_level,
    roll_tau_level,
    short_period_wn_level,
    short_period_zeta_level,
    spiral_level,
)
from flightval.requirements.fq_modes import _join
from flightval.requirements.verdict import RequirementVerdict, judge

__all__ = ["flying_qualities_verdicts"]


# -- verdicts -----------------------------------------------------------------------------------

_FIG = {"A": "Fig. 1", "B": "Fig. 2", "C": "Fig. 3"}


def _where(category: str, level: int, combat: bool = False, class_iv: bool = True) -> str:
    cls = "Class IV, " if class_iv else ""
    cmb = ", combat/ground attack" if combat and category == "A" else ""
    return f"({cls}Cat {category}{cmb}, Level {level})"


def _details(level: int, category: str, required_level: int, **extra: Any) -> dict[str, Any]:
    return {"level": level, "category": category, "required_level": required_level, **extra}


def _verdict_two_sided(
    name: str,
    measured: float,
    bounds: Interval,
    unit: str,
    what: str,
    source: str,
    where: str,
    note: str,
    details: dict[str, Any],
) -> RequirementVerdict:
    """One verdict for lower ≤ x ≤ upper, judged against the nearer bound (nan: the lower)."""
    m = float(measured)
    margin_lo, margin_hi = m - bounds.lower, bounds.upper - m
    upper_nearer = not math.isnan(m) and margin_hi < margin_lo
    if upper_nearer:
        req, cmp = bounds.upper, "<="
    else:
        req, cmp = bounds.lower, ">="
    u = "" if unit == "-" else f" {unit}"
    text = f"{what} {bounds}{u} {where}; judged against the nearer bound: {cmp} {req:g}{u}"
    return judge(
        name, m, req, cmp, unit, text, source, note=note,  # type: ignore[arg-type]
        details={**details, "lower": bounds.lower, "upper": bounds.upper},
    )  # fmt: skip


def flying_qualities_verdicts(
    *,
    sp_wn_rps: float | None = None,
    sp_zeta: float | None = None,
    n_alpha_g_per_rad: float | None = None,
    phugoid_zeta: float | None = None,
    phugoid_t_double_s: float | None = None,
    dutch_roll_wn_rps: float | None = None,
    dutch_roll_zeta: float | None = None,
    roll_tau_s: float | None = None,
    spiral_t_double_s: float | None = None,
    tau_e_s: float | None = None,
    category: Category = "A",
    required_level: RequiredLevel = 1,
    combat: bool = False,
    notes: Mapping[str, str] | None = None,
) -> list[RequirementVerdict]:
    """Flying-qualities verdicts of MIL-F-8785C / MIL-HDBK-1797 (Class IV) for a required Level.

    A criterion whose value is None is not judged (absent); a nan value is judged and fails
    (Level 4: it could not be measured). Each verdict's ``details`` carry the Level reached
    (``level``), the category and the required Level.

    Two-sided limits (ζsp, CAP) give one verdict each, judged against the nearer bound of the
    required Level's interval (in the verdict's unit): ``required`` and ``comparison`` are
    that bound's, ``margin`` the distance to it (negative outside); ``details`` carry both
    bounds.

    Parameters
    ----------
    sp_wn_rps, sp_zeta : float, optional
        Short-period (modal or LOES) ωsp [rad/s] and ζsp [-].
    n_alpha_g_per_rad : float, optional
        n/α [g/rad]; with ``sp_wn_rps`` gives CAP = ωsp²/(n/α) [1/(g s²)].
    phugoid_zeta : float, optional
        ζp [-] (1 for an overdamped phugoid, nan for an aperiodic divergence).
    phugoid_t_double_s : float, optional
        Phugoid time to double amplitude [s] (+inf when stable; default from ζp).
    dutch_roll_wn_rps, dutch_roll_zeta : float, optional
        ωd [rad/s] and ζd [-] (both needed for the ζd ωd verdict).
    roll_tau_s : float, optional
        Roll-mode time constant τR [s] (≤ 0 or nan: unstable or missing, fails).
    spiral_t_double_s : float, optional
        Spiral time to double amplitude [s], +inf when stable.
    tau_e_s : float, optional
        Equivalent time delay of the pitch response τe [s].
    category : {"A", "B", "C"}
        Flight-phase category.
    required_level : {1, 2, 3}
        The Level each criterion must meet.
    combat : bool
        Category A combat / ground-attack phases (ζd ≥ 0.4 for Level 1).
    notes : mapping, optional
        Extra note per verdict name (e.g. how the short period was identified).

    Returns
    -------
    list of RequirementVerdict
        In this order, those judged: ``fq_short_period_wn_rps``, ``fq_short_period_zeta``,
        ``fq_cap``, ``fq_phugoid_zeta``, ``fq_dutch_roll_wn_rps``, ``fq_dutch_roll_zeta``,
        ``fq_dutch_roll_zeta_wn``, ``fq_roll_tau_s``, ``fq_spiral_t2_s``,
        ``fq_equivalent_delay_s``, then ``fq_level`` (the worst Level over the criteria judged
        <= ``required_level``; not returned when nothing was judged).
    """
    cat = _check_category(category)
    req = _check_level(required_level)
    notes = dict(notes or {})
    out: list[RequirementVerdict] = []
    levels: dict[str, int] = {}

    def note(name: str, value: float, extra: str = "") -> str:
        nan = "not measurable (nan)" if math.isnan(value) else ""
        return _join(notes.get(name, ""), extra, nan)

    def add(v: RequirementVerdict) -> None:
        out.append(v)
        levels[v.name] = int(v.details["level"])

    sp_lim = SHORT_PERIOD_LIMITS[cat][req]
    if sp_wn_rps is not None:
        name, m = "fq_short_period_wn_rps", float(sp_wn_rps)
        lv = short_period_wn_level(m, cat)
        bound = sp_lim.wn_rps.lower
        extra = ""
        if bound == 0.0:
            extra = f"no ωsp minimum for Cat {cat} at Level {req} ({_FIG[cat]}): only measured"
        add(judge(
            name, m, bound, ">=", "rad/s",
            f"short-period natural frequency ωsp >= {bound:g} rad/s {_where(cat, req)}",
            f"MIL-F-8785C 3.2.2.1.1, {_FIG[cat]} {_where(cat, req)}",
            note=note(name, m, extra),
            details=_details(lv, cat, req, level_bounds_rps={
                lv_: SHORT_PERIOD_LIMITS[cat][lv_].wn_rps.lower for lv_ in _LEVELS}),
        ))  # fmt: skip
    if sp_zeta is not None:
        name, m = "fq_short_period_zeta", float(sp_zeta)
        add(_verdict_two_sided(
            name, m, sp_lim.zeta, "-", "short-period damping ratio ζsp",
            f"MIL-F-8785C 3.2.2.1.2, Table IV {_where(cat, req)}", _where(cat, req),
            note(name, m), _details(short_period_zeta_level(m, cat), cat, req),
        ))  # fmt: skip
    if sp_wn_rps is not None and n_alpha_g_per_rad is not None:
        name = "fq_cap"
        m = control_anticipation_parameter(float(sp_wn_rps), float(n_alpha_g_per_rad))
        extra = ""
        if req == 3:
            extra = f"no Level 3 CAP boundary in {_FIG[cat]}: CAP >= 0"
        add(_verdict_two_sided(
            name, m, sp_lim.cap_per_g_s2, "g^-1 s^-2",
            "control anticipation parameter CAP = ωsp²/(n/α)",
            f"MIL-F-8785C 3.2.2.1.1, {_FIG[cat]} {_where(cat, req)}", _where(cat, req),
            note(name, m, extra),
            _details(cap_level(m, cat), cat, req, n_alpha_g_per_rad=float(n_alpha_g_per_rad),
                     wn_rps=float(sp_wn_rps)),
        ))  # fmt: skip
    if phugoid_zeta is not None:
        name, z = "fq_phugoid_zeta", float(phugoid_zeta)
        t2 = phugoid_t_double_s
        t2 = (math.inf if z >= 0.0 else math.nan) if t2 is None else float(t2)
        lv = phugoid_level(z, t2)
        lim = PHUGOID_LIMITS[req]
        src = f"MIL-F-8785C 3.2.1.2 (Level {req})"
        dets = _details(lv, cat, req, zeta=z, t_double_s=t2)
        if lim.zeta_min is not None:
            add(judge(
                name, z, lim.zeta_min, ">=", "-",
                f"phugoid damping ratio ζp >= {lim.zeta_min:g} (Level {req})", src,
                note=note(name, z), details=dets,
            ))  # fmt: skip
        else:
            bound = float(lim.t_double_min_s)  # type: ignore[arg-type]
            add(judge(
                name, t2, bound, ">=", "s",
                f"phugoid time to double amplitude T2 >= {bound:g} s (Level 3: ζp may be "
                "negative; a stable phugoid has T2 = inf)", src,
                note=note(name, t2, "Level 3 bounds the time to double, not ζp"), details=dets,
            ))  # fmt: skip
    if dutch_roll_wn_rps is not None or dutch_roll_zeta is not None:
        dr = dutch_roll_limits(cat, req, combat)
        where = _where(cat, req, combat)
        src = f"MIL-F-8785C 3.3.1.1, Table VI {where}"
        wn = math.nan if dutch_roll_wn_rps is None else float(dutch_roll_wn_rps)
        z = math.nan if dutch_roll_zeta is None else float(dutch_roll_zeta)
        if dutch_roll_wn_rps is not None:
            name = "fq_dutch_roll_wn_rps"
            add(judge(
                name, wn, dr.wn_min_rps, ">=", "rad/s",
                f"Dutch-roll natural frequency ωd >= {dr.wn_min_rps:g} rad/s {where}", src,
                note=note(name, wn), details=_details(dutch_roll_wn_level(wn, cat), cat, req),
            ))  # fmt: skip
        if dutch_roll_zeta is not None:
            name = "fq_dutch_roll_zeta"
            add(judge(
                name, z, dr.zeta_min, ">=", "-",
                f"Dutch-roll damping ratio ζd >= {dr.zeta_min:g} {where}", src,
                note=note(name, z),
                details=_details(dutch_roll_zeta_level(z, cat, combat), cat, req, combat=combat),
            ))  # fmt: skip
        if dutch_roll_wn_rps is not None and dutch_roll_zeta is not None:
            name, zw = "fq_dutch_roll_zeta_wn", z * wn
            extra = "Level 3: no ζd ωd minimum beyond ζd >= 0" if req == 3 else ""
            add(judge(
                name, zw, dr.zeta_wn_min_rps, ">=", "rad/s",
                f"Dutch-roll ζd ωd >= {dr.zeta_wn_min_rps:g} rad/s {where}", src,
                note=note(name, zw, extra),
                details=_details(dutch_roll_zeta_wn_level(zw, cat), cat, req),
            ))  # fmt: skip
    if roll_tau_s is not None:
        name, t = "fq_roll_tau_s", float(roll_tau_s)
        bound = ROLL_MODE_TAU_MAX_S[cat][req]
        extra = ""
        if t <= 0.0 or math.isinf(t):
            extra = f"unstable or neutral roll mode (τR = {t:g} s): judged as τR = inf"
            t = math.inf
        add(judge(
            name, t, bound, "<=", "s",
            f"roll-mode time constant τR <= {bound:g} s {_where(cat, req)}",
            f"MIL-F-8785C 3.3.1.2, Table IX {_where(cat, req)}",
            note=note(name, t, extra), details=_details(roll_tau_level(t, cat), cat, req),
        ))  # fmt: skip
    if spiral_t_double_s is not None:
        name, t = "fq_spiral_t2_s", float(spiral_t_double_s)
        bound = SPIRAL_T_DOUBLE_MIN_S[cat][req]
        add(judge(
            name, t, bound, ">=", "s",
            f"spiral time to double amplitude T2 >= {bound:g} s (stable: T2 = inf) "
            f"{_where(cat, req, class_iv=False)}",
            f"MIL-F-8785C 3.3.1.3, Table VIII {_where(cat, req, class_iv=False)}",
            note=note(name, t, "stable spiral" if t == math.inf else ""),
            details=_details(spiral_level(t, cat), cat, req),
        ))  # fmt: skip
    if tau_e_s is not None:
        name, t = "fq_equivalent_delay_s", float(tau_e_s)
        bound = EQUIVALENT_DELAY_MAX_S[req]
        add(judge(
            name, t, bound, "<=", "s",
            f"equivalent time delay of the pitch response τe <= {bound:g} s (Level {req})",
            f"MIL-F-8785C 3.2.2.1.3; MIL-HDBK-1797 4.2.1.2 (Level {req})",
            note=note(name, t), details=_details(equivalent_delay_level(t), cat, req),
        ))  # fmt: skip
    if levels:
        worst = max(levels.values())
        out.append(judge(
            "fq_level", float(worst), float(req), "<=", "-",
            f"worst flying-qualities Level of the {len(levels)} criteria judged <= {req} "
            f"(Class IV, Cat {cat}{', combat' if combat else ''})",
            "MIL-F-8785C 1.5 (Levels of flying qualities), 3.1.10",
            note=notes.get("fq_level", ""),
            details=_details(worst, cat, req, levels=dict(levels),
                             worst=[k for k, v in levels.items() if v == worst]),
        ))  # fmt: skip
    return out
