"""MIL-F-8785C / MIL-HDBK-1797 Level tables and the per-criterion Level functions (Class IV).

Split out of :mod:`flightval.requirements.flying_qualities`, which re-exports every name.
Units: frequencies [rad/s], times [s], n/α [g/rad], CAP [1/(g s²)] (``"g^-1 s^-2"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

from flightval.errors import InputError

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
    "Interval",
    "Level",
    "PhugoidLimits",
    "RequiredLevel",
    "ShortPeriodLimits",
    "cap_level",
    "check_required_level",
    "control_anticipation_parameter",
    "dutch_roll_level",
    "dutch_roll_limits",
    "dutch_roll_wn_level",
    "dutch_roll_zeta_level",
    "dutch_roll_zeta_wn_level",
    "equivalent_delay_level",
    "n_alpha_g_per_rad",
    "phugoid_level",
    "roll_tau_level",
    "short_period_level",
    "short_period_wn_level",
    "short_period_zeta_level",
    "spiral_level",
    "time_to_double_s",
]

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
