"""The gain schedule as it is flown, and the controller it gives at any flight condition.

One object, :class:`ControllerSchedule`, is both what the simulators fly and what the schedule
check analyses between nodes. Its interpolation law: at true airspeed VT and altitude h the
sampled controller is the bilinear blend of the node controllers' sampled realisations
(zero-order hold or Tustin at the controller period), with the same weights for the trim
values the deviation variables are taken from (measurements, controls, references) and for the
named gains; VT and h are clamped to the grid (:func:`grid_weights`). :meth:`controller_at`
gives the continuous controller whose sampling is exactly that blend
(:func:`flightval.lti.continuous`), so a check of the loop at a midpoint analyses the
controller the simulator flies there (``docs/architecture.md``, "Gain schedule").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from flightval.design.controller import LinearController
from flightval.errors import InputError
from flightval.lti import LinearSystem, continuous, discretize
from flightval.trim import TrimResult

__all__ = [
    "ControllerSchedule",
    "blend_controllers",
    "grid_weights",
    "hat_weights",
    "sampled_controller",
]

Discretisation = Literal["zoh", "tustin"]


def hat_weights(grid: Sequence[float] | np.ndarray, v: float) -> np.ndarray:
    """Linear-interpolation (hat-function) weights of ``v`` on an increasing grid, clamped.

    The weights are non-negative, sum to one, and at most two neighbouring ones are non-zero.
    """
    g = np.asarray(grid, float)
    if g.size == 1:
        return np.ones(1)
    vc = float(np.clip(v, g[0], g[-1]))
    return np.array([np.interp(vc, g, row) for row in np.eye(g.size)])


def grid_weights(
    vt_grid_fps: Sequence[float] | np.ndarray,
    alt_grid_ft: Sequence[float] | np.ndarray,
    vt_fps: float,
    alt_ft: float,
) -> np.ndarray:
    """Bilinear weights (K,) of (VT [ft/s], h [ft]) on the grid, node order VT-major
    (``k = i_vt * len(alt_grid_ft) + i_alt``), clamped to the grid."""
    return np.kron(hat_weights(vt_grid_fps, vt_fps), hat_weights(alt_grid_ft, alt_ft))


def sampled_controller(
    ctrl: LinearController, dt_s: float, method: Discretisation = "zoh"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete (Ad, Bd, Cd, Dd) of a controller as the simulators run it.

    ``xc[k+1] = Ad xc[k] + Bd v[k]``, ``u[k] = Cd xc[k] + Dd v[k]``
    (:func:`flightval.lti.discretize`).
    A static gain (no state) gets one dummy state with zero matrices so that every loop has at
    least one controller state.
    """
    nv, nu = ctrl.n_inputs, ctrl.n_outputs
    if ctrl.n_states == 0:
        return np.zeros((1, 1)), np.zeros((1, nv)), np.zeros((nu, 1)), ctrl.D.reshape(nu, nv)
    d = discretize(LinearSystem(ctrl.A, ctrl.B, ctrl.C, ctrl.D), dt_s, method)
    return d.A, d.B, d.C, d.D


def blend_controllers(
    controllers: Sequence[LinearController],
    weights: Sequence[float] | np.ndarray,
    dt_s: float,
    method: Discretisation = "zoh",
) -> LinearController:
    """The continuous controller whose sampling is the weighted blend of the sampled nodes.

    ``Σ w_k (Ad, Bd, Cd, Dd)_k`` taken back to continuous time with the inverse of the same
    discretisation; names, structure and the blended gains of the first controller. Where one
    weight is 1 the node controller itself is returned (no round trip).

    Raises
    ------
    ValueError
        When the blend has no real continuous equivalent (a pole too fast for ``dt_s``).
    """
    w = np.asarray(weights, float)
    if len(controllers) != w.size:
        raise ValueError(f"blend_controllers: {len(controllers)} controllers, {w.size} weights")
    on = np.flatnonzero(w)
    if on.size == 1 and w[on[0]] == 1.0:
        return controllers[int(on[0])]
    c0 = controllers[int(on[0])]
    mats = [sampled_controller(controllers[int(k)], dt_s, method) for k in on]
    ad, bd, cd, dd = (sum(w[k] * m[i] for k, m in zip(on, mats, strict=True)) for i in range(4))
    gains = {
        name: float(sum(w[k] * controllers[int(k)].gains.get(name, np.nan) for k in on))
        for name in c0.gains
    }
    if c0.n_states == 0:
        return replace(c0, D=np.asarray(dd), gains=gains)
    cont = continuous(LinearSystem(ad, bd, cd, dd, dt=dt_s), method)
    return replace(c0, A=cont.A, B=cont.B, C=cont.C, D=cont.D, gains=gains)


@dataclass(frozen=True)
class ControllerSchedule:
    """Controllers of one structure on a (vt, alt) grid, flown and checked with one law.

    ``controllers[i * len(alt_grid_ft) + j]`` and ``trims[...]`` belong to
    (vt_grid_fps[i], alt_grid_ft[j]). The simulators blend the sampled node controllers, their
    trims and gains with :func:`grid_weights` of the current true (VT, h); :meth:`controller_at`
    is the continuous controller that blend samples to (module docstring).
    """

    vt_grid_fps: tuple[float, ...]
    alt_grid_ft: tuple[float, ...]
    controllers: tuple[LinearController, ...]
    trims: tuple[TrimResult, ...]

    def __post_init__(self) -> None:
        k = len(self.vt_grid_fps) * len(self.alt_grid_ft)
        if len(self.controllers) != k or len(self.trims) != k:
            raise InputError(f"controller schedule: expected {k} controllers and trims")
        for g in (self.vt_grid_fps, self.alt_grid_ft):
            if np.any(np.diff(g) <= 0):
                raise InputError("controller schedule grids must increase")
        c0 = self.controllers[0]
        for c in self.controllers[1:]:
            if (c.measurements, c.references, c.commands, c.n_states) != (
                c0.measurements,
                c0.references,
                c0.commands,
                c0.n_states,
            ):
                raise InputError("controller schedule: every controller needs the same structure")

    @classmethod
    def from_callable(cls, fn, vt_grid_fps, alt_grid_ft) -> ControllerSchedule:
        """Sample ``fn(vt_fps, alt_ft) -> (LinearController, TrimResult)`` on the grid."""
        pairs = [fn(float(v), float(a)) for v in vt_grid_fps for a in alt_grid_ft]
        return cls(
            tuple(map(float, vt_grid_fps)),
            tuple(map(float, alt_grid_ft)),
            tuple(p[0] for p in pairs),
            tuple(p[1] for p in pairs),
        )

    @property
    def structure(self) -> LinearController:
        return self.controllers[0]

    def weights(self, vt_fps: float, alt_ft: float) -> np.ndarray:
        """Bilinear weights (K,) of a flight condition (:func:`grid_weights`)."""
        return grid_weights(self.vt_grid_fps, self.alt_grid_ft, vt_fps, alt_ft)

    def controller_at(
        self, vt_fps: float, alt_ft: float, dt_s: float, method: Discretisation = "zoh"
    ) -> LinearController:
        """The controller flown at (VT [ft/s], h [ft]) with controller period ``dt_s`` [s]."""
        return blend_controllers(self.controllers, self.weights(vt_fps, alt_ft), dt_s, method)
