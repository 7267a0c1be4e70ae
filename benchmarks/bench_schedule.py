"""Benchmark: gain schedules designed and checked with 1 worker and with 2 workers, beside what
the machine gives two processes.

The work of ``flightval schedule`` on a scenario with both F-16 controllers (pitch-rate CAS by
LQ output feedback and the lateral turn coordinator by LQG/LTR): trim, linearise and design at
every node, every neighbour pair checked both ways with the midpoint trimmed, the
CasADi-vs-JSBSim model-form check at every node, default frequency grid, no refinement (so the
work does not depend on the outcome), on two grids:

* 6 x 4: VT 400..900 ft/s (100 ft/s) x altitude 0..15000 ft (5000 ft);
* 12 x 6: VT 400..950 ft/s (50 ft/s) x altitude 0..15000 ft (3000 ft).

``workers=1`` runs in this process (with one BLAS thread, as the workers); ``workers=2`` is
one spawn ``ProcessPoolExecutor`` (``flightval.schedule.make_executor``: one BLAS thread per
worker, models built once per worker) for both schedules, run together (``run_schedules``),
its start-up (imports and model builds in each worker) included in the time. The results of
the two runs are compared: identical for everything from the CasADi model, to 1e-6 relative
for the JSBSim model-form numbers.

The machine's capacity (``benchmarks/capacity.py``) is measured on the same kind of work
(:func:`node_work`: designs at four nodes, a pair check and a model-form check, in 2 spawned
processes together vs 1 alone, one BLAS thread each, best of 2), before and after the timed
runs (``capacity_2p`` is the mean): read the speed-ups against it, not against 2.

The 6 x 4 grid (about 20 s on one worker) is timed as ``--repeat`` pairs (default 3) of a
1-worker and a 2-worker run back to back, and its speed-up is the median of the pairs' ratios:
on this shared 2-core machine one pair's ratio moves by +-0.2 with the neighbours' load (seen:
1.43 to 2.00 within half an hour). The 12 x 6 grid is timed once.

Run: ``python benchmarks/bench_schedule.py`` (both grids, about 4 minutes on 2 idle cores;
``--quick``: the 6 x 4 grid only, speedup_12x6=nan). Last line:
``RESULT speedup_6x4=<median of 1 worker / 2 workers> speedup_12x6=<same, one pair>
capacity_2p=<machine> seconds=<2 workers, 6x4, median pair> speedup=<speedup_6x4>
identical=<1: the results of 1 and 2 workers agree; 0: they differ, exit status 1>``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace

from flightval.schedule import ScheduleSettings, make_executor, run_schedules
from flightval.serialize import to_jsonable

BASE = ScheduleSettings(
    vt_fps=(400.0, 500.0, 600.0, 700.0, 800.0, 900.0),
    alt_ft=(0.0, 5000.0, 10000.0, 15000.0),
    recipe="pitch_rate_cas",
    refine=False,
    model_form=True,
)
SETTINGS = (BASE, replace(BASE, recipe="lateral_ltr"))
LARGE = tuple(
    replace(
        s,
        vt_fps=tuple(400.0 + 50.0 * k for k in range(12)),
        alt_ft=tuple(3000.0 * k for k in range(6)),
    )
    for s in SETTINGS
)


def node_work() -> None:
    """The capacity probe: one schedule's work in small (designs at four nodes of a VT column,
    a pair check and a model-form check), about 1.5 s on one core."""
    from flightval.schedule.check import check_pair, model_form_point
    from flightval.schedule.points import design_batch
    from flightval.schedule.refine import base_spec

    s = SETTINGS[1]
    base = base_spec(s)
    nodes = design_batch({**base, "points": [(500.0, a) for a in BASE.alt_ft], "warm": None})
    extra = {"omega_rps": s.omega_rps}
    check_pair({**base, **extra, "i": nodes[0].point_data(), "j": nodes[1].point_data()})
    model_form_point({**base, **extra, "point": nodes[0].point_data()})


def timed(settings: tuple[ScheduleSettings, ...], workers: int):
    t0 = time.perf_counter()
    executor = make_executor(workers, models=("casadi", "jsbsim")) if workers > 1 else None
    try:
        results = run_schedules(settings, executor=executor)
    finally:
        if executor is not None:
            executor.shutdown(wait=True)
    return time.perf_counter() - t0, results


def differences(a, b, path: str = "") -> list[str]:
    """Paths where two JSON-like objects differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in a for d in differences(a[k], b.get(k), f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def _close(diff: str, rtol: float = 1e-6) -> bool:
    """A numeric difference within rtol (used for the JSBSim model-form numbers only)."""
    try:
        a, b = (float(x) for x in diff.rsplit(": ", 1)[1].split(" != "))
    except ValueError:
        return False
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def compare(
    name: str, settings: tuple[ScheduleSettings, ...], repeat: int = 1
) -> tuple[float, float, list[str]]:
    """Time ``settings`` with 1 and 2 workers, ``repeat`` pairs of runs one after the other;
    (speed-up [-]: the median over the pairs of t1 / t2, t2 [s] of that pair, differences not
    allowed). Each pair is timed back to back, so that a change of the machine's load between
    pairs moves both of its runs."""
    pairs = []
    bad: list[str] = []
    jsbsim: list[str] = []
    for k in range(repeat):
        t1, r1 = timed(settings, 1)
        t2, r2 = timed(settings, 2)
        pairs.append((t1 / t2, t1, t2))
        diffs = [
            d
            for a, b in zip(r1, r2, strict=True)
            for d in differences(
                to_jsonable(a.to_dict()), to_jsonable(b.to_dict()), a.settings.label
            )
        ]
        # JSBSim's trim+linearisation differs at the 1e-12 level with the history of the
        # process it runs in (seen between runs, not reproducible on demand): model-form
        # numbers are compared to 1e-6 relative, everything from the CasADi model must be
        # identical.
        jsbsim += [d for d in diffs if ".model_form." in d]
        bad += [d for d in diffs if not (".model_form." in d and _close(d))]
        if k == 0:
            for r in r1:
                print(
                    f"{r.settings.recipe} {name}: {sum(p.ok for p in r.points)} points "
                    f"designed, {len(r.pairs)} pair checks, passed {r.passed}",
                    file=sys.stderr,
                )
        print(
            f"{name} pair {k + 1}/{repeat}: 1 worker {t1:.2f} s, 2 workers {t2:.2f} s, "
            f"speed-up {t1 / t2:.2f}",
            file=sys.stderr,
        )
    pairs.sort()
    speedup, _, t2 = pairs[len(pairs) // 2]
    spread = f" (pairs: {', '.join(f'{p[0]:.2f}' for p in pairs)})" if repeat > 1 else ""
    print(
        f"{name}: speed-up {speedup:.2f}, the median of {repeat}{spread}; results identical: "
        f"{not bad} ({len(jsbsim)} JSBSim model-form numbers differ by <= 1e-6 relative)",
        file=sys.stderr,
    )
    return speedup, t2, bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the 6 x 4 grid only")
    parser.add_argument(
        "--repeat", type=int, default=3, help="pairs of 6 x 4 runs, median taken (default 3)"
    )
    args = parser.parse_args(argv)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from capacity import capacity

    load0 = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    # warm-up in this process (imports, model builds) so the 1-worker run is not charged for it
    run_schedules([replace(s, vt_fps=(500.0, 600.0), alt_ft=(0.0,)) for s in SETTINGS])
    caps = [capacity("bench_schedule:node_work", n=2, repeat=2)]
    print(caps[0].text(), file=sys.stderr)
    speedup, t2, bad = compare("6x4", SETTINGS, repeat=args.repeat)
    speedup_large = math.nan
    if not args.quick:
        speedup_large, _, bad_large = compare("12x6", LARGE)
        bad += bad_large
    # measured again after the runs: the load of a shared machine moves
    caps.append(capacity("bench_schedule:node_work", n=2, repeat=2))
    print(caps[1].text(), file=sys.stderr)
    cap_2p = sum(c.ratio for c in caps) / len(caps)
    print(
        f"speed-ups 6x4 {speedup:.2f}, 12x6 {speedup_large:.2f} against a machine capacity of "
        f"{cap_2p:.2f} (mean of before and after): {speedup / cap_2p:.0%} and "
        f"{speedup_large / cap_2p:.0%} of what two processes get here",
        file=sys.stderr,
    )
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"cpus {os.cpu_count()}, load average before/after: {load0} / {load}", file=sys.stderr)
    if bad:
        print("results differ between 1 and 2 workers:", *bad[:10], sep="\n", file=sys.stderr)
    print(
        f"RESULT speedup_6x4={speedup:.2f} speedup_12x6={speedup_large:.2f} "
        f"capacity_2p={cap_2p:.2f} seconds={t2:.2f} speedup={speedup:.2f} "
        f"identical={int(not bad)}"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
