"""CLI: ``flightval replay LOG.mcap [LOG2.mcap ...|FOLDER] [--plot DIR] [--json]``."""

from __future__ import annotations

import argparse
import sys

from flightval.cli.common import EXIT_CHECK_FAILED, EXIT_OK, add_json_flag, emit, found_text


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` subcommand."""
    p = subparsers.add_parser(
        "replay",
        help="metrics, plots and comparisons from MCAP run logs",
        description=(
            "Read run logs (files or folders of *.mcap), compute tracking metrics per commanded "
            "channel, gust response of alpha, q and nz, surface saturation time and departures; "
            "print a table; with --plot write time histories and an overlay of the logs. A log "
            "that cannot be read (truncated, damaged) is listed with the reason and the hint "
            "`flightval log recover BAD -o FIXED` (JSON: bad_logs) and the others are replayed. "
            "Exit status: 0 every log was read, 1 some logs could not be read, 2 bad input "
            "(no logs, or none can be read)."
        ),
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help="MCAP log files or folders of them")
    p.add_argument("--plot", metavar="DIR", default=None, help="write PNG plots into DIR")
    p.add_argument(
        "--limits",
        metavar="DEG,DEG,DEG",
        default=None,
        help="elevator, aileron, rudder limits [deg] for saturation time (default 25,21.5,30)",
    )
    add_json_flag(p)
    p.set_defaults(handler=_replay)


def _parse_limits(text: str | None) -> dict[str, float] | None:
    from flightval.errors import InputError
    from flightval.replay import DEFAULT_SURFACE_LIMITS_DEG

    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or any(not v > 0 for v in values):
        raise InputError(
            f"--limits {text!r}: expected three positive numbers in degrees "
            "ELEVATOR,AILERON,RUDDER, e.g. 25,21.5,30"
        )
    return dict(zip(DEFAULT_SURFACE_LIMITS_DEG, values, strict=True))


def _replay(args: argparse.Namespace) -> int:
    from flightval.flightlog import find_logs
    from flightval.replay import replay

    sys.stderr.write(f"flightval replay: {found_text(args.logs, find_logs(args.logs))}\n")
    summary = replay(args.logs, plot_dir=args.plot, surface_limits_deg=_parse_limits(args.limits))
    for bad in summary.bad_logs:
        sys.stderr.write(f"flightval replay: cannot read {bad.path}: {bad.error}; {bad.hint}\n")
    emit(args, summary, summary.tables)
    return EXIT_CHECK_FAILED if summary.bad_logs else EXIT_OK
