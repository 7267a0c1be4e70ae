"""Performance and robustness bounds on loop singular values, as frequency functions.

docs/architecture.md, "Multivariable frequency analysis": σ_min(GK) large where disturbances and
commands
live, σ_min(GK(0)) > r/δ for a steady-state step error below δ, σ_max(GK) small where sensor
noise lives, and σ_max(T) < 1/m(ω) for stability robustness to multiplicative uncertainty.
Each bound knows which loop quantity it constrains and checks into a :class:`BoundCheck`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.analysis.loops import LoopQuantities
from flightval.analysis.sigma import as_state_space_data, evaluate, freqresp, singular_values
from flightval.analysis.verdict import BoundCheck, compare
from flightval.errors import InputError
from flightval.serialize import to_jsonable as to_plain

__all__ = [
    "QUANTITIES",
    "Bound",
    "check_bound",
    "check_bounds",
    "check_steady_state",
    "gust_disturbance_bound",
    "high_frequency_bound",
    "low_frequency_bound",
    "robust_stability_bound",
    "robust_stability_check",
]

#: Loop quantities a bound can constrain.
QUANTITIES = ("sigma_min(L)", "sigma_max(L)", "sigma_max(T)", "sigma_max(S)")


@dataclass(frozen=True)
class Bound:
    """A lower or upper bound b(ω) on a loop singular value over [omega_lo_rps, omega_hi_rps].

    Attributes
    ----------
    name : str
    kind : {"lower", "upper"}
        "lower": the quantity must stay above b (forbidden region below); "upper": below.
    quantity : str
        One of :data:`QUANTITIES`.
    omega_lo_rps, omega_hi_rps : float
        Frequency range where the bound applies [rad/s] (inclusive).
    level : callable
        ω [rad/s] array → b(ω) [absolute] array.
    description : str
        Where the bound comes from.
    """

    name: str
    kind: str
    quantity: str
    omega_lo_rps: float
    omega_hi_rps: float
    level: Callable[[np.ndarray], np.ndarray]
    description: str

    def __post_init__(self) -> None:
        if self.kind not in ("lower", "upper"):
            raise InputError(f"bound {self.name}: kind={self.kind!r}; allowed: lower, upper")
        if self.quantity not in QUANTITIES:
            raise InputError(
                f"bound {self.name}: quantity={self.quantity!r}; allowed: {', '.join(QUANTITIES)}"
            )
        if not self.omega_lo_rps <= self.omega_hi_rps:
            raise InputError(
                f"bound {self.name}: range [{self.omega_lo_rps}, {self.omega_hi_rps}] rad/s "
                "is empty; need omega_lo_rps <= omega_hi_rps"
            )

    def mask(self, omega_rps: Any) -> np.ndarray:
        w = np.asarray(omega_rps, dtype=float)
        return (w >= self.omega_lo_rps) & (w <= self.omega_hi_rps)

    def evaluate(self, omega_rps: Any) -> np.ndarray:
        """b(ω) inside the range, nan outside."""
        w = np.atleast_1d(np.asarray(omega_rps, dtype=float))
        out = np.full(w.shape, np.nan)
        m = self.mask(w)
        if m.any():
            out[m] = np.asarray(self.level(w[m]), dtype=float)
        return out

    def to_dict(self, n_samples: int = 25) -> dict:
        """Kept: the level function as samples (a callable is no JSON); tests call it."""
        lo = max(self.omega_lo_rps, 1e-6)
        hi = self.omega_hi_rps if math.isfinite(self.omega_hi_rps) else lo * 1e6
        ws = np.geomspace(lo, max(hi, lo), n_samples)
        return to_plain(
            {
                "name": self.name,
                "kind": self.kind,
                "quantity": self.quantity,
                "omega_lo_rps": self.omega_lo_rps,
                "omega_hi_rps": self.omega_hi_rps if math.isfinite(self.omega_hi_rps) else None,
                "description": self.description,
                "samples": {"omega_rps": ws, "level": self.evaluate(ws)},
            }
        )


def _level_abs(level_db: float | None, attenuation: float | None, what: str) -> float:
    if (level_db is None) == (attenuation is None):
        raise InputError(f"{what}: give exactly one of level_db or attenuation")
    if attenuation is not None:
        if not 0 < attenuation:
            raise InputError(f"{what}: attenuation={attenuation}; need > 0")
        return 1.0 / attenuation
    assert level_db is not None
    return 10.0 ** (level_db / 20.0)


def low_frequency_bound(
    omega_d_rps: float,
    level_db: float | None = None,
    attenuation: float | None = None,
    omega_lo_rps: float = 0.0,
    name: str = "low_frequency_performance",
) -> Bound:
    """σ_min(L) ≥ level for ω ≤ ω_d (e.g. attenuation 0.01 ⇒ 40 dB).

    With S ≈ L^-1 where σ_min(L) ≫ 1, σ_max(S) ≈ 1/σ_min(L) ≤ attenuation.
    """
    lev = _level_abs(level_db, attenuation, name)
    return Bound(
        name, "lower", "sigma_min(L)", omega_lo_rps, float(omega_d_rps),
        lambda w: np.full(np.shape(w), lev),
        f"sigma_min(L) >= {20 * math.log10(lev):.1f} dB below {omega_d_rps:g} rad/s",
    )  # fmt: skip


def high_frequency_bound(
    omega_n_rps: float,
    level_db: float | None = None,
    attenuation: float | None = None,
    slope_db_per_decade: float = 0.0,
    omega_hi_rps: float = math.inf,
    name: str = "high_frequency_noise",
) -> Bound:
    """σ_max(L) ≤ level·(ω/ω_n)^(slope/20) for ω ≥ ω_n (sensor-noise rejection)."""
    lev = _level_abs(level_db, attenuation, name)
    k = slope_db_per_decade / 20.0
    wn = float(omega_n_rps)
    return Bound(
        name, "upper", "sigma_max(L)", wn, omega_hi_rps,
        lambda w: lev * (np.asarray(w) / wn) ** k,
        f"sigma_max(L) <= {20 * math.log10(lev):.1f} dB "
        f"({slope_db_per_decade:+g} dB/dec) above {wn:g} rad/s",
    )  # fmt: skip


def _loglog_interp(omega_rps: np.ndarray, values: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    lw = np.log(omega_rps)
    with np.errstate(divide="ignore"):
        lv = np.log(values)

    def level(w: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return np.exp(np.interp(np.log(np.asarray(w, dtype=float)), lw, lv))

    return level


def robust_stability_bound(
    omega_rps: Any, m: Any, name: str = "robust_stability", source: str = "m(omega)"
) -> Bound:
    """σ_max(T) < 1/m(ω), m given on a grid (interpolated log-log between grid points).

    Stability is kept for every output multiplicative perturbation with σ_max(M(jω)) < m(ω)
    (Doyle & Stein 1981). The bound applies on the grid's span.
    """
    w = np.asarray(omega_rps, dtype=float).ravel()
    mm = np.asarray(m, dtype=float).ravel()
    if w.shape != mm.shape or w.size < 1 or (w <= 0).any() or (np.diff(w) <= 0).any():
        raise InputError(
            f"{name}: omega_rps (positive, increasing) and m must have the same length; "
            f"got {w.size} and {mm.size}"
        )
    if (mm < 0).any():
        raise InputError(f"{name}: m(omega) must be >= 0")
    with np.errstate(divide="ignore"):
        inv = 1.0 / mm
    return Bound(name, "upper", "sigma_max(T)", float(w[0]), float(w[-1]),
                 _loglog_interp(w, inv), f"sigma_max(T) < 1/m(omega), m from {source}")  # fmt: skip


def gust_disturbance_bound(
    A: Any,
    Bw: Any,
    C: Any,
    omega_d_rps: float,
    allowed_error: float,
    gust_filter: Any = None,
    gust_psd: Callable[[np.ndarray], np.ndarray] | None = None,
    omega_lo_rps: float = 0.0,
    name: str = "gust_disturbance",
) -> Bound:
    """Lower bound on σ_min(L) from a gust spectrum entering through the disturbance matrix.

    The open-loop output disturbance is d(jω) = C Φ(jω) Bw w(jω), Φ = (jωI - A)^-1, with the
    gust amplitude |w(jω)| = |H_w(jω)| (shaping filter driven by unit white noise) or
    √Φ_w(ω) (one-sided spectrum). In closed loop e = S d and σ_max(S) ≈ 1/σ_min(L), so keeping
    the output error below ``allowed_error`` needs σ_min(L) ≥ σ_max(CΦBw)·|w| / allowed_error
    for ω ≤ ω_d.

    Parameters
    ----------
    A, Bw, C : array_like
        Plant state matrix, disturbance input matrix (n, q) and output matrix (p, n).
    omega_d_rps : float
        Upper end of the disturbance band [rad/s].
    allowed_error : float
        Allowed output error amplitude [output units].
    gust_filter : SISO system, optional
        Shaping filter (e.g. a Dryden filter); applied to every gust input.
    gust_psd : callable, optional
        One-sided gust spectrum Φ_w(ω) [(units)²/(rad/s)], used when no filter is given.
    """
    a = np.atleast_2d(np.asarray(A, dtype=float))
    bw = np.asarray(Bw, dtype=float).reshape(a.shape[0], -1)
    c = np.atleast_2d(np.asarray(C, dtype=float))
    if not allowed_error > 0:
        raise InputError(f"{name}: allowed_error={allowed_error}; need > 0")
    gd = as_state_space_data((a, bw, c, np.zeros((c.shape[0], bw.shape[1]))))

    def level(w: np.ndarray) -> np.ndarray:
        w = np.asarray(w, dtype=float)
        sd = singular_values(freqresp(gd, w))[:, 0]
        if gust_filter is not None:
            amp = np.abs(freqresp(gust_filter, w)[:, 0, 0])
        elif gust_psd is not None:
            amp = np.sqrt(np.asarray(gust_psd(w), dtype=float))
        else:
            amp = np.ones_like(w)
        return sd * amp / allowed_error

    src = "shaping filter" if gust_filter is not None else "spectrum" if gust_psd else "unit"
    return Bound(
        name, "lower", "sigma_min(L)", omega_lo_rps, float(omega_d_rps), level,
        f"sigma_min(L) >= sigma_max(C Phi Bw)|w|/{allowed_error:g} below {omega_d_rps:g} rad/s "
        f"(gust {src})",
    )  # fmt: skip


def _quantity(lq: LoopQuantities, quantity: str) -> np.ndarray:
    if quantity == "sigma_min(L)":
        return lq.sigma("L").min
    if quantity == "sigma_max(L)":
        return lq.sigma("L").max
    if quantity == "sigma_max(T)":
        return lq.sigma("T").max
    return lq.sigma("S").max


def check_bound(bound: Bound, lq: LoopQuantities) -> BoundCheck:
    """Compare the loop quantity the bound constrains with the bound on the loop's grid."""
    w = lq.omega_rps
    mask = bound.mask(w)
    q = _quantity(lq, bound.quantity)
    b = np.where(mask, bound.evaluate(w), 1.0)
    rel = ">=" if bound.kind == "lower" else "<="
    return compare(
        f"{bound.name}_{lq.at}",
        w,
        q,
        b,
        bound.kind,
        f"{bound.quantity} at the plant {lq.at} {rel} bound ({bound.description})",
        mask=mask,
        details={"omega_lo_rps": bound.omega_lo_rps, "omega_hi_rps": bound.omega_hi_rps},
    )


def check_bounds(bounds: list[Bound], lq: LoopQuantities) -> list[BoundCheck]:
    """:func:`check_bound` for each bound."""
    return [check_bound(b, lq) for b in bounds]


def robust_stability_check(lq: LoopQuantities, m: Any, source: str = "m(omega)") -> BoundCheck:
    """σ_max(T(jω)) < 1/m(ω) on the loop's own grid (m given on the same grid).

    The margin is -20 log10(m σ_max(T)) [dB]; the verdict passes when it is positive everywhere.
    """
    mm = np.asarray(m, dtype=float).ravel()
    if mm.shape != lq.omega_rps.shape:
        raise InputError(
            f"robust stability: m has {mm.size} values, the loop grid has {lq.omega_rps.size}"
        )
    with np.errstate(divide="ignore"):
        inv = 1.0 / mm
    return compare(
        f"robust_stability_{lq.at}",
        lq.omega_rps,
        lq.sigma("T").max,
        inv,
        "upper",
        f"sigma_max(T) at the plant {lq.at} < 1/m(omega), m from {source}",
        details={"max_m": float(mm.max())},
    )


def check_steady_state(
    L: Any, r: float, delta: float, name: str = "steady_state_error"
) -> BoundCheck:
    """σ_min(L(0)) > r/δ: steady-state step error below δ for commands of size r.

    With e_ss = S(0) r and σ_max(S(0)) ≈ 1/σ_min(L(0)). A loop with an integrator in every
    channel has σ_min(L(0)) = ∞ and passes with an infinite margin.

    Parameters
    ----------
    L : system (square loop gain) or a constant matrix L(0)
    r, delta : float
        Command size and allowed steady-state error (same units), > 0.
    """
    if not (r > 0 and delta > 0):
        raise InputError(f"{name}: r={r}, delta={delta}; need both > 0")
    if isinstance(L, np.ndarray) and L.ndim == 2:
        l0 = L[None].astype(complex)
    else:
        l0 = evaluate(L, [0.0])
    if not np.isfinite(l0).all():
        sv_min = math.inf
    else:
        sv_min = float(singular_values(l0)[0, -1])
    need = r / delta
    margin = (
        math.inf
        if math.isinf(sv_min)
        else 20 * math.log10(sv_min / need)
        if sv_min > 0
        else -math.inf
    )
    passed = sv_min > need
    return BoundCheck(
        name, passed, margin, 0.0, () if passed else ((0.0, 0.0),),
        f"sigma_min(L(0)) > r/delta = {need:g}",
        {"sigma_min_L0": sv_min, "r": r, "delta": delta},
    )  # fmt: skip
