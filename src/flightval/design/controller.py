"""The controller as the later stages see it: a linear system in deviation variables.

This type is the contract between design (which produces it) and the simulator, logger and
robustness checks (which consume it). Field names may be added to, never renamed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class LinearController:
    """Continuous-time LTI controller about a trim point::

        xc' = A xc + B v,   u_cmd = C xc + D v,   v = [y - y_trim; r]

    Attributes
    ----------
    A, B, C, D : controller realisation; B and D columns are ``measurements`` then
        ``references``; C and D rows are ``commands``
    measurements : names of the plant outputs fed back, in the units of
        ``flightval.conventions`` (e.g. 'alpha' [rad], 'q' [rad/s], 'nz' [g]); deviations from trim
    references : names of the reference inputs (e.g. 'q' for a pitch-rate command [rad/s],
        'phi' for a bank command [rad]); a reference named like a state commands that state
    commands : names of the plant inputs driven (actuator commands, e.g. 'elevator' [deg]),
        deviations from trim
    state_names : labels of the controller states (e.g. 'alpha_filter', 'q_error_integral')
    name : what the controller is (e.g. 'pitch-rate CAS, LQ output feedback')
    gains : named scalar gains, for logs and schedules (e.g. {'k_alpha': -0.08})
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    measurements: tuple[str, ...]
    references: tuple[str, ...]
    commands: tuple[str, ...]
    state_names: tuple[str, ...] = ()
    name: str = ""
    gains: dict[str, float] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        return int(np.shape(self.A)[0])

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "A": np.asarray(self.A).tolist(),
            "B": np.asarray(self.B).tolist(),
            "C": np.asarray(self.C).tolist(),
            "D": np.asarray(self.D).tolist(),
            "measurements": list(self.measurements),
            "references": list(self.references),
            "commands": list(self.commands),
            "state_names": list(self.state_names),
            "gains": dict(self.gains),
        }


def combine_controllers(
    controllers: list[LinearController] | tuple[LinearController, ...], name: str = ""
) -> LinearController:
    """Run several controllers side by side as one (block-diagonal states).

    Measurements and references are merged by name (a signal used by two controllers is fed
    to both); the commands must be distinct (two controllers cannot drive one surface).

    Raises
    ------
    ValueError
        When two controllers command the same input.
    """
    if len(controllers) == 1:
        return controllers[0]
    commands = [c for ctrl in controllers for c in ctrl.commands]
    if len(set(commands)) != len(commands):
        raise ValueError(f"controllers drive the same command twice: {commands}")
    meas = list(dict.fromkeys(m for ctrl in controllers for m in ctrl.measurements))
    refs = list(dict.fromkeys(r for ctrl in controllers for r in ctrl.references))
    inputs = meas + [f"ref:{r}" for r in refs]
    n = sum(ctrl.n_states for ctrl in controllers)
    a = np.zeros((n, n))
    b = np.zeros((n, len(inputs)))
    c = np.zeros((len(commands), n))
    d = np.zeros((len(commands), len(inputs)))
    row = col = 0
    for ctrl in controllers:
        k, m = ctrl.n_states, len(ctrl.commands)
        cols = [inputs.index(x) for x in ctrl.measurements]
        cols += [inputs.index(f"ref:{r}") for r in ctrl.references]
        a[row : row + k, row : row + k] = np.asarray(ctrl.A, float).reshape(k, k)
        b[row : row + k, cols] = np.asarray(ctrl.B, float).reshape(k, len(cols))
        c[col : col + m, row : row + k] = np.asarray(ctrl.C, float).reshape(m, k)
        d[col : col + m, cols] = np.asarray(ctrl.D, float).reshape(m, len(cols))
        row += k
        col += m
    gains = {k: v for ctrl in controllers for k, v in ctrl.gains.items()}
    return LinearController(
        A=a,
        B=b,
        C=c,
        D=d,
        measurements=tuple(meas),
        references=tuple(refs),
        commands=tuple(commands),
        state_names=tuple(s for ctrl in controllers for s in ctrl.state_names),
        name=name or " + ".join(ctrl.name for ctrl in controllers),
        gains=gains,
    )


def controller_feedback(ctrl: dict) -> tuple[np.ndarray, ...]:
    """(Ak, Bk, Ck, Dk) of the controller from the measurements only (references zero)."""
    ny = len(ctrl["measurements"])
    nu = len(ctrl["commands"])
    nk = round(math.sqrt(np.asarray(ctrl["A"], float).size))
    a = np.asarray(ctrl["A"], float).reshape(nk, nk)
    b = np.asarray(ctrl["B"], float).reshape(nk, -1)[:, :ny]
    c = np.asarray(ctrl["C"], float).reshape(nu, nk)
    d = np.asarray(ctrl["D"], float).reshape(nu, -1)[:, :ny]
    return a, b, c, d


def close_loop(
    plant: dict, ctrl: LinearController
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The plant closed with a controller, from the controller's references to the plant outputs.

    Plant ``xp' = Ap xp + Bp u, y = Cp xp + Dp u`` (``plant``: A, B, C, D with ``inputs`` and
    ``outputs`` name lists, deviations from trim); controller as :class:`LinearController`
    (``xc' = Ak xc + Bk v, u = Ck xc + Dk v, v = [y_meas; r]``). The controller's measurements
    and commands are found in the plant's outputs and inputs by name; plant inputs it does not
    command stay zero. With E = (I - Dky Dpm)^-1, u = E (Ck xc + Dky Cpm xp + Dkr r).

    Returns
    -------
    (A, B, C, D) : closed loop, x = [xp; xc], inputs the controller's references, outputs the
        plant's outputs (in ``plant["outputs"]`` order)
    """
    ap, bp, cp, dp = (np.asarray(plant[k], float) for k in "ABCD")
    ins, outs = list(plant["inputs"]), list(plant["outputs"])
    iu = [ins.index(c) for c in ctrl.commands]
    iy = [outs.index(m) for m in ctrl.measurements]
    nk, ny = ctrl.n_states, len(ctrl.measurements)
    ak = np.asarray(ctrl.A, float).reshape(nk, nk)
    bk = np.asarray(ctrl.B, float).reshape(nk, -1)
    ck = np.asarray(ctrl.C, float).reshape(len(iu), nk)
    dk = np.asarray(ctrl.D, float).reshape(len(iu), -1)
    bky, bkr, dky, dkr = bk[:, :ny], bk[:, ny:], dk[:, :ny], dk[:, ny:]
    bpu, cpm, dpm = bp[:, iu], cp[iy], dp[np.ix_(iy, iu)]
    e = np.linalg.inv(np.eye(len(iu)) - dky @ dpm)
    u_x = e @ np.hstack([dky @ cpm, ck])  # u = u_x [xp; xc] + u_r r
    u_r = e @ dkr
    ym_x = np.hstack([cpm, np.zeros((cpm.shape[0], nk))]) + dpm @ u_x
    top = np.hstack([ap, np.zeros((ap.shape[0], nk))]) + bpu @ u_x
    bottom = np.hstack([np.zeros((nk, ap.shape[0])), ak]) + bky @ ym_x
    a = np.vstack([top, bottom])
    b = np.vstack([bpu @ u_r, bkr + bky @ dpm @ u_r])
    c = np.hstack([cp, np.zeros((cp.shape[0], nk))]) + dp[:, iu] @ u_x
    d = dp[:, iu] @ u_r
    return a, b, c, d


def closed_loop_a(plant: dict, ctrl: dict) -> np.ndarray:
    """State matrix of the plant closed with the controller, u = Ck xc + Dk y (Dp = 0 or not).

    x = [xp; xc];  with E = (I - Dk Dp)^-1 the loop u = E (Ck xc + Dk Cp xp).
    """
    ap, bp, cp, dp = (np.asarray(plant[k], float) for k in "ABCD")
    ak, bk, ck, dk = controller_feedback(ctrl)
    e = np.linalg.inv(np.eye(dk.shape[0]) - dk @ dp)
    u_x = e @ np.hstack([dk @ cp, ck])  # u = u_x @ [xp; xc]
    y_x = np.hstack([cp, np.zeros((cp.shape[0], ak.shape[0]))]) + dp @ u_x
    top = np.hstack([ap, np.zeros((ap.shape[0], ak.shape[0]))]) + bp @ u_x
    bottom = np.hstack([np.zeros((ak.shape[0], ap.shape[0])), ak]) + bk @ y_x
    return np.vstack([top, bottom])
