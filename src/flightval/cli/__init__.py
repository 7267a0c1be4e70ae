"""Command-line interface: a thin layer over the flightval API.

Each subcommand lives in its own module with a ``register(subparsers)`` function that adds its
parser and sets ``handler`` (a function ``(args) -> exit status``).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys

from flightval import __version__
from flightval.cli.common import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, to_jsonable
from flightval.errors import CheckFailed, InputError

#: Modules under flightval.cli that register subcommands, in help order.
COMMAND_MODULES: tuple[str, ...] = (
    "trim_cmd",
    "compare_cmd",
    "schedule_cmd",
    "run_cmd",
    "worst_case_cmd",
    "log_cmd",
    "replay_cmd",
)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2 (JSON error object with ``--json``)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        _report_error(f"{self.prog}: {message}", EXIT_BAD_INPUT, "--json" in sys.argv)
        raise SystemExit(EXIT_BAD_INPUT)


def _report_error(message: str, code: int, as_json: bool, extra: dict | None = None) -> None:
    one_line = " ".join(str(message).split())
    sys.stderr.write(f"flightval: error: {one_line}\n")
    if as_json:
        payload = {"error": one_line, "exit_code": code, **(extra or {})}
        sys.stdout.write(json.dumps(to_jsonable(payload)) + "\n")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every registered subcommand."""
    parser = _Parser(
        prog="flightval",
        description="Validation harness for flight control laws (CasADi and JSBSim F-16).",
    )
    parser.add_argument("--version", action="version", version=f"flightval {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"flightval.cli.{name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``flightval`` console script; returns the exit status."""
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    parser = build_parser()
    args = parser.parse_args(argv)
    as_json = bool(getattr(args, "json", False))
    try:
        return int(args.handler(args) or 0)
    except InputError as exc:
        _report_error(str(exc), EXIT_BAD_INPUT, as_json)
        return EXIT_BAD_INPUT
    except CheckFailed as exc:
        _report_error(str(exc), EXIT_CHECK_FAILED, as_json, exc.result)
        return EXIT_CHECK_FAILED
    except KeyboardInterrupt:
        sys.stderr.write("flightval: interrupted\n")
        return 130
