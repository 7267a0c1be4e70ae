"""``AircraftModel``: what every nonlinear aircraft model backend provides.

Both ``flightval.models.casadi_f16.CasadiF16`` and ``flightval.models.jsbsim_f16.JSBSimF16``
satisfy it (``tests/test_model_protocol.py``). States, inputs and outputs follow
``flightval.conventions`` (docs/architecture.md, "Conventions").
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from flightval.linearize import Linearization
    from flightval.models.casadi_f16 import CasadiF16
    from flightval.models.jsbsim_f16 import JSBSimF16
    from flightval.trim import FlightCondition, TrimResult


@runtime_checkable
class AircraftModel(Protocol):
    """A nonlinear aircraft model: trim and linearise at flight conditions.

    Attributes
    ----------
    name : backend name ('casadi', 'jsbsim'), recorded in its TrimResults
    aircraft : the aircraft the model was built for (name or folder)
    """

    name: str
    aircraft: str

    def trim(self, condition: FlightCondition, warm_start: TrimResult | None = None) -> TrimResult:
        """Trim at ``condition`` (a not-converged TrimResult names the reason)."""
        ...

    def linearize(self, trim: TrimResult) -> Linearization:
        """The linear model (deviations from the trim) at a converged trim."""
        ...


@runtime_checkable
class CasadiLoopModel(AircraftModel, Protocol):
    """An ``AircraftModel`` given as a CasADi function, which the compiled closed loop embeds
    (``flightval.simulate.casadi_loop``).

    Attributes
    ----------
    function : ``casadi.Function`` (x, u, wind, xcg) -> (xdot, y)
    aircraft_dir : folder the model's data were read from
    constants : the model constants in use
    """

    function: Any
    aircraft_dir: Path
    constants: dict[str, float]

    def evaluate(
        self, x: Any, u: Any, wind: Any = None, xcg: float = 0.35
    ) -> tuple[np.ndarray, np.ndarray]:
        """(xdot (13,), y (4,)) at a state, input [deg, fraction], wind and xcg."""
        ...


if TYPE_CHECKING:  # mypy checks that both backends satisfy the protocols

    def _backends_satisfy_the_protocols(cas: CasadiF16, jsb: JSBSimF16) -> None:
        models: list[AircraftModel] = [cas, jsb]
        loop_model: CasadiLoopModel = cas
        del models, loop_model


__all__ = ["AircraftModel", "CasadiLoopModel"]
