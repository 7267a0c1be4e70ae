"""Multiloop disk margins: full-complex and loop-independent (diagonal μ), as verdicts.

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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, overload

import numpy as np
import scipy.optimize

from flightval.analysis.loops import loop_systems
from flightval.analysis.margins import disk_margin_from_loop
from flightval.analysis.sigma import as_state_space_data, freqresp, singular_values
from flightval.errors import InputError
from flightval.requirements.loop_margins import (
    LoopPoint,
    _as_control_ss,
    _check_points,
    margin_frequency_grid,
)
from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.serialize import finite_or_none

__all__ = [
    "DEFAULT_DISK_ALPHA",
    "DiskMarginCurve",
    "Judged",
    "MultiloopDiskMargin",
    "disk_alpha_gain_db",
    "disk_alpha_phase_deg",
    "disk_margin_curve",
    "disk_margin_verdicts",
    "mu_diagonal_upper_bound",
    "multiloop_disk_margin",
    "multiloop_disk_margin_from_loop",
]

#: Which disk margin decides the disk verdicts.
Judged = Literal["loop_independent", "full_complex"]

#: Symmetric disk margin whose gain range is [0.5, 2] (±6.02 dB), phase ±36.87°.
DEFAULT_DISK_ALPHA = 2.0 / 3.0

DISK_SOURCE = (
    "MIL-F-9490D 3.1.3.6 ±6 dB gain margin as a symmetric disk margin, all loops at once "
    "(Blight, Dailey & Gangsaas 1994; Seiler, Packard & Gahinet 2020)"
)


@overload
def disk_alpha_gain_db(alpha: float) -> float: ...
@overload
def disk_alpha_gain_db(alpha: np.ndarray) -> np.ndarray: ...
def disk_alpha_gain_db(alpha: float | np.ndarray) -> float | np.ndarray:
    """Upper gain of the symmetric disk, 20 log10((2 + α)/(2 - α)) [dB] (inf for α ≥ 2, 0 for
    α ≤ 0 or NaN); elementwise for an array."""
    a = np.asarray(alpha, float)
    ok = (a > 0) & (a < 2)  # NaN compares False
    inside = np.where(ok, a, 1.0)
    db = np.where(
        ok, 20.0 * np.log10((2.0 + inside) / (2.0 - inside)), np.where(a >= 2, np.inf, 0.0)
    )
    return float(db) if db.ndim == 0 else db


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
        """Not the fields: nested per kind (alpha, omega, gain and phase margins of each)."""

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


@dataclass(frozen=True)
class DiskMarginCurve:
    """Symmetric disk margins of one loop point at every frequency of a grid.

    Attributes
    ----------
    at : loop point ("input" or "output")
    omega_rps : frequency grid [rad/s]
    full_complex_alpha : α(ω) = 1/σ̄(S(jω) - I/2), one full complex perturbation [absolute]
    loop_independent_alpha : α(ω) ≥ 1/min(σ̄(M), σ̄(D M D⁻¹)) with M = S(jω) - I/2 and D the
        Perron scaling: a guaranteed lower bound of the loop-independent disk margin at each
        frequency [absolute]; its minimum over ω is never above the judged μ-based margin
    closed_loop_stable : when False (the nominal loop is already unstable) both α are 0 at
        every frequency, as in :func:`multiloop_disk_margin_from_loop`
    """

    at: str
    omega_rps: np.ndarray
    full_complex_alpha: np.ndarray
    loop_independent_alpha: np.ndarray
    closed_loop_stable: bool = True


def disk_margin_curve(
    G: Any, K: Any, at: LoopPoint = "input", omega_rps: Any = None
) -> DiskMarginCurve:
    """Disk margins over frequency at the plant input or output (for plots).

    Parameters
    ----------
    G, K : (A, B, C, D) or control systems
        Plant and compensator in negative feedback u = -K y.
    at : {"input", "output"}
        Plant input (L = KG) or output (L = GK).
    omega_rps : array_like, optional
        Grid [rad/s] (default :func:`margin_frequency_grid` of L).

    Notes
    -----
    The margin judged at a frequency is the α of the smallest disk perturbation that puts a
    closed-loop pole at jω: 1/σ̄(S - I/2) when one full complex block couples all channels,
    1/μ(S - I/2) for independent channels (Seiler, Packard & Gahinet 2020, eq. 12). The
    curves use the cheap scaled upper bound of μ, so they never overstate the margin. An
    unstable nominal closed loop (the test of :func:`multiloop_disk_margin_from_loop`) has
    α = 0 at every frequency and ``closed_loop_stable`` False.
    """
    loops = loop_systems(G, K, at)
    sys = _as_control_ss(loops.L)
    k = sys.noutputs
    w = margin_frequency_grid(sys, omega_rps)
    if not disk_margin_from_loop(sys, 0.0, str(at)).closed_loop_stable:
        zero = np.zeros(np.size(w))
        return DiskMarginCurve(str(at), np.asarray(w, float), zero, zero.copy(), False)
    m = freqresp(as_state_space_data(loops.S), w) - 0.5 * np.eye(k)
    with np.errstate(divide="ignore"):
        full = 1.0 / singular_values(m)[:, 0]
        indep = 1.0 / (np.abs(m[:, 0, 0]) if k == 1 else _cheap_mu_upper(m))
    return DiskMarginCurve(str(at), np.asarray(w, float), full, indep)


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
