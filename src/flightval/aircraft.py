"""Aircraft data: find an aircraft's folder at run time (checkout, installed wheel, or a user's
own folder) and read its files, checked cell by cell (tables, mass, geometry, limits).

An aircraft is a folder of data files. ``--aircraft`` takes either a bundled name (``f16``)
or a path to a folder of the same format (``aircraft/f16/PROVENANCE.md``). The model backends
(``flightval.models.casadi_f16``) build on what these readers return.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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
    tables of ``TABLE_FILES``) with the readers the models use, so
    that a malformed file is found before any work starts. Returns the folder.

    Raises
    ------
    InputError
        Unknown aircraft, or a missing or malformed file: the message names the file, the line
        and the cell (row, column) and what is allowed.
    """
    folder = resolve_aircraft_dir(name_or_path)
    read_constants(folder / "constants.csv")
    for file_name in TABLE_FILES.values():
        read_table(folder / file_name)
    return folder


#: Table files of an aircraft folder and the name each is known by in the model.
TABLE_FILES: dict[str, str] = {
    "cx": "cx.csv",
    "cm": "cm.csv",
    "cz": "cz.csv",
    "cl0": "cl0.csv",
    "cn0": "cn0.csv",
    "dlda": "dlda.csv",
    "dldr": "dldr.csv",
    "dnda": "dnda.csv",
    "dndr": "dndr.csv",
    "damp": "damp.csv",
    "thrust_idle": "thrust_idle.csv",
    "thrust_mil": "thrust_mil.csv",
    "thrust_max": "thrust_max.csv",
}

#: Tables whose rows are labelled by name, not by breakpoint values.
NAMED_ROW_TABLES: frozenset[str] = frozenset({"cz", "damp"})

#: Row names of damp.csv in the order D1..D9 of Stevens & Lewis.
DAMPING_NAMES: tuple[str, ...] = ("CXq", "CYr", "CYp", "CZq", "Clr", "Clp", "Cmq", "Cnr", "Cnp")

INERTIA_KEYS = ("jxx_slugft2", "jyy_slugft2", "jzz_slugft2", "jxz_slugft2")
MOMENT_KEYS = tuple(f"c{i}" for i in range(1, 10))


@dataclass(frozen=True)
class Table:
    """A 2-D table as stored in a CSV file.

    Attributes
    ----------
    row_name, col_name : names of the row and column breakpoints (e.g. 'el_deg', 'alpha_deg')
    rows : row breakpoints (floats), or row labels for a table of named rows (damp.csv)
    cols : column breakpoints, increasing
    values : shape (len(rows), len(cols))
    """

    row_name: str
    col_name: str
    rows: tuple
    cols: np.ndarray
    values: np.ndarray

    @property
    def row_grid(self) -> np.ndarray:
        return np.array([float(r) for r in self.rows])


def _cell_number(path: Path, line_no: int, where: str, text: str, allowed: str) -> float:
    """A table or constants cell as a finite float, else InputError naming file:line and cell."""
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not math.isfinite(value):
        what = "is not finite" if value is not None else "is not a number"
        raise InputError(f"{path}:{line_no}: {where}: {text.strip()!r} {what}; allowed: {allowed}")
    return value


def read_table(path: Path, *, named_rows: bool | None = None) -> Table:
    """Read a table CSV: '#' comment lines, a header ``rowname\\colname,c1,c2,...``, then rows.

    Parameters
    ----------
    path : the CSV file
    named_rows : the rows are labelled by name, not by breakpoints (default: for the files of
        ``NAMED_ROW_TABLES``, ``damp.csv`` and ``cz.csv``)

    Raises
    ------
    InputError
        When the file is missing or malformed: a cell that is not a finite number, a text
        label in a column of row breakpoints, a row twice, breakpoints that do not increase,
        a row with the wrong number of fields (the message names the file, the line and the
        cell by row label and column).
    """
    if not path.is_file():
        raise InputError(f"{path}: aircraft table file missing")
    if named_rows is None:
        named_rows = path.stem in NAMED_ROW_TABLES
    lines = [
        (i + 1, line)
        for i, line in enumerate(path.read_text().splitlines())
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if len(lines) < 2:
        raise InputError(f"{path}: expected a header row and at least one data row")
    parsed = csv.reader(line for _, line in lines)
    records = [(n, row) for (n, _), row in zip(lines, parsed, strict=True)]
    header_line, header = records[0]
    names = header[0].split("\\")
    row_name, col_name = [*names, ""][:2]
    if len(header) < 2:
        raise InputError(f"{path}:{header_line}: header has no column breakpoints")
    cols = np.array(
        [
            _cell_number(path, header_line, f"header, column {j} ({col_name})", v,
                         f"finite {col_name} breakpoints, increasing")
            for j, v in enumerate(header[1:], start=2)
        ]
    )  # fmt: skip
    if np.any(np.diff(cols) <= 0):
        raise InputError(
            f"{path}:{header_line}: column breakpoints must increase; allowed: "
            f"{col_name} breakpoints in increasing order, each once"
        )
    rows: list[str] = []
    values: list[list[float]] = []
    seen: dict[str | float, int] = {}
    for line_no, rec in records[1:]:
        if len(rec) != len(header):
            raise InputError(
                f"{path}:{line_no}: {len(rec)} fields, expected {len(header)} as in the header"
            )
        label = rec[0].strip()
        if named_rows:
            if not label:
                raise InputError(f"{path}:{line_no}: row, column 1: empty row name")
            key: str | float = label
        else:
            key = _cell_number(
                path, line_no, f"row {label!r}, column 1 ({row_name})", rec[0],
                f"{row_name} breakpoints: finite numbers, increasing down the file",
            )  # fmt: skip
        if key in seen:
            raise InputError(
                f"{path}:{line_no}: row {label!r}, column 1 ({row_name}): duplicate row (also "
                f"on line {seen[key]}); allowed: each row once"
            )
        if isinstance(key, float) and rows and key < float(rows[-1]):
            raise InputError(
                f"{path}:{line_no}: row {label!r}, column 1 ({row_name}): breakpoints must "
                f"increase down the file (after {rows[-1]!r}); allowed: increasing {row_name}"
            )
        seen[key] = line_no
        rows.append(label)
        values.append(
            [
                _cell_number(path, line_no, f"row {label!r}, column {header[j].strip()!r} "
                             f"({col_name})", rec[j], "finite numbers")
                for j in range(1, len(header))
            ]
        )  # fmt: skip
    return Table(row_name, col_name, tuple(rows), cols, np.array(values))


#: Constants of ``constants.csv`` that must be > 0 (masses, inertias, lengths, areas,
#: atmosphere, engine and surface limits; a zero or negative one is a wrong file, not a design).
POSITIVE_CONSTANTS: tuple[str, ...] = (
    "mass_slug", "g_fps2", "jxx_slugft2", "jyy_slugft2", "jzz_slugft2", "s_ft2", "b_ft",
    "cbar_ft", "xcgr", "c3", "c7", "c9", "rtod", "cz_beta_scale", "ail_norm_deg",
    "rdr_norm_deg", "el_norm_deg", "rho0_slugft3", "tfac_slope_per_ft", "t0_degr",
    "t_strat_degr", "h_strat_ft", "rho_exponent", "gamma_air", "r_air", "tgear_break",
    "tgear_k1", "tgear_k2", "pdot_tau_fast_ps", "rtau_low_ps", "rtau_high_ps",
    "el_limit_deg", "ail_limit_deg", "rdr_limit_deg", "el_rate_limit_dps",
    "ail_rate_limit_dps", "rdr_rate_limit_dps", "actuator_lag_s",
)  # fmt: skip
#: Constants the model needs (``constants.csv`` must have every one).
REQUIRED_CONSTANTS: tuple[str, ...] = (
    *(k for k in POSITIVE_CONSTANTS if "rate_limit" not in k and k != "actuator_lag_s"),
    "jxz_slugft2", "hx_slugft2ps", "c1", "c2", "c4", "c5", "c6", "c8", "cy_beta", "cy_ail",
    "cy_rdr", "cz_el", "tgear_c2", "rtau_slope",
)  # fmt: skip


def read_constants(path: Path) -> dict[str, float]:
    """Read ``constants.csv`` (columns name,value,unit,note) into a name -> value dict.

    Raises
    ------
    InputError
        When the file is missing or a row is malformed: a value that is not a finite number,
        a name twice, a ``POSITIVE_CONSTANTS`` value <= 0, a ``REQUIRED_CONSTANTS`` name
        missing (the message names the file, the line and the cell by name and column).
    """
    if not path.is_file():
        raise InputError(f"{path}: aircraft constants file missing")
    constants: dict[str, float] = {}
    lines: dict[str, int] = {}
    rows = [
        (i + 1, line)
        for i, line in enumerate(path.read_text().splitlines())
        if line.strip() and not line.startswith("#")
    ]
    for n, ((line_no, _), rec) in enumerate(
        zip(rows, csv.reader(line for _, line in rows), strict=True)
    ):
        if n == 0 and rec[:2] == ["name", "value"]:
            continue
        if len(rec) < 2 or not rec[0].strip():
            raise InputError(
                f"{path}:{line_no}: bad constant row {rec!r}; allowed: name,value,unit,note"
            )
        name = rec[0].strip()
        if name in constants:
            raise InputError(
                f"{path}:{line_no}: row {name!r}, column 1 (name): duplicate constant (also on "
                f"line {lines[name]}); allowed: each constant once"
            )
        positive = name in POSITIVE_CONSTANTS
        allowed = "a finite number > 0" if positive else "a finite number"
        value = _cell_number(path, line_no, f"row {name!r}, column 2 (value)", rec[1], allowed)
        if positive and not value > 0:
            raise InputError(
                f"{path}:{line_no}: row {name!r}, column 2 (value): {rec[1].strip()} must be > 0"
                f"; allowed: {allowed}"
            )
        constants[name], lines[name] = value, line_no
    missing = [k for k in REQUIRED_CONSTANTS if k not in constants]
    if missing:
        raise InputError(
            f"{path}: constant(s) {', '.join(missing)} missing; allowed: a row name,value,unit,"
            "note for each of " + ", ".join(REQUIRED_CONSTANTS)
        )
    return constants


def moment_constants(jxx: float, jyy: float, jzz: float, jxz: float) -> dict[str, float]:
    """Exact C1..C9 of the Stevens & Lewis moment equations (Sec. 1.5) from the inertias.

    Parameters
    ----------
    jxx, jyy, jzz, jxz : inertia [slug ft^2], Jxz positive in the Stevens convention
    """
    gam = jxx * jzz - jxz**2
    return {
        "c1": ((jyy - jzz) * jzz - jxz**2) / gam,
        "c2": (jxx - jyy + jzz) * jxz / gam,
        "c3": jzz / gam,
        "c4": jxz / gam,
        "c5": (jzz - jxx) / jyy,
        "c6": jxz / jyy,
        "c7": 1.0 / jyy,
        "c8": (jxx * (jxx - jyy) + jxz**2) / gam,
        "c9": jxx / gam,
    }
