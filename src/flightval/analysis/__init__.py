"""Multivariable frequency-domain analysis: singular values, loops, bounds, margins, verdicts."""

from flightval.analysis.bounds import (
    Bound,
    check_bound,
    check_bounds,
    check_steady_state,
    gust_disturbance_bound,
    high_frequency_bound,
    low_frequency_bound,
    robust_stability_bound,
    robust_stability_check,
)
from flightval.analysis.hinf import HinfPeak, hinf_peak
from flightval.analysis.loop_report import LoopReport, loop_report
from flightval.analysis.loops import LoopQuantities, LoopSystems, loop_quantities, loop_systems
from flightval.analysis.margins import (
    ClassicalMargins,
    DiskMargin,
    LoopAtATimeMargins,
    disk_margin,
    disk_margin_from_loop,
    loop_at_a_time_margins,
    lqr_guarantee_check,
)
from flightval.analysis.reduction import ReducedModel, modal_reduction
from flightval.analysis.shaping import (
    add_integrators,
    dc_balancing_precompensator,
    dc_gain,
    with_precompensator,
)
from flightval.analysis.sigma import SigmaResponse, evaluate, freqresp, sigma_response
from flightval.analysis.uncertainty import (
    ParameterVariation,
    SingularPlantError,
    first_order_delta_g,
    flexible_mode,
    from_function,
    multiplicative_from_additive,
    multiplicative_from_models,
    parameter_variation,
)
from flightval.analysis.verdict import BoundCheck, compare

__all__ = [
    "Bound",
    "BoundCheck",
    "ClassicalMargins",
    "DiskMargin",
    "HinfPeak",
    "LoopAtATimeMargins",
    "LoopQuantities",
    "LoopReport",
    "LoopSystems",
    "ParameterVariation",
    "ReducedModel",
    "SigmaResponse",
    "SingularPlantError",
    "add_integrators",
    "check_bound",
    "check_bounds",
    "check_steady_state",
    "compare",
    "dc_balancing_precompensator",
    "dc_gain",
    "disk_margin",
    "disk_margin_from_loop",
    "evaluate",
    "first_order_delta_g",
    "flexible_mode",
    "freqresp",
    "from_function",
    "gust_disturbance_bound",
    "high_frequency_bound",
    "hinf_peak",
    "loop_at_a_time_margins",
    "loop_quantities",
    "loop_report",
    "loop_systems",
    "low_frequency_bound",
    "lqr_guarantee_check",
    "modal_reduction",
    "multiplicative_from_additive",
    "multiplicative_from_models",
    "parameter_variation",
    "robust_stability_bound",
    "robust_stability_check",
    "sigma_response",
    "with_precompensator",
]
