"""Discretised controller stations (one, or a (vt, alt) schedule) shared by both simulators."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flightval.conventions import INPUT_NAMES, STATE_INDEX
from flightval.design.controller import LinearController
from flightval.schedule.flown import grid_weights
from flightval.simulate.config import (
    SIGNAL_NAMES,
    ControllerSchedule,
    check_controller,
    discretize_controller,
)
from flightval.trim import TrimResult


@dataclass(frozen=True, eq=False)
class Stations:
    """Discrete controllers on a grid, flattened for the compiled loop.

    Attributes
    ----------
    vt_grid_fps, alt_grid_ft : grid (length 1 each for a single controller)
    Ad, Bd, Cd, Dd : (K, ...) stacked discrete matrices, K = len(vt) * len(alt)
    y_trim : (K, nm) trim values of the measurements
    u_trim : (K, 4) trim controls
    r_trim : (K, nr) trim values of the referenced signals (0 when not a state/output)
    gains : (K, ng)
    measurements, references, commands, state_names, gain_names : names
    S_meas : (nm, 17) selection of the measurements from [state; outputs]
    S_cmd : (4, nuc) placement of the commands in (throttle, elevator, aileron, rudder)
    """

    vt_grid_fps: np.ndarray
    alt_grid_ft: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Cd: np.ndarray
    Dd: np.ndarray
    y_trim: np.ndarray
    u_trim: np.ndarray
    r_trim: np.ndarray
    gains: np.ndarray
    measurements: tuple[str, ...]
    references: tuple[str, ...]
    commands: tuple[str, ...]
    state_names: tuple[str, ...]
    gain_names: tuple[str, ...]
    S_meas: np.ndarray
    S_cmd: np.ndarray
    name: str = ""

    @property
    def dims(self) -> tuple[int, int, int, int, int, int, int]:
        """(nm, nr, nc, nuc, ng, K_vt, K_alt)."""
        return (
            len(self.measurements),
            len(self.references),
            self.Ad.shape[1],
            len(self.commands),
            len(self.gain_names),
            self.vt_grid_fps.size,
            self.alt_grid_ft.size,
        )

    def flat(self) -> np.ndarray:
        """Station data as one column-major vector per station, stacked: (size, K)."""
        cols = []
        for k in range(self.Ad.shape[0]):
            parts = [self.Ad[k], self.Bd[k], self.Cd[k], self.Dd[k]]
            vec = [m.ravel(order="F") for m in parts]
            vec += [self.y_trim[k], self.u_trim[k], self.r_trim[k], self.gains[k]]
            cols.append(np.concatenate(vec))
        return np.stack(cols, axis=1)

    def weights(self, vt_fps: float, alt_ft: float) -> np.ndarray:
        """Bilinear weights (K,) of a point, clamped to the grid (same law as in the loop)."""
        return grid_weights(self.vt_grid_fps, self.alt_grid_ft, vt_fps, alt_ft)

    def blend(self, w: np.ndarray) -> tuple[np.ndarray, ...]:
        """Weighted (Ad, Bd, Cd, Dd, y_trim, u_trim, r_trim, gains)."""
        t = lambda a: np.tensordot(w, a, axes=(0, 0))  # noqa: E731
        return tuple(
            t(a)
            for a in (
                self.Ad,
                self.Bd,
                self.Cd,
                self.Dd,
                self.y_trim,
                self.u_trim,
                self.r_trim,
                self.gains,
            )
        )


def trim_signals(trim: TrimResult, y_trim_outputs: np.ndarray) -> dict[str, float]:
    """State and output values of a trim by name."""
    full = np.concatenate([np.asarray(trim.x, float), np.asarray(y_trim_outputs, float)])
    return dict(zip(SIGNAL_NAMES, full.tolist(), strict=True))


def build_stations(
    controller: LinearController | ControllerSchedule,
    trims_outputs: list[tuple[TrimResult, np.ndarray]],
    dt_s: float,
    method: str,
) -> Stations:
    """Discretise a controller (or each controller of a schedule) with its operating point.

    Parameters
    ----------
    controller : one controller, or a schedule
    trims_outputs : per station (trim, model outputs at the trim [nz, ny, qbar, mach]);
        for a single controller one pair (the run's own trim)
    dt_s : controller period [s]
    method : 'zoh' or 'tustin'
    """
    if isinstance(controller, ControllerSchedule):
        ctrls = list(controller.controllers)
        vt_grid = np.asarray(controller.vt_grid_fps, float)
        alt_grid = np.asarray(controller.alt_grid_ft, float)
    else:
        ctrls = [controller]
        vt_grid = np.array([trims_outputs[0][0].x[STATE_INDEX["vt"]]])
        alt_grid = np.array([trims_outputs[0][0].x[STATE_INDEX["alt"]]])
    c0 = ctrls[0]
    for c in ctrls:
        check_controller(c)
    gain_names = tuple(sorted(c0.gains))
    mats = [discretize_controller(c, dt_s, method) for c in ctrls]
    nc = mats[0][0].shape[0]
    state_names = (
        tuple(c0.state_names)
        if len(c0.state_names) == nc and c0.n_states
        else tuple(f"xc{i}" for i in range(nc))
    )
    y_trim, u_trim, r_trim = [], [], []
    for trim, y_out in trims_outputs:
        sig = trim_signals(trim, y_out)
        y_trim.append([sig[m] for m in c0.measurements])
        u_trim.append(np.asarray(trim.u, float))
        r_trim.append([sig.get(r, 0.0) for r in c0.references])
    nm = len(c0.measurements)
    S_meas = np.zeros((nm, len(SIGNAL_NAMES)))
    for i, m in enumerate(c0.measurements):
        S_meas[i, SIGNAL_NAMES.index(m)] = 1.0
    S_cmd = np.zeros((len(INPUT_NAMES), len(c0.commands)))
    for j, cmd in enumerate(c0.commands):
        S_cmd[INPUT_NAMES.index(cmd), j] = 1.0
    return Stations(
        vt_grid_fps=vt_grid,
        alt_grid_ft=alt_grid,
        Ad=np.stack([m[0] for m in mats]),
        Bd=np.stack([m[1] for m in mats]),
        Cd=np.stack([m[2] for m in mats]),
        Dd=np.stack([m[3] for m in mats]),
        y_trim=np.array(y_trim, float).reshape(len(ctrls), nm),
        u_trim=np.array(u_trim, float).reshape(len(ctrls), 4),
        r_trim=np.array(r_trim, float).reshape(len(ctrls), len(c0.references)),
        gains=np.array(
            [[c.gains.get(g, np.nan) for g in gain_names] for c in ctrls], float
        ).reshape(len(ctrls), len(gain_names)),
        measurements=tuple(c0.measurements),
        references=tuple(c0.references),
        commands=tuple(c0.commands),
        state_names=state_names,
        gain_names=gain_names,
        S_meas=S_meas,
        S_cmd=S_cmd,
        name=c0.name,
    )
