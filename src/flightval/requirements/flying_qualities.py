"""Flying-qualities requirements of MIL-F-8785C / MIL-HDBK-1797 for Class IV airplanes (fighters).

Pure functions over numbers and the closed-loop linear system:

1. Level tables (frozen dataclasses / read-only dicts, each citing its paragraph) and one function
   per criterion returning the Level reached (1, 2, 3, or 4 = worse than Level 3) for flight-phase
   categories A (default), B and C. Every boundary is inclusive.
2. :func:`identify_flying_modes`: short period, phugoid, Dutch roll, roll and spiral modes of a
   closed-loop A: the pole sets with the largest participation of each mode's airframe states
   (participation factors after Perez-Arriaga, Verghese & Schweppe 1982, as in
   :func:`flightval.linearize.identify_modes`, whose names are reported beside).
3. :func:`fit_pitch_loes`: low-order equivalent system (LOES) of the pitch-rate response
   q/q_cmd ≈ K (s + 1/Tθ2) e^(-τe s) / (s² + 2 ζsp ωsp s + ωsp²) fitted on 0.1-10 rad/s by
   minimising the mismatch function of MIL-HDBK-1797 (Hodgkinson).
4. :func:`flying_qualities_verdicts` / :func:`assess_flying_qualities`: the verdicts
   (:func:`flightval.requirements.verdict.judge`) for a required Level, and the worst Level.

Units: frequencies [rad/s], times [s], n/α [g/rad], CAP [1/(g s²)] (``"g^-1 s^-2"``).

The Level tables (:mod:`~flightval.requirements.fq_levels`), mode identification
(:mod:`~flightval.requirements.fq_modes`), LOES fit (:mod:`~flightval.requirements.fq_loes`) and
verdict builder (:mod:`~flightval.requirements.fq_verdicts`) live in their own modules; every
name is re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from flightval.requirements.fq_levels import (
    DUTCH_ROLL_LIMITS,
    DUTCH_ROLL_ZETA_MIN_COMBAT,
    EQUIVALENT_DELAY_MAX_S,
    G0_FPS2,
    LOES_GOOD_FIT_MAX,
    PHUGOID_LIMITS,
    ROLL_MODE_TAU_MAX_S,
    SHORT_PERIOD_LIMITS,
    SPIRAL_T_DOUBLE_MIN_S,
    Category,
    DutchRollLimits,
    Interval,
    Level,
    PhugoidLimits,
    RequiredLevel,
    ShortPeriodLimits,
    cap_level,
    check_required_level,
    control_anticipation_parameter,
    dutch_roll_level,
    dutch_roll_limits,
    dutch_roll_wn_level,
    dutch_roll_zeta_level,
    dutch_roll_zeta_wn_level,
    equivalent_delay_level,
    n_alpha_g_per_rad,
    phugoid_level,
    roll_tau_level,
    short_period_level,
    short_period_wn_level,
    short_period_zeta_level,
    spiral_level,
    time_to_double_s,
)
from flightval.requirements.fq_loes import (
    PitchLoesFit,
    fit_pitch_loes,
    loes_mismatch,
    loes_omega_grid,
    pitch_loes_response,
)
from flightval.requirements.fq_modes import (
    FlyingMode,
    FlyingModes,
    _join,
    identify_flying_modes,
)
from flightval.requirements.fq_verdicts import flying_qualities_verdicts
from flightval.requirements.verdict import RequirementVerdict

__all__ = [
    "DUTCH_ROLL_LIMITS",
    "DUTCH_ROLL_ZETA_MIN_COMBAT",
    "EQUIVALENT_DELAY_MAX_S",
    "G0_FPS2",
    "LOES_GOOD_FIT_MAX",
    "PHUGOID_LIMITS",
    "ROLL_MODE_TAU_MAX_S",
    "SHORT_PERIOD_LIMITS",
    "SPIRAL_T_DOUBLE_MIN_S",
    "Category",
    "DutchRollLimits",
    "FlyingMode",
    "FlyingModes",
    "FlyingQualities",
    "Interval",
    "Level",
    "PhugoidLimits",
    "PitchLoesFit",
    "RequiredLevel",
    "ShortPeriodLimits",
    "assess_flying_qualities",
    "cap_level",
    "check_required_level",
    "control_anticipation_parameter",
    "dutch_roll_level",
    "dutch_roll_limits",
    "dutch_roll_wn_level",
    "dutch_roll_zeta_level",
    "dutch_roll_zeta_wn_level",
    "equivalent_delay_level",
    "fit_pitch_loes",
    "flying_qualities_verdicts",
    "identify_flying_modes",
    "loes_mismatch",
    "loes_omega_grid",
    "n_alpha_g_per_rad",
    "phugoid_level",
    "pitch_loes_response",
    "roll_tau_level",
    "short_period_level",
    "short_period_wn_level",
    "short_period_zeta_level",
    "spiral_level",
    "time_to_double_s",
]


@dataclass(frozen=True)
class FlyingQualities:
    """Flying-qualities assessment of one closed loop.

    Attributes
    ----------
    category : {"A", "B", "C"}
    required_level : {1, 2, 3}
    combat : bool
    verdicts : tuple of RequirementVerdict
        As returned by :func:`flying_qualities_verdicts`.
    modes : FlyingModes or None
        The closed-loop modes.
    loes : PitchLoesFit or None
        The pitch LOES fit (used for the short period and τe when given).
    """

    category: Category
    required_level: RequiredLevel
    combat: bool
    verdicts: tuple[RequirementVerdict, ...]
    modes: FlyingModes | None = None
    loes: PitchLoesFit | None = None

    __json_extra__ = ("level", "passed")

    @property
    def level(self) -> int | None:
        """The worst Level reached (None when nothing was judged)."""
        for v in self.verdicts:
            if v.name == "fq_level":
                return int(v.measured)
        return None

    @property
    def passed(self) -> bool:
        return all(v.passed for v in self.verdicts)

    def verdict(self, name: str) -> RequirementVerdict:
        for v in self.verdicts:
            if v.name == name:
                return v
        raise KeyError(f"no verdict {name!r}; verdicts: {', '.join(v.name for v in self.verdicts)}")


def assess_flying_qualities(
    modes: FlyingModes | None = None,
    *,
    loes: PitchLoesFit | None = None,
    n_alpha_g_per_rad: float | None = None,
    tau_e_s: float | None = None,
    category: Category = "A",
    required_level: RequiredLevel = 1,
    combat: bool = False,
) -> FlyingQualities:
    """Verdicts from the closed-loop modes and (optionally) the pitch LOES fit.

    The short period (ωsp, ζsp, CAP) and τe are those of ``loes`` when given (the response the
    pilot feels, MIL-HDBK-1797 equivalent systems), else the modal short period; ``tau_e_s``
    overrides the LOES delay. Modes that are None (axis absent) are not judged; modes not found
    are judged with nan (fail).

    Parameters
    ----------
    modes : FlyingModes, optional
        From :func:`identify_flying_modes`.
    loes : PitchLoesFit, optional
        From :func:`fit_pitch_loes`.
    n_alpha_g_per_rad : float, optional
        n/α [g/rad] for CAP (e.g. :func:`n_alpha_g_per_rad` of the airspeed and 1/Tθ2).
    tau_e_s : float, optional
        Equivalent time delay [s].
    category, required_level, combat
        As in :func:`flying_qualities_verdicts`.
    """
    m = modes or FlyingModes()
    notes: dict[str, str] = {}
    sp_wn = sp_zeta = None
    if loes is not None:
        sp_wn, sp_zeta = loes.wn_rps, loes.zeta
        how = f"pitch LOES fit of q/q_cmd (M = {loes.mismatch:.3g}"
        how += ")" if loes.good_fit else f" > {LOES_GOOD_FIT_MAX:g}: poor fit)"
        for k in ("fq_short_period_wn_rps", "fq_short_period_zeta", "fq_cap"):
            notes[k] = how
        if tau_e_s is None:
            tau_e_s = loes.tau_e_s
            notes["fq_equivalent_delay_s"] = how
    elif m.short_period is not None:
        sp = m.short_period
        sp_wn, sp_zeta = sp.wn_rps, sp.zeta
        for k in ("fq_short_period_wn_rps", "fq_short_period_zeta", "fq_cap"):
            notes[k] = _join(f"modal: {sp.how}", sp.note)
    kwargs: dict[str, Any] = {}
    if m.phugoid is not None:
        kwargs.update(phugoid_zeta=m.phugoid.zeta, phugoid_t_double_s=m.phugoid.t_double_s)
        notes["fq_phugoid_zeta"] = _join(m.phugoid.how, m.phugoid.note)
    if m.dutch_roll is not None:
        kwargs.update(dutch_roll_wn_rps=m.dutch_roll.wn_rps, dutch_roll_zeta=m.dutch_roll.zeta)
        for k in ("fq_dutch_roll_wn_rps", "fq_dutch_roll_zeta", "fq_dutch_roll_zeta_wn"):
            notes[k] = _join(m.dutch_roll.how, m.dutch_roll.note)
    if m.roll is not None:
        kwargs["roll_tau_s"] = m.roll.tau_s
        notes["fq_roll_tau_s"] = _join(m.roll.how, m.roll.note)
    if m.spiral is not None:
        kwargs["spiral_t_double_s"] = m.spiral.t_double_s
        notes["fq_spiral_t2_s"] = _join(m.spiral.how, m.spiral.note)
    verdicts = flying_qualities_verdicts(
        sp_wn_rps=sp_wn, sp_zeta=sp_zeta,
        n_alpha_g_per_rad=n_alpha_g_per_rad if sp_wn is not None else None,
        tau_e_s=tau_e_s, category=category, required_level=required_level, combat=combat,
        notes=notes, **kwargs,
    )  # fmt: skip
    return FlyingQualities(
        category=category, required_level=required_level, combat=combat,
        verdicts=tuple(verdicts), modes=modes, loes=loes,
    )  # fmt: skip
