"""File names from user-given text, and output folders that stay inside their base folder.

Everything flightval writes under a user's folder goes through here: :func:`safe_component`
turns a name (a scenario name, a point label, a model name) into one safe path component, and
:func:`make_run_dir` creates a new, stamped folder inside a base folder and checks (on resolved
paths) that it is inside. Nothing is ever written over an earlier folder.
"""

from __future__ import annotations

import os
import re
from datetime import UTC, datetime
from pathlib import Path

from flightval.errors import InputError

__all__ = [
    "MAX_NAME_LEN",
    "ensure_writable_dir",
    "make_run_dir",
    "name_problem",
    "safe_component",
    "scenario_run_dir",
]

#: Longest name (characters) kept in a file or folder name.
MAX_NAME_LEN = 64
#: Runs of characters outside letters, digits, ``.``, ``-``, ``+`` (``_`` included: a run of
#: underscores becomes one, so ``__`` can separate the parts of a log file name).
_UNSAFE = re.compile(r"[^A-Za-z0-9.+-]+")
#: What a safe name may hold, for messages.
ALLOWED_NAME = f"1-{MAX_NAME_LEN} characters: letters, digits, . - _ + (no / or \\, not '..')"


def safe_component(text: object, *, max_len: int = MAX_NAME_LEN) -> str:
    """The one safe path component made from user-given text.

    Every run of characters other than ASCII letters, digits, ``.``, ``-`` and ``+`` becomes
    one ``_`` (path separators, spaces, control and non-ASCII characters included), runs of
    dots become one dot, leading ``.``, ``_``, ``-`` and trailing ``.``, ``_`` are dropped (no
    ``.``, ``..``, hidden or option-like names), and the result is cut to ``max_len``
    characters. ``safe_component("pitch step/gusts")`` -> ``"pitch_step_gusts"``.

    Raises
    ------
    ValueError
        When nothing usable is left (e.g. ``""``, ``".."``, ``"///"``).
    """
    safe = re.sub(r"\.{2,}", ".", _UNSAFE.sub("_", str(text)))
    safe = safe.lstrip("._-")[:max_len].rstrip("._")
    if not safe:
        raise ValueError(f"{str(text)!r} has no letters or digits to make a file name of")
    return safe


def name_problem(name: str, *, max_len: int = MAX_NAME_LEN) -> str | None:
    """Why a user-given name cannot name files and folders (None: it can, through
    :func:`safe_component`): a path separator or ``..`` path, control characters, too long,
    or nothing left after making it safe."""
    if "/" in name or "\\" in name:
        return f"{name!r} is a path, not a name (it holds / or \\)"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return f"{name!r} holds control characters"
    if len(name) > max_len:
        return f"{len(name)} characters, longer than {max_len}"
    try:
        safe_component(name, max_len=max_len)
    except ValueError as exc:
        return str(exc)
    return None


def ensure_writable_dir(path: str | Path) -> Path:
    """Create ``path`` (and its parents) if missing and check that it is a writable folder.

    Raises
    ------
    ValueError
        What is wrong (a file, not a folder; cannot be created; not writable).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{str(path)!r} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{str(path)!r} cannot be created ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"{str(path)!r} is not writable")
    return path


def make_run_dir(base: str | Path, name: str, *, stamp: str | None = None) -> Path:
    """Create a new folder ``<base>/<safe name>-<UTC stamp>`` (``-1``, ``-2``, ... appended
    when that exists) and return it (as ``base / folder``).

    The base folder is created when missing. The new folder is checked, on resolved paths, to
    be directly inside the base; an existing folder is never reused.

    Raises
    ------
    ValueError
        The base is unusable (:func:`ensure_writable_dir`), the name has nothing safe in it, or
        the folder would not be inside the base.
    """
    base = ensure_writable_dir(base)
    root = base.resolve()
    stamp = stamp or datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    stem = f"{safe_component(name)}-{safe_component(stamp)}"
    for k in range(1000):
        folder = stem if k == 0 else f"{stem}-{k}"
        try:
            (root / folder).mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            raise ValueError(f"{str(base)!r}: cannot create {folder!r} ({exc.strerror})") from None
        if (root / folder).resolve().parent != root:  # cannot happen for a safe component
            raise ValueError(f"{folder!r} would not be inside {str(base)!r}")
        return base / folder
    raise ValueError(f"{str(base)!r}: {stem!r} and 999 numbered variants exist")


def scenario_run_dir(
    sc, log_dir: str | Path | None = None, *, prefix: str = "", stamp: str | None = None
) -> Path:
    """A new run folder ``<log_dir>/<prefix><scenario name>-<stamp>`` of a scenario.

    Parameters
    ----------
    sc : the scenario (``flightval.scenario.Scenario``)
    log_dir : the ``--log-dir`` override (None: the scenario's ``output.log_dir``)
    prefix : put before the scenario name (e.g. ``'schedule_'``)

    Raises
    ------
    InputError
        The folder cannot be used: names ``--log-dir`` or ``FILE:LINE`` of ``output.log_dir``.
    """
    base = log_dir if log_dir is not None else sc["output"]["log_dir"]
    allowed = "a writable folder (created when missing)"
    try:
        return make_run_dir(base, f"{prefix}{sc.name}", stamp=stamp)
    except ValueError as exc:
        if log_dir is not None:
            raise InputError(f"--log-dir {log_dir}: {exc}; allowed: {allowed}") from None
        raise sc.error("output.log_dir", str(exc), allowed) from None
