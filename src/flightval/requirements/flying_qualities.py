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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from flightval.errors import InputError
from flightval.linearize import Mode, identify_modes
from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.serialize import to_jsonable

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

#: Flight-phase category (MIL-F-8785C 1.3.3): A non-terminal precision (default), B non-terminal
#: gradual, C terminal.
Category = Literal["A", "B", "C"]
#: Level of flying qualities (MIL-F-8785C 1.5); 4 means "worse than Level 3".
Level = Literal[1, 2, 3, 4]
RequiredLevel = Literal[1, 2, 3]

#: Standard gravity [ft/s²] (n/α in g/rad from 1/Tθ2).
G0_FPS2: float = 32.174
#: MIL-HDBK-1797: a LOES fit with mismatch M ≤ 10 is a good fit.
LOES_GOOD_FIT_MAX: float = 10.0
#: Real parts smaller than this are neutral poles (time to double infinite) [1/s].
NEUTRAL_TOL_1PS: float = 1e-9

_CATEGORIES: tuple[str, ...] = ("A", "B", "C")
_LEVELS: tuple[int, ...] = (1, 2, 3)
_LN2 = math.log(2.0)


# -- Level tables -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Interval:
    """Closed interval lower ≤ x ≤ upper (either end may be infinite). nan is never inside."""

    lower: float = -math.inf
    upper: float = math.inf

    def contains(self, x: float) -> bool:
        x = float(x)
        return bool(self.lower <= x <= self.upper)

    def __str__(self) -> str:
        if math.isinf(self.upper):
            return f">= {self.lower:g}"
        if math.isinf(self.lower):
            return f"<= {self.upper:g}"
        return f"in [{self.lower:g}, {self.upper:g}]"


@dataclass(frozen=True)
class ShortPeriodLimits:
    """Short-period limits of one category and Level, Class IV.

    MIL-F-8785C 3.2.2.1.1 (Figs. 1-3: CAP = ωsp²/(n/α) and ωsp for Categories A, B, C) and
    3.2.2.1.2 (Table IV: ζsp). Figs. 1-3 have no Level 3 boundary (any CAP > 0 and any ωsp
    is Level 3), Fig. 2 (Category B) has no ωsp minimum.

    Attributes
    ----------
    zeta : Interval
        Short-period damping ratio ζsp [-].
    cap_per_g_s2 : Interval
        Control anticipation parameter [1/(g s²)].
    wn_rps : Interval
        Short-period natural frequency ωsp [rad/s].
    """

    zeta: Interval
    cap_per_g_s2: Interval
    wn_rps: Interval


#: ``SHORT_PERIOD_LIMITS[category][level]`` (MIL-F-8785C 3.2.2.1.1 Figs. 1-3, 3.2.2.1.2 Table IV).
SHORT_PERIOD_LIMITS: Mapping[str, Mapping[int, ShortPeriodLimits]] = MappingProxyType({
    "A": MappingProxyType({
        1: ShortPeriodLimits(Interval(0.35, 1.30), Interval(0.28, 3.6), Interval(1.0)),
        2: ShortPeriodLimits(Interval(0.25, 2.0), Interval(0.16, 10.0), Interval(0.6)),
        3: ShortPeriodLimits(Interval(0.15), Interval(0.0), Interval(0.0)),
    }),
    "B": MappingProxyType({
        1: ShortPeriodLimits(Interval(0.30, 2.0), Interval(0.085, 3.6), Interval(0.0)),
        2: ShortPeriodLimits(Interval(0.20, 2.0), Interval(0.038, 10.0), Interval(0.0)),
        3: ShortPeriodLimits(Interval(0.15), Interval(0.0), Interval(0.0)),
    }),
    "C": MappingProxyType({
        1: ShortPeriodLimits(Interval(0.35, 1.30), Interval(0.16, 3.6), Interval(0.87)),
        2: ShortPeriodLimits(Interval(0.25, 2.0), Interval(0.05, 10.0), Interval(0.6)),
        3: ShortPeriodLimits(Interval(0.15), Interval(0.0), Interval(0.0)),
    }),
})  # fmt: skip


@dataclass(frozen=True)
class PhugoidLimits:
    """Phugoid stability of one Level, MIL-F-8785C 3.2.1.2 (all classes and categories).

    Attributes
    ----------
    zeta_min : float or None
        Minimum phugoid damping ratio ζp [-] (None: not bounded at this Level).
    t_double_min_s : float or None
        Minimum time to double amplitude T2 [s] of an unstable phugoid (None: not bounded).
    """

    zeta_min: float | None = None
    t_double_min_s: float | None = None


#: ``PHUGOID_LIMITS[level]`` (MIL-F-8785C 3.2.1.2): ζp ≥ 0.04, ζp ≥ 0, T2 ≥ 55 s.
PHUGOID_LIMITS: Mapping[int, PhugoidLimits] = MappingProxyType({
    1: PhugoidLimits(zeta_min=0.04),
    2: PhugoidLimits(zeta_min=0.0),
    3: PhugoidLimits(t_double_min_s=55.0),
})  # fmt: skip


@dataclass(frozen=True)
class DutchRollLimits:
    """Minimum Dutch-roll frequency and damping of one category and Level, Class IV.

    MIL-F-8785C 3.3.1.1, Table VI. Level 3 bounds ζd ≥ 0 and ωd ≥ 0.4 only (ζd ωd ≥ 0 follows).

    Attributes
    ----------
    zeta_min : float
        Minimum ζd [-].
    zeta_wn_min_rps : float
        Minimum ζd ωd [rad/s].
    wn_min_rps : float
        Minimum ωd [rad/s].
    """

    zeta_min: float
    zeta_wn_min_rps: float
    wn_min_rps: float


#: MIL-F-8785C 3.3.1.1, Table VI: Level 1 ζd minimum of Category A combat (CO) and ground attack
#: (GA) phases, Class IV (``combat=True``).
DUTCH_ROLL_ZETA_MIN_COMBAT: float = 0.4

_DR_L2 = DutchRollLimits(0.02, 0.05, 0.4)
_DR_L3 = DutchRollLimits(0.0, 0.0, 0.4)
#: ``DUTCH_ROLL_LIMITS[category][level]`` (MIL-F-8785C 3.3.1.1, Table VI, Class IV; without the
#: combat ζd of :data:`DUTCH_ROLL_ZETA_MIN_COMBAT`, see :func:`dutch_roll_limits`).
DUTCH_ROLL_LIMITS: Mapping[str, Mapping[int, DutchRollLimits]] = MappingProxyType({
    "A": MappingProxyType({1: DutchRollLimits(0.19, 0.35, 1.0), 2: _DR_L2, 3: _DR_L3}),
    "B": MappingProxyType({1: DutchRollLimits(0.08, 0.15, 0.4), 2: _DR_L2, 3: _DR_L3}),
    "C": MappingProxyType({1: DutchRollLimits(0.08, 0.15, 1.0), 2: _DR_L2, 3: _DR_L3}),
})  # fmt: skip

#: ``ROLL_MODE_TAU_MAX_S[category][level]``: maximum roll-mode time constant τR [s],
#: MIL-F-8785C 3.3.1.2, Table IX (Class IV).
ROLL_MODE_TAU_MAX_S: Mapping[str, Mapping[int, float]] = MappingProxyType({
    "A": MappingProxyType({1: 1.0, 2: 1.4, 3: 10.0}),
    "B": MappingProxyType({1: 1.4, 2: 3.0, 3: 10.0}),
    "C": MappingProxyType({1: 1.0, 2: 1.4, 3: 10.0}),
})  # fmt: skip

#: ``SPIRAL_T_DOUBLE_MIN_S[category][level]``: minimum time to double amplitude of an unstable
#: spiral [s], MIL-F-8785C 3.3.1.3, Table VIII. A stable spiral meets every Level.
SPIRAL_T_DOUBLE_MIN_S: Mapping[str, Mapping[int, float]] = MappingProxyType({
    "A": MappingProxyType({1: 12.0, 2: 8.0, 3: 4.0}),
    "B": MappingProxyType({1: 20.0, 2: 8.0, 3: 4.0}),
    "C": MappingProxyType({1: 12.0, 2: 8.0, 3: 4.0}),
})  # fmt: skip

#: ``EQUIVALENT_DELAY_MAX_S[level]``: maximum equivalent time delay τe [s] of the pitch response,
#: MIL-F-8785C 3.2.2.1.3 / MIL-HDBK-1797 4.2.1.2 (all classes and categories).
EQUIVALENT_DELAY_MAX_S: Mapping[int, float] = MappingProxyType({1: 0.10, 2: 0.20, 3: 0.25})


_CATEGORY_OF: dict[str, Category] = {"A": "A", "B": "B", "C": "C"}
_REQUIRED_LEVEL_OF: dict[int, RequiredLevel] = {1: 1, 2: 2, 3: 3}


def _check_category(category: str) -> Category:
    if category not in _CATEGORIES:
        raise InputError(f"category={category!r}; allowed: 'A', 'B', 'C'")
    return _CATEGORY_OF[category]


def _check_level(level: int) -> RequiredLevel:
    if level not in _LEVELS:
        raise InputError(f"required_level={level!r}; allowed: 1, 2, 3")
    return _REQUIRED_LEVEL_OF[int(level)]


def check_required_level(level: int) -> RequiredLevel:
    """``level`` as a required Level 1, 2 or 3.

    Raises
    ------
    InputError
        For any other value.
    """
    return _check_level(level)


def _first_level(meets: Callable[[int], bool]) -> Level:
    """The best Level whose limits are met (the tables are nested), 4 when none is."""
    for level in _LEVELS:
        if meets(level):
            return level  # type: ignore[return-value]
    return 4


# -- Level of each criterion --------------------------------------------------------------------


def control_anticipation_parameter(wn_rps: float, n_alpha_g_per_rad: float) -> float:
    """CAP = ωsp² / (n/α) [1/(g s²)] (MIL-F-8785C 3.2.2.1.1).

    Parameters
    ----------
    wn_rps : float
        Short-period natural frequency ωsp [rad/s].
    n_alpha_g_per_rad : float
        Steady normal-acceleration change per unit angle of attack n/α [g/rad].
    """
    return float(wn_rps) ** 2 / float(n_alpha_g_per_rad)


def n_alpha_g_per_rad(vt_fps: float, inv_t_theta2_rps: float, g_fps2: float = G0_FPS2) -> float:
    """n/α ≈ (V/g)(1/Tθ2) [g/rad] (MIL-HDBK-1797 4.2.1.2 guidance, constant-speed approximation).

    Parameters
    ----------
    vt_fps : float
        True airspeed [ft/s].
    inv_t_theta2_rps : float
        1/Tθ2, the zero of the pitch-attitude response [1/s].
    g_fps2 : float
        Gravity [ft/s²].
    """
    return float(vt_fps) * float(inv_t_theta2_rps) / float(g_fps2)


def time_to_double_s(eigenvalue: complex) -> float:
    """ln 2 / Re(λ) [s] for an unstable mode, +inf for a stable or neutral one (nan for nan)."""
    re = complex(eigenvalue).real
    if math.isnan(re):
        return math.nan
    return _LN2 / re if re > 0.0 else math.inf


def short_period_zeta_level(zeta: float, category: Category = "A") -> Level:
    """Level of ζsp [-], MIL-F-8785C 3.2.2.1.2, Table IV (Class IV)."""
    lim = SHORT_PERIOD_LIMITS[_check_category(category)]
    return _first_level(lambda lv: lim[lv].zeta.contains(zeta))


def cap_level(cap_per_g_s2: float, category: Category = "A") -> Level:
    """Level of CAP [1/(g s²)], MIL-F-8785C 3.2.2.1.1, Figs. 1 (A), 2 (B), 3 (C), Class IV.

    Outside the Level 2 boundaries is Level 3 (no Level 3 boundary in Figs. 1-3); a nan or
    negative CAP (diverging short period) is 4.
    """
    lim = SHORT_PERIOD_LIMITS[_check_category(category)]
    return _first_level(lambda lv: lim[lv].cap_per_g_s2.contains(cap_per_g_s2))


def short_period_wn_level(wn_rps: float, category: Category = "A") -> Level:
    """Level of ωsp [rad/s], MIL-F-8785C 3.2.2.1.1, Figs. 1 and 3 (Class IV; no minimum in
    Fig. 2 for Category B, none for Level 3). nan is 4."""
    lim = SHORT_PERIOD_LIMITS[_check_category(category)]
    return _first_level(lambda lv: lim[lv].wn_rps.contains(wn_rps))


def short_period_level(
    wn_rps: float,
    zeta: float,
    n_alpha_g_per_rad: float | None = None,
    category: Category = "A",
) -> Level:
    """Worst Level of ζsp, ωsp and (when n/α [g/rad] is given) CAP, MIL-F-8785C 3.2.2.1."""
    levels = [short_period_zeta_level(zeta, category), short_period_wn_level(wn_rps, category)]
    if n_alpha_g_per_rad is not None:
        cap = control_anticipation_parameter(wn_rps, n_alpha_g_per_rad)
        levels.append(cap_level(cap, category))
    return max(levels)


def phugoid_level(zeta: float, t_double_s: float | None = None) -> Level:
    """Level of the phugoid, MIL-F-8785C 3.2.1.2.

    Parameters
    ----------
    zeta : float
        Phugoid damping ratio ζp [-] (nan when it has none, e.g. an aperiodic divergence).
    t_double_s : float, optional
        Time to double amplitude [s] (+inf when stable). Default: +inf when ζp ≥ 0, else nan.

    Returns
    -------
    1 for ζp ≥ 0.04, 2 for ζp ≥ 0, 3 for T2 ≥ 55 s, else 4.
    """
    z = float(zeta)
    t2 = (math.inf if z >= 0.0 else math.nan) if t_double_s is None else float(t_double_s)

    def meets(level: int) -> bool:
        lim = PHUGOID_LIMITS[level]
        ok = True
        if lim.zeta_min is not None:
            ok = ok and z >= lim.zeta_min
        if lim.t_double_min_s is not None:
            ok = ok and t2 >= lim.t_double_min_s
        return ok

    return _first_level(meets)


def dutch_roll_limits(
    category: Category = "A", level: int = 1, combat: bool = False
) -> DutchRollLimits:
    """Table VI limits (MIL-F-8785C 3.3.1.1, Class IV) of one category and Level; ``combat``
    raises the Category A Level 1 ζd minimum to 0.4 (combat and ground-attack phases)."""
    lim = DUTCH_ROLL_LIMITS[_check_category(category)][_check_level(level)]
    if combat and category == "A" and level == 1:
        return DutchRollLimits(DUTCH_ROLL_ZETA_MIN_COMBAT, lim.zeta_wn_min_rps, lim.wn_min_rps)
    return lim


def dutch_roll_zeta_level(zeta: float, category: Category = "A", combat: bool = False) -> Level:
    """Level of ζd [-], MIL-F-8785C 3.3.1.1, Table VI (Class IV)."""
    z = float(zeta)
    return _first_level(lambda lv: z >= dutch_roll_limits(category, lv, combat).zeta_min)


def dutch_roll_zeta_wn_level(zeta_wn_rps: float, category: Category = "A") -> Level:
    """Level of ζd ωd [rad/s], MIL-F-8785C 3.3.1.1, Table VI (Class IV)."""
    x = float(zeta_wn_rps)
    return _first_level(lambda lv: x >= dutch_roll_limits(category, lv).zeta_wn_min_rps)


def dutch_roll_wn_level(wn_rps: float, category: Category = "A") -> Level:
    """Level of ωd [rad/s], MIL-F-8785C 3.3.1.1, Table VI (Class IV); ωd < 0.4 is 4."""
    w = float(wn_rps)
    return _first_level(lambda lv: w >= dutch_roll_limits(category, lv).wn_min_rps)


def dutch_roll_level(
    wn_rps: float, zeta: float, category: Category = "A", combat: bool = False
) -> Level:
    """Worst Level of ζd, ζd ωd and ωd, MIL-F-8785C 3.3.1.1, Table VI (Class IV)."""
    return max(
        dutch_roll_zeta_level(zeta, category, combat),
        dutch_roll_zeta_wn_level(float(zeta) * float(wn_rps), category),
        dutch_roll_wn_level(wn_rps, category),
    )


def roll_tau_level(tau_s: float, category: Category = "A") -> Level:
    """Level of the roll-mode time constant τR [s], MIL-F-8785C 3.3.1.2, Table IX (Class IV).

    τR ≤ 0, +inf or nan (an unstable, neutral or missing roll subsidence) is 4.
    """
    lim = ROLL_MODE_TAU_MAX_S[_check_category(category)]
    t = float(tau_s)
    return _first_level(lambda lv: 0.0 < t <= lim[lv])


def spiral_level(t_double_s: float, category: Category = "A") -> Level:
    """Level of the spiral mode, MIL-F-8785C 3.3.1.3, Table VIII.

    Parameters
    ----------
    t_double_s : float
        Time to double amplitude [s] of an unstable spiral; +inf for a stable or neutral spiral
        (which meets every Level). nan is 4.

    Raises
    ------
    InputError
        For t_double_s ≤ 0 (a time to half amplitude is not a time to double: pass +inf).
    """
    lim = SPIRAL_T_DOUBLE_MIN_S[_check_category(category)]
    t = float(t_double_s)
    if t <= 0.0:
        raise InputError(f"t_double_s={t!r}: must be > 0 (+inf for a stable spiral)")
    return _first_level(lambda lv: t >= lim[lv])


def equivalent_delay_level(tau_e_s: float) -> Level:
    """Level of the equivalent time delay τe [s], MIL-F-8785C 3.2.2.1.3 / MIL-HDBK-1797 4.2.1.2."""
    t = float(tau_e_s)
    return _first_level(lambda lv: t <= EQUIVALENT_DELAY_MAX_S[lv])


# -- modes of the closed loop -------------------------------------------------------------------

_SP_STATES = ("alpha", "w", "q")
_PH_STATES = ("vt", "u", "theta")
_DR_STATES = ("beta", "v", "r")
_ROLL_STATES = ("p",)
_SPIRAL_STATES = ("phi",)
_AIRFRAME_STATES = ("vt", "u", "alpha", "w", "beta", "v", "phi", "theta", "psi", "p", "q", "r")


def _key(state: str) -> str:
    return state.strip().lower().replace("-", "_")


@dataclass(frozen=True)
class FlyingMode:
    """One flying-qualities mode of a closed loop.

    Attributes
    ----------
    name : str
        'short period', 'phugoid', 'dutch roll', 'roll' or 'spiral'.
    found : bool
        False when the axis' airframe states are present but no pole set has enough of their
        participation (e.g. roll and spiral coupled into a roll-spiral oscillation): the
        numbers are nan.
    eigenvalues : tuple of complex
        One eigenvalue (imag > 0 for a complex pair, or a real pole) or two real poles [1/s].
    wn_rps : float
        Natural frequency [rad/s]: |λ|; for two real poles sqrt(λ1 λ2) (nan if of opposite sign).
    zeta : float
        Damping ratio [-]: -Re λ/|λ|; for two real poles -(λ1 + λ2)/(2 ωn), except for the
        phugoid, reported as 1 when both are stable (see ``note``).
    tau_s : float
        Time constant -1/λ [s] of a single real pole (negative when unstable), else nan.
    t_double_s : float
        Time to double amplitude ln 2 / Re λ [s] of the fastest-growing pole when unstable,
        +inf when stable, nan when not found.
    oscillatory : bool
        True for a complex pair.
    how : str
        One line: how the mode was identified.
    note : str
        Anything unusual (overdamped, diverging, missing).
    participation : dict
        Participation share [-] of each airframe state in the mode (mean over its poles):
        |w_k v_k| over the sum for all states of the closed loop (left and right eigenvectors,
        unit-free).
    """

    name: str
    found: bool
    eigenvalues: tuple[complex, ...]
    wn_rps: float
    zeta: float
    tau_s: float
    t_double_s: float
    oscillatory: bool
    how: str
    note: str = ""
    participation: dict[str, float] = field(default_factory=dict)

    @property
    def eigenvalue(self) -> complex:
        """The first eigenvalue (nan when not found)."""
        return self.eigenvalues[0] if self.eigenvalues else complex(math.nan, math.nan)

    @property
    def time_constants_s(self) -> tuple[float, ...]:
        """-1/λ [s] of each real pole (empty for a complex pair)."""
        if self.oscillatory:
            return ()
        return tuple(-1.0 / ev.real if ev.real != 0.0 else math.inf for ev in self.eigenvalues)

    def to_dict(self) -> dict[str, Any]:
        return to_jsonable({
            "name": self.name,
            "found": self.found,
            "eigenvalues": [complex(ev) for ev in self.eigenvalues],
            "wn_rps": self.wn_rps,
            "zeta": self.zeta,
            "tau_s": self.tau_s,
            "time_constants_s": list(self.time_constants_s),
            "t_double_s": self.t_double_s,
            "oscillatory": self.oscillatory,
            "how": self.how,
            "note": self.note,
            "participation": self.participation,
        })  # fmt: skip


@dataclass(frozen=True)
class FlyingModes:
    """The flying-qualities modes of a closed loop (None: the axis' airframe states are absent).

    Attributes
    ----------
    short_period, phugoid, dutch_roll, roll, spiral : FlyingMode or None
    modes : tuple of flightval.linearize.Mode
        Every mode as named by :func:`flightval.linearize.identify_modes`.
    """

    short_period: FlyingMode | None = None
    phugoid: FlyingMode | None = None
    dutch_roll: FlyingMode | None = None
    roll: FlyingMode | None = None
    spiral: FlyingMode | None = None
    modes: tuple[Mode, ...] = ()

    def present(self) -> tuple[FlyingMode, ...]:
        """The modes returned (those whose axis is in the model)."""
        return tuple(
            m
            for m in (self.short_period, self.phugoid, self.dutch_roll, self.roll, self.spiral)
            if m is not None
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {m.name.replace(" ", "_"): m.to_dict() for m in self.present()}
        out["all_modes"] = [m.to_dict() for m in self.modes]
        return out


class _Participation:
    """Eigenvalues and participation factors of A, pure-integrator columns dropped as in
    ``identify_modes``: ``share[k, i] = |w_ki v_ki| / Σ_k |w_ki v_ki|`` (left and right
    eigenvectors; unit-free)."""

    def __init__(self, a: np.ndarray, names: Sequence[str], zero_tol: float = 1e-12) -> None:
        from scipy.linalg import eig

        n = a.shape[0]
        scale = max(float(np.max(np.abs(a))), 1.0) if n else 1.0
        keep = [k for k in range(n) if np.max(np.abs(a[:, k]), initial=0.0) > zero_tol * scale]
        self.names = [_key(names[k]) for k in keep]
        if keep:
            lam, vl, vr = eig(a[np.ix_(keep, keep)], left=True, right=True)
            part = np.abs(np.conj(vl) * vr)
            self.share = part / np.maximum(part.sum(axis=0, keepdims=True), 1e-300)
        else:
            lam, self.share = np.zeros(0, complex), np.zeros((0, 0))
        self.lam = np.asarray(lam, dtype=complex)
        tol = 1e-9 * np.maximum(1.0, np.abs(self.lam))
        #: one index per complex pair (imag > 0) and per real pole
        self.complex = [i for i in range(self.lam.size) if self.lam[i].imag > tol[i]]
        self.real = [i for i in range(self.lam.size) if abs(self.lam[i].imag) <= tol[i]]

    def eigenvalue(self, i: int) -> complex:
        lam = complex(self.lam[i])
        return lam if i in self.complex else complex(lam.real, 0.0)

    def score(self, idx: Sequence[int], states: Sequence[str]) -> float:
        """Mean over the poles ``idx`` of the summed share of ``states``."""
        rows = [j for j, s in enumerate(self.names) if s in states]
        return float(np.mean([self.share[rows, i].sum() for i in idx])) if idx else 0.0

    def airframe(self, idx: Sequence[int]) -> dict[str, float]:
        return {
            s: float(np.mean([self.share[j, i] for i in idx]))
            for j, s in enumerate(self.names)
            if s in _AIRFRAME_STATES
        }


def _label(states: Sequence[str], present: set[str]) -> str:
    return "+".join(s for s in states if s in present)


def _build(
    name: str,
    evs: Sequence[complex],
    how: str,
    participation: dict[str, float],
    *,
    phugoid: bool = False,
) -> FlyingMode:
    # A real part within rounding of zero is a neutral pole (e.g. the speed/attitude family of
    # equilibria an attitude-holding loop leaves when throttle is fixed), not a divergence.
    evs = tuple(
        complex(0.0 if abs(ev.real) < NEUTRAL_TOL_1PS else ev.real, ev.imag)
        for ev in (complex(e) for e in evs)
    )
    t2 = min(time_to_double_s(ev) for ev in evs)
    note = ""
    if len(evs) == 1 and evs[0].imag > 0.0:  # complex pair
        lam = evs[0]
        wn = abs(lam)
        zeta, tau, osc = -lam.real / wn, math.nan, True
    elif len(evs) == 1:  # one real pole
        lam = evs[0].real
        wn = abs(lam)
        zeta = -lam / wn if wn > 0 else math.nan
        tau = -1.0 / lam if lam != 0.0 else math.inf
        osc = False
    else:  # two real poles: the equivalent second order (s - λ1)(s - λ2)
        l1, l2 = evs[0].real, evs[1].real
        tau, osc = math.nan, False
        poles = f"λ = {l1:.4g}, {l2:.4g} 1/s"
        if l1 * l2 > 0.0:
            wn = math.sqrt(l1 * l2)
            zeta = -(l1 + l2) / (2.0 * wn)
        else:
            wn = zeta = math.nan
        if l1 < 0.0 and l2 < 0.0 and phugoid:
            note = (
                f"overdamped phugoid (two stable real poles, {poles}): ζ reported as 1 "
                f"(equivalent ζ = {zeta:.4g})"
            )
            zeta = 1.0
        elif l1 <= 0.0 and l2 <= 0.0 and phugoid:
            note = (
                f"non-oscillatory phugoid with a neutral pole ({poles}): no oscillation to "
                "damp, ζ reported as 1"
            )
            zeta = 1.0
        elif l1 < 0.0 and l2 < 0.0:
            note = f"overdamped: two stable real poles ({poles})"
        else:
            note = f"aperiodic divergence: two real poles ({poles})"
    if t2 < math.inf:
        note = _join(note, f"unstable: time to double {t2:.4g} s")
    return FlyingMode(
        name=name, found=True, eigenvalues=evs, wn_rps=float(wn), zeta=float(zeta),
        tau_s=float(tau), t_double_s=float(t2), oscillatory=osc, how=how, note=note,
        participation=participation,
    )  # fmt: skip


def _missing(name: str, how: str, note: str = "") -> FlyingMode:
    nan = math.nan
    return FlyingMode(name, False, (), nan, nan, nan, nan, False, how, note)


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)


def identify_flying_modes(
    A: Any, state_names: Sequence[str], *, min_participation: float = 0.1
) -> FlyingModes:
    """Short period, phugoid, Dutch roll, roll and spiral modes of a closed-loop state matrix.

    Each mode is the pole set with the largest participation of its airframe states, taken in
    this order from the poles not yet used: short period (alpha+q), phugoid (vt+theta), Dutch
    roll (beta+r), each a complex pair or two real poles (mean over the two); roll (p) and
    spiral (phi), each a real pole. Participation factors are ``|w_ki v_ki|`` of the left and
    right eigenvectors over their sum for all the states of the closed loop (unit-free;
    Perez-Arriaga, Verghese & Schweppe 1982), as in :func:`flightval.linearize.identify_modes`,
    whose names are reported in each ``how`` for comparison. Unlike ``identify_modes``, which
    first assigns every pole to the group of states (longitudinal, lateral, actuator, other)
    with the largest participation, the competition here is over every pole of the closed loop:
    a short period whose eigenvector is mostly in filter or controller states is still found.

    Two real poles are described by the equivalent second order (s - λ1)(s - λ2) =
    s² + 2ζωn s + ωn²; an overdamped phugoid (two stable real poles) is reported with ζ = 1 and
    a note. A mode whose axis is in the model but whose best pole set has a participation
    below ``min_participation`` (e.g. roll and spiral coupled into a roll-spiral oscillation)
    is returned with ``found=False`` and nan values.

    Parameters
    ----------
    A : array_like, (n, n)
        Closed-loop state matrix [1/s] (airframe, actuator, filter and controller states).
    state_names : sequence of str
        Names of the states of A: airframe states by the names of
        :mod:`flightval.conventions` (vt, alpha, beta, phi, theta, psi, p, q, r; aliases u, v,
        w; case-insensitive), any names for the others (e.g. 'elevator_actuator').
    min_participation : float
        Smallest participation [-] of a mode's airframe states for the mode to exist.

    Returns
    -------
    FlyingModes
        A mode is None when its airframe states are absent: the short period needs alpha (or
        w) and q, the phugoid vt (or u) and theta, the Dutch roll beta (or v) and r, the roll
        mode p, the spiral phi.
    """
    a = np.asarray(A, dtype=float)
    names = tuple(state_names)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or len(names) != a.shape[0]:
        raise InputError(f"A is {a.shape}, state_names has {len(names)} names; need (n, n), n")
    named = identify_modes(a, names)
    part = _Participation(a, names)
    present = {_key(s) for s in names}
    used: set[int] = set()

    def their_name(i: int) -> str:
        lam = part.eigenvalue(i)
        ref = complex(lam.real, abs(lam.imag))
        if not named:
            return "?"
        return min(named, key=lambda m: abs(m.eigenvalue - ref)).name

    def choose(
        mode: str, states: Sequence[str], sets: Sequence[tuple[int, ...]], phugoid: bool = False
    ) -> FlyingMode:
        label = _label(states, present)
        free = [s for s in sets if not used.intersection(s)]
        if not free:
            return _missing(mode, f"no pole left for the {mode} (the other modes took them)")
        best = max(
            free,
            key=lambda s: (part.score(s, states), max(abs(part.lam[i]) for i in s)),
        )
        score = part.score(best, states)
        if len(best) == 1 and best[0] in part.complex:
            what = "complex pair"
        elif len(best) == 1:
            what = "real pole"
        else:
            what = "two real poles (no oscillation)"
        kinds = "real poles" if sets is single_sets else "complex pairs and real-pole pairs"
        others = ", ".join(f"'{their_name(i)}'" for i in best)
        how = (
            f"{what} with the largest {label} participation ({score:.3g}) of {len(free)} "
            f"candidate {kinds}; identify_modes: {others}"
        )
        if score < min_participation:
            return _missing(
                mode,
                f"no pole set with a {label} participation >= {min_participation:g} "
                f"(best: {score:.3g}, {others})",
            )
        used.update(best)
        evs = [part.eigenvalue(i) for i in best]
        return _build(mode, evs, how, part.airframe(best), phugoid=phugoid)

    pair_sets = [(i,) for i in part.complex] + [
        (part.real[j], part.real[k])
        for j in range(len(part.real))
        for k in range(j + 1, len(part.real))
    ]
    single_sets = [(i,) for i in part.real]
    short_period = phugoid = dutch_roll = roll = spiral = None
    if present & {"alpha", "w"} and "q" in present:
        short_period = choose("short period", _SP_STATES, pair_sets)
    if present & {"vt", "u"} and "theta" in present:
        phugoid = choose("phugoid", _PH_STATES, pair_sets, phugoid=True)
    if present & {"beta", "v"} and "r" in present:
        dutch_roll = choose("dutch roll", _DR_STATES, pair_sets)
    if "p" in present:
        roll = choose("roll", _ROLL_STATES, single_sets)
    if "phi" in present:
        spiral = choose("spiral", _SPIRAL_STATES, single_sets)
        if not spiral.found:
            spiral = _held_bank(part, spiral)
    # roll and spiral missing: say whether they are coupled in a roll-spiral oscillation
    rs = [i for i in part.complex if i not in used and part.score([i], ("p", "phi")) >= 0.5]
    if rs and any(m is not None and not m.found for m in (roll, spiral)):
        lam = part.eigenvalue(rs[0])
        note = (
            f"roll and spiral coupled in a roll-spiral oscillation (λ = {lam.real:.4g} ± "
            f"{lam.imag:.4g}j 1/s; MIL-F-8785C 3.3.1.4, not judged here)"
        )
        roll = replace(roll, note=_join(roll.note, note)) if roll and not roll.found else roll
        if spiral is not None and not spiral.found:
            spiral = replace(spiral, note=_join(spiral.note, note))
    return FlyingModes(short_period, phugoid, dutch_roll, roll, spiral, named)


def _held_bank(part: _Participation, spiral: FlyingMode) -> FlyingMode:
    """The spiral of a loop that holds bank angle: no real pole is φ-dominated, because the
    augmentation has tied φ into a closed-loop pole set with the integrator and estimator
    states. What the spiral requirement guards against, a slow divergence in bank (MIL-F-8785C
    3.3.1.3), is then judged on the pole set with the largest φ participation: its time to
    double (infinite when it is stable)."""
    sets = [(i,) for i in part.complex] + [(i,) for i in part.real]
    if not sets:
        return spiral
    best = max(sets, key=lambda st: part.score(st, _SPIRAL_STATES))
    lam = part.eigenvalue(best[0])
    t2 = time_to_double_s(lam)
    kind = "complex pair" if best[0] in part.complex else "real pole"
    how = (
        f"no real pole is phi-dominated (bank held by the augmentation, or roll and spiral "
        f"coupled; {spiral.how}); judged "
        f"on the {kind} with the largest phi participation "
        f"({part.score(best, _SPIRAL_STATES):.3g}), λ = {lam.real:.4g}"
        + (f" ± {abs(lam.imag):.4g}j" if lam.imag else "")
        + " 1/s"
    )
    note = "stable: no spiral divergence" if t2 == math.inf else f"diverges: T2 = {t2:.4g} s"
    nan = math.nan
    return FlyingMode(
        "spiral", True, (lam,), nan, nan, nan, float(t2), bool(lam.imag), how, note,
        part.airframe(best),
    )  # fmt: skip


# -- low-order equivalent system of the pitch response -----------------------------------------

_DB_PER_NEPER = 20.0 / math.log(10.0)
_DEG = 180.0 / math.pi
#: Phase weight of the mismatch function [dB²/deg²] (MIL-HDBK-1797, Hodgkinson).
_PHASE_WEIGHT = 0.01745


def loes_omega_grid(
    omega_min_rps: float = 0.1, omega_max_rps: float = 10.0, n: int = 60
) -> np.ndarray:
    """Log-spaced fit frequencies [rad/s] (MIL-HDBK-1797: 0.1 to 10 rad/s)."""
    return np.geomspace(float(omega_min_rps), float(omega_max_rps), int(n))


def pitch_loes_response(
    omega_rps: Any,
    gain: float,
    wn_rps: float,
    zeta: float,
    inv_t_theta2_rps: float,
    tau_e_s: float,
) -> np.ndarray:
    """K (s + 1/Tθ2) e^(-τe s) / (s² + 2 ζ ωn s + ωn²) at s = jω (complex, shape of omega).

    Parameters
    ----------
    omega_rps : array_like
        Frequencies [rad/s].
    gain : float
        K [1/s] (q/q_cmd dimensionless).
    wn_rps, zeta : float
        Short-period ωsp [rad/s] and ζsp [-].
    inv_t_theta2_rps : float
        1/Tθ2 [1/s].
    tau_e_s : float
        Equivalent time delay τe [s].
    """
    s = 1j * np.asarray(omega_rps, dtype=float)
    return (
        gain
        * (s + inv_t_theta2_rps)
        * np.exp(-tau_e_s * s)
        / (s**2 + 2.0 * zeta * wn_rps * s + wn_rps**2)
    )


def loes_mismatch(response_hos: Any, response_loes: Any) -> float:
    """Mismatch M = (20/n) Σ [ΔG² + 0.01745 Δφ²] (MIL-HDBK-1797, Hodgkinson).

    ΔG = 20 log10|G_hos/G_loes| [dB] and Δφ = ∠(G_hos/G_loes) [deg] wrapped into (-180, 180]
    at each of the n frequencies. M ≤ 10 is a good fit.
    """
    ratio = np.asarray(response_hos, dtype=complex) / np.asarray(response_loes, dtype=complex)
    db = 20.0 * np.log10(np.abs(ratio))
    ph = np.angle(ratio, deg=True)
    return float(20.0 / ratio.size * np.sum(db**2 + _PHASE_WEIGHT * ph**2))


@dataclass(frozen=True)
class PitchLoesFit:
    """Low-order equivalent system of q/q_cmd (MIL-HDBK-1797 4.2.1.2, equivalent systems).

    q/q_cmd ≈ gain (s + 1/Tθ2) e^(-τe s) / (s² + 2 ζsp ωsp s + ωsp²).

    Attributes
    ----------
    gain : float
        K [1/s].
    wn_rps : float
        Equivalent short-period frequency ωsp [rad/s].
    zeta : float
        Equivalent short-period damping ratio ζsp [-].
    inv_t_theta2_rps : float
        1/Tθ2 [1/s] (fitted, or the fixed value).
    tau_e_s : float
        Equivalent time delay τe [s].
    mismatch : float
        Mismatch function M [dB²] of the fit.
    good_fit : bool
        M ≤ 10 (MIL-HDBK-1797).
    omega_rps : tuple of float
        Frequencies of the fit [rad/s].
    inv_t_theta2_fixed : bool
        Whether 1/Tθ2 was fixed (not fitted).
    n_starts : int
        Local fits run from different starting guesses.
    """

    gain: float
    wn_rps: float
    zeta: float
    inv_t_theta2_rps: float
    tau_e_s: float
    mismatch: float
    good_fit: bool
    omega_rps: tuple[float, ...]
    inv_t_theta2_fixed: bool = False
    n_starts: int = 0

    def response(self, omega_rps: Any | None = None) -> np.ndarray:
        """The LOES frequency response (on the fit frequencies by default)."""
        w = self.omega_rps if omega_rps is None else omega_rps
        return pitch_loes_response(
            w, self.gain, self.wn_rps, self.zeta, self.inv_t_theta2_rps, self.tau_e_s
        )

    def cap_per_g_s2(self, n_alpha_g_per_rad: float) -> float:
        """CAP [1/(g s²)] of the equivalent short period for n/α [g/rad]."""
        return control_anticipation_parameter(self.wn_rps, n_alpha_g_per_rad)

    def to_dict(self) -> dict[str, Any]:
        return to_jsonable(asdict(self))


def _loes_terms(params: np.ndarray, omega: np.ndarray, fixed_a: float | None):
    """ln G_loes (without the gain) and its derivatives with respect to the parameters
    z = [ln K, ln ωn, ln ζ, (ln a), τ] (shape (k, n))."""
    s = 1j * omega
    wn, zeta = math.exp(params[1]), math.exp(params[2])
    if fixed_a is None:
        a, tau = math.exp(params[3]), params[4]
    else:
        a, tau = fixed_a, params[3]
    den = s**2 + 2.0 * zeta * wn * s + wn**2
    ln_g = np.log(s + a) - tau * s - np.log(den)
    d = [
        np.ones_like(s),
        -(wn * (2.0 * zeta * s + 2.0 * wn)) / den,
        -(2.0 * zeta * wn * s) / den,
    ]
    if fixed_a is None:
        d.append(a / (s + a))
    d.append(-s)
    return ln_g, np.array(d)


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + math.pi) % (2.0 * math.pi) - math.pi


def fit_pitch_loes(
    omega_rps: Any,
    response: Any,
    *,
    inv_t_theta2_fixed: float | None = None,
    wn_guess_rps: float | None = None,
    zeta_guess: float | None = None,
    inv_t_theta2_guess: float | None = None,
    n_local: int = 4,
) -> PitchLoesFit:
    """Fit the pitch-rate LOES to a high-order frequency response q/q_cmd (MIL-HDBK-1797).

    Least squares on the mismatch function (:func:`loes_mismatch`) with
    ``scipy.optimize.least_squares`` (analytic Jacobian), parameters ln|K|, ln ωsp, ln ζsp,
    ln(1/Tθ2) (positive by construction, bounded to 1e-3 ω_min ≤ ωsp ≤ 1e3 ω_max,
    1e-4 ≤ ζsp ≤ 100, 1e-4 ≤ 1/Tθ2 ≤ 1e4 1/s) and 0 ≤ τe ≤ 1 s. Starting guesses: a grid of
    ωsp, ζsp, 1/Tθ2, τe (plus the given guesses, e.g. the dominant closed-loop pair) with the
    best gain for each; the ``n_local`` best are refined and the best fit is returned. The
    sign of K is taken from the lowest-frequency phase of each start.

    Parameters
    ----------
    omega_rps : array_like, (n,)
        Frequencies [rad/s], positive (MIL-HDBK-1797: 0.1-10 rad/s, :func:`loes_omega_grid`).
    response : array_like of complex, (n,)
        q/q_cmd(jω) of the high-order closed loop (e.g. ``flightval.analysis.sigma.freqresp``).
    inv_t_theta2_fixed : float, optional
        Fix 1/Tθ2 [1/s] (e.g. the airframe's) instead of fitting it.
    wn_guess_rps, zeta_guess, inv_t_theta2_guess : float, optional
        Extra starting values [rad/s, -, 1/s].
    n_local : int
        Number of local least-squares fits.

    Returns
    -------
    PitchLoesFit
    """
    from scipy.optimize import least_squares

    w = np.asarray(omega_rps, dtype=float).ravel()
    g = np.asarray(response, dtype=complex).ravel()
    if w.size != g.size or w.size < 6:
        raise InputError(f"omega has {w.size} points, response {g.size}: need the same, >= 6")
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise InputError("omega_rps: must be finite and > 0")
    if not (np.all(np.isfinite(g)) and np.all(g != 0)):
        raise InputError("response: must be finite and nonzero")
    if inv_t_theta2_fixed is not None and not inv_t_theta2_fixed > 0:
        raise InputError(f"inv_t_theta2_fixed={inv_t_theta2_fixed!r}: must be > 0")
    fixed = None if inv_t_theta2_fixed is None else float(inv_t_theta2_fixed)
    ln_hos = np.log(g)
    n = w.size
    c = math.sqrt(20.0 / n)
    cp = c * math.sqrt(_PHASE_WEIGHT) * _DEG

    def residuals_from(diff: np.ndarray) -> np.ndarray:
        return np.concatenate([c * _DB_PER_NEPER * diff.real, cp * _wrap(diff.imag)])

    def fun(z: np.ndarray, sign_j: complex) -> np.ndarray:
        ln_g, _ = _loes_terms(z, w, fixed)
        return residuals_from(ln_hos - (z[0] + sign_j + ln_g))

    def jac(z: np.ndarray, sign_j: complex) -> np.ndarray:
        _, d = _loes_terms(z, w, fixed)
        return -np.hstack([c * _DB_PER_NEPER * d.real, cp * d.imag]).T

    # starting grid, with the best ln K (mean log-magnitude difference) for each
    w_lo, w_hi = float(w.min()), float(w.max())
    wns = list(np.geomspace(max(w_lo, 0.2), max(w_hi, 0.3), 8))
    zetas = [0.2, 0.45, 0.7, 1.0, 1.6]
    inv_ts = [0.3, 1.0, 3.0] if fixed is None else [fixed]
    taus = [1e-3, 0.05, 0.12, 0.25]
    if wn_guess_rps is not None and wn_guess_rps > 0:
        wns.append(float(wn_guess_rps))
    if zeta_guess is not None and zeta_guess > 0:
        zetas.append(float(zeta_guess))
    if fixed is None and inv_t_theta2_guess is not None and inv_t_theta2_guess > 0:
        inv_ts.append(float(inv_t_theta2_guess))
    starts = []
    for wn0 in wns:
        for z0 in zetas:
            for a0 in inv_ts:
                for t0 in taus:
                    tail = [math.log(a0), t0] if fixed is None else [t0]
                    z = np.array([0.0, math.log(wn0), math.log(z0), *tail])
                    ln_g, _ = _loes_terms(z, w, fixed)
                    diff = ln_hos - ln_g
                    sign_j = 0j if math.cos(float(diff.imag[np.argmin(w)])) >= 0 else 1j * math.pi
                    z[0] = float(np.mean(diff.real))
                    m = float(np.sum(fun(z, sign_j) ** 2))
                    starts.append((m, z, sign_j))
    starts.sort(key=lambda t: t[0])
    # bounds: ωsp, ζsp, 1/Tθ2 > 0 (log parameters, kept in wide finite ranges), 0 <= τe <= 1 s
    lo = [-60.0, math.log(1e-3 * w_lo), math.log(1e-4)]
    hi = [60.0, math.log(1e3 * w_hi), math.log(1e2)]
    if fixed is None:
        lo.append(math.log(1e-4))
        hi.append(math.log(1e4))
    lb, ub = np.array([*lo, 0.0]), np.array([*hi, 1.0])
    best: tuple[float, np.ndarray, complex] | None = None
    for _, z_start, sign_j in starts[: max(1, int(n_local))]:
        sol = least_squares(
            fun, np.clip(z_start, lb, ub), jac=jac, bounds=(lb, ub), method="trf", args=(sign_j,),
            ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=1000,
        )  # fmt: skip
        m = float(np.sum(sol.fun**2))
        if best is None or m < best[0]:
            best = (m, sol.x, sign_j)
    assert best is not None
    m, z, sign_j = best
    gain = math.exp(z[0]) * (-1.0 if sign_j else 1.0)
    a = math.exp(z[3]) if fixed is None else fixed
    wn, zeta, tau = math.exp(z[1]), math.exp(z[2]), float(z[-1])
    # the reported mismatch is the standard function of the fitted response
    m = loes_mismatch(g, pitch_loes_response(w, gain, wn, zeta, a, tau))
    return PitchLoesFit(
        gain=gain, wn_rps=wn, zeta=zeta, inv_t_theta2_rps=a, tau_e_s=tau, mismatch=m,
        good_fit=m <= LOES_GOOD_FIT_MAX, omega_rps=tuple(float(x) for x in w),
        inv_t_theta2_fixed=fixed is not None, n_starts=min(len(starts), max(1, int(n_local))),
    )  # fmt: skip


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

    def to_dict(self) -> dict[str, Any]:
        return to_jsonable({
            "category": self.category,
            "required_level": self.required_level,
            "combat": self.combat,
            "level": self.level,
            "passed": self.passed,
            "modes": self.modes,
            "loes": self.loes,
            "verdicts": list(self.verdicts),
        })  # fmt: skip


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
