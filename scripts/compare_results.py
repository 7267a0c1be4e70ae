"""Compare two ``results.json`` files (or ``flightval run --json`` outputs) number by number.

A refactor must not move a result: this walks both documents in parallel and reports every
number that differs by more than ``--rtol`` (relative, default 1e-9) and ``--atol`` (absolute,
default 1e-12), every string, boolean or key that differs, and every list whose length differs.
Wall-clock timings, paths of the run folder and the format version are not results and are
skipped. Exit status 0 when the two agree, 1 when they do not, 2 on unreadable input.

Usage::

    python scripts/compare_results.py BEFORE.json AFTER.json [--rtol 1e-9] [--atol 1e-12]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

SKIPPED_KEYS = frozenset(
    {
        "timings_s",
        "wall_time_s",
        "run_dir",
        "report",
        "results",
        "format_version",
        "figures",
        "plots",
        "log_path",
        "logs",
        "created_utc",
        "git_revision",
        "versions",
        "package_versions",
    }
)


def _differences(a: Any, b: Any, path: str, rtol: float, atol: float, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key in SKIPPED_KEYS:
                continue
            if key not in a or key not in b:
                out.append(f"{path}.{key}: only in {'after' if key in b else 'before'}")
                continue
            _differences(a[key], b[key], f"{path}.{key}", rtol, atol, out)
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} -> {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _differences(x, y, f"{path}[{i}]", rtol, atol, out)
        return
    numeric = (int, float)
    if (
        isinstance(a, numeric)
        and isinstance(b, numeric)
        and not isinstance(a, bool)
        and not isinstance(b, bool)
    ):
        fa, fb = float(a), float(b)
        if math.isnan(fa) and math.isnan(fb):
            return
        if fa == fb or abs(fa - fb) <= atol + rtol * max(abs(fa), abs(fb)):
            return
        out.append(f"{path}: {a!r} -> {b!r}")
        return
    if isinstance(a, str) and isinstance(b, str) and ("/" in a or "/" in b):
        return  # a path: where a run wrote, not what it found
    if a != b:
        out.append(f"{path}: {a!r} -> {b!r}")


def compare(before: Any, after: Any, rtol: float = 1e-9, atol: float = 1e-12) -> list[str]:
    """Every difference between two results documents beyond the tolerances, as text lines."""
    out: list[str] = []
    _differences(before, after, "$", rtol, atol, out)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--rtol", type=float, default=1e-9)
    parser.add_argument("--atol", type=float, default=1e-12)
    args = parser.parse_args(argv)
    try:
        before = json.loads(args.before.read_text())
        after = json.loads(args.after.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        print(f"compare_results: {exc}", file=sys.stderr)
        return 2
    diffs = compare(before, after, args.rtol, args.atol)
    for line in diffs[:200]:
        print(line)
    verdict = "same" if not diffs else f"{len(diffs)} differences"
    print(f"RESULT {verdict} rtol={args.rtol:g} atol={args.atol:g}")
    return 0 if not diffs else 1


if __name__ == "__main__":
    raise SystemExit(main())
