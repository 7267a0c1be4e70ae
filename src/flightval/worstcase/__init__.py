"""The worst-case search (``flightval worst-case``, docs/worst_case.md).

A seeded optimiser (``scipy.optimize.differential_evolution``) searches a box of flight
conditions, gusts (Dryden intensity and seed, a MIL-F-8785C 1-cosine discrete gust), command
amplitudes and timings (and, once integrated, uncertain model parameters) for the case with
the smallest requirement margin; a Monte Carlo of as many uniform samples is its yardstick.

Modules: ``space`` (dimensions, cases), ``margins`` (verdicts, relative margins), ``problem``
(one evaluation), ``search`` (optimiser, Monte Carlo, executor map), ``setup`` (scenario to
problem), ``run`` (the command's work: run folder, JSON, MCAP log).
"""

from flightval.worstcase.run import WorstCaseResult, run_worst_case
from flightval.worstcase.search import (
    Evaluator,
    ExecutorMap,
    SearchOutcome,
    differential_evolution_search,
    monte_carlo_search,
)
from flightval.worstcase.space import Dimension, SearchSpace, WorstCase

__all__ = [
    "Dimension",
    "Evaluator",
    "ExecutorMap",
    "SearchOutcome",
    "SearchSpace",
    "WorstCase",
    "WorstCaseResult",
    "differential_evolution_search",
    "monte_carlo_search",
    "run_worst_case",
]
