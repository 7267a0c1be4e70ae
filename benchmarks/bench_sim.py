"""Closed-loop simulation speed: compiled CasADi loop vs JSBSim on the same scenario.

Scenario: 60 s at 502 ft/s, 10 000 ft, hand-made pitch-rate PI (``flightval.simulate.handmade``)
at 100 Hz, pitch-rate doublets at 5 s and 30 s, moderate Dryden gusts (MIL-F-8785C medium/high
altitude: sigma 9.4 ft/s, L 1750 ft), the same gust history and seed on both models; CasADi
plant RK4 at 100 Hz, JSBSim at 100 Hz. Times are the best of several repetitions of the whole
``simulate_*`` call (compilation and trim excluded, reported separately).

Then Monte Carlo (CasADi runs of 10 s of the same scenario, doublet at 5 s, warm spawn process
pool made as ``run_monte_carlo`` makes its own, ``flightval.executors.process_pool``: one BLAS
thread per worker; each case carries
its trim and controller, no trim or design in the workers; the records streamed to a JSON-lines
file and into the statistics as in a run):

* ``mc_logged_runs_per_s``: 1 worker, every run writing its full MCAP log;
* ``mc_summary_runs_per_s``: 1 worker, summary logs (``simulation.monte_carlo_log`` default);
* ``mc_speedup_2w``: 200 logged runs on 2 workers vs 1 (each the best of two, interleaved),
  printed beside the machine's capacity
  (``capacity.py``: the same kind of CPU-bound numpy/CasADi work in 2 processes vs 1), the
  bound of any 2-worker speed-up on the machine at that time;
* the memory of the statistics: tracemalloc peak of accumulating 200 and 2000 copies of one
  real record (no simulation), per record, beside the size of one record object.

Run: python benchmarks/bench_sim.py   (last line: RESULT speedup=... casadi_realtime=...
jsbsim_realtime=... mc_logged_runs_per_s=... mc_summary_runs_per_s=... mc_speedup_2w=...
capacity_2p=...)
"""

from __future__ import annotations

import os
import pickle
import sys
import tempfile
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ.setdefault("JSBSIM_DEBUG", "0")

from flightval.executors import process_pool
from flightval.models.casadi_f16 import CasadiF16
from flightval.models.jsbsim_f16 import JSBSimF16
from flightval.models.session import ModelSession
from flightval.simulate import Doublet, SimConfig, make_gust, simulate_casadi, simulate_jsbsim
from flightval.simulate.handmade import pitch_rate_pi
from flightval.simulate.mc_statistics import StatisticsAccumulator
from flightval.simulate.montecarlo import make_cases, run_monte_carlo, warm_worker
from flightval.trim import FlightCondition

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from capacity import capacity

DURATION_S = 60.0
COND = FlightCondition(vt_fps=502.0, alt_ft=10000.0, xcg=0.35)
COMMANDS = (Doublet("q", 0.05, 5.0, 1.0), Doublet("q", -0.05, 30.0, 1.0))


def best_of(fn, n: int) -> tuple[float, float, Any]:
    """Best wall and best CPU (process) time of n calls, and the last result."""
    best, best_cpu, out = float("inf"), float("inf"), None
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu, out


def mc_cases(cfg: SimConfig, n_cases: int, trim) -> list:
    """Monte Carlo cases of the benchmark scenario, each carrying ``trim``."""
    return make_cases(
        [COND],
        pitch_rate_pi(),
        n_seeds=n_cases,
        root_seed=1,
        config=cfg,
        commands=COMMANDS,
        trim=trim,
    )


#: Monte Carlo runs: 10 s, one doublet.
MC_DURATION_S = 10.0
MC_COMMANDS = (Doublet("q", 0.05, 5.0, 1.0),)


def mc_logged_cases(cfg: SimConfig, n_cases: int, trim, log_dir: Path | None, mode: str):
    """Cases of 10 s runs, each writing its log in ``log_dir`` as ``mode`` (None: no log)."""
    cases = make_cases(
        [COND],
        pitch_rate_pi(),
        n_seeds=n_cases,
        root_seed=1,
        config=cfg,
        commands=MC_COMMANDS,
        trim=trim,
    )
    if log_dir is None:
        return cases
    return [replace(c, log_path=str(log_dir / f"{c.case_id}.mcap"), log_mode=mode) for c in cases]


def mc_throughput(
    workers: int, cfg: SimConfig, n_cases: int, trim, mode: str = "full"
) -> tuple[float, Any]:
    """Runs per second of a sweep on a warm pool of ``workers`` (logs as ``mode``: 'full',
    'summary' or 'none'), and its result."""
    with tempfile.TemporaryDirectory(prefix="bench-mc-") as tmp:
        log_dir = None if mode == "none" else Path(tmp) / "logs"
        cases = mc_logged_cases(cfg, n_cases, trim, log_dir, mode)
        with process_pool(workers, warm_worker, (cases[0],)) as pool:
            warm = cases[: 2 * workers]
            run_monte_carlo(warm, executor=pool, workers=workers, progress=False)
            res = run_monte_carlo(
                cases,
                executor=pool,
                workers=workers,
                progress=False,
                records_path=Path(tmp) / "records.jsonl",
            )
    assert res.n_ok == n_cases, res.statistics.groups[0].failed[:1]
    return res.runs_per_s, res


def accumulation_peak(n: int, record) -> int:
    """tracemalloc peak [bytes] of accumulating ``n`` copies of ``record`` (case indices 0..n-1)."""
    tracemalloc.start()
    acc = StatisticsAccumulator()
    for i in range(n):
        acc.add(i, record)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def mc_memory(record) -> tuple[float, int]:
    """Bytes per record of the statistics accumulation (2000 vs 200 records) and the pickled
    size of one record [bytes]."""
    small, large = accumulation_peak(200, record), accumulation_peak(2000, record)
    return (large - small) / 1800, len(pickle.dumps(record))


def main() -> None:
    with ModelSession() as session:
        run(session)


def run(session: ModelSession) -> None:
    """The benchmark, with compiled loops and the JSBSim aircraft folder kept in ``session``."""
    cfg = SimConfig(duration_s=DURATION_S, dt_s=0.01)
    model = CasadiF16()
    trim = model.trim(COND)
    ctrl = pitch_rate_pi()
    gust = make_gust(COND.vt_fps, COND.alt_ft, cfg, seed=2026, intensity="moderate")
    print(
        f"gust: {gust.info['params']['source']}, sigma_w {gust.info['params']['sigma_w_fps']} "
        f"ft/s, L {gust.info['params']['L_w_ft']} ft"
    )

    t0 = time.perf_counter()
    first = simulate_casadi(
        model, trim, ctrl, cfg, commands=COMMANDS, gust=gust, seed=7, session=session
    )
    print(f"casadi first run (build + JIT {first.info['jit']}): {time.perf_counter() - t0:.2f} s")
    cas_wall, cas_cpu, rc = best_of(
        lambda: simulate_casadi(
            model, trim, ctrl, cfg, commands=COMMANDS, gust=gust, seed=7, session=session
        ),
        7,
    )
    jsb = JSBSimF16(dt_s=cfg.dt_s, session=session)
    jtrim = jsb.trim(COND)
    jsb_wall, jsb_cpu, rj = best_of(
        lambda: simulate_jsbsim(
            jsb, COND, ctrl, cfg, commands=COMMANDS, gust=gust, seed=7, trim=jtrim
        ),
        3,
    )
    assert not rc.departed and not rj.departed, (rc.departure_reason, rj.departure_reason)
    print(f"machine load average (1 min): {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for name, r, wall, cpu in (
        ("casadi", rc, cas_wall, cas_cpu),
        ("jsbsim", rj, jsb_wall, jsb_cpu),
    ):
        print(
            f"{name:7s} wall {wall * 1e3:8.1f} ms (cpu {cpu * 1e3:7.1f} ms)  "
            f"realtime x{DURATION_S / wall:6.0f} (cpu x{DURATION_S / cpu:6.0f})  "
            f"rms q {r.rms_deviation('q'):.4f} rad/s  rms nz {r.rms_deviation('nz'):.3f} g"
        )
    mc_cfg = SimConfig(duration_s=MC_DURATION_S, dt_s=0.01)
    one, batch = mc_cases(mc_cfg, 1, trim)[0], mc_cases(mc_cfg, 6, trim)
    print(
        f"monte carlo case pickled: {len(pickle.dumps(one))} B (a batch of 6: "
        f"{len(pickle.dumps(batch))} B; trim and controller pickled once per batch)"
    )
    logged, _ = mc_throughput(1, mc_cfg, 120, trim, "full")
    summary, _ = mc_throughput(1, mc_cfg, 200, trim, "summary")
    nolog, _ = mc_throughput(1, mc_cfg, 200, trim, "none")
    print(
        f"monte carlo ({MC_DURATION_S:g} s runs, 1 worker, warm pool): full logs {logged:.1f} "
        f"runs/s, summary logs {summary:.1f} runs/s, no log {nolog:.1f} runs/s"
    )
    cap = capacity(n=2)
    print(cap.text())
    one_w = two_w = 0.0
    for _ in range(2):  # interleaved, best of two each: the load of the machine moves
        one_w = max(one_w, mc_throughput(1, mc_cfg, 200, trim, "full")[0])
        two_w = max(two_w, mc_throughput(2, mc_cfg, 200, trim, "full")[0])
    print(
        f"monte carlo 200 logged runs: 1 worker {one_w:.1f} runs/s, 2 workers {two_w:.1f} "
        f"runs/s: speed-up {two_w / one_w:.2f} (machine capacity {cap.ratio:.2f})"
    )
    rec = mc_memory_record(mc_cfg, trim)
    per_record, rec_size = mc_memory(rec)
    print(
        f"monte carlo statistics memory: {per_record:.0f} B per record accumulated "
        f"(200 -> 2000 records; {len(rec.metrics or {})} metrics), a record object pickles to "
        f"{rec_size} B and is not kept"
    )
    print(
        f"RESULT speedup={jsb_wall / cas_wall:.1f} casadi_realtime={DURATION_S / cas_wall:.0f} "
        f"jsbsim_realtime={DURATION_S / jsb_wall:.0f} mc_logged_runs_per_s={logged:.1f} "
        f"mc_summary_runs_per_s={summary:.1f} mc_speedup_2w={two_w / one_w:.2f} "
        f"capacity_2p={cap.ratio:.2f} mc_stats_bytes_per_record={per_record:.0f}"
    )


def mc_memory_record(cfg: SimConfig, trim):
    """One real record (a 10 s run in this process) for the memory measurement."""
    from flightval.simulate.montecarlo import run_case

    with ModelSession() as session:
        return run_case(mc_logged_cases(cfg, 1, trim, None, "none")[0], session=session)


if __name__ == "__main__":
    main()
