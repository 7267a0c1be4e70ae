"""Stability margins: loop-at-a-time classical margins, the LQR guarantee, disk margins.

- Loop-at-a-time: break loop i (others closed), l_i = [L (I + E_i L)^-1]_ii with E_i the
  identity with a zero in position i; classical gain/phase margins of the scalar l_i.
- LQR: state feedback u = -Kx has σ_min(I + KΦB) ≥ 1 at the plant input (Kalman's return
  difference inequality), hence infinite upward gain margin, ≥ 60° phase margin per loop.
- Disk margins (Blight, Dailey & Gangsaas 1994; Seiler, Packard & Gahinet, IEEE CSM 2020): with
  skew σ, the loop tolerates every complex gain in the disk D(α, σ) for α < α_max =
  1/‖S + (σ-1)/2·I‖∞; σ = 0 gives 1/‖(S - T)/2‖∞. For a MIMO loop with a full complex
  perturbation this is exact; for simultaneous independent gains in each loop it is a
  guaranteed (conservative) value, and each loop alone gives the loop-at-a-time disk margin.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.analysis.hinf import hinf_peak
from flightval.analysis.loops import loop_systems
from flightval.analysis.sigma import freqresp, singular_values
from flightval.analysis.verdict import BoundCheck, compare
from flightval.errors import InputError
from flightval.serialize import finite_or_none, to_jsonable

__all__ = [
    "ClassicalMargins",
    "DiskMargin",
    "LoopAtATimeMargins",
    "broken_loop",
    "classical_margins",
    "disk_margin",
    "disk_margin_from_loop",
    "disk_margin_to_gain_phase",
    "loop_at_a_time_margins",
    "lqr_guarantee_check",
]


@dataclass(frozen=True)
class ClassicalMargins:
    """Classical margins of a scalar loop l (negative feedback).

    gain_margin : float, absolute (inf when the phase never crosses -180°)
    gain_margin_db : float
    phase_margin_deg : float (inf when |l| never crosses 1)
    omega_phase_cross_rps, omega_gain_cross_rps : float (nan when absent)
    """

    gain_margin: float
    phase_margin_deg: float
    omega_phase_cross_rps: float
    omega_gain_cross_rps: float

    __json_extra__ = ("gain_margin_db",)

    @property
    def gain_margin_db(self) -> float:
        return 20 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf


def classical_margins(loop: Any) -> ClassicalMargins:
    """Gain and phase margin of a SISO loop (python-control ``stability_margins``)."""
    import control

    sys = loop if isinstance(loop, (control.StateSpace, control.TransferFunction)) else None
    if sys is None:
        a, b, c, d = loop
        sys = control.ss(a, b, c, d)
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InputError(f"classical margins: loop is {sys.noutputs}x{sys.ninputs}; need SISO")
    with warnings.catch_warnings():
        # python-control announces when it switches from the polynomial to the frequency-
        # response method for high-order loops; the margins it returns are still valid.
        warnings.filterwarnings("ignore", message="stability_margins: Falling back")
        gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(sys)
    return ClassicalMargins(float(gm), float(pm), float(wpc), float(wgc))


def broken_loop(L: Any, channel: int) -> Any:
    """Scalar loop l_i seen when loop ``channel`` is broken and all others stay closed.

    l_i = [L (I + E_i L)^-1]_ii, E_i = I with a zero in position i (negative feedback).
    """
    import control

    k = L.noutputs
    if not 0 <= channel < k:
        raise InputError(f"broken loop: channel={channel}; allowed 0..{k - 1}")
    e = np.eye(k)
    e[channel, channel] = 0.0
    closed = control.feedback(L, control.ss([], [], [], e))
    return closed[channel, channel]


@dataclass(frozen=True)
class LoopAtATimeMargins:
    """Classical and disk margins of each loop broken one at a time."""

    at: str
    classical: tuple[ClassicalMargins, ...]
    disk_alpha: tuple[float, ...]

    def to_dict(self) -> dict:
        """Kept: one row per loop (classical and disk margins together); tests call it."""
        return {
            "at": self.at,
            "loops": [
                {"channel": i, **to_jsonable(c), "disk_alpha": finite_or_none(a)}
                for i, (c, a) in enumerate(zip(self.classical, self.disk_alpha, strict=True))
            ],
        }


def loop_at_a_time_margins(G: Any, K: Any, at: str = "input") -> LoopAtATimeMargins:
    """Loop-at-a-time classical gain/phase margins and disk margins at the input or output."""
    ls = loop_systems(G, K, at)
    cms, alphas = [], []
    for i in range(ls.L.noutputs):
        li = broken_loop(ls.L, i)
        cms.append(classical_margins(li))
        alphas.append(disk_margin_from_loop(li).alpha)
    return LoopAtATimeMargins(at, tuple(cms), tuple(alphas))


def disk_margin_to_gain_phase(alpha: float, skew: float = 0.0) -> tuple[float, float, float]:
    """Gain interval [g_lo, g_hi] and phase margin [deg] covered by the disk D(α, σ).

    Seiler, Packard & Gahinet (2020), eq. for the disk {(1 + (1-σ)/2 δ)/(1 - (1+σ)/2 δ)}, |δ|<α.
    """
    if alpha <= 0:
        return 1.0, 1.0, 0.0
    g_lo = (2 - alpha * (1 - skew)) / (2 + alpha * (1 + skew))
    den = 2 - alpha * (1 + skew)
    g_hi = math.inf if den <= 0 else (2 + alpha * (1 - skew)) / den
    # Phase: the disk boundary point of unit magnitude; for σ = 0 this is 2·atan(α/2).
    if skew == 0.0:
        pm = math.degrees(2 * math.atan(alpha / 2))
    else:
        th = np.linspace(0, 2 * math.pi, 20001)
        d = alpha * np.exp(1j * th)
        f = (1 + (1 - skew) / 2 * d) / (1 - (1 + skew) / 2 * d)
        near = np.abs(np.abs(f) - 1) < 1e-3
        pm = float(np.degrees(np.abs(np.angle(f[near]))).max()) if near.any() else 0.0
    return max(g_lo, 0.0), g_hi, pm


@dataclass(frozen=True)
class DiskMargin:
    """Disk margin α_max with its frequency and the gain/phase variations it guarantees."""

    at: str
    alpha: float
    omega_rps: float
    skew: float
    gain_lo: float
    gain_hi: float
    phase_margin_deg: float
    closed_loop_stable: bool

    @property
    def gain_margin_db(self) -> tuple[float, float]:
        lo = 20 * math.log10(self.gain_lo) if self.gain_lo > 0 else -math.inf
        hi = 20 * math.log10(self.gain_hi) if math.isfinite(self.gain_hi) else math.inf
        return lo, hi

    def to_dict(self) -> dict:
        """Kept for requirements/disk_margins.py and tests (call it)."""
        lo, hi = self.gain_margin_db
        return {
            "at": self.at,
            "alpha": finite_or_none(self.alpha),
            "omega_rps": finite_or_none(self.omega_rps),
            "skew": self.skew,
            "gain_lo": finite_or_none(self.gain_lo),
            "gain_hi": finite_or_none(self.gain_hi),
            "gain_margin_db": [finite_or_none(lo), finite_or_none(hi)],
            "phase_margin_deg": finite_or_none(self.phase_margin_deg),
            "closed_loop_stable": self.closed_loop_stable,
        }


def disk_margin_from_loop(L: Any, skew: float = 0.0, at: str = "loop") -> DiskMargin:
    """Disk margin of a square loop gain L: α_max = 1/‖S + (σ-1)/2 I‖∞ (exact H∞ peak)."""
    import control

    k = L.noutputs
    eye = control.ss([], [], [], np.eye(k))
    s = control.feedback(eye, L)
    stable = bool(s.nstates == 0 or np.all(np.linalg.eigvals(s.A).real < 0))
    if not stable:
        return DiskMargin(at, 0.0, math.nan, skew, 1.0, 1.0, 0.0, False)
    w_sys = s + control.ss([], [], [], (skew - 1) / 2 * np.eye(k))
    pk = hinf_peak(w_sys)
    alpha = math.inf if pk.peak == 0 else 1.0 / pk.peak
    lo, hi, pm = disk_margin_to_gain_phase(alpha, skew)
    return DiskMargin(at, alpha, pk.omega_rps, skew, lo, hi, pm, True)


def disk_margin(G: Any, K: Any, at: str = "input", skew: float = 0.0) -> DiskMargin:
    """MIMO disk margin at the plant input or output (all loops, full complex perturbation)."""
    return disk_margin_from_loop(loop_systems(G, K, at).L, skew, at)


def lqr_guarantee_check(A: Any, B: Any, K: Any, omega_rps: Any, rtol: float = 1e-9) -> BoundCheck:
    """Check σ_min(I + KΦ(jω)B) ≥ 1 (LQR return-difference inequality) at the plant input.

    The inequality holds for every LQR gain with R = ρI; with a general R only the weighted
    form (I + KΦB)ᴴ R (I + KΦB) ≥ R is guaranteed (Anderson & Moore, Optimal Control, §5.2).

    Parameters
    ----------
    A, B : array_like
        Plant matrices (n, n), (n, m).
    K : array_like
        State-feedback gain (m, n), u = -Kx.
    omega_rps : array_like
        Frequencies [rad/s].
    rtol : float
        Rounding allowance: passes if σ_min ≥ 1 - rtol.
    """
    a = np.atleast_2d(np.asarray(A, dtype=float))
    b = np.asarray(B, dtype=float).reshape(a.shape[0], -1)
    k = np.atleast_2d(np.asarray(K, dtype=float))
    if k.shape != (b.shape[1], a.shape[0]):
        raise InputError(f"LQR check: K has shape {k.shape}, need {(b.shape[1], a.shape[0])}")
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    loop = freqresp((a, b, k, np.zeros((k.shape[0], b.shape[1]))), w)
    rd = singular_values(np.eye(k.shape[0]) + loop)[:, -1]
    return compare(
        "lqr_return_difference",
        w,
        rd,
        1.0 - rtol,
        "lower",
        "sigma_min(I + K Phi B) >= 1 at the plant input",
        details={"min_sigma_min": float(rd.min())},
    )
