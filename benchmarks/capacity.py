"""The machine's parallel capacity: the same CPU-bound work in N independent processes at once
vs in one process alone.

``capacity("module:function", n=2)`` runs ``function()`` (importable, no arguments) in one
spawned process alone, then in ``n`` spawned processes together (each warmed up by one call
first, then released at a barrier and timed); ``Capacity.ratio`` = sum_i(t_alone / t_i) is the
speed-up ``n`` workers can have at best on this machine now (``n`` on idle cores; less when
other jobs share them): print it beside a measured speed-up. Without a target the work is
:func:`numpy_casadi_work` (a 16 x 16 matrix exponential, small matrix products and a CasADi SX
function, the kinds of work a closed-loop run does). Every process runs with one BLAS thread
(``OMP_NUM_THREADS`` etc. = 1 in its environment before numpy is imported).

Import from a benchmark (``from capacity import capacity``; the benchmarks folder is the
script's folder, on ``sys.path``, also in spawned processes) or run it:
``python benchmarks/capacity.py`` prints ``RESULT capacity_2p=...``.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import time
from dataclasses import dataclass

THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: Units of :func:`numpy_casadi_work` per call (about 0.5 s on one core).
UNITS = 400
DEFAULT_TARGET = "capacity:numpy_casadi_work"


def numpy_casadi_work(units: int = UNITS) -> None:
    """CPU-bound numpy + scipy + CasADi work of about 0.5 s on one core."""
    import casadi as ca
    import numpy as np
    from scipy.linalg import expm

    x = ca.SX.sym("x", 13)
    expr = ca.vertcat(*[ca.sin(x[i]) * ca.exp(-(x[(i + 1) % 13] ** 2)) for i in range(13)])
    f = ca.Function("f", [x], [expr])
    rng = np.random.default_rng(0)
    a = rng.standard_normal((16, 16)) * 0.1
    b = rng.standard_normal((8, 8))
    v = np.linspace(0.0, 1.0, 13)
    for _ in range(units):
        expm(a)
        c = b
        for _ in range(20):
            c = c @ b * 0.1
        for _ in range(40):
            v = np.asarray(f(v)).ravel() + 0.01


def _resolve(target: str):
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def _timed(target: str, barrier, out) -> None:
    fn = _resolve(target)
    fn()  # warm-up: imports, model builds
    barrier.wait()
    t0 = time.perf_counter()
    fn()
    out.put(time.perf_counter() - t0)


def _run(target: str, n: int) -> list[float]:
    ctx = multiprocessing.get_context("spawn")
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        barrier, out = ctx.Barrier(n), ctx.Queue()
        procs = [ctx.Process(target=_timed, args=(target, barrier, out)) for _ in range(n)]
        for p in procs:
            p.start()
        times = [out.get(timeout=600) for _ in procs]
        for p in procs:
            p.join()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return times


@dataclass(frozen=True)
class Capacity:
    """``n`` processes together vs one alone on the same work (times [s])."""

    target: str
    n: int
    alone_s: float
    together_s: tuple[float, ...]

    @property
    def ratio(self) -> float:
        """Throughput of the ``n`` processes together over one alone: sum_i(t_alone / t_i)."""
        return sum(self.alone_s / t for t in self.together_s)

    def text(self) -> str:
        together = ", ".join(f"{t:.2f}" for t in self.together_s)
        return (
            f"machine capacity: {self.n} processes together do {self.ratio:.2f}x the work of one "
            f"alone ({self.target}: alone {self.alone_s:.2f} s, together {together} s; load "
            f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)"
        )


def capacity(target: str | None = None, n: int = 2, repeat: int = 3) -> Capacity:
    """:class:`Capacity` of ``target`` ('module:function', default :func:`numpy_casadi_work`)
    with ``n`` processes (the best of ``repeat`` measurements of each)."""
    target = target or DEFAULT_TARGET
    alone = min(_run(target, 1)[0] for _ in range(repeat))
    together = min((tuple(_run(target, n)) for _ in range(repeat)), key=max)
    return Capacity(target, n, alone, together)


if __name__ == "__main__":
    cap = capacity()
    print(cap.text())
    print(f"RESULT capacity_2p={cap.ratio:.2f}")
