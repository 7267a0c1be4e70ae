"""Flying modes of a closed-loop A (short period, phugoid, Dutch roll, roll, spiral) by
participation factors.

Split out of :mod:`flightval.requirements.flying_qualities`, which re-exports every name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from flightval.errors import InputError
from flightval.linearize import Mode, identify_modes
from flightval.requirements.fq_levels import (
    NEUTRAL_TOL_1PS,
    time_to_double_s,
)
from flightval.serialize import to_jsonable

__all__ = [
    "FlyingMode",
    "FlyingModes",
    "identify_flying_modes",
]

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

    __json_extra__ = ("time_constants_s",)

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
        """Keyed by mode name (``short_period``, ...) plus ``all_modes``: not the fields."""
        out: dict[str, Any] = {m.name.replace(" ", "_"): to_jsonable(m) for m in self.present()}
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
    spiral (phi), each a real pole; two real poles form a mode only when each of them has a
    participation of at least ``min_participation`` in its states. Participation factors are
    ``|w_ki v_ki|`` of the left and right eigenvectors over their sum for all the states of the
    closed loop (unit-free; Perez-Arriaga, Verghese & Schweppe 1982), as in
    :func:`flightval.linearize.identify_modes`, whose names are reported in each ``how`` for
    comparison. Unlike ``identify_modes``, which first assigns every pole to the group of states
    (longitudinal, lateral, actuator, other) with the largest participation, the competition
    here is over every pole of the closed loop: a short period whose eigenvector is mostly in
    filter or controller states is still found.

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
        # two real poles make one mode only if each belongs to its states (a strong pole must
        # not carry an unrelated one, e.g. the roll pole paired with the altitude integrator)
        free = [
            s
            for s in free
            if len(s) == 1 or min(part.score([i], states) for i in s) >= min_participation
        ]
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
