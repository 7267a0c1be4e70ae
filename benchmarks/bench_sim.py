"""Closed-loop simulation speed: compiled CasADi loop vs JSBSim on the same scenario.

Scenario: 60 s at 502 ft/s, 10 000 ft, hand-made pitch-rate PI (``flightval.simulate.handmade``)
at 100 Hz, pitch-rate doublets at 5 s and 30 s, moderate Dryden gusts (MIL-F-8785C medium/high
altitude: sigma 9.4 ft/s, L 1750 ft), the same gust history and seed on both models; CasADi
plant RK4 at 100 Hz, JSBSim at 100 Hz. Times are the best of several repetitions of the whole
``simulate_*`` call (compilation and trim excluded, reported separately). Then Monte Carlo
throughput (CasADi runs of the same scenario, warm process pool) with 1 and 2 workers: each
case carries its trim and controller (no trim or design in the workers); the pickled size of a
case and of a batch is printed.

Run: python benchmarks/bench_sim.py   (last line: RESULT speedup=... casadi_realtime=...)
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

os.environ.setdefault("JSBSIM_DEBUG", "0")

from flightval.models.casadi_f16 import CasadiF16
from flightval.models.jsbsim_f16 import JSBSimF16
from flightval.models.session import ModelSession
from flightval.simulate import Doublet, SimConfig, make_gust, simulate_casadi, simulate_jsbsim
from flightval.simulate.handmade import pitch_rate_pi
from flightval.simulate.montecarlo import make_cases, run_monte_carlo, warm_worker
from flightval.trim import FlightCondition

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


def mc_throughput(workers: int, cfg: SimConfig, n_cases: int, trim) -> float:
    cases = mc_cases(cfg, n_cases, trim)
    with ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=warm_worker,
        initargs=(cases[0],),
    ) as pool:
        run_monte_carlo(cases[: 2 * workers], executor=pool, workers=workers, progress=False)
        res = run_monte_carlo(cases, executor=pool, workers=workers, progress=False)
    assert res.n_ok == n_cases, res.failures[:1]
    return res.runs_per_s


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
    mc_cfg = cfg
    one, batch = mc_cases(mc_cfg, 1, trim)[0], mc_cases(mc_cfg, 6, trim)
    print(
        f"monte carlo case pickled: {len(pickle.dumps(one))} B (a batch of 6: "
        f"{len(pickle.dumps(batch))} B; trim and controller pickled once per batch)"
    )
    for w in (1, 2):
        rate = mc_throughput(w, mc_cfg, 24, trim)
        print(f"monte carlo ({DURATION_S:g} s runs, warm pool): {w} worker(s) {rate:.1f} runs/s")
    print(
        f"RESULT speedup={jsb_wall / cas_wall:.1f} casadi_realtime={DURATION_S / cas_wall:.0f} "
        f"jsbsim_realtime={DURATION_S / jsb_wall:.0f}"
    )


if __name__ == "__main__":
    main()
