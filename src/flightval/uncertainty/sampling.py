"""Random samples of the dispersed parameters, for a Monte Carlo of dispersed aircraft.

:func:`sample_parameters` draws one value per dispersion (docs/uncertainty.md, "Nonlinear
runs"): uniform on the box ``nominal ± half_width`` (``Dispersion.value_bounds``), or Gaussian
``nominal + σ·N(0, 1)`` clipped to the box ``nominal ± coverage_sigma·σ`` (the box the linear
parameter-box verdicts cover; ``validate_uncertainty`` keeps a multiplier's box positive), with
σ and the half-width relative to the nominal for a multiplier, absolute for an additive
parameter. Each parameter draws from its own stream, the child of the case's seed numbered by
the parameter's index in ``PARAMETER_NAMES``: a parameter's value depends only on the seed and
its own dispersion, not on which other parameters are dispersed or in which order.
:func:`split_parameters` separates a sample into the CasADi parameter vector ``p`` (for
``simulate_casadi(..., p=)`` and ``CasadiF16.trim(..., p=)``) and the simulation-side values
(for ``flightval.simulate.config.with_simulation_parameters``).

Pure functions of their arguments: no global random state.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from flightval.models.parameters import PARAMETER_NAMES, parameter, parameter_vector
from flightval.turbulence import child_seed
from flightval.uncertainty.dispersions import Dispersion

__all__ = ["sample_parameters", "split_parameters"]


def _stream(seed: int | np.random.SeedSequence, name: str) -> np.random.Generator:
    """The generator of parameter ``name`` for ``seed``: the seed's child numbered by the
    parameter's index (computed, not spawned: ``seed`` is not changed)."""
    return np.random.default_rng(child_seed(seed, PARAMETER_NAMES.index(name)))


def sample_parameters(
    dispersions: Iterable[Dispersion],
    seed: int | np.random.SeedSequence,
    coverage_sigma: float = 3.0,
) -> dict[str, float]:
    """One random value of every dispersed parameter.

    Parameters
    ----------
    dispersions : the dispersions (``flightval.uncertainty.dispersions(cfg)``)
    seed : the case's seed (a ``SeedSequence``, e.g. ``child_seed(run_seed, k)``, or an int);
        the same seed gives the same values
    coverage_sigma : half-width of a Gaussian's box in σ [-] (the scenario's
        ``[uncertainty] coverage_sigma``); samples beyond it are clipped to the box

    Returns
    -------
    dict
        parameter name -> value [its unit] (multipliers: the multiplier, e.g. 1.03;
        additive: the value, e.g. ``xcg_shift`` in fraction of cbar), in the order of
        ``dispersions``
    """
    out: dict[str, float] = {}
    for d in dispersions:
        par = parameter(d.name)
        lo, hi = d.value_bounds(coverage_sigma)
        rng = _stream(seed, d.name)
        if d.distribution == "uniform":
            value = float(rng.uniform(lo, hi))
        else:
            scale = par.nominal if par.kind == "multiplier" else 1.0
            value = float(np.clip(par.nominal + d.sigma * scale * rng.standard_normal(), lo, hi))
        out[d.name] = value
    return out


def split_parameters(values: Mapping[str, float]) -> tuple[np.ndarray | None, dict[str, float]]:
    """(CasADi parameter vector or None when no CasADi parameter is given, simulation-side
    values) of a sample (``parameter_vector`` order ``CASADI_PARAMETERS``)."""
    model = {k: v for k, v in values.items() if parameter(k).where == "casadi"}
    sim = {k: float(v) for k, v in values.items() if parameter(k).where == "simulation"}
    return (parameter_vector(model) if model else None), sim
