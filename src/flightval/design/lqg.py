"""LQG: LQR gain plus Kalman filter, compensator K(s) and the separation check
(docs/architecture.md, "LQG").

Controller as run (:func:`lqg_controller`, u = K_c(s) y = -K(s) y) with the negative-feedback
factor K(s) = K (sI - (A - BK - LC + LDK))^-1 L (:func:`lqg_compensator`); closed loops go through
:func:`flightval.lti.close_loop`. Closed-loop eigenvalues
= eig(A - BK) ∪ eig(A - LC) (separation principle; Anderson & Moore, *Optimal Control*, 1990).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from flightval.design.compensator import (
    design_closed_loop,
    observer_controller,
    observer_feedback,
)
from flightval.design.lqr import lqr
from flightval.design.observer import kalman
from flightval.design.plant import DesignPlant
from flightval.design.result import Design
from flightval.lti import LinearSystem, close_loop, loop_transfer
from flightval.serialize import json_field

__all__ = [
    "LQGResult",
    "design_lqg",
    "lqg",
    "lqg_closed_loop_system",
    "lqg_compensator",
    "lqg_controller",
    "match_eigenvalues",
    "separation_error",
]


def _matrices(A, B, C, D=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    a = np.atleast_2d(np.asarray(A, float))
    b = np.asarray(B, float).reshape(a.shape[0], -1)
    c = np.asarray(C, float).reshape(-1, a.shape[0])
    d = np.zeros((c.shape[0], b.shape[1])) if D is None else np.asarray(D, float)
    return a, b, c, d


def lqg_controller(A, B, C, K, L, D=None) -> LinearSystem:
    """The observer-based controller as it runs, ``u = K_c(s) y`` (positive sum, ``C_k = -K``).

    x̂' = (A - BK - LC + LDK) x̂ + L y,  u = -K x̂; inputs ``y0..`` and outputs ``u0..`` named
    like those of ``LinearSystem(A, B, C, D)``, so :func:`flightval.lti.close_loop` closes it.
    """
    a, b, c, d = _matrices(A, B, C, D)
    k, ell = np.atleast_2d(np.asarray(K, float)), np.atleast_2d(np.asarray(L, float))
    ak = a - b @ k - ell @ c + ell @ d @ k
    plant = LinearSystem(a, b, c, d)
    return LinearSystem(
        ak,
        ell,
        -k,
        np.zeros((k.shape[0], ell.shape[1])),
        tuple(f"x{i}_hat" for i in range(a.shape[0])),
        plant.outputs,
        plant.inputs,
    )


def lqg_compensator(A, B, C, K, L, D=None) -> LinearSystem:
    """K(s) = K (sI - (A - BK - LC + LDK))^-1 L, the negative-feedback factor (u = -K(s) y).

    This is the loop-analysis form of :func:`lqg_controller`, as
    :func:`flightval.lti.loop_transfer` returns it (``L_in = K(s) G(s)``).
    """
    plant = LinearSystem(*_matrices(A, B, C, D))
    neg_k, _ = loop_transfer(plant, lqg_controller(A, B, C, K, L, D), "input")
    return neg_k


def lqg_closed_loop_system(A, B, C, K, L, D=None) -> LinearSystem:
    """Plant ``(A, B, C, D)`` closed by :func:`lqg_controller` (:func:`flightval.lti.close_loop`),
    states [x; x̂]."""
    return close_loop(LinearSystem(*_matrices(A, B, C, D)), lqg_controller(A, B, C, K, L, D))


def match_eigenvalues(x, y) -> float:
    """Largest distance between two eigenvalue sets under the best one-to-one matching."""
    x = np.asarray(x, complex).ravel()
    y = np.asarray(y, complex).ravel()
    if x.size != y.size:
        return float("inf")
    cost = np.abs(x[:, None] - y[None, :])
    r, c = scipy.optimize.linear_sum_assignment(cost)
    return float(cost[r, c].max()) if x.size else 0.0


def separation_error(A, B, C, K, L) -> float:
    """Relative distance between eig(closed loop) and eig(A - BK) ∪ eig(A - LC)."""
    a = np.atleast_2d(np.asarray(A, float))
    b = np.asarray(B, float).reshape(a.shape[0], -1)
    c = np.asarray(C, float).reshape(-1, a.shape[0])
    k, ell = np.atleast_2d(K), np.atleast_2d(L)
    cl = lqg_closed_loop_system(a, b, c, k, ell).poles
    sep = np.concatenate([np.linalg.eigvals(a - b @ k), np.linalg.eigvals(a - ell @ c)])
    return match_eigenvalues(cl, sep) / max(1.0, float(np.abs(sep).max()))


@dataclass(frozen=True)
class LQGResult:
    """LQG gains and compensator (u = -K(s) y) with the separation check."""

    K: np.ndarray
    L: np.ndarray
    compensator: LinearSystem = field(metadata=json_field(skip=True).metadata)
    closed_loop_A: np.ndarray = field(metadata=json_field(skip=True).metadata)
    regulator_poles: np.ndarray = field(metadata=json_field(skip=True).metadata)
    observer_poles: np.ndarray = field(metadata=json_field(skip=True).metadata)
    separation_error: float

    __json_extra__ = ("poles",)

    @property
    def poles(self) -> np.ndarray:
        """Closed-loop eigenvalues [1/s], complex (also when every one is real)."""
        return np.linalg.eigvals(self.closed_loop_A).astype(complex)


def lqg(A, B, C, Q, R, G, Qn, Rn) -> LQGResult:
    """LQR (Q, R) and Kalman filter (G, Qn, Rn) on one plant, with compensator and checks."""
    reg = lqr(A, B, Q, R)
    kf = kalman(A, C, G, Qn, Rn)
    return lqg_from_gains(A, B, C, reg.K, kf.L)


def lqg_from_gains(A, B, C, K, L) -> LQGResult:
    a = np.atleast_2d(np.asarray(A, float))
    b = np.asarray(B, float).reshape(a.shape[0], -1)
    c = np.asarray(C, float).reshape(-1, a.shape[0])
    k, ell = np.atleast_2d(K), np.atleast_2d(L)
    return LQGResult(
        K=k,
        L=ell,
        compensator=lqg_compensator(a, b, c, k, ell),
        closed_loop_A=lqg_closed_loop_system(a, b, c, k, ell).A,
        regulator_poles=np.linalg.eigvals(a - b @ k),
        observer_poles=np.linalg.eigvals(a - ell @ c),
        separation_error=separation_error(a, b, c, k, ell),
    )


def design_lqg(plant: DesignPlant, Q, R, Qn, Rn, G=None, name: str = "lqg") -> Design:
    """LQG on a design plant; G defaults to the plant's noise input matrix."""
    g = plant.G if G is None else np.asarray(G, float)
    res = lqg(plant.A, plant.B, plant.C, Q, R, g, Qn, Rn)
    return Design(
        name=name,
        method="lqg",
        plant=plant,
        gains={"K": res.K, "L": res.L},
        controller=observer_controller(plant, res.K, res.L, name=name),
        closed_loop=design_closed_loop(plant, observer_feedback(plant, res.K, res.L)),
        parameters={
            "Q": np.asarray(Q),
            "R": np.asarray(R),
            "Qn": np.asarray(Qn),
            "Rn": np.asarray(Rn),
        },
        choice={"separation_error": res.separation_error},
    )
