"""results.json of a run that stopped early, and the failures a stage had found when it
was stopped.

A stage collects its failures and returns them; when a signal or an error stops it midway,
``keep_failures`` sets the ones found so far on the exception (``exc.partial_failures``), so
the aborted results.json lists every failure found before the stop, in the order of the chain.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from flightval.pipeline.results import RESULTS_FORMAT_VERSION
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable

__all__ = ["abort_results", "keep_failures", "partial_failures", "write_aborted"]


@contextmanager
def keep_failures(failures: Sequence[str]) -> Iterator[None]:
    """Set ``failures`` (as found so far) on any exception leaving the block, as
    ``exc.partial_failures``; the exception itself goes on unchanged."""
    try:
        yield
    except BaseException as exc:
        try:
            exc.partial_failures = tuple(failures)  # type: ignore[attr-defined]
        except AttributeError:  # an exception type without attributes
            pass
        raise


def partial_failures(exc: BaseException) -> tuple[str, ...]:
    """The failures a stage had found when ``exc`` stopped it (``keep_failures``)."""
    return tuple(getattr(exc, "partial_failures", ()))


def abort_results(run_dir: Path, sc: Scenario, exc: BaseException, failures: Sequence[str]) -> None:
    """``write_aborted``, never masking the exception that stopped the run."""
    try:
        write_aborted(run_dir, sc, exc, failures)
    except Exception as err:  # the original exception goes on; say why no results.json
        import sys

        sys.stderr.write(f"flightval: could not write the aborted results.json: {err}\n")


def _log_state(path: Path) -> str:
    """'complete', 'interrupted' (finished early: an error event 'run aborted' closes it) or
    'unfinished' (no summary/footer: salvage with ``flightval log recover``)."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            if reader.get_summary() is None:
                return "unfinished"
            for _, _, msg in reader.iter_messages(topics=["/events"]):
                if b"run aborted" in msg.data:
                    return "interrupted"
    except Exception:  # any damage (McapError, zstd, truncation): not readable as is
        return "unfinished"
    return "complete"


def write_aborted(run_dir: Path, sc: Scenario, exc: BaseException, failures: Sequence[str]) -> None:
    """results.json of a run that stopped early (bad input found late, SIGINT/SIGTERM, a crash):
    what failed so far and the logs already finished, so that nothing done is lost; it carries
    ``format_version`` (``RESULTS_FORMAT_VERSION``) like a finished run's.

    ``aborted`` is the signal's name ('SIGINT', 'SIGTERM') for a run stopped by a signal, else
    'ExceptionType: message'. ``logs`` are the readable logs (``interrupted_logs`` among them:
    runs cut short, closed with a 'run aborted' error event); ``unfinished_logs`` have no
    footer (``flightval log recover``). The payload is also set on the exception
    (``exc.results``, ``exc.run_dir``) for the CLI to print.
    """
    from flightval.abort import EXIT_CODES, abort_signal_name

    signal_name = abort_signal_name(exc)
    found = sorted((run_dir / "logs").rglob("*.mcap")) if run_dir.exists() else []
    states = {str(p): _log_state(p) for p in found}
    unfinished = [p for p, st in states.items() if st == "unfinished"]
    payload = {
        "format_version": RESULTS_FORMAT_VERSION,
        "scenario": sc.name,
        "passed": False,
        "aborted": signal_name or f"{type(exc).__name__}: {exc}",
        "exit_code": EXIT_CODES.get(signal_name) if signal_name else None,
        "run_dir": str(run_dir),
        "results": str(run_dir / "results.json"),
        "failures": list(failures),
        "logs": [p for p, st in states.items() if st != "unfinished"],
        "interrupted_logs": [p for p, st in states.items() if st == "interrupted"],
        "unfinished_logs": unfinished,
    }
    mc = getattr(exc, "monte_carlo", None)
    if mc is not None:
        payload["monte_carlo"] = mc
    if unfinished:
        payload["note"] = (
            "unfinished logs have no footer; salvage their complete chunks with "
            "`flightval log recover BROKEN.mcap -o FIXED.mcap`"
        )
    if run_dir.exists():
        (run_dir / "results.json").write_text(json.dumps(to_jsonable(payload), indent=1))
    try:
        exc.results = payload  # type: ignore[attr-defined]
        exc.run_dir = run_dir  # type: ignore[attr-defined]
    except AttributeError:  # an exception type without attributes: the file is enough
        pass
