"""Uncertain aircraft data: parameter dispersions and the linear robustness box.

``dispersions`` turns the scenario's ``[uncertainty]`` section into :class:`Dispersion` data;
``box`` is the kernel (the σ bound of a loop over a box of parameters, first order over every
vertex and exact at relinearised vertices, and the largest box by bisection on a scale factor);
``point`` applies it to a design at an envelope point and makes the verdicts; ``sampling``
draws random parameter values for nonlinear runs of dispersed aircraft. The parameters
themselves (names, nominal values, units, CasADi vs simulation side) are
``flightval.models.parameters``; the exact sensitivities ``flightval.models.sensitivity``.
docs/uncertainty.md has the formulation.
"""

from flightval.uncertainty.box import BoxBound, ParameterScale, box_bound, largest_scale
from flightval.uncertainty.dispersions import Dispersion, dispersions, validate_uncertainty
from flightval.uncertainty.sampling import sample_parameters, split_parameters

__all__ = [
    "BoxBound",
    "Dispersion",
    "ParameterScale",
    "box_bound",
    "dispersions",
    "largest_scale",
    "sample_parameters",
    "split_parameters",
    "validate_uncertainty",
]
