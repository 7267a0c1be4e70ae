"""The "run" metadata record of a log: what ran (scenario, point, model, seed, dt_s) and with
what (flightval and package versions, git revision)."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

from flightval import __version__
from flightval.serialize import to_jsonable

__all__ = ["run_metadata"]


@functools.cache
def _environment() -> tuple[str, str]:
    """(package versions as JSON, git revision) of this process, found once per process.

    Package versions come from the installed distributions (numpy, scipy, casadi, jsbsim,
    control, mcap); the git revision from ``git rev-parse HEAD`` in the source tree when it is
    a git checkout, else "unknown". Both are fixed for a process's life, and finding them costs
    about 8 ms (a ``git`` subprocess), so a Monte Carlo worker does not pay it per run.
    """
    import importlib.metadata as im
    import subprocess

    versions = {}
    for dist in ("numpy", "scipy", "casadi", "jsbsim", "control", "mcap"):
        try:
            versions[dist] = im.version(dist)
        except im.PackageNotFoundError:
            versions[dist] = "not installed"
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        rev = ""
    return json.dumps(versions), rev or "unknown"


def run_metadata(
    *, scenario: str, point: str, model: str, seed: int | str, dt_s: float, **extra: Any
) -> dict[str, str]:
    """The "run" metadata record: scenario, point, model, seed, dt_s, versions, git revision.

    The versions and revision are those of the process (:func:`_environment`). ``extra``
    items are added (non-str values JSON-encoded).
    """
    versions, rev = _environment()
    record = {
        "scenario": str(scenario),
        "point": str(point),
        "model": str(model),
        "seed": str(seed),
        "dt_s": repr(float(dt_s)),
        "flightval_version": __version__,
        "package_versions": versions,
        "git_revision": rev,
    }
    record.update(
        {k: v if isinstance(v, str) else json.dumps(to_jsonable(v)) for k, v in extra.items()}
    )
    return record
