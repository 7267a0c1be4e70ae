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

Package layout: :mod:`~flightval.flightlog.schema` (topics, field names, constants,
:func:`log_file_name`), :mod:`~flightval.flightlog.writer` (:class:`RunLogWriter`,
:func:`write_run_log`; :func:`run_metadata` in ``metadata``), :mod:`~flightval.flightlog.reader`
(:func:`read_log`, :func:`iter_log`, :func:`iter_logs`, :func:`find_logs`),
:mod:`~flightval.flightlog.info` (:func:`log_info`), :mod:`~flightval.flightlog.recover`
(:func:`recover`) and :mod:`~flightval.flightlog.foxglove` (Foxglove schemas, geodesy and
quaternion helpers, :func:`foxglove_layout`). Every name is re-exported here.
"""

from __future__ import annotations

from flightval.flightlog.foxglove import _FOXGLOVE_SCHEMAS as _FOXGLOVE_SCHEMAS
from flightval.flightlog.foxglove import _QUAT as _QUAT
from flightval.flightlog.foxglove import _TIME as _TIME
from flightval.flightlog.foxglove import _VEC3 as _VEC3
from flightval.flightlog.foxglove import _WGS84_A_M as _WGS84_A_M
from flightval.flightlog.foxglove import _WGS84_E2 as _WGS84_E2
from flightval.flightlog.foxglove import _mosaic as _mosaic
from flightval.flightlog.foxglove import euler_to_quaternion as euler_to_quaternion
from flightval.flightlog.foxglove import foxglove_layout as foxglove_layout
from flightval.flightlog.foxglove import foxglove_layout_json as foxglove_layout_json
from flightval.flightlog.foxglove import ned_to_geodetic as ned_to_geodetic
from flightval.flightlog.info import LogInfo as LogInfo
from flightval.flightlog.info import TopicInfo as TopicInfo
from flightval.flightlog.info import _schema_fields as _schema_fields
from flightval.flightlog.info import _stream_records as _stream_records
from flightval.flightlog.info import _streamed_info as _streamed_info
from flightval.flightlog.info import log_info as log_info
from flightval.flightlog.metadata import run_metadata as run_metadata
from flightval.flightlog.reader import LogData as LogData
from flightval.flightlog.reader import LogEvent as LogEvent
from flightval.flightlog.reader import LogSample as LogSample
from flightval.flightlog.reader import _decode_event as _decode_event
from flightval.flightlog.reader import _decode_values as _decode_values
from flightval.flightlog.reader import _metadata as _metadata
from flightval.flightlog.reader import _open_seeking as _open_seeking
from flightval.flightlog.reader import _step_time as _step_time
from flightval.flightlog.reader import _time_base as _time_base
from flightval.flightlog.reader import find_logs as find_logs
from flightval.flightlog.reader import iter_log as iter_log
from flightval.flightlog.reader import iter_logs as iter_logs
from flightval.flightlog.reader import read_log as read_log
from flightval.flightlog.recover import RecoverReport as RecoverReport
from flightval.flightlog.recover import _replacing as _replacing
from flightval.flightlog.recover import recover as recover
from flightval.flightlog.schema import _LEVEL_NAMES as _LEVEL_NAMES
from flightval.flightlog.schema import CONTRACT_FIELDS as CONTRACT_FIELDS
from flightval.flightlog.schema import DATA_TOPICS as DATA_TOPICS
from flightval.flightlog.schema import EVENT_LEVELS as EVENT_LEVELS
from flightval.flightlog.schema import FOXGLOVE_TOPICS as FOXGLOVE_TOPICS
from flightval.flightlog.schema import FT2M as FT2M
from flightval.flightlog.schema import LOG_FORMAT as LOG_FORMAT
from flightval.flightlog.schema import LOG_META_NAME as LOG_META_NAME
from flightval.flightlog.schema import MCAP_MAGIC as MCAP_MAGIC
from flightval.flightlog.schema import TOPIC_COMMAND as TOPIC_COMMAND
from flightval.flightlog.schema import TOPIC_CONTROLLER_STATE as TOPIC_CONTROLLER_STATE
from flightval.flightlog.schema import TOPIC_EVENTS as TOPIC_EVENTS
from flightval.flightlog.schema import TOPIC_FIX as TOPIC_FIX
from flightval.flightlog.schema import TOPIC_GAINS as TOPIC_GAINS
from flightval.flightlog.schema import TOPIC_GUST as TOPIC_GUST
from flightval.flightlog.schema import TOPIC_MEASURED as TOPIC_MEASURED
from flightval.flightlog.schema import TOPIC_NOISE as TOPIC_NOISE
from flightval.flightlog.schema import TOPIC_OUTPUTS as TOPIC_OUTPUTS
from flightval.flightlog.schema import TOPIC_POSE as TOPIC_POSE
from flightval.flightlog.schema import TOPIC_REFERENCE as TOPIC_REFERENCE
from flightval.flightlog.schema import TOPIC_STATE as TOPIC_STATE
from flightval.flightlog.schema import TOPIC_SURFACE as TOPIC_SURFACE
from flightval.flightlog.schema import _check_magic as _check_magic
from flightval.flightlog.schema import log_file_name as log_file_name
from flightval.flightlog.writer import RunLogWriter as RunLogWriter
from flightval.flightlog.writer import _num as _num
from flightval.flightlog.writer import _stamp as _stamp
from flightval.flightlog.writer import write_run_log as write_run_log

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
