"""Dryden shaping filters: the w (v) filter in canonical form and the combined 8-state filter.

Part of :mod:`flightval.turbulence` (which re-exports every name); the filters and the spectrum
convention are those of its docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flightval.conventions import WIND_NAMES
from flightval.errors import InputError
from flightval.turbulence.parameters import DrydenParameters

#: White-noise intensity of the shaping filters (see the package docstring).
NOISE_INTENSITY: float = 0.5


def vertical_filter_ccf(
    sigma_fps: float, length_ft: float, vt_fps: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The w (or v) Dryden shaping filter in controllable canonical form.

    x' = [[0, 1], [-1/tau^2, -2/tau]] x + [0, 1]^T n,  w = [b0, b1] x,
    b0 = sigma sqrt(2 tau) / tau^2, b1 = sigma sqrt(2 tau) sqrt(3) / tau, tau = L / V [s];
    the filter of the spectrum 2 tau sigma^2 (1 + 3 tau^2 w^2) / (1 + tau^2 w^2)^2
    (docs/architecture.md).
    """
    tau = length_ft / vt_fps
    gain = sigma_fps * math.sqrt(2.0 * tau)
    A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[gain / tau**2, gain * math.sqrt(3.0) / tau]])
    return A, B, C


@dataclass(frozen=True, eq=False)
class DrydenFilter:
    """Combined 8-state shaping filter of the six gust channels at one airspeed.

    States: u (1), v (2, canonical form), w (2), p (1), q (1), r (1). Inputs: four independent
    white noises of intensity ``NOISE_INTENSITY`` (u, v, w, p). Outputs in ``WIND_NAMES`` order:
    u_w, v_w, w_w [ft/s], p_w, q_w, r_w [rad/s].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    vt_fps: float
    params: DrydenParameters
    names: tuple[str, ...] = WIND_NAMES
    #: state blocks in dependency order (u, v, w, p, q <- w, r <- v)
    blocks: tuple[tuple[int, ...], ...] = ((0,), (1, 2), (3, 4), (5,), (6,), (7,))

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def transfer(self, omega_rps: np.ndarray) -> np.ndarray:
        """Frequency responses H(j omega), shape (6, 4, len(omega))."""
        w = np.atleast_1d(np.asarray(omega_rps, dtype=float))
        n = self.n_states
        out = np.empty((self.C.shape[0], self.B.shape[1], w.size), dtype=complex)
        for k, wk in enumerate(w):
            out[:, :, k] = self.C @ np.linalg.solve(1j * wk * np.eye(n) - self.A, self.B)
        return out

    def psd_one_sided_per_hz(self, f_hz: np.ndarray) -> np.ndarray:
        """Analytic one-sided PSD per Hz of each output [unit^2/Hz], shape (6, len(f))."""
        h = self.transfer(2.0 * np.pi * np.asarray(f_hz, dtype=float))
        # One-sided per Hz = 2 x two-sided per Hz = 2 * q * |H|^2 with q = 1/2.
        return 2.0 * NOISE_INTENSITY * np.sum(np.abs(h) ** 2, axis=1)

    def state_covariance(self) -> np.ndarray:
        """Stationary state covariance: A P + P A^T + q B B^T = 0."""
        q = NOISE_INTENSITY * self.B @ self.B.T
        return scipy.linalg.solve_continuous_lyapunov(self.A, -q)

    def output_covariance(self) -> np.ndarray:
        """Stationary covariance of the six gust outputs."""
        return self.C @ self.state_covariance() @ self.C.T

    def discretize(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact discretisation: (A_d = expm(A T), Q_d) by Van Loan's method.

        x[k+1] = A_d x[k] + e[k], e ~ N(0, Q_d), Q_d = int_0^T e^{A s} q B B^T e^{A^T s} ds.
        """
        n = self.n_states
        m = np.zeros((2 * n, 2 * n))
        m[:n, :n] = -self.A
        m[:n, n:] = NOISE_INTENSITY * self.B @ self.B.T
        m[n:, n:] = self.A.T
        e = scipy.linalg.expm(m * dt_s)
        ad = e[n:, n:].T
        qd = ad @ e[:n, n:]
        return ad, 0.5 * (qd + qd.T)


def dryden_filter(params: DrydenParameters, vt_fps: float) -> DrydenFilter:
    """Build the combined shaping filter (package docstring) for an airspeed [ft/s]."""
    V = float(vt_fps)
    if not V > 0:
        raise InputError(f"turbulence airspeed {vt_fps!r}: allowed a value > 0 ft/s")
    b = params.wingspan_ft
    A = np.zeros((8, 8))
    B = np.zeros((8, 4))
    C = np.zeros((6, 8))
    # u: first order, H = sigma 2 sqrt(tau) / (1 + tau s)
    if params.L_u_ft > 0:
        tau = params.L_u_ft / V
        A[0, 0] = -1.0 / tau
        B[0, 0] = 1.0
        C[0, 0] = params.sigma_u_fps * 2.0 * math.sqrt(tau) / tau
    for row, (sig, L, i, k) in enumerate(
        ((params.sigma_v_fps, params.L_v_ft, 1, 1), (params.sigma_w_fps, params.L_w_ft, 3, 2)),
        start=1,
    ):
        if L > 0:
            a2, b2, c2 = vertical_filter_ccf(sig, L, V)
            A[i : i + 2, i : i + 2] = a2
            B[i : i + 2, k : k + 1] = b2
            C[row, i : i + 2] = c2[0]
    # p: first order with time constant 4b/(pi V)
    tau_p = 4.0 * b / (math.pi * V)
    A[5, 5] = -1.0 / tau_p
    B[5, 3] = 1.0
    if params.L_w_ft > 0:
        gain_p = (
            params.sigma_w_fps
            * math.sqrt(2.0 * math.pi)
            * math.sqrt(0.8 / V)
            * (math.pi / (4.0 * b)) ** (1.0 / 6.0)
            / params.L_w_ft ** (1.0 / 3.0)
        )
        C[3, 5] = gain_p / tau_p
    # q_w = -(1/V) dw/dt through 1/(1 + tau_q s); dw/dt = C_w (A_w x_w + B_w n_w)
    tau_q = 4.0 * b / (math.pi * V)
    cw, aw, bw = C[2, 3:5], A[3:5, 3:5], B[3:5, 2]
    A[6, 6] = -1.0 / tau_q
    A[6, 3:5] = -(cw @ aw) / (V * tau_q)
    B[6, 2] = -(cw @ bw) / (V * tau_q)
    C[4, 6] = 1.0
    # r_w = +(1/V) dv/dt through 1/(1 + tau_r s)
    tau_r = 3.0 * b / (math.pi * V)
    cv, av, bv = C[1, 1:3], A[1:3, 1:3], B[1:3, 1]
    A[7, 7] = -1.0 / tau_r
    A[7, 1:3] = (cv @ av) / (V * tau_r)
    B[7, 1] = (cv @ bv) / (V * tau_r)
    C[5, 7] = 1.0
    return DrydenFilter(A=A, B=B, C=C, vt_fps=V, params=params)


__all__ = ["NOISE_INTENSITY", "DrydenFilter", "dryden_filter", "vertical_filter_ccf"]
