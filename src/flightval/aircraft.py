"""Find aircraft data folders at run time (checkout, installed wheel, or a user's own folder).

An aircraft is a folder of data files (tables, mass, geometry, limits). ``--aircraft`` takes
either a bundled name (``f16``) or a path to a folder of the same format.
"""

from __future__ import annotations

from pathlib import Path

from flightval.errors import InputError

_PACKAGE_DIR = Path(__file__).resolve().parent


def aircraft_search_dirs() -> list[Path]:
    """Folders holding bundled aircraft: the wheel's package data, then the checkout's."""
    candidates = [_PACKAGE_DIR / "_aircraft", _PACKAGE_DIR.parents[1] / "aircraft"]
    return [p for p in candidates if p.is_dir()]


def bundled_aircraft() -> list[str]:
    """Names of the bundled aircraft."""
    names = {p.name for d in aircraft_search_dirs() for p in d.iterdir() if p.is_dir()}
    return sorted(names)


def resolve_aircraft_dir(name_or_path: str | Path) -> Path:
    """Return the data folder of an aircraft given by bundled name or by path.

    Raises
    ------
    InputError
        When it is neither an existing folder nor a bundled name; the message lists the
        bundled names.
    """
    path = Path(name_or_path).expanduser()
    if path.is_dir():
        return path.resolve()
    for base in aircraft_search_dirs():
        candidate = base / str(name_or_path)
        if candidate.is_dir():
            return candidate
    raise InputError(
        f"aircraft {str(name_or_path)!r}: not a folder and not a bundled aircraft; "
        f"allowed: {', '.join(bundled_aircraft()) or '(none found)'} or a path to a folder "
        "of the same format"
    )


def check_aircraft_data(name_or_path: str | Path) -> Path:
    """Resolve an aircraft and read every data file of its folder (``constants.csv`` and the
    tables of ``flightval.models.casadi_f16.TABLE_FILES``) with the model's own readers, so
    that a malformed file is found before any work starts. Returns the folder.

    Raises
    ------
    InputError
        Unknown aircraft, or a missing or malformed file: the message names the file, the line
        and the cell (row, column) and what is allowed.
    """
    from flightval.models.casadi_f16 import TABLE_FILES, read_constants, read_table

    folder = resolve_aircraft_dir(name_or_path)
    read_constants(folder / "constants.csv")
    for file_name in TABLE_FILES.values():
        read_table(folder / file_name)
    return folder
