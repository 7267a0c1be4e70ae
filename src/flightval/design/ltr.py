"""LQG/LTR: loop-transfer recovery at the plant input or output (docs/architecture.md, "LQG/LTR").

At the input (Doyle & Stein, IEEE TAC 26(1), 1981): design K first; Kalman filter with G = I,
process noise M = ν² M0 + B Bᵀ, measurement noise ν² N. As ν → 0, the loop broken at the input
K(s) G(s) tends to the state-feedback loop K Φ B (Φ = (sI - A)^-1).
At the output (dual): design L first for a target loop C Φ L; then LQR with Q = ρ² Q0 + Cᵀ C,
R = ρ² I. As ρ → 0, G(s) K(s) tends to C Φ L.

Recovery is exact only for minimum-phase plants; right-half-plane transmission zeros limit it
(a ``RecoveryLimitedWarning`` is issued and the zeros are listed in the result).

Recovery error at frequency ω: e(ω) = σ_max(L_rec(jω) - L_tgt(jω)) / (1 + σ_max(L_tgt(jω)));
the scalar error of a sweep point is its maximum over the grid.

A sweep may also be judged by an ``accept(K, L)`` test of each stable point, e.g. the stability
margins of ``flightval.requirements.margins`` on the physical plant (actuator commands to
measured outputs) closed by the compensator as it will be flown.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from flightval.analysis.sigma import freqresp, singular_values
from flightval.design.checks import transmission_zeros
from flightval.design.lqg import lqg_closed_loop_system, lqg_compensator
from flightval.design.lqr import lqr
from flightval.design.observer import kalman
from flightval.errors import InputError
from flightval.lti import LinearSystem
from flightval.serialize import json_field, to_jsonable

__all__ = [
    "LTRPoint",
    "LTRSweep",
    "LoopBounds",
    "RecoveryLimitedWarning",
    "design_ltr",
    "ltr_input",
    "ltr_output",
]


class RecoveryLimitedWarning(UserWarning):
    """The plant has right-half-plane transmission zeros: the target loop cannot be recovered."""


@dataclass(frozen=True)
class LoopBounds:
    """Frequency-domain bounds on the recovered loop gain (absolute values, not dB).

    ``lower[i]``: σ_min(loop(jω_i)) must be at least this (performance, low frequency);
    ``upper[i]``: σ_max(loop(jω_i)) must be at most this (robustness, high frequency), e.g. 1/m(ω).
    NaN or None entries mean no bound. ``max_error``: bound on the recovery error.
    """

    omega_rps: np.ndarray
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    max_error: float = np.inf

    def check(self, sv: np.ndarray, error: float) -> tuple[bool, str, tuple]:
        """Whether a loop's singular values (n_ω, k) meet the bounds.

        Returns (passed, reason in words, the ``flightval.analysis.verdict.BoundCheck`` objects).
        """
        from flightval.analysis.verdict import compare

        w = self.omega_rps
        verdicts = []
        if self.lower is not None:
            lo = np.asarray(self.lower, float)
            verdicts.append(
                compare(
                    "ltr_low_frequency",
                    w,
                    sv[:, -1],
                    np.nan_to_num(lo),
                    "lower",
                    "sigma_min(loop) > lower(omega)",
                    mask=np.isfinite(lo),
                )
            )
        if self.upper is not None:
            up = np.asarray(self.upper, float)
            verdicts.append(
                compare(
                    "ltr_high_frequency",
                    w,
                    sv[:, 0],
                    np.nan_to_num(up, nan=1.0),
                    "upper",
                    "sigma_max(loop) < upper(omega)",
                    mask=np.isfinite(up),
                )
            )
        for v in verdicts:
            if not v.passed:
                return (
                    False,
                    (
                        f"{v.compared} violated; worst margin {v.worst_margin_db:.3g} dB "
                        f"at {v.worst_omega_rps:.4g} rad/s"
                    ),
                    tuple(verdicts),
                )
        if not error <= self.max_error:
            return False, f"recovery error {error:.4g} above {self.max_error:.4g}", tuple(verdicts)
        return True, "meets the bounds", tuple(verdicts)


@dataclass(frozen=True)
class LTRPoint:
    """One value of the recovery parameter: gains, loop, error, verdict."""

    parameter: float
    K: np.ndarray = field(metadata=json_field(skip=True).metadata)
    L: np.ndarray = field(metadata=json_field(skip=True).metadata)
    loop_sv: np.ndarray = field(metadata=json_field(skip=True).metadata)
    error_w: np.ndarray = field(metadata=json_field(skip=True).metadata)
    error: float
    stable: bool
    meets_bounds: bool
    reason: str
    verdicts: tuple = field(default=(), metadata=json_field(name="bound_checks").metadata)
    details: dict = field(default_factory=dict)


@dataclass(frozen=True)
class LTRSweep:
    """A recovery sweep: target loop, one ``LTRPoint`` per parameter value, and the choice.

    ``side`` is 'input' (parameter ν) or 'output' (parameter ρ). ``chosen`` indexes ``points``
    (the largest parameter that is stable and meets the bounds), or None when none does.
    """

    side: str
    omega_rps: np.ndarray = field(metadata=json_field(skip=True).metadata)
    target_sv: np.ndarray = field(metadata=json_field(skip=True).metadata)
    points: tuple[LTRPoint, ...]
    chosen: int | None
    rhp_zeros: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    notes: tuple[str, ...] = ()

    __json_extra__ = ("parameters", "errors", "chosen_parameter")

    def __post_init__(self) -> None:
        # stored complex, so the JSON form is always {"real": [...], "imag": [...]}
        object.__setattr__(self, "rhp_zeros", np.asarray(self.rhp_zeros, complex))

    @property
    def best(self) -> LTRPoint | None:
        return None if self.chosen is None else self.points[self.chosen]

    @property
    def errors(self) -> np.ndarray:
        return np.array([p.error for p in self.points])

    @property
    def parameters(self) -> np.ndarray:
        return np.array([p.parameter for p in self.points])

    @property
    def chosen_parameter(self) -> float | None:
        """The chosen recovery parameter, or None when none was chosen."""
        return None if self.best is None else self.best.parameter


def _mats(A, B, C, D):
    a = np.atleast_2d(np.asarray(A, float))
    n = a.shape[0]
    b = np.asarray(B, float).reshape(n, -1)
    c = np.asarray(C, float).reshape(-1, n)
    d = np.zeros((c.shape[0], b.shape[1])) if D is None else np.asarray(D, float)
    return a, b, c, d


def loop_at_input(a, b, c, d, k, ell) -> LinearSystem:
    """K(s) G(s), the loop broken at the plant input (u = -K(s) y)."""
    comp = lqg_compensator(a, b, c, k, ell, d)
    n, nk = a.shape[0], comp.A.shape[0]
    aa = np.block([[a, np.zeros((n, nk))], [ell @ c, comp.A]])
    bb = np.vstack([b, ell @ d])
    cc = np.hstack([np.zeros((k.shape[0], n)), comp.C])
    return LinearSystem(aa, bb, cc, np.zeros((k.shape[0], b.shape[1])))


def loop_at_output(a, b, c, d, k, ell) -> LinearSystem:
    """G(s) K(s), the loop broken at the plant output."""
    comp = lqg_compensator(a, b, c, k, ell, d)
    n, nk = a.shape[0], comp.A.shape[0]
    aa = np.block([[comp.A, np.zeros((nk, n))], [b @ comp.C, a]])
    bb = np.vstack([ell, np.zeros((n, ell.shape[1]))])
    cc = np.hstack([d @ comp.C, c])
    return LinearSystem(aa, bb, cc, np.zeros((c.shape[0], ell.shape[1])))


def _rhp_zeros(a, b, c, d) -> np.ndarray:
    if c.shape[0] != b.shape[1]:
        return np.zeros(0, complex)
    z = transmission_zeros(a, b, c, d)
    return z[z.real > 1e-9]


def _finish(side, w, target, loops, params, gains, bounds, a, b, c, d, accept=None):
    tgt_g = freqresp(target, w)
    tgt_sv = singular_values(tgt_g)
    points = []
    for par, (k, ell), lp in zip(params, gains, loops, strict=True):
        g = freqresp(lp, w)
        e_w = singular_values(g - tgt_g)[:, 0] / (1.0 + tgt_sv[:, 0])
        err = float(np.max(e_w))
        sv = singular_values(g)
        stable = bool(np.max(lqg_closed_loop_system(a, b, c, k, ell).poles.real) < 0)
        ok, why, verdicts = (
            bounds.check(sv, err) if bounds is not None else (True, "no bounds given", ())
        )
        if not stable:
            ok, why = False, "closed loop unstable"
        points.append(LTRPoint(float(par), k, ell, sv, e_w, err, stable, ok, why, verdicts))
    order = np.argsort(-np.asarray(params, float))
    chosen = None
    for i in (int(j) for j in order):
        pt = points[i]
        if not pt.meets_bounds:
            continue
        if chosen is not None:  # a larger parameter was chosen: the costly test is not run
            if accept is not None:
                why = f"{pt.reason}; accept test not run (a larger parameter was chosen)"
                points[i] = replace(pt, reason=why)
            continue
        if accept is None:
            chosen = i
            continue
        acc_ok, acc_why, details = accept(pt.K, pt.L)
        points[i] = replace(
            pt, meets_bounds=acc_ok, reason=f"{pt.reason}; {acc_why}", details=details
        )
        if acc_ok:
            chosen = i
    z = _rhp_zeros(a, b, c, d)
    notes = []
    if z.size:
        msg = (
            "plant has right-half-plane transmission zeros "
            + ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" for v in z)
            + f": loop recovery at the {side} is limited (the target loop is not reachable)"
        )
        notes.append(msg)
        warnings.warn(msg, RecoveryLimitedWarning, stacklevel=3)
    if chosen is None:
        notes.append("no parameter value meets the bounds: " + points[int(order[-1])].reason)
    return LTRSweep(side, w, tgt_sv, tuple(points), chosen, z, tuple(notes))


def _grid(omega_rps, bounds):
    if bounds is not None:
        return np.asarray(bounds.omega_rps, float)
    if omega_rps is None:
        return np.logspace(-2, 3, 200)
    return np.asarray(omega_rps, float)


def ltr_input(
    A,
    B,
    C,
    K,
    nus,
    *,
    M0=None,
    N=None,
    D=None,
    omega_rps=None,
    bounds: LoopBounds | None = None,
    accept=None,
) -> LTRSweep:
    """Recovery at the plant input: sweep ν for a given state-feedback gain K.

    Parameters
    ----------
    A, B, C, D : plant (square or p >= m)
    K (m, n) : target state-feedback gain (e.g. from ``lqr``)
    nus : values of ν > 0 to try
    M0 (n, n) : nominal process noise (default I); N (p, p) : measurement noise (default I)
    omega_rps : frequency grid [rad/s] (ignored when ``bounds`` gives one)
    bounds : bounds on K(s)G(s) and the recovery error; the largest ν meeting them is chosen
    accept : optional further test of a stable sweep point, ``accept(K, L)`` returning
        (passed, reason in words, details dict), e.g. stability margins of the compensator
        closed around the physical plant (``flightval.requirements.margins``); a point is
        chosen only if
        it meets ``bounds`` and passes ``accept``. The details are kept in ``LTRPoint.details``.
    """
    a, b, c, d = _mats(A, B, C, D)
    n, p = a.shape[0], c.shape[0]
    k = np.atleast_2d(np.asarray(K, float))
    m0 = np.eye(n) if M0 is None else np.asarray(M0, float)
    nn = np.eye(p) if N is None else np.asarray(N, float)
    nus = [float(v) for v in nus]
    if not nus or min(nus) <= 0:
        raise InputError(f"ltr_input: nus must be positive values, got {nus}")
    w = _grid(omega_rps, bounds)
    gains, loops = [], []
    for nu in nus:
        ell = kalman(a, c, np.eye(n), nu**2 * m0 + b @ b.T, nu**2 * nn).L
        gains.append((k, ell))
        loops.append(loop_at_input(a, b, c, d, k, ell))
    target = LinearSystem(a, b, k, np.zeros((k.shape[0], b.shape[1])))

    return _finish("input", w, target, loops, nus, gains, bounds, a, b, c, d, accept)


def ltr_output(
    A, B, C, L, rhos, *, Q0=None, D=None, omega_rps=None, bounds: LoopBounds | None = None
) -> LTRSweep:
    """Recovery at the plant output: sweep ρ for a given target filter gain L.

    LQR with Q = ρ² Q0 + Cᵀ C (Q0 default I), R = ρ² I; as ρ → 0, G(s)K(s) → C Φ L.
    """
    a, b, c, d = _mats(A, B, C, D)
    n, m = a.shape[0], b.shape[1]
    ell = np.atleast_2d(np.asarray(L, float))
    q0 = np.eye(n) if Q0 is None else np.asarray(Q0, float)
    rhos = [float(v) for v in rhos]
    if not rhos or min(rhos) <= 0:
        raise InputError(f"ltr_output: rhos must be positive values, got {rhos}")
    w = _grid(omega_rps, bounds)
    gains, loops = [], []
    for rho in rhos:
        k = lqr(a, b, rho**2 * q0 + c.T @ c, rho**2 * np.eye(m)).K
        gains.append((k, ell))
        loops.append(loop_at_output(a, b, c, d, k, ell))
    target = LinearSystem(a, ell, c, np.zeros((c.shape[0], ell.shape[1])))

    return _finish("output", w, target, loops, rhos, gains, bounds, a, b, c, d)


def design_ltr(
    plant,
    side: str,
    parameters,
    *,
    K=None,
    L=None,
    Q=None,
    R=None,
    M0=None,
    N=None,
    Q0=None,
    omega_rps=None,
    bounds: LoopBounds | None = None,
    name: str = "lqg-ltr",
):
    """LQG/LTR on a ``DesignPlant``, returning a ``Design`` at the chosen parameter.

    side='input': K given, or from ``lqr(A, B, Q, R)``; sweep ν = ``parameters``.
    side='output': L given, or from ``kalman(A, C, I, Q, R)``; sweep ρ = ``parameters``.

    Raises
    ------
    InputError : unknown side or missing weights
    CheckFailed : no parameter value is stable and meets the bounds
    """
    from flightval.design.compensator import (
        design_closed_loop,
        observer_controller,
        observer_feedback,
    )
    from flightval.design.result import Design
    from flightval.errors import CheckFailed

    a, b, c, d = plant.A, plant.B, plant.C, plant.D
    if side == "input":
        if K is None:
            if Q is None or R is None:
                raise InputError("design_ltr(side='input'): give K, or Q and R for the LQR")
            K = lqr(a, b, Q, R).K
        sweep = ltr_input(
            a, b, c, K, parameters, M0=M0, N=N, D=d, omega_rps=omega_rps, bounds=bounds
        )
    elif side == "output":
        if L is None:
            if Q is None or R is None:
                raise InputError("design_ltr(side='output'): give L, or Q and R for the filter")
            L = kalman(a, c, np.eye(a.shape[0]), Q, R).L
        sweep = ltr_output(a, b, c, L, parameters, Q0=Q0, D=d, omega_rps=omega_rps, bounds=bounds)
    else:
        raise InputError(f"design_ltr: side {side!r}; allowed: input, output")
    if sweep.best is None:
        raise CheckFailed(
            f"{name}: no recovery parameter meets the bounds; " + "; ".join(sweep.notes),
            to_jsonable(sweep),
        )
    k, ell = sweep.best.K, sweep.best.L
    return Design(
        name=name,
        method=f"lqg-ltr-{side}",
        plant=plant,
        gains={"K": k, "L": ell},
        controller=observer_controller(plant, k, ell, name=name),
        closed_loop=design_closed_loop(plant, observer_feedback(plant, k, ell)),
        parameters={"side": side, "parameters": list(map(float, parameters))},
        choice={
            "how": "largest parameter that is stable and meets the bounds",
            "parameter": sweep.best.parameter,
            "sweep": to_jsonable(sweep),
        },
        notes=sweep.notes,
    )
