"""What every subcommand shares: ``--json``, one JSON object on stdout, exit codes.

Exit status: 0 success, 1 a check failed (the JSON says which), 2 bad input (one-line error
that names the file, key and allowed values). Human-readable output and progress go to stderr
when ``--json`` is given, so that stdout holds exactly one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from collections.abc import Callable
from typing import Any

from flightval.report import format_table
from flightval.serialize import to_jsonable

__all__ = ["add_json_flag", "emit", "format_table", "to_jsonable"]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2


def add_set_flag(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable) for every command that reads a scenario."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, TOML value syntax (e.g. simulation.duration_s=2, "
        "design[0].params.R=3, simulation.command[1].amplitude=0.1)",
    )


def parse_overrides(items: list[str]) -> dict:
    """``KEY=VALUE`` strings (TOML values) → {dotted key: value} (a value that is not TOML is
    kept as the string given)."""
    from flightval.errors import InputError

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. simulation.duration_s=2")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value.strip()
    return out


def found_text(given: list[str], logs: list[Any]) -> str:
    """What a log command found in the files and folders it was given, in words."""
    from pathlib import Path

    folders = [g for g in given if Path(g).is_dir()]
    where = f" in {', '.join(folders)}" if folders else ""
    return f"found {len(logs)} log{'s' if len(logs) != 1 else ''}{where}"


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """Add the ``--json`` flag every command takes."""
    parser.add_argument(
        "--json", action="store_true", help="print exactly one JSON object on stdout"
    )


def emit(args: argparse.Namespace, result: Any, human: Callable[[], str] | str | None) -> None:
    """Print the result: one JSON object on stdout with ``--json``, else the human text."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(to_jsonable(result)) + "\n")
        sys.stdout.flush()
    else:
        text = human() if callable(human) else human
        if text is None:
            text = json.dumps(to_jsonable(result), indent=2)
        sys.stdout.write(text.rstrip("\n") + "\n")


def positive_int(text: str) -> int:
    """argparse type of a count of workers: an integer >= 1 (a bad one exits 2 naming it)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an integer; allowed: 1, 2, ..."
        ) from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} out of range; allowed: 1, 2, ...")
    return value


def add_executor_flags(parser: argparse.ArgumentParser, workers_help: str, scheduler_help: str):
    """``--workers N`` (local spawn pool; default 1, this process) and ``--scheduler ADDRESS``
    (a Dask cluster), the one executor choice of ``flightval.executors``."""
    parser.add_argument("--workers", type=positive_int, default=1, metavar="N", help=workers_help)
    parser.add_argument(
        "--scheduler",
        type=scheduler_address,
        default=None,
        metavar="tcp://HOST:PORT",
        help=scheduler_help,
    )


def scheduler_address(text: str) -> str:
    """argparse type of ``--scheduler``: a malformed address exits 2 before anything is read
    (``flightval.executors.scheduler_host_port``); whether it answers is checked later."""
    from flightval.errors import InputError
    from flightval.executors import scheduler_host_port

    try:
        scheduler_host_port(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--scheduler ")) from None
    return text


def run_stoppable(
    args: argparse.Namespace,
    work: Callable[[argparse.Namespace], int],
    aborted: Callable[[argparse.Namespace, Any], int],
) -> int:
    """``work(args)`` with SIGINT / SIGTERM raising ``RunAborted`` (``flightval.abort``);
    a stopped run's exit status is ``aborted(args, exc)``. Installed first, before the heavy
    imports, and restored on the way out."""
    from flightval.abort import RunAborted, install_abort_handlers

    restore = install_abort_handlers()
    try:
        return work(args)
    except RunAborted as exc:
        return aborted(args, exc)
    finally:
        restore()


def ignore_late_signals() -> None:
    """The work is complete (its results written): a late SIGINT / SIGTERM no longer aborts
    it, so that stdout gets the one JSON object of the finished run."""
    import signal

    from flightval.abort import HANDLED_SIGNALS

    for sig in HANDLED_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
