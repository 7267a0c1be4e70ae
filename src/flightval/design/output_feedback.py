"""LQ output feedback with a chosen gain structure (docs/architecture.md, "LQ output feedback").

u = -K y, y = C x, A_c = A - B K C. Regulator index J = ½ E∫(xᵀQx + uᵀRu)dt over initial states
with covariance X gives J = ½ tr(P X) with the necessary conditions (Stevens & Lewis, *Aircraft
Control and Simulation*, sec. 5.4; Levine & Athans, IEEE TAC 15, 1970)::

    0 = A_cᵀ P + P A_c + Cᵀ Kᵀ R K C + Q
    0 = A_c S + S A_cᵀ + X
    K = R^-1 Bᵀ P S Cᵀ (C S Cᵀ)^-1,    i.e.  ∂J/∂K = R K C S Cᵀ - Bᵀ P S Cᵀ = 0.

Time weighting t^k on xᵀQx: ∫ t^k e^{A_cᵀt} Q e^{A_c t} dt = k! P_k with A_cᵀP_0 + P_0A_c + Q = 0,
A_cᵀP_i + P_iA_c + P_{i-1} = 0. Servo (tracker) form: with a step reference r through Br the
deviations from the steady state x̄ = -A_c^-1 Br r obey x̃' = A_c x̃, x̃(0) = -x̄, so X = x̄x̄ᵀ
(depends on K; its derivative is included in the exact gradient). Solved by BFGS on the free
entries with exact gradients and a backtracking line search that only accepts stabilising gains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize

from flightval.errors import CheckFailed, InputError
from flightval.serialize import json_field, to_jsonable

__all__ = [
    "OutputFeedbackResult",
    "design_output_feedback",
    "lq_output_feedback",
    "necessary_conditions",
    "of_cost",
]


@dataclass(frozen=True)
class OutputFeedbackResult:
    """Solution of the LQ output-feedback problem.

    Attributes
    ----------
    K : gain (m, p), u = -K y
    J : cost at K; J0 : cost at the starting gain
    K0 : the starting gain
    poles : eig(A - BKC) [1/s]
    grad_norm : Frobenius norm of ∂J/∂K over the free entries at K
    iterations : BFGS iterations; converged : whether the gradient tolerance was met
    free : mask of the entries that were optimised (others fixed at K0's values)
    P, S : the Lyapunov solutions at K
    """

    K: np.ndarray
    J: float
    J0: float
    K0: np.ndarray
    poles: np.ndarray
    grad_norm: float
    iterations: int
    converged: bool
    free: np.ndarray
    P: np.ndarray = field(metadata=json_field(skip=True).metadata)
    S: np.ndarray = field(metadata=json_field(skip=True).metadata)

    def __post_init__(self) -> None:
        # eigenvalues stored complex (eigvals gives a real array when every pole is real),
        # so the JSON form is always {"real": [...], "imag": [...]}
        object.__setattr__(self, "poles", np.asarray(self.poles, complex))


def _lyap(acl, rhs):
    """Solve acl X + X aclᵀ + rhs = 0."""
    return scipy.linalg.solve_continuous_lyapunov(acl, -rhs)


@dataclass(frozen=True)
class _Problem:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    X: np.ndarray
    Br: np.ndarray | None
    r: np.ndarray | None
    k_time: int

    def evaluate(self, K, grad: bool = True):
        """(J, ∂J/∂K, P_total, S) or (inf, None, None, None) when A_c is not stable."""
        a, b, c, q, rr = self.A, self.B, self.C, self.Q, self.R
        acl = a - b @ K @ c
        ev = np.linalg.eigvals(acl)
        if np.max(ev.real) >= -1e-9:
            return math.inf, None, None, None
        xbar = None
        x0 = self.X
        if self.Br is not None:
            xbar = -np.linalg.solve(acl, self.Br @ self.r)
            x0 = x0 + np.outer(xbar, xbar)
        kc = K @ c
        pu = _lyap(acl.T, kc.T @ rr @ kc)
        ps = [_lyap(acl.T, q)]
        for _ in range(self.k_time):
            ps.append(_lyap(acl.T, ps[-1]))
        fact = math.factorial(self.k_time)
        ptot = pu + fact * ps[-1]
        ptot = 0.5 * (ptot + ptot.T)
        j = 0.5 * float(np.trace(ptot @ x0))
        if not grad:
            return j, None, ptot, None
        ts = [_lyap(acl, x0)]
        for _ in range(self.k_time):
            ts.append(_lyap(acl, ts[-1]))
        s = ts[0]
        g = rr @ kc @ s @ c.T - b.T @ pu @ s @ c.T
        # pair P_j with T_j where T_k = S, T_{j} solves A_c T_j + T_j A_cᵀ + T_{j+1} = 0
        for jdx in range(self.k_time + 1):
            g -= fact * b.T @ ps[jdx] @ ts[self.k_time - jdx] @ c.T
        if xbar is not None:
            g += b.T @ np.linalg.solve(acl.T, ptot @ np.outer(xbar, xbar)) @ c.T
        return j, g, ptot, s


def of_cost(A, B, C, K, Q, R, X=None, *, Br=None, r=None, time_weight: int = 0):
    """Cost J and gradient ∂J/∂K of u = -K y; (inf, None) when A - BKC is not stable."""
    prob = _make(A, B, C, Q, R, X, Br, r, time_weight)
    j, g, _, _ = prob.evaluate(np.asarray(K, float).reshape(prob.B.shape[1], prob.C.shape[0]))
    return j, g


def necessary_conditions(A, B, C, K, Q, R, X) -> dict[str, float]:
    """Relative residuals of the three necessary conditions (regulator form, no time weight)."""
    a, b, c = (np.asarray(M, float) for M in (A, B, C))
    k = np.asarray(K, float)
    q, rr, x = (np.atleast_2d(np.asarray(M, float)) for M in (Q, R, X))
    acl = a - b @ k @ c
    kc = k @ c
    p = _lyap(acl.T, kc.T @ rr @ kc + q)
    s = _lyap(acl, x)
    r1 = acl.T @ p + p @ acl + kc.T @ rr @ kc + q
    r2 = acl @ s + s @ acl.T + x
    kopt = np.linalg.solve(rr, b.T @ p @ s @ c.T) @ np.linalg.inv(c @ s @ c.T)
    return {
        "lyapunov_P": float(np.linalg.norm(r1) / max(1.0, float(np.linalg.norm(q)))),
        "lyapunov_S": float(np.linalg.norm(r2) / max(1.0, float(np.linalg.norm(x)))),
        "gain": float(np.linalg.norm(k - kopt) / max(1.0, float(np.linalg.norm(k)))),
    }


def _make(A, B, C, Q, R, X, Br, r, k_time) -> _Problem:
    a = np.atleast_2d(np.asarray(A, float))
    n = a.shape[0]
    b = np.asarray(B, float).reshape(n, -1)
    c = np.asarray(C, float).reshape(-1, n)
    q = np.atleast_2d(np.asarray(Q, float))
    rr = np.atleast_2d(np.asarray(R, float))
    if q.shape != (n, n) or rr.shape != (b.shape[1],) * 2:
        raise InputError(f"output feedback: Q must be {n}x{n}, R {b.shape[1]}x{b.shape[1]}")
    if np.min(np.linalg.eigvalsh(0.5 * (rr + rr.T))) <= 0:
        raise InputError("output feedback: R must be positive definite")
    if Br is None:
        x = np.eye(n) if X is None else np.atleast_2d(np.asarray(X, float))
        brr, rv = None, None
    else:
        x = np.zeros((n, n)) if X is None else np.atleast_2d(np.asarray(X, float))
        brr = np.asarray(Br, float).reshape(n, -1)
        rv = np.ones(brr.shape[1]) if r is None else np.asarray(r, float).ravel()
    if int(k_time) < 0:
        raise InputError(f"output feedback: time_weight must be an integer >= 0, got {k_time}")
    return _Problem(a, b, c, 0.5 * (q + q.T), 0.5 * (rr + rr.T), x, brr, rv, int(k_time))


def _stabilising_start(prob: _Problem, K0, free) -> np.ndarray:
    """A stabilising start: K0 (or 0) first, then minimise the spectral abscissa over free K."""
    m, p = prob.B.shape[1], prob.C.shape[0]
    k0 = np.zeros((m, p)) if K0 is None else np.asarray(K0, float).reshape(m, p)

    def abscissa(v):
        k = k0.copy()
        k[free] = v
        return float(np.max(np.linalg.eigvals(prob.A - prob.B @ k @ prob.C).real))

    if abscissa(k0[free]) < -1e-6:
        return k0
    best = scipy.optimize.minimize(
        abscissa,
        k0[free],
        method="Nelder-Mead",
        options={"maxiter": 4000, "xatol": 1e-8, "fatol": 1e-10},
    )
    if best.fun < -1e-6:
        k = k0.copy()
        k[free] = best.x
        return k
    ev = np.linalg.eigvals(prob.A - prob.B @ k0 @ prob.C)
    raise CheckFailed(
        "output feedback: no stabilising start; A - BKC keeps an eigenvalue at real part "
        f"{best.fun:.4g} >= 0 over the free gains (eig at K0: "
        + ", ".join(f"{v.real:.3g}{v.imag:+.3g}j" for v in ev)
        + "); free more gains, change the outputs, or give a stabilising K0"
    )


#: A stalled line search or the last iteration accepts a gradient up to this multiple of gtol.
STALL_FACTOR = 100.0


def lq_output_feedback(
    A,
    B,
    C,
    Q,
    R,
    X=None,
    *,
    K0=None,
    fixed=None,
    Br=None,
    r=None,
    time_weight: int = 0,
    gtol: float = 1e-7,
    max_iter: int = 500,
) -> OutputFeedbackResult:
    """Minimise J over the free entries of K in u = -K y.

    Parameters
    ----------
    A (n, n), B (n, m), C (p, n) : plant with y = C x (no feedthrough)
    Q (n, n) >= 0, R (m, m) > 0 : weights; X (n, n) : initial-state covariance (default I;
        default 0 in tracker form)
    K0 (m, p) : starting gain (must stabilise, else a stabilising one is searched for)
    fixed (m, p) bool : entries kept at their K0 value (e.g. zeros of a structure)
    Br (n, q), r (q,) : tracker form, step reference r through Br
    time_weight : k in t^k xᵀQx
    gtol : tolerance on the free-entry gradient norm relative to max(1, |J|); when the line
        search stalls at machine precision or ``max_iter`` is reached, up to
        ``STALL_FACTOR * gtol`` is accepted

    Raises
    ------
    CheckFailed : no stabilising gain with this structure was found
    """
    prob = _make(A, B, C, Q, R, X, Br, r, time_weight)
    m, p = prob.B.shape[1], prob.C.shape[0]
    fixed_mask = np.zeros((m, p), bool) if fixed is None else np.asarray(fixed, bool)
    if fixed_mask.shape != (m, p):
        raise InputError(f"output feedback: fixed mask must be {m}x{p}, got {fixed_mask.shape}")
    if K0 is not None and np.shape(K0) != (m, p):
        raise InputError(f"output feedback: K0 must be {m}x{p}, got {np.shape(K0)}")
    free = ~fixed_mask
    k_start = _stabilising_start(prob, K0, free)
    j0, g, _, _ = prob.evaluate(k_start)
    k = k_start.copy()
    j = j0
    x = k[free]
    gv = g[free]
    hinv = np.eye(x.size)
    it = 0
    converged = False
    for it in range(1, max_iter + 1):  # noqa: B007
        if np.linalg.norm(gv) <= gtol * max(1.0, abs(j)):
            converged = True
            break
        d = -hinv @ gv
        if d @ gv >= 0:
            hinv = np.eye(x.size)
            d = -gv
        step = 1.0
        while True:
            kt = k.copy()
            kt[free] = x + step * d
            jt, gt, _, _ = prob.evaluate(kt)
            if np.isfinite(jt) and jt <= j + 1e-4 * step * (d @ gv):
                break
            step *= 0.5
            if step < 1e-14:
                break
        if step < 1e-14:
            # No descent left at machine precision: accept a gradient within STALL_FACTOR of
            # the tolerance as converged (J cannot be lowered further in floating point).
            converged = bool(np.linalg.norm(gv) <= STALL_FACTOR * gtol * max(1.0, abs(j)))
            break
        if j - jt <= 1e-14 * abs(j) and np.linalg.norm(gt[free]) <= (
            STALL_FACTOR * gtol * max(1.0, abs(jt))
        ):
            # At the optimum in floating point: J no longer decreases and the gradient is
            # within STALL_FACTOR of the tolerance (as for a stalled line search).
            k, j, gv = kt, jt, gt[free]
            converged = True
            break
        s_vec = step * d
        y_vec = gt[free] - gv
        sy = s_vec @ y_vec
        if sy > 1e-16:
            rho = 1.0 / sy
            ident = np.eye(x.size)
            hinv = (ident - rho * np.outer(s_vec, y_vec)) @ hinv @ (
                ident - rho * np.outer(y_vec, s_vec)
            ) + rho * np.outer(s_vec, s_vec)
        x = x + s_vec
        k, j, gv = kt, jt, gt[free]
    else:
        converged = bool(np.linalg.norm(gv) <= STALL_FACTOR * gtol * max(1.0, abs(j)))
    _, gfull, ptot, s = prob.evaluate(k)
    return OutputFeedbackResult(
        K=k,
        J=float(j),
        J0=float(j0),
        K0=k_start,
        poles=np.linalg.eigvals(prob.A - prob.B @ k @ prob.C),
        grad_norm=float(np.linalg.norm(gfull[free])),
        iterations=it,
        converged=converged,
        free=free,
        P=ptot,
        S=s,
    )


def design_output_feedback(
    plant,
    Q,
    R,
    X=None,
    *,
    K0=None,
    fixed=None,
    step=None,
    time_weight: int = 0,
    name: str = "lq-output-feedback",
):
    """LQ output feedback u = -K y on a ``DesignPlant``, returning a ``Design``.

    ``step`` (one value per plant reference, convention units) selects the tracker form with
    the step reference through the plant's Br; otherwise the regulator form with covariance X.
    """
    from flightval.design.compensator import (
        design_closed_loop,
        static_controller,
        static_feedback,
    )
    from flightval.design.result import Design

    br = None if step is None else plant.Br
    res = lq_output_feedback(
        plant.A,
        plant.B,
        plant.C,
        Q,
        R,
        X,
        K0=K0,
        fixed=fixed,
        Br=br,
        r=step,
        time_weight=time_weight,
    )
    if not res.converged:
        raise CheckFailed(
            f"{name}: iteration did not converge (gradient norm {res.grad_norm:.3g})",
            to_jsonable(res),
        )
    return Design(
        name=name,
        method="lq-output-feedback",
        plant=plant,
        gains={"K": res.K},
        controller=static_controller(plant, res.K, name=name),
        closed_loop=design_closed_loop(plant, static_feedback(plant, res.K)),
        parameters={
            "Q": np.asarray(Q),
            "R": np.asarray(R),
            "time_weight": time_weight,
            "step": None if step is None else np.asarray(step, float),
        },
        choice={"how": "exact-gradient BFGS from a stabilising start", **to_jsonable(res)},
    )
