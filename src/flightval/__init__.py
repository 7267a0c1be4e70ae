"""flightval: a validation harness for flight control laws.

The chain, one subpackage or module per stage, data flowing one way (``docs/architecture.md``)::

    models (CasADi F-16, JSBSim F-16) -> trim / linearize -> design -> checks / requirements
    -> schedule -> simulate (with turbulence) -> flightlog (MCAP) -> replay -> report

``import flightval as fv`` is the front door: the names below are what a user needs, loaded on
first use (so ``import flightval`` stays fast for the command line)::

    f16 = fv.get_model("casadi")
    trim = f16.trim(fv.FlightCondition(vt_fps=502, alt_ft=0, xcg=0.35))
    lin = f16.linearize(trim)
    cas = fv.design_recipe("pitch_rate_cas", lin)
    checks = fv.check_design(cas, lin, {"flex_wn_rps": 40})

``flightval.pipeline`` ties the stages together for a scenario file (:func:`run_scenario`);
``flightval.cli`` is a thin command-line layer over this API.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> module that defines it, or ``module:attribute`` where the public name differs
#: (``replay_logs``: the attribute ``flightval.replay`` is the subpackage). Resolved on first use.
_EXPORTS: dict[str, str] = {
    # models, trim, linearisation
    "get_model": "flightval.models",
    "AircraftModel": "flightval.models.protocol",
    "FlightCondition": "flightval.trim",
    "TrimResult": "flightval.trim",
    "Linearization": "flightval.linearize",
    # linear systems
    "LinearSystem": "flightval.lti",
    "close_loop": "flightval.lti",
    "loop_transfer": "flightval.lti",
    # design
    "design_recipe": "flightval.design.recipes",
    "RECIPES": "flightval.design.recipes",
    "LinearController": "flightval.design.controller",
    "Design": "flightval.design.result",
    # checks and requirements
    "check_design": "flightval.checks",
    "RequirementVerdict": "flightval.requirements.verdict",
    "assess_flying_qualities": "flightval.requirements.flying_qualities",
    # simulation and turbulence
    "SimConfig": "flightval.simulate.config",
    "simulate_casadi": "flightval.simulate.runner",
    "simulate_jsbsim": "flightval.simulate.runner",
    "make_gust": "flightval.simulate.runner",
    "Step": "flightval.simulate.commands",
    "Doublet": "flightval.simulate.commands",
    "Ramp": "flightval.simulate.commands",
    "BankToBank": "flightval.simulate.commands",
    "dryden_parameters": "flightval.turbulence",
    "run_monte_carlo": "flightval.simulate.montecarlo",
    # scenarios, runs, logs
    "load_scenario": "flightval.scenario",
    "run_scenario": "flightval.run",
    "read_log": "flightval.flightlog",
    "replay_logs": "flightval.replay:replay",
    "analyze_log": "flightval.replay",
}

__all__ = ["__version__", *sorted(_EXPORTS)]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'flightval' has no attribute {name!r}")
    module, _, attr = module.partition(":")
    value = getattr(importlib.import_module(module), attr or name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


if TYPE_CHECKING:
    from flightval.checks import check_design as check_design
    from flightval.design.controller import LinearController as LinearController
    from flightval.design.recipes import RECIPES as RECIPES
    from flightval.design.recipes import design_recipe as design_recipe
    from flightval.design.result import Design as Design
    from flightval.flightlog import read_log as read_log
    from flightval.linearize import Linearization as Linearization
    from flightval.lti import LinearSystem as LinearSystem
    from flightval.lti import close_loop as close_loop
    from flightval.lti import loop_transfer as loop_transfer
    from flightval.models import get_model as get_model
    from flightval.models.protocol import AircraftModel as AircraftModel
    from flightval.replay import analyze_log as analyze_log
    from flightval.replay import replay as replay_logs  # noqa: F401 (listed in __all__)
    from flightval.requirements.flying_qualities import (
        assess_flying_qualities as assess_flying_qualities,
    )
    from flightval.requirements.verdict import RequirementVerdict as RequirementVerdict
    from flightval.run import run_scenario as run_scenario
    from flightval.scenario import load_scenario as load_scenario
    from flightval.simulate.commands import BankToBank as BankToBank
    from flightval.simulate.commands import Doublet as Doublet
    from flightval.simulate.commands import Ramp as Ramp
    from flightval.simulate.commands import Step as Step
    from flightval.simulate.config import SimConfig as SimConfig
    from flightval.simulate.montecarlo import run_monte_carlo as run_monte_carlo
    from flightval.simulate.runner import make_gust as make_gust
    from flightval.simulate.runner import simulate_casadi as simulate_casadi
    from flightval.simulate.runner import simulate_jsbsim as simulate_jsbsim
    from flightval.trim import FlightCondition as FlightCondition
    from flightval.trim import TrimResult as TrimResult
    from flightval.turbulence import dryden_parameters as dryden_parameters
