"""Closed-loop nonlinear simulation (both models) with Dryden gusts; Monte Carlo sweeps.

Public API: ``simulate_casadi``, ``simulate_jsbsim``, ``SimConfig`` (with ``ActuatorSpec``,
``SensorSpec``, ``DepartureLimits``), ``ControllerSchedule``, the commands ``Step``,
``Doublet``, ``Ramp``, ``BankToBank``, ``Tabulated``, ``SimResult``, ``make_gust``,
``linear_gust_rms`` and ``run_monte_carlo`` (``flightval.simulate.montecarlo``), whose
records are ``MonteCarloRecord``. Functions that reuse compiled loops, models or trims take a
``flightval.models.session.ModelSession`` as the keyword ``session``.
"""

from flightval.simulate.commands import BankToBank, Doublet, Ramp, Step, Tabulated
from flightval.simulate.config import (
    ActuatorSpec,
    ControllerSchedule,
    DepartureLimits,
    SensorSpec,
    SimConfig,
)
from flightval.simulate.linear_check import LinearGustRms, linear_gust_rms
from flightval.simulate.montecarlo import (
    MonteCarloCase,
    MonteCarloRecord,
    MonteCarloResult,
    make_cases,
    run_monte_carlo,
)
from flightval.simulate.result import SimResult
from flightval.simulate.runner import make_gust, make_noise, simulate_casadi, simulate_jsbsim

__all__ = [
    "ActuatorSpec",
    "BankToBank",
    "ControllerSchedule",
    "DepartureLimits",
    "Doublet",
    "LinearGustRms",
    "MonteCarloCase",
    "MonteCarloRecord",
    "MonteCarloResult",
    "Ramp",
    "SensorSpec",
    "SimConfig",
    "SimResult",
    "Step",
    "Tabulated",
    "linear_gust_rms",
    "make_cases",
    "make_gust",
    "make_noise",
    "run_monte_carlo",
    "simulate_casadi",
    "simulate_jsbsim",
]
