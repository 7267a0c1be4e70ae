"""The optimiser and the Monte Carlo of the worst-case search, on any executor.

The search minimises the worst relative margin of a case over the box of the search space
with ``scipy.optimize.differential_evolution`` (Storn & Price, J. Global Optimization 11,
1997): seeded (``seed``), ``updating="deferred"`` (a whole generation is evaluated at once,
through the executor), ``polish=False`` (the objective is a simulation: no gradient polish),
integer dimensions through ``integrality``. A generation goes out as batches of points
(:class:`ExecutorMap`); every evaluation depends only on its point, so the result is the same
on 1 worker, on 2, or on a Dask cluster. The Monte Carlo evaluates the same number of uniform
points of the box, drawn from ``numpy.random.SeedSequence(seed, spawn_key=(1,))``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.models.session import ModelSession
from flightval.worstcase.problem import (
    FAILED_MARGIN,
    Evaluation,
    WorstCaseProblem,
    finite_margin,
)
from flightval.worstcase.space import SearchSpace

__all__ = [
    "Evaluator",
    "ExecutorMap",
    "SearchOutcome",
    "de_evaluations",
    "differential_evolution_search",
    "monte_carlo_search",
]


class Evaluator:
    """The picklable objective: point of the box -> :class:`Evaluation` (``full``) or its
    margin [-] (what the optimiser minimises).

    Evaluated in a worker, it uses the worker process's session
    (``flightval.models.session.worker_session``); in this process, the ``session`` given
    (not pickled).
    """

    def __init__(
        self,
        problem: Any,
        *,
        full: bool = False,
        session: ModelSession | None = None,
    ) -> None:
        self.problem = problem
        self.full = full
        self.session = session

    def __getstate__(self) -> dict:
        return {"problem": self.problem, "full": self.full, "session": None}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    def __call__(self, x: Sequence[float]) -> Any:
        ev = self.problem.evaluate(x, self.session)
        if self.full:
            return ev
        return finite_margin(ev)


def _map_chunk(func: Callable[[Any], Any], items: list) -> list:
    """The task sent to a worker: ``func`` over a batch of points, in order."""
    return [func(x) for x in items]


class ExecutorMap:
    """``map(func, iterable)`` on an executor, results in input order (the ``workers=``
    callable of ``differential_evolution``).

    The points go out as ``batches_per_worker`` batches per worker (fewer task round trips;
    the order of completion does not matter). Without an executor, the points are evaluated in
    this process. ``on_done(k)`` is called with the number of points of each finished batch
    (progress).

    Attributes
    ----------
    count : points evaluated so far [-]
    """

    def __init__(
        self,
        executor: Executor | None,
        n_workers: int = 1,
        *,
        batches_per_worker: int = 4,
        on_done: Callable[[int], None] | None = None,
    ) -> None:
        self.executor = executor
        self.n_batches = max(1, int(n_workers) * int(batches_per_worker))
        self.on_done = on_done
        self.count = 0

    def __call__(self, func: Callable[[Any], Any], iterable: Iterable[Any]) -> list:
        items = list(iterable)
        self.count += len(items)
        if self.executor is None:
            out = []
            for x in items:
                out.append(func(x))
                if self.on_done is not None:
                    self.on_done(1)
            return out
        parts = [p for p in np.array_split(np.arange(len(items)), self.n_batches) if p.size]
        futures = {
            self.executor.submit(_map_chunk, func, [items[i] for i in p]): k
            for k, p in enumerate(parts)
        }
        results: list[list | None] = [None] * len(parts)
        try:
            for fut in as_completed(futures):
                k = futures[fut]
                results[k] = fut.result()
                if self.on_done is not None:
                    self.on_done(len(parts[k]))
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
        return [v for chunk in results for v in (chunk or [])]


@dataclass(frozen=True)
class SearchOutcome:
    """The worst point a search found.

    Attributes
    ----------
    method : 'differential_evolution' or 'monte_carlo' / 'random'
    x : the point [dimension units]
    margin : its worst relative margin [-]
    evaluations : evaluations made [-]
    generations : generations (differential evolution; 0 otherwise) [-]
    failed : evaluations that could not be flown [-]
    history : best margin after each generation (differential evolution) [-]
    message : the optimiser's message
    """

    method: str
    x: tuple[float, ...]
    margin: float
    evaluations: int
    generations: int = 0
    failed: int = 0
    history: tuple[float, ...] = ()
    message: str = ""
    margins: tuple[float, ...] = field(default=(), repr=False)

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "x": list(self.x),
            "margin": self.margin,
            "evaluations": self.evaluations,
            "generations": self.generations,
            "failed_evaluations": self.failed,
            "history": list(self.history),
            "message": self.message,
        }


def de_evaluations(n_dims: int, popsize: int, maxiter: int) -> int:
    """Evaluations of a differential-evolution run that uses every generation [-]: the
    initial population and ``maxiter`` generations of ``popsize * n_dims`` points each."""
    return int(popsize) * int(n_dims) * (int(maxiter) + 1)


def differential_evolution_search(
    objective: Callable[[Any], float],
    space: SearchSpace,
    mapper: ExecutorMap,
    *,
    seed: int,
    maxiter: int,
    popsize: int,
    tol: float = 0.0,
) -> SearchOutcome:
    """Minimise ``objective`` over the box of ``space`` by seeded differential evolution
    (module docstring); the generations go through ``mapper``."""
    from scipy.optimize import differential_evolution

    values: list[float] = []
    history: list[float] = []

    def recording_map(func, iterable):
        out = mapper(func, iterable)
        values.extend(float(v) for v in out)
        return out

    def callback(intermediate_result) -> None:
        history.append(float(intermediate_result.fun))

    res = differential_evolution(
        objective,
        space.bounds,
        seed=int(seed),
        maxiter=int(maxiter),
        popsize=int(popsize),
        tol=float(tol),
        atol=0.0,
        polish=False,
        updating="deferred",
        workers=recording_map,
        integrality=space.integrality if space.integrality.any() else None,
        init="latinhypercube",
        callback=callback,
    )
    return SearchOutcome(
        method="differential_evolution",
        x=tuple(float(v) for v in res.x),
        margin=float(res.fun),
        evaluations=int(res.nfev),
        generations=int(res.nit),
        failed=sum(1 for v in values if v >= FAILED_MARGIN),
        history=tuple(history),
        message=str(res.message),
        margins=tuple(values),
    )


def monte_carlo_search(
    problem: WorstCaseProblem,
    mapper: ExecutorMap,
    n: int,
    seed: int,
    *,
    stream: int = 1,
    session: ModelSession | None = None,
    method: str = "monte_carlo",
) -> tuple[SearchOutcome, list[Evaluation]]:
    """The worst of ``n`` uniform points of the box (``SeedSequence(seed, spawn_key=
    (stream,))``), evaluated through ``mapper``; also every evaluation, in sample order."""
    space = problem.space
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(stream),))
    points = space.uniform_samples(int(n), ss)
    evals: list[Evaluation] = mapper(Evaluator(problem, full=True, session=session), points)
    margins = [finite_margin(e) for e in evals]
    k = int(np.argmin(margins)) if margins else 0
    return (
        SearchOutcome(
            method=method,
            x=tuple(float(v) for v in points[k]) if len(points) else (),
            margin=float(margins[k]) if margins else math.inf,
            evaluations=len(evals),
            failed=sum(1 for e in evals if e.failed),
            margins=tuple(margins),
        ),
        evals,
    )
