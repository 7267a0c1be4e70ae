"""Dispersions of named model parameters: the scenario's ``[uncertainty]`` section as data.

A dispersion is uniform on ``nominal ± half_width`` or Gaussian with standard deviation
``sigma``; for a multiplier both are relative (fractions of the nominal multiplier 1), for an
additive parameter absolute in its unit (``flightval.models.parameters``). The linear box
takes the half-width of a uniform dispersion and ``coverage_sigma · sigma`` of a Gaussian one
(3σ by default: 99.7 % of each parameter's samples inside).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from flightval.models.parameters import parameter

__all__ = ["MIN_MULTIPLIER", "Dispersion", "dispersions", "validate_uncertainty"]

#: Multipliers stay at least this fraction of nominal in a box at scale 1 (checked when the
#: scenario is read) and in the covered-scale search (``flightval.uncertainty.point``) [-].
MIN_MULTIPLIER = 0.1


@dataclass(frozen=True)
class Dispersion:
    """One parameter's dispersion.

    Attributes
    ----------
    name : parameter name (``flightval.models.parameters.PARAMETER_NAMES``)
    distribution : 'uniform' or 'gaussian'
    half_width : uniform half-width [dispersion unit of the parameter]
    sigma : Gaussian standard deviation [dispersion unit of the parameter]
    """

    name: str
    distribution: Literal["uniform", "gaussian"]
    half_width: float = 0.0
    sigma: float = 0.0

    def box_half_width(self, coverage_sigma: float = 3.0) -> float:
        """Half-width of the linear box [parameter unit]: ``half_width`` (uniform) or
        ``coverage_sigma * sigma`` (Gaussian), times the nominal for a multiplier."""
        spread = self.half_width if self.distribution == "uniform" else coverage_sigma * self.sigma
        par = parameter(self.name)
        return spread * (par.nominal if par.kind == "multiplier" else 1.0)

    def value_bounds(self, coverage_sigma: float = 3.0) -> tuple[float, float]:
        """The box of the parameter's value, nominal ± ``box_half_width`` [parameter unit]
        (e.g. (0.94, 1.06) for ``mass`` with sigma 0.02 at 3 sigma): the range a search or a
        sampler takes, in the values ``flightval.models.parameters.parameter_vector`` takes."""
        nominal, half = parameter(self.name).nominal, self.box_half_width(coverage_sigma)
        return nominal - half, nominal + half


def _entries(cfg: Any) -> tuple[Any, ...]:
    return tuple(cfg["parameter"] if isinstance(cfg, Mapping) else cfg.parameter)


def dispersions(cfg: Any) -> tuple[Dispersion, ...]:
    """The dispersions of an ``[uncertainty]`` table (typed ``UncertaintyConfig`` or the
    validated plain dict)."""

    def get(e: Any, key: str) -> Any:
        return e[key] if isinstance(e, Mapping) else getattr(e, key)

    return tuple(
        Dispersion(get(e, "name"), get(e, "distribution"), get(e, "half_width"), get(e, "sigma"))
        for e in _entries(cfg)
    )


def validate_uncertainty(sc: Any) -> None:
    """Cross-key checks of ``[uncertainty]`` (``Scenario.error`` messages: FILE:LINE, key,
    allowed values): each parameter once; a uniform dispersion needs ``half_width`` > 0, a
    Gaussian one ``sigma`` > 0 (and not the other key); a multiplier's box stays positive.

    Raises
    ------
    InputError
        On the first problem found.
    """
    cfg = sc.config.uncertainty
    seen: dict[str, int] = {}
    for i, e in enumerate(cfg.parameter):
        where = f"uncertainty.parameter[{i}]"
        if e.name in seen:
            raise sc.error(
                f"{where}.name",
                f"{e.name!r} is dispersed twice (also uncertainty.parameter[{seen[e.name]}])",
                "each parameter in one [[uncertainty.parameter]] entry",
            )
        seen[e.name] = i
        need, other = (
            ("half_width", "sigma") if e.distribution == "uniform" else ("sigma", "half_width")
        )
        if not getattr(e, need) > 0:
            raise sc.error(
                f"{where}.{need}",
                f"a {e.distribution} dispersion needs {need} > 0",
                f"{need} > 0 [{parameter(e.name).dispersion_unit}]",
            )
        if getattr(e, other) != 0:
            raise sc.error(
                f"{where}.{other}",
                f"{other} is not used by a {e.distribution} dispersion",
                f"{need} only (or distribution = "
                f"{'gaussian' if e.distribution == 'uniform' else 'uniform'})",
            )
        par = parameter(e.name)
        span = Dispersion(e.name, e.distribution, e.half_width, e.sigma).box_half_width(
            cfg.coverage_sigma
        )
        if par.kind == "multiplier" and span > (1.0 - MIN_MULTIPLIER) * par.nominal:
            raise sc.error(
                f"{where}.{need}",
                f"the box {par.nominal:g} ± {span:g} of multiplier {e.name!r} comes within "
                f"{MIN_MULTIPLIER:g} of 0 (coverage_sigma = {cfg.coverage_sigma:g}), where the "
                "covered-scale search stops below scale 1",
                f"a relative spread of at most {1.0 - MIN_MULTIPLIER:g} (half_width, or "
                "coverage_sigma * sigma)",
            )
