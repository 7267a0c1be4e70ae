"""CLI: ``flightval schedule SCENARIO.toml [--json] [--workers N | --scheduler ADDR] [--out DIR]``.

Designs every ``[[design]]`` recipe of the scenario over its envelope grid, checks the gain
schedule between neighbouring points (ΔA/ΔB/ΔC bound, exact closed loops, optionally CasADi vs
JSBSim) and refines where it fails (``flightval.schedule``). The schedules of the scenario run
together through one executor: this process (``--workers 1``), a spawn process pool
(``--workers N``) or a Dask cluster (``--scheduler tcp://HOST:PORT``, contacted before any
work). Exit 0 when every check passes, 1 when any fails, 2 on bad input (scenario errors, bad
flags, a scheduler that does not answer).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flightval.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    add_executor_flags,
    add_json_flag,
    add_set_flag,
    emit,
    parse_overrides,
)

SCHEDULER_HELP = (
    "Dask scheduler address: the node designs, pair checks and model-form checks run on that "
    "cluster (distributed.Client(address).get_executor()); contacted (5 s timeout) before any "
    "work starts, exit 2 when nothing answers"
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``flightval schedule``."""
    p = subparsers.add_parser(
        "schedule",
        help="design a gain schedule over the envelope and check its robustness",
        description=(
            "Trim, linearise and design at every envelope point of the scenario, tabulate the "
            "gains, check each point's controller against its neighbours (parameter-variation "
            "bound sigma_max(T) < 1/m, exact closed loops at the neighbour and the midpoint, "
            "CasADi vs JSBSim when asked) and refine the grid where a check fails."
        ),
    )
    p.add_argument("scenario", metavar="SCENARIO.toml", help="scenario file")
    add_executor_flags(
        p,
        workers_help="local worker processes for the design and checks at the nodes (default "
        "1: in this process); not used with --scheduler",
        scheduler_help=SCHEDULER_HELP,
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="new or empty folder for plots and JSON (default: a new folder "
        "<output.log_dir>/schedule_<scenario name>-<UTC time>)",
    )
    add_set_flag(p)
    add_json_flag(p)
    p.set_defaults(handler=run)


def _new_out_dir(text: str) -> Path:
    """``--out DIR``: created when missing; refused when it is a file or holds files (an
    earlier result is never overwritten)."""
    from flightval.errors import InputError
    from flightval.paths import ensure_writable_dir

    out = Path(text)
    allowed = "a new or empty folder (or leave --out out: a new stamped folder each run)"
    if out.is_dir() and any(out.iterdir()):
        raise InputError(f"--out {text}: the folder is not empty; allowed: {allowed}")
    try:
        return ensure_writable_dir(out)
    except ValueError as exc:
        raise InputError(f"--out {text}: {exc}; allowed: {allowed}") from None


def _human(results: list, out_dir: Path) -> str:
    from flightval.cli.common import format_table

    lines = []
    for r in results:
        s = r.schedule
        lines.append(
            f"{r.settings.recipe} (xcg {r.settings.xcg:g}): {'PASS' if r.passed else 'FAIL'}"
            "  grid VT "
            f"{', '.join(f'{v:g}' for v in s.vt_fps)} ft/s x alt "
            f"{', '.join(f'{a:g}' for a in s.alt_ft)} ft, {r.rounds} refinement round(s)"
        )
        missing = [p for p in r.points if not p.ok]
        for p in missing:
            lines.append(f"  not designed VT {p.vt_fps:g} alt {p.alt_ft:g}: {p.message}")
        rows = []
        for c in r.pairs:
            mid = c.midpoint["stable"] if c.midpoint else "n/a"
            rows.append([
                f"{c.i[0]:g}/{c.i[1]:g}", f"{c.j[0]:g}/{c.j[1]:g}", c.kind,
                c.first_order.worst_margin_db, c.exact.worst_margin_db, c.exact.worst_omega_rps,
                c.neighbour["stable"], mid, "pass" if c.passed else "FAIL",
            ])  # fmt: skip
        if rows:
            lines.append(
                format_table(
                    [
                        "ctrl VT/alt",
                        "plant VT/alt",
                        "bound",
                        "1st-order dB",
                        "exact dB",
                        "at rad/s",
                        "stable j",
                        "stable mid",
                        "verdict",
                    ],
                    rows,
                    floatfmt=".3g",
                )
            )
        for p in r.points:
            if p.model_form is not None:
                mf = p.model_form
                verdict = {None: "n/a", True: "pass", False: "FAIL"}[p.model_form_passed]
                detail = (f"margin {mf['check']['worst_margin_db']:.3g} dB ({mf['kind']})"
                          if "check" in mf else mf.get("message", ""))  # fmt: skip
                lines.append(f"  model form VT {p.vt_fps:g} alt {p.alt_ft:g}: {verdict} {detail}")
        lines += [f"  unresolved: {u}" for u in r.unresolved]
        if r.note:
            lines.append(f"  note: {r.note}")
        lines.append("")
    lines.append(f"outputs in {out_dir}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Handler of ``flightval schedule``."""
    from flightval.design.recipes import validate_scenario_designs
    from flightval.errors import InputError
    from flightval.executors import check_scheduler_address
    from flightval.scenario import load_scenario
    from flightval.schedule.run import scheduled_settings

    scenario = load_scenario(args.scenario, parse_overrides(args.set))
    validate_scenario_designs(scenario)
    settings = scheduled_settings(scenario)
    if not settings:
        raise InputError(
            f"{scenario.path}: key 'design': no [[design]] to schedule (every one is "
            "scheduled = false or an estimator); allowed: a controller design with "
            "scheduled = true"
        )
    if args.scheduler is not None:  # nothing answers there: exit 2 before any work
        check_scheduler_address(args.scheduler)
    if args.out is not None:
        out_dir = _new_out_dir(args.out)
    else:  # a new stamped folder each time: never over an earlier result
        from flightval.paths import scenario_run_dir

        out_dir = scenario_run_dir(scenario, prefix="schedule_")

    def progress(msg: str) -> None:
        sys.stderr.write(f"flightval schedule: {msg}\n")

    from flightval.schedule import run_schedules, schedule_executor
    from flightval.schedule.run import worker_models

    for s in settings:
        progress(f"{s.label} (recipe {s.recipe}, xcg {s.xcg:g})")
    # one executor for every schedule of the scenario, their tasks interleaved
    with schedule_executor(
        args.workers, args.scheduler, settings[0].aircraft, worker_models(settings)
    ) as choice:
        if choice.executor is not None:
            progress(f"executor: {choice.kind}, {choice.n_workers} worker(s)")
        results = run_schedules(
            settings, executor=choice.executor, out_dir=out_dir, progress=progress
        )
    passed = all(r.passed for r in results)
    payload = {
        "scenario": scenario.name,
        "passed": passed,
        "out_dir": str(out_dir),
        "schedules": [r.to_dict() for r in results],
    }
    emit(args, payload, lambda: _human(results, out_dir))
    return EXIT_OK if passed else EXIT_CHECK_FAILED
