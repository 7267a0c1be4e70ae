"""The result of a design: gains, controller, design plant, closed loop, how they were chosen."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.design.controller import LinearController
from flightval.design.estimator import Estimator
from flightval.design.plant import DesignPlant
from flightval.lti import LinearSystem
from flightval.serialize import to_jsonable as jsonable

__all__ = ["Design"]


@dataclass(frozen=True)
class Design:
    """A controller (or an estimator) designed at one envelope point.

    Attributes
    ----------
    name : recipe or design name (e.g. 'pitch_rate_cas')
    method : 'lqr', 'lqg', 'lqg-ltr-input', 'lqg-ltr-output', 'lq-output-feedback',
        'kalman-estimator', 'fixed-gain'
    plant : the design plant
    gains : gain matrices by name (e.g. {'K': (m, p)} or {'K': ..., 'L': ...})
    controller : the compensator as the simulator runs it (measured outputs, references →
        actuator commands, convention units, deviations from trim); for an estimator design
        (``estimator`` set) the same filter in controller form, whose "commands" are the
        estimates: it drives no plant input and no stage flies or checks it
    closed_loop : the design closed loop, x' = A x + B r, y = C x + D r (design units): states
        the design-plant states then the compensator states (if any), inputs the references,
        outputs the design outputs then the design inputs u
    parameters : design parameters (weights, bounds, recovery parameter...)
    choice : record of how parameters were chosen (sweep, criterion, values tried)
    notes : warnings and remarks (e.g. right-half-plane zeros limit recovery)
    estimator : the estimator, for an estimator design (None: a controller design); the
        stages tell the two apart by this field alone
    """

    name: str
    method: str
    plant: DesignPlant
    gains: dict[str, np.ndarray]
    controller: LinearController
    closed_loop: LinearSystem
    parameters: dict[str, Any] = field(default_factory=dict)
    choice: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    estimator: Estimator | None = None

    @property
    def poles(self) -> np.ndarray:
        return self.closed_loop.poles

    @property
    def stable(self) -> bool:
        return self.closed_loop.stable

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "method": self.method,
            "stable": self.stable,
            "poles": jsonable(self.poles),
            "gains": jsonable(self.gains),
            "controller": self.controller.to_dict(),
            "plant": self.plant.to_dict(),
            "closed_loop": self.closed_loop.to_dict(),
            "parameters": jsonable(self.parameters),
            "choice": jsonable(self.choice),
            "notes": list(self.notes),
        }
