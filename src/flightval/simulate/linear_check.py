"""Linear prediction of the gust response: steady-state RMS from a Lyapunov equation.

The sampled closed loop of the nonlinear run, linearised: plant (a chosen subset of states,
``Linearization`` matrices), first-order actuators, the gust held over each controller period
(all three discretised exactly, ZOH), the discretised controller, and the Dryden filter
(``flightval.turbulence``, exact discretisation) appended to the state. The stationary
covariance solves P = F P F^T + Q (discrete Lyapunov) in modal coordinates; modes on the unit
circle that the gust does not excite (e.g. the family of equilibria of a rate-command
integrator with fixed throttle) carry no variance and are reported.

Both connections are :func:`flightval.lti.close_loop` on discrete-time systems: the discrete
controller around the sampled plant (gust channels left as undriven inputs), then the Dryden
filter, driven by white noise, feeding those gust inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flightval.conventions import OUTPUT_NAMES, STATE_INDEX
from flightval.design.controller import LinearController
from flightval.errors import CheckFailed, InputError
from flightval.linearize import Linearization
from flightval.lti import LinearSystem, close_loop
from flightval.simulate.commands import Command
from flightval.simulate.config import SURFACES, SimConfig, discretize_controller
from flightval.turbulence import DrydenParameters, dryden_filter

LONGITUDINAL_CHECK_STATES: tuple[str, ...] = ("vt", "alpha", "theta", "q")
LONGITUDINAL_GUSTS: tuple[str, ...] = ("u_w", "w_w", "q_w")
LATERAL_CHECK_STATES: tuple[str, ...] = ("beta", "phi", "p", "r")
LATERAL_SIGNALS: frozenset[str] = frozenset(
    {"beta", "phi", "p", "r", "psi", "ny", "aileron", "rudder"}
)


@dataclass(frozen=True)
class LinearGustRms:
    """Predicted steady-state RMS of signals under Dryden gusts.

    Attributes
    ----------
    rms : {signal name: RMS} in the units of the conventions (alpha [rad], q [rad/s], nz [g])
    states, gust_channels : the linear model used
    marginal_modes : eigenvalues on the unit circle left out (not excited by the gust)
    """

    rms: dict[str, float]
    states: tuple[str, ...]
    gust_channels: tuple[str, ...]
    marginal_modes: tuple[complex, ...] = ()

    def to_dict(self) -> dict:
        return {
            "rms": dict(self.rms),
            "states": list(self.states),
            "gust_channels": list(self.gust_channels),
            "marginal_modes": [[float(np.real(m)), float(np.imag(m))] for m in self.marginal_modes],
        }


def _zoh(a: np.ndarray, b: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = scipy.linalg.expm(big * t)
    return e[:n, :n], e[:n, n:]


def stationary_covariance(
    f: np.ndarray, q: np.ndarray, tol: float = 1e-9
) -> tuple[np.ndarray, tuple[complex, ...]]:
    """Solve P = F P F^T + Q on the stable invariant subspace of F.

    An ordered real Schur form F = U T U^T puts the modes inside the unit circle first; the
    remaining (unit-circle) coordinates must receive no noise (then they stay at zero), and
    P = U1 P11 U1^T with P11 = T11 P11 T11^T + Q11 (orthogonal transformations: well
    conditioned even for repeated eigenvalues).

    Raises
    ------
    CheckFailed
        When a mode on or outside the unit circle is excited (no stationary covariance).
    """
    r2 = (1.0 - 1e-9) ** 2
    t, u, n1 = scipy.linalg.schur(f, output="real", sort=lambda re, im: re * re + im * im < r2)
    lam = np.linalg.eigvals(t[n1:, n1:]) if n1 < f.shape[0] else np.array([])
    qt = u.T @ q @ u
    scale = max(float(np.max(np.abs(np.diag(qt)))), 1e-300)
    if n1 < f.shape[0] and np.max(np.abs(qt[n1:, n1:])) > tol * scale:
        raise CheckFailed(
            "linear closed loop has excited modes on or outside the unit circle "
            f"(eigenvalues {np.round(lam, 6).tolist()}): no stationary gust covariance"
        )
    p11 = scipy.linalg.solve_discrete_lyapunov(t[:n1, :n1], qt[:n1, :n1])
    u1 = u[:, :n1]
    p = u1 @ p11 @ u1.T
    return 0.5 * (p + p.T), tuple(complex(x) for x in lam)


@dataclass(frozen=True)
class SampledLoop:
    """The sampled closed loop of a nonlinear run, linearised (module docstring).

    Attributes
    ----------
    loop : discrete closed loop at the controller period; inputs the controller's references
        (deviations from trim) then the gust channels; outputs ``outputs``
    outputs : measurements then the predicted signals (convention units)
    states : plant states kept
    gust_channels : gust inputs of the loop
    """

    loop: LinearSystem
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    gust_channels: tuple[str, ...]


def sampled_loop(
    lin: Linearization,
    controller: LinearController,
    cfg: SimConfig,
    *,
    states: tuple[str, ...] | None = None,
    gust_channels: tuple[str, ...] | None = None,
    signals: tuple[str, ...] = ("alpha", "q", "nz"),
) -> SampledLoop:
    """The run's closed loop, sampled and linear: plant + actuators (ZOH), discrete controller.

    Parameters
    ----------
    lin : linear model at the run's trim (``Linearization``; B per degree of surface)
    controller : the controller of the run (its measurements must be in ``states`` or be
        model outputs)
    cfg : the run's settings (controller period, discretisation, actuator bandwidth)
    states : plant states kept in the linear model (others held at trim); default the
        longitudinal (vt, alpha, theta, q), plus (beta, phi, p, r) when the controller measures
        or commands lateral signals
    gust_channels : gust channels acting; default u_w, w_w, q_w, or all six with the lateral
        states (at a symmetric trim the lateral channels do not reach alpha, q, nz linearly),
        of those the linear model has gust inputs for (``lin.wind_inputs``: JSBSim's
        linearisation has the translational channels only, as its runs receive)
    signals : states or outputs the loop outputs beside the measurements
    """
    lateral = _is_lateral(controller)
    if states is None:
        states = _kept_states(controller)
    if gust_channels is None:
        wanted = lin.wind_inputs if lateral else LONGITUDINAL_GUSTS
        gust_channels = tuple(g for g in wanted if g in lin.wind_inputs)
    si = [lin.states.index(s) for s in states]
    ns = len(si)
    wi = [lin.wind_inputs.index(g) for g in gust_channels]
    cmd = list(controller.commands)
    surf_cmd = [c for c in cmd if c in SURFACES]
    na = len(surf_cmd)
    for m in (*controller.measurements, *signals):
        if m not in lin.outputs or (m in lin.states and m not in states):
            raise InputError(
                f"linear closed loop: signal {m!r} is not in the kept states "
                f"{', '.join(states)} nor a model output"
            )
    T = cfg.dt_s
    w_om = cfg.actuators.bandwidth_rps
    # continuous plant + actuators; inputs: commands (surfaces, throttle), gust channels
    n = ns + na
    a = np.zeros((n, n))
    a[:ns, :ns] = lin.A[np.ix_(si, si)]
    b_in = np.zeros((n, len(cmd) + len(wi)))
    for j, c in enumerate(cmd):
        col = lin.inputs.index(c)
        if c in SURFACES:
            k = ns + surf_cmd.index(c)
            a[:ns, k] = lin.B[si, col]
            a[k, k] = -w_om
            b_in[k, j] = w_om
        else:
            b_in[:ns, j] = lin.B[si, col]
    b_in[:ns, len(cmd) :] = lin.Bw[np.ix_(si, wi)]
    phi, gam = _zoh(a, b_in, T)
    gam_u, gam_g = gam[:, : len(cmd)], gam[:, len(cmd) :]

    def out_rows(names):
        """Rows (C on [x_kept; surfaces], Dw on the gust channels) of outputs by name."""
        c = np.zeros((len(names), n))
        dw = np.zeros((len(names), len(wi)))
        for r, name in enumerate(names):
            o = lin.outputs.index(name)
            c[r, :ns] = lin.C[o, si]
            for j, s in enumerate(surf_cmd):
                c[r, ns + j] = lin.D[o, lin.inputs.index(s)]
            dw[r] = lin.Dw[o, wi]
        return c, dw

    outs = tuple(dict.fromkeys(controller.measurements + tuple(signals)))
    c_out, dw_out = out_rows(outs)
    act_states = tuple(f"{c}_actuator" for c in surf_cmd)
    # sampled plant + actuators: commands held by the controller, gusts held over each period
    plant = LinearSystem(
        phi,
        np.hstack([gam_u, gam_g]),
        c_out,
        np.hstack([np.zeros((len(outs), len(cmd))), dw_out]),
        tuple(states) + act_states,
        tuple(cmd) + tuple(gust_channels),
        outs,
        T,
    )
    ad, bd, cd, dd = discretize_controller(controller, T, cfg.discretisation)
    discrete = LinearSystem(ad, bd, cd, dd, (), controller.inputs, controller.outputs, T)
    # u = K y_m: the closed loop's inputs are the references, then the gusts
    return SampledLoop(close_loop(plant, discrete), outs, tuple(states), tuple(gust_channels))


def linear_gust_rms(
    lin: Linearization,
    controller: LinearController,
    params: DrydenParameters,
    cfg: SimConfig,
    *,
    states: tuple[str, ...] | None = None,
    gust_channels: tuple[str, ...] | None = None,
    signals: tuple[str, ...] = ("alpha", "q", "nz"),
) -> LinearGustRms:
    """Predicted steady-state RMS (gust only: no commands, no sensor noise) of ``signals``.

    Parameters
    ----------
    lin, controller, cfg, states, gust_channels, signals : as :func:`sampled_loop`
    params : Dryden parameters of the run's gust
    """
    sl = sampled_loop(
        lin, controller, cfg, states=states, gust_channels=gust_channels, signals=signals
    )
    loop, outs, gust_channels = sl.loop, sl.outputs, sl.gust_channels
    T = cfg.dt_s
    wi = list(gust_channels)
    filt = dryden_filter(params, lin.trim.x[STATE_INDEX["vt"]])
    gad, gqd = filt.discretize(T)
    ng = gad.shape[0]
    noise = tuple(f"gust_noise{i}" for i in range(ng))
    # the Dryden filter in series (it drives the gust inputs and reads no loop signal): driven
    # by unit white noise with covariance Qd per period
    fi = [filt.names.index(g) for g in gust_channels]
    shaping = LinearSystem(
        gad, np.eye(ng), filt.C[fi], np.zeros((len(wi), ng)), (), noise, tuple(gust_channels), T
    )
    full = close_loop(loop, shaping).select(inputs=noise)
    # s = [plant+act (n), controller, gust filter (ng)]: P = F P F^T + B Qd B^T
    bn = full.B
    P, marginal = stationary_covariance(full.A, bn @ gqd @ bn.T)
    rms = {}
    for name in signals:
        row = full.C[outs.index(name)]
        rms[name] = float(np.sqrt(max(row @ P @ row, 0.0)))
    return LinearGustRms(rms, sl.states, tuple(gust_channels), marginal)


def linear_command_response(
    lin: Linearization,
    controller: LinearController,
    cfg: SimConfig,
    commands: tuple[Command, ...] | list[Command],
    *,
    signals: tuple[str, ...] = ("alpha", "q", "nz", "beta", "phi"),
) -> dict[str, np.ndarray]:
    """The linear prediction of a calm-air command response, sample by sample.

    The sampled closed loop (:func:`sampled_loop`) driven by the commands' reference
    deviations (``flightval.simulate.commands.reference_sequence`` about zero) from the trim
    at rest: x[k+1] = F x[k] + G r[k], y[k] = H x[k] + J r[k], at the run's controller period.

    Parameters
    ----------
    lin : linear model at the run's trim
    controller : the controller flown there
    cfg : the run's settings (duration, controller period, actuators)
    commands : the run's commands
    signals : predicted signals; those the linear model lacks are left out

    Returns
    -------
    dict : signal -> absolute value (trim + deviation) at t = k * dt_s, k < cfg.n_steps, in
        the conventions' units (alpha, beta, phi [rad], q [rad/s], nz [g])
    """
    from flightval.simulate.commands import reference_sequence

    have = tuple(s for s in signals if s in lin.outputs)
    wanted = tuple(s for s in have if s not in lin.states or s in _kept_states(controller))
    sl = sampled_loop(lin, controller, cfg, signals=wanted, gust_channels=())
    refs = tuple(controller.references)
    t_s = np.arange(cfg.n_steps) * cfg.dt_s
    r = reference_sequence(tuple(commands), refs, np.zeros(len(refs)), t_s)
    loop = sl.loop.select(inputs=[f"ref:{name}" for name in refs])
    x = np.zeros(loop.A.shape[0])
    y = np.empty((t_s.size, len(sl.outputs)))
    for k in range(t_s.size):
        y[k] = loop.C @ x + loop.D @ r[k]
        x = loop.A @ x + loop.B @ r[k]
    at_trim = {**lin.trim.state, **dict(zip(OUTPUT_NAMES, map(float, lin.trim.y), strict=True))}
    return {s: at_trim[s] + y[:, sl.outputs.index(s)] for s in wanted}


def _kept_states(controller: LinearController) -> tuple[str, ...]:
    """The plant states :func:`sampled_loop` keeps by default for ``controller``."""
    return LONGITUDINAL_CHECK_STATES + (LATERAL_CHECK_STATES if _is_lateral(controller) else ())


def _is_lateral(controller: LinearController) -> bool:
    """Whether ``controller`` measures or commands a lateral-directional signal."""
    return bool(LATERAL_SIGNALS & set(controller.measurements + controller.commands))
