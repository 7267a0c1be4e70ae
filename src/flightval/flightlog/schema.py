"""Run-log contract: MCAP magic, format name, topic names, contract field names, event
levels, unit constants and :func:`log_file_name` (the format is described in
:mod:`flightval.flightlog`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from flightval.errors import InputError
from flightval.paths import safe_component

MCAP_MAGIC = b"\x89MCAP0\r\n"
LOG_FORMAT = "flightval-log/2"
#: The first format: one JSON message per sample per topic (still read).
LOG_FORMAT_V1 = "flightval-log/1"
LOG_META_NAME = "flightval_log"

#: What a run log holds: "full" (every topic at every sample, pose and fix) or "summary"
#: (/aircraft/state and /aircraft/outputs at <= 10 Hz, events, metadata).
LogMode = Literal["full", "summary"]
LOG_MODES: tuple[str, ...] = ("full", "summary")
#: Highest sample rate of the state record of a "summary" log [Hz].
SUMMARY_RATE_HZ = 10.0

TOPIC_STATE = "/aircraft/state"
TOPIC_OUTPUTS = "/aircraft/outputs"
TOPIC_COMMAND = "/controls/command"
TOPIC_SURFACE = "/controls/surface"
TOPIC_CONTROLLER_STATE = "/controller/state"
TOPIC_GAINS = "/controller/gains"
TOPIC_REFERENCE = "/reference"
TOPIC_GUST = "/gust"
TOPIC_MEASURED = "/sensors/measured"
TOPIC_NOISE = "/sensors/noise"
TOPIC_PREDICTION = "/prediction/linear"
TOPIC_EVENTS = "/events"
TOPIC_POSE = "/aircraft/pose"
TOPIC_FIX = "/aircraft/fix"

#: The data topics of the contract, in the order a log lists them.
DATA_TOPICS: tuple[str, ...] = (
    TOPIC_STATE,
    TOPIC_OUTPUTS,
    TOPIC_COMMAND,
    TOPIC_SURFACE,
    TOPIC_CONTROLLER_STATE,
    TOPIC_GAINS,
    TOPIC_REFERENCE,
    TOPIC_GUST,
    TOPIC_MEASURED,
    TOPIC_NOISE,
    TOPIC_PREDICTION,
)
#: Fields of the topics whose fields the contract fixes (the others carry named states/gains).
CONTRACT_FIELDS: dict[str, tuple[str, ...]] = {
    TOPIC_STATE: (
        "vt_fps", "alpha_rad", "beta_rad", "phi_rad", "theta_rad", "psi_rad",
        "p_rps", "q_rps", "r_rps", "north_ft", "east_ft", "alt_ft", "power_pct",
    ),
    TOPIC_OUTPUTS: ("nz_g", "ny_g", "qbar_psf", "mach"),
    TOPIC_COMMAND: ("throttle", "elevator_deg", "aileron_deg", "rudder_deg"),
    TOPIC_SURFACE: ("elevator_deg", "aileron_deg", "rudder_deg"),
    TOPIC_GUST: ("u_w_fps", "v_w_fps", "w_w_fps", "p_w_rps", "q_w_rps", "r_w_rps"),
}  # fmt: skip
#: Topics the writer derives for Foxglove (not returned as data by :func:`read_log`).
FOXGLOVE_TOPICS: tuple[str, ...] = (TOPIC_EVENTS, TOPIC_POSE, TOPIC_FIX)

EVENT_LEVELS: dict[str, int] = {"info": 2, "warning": 3, "error": 4}
_LEVEL_NAMES: dict[int, str] = {
    0: "info",
    1: "info",
    2: "info",
    3: "warning",
    4: "error",
    5: "error",
}

FT2M = 0.3048


def summary_decimation(dt_s: float) -> int:
    """Every how many samples a "summary" log keeps one: ``ceil(0.1 s / dt_s)`` (at least 1)."""
    return max(1, math.ceil(1.0 / (SUMMARY_RATE_HZ * dt_s) - 1e-9))


def log_file_name(scenario: str, point: str, model: str, seed: int | str) -> str:
    """File name of a run log that says scenario, point, model and seed.

    Each part goes through ``flightval.paths.safe_component`` (characters other than letters,
    digits, ``.``, ``-`` and ``+`` become ``_``, at most 64 characters; "none" when nothing is
    left) so the name is safe on every file system, e.g.
    ``log_file_name("pitch step", "vt502_h0", "casadi", 7)``
    -> ``"pitch_step__vt502_h0__casadi__seed7.mcap"``.
    """

    def clean(text: object) -> str:
        try:
            return safe_component(text)
        except ValueError:
            return "none"

    return f"{clean(scenario)}__{clean(point)}__{clean(model)}__seed{clean(seed)}.mcap"


def _check_magic(path: Path) -> None:
    if not path.is_file():
        raise InputError(f"{path}: no such log file (expected an .mcap file)")
    with path.open("rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise InputError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")


def check_writer_arguments(
    dt_s: float, flush_every_s: float, mode: str, geodetic_origin: tuple | None
) -> int:
    """Check a log writer's arguments (InputError naming the bad one); the step in ns."""
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise InputError(f"dt_s = {dt_s!r}: the sample time must be a positive number [s]")
    dt_ns = round(dt_s * 1e9)
    if dt_ns < 1:
        raise InputError(f"dt_s = {dt_s!r}: below 1 ns, the log time resolution")
    if not (math.isfinite(flush_every_s) and flush_every_s > 0):
        raise InputError(f"flush_every_s = {flush_every_s!r}: must be a positive number [s]")
    if mode not in LOG_MODES:
        raise InputError(f"log mode {mode!r}: allowed are {', '.join(LOG_MODES)}")
    if geodetic_origin is not None and (
        len(geodetic_origin) != 3 or not abs(float(geodetic_origin[0])) < 90.0
    ):
        raise InputError(
            f"geodetic_origin = {geodetic_origin!r}: expected (lat_deg, lon_deg, alt_m) "
            "with |lat_deg| < 90"
        )
    return dt_ns
