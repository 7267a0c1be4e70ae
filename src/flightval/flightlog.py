"""MCAP run logs: one file per simulation run, viewable in Foxglove, readable as numpy arrays.

Log format (the contract between the simulator and the logger/replay)
--------------------------------------------------------------------
Time: sample ``k`` of a run is at ``t = k * dt_s``; the MCAP ``log_time`` and ``publish_time``
of its messages are ``k * dt_ns`` with ``dt_ns = round(dt_s * 1e9)``: integer nanoseconds from
the step counter, never wall clock.

Data channels: ``channels: dict[str, dict[str, numpy.ndarray]]`` maps topic -> field -> 1-D
array of length n (one value per sample). Each sample is one MCAP message per topic, JSON
encoded (``{"field": value, ...}``) with a titled JSON schema (title ``flightval.<topic>``).
Float64 values are written with Python's shortest round-trip ``repr``, so they read back
bit-exactly; NaN and infinity are written as ``null`` and read back as NaN.

==================  ==========================================================================
topic               fields (units in the name)
==================  ==========================================================================
/aircraft/state     vt_fps alpha_rad beta_rad phi_rad theta_rad psi_rad p_rps q_rps r_rps
                    north_ft east_ft alt_ft power_pct
/aircraft/outputs   nz_g ny_g qbar_psf mach
/controls/command   throttle elevator_deg aileron_deg rudder_deg
/controls/surface   elevator_deg aileron_deg rudder_deg (actual actuator positions)
/controller/state   one field per controller state (its state_names)
/controller/gains   named gains (scheduled or constant), e.g. k_alpha, k_q, k_i
/reference          commanded values, each field named exactly like the response field it
                    commands in /aircraft/state or /aircraft/outputs (e.g. q_rps, phi_rad,
                    beta_rad, nz_g); absolute values, not deviations
/gust               u_w_fps v_w_fps w_w_fps p_w_rps q_w_rps r_w_rps (body axis)
/sensors/measured   the measured signals, e.g. alpha_rad q_rps nz_g
/sensors/noise      the noise added to them, same field names
==================  ==========================================================================

Events: ``(t_s, level, text)`` with level in {"info", "warning", "error"}, e.g.
``(0.0, "info", "trim converged ...")``, ``(t, "info", "command step q_rps 0 -> 0.0873")``,
``(t, "warning", "elevator saturated")``, ``(t, "error", "departure: alpha beyond data
range")``, ``(t_end, "info", "end")``. They are written as ``foxglove.Log`` messages on
``/events`` (level INFO=2, WARNING=3, ERROR=4) at the sample ``round(t_s / dt_s)``.

Foxglove extras, derived from /aircraft/state:

- ``/aircraft/pose``: ``foxglove.FrameTransform`` from frame ``ned`` (x north, y east, z down,
  metres) to ``aircraft`` (body axes: x forward, y right wing, z down), translation
  (north, east, -alt) * 0.3048 m, rotation the 3-2-1 Euler (psi, theta, phi) quaternion. One
  transform at t = 0 from ``world`` (z up) to ``ned`` (a half turn about x) lets the 3D panel
  show the aircraft upright with ``world`` as display frame.
- ``/aircraft/fix``: ``foxglove.LocationFix`` when a geodetic origin ``(lat_deg, lon_deg,
  alt_m)`` is given: the point north_ft = east_ft = alt_ft = 0 sits at the origin; latitude and
  longitude follow from north/east on the WGS-84 ellipsoid's local radii of curvature (flat
  Earth about the origin), altitude = alt_m + 0.3048 * alt_ft.

Metadata (MCAP metadata records, str -> str): ``"run"`` (scenario, point, model, seed, dt_s,
flightval version, package versions, git revision), ``"scenario"`` (validated scenario as
JSON), ``"trim"``, ``"linear_model"``, ``"controller"``, ``"verdicts"`` (JSON strings).
Attachments may carry the same larger JSON blobs. The writer adds a record ``"flightval_log"``
(format, dt_s, dt_ns, flush_every_s, geodetic origin) that the reader uses for the time base.

Crash safety: the writer ends a chunk (``mcap`` ``Writer.flush``) at least every
``flush_every_s`` of simulated time, so a killed run loses at most that window; chunks carry
message indexes (``IndexType.ALL``) as Foxglove requires. A file without footer (killed writer)
is salvaged with :func:`recover`.

Reading: :func:`read_log` gives a :class:`LogData` (per topic a dict field -> numpy array, times
from the step counter, metadata, events); :func:`iter_log` streams one log message by message
and :func:`iter_logs` reads files and folders one log at a time; :func:`log_info` summarises a
log (also a truncated one). Bad input (not an MCAP file, truncated, no messages, a requested
topic missing) raises :class:`flightval.errors.InputError`.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import struct
import tempfile
from collections.abc import Generator, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np

from flightval import __version__
from flightval.errors import InputError
from flightval.paths import safe_component
from flightval.serialize import to_jsonable

MCAP_MAGIC = b"\x89MCAP0\r\n"
LOG_FORMAT = "flightval-log/1"
LOG_META_NAME = "flightval_log"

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
_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3

# Compact JSON schemas of the Foxglove message types we write (field names and types as in
# the foxglove schemas' jsonschema definitions; Foxglove recognises them by title).
_TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_FOXGLOVE_SCHEMAS: dict[str, dict] = {
    "foxglove.FrameTransform": {
        "title": "foxglove.FrameTransform",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": {**_VEC3, "title": "foxglove.Vector3"},
            "rotation": {**_QUAT, "title": "foxglove.Quaternion"},
        },
    },
    "foxglove.LocationFix": {
        "title": "foxglove.LocationFix",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "latitude": {"type": "number"},
            "longitude": {"type": "number"},
            "altitude": {"type": "number"},
            "position_covariance": {"type": "array", "items": {"type": "number"}},
            "position_covariance_type": {"type": "integer"},
        },
    },
    "foxglove.Log": {
        "title": "foxglove.Log",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "level": {"type": "integer"},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer"},
        },
    },
}


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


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


def _num(value: float) -> str:
    """JSON text of a float that reads back bit-exactly (non-finite -> null)."""
    v = float(value)
    return repr(v) if math.isfinite(v) else "null"


def _stamp(t_ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def euler_to_quaternion(phi_rad: float, theta_rad: float, psi_rad: float) -> tuple[float, ...]:
    """Quaternion (x, y, z, w) of the 3-2-1 Euler rotation body -> NED.

    Stevens & Lewis, *Aircraft Control and Simulation*, 3rd ed., eq. (1.8-18).
    """
    cf, sf = math.cos(phi_rad / 2), math.sin(phi_rad / 2)
    ct, st = math.cos(theta_rad / 2), math.sin(theta_rad / 2)
    cp, sp = math.cos(psi_rad / 2), math.sin(psi_rad / 2)
    w = cf * ct * cp + sf * st * sp
    x = sf * ct * cp - cf * st * sp
    y = cf * st * cp + sf * ct * sp
    z = cf * ct * sp - sf * st * cp
    return (x, y, z, w)


def ned_to_geodetic(
    north_m: float, east_m: float, origin: tuple[float, float, float]
) -> tuple[float, float]:
    """Latitude and longitude [deg] of a point north/east [m] of a geodetic origin.

    Flat Earth about the origin with the WGS-84 meridian and prime-vertical radii of curvature
    M = a(1-e²)/(1-e² sin²φ)^1.5, N = a/(1-e² sin²φ)^0.5.
    """
    lat0 = math.radians(origin[0])
    s2 = math.sin(lat0) ** 2
    r_meridian = _WGS84_A_M * (1 - _WGS84_E2) / (1 - _WGS84_E2 * s2) ** 1.5
    r_normal = _WGS84_A_M / math.sqrt(1 - _WGS84_E2 * s2)
    lat = origin[0] + math.degrees(north_m / r_meridian)
    lon = origin[1] + math.degrees(east_m / (r_normal * math.cos(lat0)))
    return lat, lon


def _check_magic(path: Path) -> None:
    if not path.is_file():
        raise InputError(f"{path}: no such log file (expected an .mcap file)")
    with path.open("rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise InputError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


class RunLogWriter:
    """Writer of one run's MCAP log; a context manager that always finishes the file.

    Parameters
    ----------
    path : the .mcap file to create (its folder is created; an existing file is replaced)
    dt_s : sample time [s]; sample ``k`` is logged at ``log_time = k * round(dt_s * 1e9)`` [ns]
    metadata : MCAP metadata records, name -> {key: value} (non-str values are JSON-encoded)
    flush_every_s : end a chunk at least this often [s of simulated time]
    geodetic_origin : (lat_deg, lon_deg, alt_m) of north = east = alt = 0; adds /aircraft/fix

    The file is finished (summary and footer written) on leaving the ``with`` block, also on an
    exception or KeyboardInterrupt, after an "error" event naming the exception.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        dt_s: float,
        metadata: Mapping[str, Mapping[str, Any]] | None = None,
        flush_every_s: float = 2.0,
        geodetic_origin: tuple[float, float, float] | None = None,
    ) -> None:
        from mcap.writer import CompressionType, IndexType, Writer

        if not (math.isfinite(dt_s) and dt_s > 0):
            raise InputError(f"dt_s = {dt_s!r}: the sample time must be a positive number [s]")
        self.dt_ns = round(dt_s * 1e9)
        if self.dt_ns < 1:
            raise InputError(f"dt_s = {dt_s!r}: below 1 ns, the log time resolution")
        if not (math.isfinite(flush_every_s) and flush_every_s > 0):
            raise InputError(f"flush_every_s = {flush_every_s!r}: must be a positive number [s]")
        if geodetic_origin is not None and (
            len(geodetic_origin) != 3 or not abs(float(geodetic_origin[0])) < 90.0
        ):
            raise InputError(
                f"geodetic_origin = {geodetic_origin!r}: expected (lat_deg, lon_deg, alt_m) "
                "with |lat_deg| < 90"
            )
        self.path = Path(path)
        self.dt_s = float(dt_s)
        self.flush_every_s = float(flush_every_s)
        self._flush_steps = max(1, math.floor(flush_every_s / dt_s + 1e-9))
        self.geodetic_origin: tuple[float, float, float] | None = (
            None
            if geodetic_origin is None
            else (
                float(geodetic_origin[0]),
                float(geodetic_origin[1]),
                float(geodetic_origin[2]),
            )
        )
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream: BinaryIO = self.path.open("wb")
        self._writer = Writer(
            self._stream, compression=CompressionType.ZSTD, index_types=IndexType.ALL
        )
        self._writer.start(profile="", library=f"flightval {__version__}")
        self._channels: dict[str, tuple[int, tuple[str, ...], str]] = {}
        self._schemas: dict[str, int] = {}
        self._last_step = -1
        self._flush_anchor = 0
        self._last_flush_step = -1
        self._pose_started = False
        self._closed = False
        self.message_count = 0
        log_meta = {
            "format": LOG_FORMAT,
            "dt_s": repr(self.dt_s),
            "dt_ns": str(self.dt_ns),
            "flush_every_s": repr(self.flush_every_s),
            "flightval_version": __version__,
        }
        if self.geodetic_origin is not None:
            log_meta["geodetic_origin"] = json.dumps(list(self.geodetic_origin))
        try:
            self.add_metadata(LOG_META_NAME, log_meta)
            for name, record in (metadata or {}).items():
                self.add_metadata(name, record)
            self._writer.flush()
        except BaseException:
            self.close()
            raise

    # context manager --------------------------------------------------------------------------
    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> Literal[False]:
        if exc_type is not None and not self._closed:
            try:
                self.event(max(self._last_step, 0), "error", f"run aborted: {exc_type.__name__}")
            except Exception:  # the file must still be finished
                pass
        self.close()
        return False

    def close(self) -> None:
        """Finish the file (summary, indexes, footer) and close it; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._stream.close()

    @property
    def last_flush_step(self) -> int:
        """Step of the latest flush: every message written before it is in the file (-1: none)."""
        return self._last_flush_step

    @property
    def last_step(self) -> int:
        """Step of the latest sample or event written (-1 before the first)."""
        return self._last_step

    # records ----------------------------------------------------------------------------------
    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Add an MCAP metadata record ``name`` (values that are not str are JSON-encoded)."""
        self._check_open()
        record = {
            str(k): v if isinstance(v, str) else json.dumps(to_jsonable(v)) for k, v in data.items()
        }
        self._writer.add_metadata(name, record)

    def add_attachment(
        self, name: str, data: bytes | str | Mapping | list, media_type: str = "application/json"
    ) -> None:
        """Attach a blob (bytes, text, or JSON data) to the log at the current sim time."""
        self._check_open()
        if isinstance(data, bytes):
            blob = data
        elif isinstance(data, str):
            blob = data.encode()
        else:
            blob = json.dumps(to_jsonable(data)).encode()
        t_ns = max(self._last_step, 0) * self.dt_ns
        self._writer.add_attachment(
            create_time=t_ns, log_time=t_ns, name=name, media_type=media_type, data=blob
        )

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: the log writer is already closed")

    def _schema_id(self, title: str, schema: dict) -> int:
        if title not in self._schemas:
            self._schemas[title] = self._writer.register_schema(
                name=title, encoding="jsonschema", data=json.dumps(schema).encode()
            )
        return self._schemas[title]

    def _data_channel(
        self, topic: str, fields: tuple[str, ...]
    ) -> tuple[int, tuple[str, ...], str]:
        known = self._channels.get(topic)
        if known is not None:
            return known
        if not topic.startswith("/") or not fields:
            raise InputError(f"topic {topic!r}: topics start with '/' and carry at least one field")
        title = "flightval" + topic.replace("/", ".")
        schema = {
            "title": title,
            "type": "object",
            "properties": {f: {"type": ["number", "null"]} for f in fields},
        }
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="json", schema_id=self._schema_id(title, schema)
        )
        template = "{" + ",".join(f"{json.dumps(f)}:%s" for f in fields) + "}"
        self._channels[topic] = (channel_id, fields, template)
        return self._channels[topic]

    def _foxglove_channel(self, topic: str, schema_name: str) -> int:
        known = self._channels.get(topic)
        if known is None:
            sid = self._schema_id(schema_name, _FOXGLOVE_SCHEMAS[schema_name])
            cid = self._writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            known = self._channels[topic] = (cid, (), "")
        return known[0]

    def _put(self, channel_id: int, t_ns: int, payload: bytes) -> None:
        self._writer.add_message(
            channel_id=channel_id, log_time=t_ns, publish_time=t_ns, data=payload, sequence=0
        )
        self.message_count += 1

    def _advance(self, step: int) -> int:
        step = int(step)
        if step < 0 or step < self._last_step:
            raise ValueError(
                f"step {step}: steps must be non-negative and non-decreasing "
                f"(last written {self._last_step})"
            )
        self._last_step = step
        return step

    def _maybe_flush(self, step: int) -> None:
        if step - self._flush_anchor >= self._flush_steps:
            self._writer.flush()
            self._flush_anchor = self._last_flush_step = step

    def flush(self) -> None:
        """End the current chunk now and push it to the file."""
        self._check_open()
        self._writer.flush()
        self._flush_anchor = max(self._last_step, 0)
        self._last_flush_step = self._last_step

    # samples and events ----------------------------------------------------------------------
    def write_sample(self, step: int, messages: Mapping[str, Mapping[str, float]]) -> None:
        """Write one sample: one message per topic at ``log_time = step * dt_ns``.

        Parameters
        ----------
        step : integer sample counter (non-decreasing)
        messages : topic -> {field: value}; a topic's field names are fixed by its first sample
        """
        self._check_open()
        step = self._advance(step)
        t_ns = step * self.dt_ns
        for topic, values in messages.items():
            if not values:  # e.g. a controller without states: no channel
                continue
            channel_id, fields, template = self._data_channel(topic, tuple(values))
            try:
                text = template % tuple(_num(values[f]) for f in fields)
            except KeyError as exc:
                raise InputError(
                    f"topic {topic}: field {exc.args[0]!r} missing at step {step}; "
                    f"fields are {', '.join(fields)}"
                ) from None
            if len(values) != len(fields):
                extra = sorted(set(values) - set(fields))
                raise InputError(
                    f"topic {topic}: fields {extra} at step {step} not in its first sample"
                )
            self._put(channel_id, t_ns, text.encode())
        state = messages.get(TOPIC_STATE)
        if state is not None:
            self._write_pose(t_ns, state)
        self._maybe_flush(step)

    def _write_pose(self, t_ns: int, state: Mapping[str, float]) -> None:
        try:
            north, east, alt = (float(state[k]) for k in ("north_ft", "east_ft", "alt_ft"))
            phi, theta, psi = (float(state[k]) for k in ("phi_rad", "theta_rad", "psi_rad"))
        except KeyError:
            return
        if not all(math.isfinite(v) for v in (north, east, alt, phi, theta, psi)):
            return
        cid = self._foxglove_channel(TOPIC_POSE, "foxglove.FrameTransform")
        if not self._pose_started:
            self._pose_started = True
            world = {
                "timestamp": _stamp(0),
                "parent_frame_id": "world",
                "child_frame_id": "ned",
                "translation": {"x": 0.0, "y": 0.0, "z": 0.0},
                "rotation": {"x": 1.0, "y": 0.0, "z": 0.0, "w": 0.0},
            }
            self._put(cid, t_ns, json.dumps(world).encode())
        qx, qy, qz, qw = euler_to_quaternion(phi, theta, psi)
        pose = {
            "timestamp": _stamp(t_ns),
            "parent_frame_id": "ned",
            "child_frame_id": "aircraft",
            "translation": {"x": north * FT2M, "y": east * FT2M, "z": -alt * FT2M},
            "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
        }
        self._put(cid, t_ns, json.dumps(pose).encode())
        if self.geodetic_origin is not None:
            lat, lon = ned_to_geodetic(north * FT2M, east * FT2M, self.geodetic_origin)
            fix = {
                "timestamp": _stamp(t_ns),
                "frame_id": "aircraft",
                "latitude": lat,
                "longitude": lon,
                "altitude": self.geodetic_origin[2] + alt * FT2M,
                "position_covariance": [0.0] * 9,
                "position_covariance_type": 0,
            }
            fid = self._foxglove_channel(TOPIC_FIX, "foxglove.LocationFix")
            self._put(fid, t_ns, json.dumps(fix).encode())

    def event(self, step: int, level: str, text: str) -> None:
        """Write an event as a ``foxglove.Log`` on /events; "error" events are flushed at once.

        Parameters
        ----------
        step : sample counter of the event
        level : "info", "warning" or "error"
        text : the message
        """
        self._check_open()
        if level not in EVENT_LEVELS:
            raise InputError(f"event level {level!r}: allowed are {', '.join(EVENT_LEVELS)}")
        step = self._advance(step)
        t_ns = step * self.dt_ns
        cid = self._foxglove_channel(TOPIC_EVENTS, "foxglove.Log")
        message = {
            "timestamp": _stamp(t_ns),
            "level": EVENT_LEVELS[level],
            "message": str(text),
            "name": "flightval",
            "file": "",
            "line": 0,
        }
        self._put(cid, t_ns, json.dumps(message).encode())
        if level == "error":
            self.flush()

    def write_channels(
        self,
        channels: Mapping[str, Mapping[str, np.ndarray]],
        start_step: int = 0,
        events: Iterable[tuple[float, str, str]] = (),
    ) -> int:
        """Write whole time histories: sample ``i`` of every array goes to step ``start_step + i``.

        Parameters
        ----------
        channels : topic -> field -> 1-D array, all of the same length n
        start_step : step of the first sample
        events : (t_s, level, text) written in time order between the samples, at step
            ``round(t_s / dt_s)``

        Returns
        -------
        int : number of samples written
        """
        columns: dict[str, tuple[tuple[str, ...], list[list[float]]]] = {}
        n = None
        for topic, fields in channels.items():
            names = tuple(fields)
            if not names:
                continue
            cols = []
            for name in names:
                arr = np.asarray(fields[name], dtype=float)
                if arr.ndim != 1:
                    raise InputError(f"channels[{topic!r}][{name!r}]: expected a 1-D array")
                if n is None:
                    n = arr.size
                elif arr.size != n:
                    raise InputError(
                        f"channels[{topic!r}][{name!r}]: {arr.size} samples, others have {n}"
                    )
                cols.append(arr.tolist())
            columns[topic] = (names, cols)
        n = n or 0
        pending = sorted(
            ((self._event_step(t), level, text) for t, level, text in events),
            key=lambda e: e[0],
        )
        ei = 0
        for i in range(n):
            step = start_step + i
            while ei < len(pending) and pending[ei][0] <= step:
                self.event(max(pending[ei][0], self._last_step), pending[ei][1], pending[ei][2])
                ei += 1
            sample = {
                topic: dict(zip(names, (c[i] for c in cols), strict=True))
                for topic, (names, cols) in columns.items()
            }
            self.write_sample(step, sample)
        for step, level, text in pending[ei:]:
            self.event(max(step, self._last_step), level, text)
        return n

    def _event_step(self, t_s: float) -> int:
        return round(float(t_s) / self.dt_s)


def run_metadata(
    *, scenario: str, point: str, model: str, seed: int | str, dt_s: float, **extra: Any
) -> dict[str, str]:
    """The "run" metadata record: scenario, point, model, seed, dt_s, versions, git revision.

    Package versions come from the installed distributions (numpy, scipy, casadi, jsbsim,
    control, mcap, foxglove-sdk); the git revision from ``git rev-parse HEAD`` in the source
    tree when it is a git checkout, else "unknown". ``extra`` items are added (non-str values
    JSON-encoded).
    """
    import importlib.metadata as im
    import subprocess

    versions = {}
    for dist in ("numpy", "scipy", "casadi", "jsbsim", "control", "mcap", "foxglove-sdk"):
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
    record = {
        "scenario": str(scenario),
        "point": str(point),
        "model": str(model),
        "seed": str(seed),
        "dt_s": repr(float(dt_s)),
        "flightval_version": __version__,
        "package_versions": json.dumps(versions),
        "git_revision": rev or "unknown",
    }
    record.update(
        {k: v if isinstance(v, str) else json.dumps(to_jsonable(v)) for k, v in extra.items()}
    )
    return record


def write_run_log(
    path: str | Path,
    *,
    dt_s: float,
    channels: Mapping[str, Mapping[str, np.ndarray]],
    events: Iterable[tuple[float, str, str]] = (),
    metadata: Mapping[str, Mapping[str, Any]] | None = None,
    attachments: Mapping[str, bytes | str | Mapping | list] | None = None,
    flush_every_s: float = 2.0,
    geodetic_origin: tuple[float, float, float] | None = None,
) -> Path:
    """Write a whole run (time histories, events, metadata, attachments) to one MCAP file.

    Returns the path written. See :class:`RunLogWriter` for the parameters.
    """
    with RunLogWriter(
        path,
        dt_s=dt_s,
        metadata=metadata,
        flush_every_s=flush_every_s,
        geodetic_origin=geodetic_origin,
    ) as writer:
        for name, blob in (attachments or {}).items():
            writer.add_attachment(name, blob)
        writer.write_channels(channels, events=events)
    return Path(path)


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LogEvent:
    """An event of a run: time [s], step, level ("info", "warning", "error") and text."""

    t_s: float
    step: int
    level: str
    text: str

    def to_dict(self) -> dict:
        return {"t_s": self.t_s, "step": self.step, "level": self.level, "text": self.text}


@dataclass(frozen=True)
class LogData:
    """A run log read back into numpy arrays.

    Attributes
    ----------
    path : the file read
    dt_s : sample time [s] (None for a log not written by flightval)
    topics : topic -> field -> values (float64, one per message)
    time_s : topic -> message times [s] (``step * dt_s``)
    steps : topic -> integer sample counters
    metadata : MCAP metadata records, name -> {key: value}
    events : the /events log messages in time order
    attachments : names of the attachments
    """

    path: str
    dt_s: float | None
    topics: dict[str, dict[str, np.ndarray]]
    time_s: dict[str, np.ndarray]
    steps: dict[str, np.ndarray]
    metadata: dict[str, dict[str, str]]
    events: tuple[LogEvent, ...]
    attachments: tuple[str, ...] = ()

    def has(self, topic: str, name: str | None = None) -> bool:
        """Whether the log holds the topic (and the field)."""
        return topic in self.topics and (name is None or name in self.topics[topic])

    def field(self, topic: str, name: str) -> np.ndarray:
        """Values of one field; InputError naming what the log holds when it is missing."""
        if topic not in self.topics:
            raise InputError(
                f"{self.path}: no topic {topic}; the log has {', '.join(self.topics) or 'none'}"
            )
        if name not in self.topics[topic]:
            raise InputError(
                f"{self.path}: topic {topic} has no field {name!r}; it has "
                f"{', '.join(self.topics[topic])}"
            )
        return self.topics[topic][name]

    @property
    def run(self) -> dict[str, str]:
        """The "run" metadata record (scenario, point, model, seed, ...), empty if absent."""
        return dict(self.metadata.get("run", {}))

    def label(self) -> str:
        """Short label for tables and legends: model and seed when known, else the file stem."""
        run = self.run
        if "model" in run or "seed" in run:
            return f"{run.get('model', '?')} seed {run.get('seed', '?')}"
        return Path(self.path).stem

    def to_dict(self) -> dict:
        return {
            "path": self.path,
            "dt_s": self.dt_s,
            "topics": {t: {f: v.tolist() for f, v in fs.items()} for t, fs in self.topics.items()},
            "time_s": {t: v.tolist() for t, v in self.time_s.items()},
            "metadata": self.metadata,
            "events": [e.to_dict() for e in self.events],
            "attachments": list(self.attachments),
        }


@dataclass(frozen=True)
class LogSample:
    """One message of a streamed log: topic, step, time [s] and field values."""

    topic: str
    step: int
    t_s: float
    values: dict[str, float]


def _open_seeking(path: Path):
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    _check_magic(path)
    stream = path.open("rb")
    try:
        reader = make_reader(stream)
        summary = reader.get_summary()
    except (McapError, struct.error, ValueError, EOFError) as exc:
        stream.close()
        raise InputError(
            f"{path}: the MCAP file is truncated or damaged ({exc}); salvage it with "
            f"`flightval log recover {path} -o FIXED.mcap`"
        ) from None
    if summary is None:
        stream.close()
        raise InputError(
            f"{path}: the MCAP file has no summary (truncated?); salvage it with "
            f"`flightval log recover {path} -o FIXED.mcap`"
        )
    return stream, reader, summary


def _metadata(reader) -> dict[str, dict[str, str]]:
    return {m.name: dict(m.metadata) for m in reader.iter_metadata()}


def _time_base(metadata: Mapping[str, Mapping[str, str]]) -> tuple[float | None, int | None]:
    log_meta = metadata.get(LOG_META_NAME, {})
    try:
        return float(log_meta["dt_s"]), int(log_meta["dt_ns"])
    except (KeyError, ValueError):
        return None, None


def _decode_values(data: bytes) -> dict[str, float]:
    obj = json.loads(data)
    return {k: (math.nan if v is None else float(v)) for k, v in obj.items()}


def _decode_event(data: bytes, step: int, t_s: float) -> LogEvent:
    obj = json.loads(data)
    level = _LEVEL_NAMES.get(int(obj.get("level", 2)), "info")
    return LogEvent(t_s=t_s, step=step, level=level, text=str(obj.get("message", "")))


def _step_time(log_time: int, dt_s: float | None, dt_ns: int | None) -> tuple[int, float]:
    if dt_ns and dt_s is not None:
        step = log_time // dt_ns
        return step, step * dt_s
    return log_time, log_time * 1e-9


def iter_log(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[LogSample]:
    """Stream the data messages of a log in time order (chunk by chunk, little memory).

    Parameters
    ----------
    path : the .mcap file
    topics : data topics to yield (default: every data topic; events and pose are skipped)
    """
    path = Path(path)
    stream, reader, _summary = _open_seeking(path)
    with stream:
        dt_s, dt_ns = _time_base(_metadata(reader))
        wanted = None if topics is None else list(topics)
        for _schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=True):
            if channel.topic in FOXGLOVE_TOPICS:
                continue
            step, t_s = _step_time(message.log_time, dt_s, dt_ns)
            yield LogSample(channel.topic, step, t_s, _decode_values(message.data))


def read_log(path: str | Path, topics: Iterable[str] | None = None) -> LogData:
    """Read a run log into numpy arrays by topic and field.

    Parameters
    ----------
    path : the .mcap file
    topics : the data topics to read (default: all); each must be in the log

    Raises
    ------
    InputError : not an MCAP file, truncated, no messages, or a requested topic missing
    """
    path = Path(path)
    stream, reader, summary = _open_seeking(path)
    with stream:
        metadata = _metadata(reader)
        dt_s, dt_ns = _time_base(metadata)
        present = {ch.topic for ch in summary.channels.values()}
        n_messages = summary.statistics.message_count if summary.statistics else None
        if not present or n_messages == 0:
            raise InputError(f"{path}: the log holds no messages")
        wanted = None if topics is None else list(topics)
        if wanted is not None:
            missing = [t for t in wanted if t not in present]
            if missing:
                raise InputError(
                    f"{path}: topic(s) {', '.join(missing)} not in the log; it has "
                    f"{', '.join(sorted(present))}"
                )
        if wanted is None:
            query = sorted(present - {TOPIC_POSE, TOPIC_FIX})
        else:
            query = [*wanted, TOPIC_EVENTS]
        names: dict[str, tuple[str, ...]] = {}
        rows: dict[str, list[tuple]] = {}
        times: dict[str, list[int]] = {}
        events: list[LogEvent] = []
        # file order (flightval writes in time order); sorted by log time per topic below,
        # which is much faster than the reader's merged log-time order
        for _schema, channel, message in reader.iter_messages(topics=query, log_time_order=False):
            topic = channel.topic
            if topic == TOPIC_EVENTS:
                step, t_s = _step_time(message.log_time, dt_s, dt_ns)
                events.append(_decode_event(message.data, step, t_s))
                continue
            if topic in (TOPIC_POSE, TOPIC_FIX):
                continue
            obj = json.loads(message.data)
            keys = names.setdefault(topic, tuple(obj))
            if len(obj) != len(keys) or tuple(obj) != keys:
                raise InputError(
                    f"{path}: topic {topic} changes its fields at log time {message.log_time} ns"
                )
            rows.setdefault(topic, []).append(tuple(obj.values()))
            times.setdefault(topic, []).append(message.log_time)
        attachments = tuple(a.name for a in reader.iter_attachments())
    if not rows:
        raise InputError(
            f"{path}: no data topics in the log (expected some of {', '.join(DATA_TOPICS)})"
        )
    topics_out: dict[str, dict[str, np.ndarray]] = {}
    step_arrays: dict[str, np.ndarray] = {}
    time_s: dict[str, np.ndarray] = {}
    for topic, table in rows.items():
        log_time = np.asarray(times[topic], dtype=np.int64)
        values = np.array(table, dtype=float).reshape(len(table), len(names[topic]))
        if np.any(np.diff(log_time) < 0):
            order = np.argsort(log_time, kind="stable")
            log_time, values = log_time[order], values[order]
        if dt_ns:
            step_arrays[topic] = log_time // dt_ns
            time_s[topic] = step_arrays[topic] * dt_s
        else:
            step_arrays[topic] = log_time
            time_s[topic] = log_time * 1e-9
        topics_out[topic] = {
            name: np.ascontiguousarray(values[:, i]) for i, name in enumerate(names[topic])
        }
    events.sort(key=lambda e: e.step)
    return LogData(
        path=str(path),
        dt_s=dt_s,
        topics=topics_out,
        time_s=time_s,
        steps=step_arrays,
        metadata=metadata,
        events=tuple(events),
        attachments=attachments,
    )


def find_logs(paths: Iterable[str | Path]) -> list[Path]:
    """Expand files and folders (their ``*.mcap``, sorted) into a list of log files."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            logs = sorted(p.glob("*.mcap"))
            if not logs:
                raise InputError(f"{p}: folder holds no .mcap logs")
            found += logs
        elif p.exists():
            found.append(p)
        else:
            raise InputError(f"{p}: no such log file or folder")
    if not found:
        raise InputError("no logs given (expected LOG.mcap files or folders of them)")
    return found


def iter_logs(
    paths: str | Path | Iterable[str | Path], topics: Iterable[str] | None = None
) -> Iterator[LogData]:
    """Read logs one at a time from files and folders (only one log in memory at once)."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    wanted = None if topics is None else tuple(topics)
    for p in find_logs(paths):
        yield read_log(p, wanted)


# --------------------------------------------------------------------------------------------
# Info and recovery
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TopicInfo:
    """One channel of a log: topic, schema name, message count and field names."""

    topic: str
    schema: str
    message_count: int
    fields: tuple[str, ...]

    def to_dict(self) -> dict:
        return {
            "topic": self.topic,
            "schema": self.schema,
            "message_count": self.message_count,
            "fields": list(self.fields),
        }


@dataclass(frozen=True)
class LogInfo:
    """Summary of a log: topics, counts, time range [s], metadata keys, chunk indexing.

    ``complete`` is False for a file without footer (then the counts come from streaming the
    complete chunks, which is what :func:`recover` would salvage).
    """

    path: str
    complete: bool
    message_count: int
    start_time_s: float | None
    end_time_s: float | None
    dt_s: float | None
    topics: tuple[TopicInfo, ...]
    metadata: dict[str, tuple[str, ...]]
    attachments: tuple[str, ...]
    chunk_count: int
    chunks_have_message_indexes: bool

    @property
    def duration_s(self) -> float | None:
        if self.start_time_s is None or self.end_time_s is None:
            return None
        return self.end_time_s - self.start_time_s

    def to_dict(self) -> dict:
        return {
            "path": self.path,
            "complete": self.complete,
            "message_count": self.message_count,
            "start_time_s": self.start_time_s,
            "end_time_s": self.end_time_s,
            "duration_s": self.duration_s,
            "dt_s": self.dt_s,
            "topics": [t.to_dict() for t in self.topics],
            "metadata": {k: list(v) for k, v in self.metadata.items()},
            "attachments": list(self.attachments),
            "chunk_count": self.chunk_count,
            "chunks_have_message_indexes": self.chunks_have_message_indexes,
        }


def _schema_fields(schema) -> tuple[str, ...]:
    if schema is None or schema.encoding != "jsonschema":
        return ()
    try:
        return tuple(json.loads(schema.data).get("properties", {}))
    except ValueError:
        return ()


def log_info(path: str | Path) -> LogInfo:
    """Summarise a log (also a truncated one: then ``complete`` is False)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    _check_magic(path)
    with path.open("rb") as stream:
        try:
            reader = make_reader(stream)
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError, EOFError):
            summary = None
        if summary is None:
            return _streamed_info(path)
        metadata = _metadata(reader)
        attachments = tuple(a.name for a in reader.iter_attachments())
    dt_s, dt_ns = _time_base(metadata)
    stats = summary.statistics
    counts = dict(stats.channel_message_counts) if stats else {}
    topics = tuple(
        TopicInfo(
            ch.topic,
            summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else "",
            int(counts.get(cid, 0)),
            _schema_fields(summary.schemas.get(ch.schema_id)),
        )
        for cid, ch in sorted(summary.channels.items())
    )
    n = int(stats.message_count) if stats else sum(t.message_count for t in topics)
    start = end = None
    if stats and n:
        start = _step_time(stats.message_start_time, dt_s, dt_ns)[1]
        end = _step_time(stats.message_end_time, dt_s, dt_ns)[1]
    chunks = summary.chunk_indexes
    return LogInfo(
        path=str(path),
        complete=True,
        message_count=n,
        start_time_s=start,
        end_time_s=end,
        dt_s=dt_s,
        topics=topics,
        metadata={k: tuple(v) for k, v in metadata.items()},
        attachments=attachments,
        chunk_count=len(chunks),
        chunks_have_message_indexes=all(bool(c.message_index_offsets) for c in chunks),
    )


def _stream_records(stream: BinaryIO) -> Generator[tuple[str, Any], None, str]:
    """Yield ("chunk", [records]) and ("record", record) until the data ends or breaks.

    The generator returns the reason it stopped ("footer" for a complete file).
    """
    from mcap.records import Chunk, Footer
    from mcap.stream_reader import StreamReader, breakup_chunk

    reader = StreamReader(stream, emit_chunks=True, validate_crcs=True)
    records = reader.records
    while True:
        try:
            record = next(records)
            if isinstance(record, Chunk):
                yield "chunk", breakup_chunk(record, validate_crc=True)
            else:
                yield "record", record
            if isinstance(record, Footer):
                return "footer"
        except StopIteration:
            return "footer"
        except Exception as exc:  # any damage at the tail ends the salvage (McapError, zstd, ...)
            return f"{type(exc).__name__}: {exc}".strip(": ")


def _streamed_info(path: Path) -> LogInfo:
    from mcap.records import Attachment, Channel, Message, Metadata, Schema

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[int, int] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: list[str] = []
    times: list[int] = []
    n_chunks = 0
    with path.open("rb") as stream:
        for kind, payload in _stream_records(stream):
            recs = payload if kind == "chunk" else [payload]
            n_chunks += kind == "chunk"
            for rec in recs:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
                    if not times:
                        times = [rec.log_time, rec.log_time]
                    times = [min(times[0], rec.log_time), max(times[1], rec.log_time)]
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Attachment):
                    attachments.append(rec.name)
    dt_s, dt_ns = _time_base(metadata)
    topics = tuple(
        TopicInfo(
            ch.topic,
            schemas[ch.schema_id].name if ch.schema_id in schemas else "",
            counts.get(cid, 0),
            _schema_fields(schemas.get(ch.schema_id)),
        )
        for cid, ch in sorted(channels.items())
    )
    return LogInfo(
        path=str(path),
        complete=False,
        message_count=sum(counts.values()),
        start_time_s=_step_time(times[0], dt_s, dt_ns)[1] if times else None,
        end_time_s=_step_time(times[1], dt_s, dt_ns)[1] if times else None,
        dt_s=dt_s,
        topics=topics,
        metadata={k: tuple(v) for k, v in metadata.items()},
        attachments=tuple(attachments),
        chunk_count=n_chunks,
        chunks_have_message_indexes=False,
    )


@dataclass(frozen=True)
class RecoverReport:
    """What :func:`recover` salvaged from a (possibly truncated) log."""

    source: str
    output: str
    source_complete: bool
    chunks: int
    messages: int
    schemas: int
    channels: int
    metadata: int
    attachments: int
    last_time_s: float | None
    stopped: str

    def to_dict(self) -> dict:
        return {
            "source": self.source,
            "output": self.output,
            "source_complete": self.source_complete,
            "chunks": self.chunks,
            "messages": self.messages,
            "schemas": self.schemas,
            "channels": self.channels,
            "metadata": self.metadata,
            "attachments": self.attachments,
            "last_time_s": self.last_time_s,
            "stopped": self.stopped,
        }


@contextlib.contextmanager
def _replacing(dst: Path) -> Iterator[BinaryIO]:
    """A temporary file in ``dst``'s folder, renamed onto ``dst`` when the block completes and
    removed when it fails (``dst`` is untouched until then)."""
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=dst.parent, prefix=f".{dst.name}.", suffix=".part")
    except OSError as exc:
        raise InputError(
            f"-o {dst}: cannot write in {dst.parent} ({exc.strerror or exc}); allowed: a file "
            "in a writable folder"
        ) from None
    try:
        with os.fdopen(fd, "wb") as out:
            yield out
            out.flush()
            os.fsync(out.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as a plain open() would create it
        os.replace(tmp, dst)  # a symlink at dst is replaced, never the file it points to
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def recover(broken: str | Path, fixed: str | Path, *, force: bool = False) -> RecoverReport:
    """Copy every complete chunk (messages, schemas, channels) and metadata/attachments of a log
    into a new, finished MCAP file that the standard reader opens.

    Streams the source with the mcap ``StreamReader`` (chunk CRCs checked) until the data ends
    or the first damaged/incomplete record.

    The input is never written: ``fixed`` must not be the input (same path, a hard or symbolic
    link to it), an existing ``fixed`` is replaced only with ``force``, and the output is
    written to a temporary file in its folder and renamed into place when complete.

    Raises
    ------
    InputError
        The input is not an MCAP file, or ``fixed`` is the input, a folder, or exists (without
        ``force``).
    """
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.writer import CompressionType, IndexType, Writer

    src, dst = Path(broken), Path(fixed)
    _check_magic(src)
    if dst.exists() and os.path.samefile(src, dst):  # same inode: the path, a hard or soft link
        raise InputError(
            f"-o {dst}: is the input log {src} itself (the same file, or a link to it); "
            "allowed: a different file (the input is never written)"
        )
    if dst.is_dir():
        raise InputError(f"-o {dst}: is a folder; allowed: a file name such as FIXED.mcap")
    if (dst.exists() or dst.is_symlink()) and not force:
        raise InputError(
            f"-o {dst}: the file exists; allowed: a new file name, or --force to replace it"
        )
    schema_map: dict[int, int] = {}
    channel_map: dict[int, int] = {}
    n = {"chunks": 0, "messages": 0, "metadata": 0, "attachments": 0}
    metadata: dict[str, dict[str, str]] = {}
    last_time: int | None = None
    with src.open("rb") as stream, _replacing(dst) as out:
        writer = Writer(out, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
        writer.start(profile="", library=f"flightval {__version__} (recovered)")
        gen = _stream_records(stream)
        stopped = "end of data"
        try:
            while True:
                kind, payload = next(gen)
                recs = payload if kind == "chunk" else [payload]
                n["chunks"] += kind == "chunk"
                for rec in recs:
                    if isinstance(rec, Schema):
                        if rec.id not in schema_map:
                            schema_map[rec.id] = writer.register_schema(
                                name=rec.name, encoding=rec.encoding, data=rec.data
                            )
                    elif isinstance(rec, Channel):
                        if rec.id not in channel_map:
                            channel_map[rec.id] = writer.register_channel(
                                topic=rec.topic,
                                message_encoding=rec.message_encoding,
                                schema_id=schema_map.get(rec.schema_id, 0),
                                metadata=dict(rec.metadata),
                            )
                    elif isinstance(rec, Message):
                        cid = channel_map.get(rec.channel_id)
                        if cid is None:  # a message whose channel record was lost
                            continue
                        writer.add_message(
                            channel_id=cid,
                            log_time=rec.log_time,
                            publish_time=rec.publish_time,
                            data=rec.data,
                            sequence=rec.sequence,
                        )
                        n["messages"] += 1
                        last_time = (
                            rec.log_time if last_time is None else max(last_time, rec.log_time)
                        )
                    elif isinstance(rec, Metadata):
                        writer.add_metadata(rec.name, dict(rec.metadata))
                        metadata[rec.name] = dict(rec.metadata)
                        n["metadata"] += 1
                    elif isinstance(rec, Attachment):
                        writer.add_attachment(
                            create_time=rec.create_time,
                            log_time=rec.log_time,
                            name=rec.name,
                            media_type=rec.media_type,
                            data=rec.data,
                        )
                        n["attachments"] += 1
        except StopIteration as stop:
            stopped = stop.value or stopped
        writer.finish()
    dt_s, dt_ns = _time_base(metadata)
    return RecoverReport(
        source=str(src),
        output=str(dst),
        source_complete=stopped == "footer",
        chunks=n["chunks"],
        messages=n["messages"],
        schemas=len(schema_map),
        channels=len(channel_map),
        metadata=n["metadata"],
        attachments=n["attachments"],
        last_time_s=None if last_time is None else _step_time(last_time, dt_s, dt_ns)[1],
        stopped=stopped,
    )


__all__ = [
    "DATA_TOPICS",
    "LogData",
    "LogEvent",
    "LogInfo",
    "LogSample",
    "RecoverReport",
    "RunLogWriter",
    "TopicInfo",
    "euler_to_quaternion",
    "find_logs",
    "iter_log",
    "iter_logs",
    "log_file_name",
    "log_info",
    "read_log",
    "recover",
    "run_metadata",
    "write_run_log",
]


# --------------------------------------------------------------------------------------------
# Foxglove layout
# --------------------------------------------------------------------------------------------


def _mosaic(direction: str, items: list) -> object:
    """Foxglove (react-mosaic) split tree with equal shares for ``items``."""
    if len(items) == 1:
        return items[0]
    return {
        "direction": direction,
        "first": items[0],
        "second": _mosaic(direction, items[1:]),
        "splitPercentage": round(100.0 / len(items), 3),
    }


def foxglove_layout() -> dict:
    """The Foxglove layout for run logs (the repo's ``foxglove/flightval-layout.json``).

    Classic layout JSON (``configById`` + mosaic ``layout``, as the Foxglove app exports and
    imports it). Left: tabs "Longitudinal" (alpha, q, nz with their references, elevator
    command and surface, gusts) and "Lateral" (beta, phi, p and r, aileron and rudder). Right:
    a 3D panel following the ``aircraft`` frame, a Map on /aircraft/fix, the /events log.
    """
    config: dict[str, dict] = {}

    def plot(pid: str, title: str, *series: tuple[str, str, bool]) -> str:
        config[f"Plot!{pid}"] = {
            "foxglovePanelTitle": title,
            "paths": [
                {
                    "value": path,
                    "label": label,
                    "enabled": True,
                    "timestampMethod": "receiveTime",
                    "lineStyle": "dashed" if dashed else "solid",
                }
                for path, label, dashed in series
            ],
            "showLegend": True,
            "legendDisplay": "floating",
            "showXAxisLabels": True,
            "showYAxisLabels": True,
            "isSynced": True,
            "xAxisVal": "timestamp",
        }
        return f"Plot!{pid}"

    def response(pid: str, topic: str, name: str, title: str) -> str:
        return plot(
            pid,
            title,
            (f"{topic}.{name}", name, False),
            (f"{TOPIC_REFERENCE}.{name}", f"reference {name}", True),
        )

    longitudinal = [
        response("alpha", TOPIC_STATE, "alpha_rad", "alpha [rad]"),
        response("q", TOPIC_STATE, "q_rps", "q [rad/s]"),
        response("nz", TOPIC_OUTPUTS, "nz_g", "nz [g]"),
        plot(
            "elevator",
            "elevator [deg]",
            (f"{TOPIC_COMMAND}.elevator_deg", "command", True),
            (f"{TOPIC_SURFACE}.elevator_deg", "surface", False),
        ),
        plot(
            "gust",
            "gust [ft/s]",
            (f"{TOPIC_GUST}.u_w_fps", "u_w_fps", False),
            (f"{TOPIC_GUST}.v_w_fps", "v_w_fps", False),
            (f"{TOPIC_GUST}.w_w_fps", "w_w_fps", False),
        ),
    ]
    lateral = [
        response("beta", TOPIC_STATE, "beta_rad", "beta [rad]"),
        response("phi", TOPIC_STATE, "phi_rad", "phi [rad]"),
        plot(
            "pr",
            "p, r [rad/s]",
            (f"{TOPIC_STATE}.p_rps", "p_rps", False),
            (f"{TOPIC_REFERENCE}.p_rps", "reference p_rps", True),
            (f"{TOPIC_STATE}.r_rps", "r_rps", False),
        ),
        plot(
            "latsurf",
            "aileron, rudder [deg]",
            (f"{TOPIC_COMMAND}.aileron_deg", "aileron command", True),
            (f"{TOPIC_SURFACE}.aileron_deg", "aileron", False),
            (f"{TOPIC_COMMAND}.rudder_deg", "rudder command", True),
            (f"{TOPIC_SURFACE}.rudder_deg", "rudder", False),
        ),
    ]
    config["Tab!signals"] = {
        "activeTabIdx": 0,
        "tabs": [
            {"title": "Longitudinal", "layout": _mosaic("column", longitudinal)},
            {"title": "Lateral", "layout": _mosaic("column", lateral)},
        ],
    }
    config["3D!aircraft"] = {
        "foxglovePanelTitle": "aircraft",
        "followTf": "aircraft",
        "followMode": "follow-position",
        "scene": {},
        "transforms": {},
        "topics": {TOPIC_POSE: {"visible": True}},
        "layers": {
            "grid": {
                "layerId": "foxglove.Grid",
                "visible": True,
                "frameId": "world",
                "size": 2000,
                "divisions": 20,
                "position": [0, 0, 0],
                "rotation": [0, 0, 0],
            }
        },
        "cameraState": {
            "perspective": True,
            "distance": 80,
            "phi": 60,
            "thetaOffset": 45,
            "target": [0, 0, 0],
            "targetOffset": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.5,
            "far": 50000,
        },
    }
    config["Map!track"] = {"layer": "map", "followTopic": TOPIC_FIX, "zoomLevel": 12}
    config["RosOut!events"] = {"topicToRender": TOPIC_EVENTS, "minLogLevel": 1, "searchTerms": []}
    right = {
        "direction": "column",
        "first": "3D!aircraft",
        "second": {
            "direction": "column",
            "first": "Map!track",
            "second": "RosOut!events",
            "splitPercentage": 50,
        },
        "splitPercentage": 50,
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": "Tab!signals",
            "second": right,
            "splitPercentage": 60,
        },
    }


def foxglove_layout_json() -> str:
    """:func:`foxglove_layout` as the text of ``foxglove/flightval-layout.json``."""
    return json.dumps(foxglove_layout(), indent=2) + "\n"
