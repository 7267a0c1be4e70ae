"""CLI: ``flightval log info LOG.mcap|FOLDER ...`` and ``flightval log recover BROKEN.mcap -o
FIXED.mcap``."""

from __future__ import annotations

import argparse

from flightval.cli.common import add_json_flag, emit, format_table, found_text


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``log`` with its ``info`` and ``recover`` subcommands."""
    p = subparsers.add_parser("log", help="inspect and repair MCAP run logs")
    sub = p.add_subparsers(dest="log_command", metavar="LOG_COMMAND", parser_class=type(p))
    sub.required = True

    info = sub.add_parser(
        "info",
        help="summarise logs: topics, counts, time range, metadata",
        description="Summarise MCAP logs, given as files or folders of them (their *.mcap). "
        "With one file --json prints its summary; otherwise {'found': N, 'logs': [...]}.",
    )
    info.add_argument(
        "logs", nargs="+", metavar="LOG.mcap|FOLDER", help="log files, or folders of them"
    )
    add_json_flag(info)
    info.set_defaults(handler=_info)

    rec = sub.add_parser(
        "recover",
        help="salvage every complete chunk of a truncated log into a new file",
        description="Salvage every complete chunk of a truncated or damaged log into a new, "
        "finished MCAP file. The input is never written: FIXED must not be the input (or a "
        "hard or symbolic link to it), an existing FIXED is replaced only with --force, and "
        "FIXED is written to a temporary file in its folder and renamed into place. Exit 0 "
        "done, 2 bad input.",
    )
    rec.add_argument("broken", metavar="BROKEN.mcap", help="the truncated or damaged log")
    rec.add_argument("-o", "--output", required=True, metavar="FIXED.mcap", help="file to write")
    rec.add_argument(
        "--force", action="store_true", help="replace FIXED.mcap when it exists (never the input)"
    )
    add_json_flag(rec)
    rec.set_defaults(handler=_recover)


def _info(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from flightval.flightlog import find_logs, log_info

    paths = find_logs(args.logs)
    infos = [log_info(p) for p in paths]
    one_file = len(args.logs) == 1 and not Path(args.logs[0]).is_dir()
    if not one_file:
        sys.stderr.write(f"flightval log info: {found_text(args.logs, paths)}\n")

    def human() -> str:
        return "\n\n".join(_info_text(info) for info in infos)

    result = infos[0] if one_file else {"found": len(infos), "logs": infos}
    emit(args, result, human)
    return 0


def _info_text(info) -> str:
    rows = [[t.topic, t.schema, t.message_count, " ".join(t.fields)] for t in info.topics]
    span = (
        "no messages"
        if info.start_time_s is None
        else f"{info.start_time_s:.6g} .. {info.end_time_s:.6g} s"
    )
    head = [
        f"{info.path}: {'complete' if info.complete else 'TRUNCATED (no footer)'}, "
        f"{info.message_count} messages, {span}, {info.chunk_count} chunks"
        + (", message-indexed" if info.chunks_have_message_indexes else ""),
    ]
    meta = [f"metadata {k}: {', '.join(v)}" for k, v in info.metadata.items()]
    att = [f"attachments: {', '.join(info.attachments)}"] if info.attachments else []
    table = format_table(["topic", "schema", "messages", "fields"], rows)
    return "\n".join([*head, table, *meta, *att])


def _recover(args: argparse.Namespace) -> int:
    from flightval.flightlog import recover

    report = recover(args.broken, args.output, force=args.force)

    def human() -> str:
        last = "-" if report.last_time_s is None else f"{report.last_time_s:.6g} s"
        return (
            f"{report.output}: recovered {report.messages} messages in {report.chunks} chunks "
            f"({report.channels} channels, {report.metadata} metadata records, "
            f"{report.attachments} attachments), last message at {last}; source "
            f"{'was complete' if report.source_complete else 'stopped: ' + report.stopped}"
        )

    emit(args, report, human)
    return 0
