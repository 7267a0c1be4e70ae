"""Loop-at-a-time classical stability margins (broken loops, crossings, frequency grid).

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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeGuard

import numpy as np
import scipy.optimize

from flightval.analysis.margins import broken_loop
from flightval.analysis.sigma import as_state_space_data, evaluate, freqresp
from flightval.errors import InputError

__all__ = [
    "BrokenLoopMargins",
    "LoopPoint",
    "broken_loop_margins",
    "margin_frequency_grid",
    "scalar_loop_margins",
]

#: Where a loop is broken: at the plant input (actuator commands) or output (measurements).
LoopPoint = Literal["input", "output"]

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


def _is_loop_point(p: str) -> TypeGuard[LoopPoint]:
    return p in ("input", "output")


def _check_points(points: Sequence[str]) -> tuple[LoopPoint, ...]:
    pts = (points,) if isinstance(points, str) else tuple(points)
    checked = tuple(p for p in pts if _is_loop_point(p))
    if len(checked) != len(pts) or not pts:
        raise InputError(f"margin loop points {list(pts)}; allowed: 'input', 'output'")
    return checked
