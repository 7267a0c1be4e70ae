"""CLI: ``flightval run SCENARIO.toml`` — the main job (a thin layer over flightval.run)."""

from __future__ import annotations

import argparse
import sys

from flightval.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    add_executor_flags,
    add_json_flag,
    add_set_flag,
    emit,
    ignore_late_signals,
    parse_overrides,
    run_stoppable,
)

RUN_EPILOG = """\
exit status:
  0    every check passed
  1    a check failed (results.json and the JSON say which)
  2    bad input (one line naming the file, key and allowed values)
  130  stopped by SIGINT (Ctrl-C)
  143  stopped by SIGTERM (timeout, CI, container stop)

On SIGINT or SIGTERM the run stops within seconds: queued Monte Carlo runs are cancelled and
the worker processes stopped, logs being written are finished (closed with a 'run aborted'
error event), and results.json is written with "aborted": "SIGINT" or "SIGTERM", the failures
so far and the logs kept; with --json that object is the one JSON object on stdout. A log
left without footer is listed under unfinished_logs: `flightval log recover` salvages it.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``flightval run``."""
    p = subparsers.add_parser(
        "run",
        help="run a scenario end to end (trim, design, checks, schedule, simulation, logs)",
        description="Run everything a scenario file asks for and write a report folder "
        "<log_dir>/<scenario>-<time>/ with report.html, results.json, figures and MCAP logs.",
        epilog=RUN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="scenario TOML file (see scenarios/)")
    add_executor_flags(
        p,
        workers_help="local worker processes (spawn pool, one BLAS thread each) for the "
        "gain-schedule check (node designs, pair and model-form checks) and the Monte Carlo "
        "runs; default 1 (the schedule check in this process); not used with --scheduler",
        scheduler_help="Dask scheduler address: the gain-schedule check and the Monte Carlo "
        "runs go to that cluster (distributed.Client(address).get_executor()) instead of "
        "local processes; a malformed address is refused at once, and the scheduler is "
        "contacted (5 s timeout) before any work starts when the run uses it ([schedule] "
        "enabled, or simulation enabled with monte_carlo_runs > 0); nothing answering: exit 2",
    )
    p.add_argument("--log-dir", default=None, help="overrides the scenario's output.log_dir")
    add_set_flag(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    add_json_flag(p)
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    return run_stoppable(args, _run_scenario_file, _report_aborted)


def _run_scenario_file(args: argparse.Namespace) -> int:
    from flightval.run import run_scenario, terminal_summary
    from flightval.scenario import load_scenario

    scenario = load_scenario(args.scenario, parse_overrides(args.set))
    result = run_scenario(
        scenario,
        workers=args.workers,
        scheduler=args.scheduler,
        log_dir=args.log_dir,
        progress=not args.no_progress,
    )
    ignore_late_signals()  # results.json is written
    summary = terminal_summary(result)
    if args.json:
        sys.stderr.write(summary + "\n")
    emit(args, result.to_dict(), summary)
    return EXIT_OK if result.passed else EXIT_CHECK_FAILED


def _report_aborted(args: argparse.Namespace, exc) -> int:
    """The aborted results (results.json's payload; a stub when no run folder was made yet) as
    the one JSON object with ``--json``, a short text otherwise; the signal's exit status."""
    payload = exc.results
    if payload is None:  # stopped before the run folder existed (start-up, scenario checks)
        from flightval.pipeline.results import RESULTS_FORMAT_VERSION

        payload = {
            "format_version": RESULTS_FORMAT_VERSION,
            "scenario": None,
            "passed": False,
            "aborted": exc.signal_name,
            "exit_code": exc.exit_code,
            "run_dir": None,
            "results": None,
            "failures": [],
            "logs": [],
        }
    lines = [f"flightval: run aborted by {exc.signal_name}"]
    if payload.get("results"):
        lines.append(f"results: {payload['results']} (marked aborted)")
    lines.append(f"logs kept: {len(payload.get('logs', []))}")
    for key in ("interrupted_logs", "unfinished_logs"):
        for path in payload.get(key, []):
            lines.append(f"{key.replace('_', ' ')[:-1]}: {path}")
    if payload.get("note"):
        lines.append(payload["note"])
    text = "\n".join(lines)
    if args.json:
        sys.stderr.write(text + "\n")
    emit(args, payload, text)
    return exc.exit_code
