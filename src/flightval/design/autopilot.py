"""Outer loops around the pitch-rate CAS: flight-path / altitude hold and an autothrottle.

The outer loops are linear, in the deviation variables of ``docs/architecture.md``
("Conventions"), and are composed with the inner controller into one
:class:`~flightval.design.controller.LinearController`, so that both simulators (and a
:class:`~flightval.simulate.config.ControllerSchedule`) fly them unchanged:

- flight path: gamma = theta - alpha [rad] (wings level, beta = 0), its command
  gamma_c = gamma_ref + k_h (h_ref - h) + k_hi integral(h_ref - h) dt [rad] (a PI altitude
  hold: type 2 in altitude, so an altitude ramp is tracked without steady-state error), and the
  CAS pitch-rate reference q_ref = q_pilot + k_gamma (gamma_c - gamma) [rad/s];
- autothrottle: throttle = trim + k_v (vt_ref - vt) + k_vi integral(vt_ref - vt) dt [0-1], a PI
  speed hold (zero steady-state speed error);
- command feed-forward (the references 'alt_rate' [ft/s] and 'vt_rate' [ft/s^2], the time
  derivatives of the altitude and speed commands, filled in by
  :func:`flightval.simulate.commands.reference_sequence`): gamma_ff = alt_rate / V and
  throttle_ff = (vt_rate + g alt_rate / V) / X_thr, the specific-excess-power balance
  T - D = m (dV/dt + g sin gamma) to first order. Without it a speed ramp leaves the PI the
  error rate / (k_vi X_thr) (about 150 ft/s for 3.3 ft/s^2 at the default gains), with it only
  the model error of the feed-forward, which the integrators remove.

The gains come from the linearisation at the point (scheduled with the controller):

- L_alpha = -A[alpha, alpha] [1/s] (1/T_theta2, the path lag: gamma / theta ~ 1/(T_theta2 s + 1));
  the gamma loop gain k_gamma = omega_gamma sqrt(1 + (omega_gamma / L_alpha)^2) puts the
  crossover of k_gamma / (s (s / L_alpha + 1)) at omega_gamma = ``gamma_bandwidth`` L_alpha
  (phase margin 90 deg - atan(omega_gamma / L_alpha), 63 deg at the default 0.5, less the lag
  of the CAS);
- h / gamma = V / s: k_h = omega_h / V with omega_h = omega_gamma / ``altitude_separation``
  (5: the altitude loop sees the closed gamma loop as nearly 1), the integrator's zero at
  omega_h / 5 (k_hi = k_h omega_h / 5);
- speed mode: the steady acceleration per unit throttle X_thr = A[vt, power] B[power, throttle]
  / (-A[power, power]) [ft/s^2] (Stevens & Lewis engine lag, 1 s for small changes);
  k_v = omega_v / X_thr puts the crossover of the speed loop (X_thr / s) at omega_v
  (``speed_bandwidth``, default 0.3 rad/s: below the engine pole at 1 rad/s, phase margin
  about 90 - 17 - 14 = 59 deg), the integrator's zero at omega_v / 4 (k_vi = k_v omega_v / 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flightval.design.controller import LinearController
from flightval.errors import InputError

#: Signals the outer loops measure (states, ``conventions.STATE_NAMES``).
OUTER_MEASUREMENTS: tuple[str, ...] = ("theta", "alpha", "alt", "vt")
#: References the outer loops add: flight-path angle [rad], altitude [ft], speed [ft/s],
#: and the rate feed-forwards of the altitude [ft/s] and speed [ft/s^2] commands.
OUTER_REFERENCES: tuple[str, ...] = ("gamma", "alt", "vt", "alt_rate", "vt_rate")
#: Standard gravity [ft/s^2].
G_FPS2 = 32.174


@dataclass(frozen=True)
class AutopilotGains:
    """Gains of the outer loops (module docstring for the laws).

    Attributes
    ----------
    k_gamma : flight-path gain [(rad/s)/rad]
    k_h, k_hi : altitude-hold proportional [rad/ft] and integral [rad/(ft s)] gains
        (0, 0: no altitude loop, gamma_ref alone)
    k_v, k_vi : autothrottle proportional [1/(ft/s)] and integral [1/(ft/s s)] gains
        (0, 0: throttle held at the scheduled trim)
    ff_gamma_per_alt_rate : 1 / V [rad/(ft/s)]
    ff_throttle_per_vt_rate : 1 / X_thr [1/(ft/s^2)]
    ff_throttle_per_alt_rate : g / (V X_thr) [1/(ft/s)]
    """

    k_gamma: float
    k_h: float = 0.0
    k_hi: float = 0.0
    k_v: float = 0.0
    k_vi: float = 0.0
    ff_gamma_per_alt_rate: float = 0.0
    ff_throttle_per_vt_rate: float = 0.0
    ff_throttle_per_alt_rate: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return {
            "k_gamma": self.k_gamma,
            "k_h": self.k_h,
            "k_hi": self.k_hi,
            "k_v": self.k_v,
            "k_vi": self.k_vi,
            "ff_gamma_per_alt_rate": self.ff_gamma_per_alt_rate,
            "ff_throttle_per_vt_rate": self.ff_throttle_per_vt_rate,
            "ff_throttle_per_alt_rate": self.ff_throttle_per_alt_rate,
        }


def autopilot_gains(
    lin,
    *,
    gamma_bandwidth: float = 0.5,
    altitude_separation: float = 5.0,
    speed_bandwidth_rps: float = 0.3,
    altitude_hold: bool = True,
    autothrottle: bool = True,
) -> AutopilotGains:
    """Outer-loop gains from the linearisation ``lin`` at the point (module docstring).

    Parameters
    ----------
    lin : ``flightval.linearize.Linearization`` (states include vt, alpha, power; input
        throttle)
    gamma_bandwidth : gamma-loop crossover as a fraction of L_alpha [-]
    altitude_separation : ratio of the gamma-loop to the altitude-loop crossover [-]
    speed_bandwidth_rps : autothrottle crossover omega_v [rad/s]
    altitude_hold, autothrottle : close these loops (else their gains are 0)

    Raises
    ------
    InputError
        When the point has no positive path lag L_alpha or no positive throttle effect.
    """
    states, inputs = tuple(lin.states), tuple(lin.inputs)
    a = np.asarray(lin.A, float)
    b = np.asarray(lin.B, float)
    i_vt, i_a = states.index("vt"), states.index("alpha")
    l_alpha = -a[i_a, i_a]
    if not l_alpha > 0:
        raise InputError(f"autopilot gains: L_alpha = {l_alpha:g} 1/s, needs > 0")
    w_g = gamma_bandwidth * l_alpha
    k_gamma = w_g * math.sqrt(1.0 + (w_g / l_alpha) ** 2)
    vt = float(lin.trim.x[0]) if hasattr(lin, "trim") else float("nan")
    k_h = k_hi = k_v = k_vi = ff_g = ff_tv = ff_th = 0.0
    if altitude_hold:
        if not vt > 0:
            raise InputError("autopilot gains: the linearisation's trim speed is needed")
        w_h = w_g / altitude_separation
        k_h = w_h / vt
        k_hi = k_h * w_h / 5.0
        ff_g = 1.0 / vt
    if autothrottle:
        i_thr = inputs.index("throttle")
        if "power" in states:
            i_p = states.index("power")
            x_thr = a[i_vt, i_p] * b[i_p, i_thr] / -a[i_p, i_p]
        else:  # an engine without a power state (JSBSim linearisation): direct
            x_thr = b[i_vt, i_thr]
        if not x_thr > 0:
            raise InputError(f"autopilot gains: throttle effect X_thr = {x_thr:g}, needs > 0")
        k_v = speed_bandwidth_rps / x_thr
        k_vi = k_v * speed_bandwidth_rps / 4.0
        ff_tv = 1.0 / x_thr
        ff_th = G_FPS2 / (vt * x_thr) if altitude_hold else 0.0
    return AutopilotGains(*(float(v) for v in (k_gamma, k_h, k_hi, k_v, k_vi, ff_g, ff_tv, ff_th)))


def with_autopilot(cas: LinearController, gains: AutopilotGains) -> LinearController:
    """The CAS with the outer loops (module docstring) as one controller.

    Inputs: the CAS's measurements plus theta, alpha, alt, vt; references the CAS's (its 'q'
    stays a pilot pitch-rate command added to the outer loop's) plus 'gamma', 'alt', 'vt' and
    the rate feed-forwards 'alt_rate', 'vt_rate'. With the altitude hold closed, 'gamma' is a
    feed-forward that the altitude loop takes back (the altitude reference is what is held);
    for a flight-path command build the gains with ``altitude_hold=False`` (then the CAS's
    integrator makes the steady gamma error zero; a gamma ramp of rate R lags by about
    R / omega_gamma);
    commands the CAS's plus 'throttle' (when the autothrottle is closed). States: the CAS's,
    then 'alt_error_integral' [ft s] and 'vt_error_integral' [ft].

    With x_o the outer states, v the inputs, q_o = C_o x_o + D_o v the outer pitch-rate
    command and the CAS (A_c, B_c = [B_cv, B_cq], C_c, D_c = [D_cv, D_cq]) driven by q_o on
    its 'q' reference: A = [[A_c, B_cq C_o], [0, A_o]], B = [[B_cv + B_cq D_o], [B_o]],
    C = [[C_c, D_cq C_o], [0, C_t]], D = [[D_cv + D_cq D_o], [D_t]].

    Raises
    ------
    InputError
        When the CAS has no 'q' reference or already commands the throttle.
    """
    if "q" not in cas.references:
        raise InputError(f"controller {cas.name!r}: the outer loops need a 'q' reference")
    use_thr = gains.k_v != 0.0 or gains.k_vi != 0.0
    if use_thr and "throttle" in cas.commands:
        raise InputError(f"controller {cas.name!r} already commands the throttle")
    meas = tuple(dict.fromkeys(cas.measurements + OUTER_MEASUREMENTS))
    refs = tuple(dict.fromkeys(cas.references + OUTER_REFERENCES))
    nm = len(meas)
    nv = nm + len(refs)

    def col(name: str, ref: bool = False) -> int:
        return nm + refs.index(name) if ref else meas.index(name)

    # outer part: states [alt integral, vt integral]; outputs [q_o, throttle]
    ao = np.zeros((2, 2))
    bo = np.zeros((2, nv))
    co = np.zeros((2, 2))
    do = np.zeros((2, nv))
    g = gains
    # alt error e_h = alt_ref - alt; gamma error e_g = gamma_ref + k_h e_h + k_hi x_h - gamma
    bo[0, col("alt", True)], bo[0, col("alt")] = 1.0, -1.0
    bo[1, col("vt", True)], bo[1, col("vt")] = 1.0, -1.0
    kg = g.k_gamma
    co[0, 0] = kg * g.k_hi
    do[0, col("gamma", True)] = kg
    do[0, col("alt_rate", True)] = kg * g.ff_gamma_per_alt_rate
    do[0, col("alt", True)] += kg * g.k_h
    do[0, col("alt")] -= kg * g.k_h
    do[0, col("theta")] -= kg
    do[0, col("alpha")] += kg
    co[1, 1] = g.k_vi
    do[1, col("vt", True)] += g.k_v
    do[1, col("vt")] -= g.k_v
    do[1, col("vt_rate", True)] = g.ff_throttle_per_vt_rate
    do[1, col("alt_rate", True)] = g.ff_throttle_per_alt_rate
    # CAS on the merged inputs
    nc = cas.n_states
    ncu = len(cas.commands)
    cols = [meas.index(m) for m in cas.measurements] + [col(r, True) for r in cas.references]
    bc = np.zeros((nc, nv))
    dc = np.zeros((ncu, nv))
    bc[:, cols] = np.asarray(cas.B, float).reshape(nc, len(cols))
    dc[:, cols] = np.asarray(cas.D, float).reshape(ncu, len(cols))
    jq = len(cas.measurements) + cas.references.index("q")
    bq = np.asarray(cas.B, float).reshape(nc, len(cols))[:, [jq]]
    dq = np.asarray(cas.D, float).reshape(ncu, len(cols))[:, [jq]]
    a = np.zeros((nc + 2, nc + 2))
    a[:nc, :nc] = np.asarray(cas.A, float).reshape(nc, nc)
    a[:nc, nc:] = bq @ co[[0]]
    a[nc:, nc:] = ao
    b = np.vstack([bc + bq @ do[[0]], bo])
    c_rows = [np.hstack([np.asarray(cas.C, float).reshape(ncu, nc), dq @ co[[0]]])]
    d_rows = [dc + dq @ do[[0]]]
    commands = tuple(cas.commands)
    if use_thr:
        c_rows.append(np.hstack([np.zeros((1, nc)), co[[1]]]))
        d_rows.append(do[[1]])
        commands += ("throttle",)
    return LinearController(
        A=a,
        B=b,
        C=np.vstack(c_rows),
        D=np.vstack(d_rows),
        measurements=meas,
        references=refs,
        commands=commands,
        state_names=(*cas.state_names, "alt_error_integral", "vt_error_integral"),
        name=f"{cas.name} + flight-path/altitude hold" + (" + autothrottle" if use_thr else ""),
        gains={**cas.gains, **g.as_dict()},
    )
