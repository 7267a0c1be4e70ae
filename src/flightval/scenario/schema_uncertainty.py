"""The ``[uncertainty]`` table: schema (``UNCERTAINTY``) and typed sections (``UncertaintyConfig``).

Each ``[[uncertainty.parameter]]`` entry disperses one parameter of
``flightval.models.parameters`` (uniform ``half_width`` or Gaussian ``sigma``: relative for a
multiplier, absolute for an additive parameter); the linear parameter-box check
(``flightval.uncertainty``, docs/uncertainty.md) takes a Gaussian one at ``coverage_sigma``
standard deviations. Cross-key rules (one entry per parameter, the key its distribution uses)
are checked before work starts (``flightval.uncertainty.dispersions.validate_uncertainty``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

from flightval.scenario.choices import Distribution, ParameterName
from flightval.scenario.spec import Key, Table

__all__ = ["UNCERTAINTY", "UncertainParameterConfig", "UncertaintyConfig"]

#: ``[uncertainty]``.
UNCERTAINTY = Table(
    {
        "coverage_sigma": Key(
            "float",
            default=3.0,
            positive=True,
            max=6.0,
            doc="box half-width of a Gaussian dispersion in standard deviations [-]",
        ),
        "parameter": Table(
            {
                "name": Key(
                    "str",
                    choices=get_args(ParameterName),
                    doc="model parameter dispersed (docs/uncertainty.md)",
                ),
                "distribution": Key(
                    "str",
                    default="uniform",
                    choices=get_args(Distribution),
                    doc="uniform on nominal +- half_width, or Gaussian with sigma",
                ),
                "half_width": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="uniform half-width: fraction of nominal for a multiplier (0.1 = "
                    "+-10 %), else in the parameter's unit (xcg_shift [fraction cbar], "
                    "actuator_delay_s [s])",
                ),
                "sigma": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="Gaussian standard deviation, same units as half_width",
                ),
            },
            many=True,
        ),
    }
)


@dataclass(frozen=True)
class UncertainParameterConfig:
    """One ``[[uncertainty.parameter]]`` entry.

    Attributes
    ----------
    name : model parameter dispersed (``flightval.models.parameters.PARAMETER_NAMES``)
    distribution : 'uniform' or 'gaussian'
    half_width : uniform half-width [fraction of nominal for a multiplier, else its unit]
    sigma : Gaussian standard deviation [same units]
    """

    name: ParameterName
    distribution: Distribution
    half_width: float
    sigma: float


@dataclass(frozen=True)
class UncertaintyConfig:
    """``[uncertainty]``: dispersions of named model parameters.

    Attributes
    ----------
    coverage_sigma : box half-width of a Gaussian dispersion in standard deviations [-]
    parameter : the dispersed parameters, in file order (empty: no parameter-box check)
    """

    coverage_sigma: float
    parameter: tuple[UncertainParameterConfig, ...]

    @property
    def enabled(self) -> bool:
        """Whether any parameter is dispersed."""
        return bool(self.parameter)
