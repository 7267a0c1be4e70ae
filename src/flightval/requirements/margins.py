"""Stability-margin requirements (MIL-F-9490D 3.1.3.6) and multiloop disk margins, as verdicts.

Loop-at-a-time classical margins
    Each loop i of the square loop gain L (negative feedback, L = KG at the plant input, GK at
    the plant output; :func:`flightval.analysis.loops.loop_systems`) is broken with the others
    closed, l_i = [L (I + E_i L)^-1]_ii (:func:`flightval.analysis.margins.broken_loop`), and
    every crossing of l_i(jω) is found on a dense log grid and refined with Brent's method:

    * phase crossings (l real and negative, i.e. phase = -180° mod 360°): the gain factor
      1/|l| that puts the Nyquist curve through -1. A factor > 1 is an upward margin, < 1 a
      downward one (conditionally stable loops, loops around an unstable plant). The gain
      margin upward is the smallest upward factor, downward the factor closest to 1 from
      below (both in dB, positive; inf when there is none);
    * gain crossings (|l| = 1): the phase margin |180° + ∠l| (wrapped to ±180°), the
      smallest over all crossings.

    A phase crossing at ω = 0 (a finite DC gain that is real and negative, as around an
    unstable pole) and at ω = ∞ (a negative feedthrough) is a true crossing and counts, as it
    does in python-control's ``stability_margins``. The phase of a loop with a double
    integrator tends to -180° as ω → 0 with |l| → ∞: that is no crossing (the gain factor
    tends to 0, gain may be reduced without limit) and it does not count. python-control
    reports such loops (given as state space) with gm ≈ 1e-14..1e-17, i.e. about -300 dB, at
    ω ≈ 0; this module does not (poles within 10 (ε max|λ|)^(1/3) of the origin count as
    integrators, so a numerically split double or triple integrator is no DC gain and does
    not widen the grid). A margin is only
    reported for a stable closed loop: an unstable one gets 0 dB and 0°, and fails.

Requirements
    MIL-F-9490D (Flight control systems - design, installation and test of piloted aircraft,
    general specification for, 1975) 3.1.3.6 and its Table III: ±6 dB gain margin and ±45°
    phase margin per loop, broken at each actuator input and each measured output, in the
    band between 0.06 Hz and the first structural mode; ±4.5 dB / ±30° for a mode below
    0.06 Hz; ±8 dB / ±60° above the first structural mode (the crossover frequency at which a
    margin is measured stands for the mode frequency of the table).

Disk margins (Blight, Dailey & Gangsaas, Int. J. Control 59(1), 1994; Seiler, Packard &
Gahinet, IEEE Control Systems 40(3), 2020), symmetric (skew σ = 0): every loop tolerates the
complex gain f = (1 + δ/2)/(1 - δ/2), |δ| < α, whose real range is [(2-α)/(2+α), (2+α)/(2-α)]
and whose phase range at unit gain is ±2 atan(α/2):

* full-complex, α = 1/‖S - I/2‖∞ (one full complex perturbation coupling the channels;
  :func:`flightval.analysis.margins.disk_margin_from_loop`). Conservative for independent
  channel gains;
* loop-independent, α = 1/max_ω μ_Δ(S - I/2) with Δ diagonal complex (an independent disk
  gain in every channel, simultaneously). The upper bound μ ≤ min_D σ̄(D M D^-1), D positive
  diagonal, is used; it equals μ for up to three complex scalar blocks (Doyle, IEE Proc. D
  129(6), 1982; Packard & Doyle, Automatica 29(1), 1993). This is what python-control's
  ``disk_margins`` reports (SLICOT AB13MD).

α = 2/3 is the disk of the ±6 dB gain requirement: gain in [0.5, 2], and at the same time
±36.87° of phase, which is less than the 45° that MIL-F-9490D asks of a single loop
(that would need α = 2 tan 22.5° = 0.828).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeGuard

import numpy as np
import scipy.optimize

from flightval.analysis.loops import loop_systems
from flightval.analysis.margins import broken_loop, disk_margin_from_loop
from flightval.analysis.sigma import as_state_space_data, evaluate, freqresp, singular_values
from flightval.errors import InputError
from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.serialize import finite_or_none

__all__ = [
    "DEFAULT_DISK_ALPHA",
    "BrokenLoopMargins",
    "Judged",
    "LoopPoint",
    "MarginRequirements",
    "MultiloopDiskMargin",
    "broken_loop_margins",
    "disk_alpha_gain_db",
    "disk_alpha_phase_deg",
    "disk_margin_verdicts",
    "margin_frequency_grid",
    "margin_requirements",
    "margin_verdicts",
    "mu_diagonal_upper_bound",
    "multiloop_disk_margin",
    "multiloop_disk_margin_from_loop",
    "scalar_loop_margins",
]

#: Where a loop is broken: at the plant input (actuator commands) or output (measurements).
LoopPoint = Literal["input", "output"]
#: Which disk margin decides the disk verdicts.
Judged = Literal["loop_independent", "full_complex"]

#: Symmetric disk margin whose gain range is [0.5, 2] (±6.02 dB), phase ±36.87°.
DEFAULT_DISK_ALPHA = 2.0 / 3.0

CLASSICAL_SOURCE = "MIL-F-9490D 3.1.3.6 (Table III)"
DISK_SOURCE = (
    "MIL-F-9490D 3.1.3.6 ±6 dB gain margin as a symmetric disk margin, all loops at once "
    "(Blight, Dailey & Gangsaas 1994; Seiler, Packard & Gahinet 2020)"
)

#: Table III band edge: a mode (crossover) below this frequency takes the low-band margins [Hz].
_LOW_BAND_HZ = 0.06
#: Grid density of the crossing search [points per decade].
_POINTS_PER_DECADE = 400


# --------------------------------------------------------------------------------------------
# Frequency grid
# --------------------------------------------------------------------------------------------


def margin_frequency_grid(sys: Any = None, omega_rps: Any = None) -> np.ndarray:
    """The frequency grid of the margin searches [rad/s].

    Parameters
    ----------
    sys : system, optional
        Loop (control.StateSpace / TransferFunction / (A, B, C, D)). Without ``omega_rps`` the
        grid spans 1e-3..1e3 rad/s, widened to a decade beyond the slowest nonzero and the
        fastest pole of ``sys``, with 400 points per decade, plus the damped frequency
        |Im λ| and |Im λ| ± {0.25, 0.5, 1, 2}·|Re λ| of each lightly damped pole (so that a
        resonance narrower than the grid step is not stepped over).
    omega_rps : array_like, optional
        A grid to use as given (positive frequencies; sorted, duplicates removed).
    """
    if omega_rps is not None:
        w = np.unique(np.asarray(omega_rps, dtype=float).ravel())
        if w.size < 2 or not np.all(np.isfinite(w)) or w[0] <= 0:
            raise InputError("margin grid: need at least two finite frequencies > 0 rad/s")
        return w
    lo, hi = 1e-3, 1e3
    extra: list[np.ndarray] = []
    if sys is not None:
        ss = as_state_space_data(sys)
        if ss.nstates:
            lam = np.linalg.eigvals(ss.A)
            mag = np.abs(lam)
            nonzero = mag[mag > _integrator_tol(mag)]
            if nonzero.size:
                lo, hi = min(lo, 0.1 * nonzero.min()), max(hi, 10.0 * nonzero.max())
            osc = lam[(lam.imag > 0) & (np.abs(lam.real) < 0.3 * np.abs(lam))]
            for f in (0.0, 0.25, 0.5, 1.0, 2.0):
                extra += [osc.imag + f * np.abs(osc.real), osc.imag - f * np.abs(osc.real)]
    decades = math.log10(hi / lo)
    w = np.logspace(math.log10(lo), math.log10(hi), math.ceil(_POINTS_PER_DECADE * decades) + 1)
    if extra:
        e = np.concatenate(extra)
        w = np.concatenate([w, e[(e >= lo) & (e <= hi)]])
    return np.unique(w)


# --------------------------------------------------------------------------------------------
# Loop-at-a-time classical margins
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BrokenLoopMargins:
    """Classical margins of one scalar loop l (negative feedback), every crossing considered.

    Attributes
    ----------
    name : str
        Name of the loop (actuator or measurement), "" when unnamed.
    at : str
        Where it was broken: ``"input"``, ``"output"`` or ``"loop"`` (a loop given as such).
    channel : int
        Index of the loop in L.
    closed_loop_stable : bool
        Whether the closed loop (all loops closed) is stable. When not, every margin is 0.
    gain_margin_up_db : float
        Smallest upward gain margin 20 log10(1/|l(jω_p)|) > 0 over the phase crossings ω_p
        [dB] (inf when no crossing allows an increase).
    omega_gain_margin_up_rps : float
        Its phase-crossover frequency [rad/s] (nan when none; 0 for DC, inf for ω → ∞).
    gain_margin_down_db : float
        Smallest downward gain margin |20 log10(1/|l(jω_p)|)| over the crossings with
        |l| > 1 [dB] (inf when gain may be reduced to zero).
    omega_gain_margin_down_rps : float
        Its phase-crossover frequency [rad/s].
    phase_margin_deg : float
        Smallest |180° + ∠l(jω_c)| over the gain crossings ω_c [deg] (inf when |l| never
        crosses 1).
    omega_phase_margin_rps : float
        Its gain-crossover frequency [rad/s].
    phase_crossings_rps : tuple of float
        Every phase crossing found [rad/s].
    gain_factors : tuple of float
        1/|l| at each phase crossing [absolute].
    gain_crossings_rps : tuple of float
        Every gain crossing found [rad/s].
    phase_margins_deg : tuple of float
        |180° + ∠l| at each gain crossing [deg].
    """

    name: str
    at: str
    channel: int
    closed_loop_stable: bool
    gain_margin_up_db: float
    omega_gain_margin_up_rps: float
    gain_margin_down_db: float
    omega_gain_margin_down_rps: float
    phase_margin_deg: float
    omega_phase_margin_rps: float
    phase_crossings_rps: tuple[float, ...] = ()
    gain_factors: tuple[float, ...] = ()
    gain_crossings_rps: tuple[float, ...] = ()
    phase_margins_deg: tuple[float, ...] = ()

    @property
    def gain_margin_db(self) -> float:
        """min(upward, downward) gain margin [dB]."""
        return min(self.gain_margin_up_db, self.gain_margin_down_db)

    @property
    def omega_gain_margin_rps(self) -> float:
        """Phase-crossover frequency of :attr:`gain_margin_db` [rad/s]."""
        if self.gain_margin_up_db <= self.gain_margin_down_db:
            return self.omega_gain_margin_up_rps
        return self.omega_gain_margin_down_rps

    def to_dict(self) -> dict[str, Any]:
        def f(x: float) -> float | None:
            return finite_or_none(x)

        return {
            "name": self.name,
            "at": self.at,
            "channel": self.channel,
            "closed_loop_stable": self.closed_loop_stable,
            "gain_margin_up_db": f(self.gain_margin_up_db),
            "omega_gain_margin_up_rps": f(self.omega_gain_margin_up_rps),
            "gain_margin_down_db": f(self.gain_margin_down_db),
            "omega_gain_margin_down_rps": f(self.omega_gain_margin_down_rps),
            "phase_margin_deg": f(self.phase_margin_deg),
            "omega_phase_margin_rps": f(self.omega_phase_margin_rps),
            "phase_crossings_rps": [f(x) for x in self.phase_crossings_rps],
            "gain_factors": [f(x) for x in self.gain_factors],
            "gain_crossings_rps": [f(x) for x in self.gain_crossings_rps],
            "phase_margins_deg": [f(x) for x in self.phase_margins_deg],
        }


def _sign_change_roots(fun: Callable[[float], float], x: np.ndarray, fx: np.ndarray) -> list[float]:
    """Roots of a continuous fun(x) bracketed by sign changes of its grid values fx."""
    s = np.sign(fx)
    roots = []
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        roots.append(
            scipy.optimize.brentq(fun, x[i], x[i + 1], xtol=1e-15, rtol=1e-15, maxiter=200)
        )
    # A grid point that is itself a root, between values of opposite sign.
    for i in np.flatnonzero(s[1:-1] == 0) + 1:
        if s[i - 1] * s[i + 1] < 0:
            roots.append(float(x[i]))
    return sorted(roots)


def _wrap_deg(angle_deg: float) -> float:
    """An angle wrapped to (-180°, 180°] [deg]."""
    a = math.fmod(angle_deg + 180.0, 360.0)
    a = a + 360.0 if a <= 0 else a
    return a - 180.0


def _unit_feedback_stable(ss: Any) -> bool:
    """Stability of the scalar loop closed by unit negative feedback, u = -y."""
    d = float(ss.D[0, 0])
    if abs(1.0 + d) < 1e-12:
        return False  # ill-posed: 1 + l(∞) = 0
    if ss.nstates == 0:
        return True
    a_cl = ss.A - ss.B @ ss.C / (1.0 + d)
    return bool(np.max(np.linalg.eigvals(a_cl).real) < 0.0)


def _as_control_ss(sys: Any) -> Any:
    import control

    if isinstance(sys, control.StateSpace):
        return sys
    ss = as_state_space_data(sys)
    return control.ss(ss.A, ss.B, ss.C, ss.D)


def _integrator_tol(pole_magnitudes: np.ndarray) -> float:
    """|λ| below which a pole counts as an integrator [rad/s].

    A repeated pole at the origin (a Jordan block of order m) is computed with an error of
    about (ε‖A‖)^(1/m): a double integrator appears as poles of ~1e-8 rad/s, a triple one as
    ~1e-5 rad/s. 10 (ε max(1, max|λ|))^(1/3) covers up to triple integrators and stays far
    below flight-mechanics modes (spiral, phugoid).
    """
    scale = max(1.0, float(np.max(pole_magnitudes, initial=0.0)))
    return 10.0 * (np.finfo(float).eps * scale) ** (1.0 / 3.0)


def _has_dc_gain(ss: Any) -> bool:
    """Whether l(0) is finite: no pole at (or numerically at) the origin."""
    if ss.nstates == 0:
        return True
    mag = np.abs(np.linalg.eigvals(ss.A))
    return bool(mag.min() > _integrator_tol(mag))


def scalar_loop_margins(
    loop: Any,
    omega_rps: Any = None,
    *,
    name: str = "",
    at: str = "loop",
    channel: int = 0,
) -> BrokenLoopMargins:
    """All gain and phase crossings of a scalar loop l and its classical margins.

    Parameters
    ----------
    loop : control.StateSpace, control.TransferFunction or (A, B, C, D)
        SISO loop gain l (negative feedback u = -l e), e.g. from
        :func:`flightval.analysis.margins.broken_loop`.
    omega_rps : array_like, optional
        Search grid [rad/s] (:func:`margin_frequency_grid` by default). Crossings between
        grid points are refined with Brent's method on log ω; a crossing outside the grid is
        not seen, except the true crossings at ω = 0 (finite negative DC gain) and ω = ∞
        (negative feedthrough), which are always checked.
    name, at, channel
        Labels copied to the result.

    Returns
    -------
    BrokenLoopMargins
        Every crossing and the margins; 0 dB / 0° when the closed loop is unstable.

    Notes
    -----
    A phase crossing is a root of Im l(jω) with Re l(jω) < 0, so no phase unwrapping is
    involved. The gain margins are the gain factors nearest to 1 from above and from below:
    the closed loop, stable at factor 1, first loses stability there (Nyquist).
    """
    ss = as_state_space_data(loop)
    if ss.noutputs != 1 or ss.ninputs != 1:
        raise InputError(f"scalar loop margins: loop is {ss.noutputs}x{ss.ninputs}; need 1x1")
    w = margin_frequency_grid(ss, omega_rps)
    x = np.log(w)
    lw = freqresp(ss, w)[:, 0, 0]

    def l_at(xx: float) -> complex:
        return complex(freqresp(ss, [math.exp(xx)])[0, 0, 0])

    # Phase crossings: Im l = 0 with Re l < 0.
    wp: list[float] = []
    factors: list[float] = []
    for r in _sign_change_roots(lambda xx: l_at(xx).imag, x, lw.imag):
        v = l_at(r)
        if v.real < 0:
            wp.append(math.exp(r))
            factors.append(1.0 / abs(v))
    if _has_dc_gain(ss):
        l0 = complex(evaluate(ss, [0.0])[0, 0, 0])
        if np.isfinite(l0) and l0.real < 0:
            wp.insert(0, 0.0)
            factors.insert(0, 1.0 / abs(l0))
    d = float(ss.D[0, 0])
    if d < 0:
        wp.append(math.inf)
        factors.append(1.0 / abs(d))

    # Gain crossings: |l| = 1.
    with np.errstate(over="ignore", invalid="ignore"):
        mag = np.abs(lw) - 1.0
    wc: list[float] = []
    pms: list[float] = []
    for r in _sign_change_roots(lambda xx: abs(l_at(xx)) - 1.0, x, mag):
        wc.append(math.exp(r))
        pms.append(abs(_wrap_deg(180.0 + math.degrees(np.angle(l_at(r))))))

    stable = _unit_feedback_stable(ss)
    crossings = dict(
        phase_crossings_rps=tuple(wp),
        gain_factors=tuple(factors),
        gain_crossings_rps=tuple(wc),
        phase_margins_deg=tuple(pms),
    )
    if not stable:
        nan = math.nan
        return BrokenLoopMargins(
            name, at, channel, False, 0.0, nan, 0.0, nan, 0.0, nan, **crossings
        )

    up = [(20 * math.log10(f), om) for f, om in zip(factors, wp, strict=True) if f > 1.0]
    down = [(-20 * math.log10(f), om) for f, om in zip(factors, wp, strict=True) if 0 < f < 1.0]
    gm_up, w_up = min(up, default=(math.inf, math.nan))
    gm_down, w_down = min(down, default=(math.inf, math.nan))
    pm, w_pm = min(zip(pms, wc, strict=True), default=(math.inf, math.nan))
    return BrokenLoopMargins(
        name, at, channel, True, gm_up, w_up, gm_down, w_down, pm, w_pm, **crossings
    )


def broken_loop_margins(
    L: Any,
    names: Sequence[str] | None = None,
    *,
    at: str = "loop",
    omega_rps: Any = None,
) -> tuple[BrokenLoopMargins, ...]:
    """Loop-at-a-time margins of a square loop L: each loop broken, the others closed.

    Parameters
    ----------
    L : control.StateSpace (k x k)
        Loop gain (negative feedback).
    names : sequence of str, optional
        Name of each loop (k of them).
    at : str
        Label of the loop point.
    omega_rps : array_like, optional
        Search grid [rad/s] (default: :func:`margin_frequency_grid` of L).
    """
    sys = _as_control_ss(L)
    k = sys.noutputs
    if sys.ninputs != k:
        raise InputError(f"loop margins: L is {sys.noutputs}x{sys.ninputs}; need a square loop")
    labels = [""] * k if names is None else [str(n) for n in names]
    if len(labels) != k:
        raise InputError(f"loop margins: {len(labels)} names for a {k}x{k} loop at the {at}")
    w = margin_frequency_grid(sys, omega_rps)
    return tuple(
        scalar_loop_margins(broken_loop(sys, i), w, name=labels[i], at=at, channel=i)
        for i in range(k)
    )


# --------------------------------------------------------------------------------------------
# MIL-F-9490D requirements
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MarginRequirements:
    """Gain and phase margin requirements per loop (MIL-F-9490D 3.1.3.6, Table III).

    Attributes
    ----------
    gain_db : float
        Gain margin required, both upward and downward [dB] (the band between 0.06 Hz and
        the first structural mode when ``bands``).
    phase_deg : float
        Phase margin required [deg] (same band).
    bands : bool
        Apply Table III's frequency bands: a margin measured at a crossover below 0.06 Hz
        needs ``low_gain_db`` / ``low_phase_deg``, one above ``structural_mode_hz`` needs
        ``high_gain_db`` / ``high_phase_deg``.
    structural_mode_hz : float
        First structural (aeroelastic) mode frequency [Hz]; 0 = no structural mode.
    low_gain_db, low_phase_deg : float
        Table III below 0.06 Hz [dB], [deg].
    high_gain_db, high_phase_deg : float
        Table III above the first structural mode [dB], [deg].
    """

    gain_db: float = 6.0
    phase_deg: float = 45.0
    bands: bool = False
    structural_mode_hz: float = 0.0
    low_gain_db: float = 4.5
    low_phase_deg: float = 30.0
    high_gain_db: float = 8.0
    high_phase_deg: float = 60.0

    def band(self, omega_rps: float) -> Literal["low", "mid", "high"]:
        """Table III band of a crossover frequency [rad/s] ("mid" without bands or crossing)."""
        if not self.bands or math.isnan(omega_rps):
            return "mid"
        f_hz = omega_rps / (2 * math.pi)
        if f_hz < _LOW_BAND_HZ:
            return "low"
        if self.structural_mode_hz > 0 and f_hz > self.structural_mode_hz:
            return "high"
        return "mid"

    def gain_db_at(self, omega_rps: float) -> float:
        """Gain margin required at a phase-crossover frequency [rad/s] → [dB]."""
        return {"low": self.low_gain_db, "mid": self.gain_db, "high": self.high_gain_db}[
            self.band(omega_rps)
        ]

    def phase_deg_at(self, omega_rps: float) -> float:
        """Phase margin required at a gain-crossover frequency [rad/s] → [deg]."""
        return {"low": self.low_phase_deg, "mid": self.phase_deg, "high": self.high_phase_deg}[
            self.band(omega_rps)
        ]

    def to_dict(self) -> dict[str, Any]:
        return {
            "gain_db": self.gain_db,
            "phase_deg": self.phase_deg,
            "bands": self.bands,
            "structural_mode_hz": self.structural_mode_hz,
            "low_gain_db": self.low_gain_db,
            "low_phase_deg": self.low_phase_deg,
            "high_gain_db": self.high_gain_db,
            "high_phase_deg": self.high_phase_deg,
        }


def margin_requirements(
    gain_db: float = 6.0,
    phase_deg: float = 45.0,
    bands: bool = False,
    structural_mode_hz: float = 0.0,
) -> MarginRequirements:
    """MIL-F-9490D margin requirements (defaults: ±6 dB, ±45°, no frequency bands).

    Parameters
    ----------
    gain_db : float
        Gain margin required upward and downward [dB], > 0.
    phase_deg : float
        Phase margin required [deg], in (0, 180).
    bands : bool
        Use Table III's bands (4.5 dB / 30° below 0.06 Hz, 8 dB / 60° above the first
        structural mode, ``gain_db`` / ``phase_deg`` in between).
    structural_mode_hz : float
        First structural mode [Hz], ≥ 0 (0: none, no upper band).

    Raises
    ------
    InputError
        For a non-positive margin or a negative mode frequency.
    """
    if not (math.isfinite(gain_db) and gain_db > 0):
        raise InputError(f"margin requirement gain_db={gain_db}; allowed: > 0 dB")
    if not (0 < phase_deg < 180):
        raise InputError(f"margin requirement phase_deg={phase_deg}; allowed: 0 < deg < 180")
    if not (math.isfinite(structural_mode_hz) and structural_mode_hz >= 0):
        raise InputError(
            f"margin requirement structural_mode_hz={structural_mode_hz}; allowed: >= 0 Hz"
        )
    return MarginRequirements(float(gain_db), float(phase_deg), bool(bands), structural_mode_hz)


def _band_text(req: MarginRequirements, omega_rps: float) -> str:
    if not req.bands:
        return ""
    f_hz = omega_rps / (2 * math.pi)
    where = "no crossing" if math.isnan(omega_rps) else f"crossover {f_hz:.3g} Hz"
    return f", Table III {req.band(omega_rps)} band ({where})"


def _gain_verdict(m: BrokenLoopMargins, req: MarginRequirements) -> RequirementVerdict:
    r_up = req.gain_db_at(m.omega_gain_margin_up_rps)
    r_down = req.gain_db_at(m.omega_gain_margin_down_rps)
    # With bands, upward and downward may need different margins: judge the tighter one.
    if m.gain_margin_up_db - r_up <= m.gain_margin_down_db - r_down:
        measured, required, omega = m.gain_margin_up_db, r_up, m.omega_gain_margin_up_rps
    else:
        measured, required, omega = m.gain_margin_down_db, r_down, m.omega_gain_margin_down_rps
    note = "" if m.closed_loop_stable else "closed loop unstable: no gain margin"
    return judge(
        f"margin_gain_{m.at}_{m.name}",
        measured,
        required,
        ">=",
        "dB",
        f"gain margin of loop '{m.name}' broken at the plant {m.at} (other loops closed), "
        f"min(upward, downward) >= {required:g} dB{_band_text(req, omega)}",
        CLASSICAL_SOURCE,
        note=note,
        details={
            "closed_loop_stable": m.closed_loop_stable,
            "gain_margin_up_db": m.gain_margin_up_db,
            "omega_gain_margin_up_rps": m.omega_gain_margin_up_rps,
            "required_up_db": r_up,
            "gain_margin_down_db": m.gain_margin_down_db,
            "omega_gain_margin_down_rps": m.omega_gain_margin_down_rps,
            "required_down_db": r_down,
            "phase_crossings_rps": list(m.phase_crossings_rps),
            "gain_factors": list(m.gain_factors),
        },
    )


def _phase_verdict(m: BrokenLoopMargins, req: MarginRequirements) -> RequirementVerdict:
    if m.closed_loop_stable and m.gain_crossings_rps:
        # Each crossover against its own band; the worst one decides.
        cand = [
            (pm - req.phase_deg_at(om), pm, req.phase_deg_at(om), om)
            for pm, om in zip(m.phase_margins_deg, m.gain_crossings_rps, strict=True)
        ]
        _, measured, required, omega = min(cand)
    else:
        measured, omega = m.phase_margin_deg, m.omega_phase_margin_rps
        required = req.phase_deg_at(omega)
    note = "" if m.closed_loop_stable else "closed loop unstable: no phase margin"
    return judge(
        f"margin_phase_{m.at}_{m.name}",
        measured,
        required,
        ">=",
        "deg",
        f"phase margin of loop '{m.name}' broken at the plant {m.at} (other loops closed) "
        f">= {required:g} deg{_band_text(req, omega)}",
        CLASSICAL_SOURCE,
        note=note,
        details={
            "closed_loop_stable": m.closed_loop_stable,
            "omega_crossover_rps": omega,
            "gain_crossings_rps": list(m.gain_crossings_rps),
            "phase_margins_deg": list(m.phase_margins_deg),
        },
    )


def _is_loop_point(p: str) -> TypeGuard[LoopPoint]:
    return p in ("input", "output")


def _check_points(points: Sequence[str]) -> tuple[LoopPoint, ...]:
    pts = (points,) if isinstance(points, str) else tuple(points)
    checked = tuple(p for p in pts if _is_loop_point(p))
    if len(checked) != len(pts) or not pts:
        raise InputError(f"margin loop points {list(pts)}; allowed: 'input', 'output'")
    return checked


def margin_verdicts(
    G: Any,
    K: Any,
    input_names: Sequence[str],
    output_names: Sequence[str],
    requirements: MarginRequirements | None = None,
    *,
    points: Sequence[LoopPoint] = ("input", "output"),
    omega_rps: Any = None,
) -> tuple[RequirementVerdict, ...]:
    """MIL-F-9490D loop-at-a-time gain and phase margin verdicts at the plant input and output.

    Parameters
    ----------
    G : (A, B, C, D) or control system
        Plant, actuator commands → measured outputs (``flightval.checks.design_loop``).
    K : (A, B, C, D), control system or ndarray
        Compensator in negative feedback, u = -K y.
    input_names : sequence of str
        Name of each plant input (actuator), used for the loops broken at the input.
    output_names : sequence of str
        Name of each plant output (measurement), used for the loops broken at the output.
    requirements : MarginRequirements, optional
        Default :func:`margin_requirements` () (±6 dB, ±45°).
    points : sequence of {"input", "output"}
        Where to break the loops.
    omega_rps : array_like, optional
        Crossing-search grid [rad/s] (default :func:`margin_frequency_grid`).

    Returns
    -------
    tuple of RequirementVerdict
        ``margin_gain_<at>_<name>`` [dB] (measured = min(upward, downward); details carry both
        with their frequencies) and ``margin_phase_<at>_<name>`` [deg] (details carry the
        crossover frequency), per loop, in the order input loops then output loops. A loop
        that never crosses passes with measured inf.
    """
    req = margin_requirements() if requirements is None else requirements
    out: list[RequirementVerdict] = []
    for at in _check_points(points):
        ls = loop_systems(G, K, at)
        names = input_names if at == "input" else output_names
        for m in broken_loop_margins(ls.L, names, at=at, omega_rps=omega_rps):
            out += [_gain_verdict(m, req), _phase_verdict(m, req)]
    return tuple(out)


# --------------------------------------------------------------------------------------------
# Disk margins: full-complex and loop-independent (diagonal μ)
# --------------------------------------------------------------------------------------------


def disk_alpha_gain_db(alpha: float) -> float:
    """Upper gain of the symmetric disk, 20 log10((2 + α)/(2 - α)) [dB] (inf for α ≥ 2)."""
    if not alpha > 0:
        return 0.0
    return math.inf if alpha >= 2 else 20 * math.log10((2 + alpha) / (2 - alpha))


def disk_alpha_phase_deg(alpha: float) -> float:
    """Phase of the symmetric disk at unit gain, 2 atan(α/2) [deg]."""
    return math.degrees(2 * math.atan(alpha / 2)) if alpha > 0 else 0.0


def _scaled(m: np.ndarray, z: np.ndarray) -> np.ndarray:
    """D M D^-1 with D = diag(exp(z)) (batched over leading axes)."""
    e = np.exp(z)
    return m * e[..., :, None] / e[..., None, :]


def _sigma_max(m: np.ndarray) -> float:
    return float(np.linalg.svd(m, compute_uv=False)[0])


def _perron_log_scaling(m: np.ndarray) -> np.ndarray:
    """log d of the Perron scaling D = diag(sqrt(y/x)) of |M| (batched (n, k, k) → (n, k)).

    x, y are the right and left Perron vectors of |M| (+ a tiny positive floor so that the
    matrix is irreducible); D|M|D^-1 then has equal left and right Perron vectors and 2-norm
    ρ(|M|), a cheap upper bound on the optimal scaling (Safonov 1982).
    """
    b = np.abs(m)
    b = b + 1e-12 * b.max(axis=(-2, -1), keepdims=True) + 1e-300
    lam_r, vr = np.linalg.eig(b)
    lam_l, vl = np.linalg.eig(np.swapaxes(b, -1, -2))
    ir = np.argmax(lam_r.real, axis=-1)
    il = np.argmax(lam_l.real, axis=-1)
    x = np.abs(np.take_along_axis(vr, ir[..., None, None], axis=-1)[..., 0])
    y = np.abs(np.take_along_axis(vl, il[..., None, None], axis=-1)[..., 0])
    z = 0.5 * (np.log(y + 1e-300) - np.log(x + 1e-300))
    return z - z[..., :1]


def _cheap_mu_upper(m: np.ndarray) -> np.ndarray:
    """min(σ̄(M), σ̄(D_p M D_p^-1)) per frequency (batched), an upper bound on the optimum."""
    plain = singular_values(m)[:, 0]
    perron = singular_values(_scaled(m, _perron_log_scaling(m)))[:, 0]
    return np.minimum(plain, perron)


def mu_diagonal_upper_bound(m: Any) -> tuple[float, np.ndarray]:
    """Upper bound of μ for a diagonal complex perturbation: min_D σ̄(D M D^-1).

    Parameters
    ----------
    m : array_like, complex (k, k)

    Returns
    -------
    mu : float
        min over positive diagonal D of σ̄(D M D^-1) [absolute]; equal to μ_Δ(M) with Δ
        diagonal complex for k ≤ 3 (Doyle 1982), an upper bound otherwise.
    d : ndarray (k,)
        The scaling D (d_0 = 1).

    Notes
    -----
    σ̄(e^Z M e^-Z) is convex in the real diagonal Z (Sezginer & Overton, Systems & Control
    Letters 14, 1990), so a local search finds the global minimum: a bounded Brent search for
    k = 2 and Nelder–Mead, restarted from its result, for k ≥ 3, both started from the
    Perron scaling of |M|.
    """
    mm = np.atleast_2d(np.asarray(m, dtype=complex))
    k = mm.shape[0]
    if mm.shape != (k, k):
        raise InputError(f"mu bound: matrix has shape {mm.shape}; need square")
    if k == 1:
        return float(abs(mm[0, 0])), np.ones(1)
    z0 = _perron_log_scaling(mm[None])[0]

    def f(zr: np.ndarray) -> float:
        return _sigma_max(_scaled(mm, np.concatenate([[0.0], zr])))

    best_z, best = np.zeros(k - 1), _sigma_max(mm)
    f0 = f(z0[1:])
    if f0 < best:
        best_z, best = z0[1:], f0
    if best == 0.0:
        return 0.0, np.ones(k)
    if k == 2:
        c = float(best_z[0])
        res = scipy.optimize.minimize_scalar(
            lambda t: f(np.array([t])),
            bounds=(c - 30.0, c + 30.0),
            method="bounded",
            options={"xatol": 1e-10, "maxiter": 500},
        )
        cand = [(float(res.fun), np.array([res.x]))]
    else:
        cand = []
        z, last = best_z, best
        for _ in range(5):  # Nelder–Mead restarted from its result until it stops improving
            res = scipy.optimize.minimize(
                f,
                z,
                method="Nelder-Mead",
                options={"xatol": 1e-9, "fatol": 1e-13 * best, "maxiter": 2000 * k},
            )
            cand.append((float(res.fun), np.asarray(res.x)))
            if not res.fun < last * (1 - 1e-10):
                break
            z, last = res.x, float(res.fun)
    for val, zz in cand:
        if val < best:
            best, best_z = val, zz
    return best, np.exp(np.concatenate([[0.0], best_z]))


@dataclass(frozen=True)
class MultiloopDiskMargin:
    """Symmetric (σ = 0) disk margins of all loops at one loop point.

    Attributes
    ----------
    at : str
        ``"input"``, ``"output"`` or ``"loop"``.
    closed_loop_stable : bool
        When False both α are 0.
    loop_independent_alpha : float
        1/max_ω μ_Δ(S - I/2), Δ diagonal complex, over the grid and refined at the peak
        [absolute].
    loop_independent_omega_rps : float
        Frequency of the μ peak [rad/s].
    loop_independent_grid_alpha : float
        The same on the grid only, before the refinement (python-control's ``disk_margins``
        on the same grid) [absolute].
    full_complex_alpha : float
        1/‖S - I/2‖∞ (exact H∞ peak) [absolute].
    full_complex_omega_rps : float
        Frequency of the H∞ peak [rad/s].
    n_loops : int
        Number of loops (k of the k x k loop gain).
    """

    at: str
    closed_loop_stable: bool
    loop_independent_alpha: float
    loop_independent_omega_rps: float
    loop_independent_grid_alpha: float
    full_complex_alpha: float
    full_complex_omega_rps: float
    n_loops: int

    def alpha(self, judged: Judged = "loop_independent") -> float:
        """α of the chosen perturbation model [absolute]."""
        if judged == "loop_independent":
            return self.loop_independent_alpha
        if judged == "full_complex":
            return self.full_complex_alpha
        raise InputError(f"disk margin judged={judged!r}; allowed: loop_independent, full_complex")

    def to_dict(self) -> dict[str, Any]:
        def f(x: float) -> float | None:
            return finite_or_none(x)

        out: dict[str, Any] = {"at": self.at, "closed_loop_stable": self.closed_loop_stable}
        for key in ("loop_independent", "full_complex"):
            a = getattr(self, f"{key}_alpha")
            out[key] = {
                "alpha": f(a),
                "omega_rps": f(getattr(self, f"{key}_omega_rps")),
                "gain_db": f(disk_alpha_gain_db(a)),
                "phase_deg": f(disk_alpha_phase_deg(a)),
            }
        out["loop_independent"]["grid_alpha"] = f(self.loop_independent_grid_alpha)
        out["n_loops"] = self.n_loops
        return out


def multiloop_disk_margin_from_loop(
    L: Any, omega_rps: Any = None, at: str = "loop"
) -> MultiloopDiskMargin:
    """Full-complex and loop-independent symmetric disk margins of a square loop gain L.

    Parameters
    ----------
    L : control.StateSpace (k x k)
        Loop gain (negative feedback).
    omega_rps : array_like, optional
        μ grid [rad/s] (default :func:`margin_frequency_grid` of L). The grid maximum of μ is
        refined by a bounded Brent search on log ω between its grid neighbours.
    at : str
        Label of the loop point.

    Notes
    -----
    The grid points are visited in decreasing order of a cheap upper bound
    (min(σ̄(M), σ̄ at the Perron scaling)); the optimal scaling is computed until the cheap
    bound falls below the largest μ found, which gives the grid maximum exactly with far
    fewer optimisations than one per point.
    """
    import control

    sys = _as_control_ss(L)
    k = sys.noutputs
    if sys.ninputs != k:
        raise InputError(f"disk margin: L is {sys.noutputs}x{sys.ninputs}; need a square loop")
    fc = disk_margin_from_loop(sys, 0.0, at)
    if not fc.closed_loop_stable:
        return MultiloopDiskMargin(at, False, 0.0, math.nan, 0.0, 0.0, math.nan, k)
    eye = control.ss([], [], [], np.eye(k))
    s_sys = as_state_space_data(control.feedback(eye, sys))
    w = margin_frequency_grid(sys, omega_rps)
    half = 0.5 * np.eye(k)
    m_grid = freqresp(s_sys, w) - half

    def mu_at(om: float) -> float:
        return mu_diagonal_upper_bound(freqresp(s_sys, [om])[0] - half)[0]

    if k == 1:
        mu = np.abs(m_grid[:, 0, 0])
        i_peak = int(np.argmax(mu))
        best = float(mu[i_peak])
    else:
        cheap = _cheap_mu_upper(m_grid)
        best, i_peak = -math.inf, -1
        for i in np.argsort(-cheap, kind="stable"):
            if cheap[i] <= best:
                break
            val = mu_diagonal_upper_bound(m_grid[i])[0]
            if val > best:
                best, i_peak = val, int(i)
    grid_alpha = math.inf if best == 0 else 1.0 / best
    x = np.log(w)
    lo, hi = x[max(i_peak - 1, 0)], x[min(i_peak + 1, w.size - 1)]
    res = scipy.optimize.minimize_scalar(
        lambda xx: -mu_at(math.exp(xx)),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-10},
    )
    peak, w_peak = best, float(w[i_peak])
    if -res.fun > peak:
        peak, w_peak = float(-res.fun), math.exp(float(res.x))
    alpha = math.inf if peak == 0 else 1.0 / peak
    return MultiloopDiskMargin(at, True, alpha, w_peak, grid_alpha, fc.alpha, fc.omega_rps, k)


def multiloop_disk_margin(
    G: Any, K: Any, at: LoopPoint = "input", omega_rps: Any = None
) -> MultiloopDiskMargin:
    """Full-complex and loop-independent disk margins at the plant input or output.

    Parameters
    ----------
    G, K : (A, B, C, D) or control systems
        Plant and compensator in negative feedback u = -K y (``flightval.checks.design_loop``).
    at : {"input", "output"}
        Plant input (L = KG) or output (L = GK).
    omega_rps : array_like, optional
        μ grid [rad/s].
    """
    return multiloop_disk_margin_from_loop(loop_systems(G, K, at).L, omega_rps, at)


def disk_margin_verdicts(
    G: Any,
    K: Any,
    points: Sequence[LoopPoint] = ("input", "output"),
    *,
    alpha_required: float = DEFAULT_DISK_ALPHA,
    judged: Judged = "loop_independent",
    omega_rps: Any = None,
) -> tuple[RequirementVerdict, ...]:
    """Disk-margin verdicts at the plant input and output: ``disk_margin_<at>_gain`` / ``_phase``.

    Parameters
    ----------
    G, K : (A, B, C, D) or control systems
        Plant and compensator in negative feedback u = -K y.
    points : sequence of {"input", "output"}
        Loop points to judge.
    alpha_required : float
        Symmetric disk margin required, 0 < α < 2 (default 2/3: gain in [0.5, 2], ±6.02 dB,
        phase ±36.87°).
    judged : {"loop_independent", "full_complex"}
        Which α decides (the other one is in the details).
    omega_rps : array_like, optional
        μ grid [rad/s].

    Returns
    -------
    tuple of RequirementVerdict
        Per point, ``disk_margin_<at>_gain`` [dB] (measured 20 log10((2+α)/(2-α)), required
        the same of ``alpha_required``) and ``disk_margin_<at>_phase`` [deg] (measured
        2 atan(α/2)). An unstable closed loop has α = 0 and fails.
    """
    if not (0 < alpha_required < 2):
        raise InputError(f"disk margin alpha_required={alpha_required}; allowed: 0 < alpha < 2")
    if judged not in ("loop_independent", "full_complex"):
        raise InputError(f"disk margin judged={judged!r}; allowed: loop_independent, full_complex")
    other: Judged = "full_complex" if judged == "loop_independent" else "loop_independent"
    what = {
        "loop_independent": "independent complex gains in all loops at once (diagonal mu)",
        "full_complex": "one full complex perturbation of all loops (1/||S - I/2||inf)",
    }
    out: list[RequirementVerdict] = []
    for at in _check_points(points):
        dm = multiloop_disk_margin(G, K, at, omega_rps)
        a = dm.alpha(judged)
        omega = getattr(dm, f"{judged}_omega_rps")
        details = {
            "judged": judged,
            "alpha": a,
            "alpha_required": alpha_required,
            "omega_rps": omega,
            "gain_range": [
                (2 - a) / (2 + a) if a < 2 else 0.0,
                (2 + a) / (2 - a) if a < 2 else math.inf,
            ],
            f"{other}_alpha": dm.alpha(other),
            f"{other}_gain_db": disk_alpha_gain_db(dm.alpha(other)),
            f"{other}_phase_deg": disk_alpha_phase_deg(dm.alpha(other)),
            "disk_margin": dm.to_dict(),
        }
        note = "" if dm.closed_loop_stable else "closed loop unstable: alpha = 0"
        where = f"symmetric disk margin (skew 0) at the plant {at}, judged for {what[judged]}"
        g_req = disk_alpha_gain_db(alpha_required)
        p_req = disk_alpha_phase_deg(alpha_required)
        out.append(
            judge(
                f"disk_margin_{at}_gain",
                disk_alpha_gain_db(a),
                g_req,
                ">=",
                "dB",
                f"{where}: gain 20log10((2+alpha)/(2-alpha)) >= {g_req:.2f} dB "
                f"(alpha >= {alpha_required:.4g})",
                DISK_SOURCE,
                note=note,
                details=details,
            )
        )
        out.append(
            judge(
                f"disk_margin_{at}_phase",
                disk_alpha_phase_deg(a),
                p_req,
                ">=",
                "deg",
                f"{where}: phase 2atan(alpha/2) >= {p_req:.2f} deg (alpha >= {alpha_required:.4g})",
                DISK_SOURCE,
                note=note,
                details=details,
            )
        )
    return tuple(out)
