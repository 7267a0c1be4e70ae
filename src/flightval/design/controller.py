"""The controller as the later stages see it: a named linear system in deviation variables.

This type is the contract between design (which produces it) and the simulator, logger and
robustness checks (which consume it). Field names may be added to, never renamed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.lti import LinearSystem, reference_name


@dataclass(frozen=True, eq=False, kw_only=True)
class LinearController(LinearSystem):
    """Continuous-time LTI controller about a trim point, a :class:`~flightval.lti.LinearSystem`::

        xc' = A xc + B v,   u_cmd = C xc + D v,   v = [y - y_trim; r]

    As a system its ``inputs`` are ``measurements`` then ``'ref:' + references``
    (:func:`flightval.lti.reference_name`), its ``outputs`` the ``commands`` and its ``states``
    the ``state_names``, so it closes around a plant with :func:`flightval.lti.close_loop`
    directly (the values given for ``states``, ``inputs``, ``outputs`` are replaced by these).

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

    measurements: tuple[str, ...] = ()
    references: tuple[str, ...] = ()
    commands: tuple[str, ...] = ()
    state_names: tuple[str, ...] = ()
    name: str = ""
    gains: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for key in ("measurements", "references", "commands", "state_names"):
            set_(self, key, tuple(getattr(self, key)))
        set_(self, "states", self.state_names)
        set_(self, "inputs", self.measurements + tuple(map(reference_name, self.references)))
        set_(self, "outputs", self.commands)
        super().__post_init__()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> LinearController:
        """The controller from its :meth:`to_dict` form (plain data, e.g. a schedule worker's)."""
        return cls(
            data["A"],
            data["B"],
            data["C"],
            data["D"],
            measurements=tuple(data["measurements"]),
            references=tuple(data["references"]),
            commands=tuple(data["commands"]),
            state_names=tuple(data.get("state_names", ())),
            name=str(data.get("name", "")),
            gains=dict(data.get("gains", {})),
        )

    def to_dict(self) -> dict[str, Any]:
        """The from_dict form, not LinearSystem's fields; result.py, pipeline, tests call it."""
        return {
            "name": self.name,
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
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
    inputs = meas + [reference_name(r) for r in refs]
    n = sum(ctrl.n_states for ctrl in controllers)
    a = np.zeros((n, n))
    b = np.zeros((n, len(inputs)))
    c = np.zeros((len(commands), n))
    d = np.zeros((len(commands), len(inputs)))
    row = col = 0
    for ctrl in controllers:
        k, m = ctrl.n_states, len(ctrl.commands)
        cols = [inputs.index(x) for x in ctrl.measurements]
        cols += [inputs.index(reference_name(r)) for r in ctrl.references]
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
