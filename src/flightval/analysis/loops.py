"""Loop quantities of a plant G and compensator K at the plant output and input.

Negative feedback u = -K y. At the output: L = GK, return difference I + L, sensitivity
S = (I + L)^-1, complementary sensitivity T = L (I + L)^-1, S + T = I. At the input the same with
L = KG (docs/architecture.md, "Multivariable frequency analysis"; Doyle & Stein 1981).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.analysis.sigma import SigmaResponse, as_state_space_data, freqresp, singular_values
from flightval.errors import InputError
from flightval.serialize import to_jsonable as to_plain

__all__ = ["LoopQuantities", "LoopSystems", "loop_quantities", "loop_systems"]

_POINTS = ("output", "input")


@dataclass(frozen=True)
class LoopQuantities:
    """Frequency responses of the loop broken at one point.

    Attributes
    ----------
    at : {"output", "input"}
    omega_rps : ndarray (n,)
        Frequencies [rad/s].
    L, return_difference, S, T : ndarray complex (n, k, k)
        Loop gain (GK at the output, KG at the input), I + L, (I + L)^-1 and L (I + L)^-1.
    """

    at: str
    omega_rps: np.ndarray
    L: np.ndarray
    return_difference: np.ndarray
    S: np.ndarray
    T: np.ndarray

    def sigma(self, which: str) -> SigmaResponse:
        """Singular values of ``"L"``, ``"return_difference"``, ``"S"`` or ``"T"``."""
        if which not in ("L", "return_difference", "S", "T"):
            raise InputError(f"loop quantity {which!r}; allowed: L, return_difference, S, T")
        return SigmaResponse(self.omega_rps, singular_values(getattr(self, which)))

    @property
    def identity_error(self) -> float:
        """max_ω ‖S + T - I‖_2: should be at rounding level."""
        eye = np.eye(self.S.shape[1])
        return float(singular_values(self.S + self.T - eye)[:, 0].max())

    def to_dict(self) -> dict:
        """Kept: singular-value curves instead of the complex responses (tests call it)."""
        out: dict[str, Any] = {"at": self.at, "omega_rps": self.omega_rps.tolist()}
        for key in ("L", "return_difference", "S", "T"):
            sv = singular_values(getattr(self, key))
            out[f"sigma_max_{key}"] = sv[:, 0].tolist()
            out[f"sigma_min_{key}"] = sv[:, -1].tolist()
        out["identity_error"] = self.identity_error
        return to_plain(out)


def _check_point(at: str) -> None:
    if at not in _POINTS:
        raise InputError(f"loop point at={at!r}; allowed: 'output', 'input'")


def _loop_response(G: Any, K: Any, w: np.ndarray, at: str) -> np.ndarray:
    g = G if isinstance(G, np.ndarray) and G.ndim == 3 else freqresp(G, w)
    k = K if isinstance(K, np.ndarray) and K.ndim == 3 else freqresp(K, w)
    if g.shape[0] != w.size or k.shape[0] != w.size:
        raise InputError("loop: precomputed responses must have one matrix per frequency")
    if g.shape[2] != k.shape[1] or k.shape[2] != g.shape[1]:
        raise InputError(
            f"loop: G is {g.shape[1]}x{g.shape[2]} and K is {k.shape[1]}x{k.shape[2]}; "
            "need G p x m and K m x p"
        )
    return g @ k if at == "output" else k @ g


def loop_quantities(G: Any, K: Any, omega_rps: Any, at: str = "output") -> LoopQuantities:
    """L, I + L, S and T over a frequency grid.

    Parameters
    ----------
    G, K : systems (control.StateSpace / TransferFunction / (A, B, C, D)) or precomputed complex
        responses of shape (n, p, m) and (n, m, p). K may be a constant gain matrix (m, p).
    omega_rps : array_like (n,)
        Frequencies [rad/s].
    at : {"output", "input"}
        Where the loop is broken: plant output (L = GK) or plant input (L = KG).
    """
    _check_point(at)
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    if isinstance(K, np.ndarray) and K.ndim == 2:
        K = np.broadcast_to(K.astype(complex), (w.size, *K.shape))
    loop = _loop_response(G, K, w, at)
    eye = np.eye(loop.shape[1])
    rd = eye + loop
    s = np.linalg.inv(rd)
    t = loop @ s
    return LoopQuantities(at, w, loop, rd, s, t)


@dataclass(frozen=True)
class LoopSystems:
    """State-space realisations of L, S and T at one loop point (for H∞ peaks and margins)."""

    at: str
    L: Any
    S: Any
    T: Any


def loop_systems(G: Any, K: Any, at: str = "output") -> LoopSystems:
    """control.StateSpace L, S = (I + L)^-1 and T = L (I + L)^-1 (negative feedback)."""
    import control

    _check_point(at)
    g = as_state_space_data(G)
    if isinstance(K, np.ndarray):
        kk = np.atleast_2d(K.astype(float))
        k = as_state_space_data((np.zeros((0, 0)), np.zeros((0, kk.shape[1])),
                                 np.zeros((kk.shape[0], 0)), kk))  # fmt: skip
    else:
        k = as_state_space_data(K)
    gs = control.ss(g.A, g.B, g.C, g.D)
    ks = control.ss(k.A, k.B, k.C, k.D)
    if gs.ninputs != ks.noutputs or gs.noutputs != ks.ninputs:
        raise InputError(
            f"loop: G is {gs.noutputs}x{gs.ninputs} and K is {ks.noutputs}x{ks.ninputs}; "
            "need G p x m and K m x p"
        )
    loop = gs * ks if at == "output" else ks * gs
    eye = control.ss([], [], [], np.eye(loop.noutputs))
    s = control.feedback(eye, loop)
    t = control.feedback(loop, eye)
    return LoopSystems(at, loop, s, t)
