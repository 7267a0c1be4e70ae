"""CLI: ``flightval worst-case SCENARIO.toml`` — the worst-case search (a thin layer over
``flightval.worstcase.run_worst_case``)."""

from __future__ import annotations

import argparse
import math
import sys

from flightval.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    add_executor_flags,
    add_json_flag,
    add_set_flag,
    emit,
    format_table,
    ignore_late_signals,
    parse_overrides,
    run_stoppable,
)

EPILOG = """\
exit status:
  0    the worst case found still meets every requirement
  1    the worst case found breaks a requirement (the JSON's worst.requirement says which)
  2    bad input (one line naming the file, key and allowed values), before any work
  130  stopped by SIGINT (Ctrl-C)
  143  stopped by SIGTERM

The search space, optimiser and budget are the scenario's [worst_case] table (README,
docs/worst_case.md). The run folder <log_dir>/worst_case_<scenario>-<time>/ holds
worst_case.json (what --json prints) and logs/ with the MCAP log of the worst case.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``flightval worst-case``."""
    p = subparsers.add_parser(
        "worst-case",
        help="search gusts, commands and flight conditions for the smallest requirement margin",
        description="Seeded search (differential evolution) of the [worst_case] box for the "
        "case with the smallest requirement margin, beside a Monte Carlo of as many "
        "evaluations; writes worst_case.json and the MCAP log of the worst case.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="scenario TOML file with a [worst_case] table")
    add_executor_flags(
        p,
        workers_help="local worker processes (spawn pool, one BLAS thread each) for the "
        "evaluations; default 1 (this process); not used with --scheduler",
        scheduler_help="Dask scheduler address: the evaluations go to that cluster; contacted "
        "(5 s "
        "timeout) before any work; nothing answering: exit 2",
    )
    p.add_argument("--log-dir", default=None, help="overrides the scenario's output.log_dir")
    add_set_flag(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    add_json_flag(p)
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    return run_stoppable(args, _search, _aborted)


def _aborted(args: argparse.Namespace, exc) -> int:
    text = f"flightval: worst-case search aborted by {exc.signal_name}"
    if args.json:
        sys.stderr.write(text + "\n")
    emit(args, {"aborted": exc.signal_name, "exit_code": exc.exit_code}, text)
    return int(exc.exit_code)


def _num(x) -> str:
    return f"{x:.4g}" if isinstance(x, (int, float)) and math.isfinite(x) else str(x)


def _summary(d: dict) -> str:
    w = d["worst"]
    mc = d.get("monte_carlo_worst") or {}
    rows = [
        [
            "search (" + d["search"]["method"] + ")",
            _num(w["margin"]),
            w["requirement"],
            "PASS" if w["passed"] else "FAIL",
        ],
    ]
    if mc:
        rows.append(
            [
                "Monte Carlo",
                _num(mc.get("margin")),
                mc.get("requirement", ""),
                "PASS" if mc.get("passed") else "FAIL",
            ]
        )
    lines = [
        f"worst-case search of {d['scenario']}: {d['evaluations']} evaluations each "
        f"({d['executor']}), seed {d['seed']}",
        format_table(["", "worst relative margin", "requirement", "status"], rows),
        "worst case: " + ", ".join(f"{k}={_num(v)}" for k, v in w["case"].items() if v != []),
        f"log: {w['log']}",
        f"results: {d['results']}",
    ]
    return "\n".join(lines)


def _search(args: argparse.Namespace) -> int:
    from flightval.executors import limit_blas_threads
    from flightval.scenario import load_scenario
    from flightval.worstcase import run_worst_case

    # evaluations in this process are small-matrix work, like a pool worker's: one BLAS thread
    limit_blas_threads(1)
    scenario = load_scenario(args.scenario, parse_overrides(args.set))
    result = run_worst_case(
        scenario,
        workers=args.workers,
        scheduler=args.scheduler,
        log_dir=args.log_dir,
        progress=not args.no_progress,
    )
    ignore_late_signals()  # worst_case.json is written
    payload = result.to_dict()
    text = _summary(payload)
    if args.json:
        sys.stderr.write(text + "\n")
    emit(args, payload, text)
    return EXIT_OK if result.passed else EXIT_CHECK_FAILED
