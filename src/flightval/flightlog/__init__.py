"""MCAP run logs: one file per simulation run, viewable in Foxglove, readable as numpy arrays.

Log format ``flightval-log/2`` (the contract between the simulator and the logger/replay)
----------------------------------------------------------------------------------------
Time: sample ``k`` of a run is at ``t = k * dt_s``; the MCAP ``log_time`` and ``publish_time``
of its messages are ``k * dt_ns`` with ``dt_ns = round(dt_s * 1e9)``: integer nanoseconds from
the step counter, never wall clock.

Data channels: ``channels: dict[str, dict[str, numpy.ndarray]]`` maps topic -> field -> 1-D
array of length n (one value per sample). Each sample is one MCAP message per topic, a ROS 2
CDR message (message encoding ``cdr``, little endian: the 4-byte encapsulation header
``00 01 00 00``, then the float64 values in field order, no padding) with a ``ros2msg`` schema
per topic, e.g. ``flightval_msgs/msg/AircraftState`` with text ``float64 vt_fps\nfloat64
alpha_rad\n...`` (the generic topics get one per field set: ``ControllerState``,
``ControllerGains``, ``Reference``, ``SensorsMeasured``, ``SensorsNoise``; each file carries its
own schemas). Values are stored bit for bit, NaN and infinity included. A field name that is not
a valid ROS 2 field name (lower case, digits, single underscores) is written under a valid
substitute in the schema and the true names are in the channel metadata ``flightval_fields``
(JSON list).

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
/prediction/linear  calm-air logs only: the linear prediction of the response, fields named
                    like the response fields (q_rps, alpha_rad, nz_g, beta_rad, phi_rad),
                    absolute values (``simulate.linear_check.linear_command_response``)
==================  ==========================================================================

Events: ``(t_s, level, text)`` with level in {"info", "warning", "error"}, e.g.
``(0.0, "info", "trim converged ...")``, ``(t, "info", "command step q_rps 0 -> 0.0873")``,
``(t, "warning", "elevator saturated")``, ``(t, "error", "departure: alpha beyond data
range")``, ``(t_end, "info", "end")``. They are written as JSON ``foxglove.Log`` messages on
``/events`` (level INFO=2, WARNING=3, ERROR=4) at the sample ``round(t_s / dt_s)``.

Foxglove extras, derived from /aircraft/state (CDR, the ROS 2 schema names Foxglove's panels
recognise, with their dependencies appended in the concatenated ``ros2msg`` form):

- ``/aircraft/pose``: ``foxglove_msgs/msg/FrameTransform`` from frame ``ned`` (x north, y east,
  z down, metres) to ``aircraft`` (body axes: x forward, y right wing, z down), translation
  (north, east, -alt) * 0.3048 m, rotation the 3-2-1 Euler (psi, theta, phi) quaternion, at
  every sample whose position and attitude are finite. One transform at the first of them from
  ``world`` (z up) to ``ned`` (a half turn about x) lets the 3D panel show the aircraft upright
  with ``world`` as display frame.
- ``/aircraft/fix``: ``foxglove_msgs/msg/LocationFix`` when a geodetic origin ``(lat_deg,
  lon_deg, alt_m)`` is given: the point north_ft = east_ft = alt_ft = 0 sits at the origin;
  latitude and longitude follow from north/east on the WGS-84 ellipsoid's local radii of
  curvature (flat Earth about the origin), altitude = alt_m + 0.3048 * alt_ft; covariance
  zero, type UNKNOWN.

Why CDR: every message of a channel has the same size, so a whole run (or chunk) of a channel
is one numpy structured array, encoded and decoded without per-message Python; ``ros2msg``
schemas are plain text; Foxglove decodes CDR natively (message paths such as
``/aircraft/state.alpha_rad`` work as for JSON). A 60 s, 100 Hz closed-loop CasADi run (72 000
messages) logs in ~30 ms, about half to one times its simulation (the JSON writer took ~16
times), in ~53 kB per simulated second (about a third of it the message indexes), and reads
back in ~20-30 ms (``benchmarks/bench_log.py``).

Modes (:data:`LogMode`): ``write_run_log(..., mode="full")`` writes all of the above;
``mode="summary"`` writes metadata, events and attachments as given and only /aircraft/state
and /aircraft/outputs at <= 10 Hz (every ``k = ceil(0.1 s / dt_s)``-th sample, steps and times
those of the samples kept), no pose or fix; read back by the same reader.

Metadata (MCAP metadata records, str -> str): ``"run"`` (scenario, point, model, seed, dt_s,
flightval version, package versions, git revision), ``"scenario"`` (validated scenario as
JSON), ``"trim"``, ``"linear_model"``, ``"controller"``, ``"verdicts"`` (JSON strings).
Attachments may carry the same larger JSON blobs. The writer adds a record ``"flightval_log"``
(format, dt_s, dt_ns, flush_every_s, mode, decimation, geodetic origin) that the reader uses
for the time base.

File layout: written by :mod:`~flightval.flightlog.mcap_file` (not the ``mcap`` package's
per-message writer): Header, Metadata and Attachment records, Schema and Channel records
before the first chunk that uses them, zstd chunks of ``flush_every_s`` of simulated time
(messages grouped by channel inside a chunk, each channel in time order; readers such as
``mcap``'s ``iter_messages(log_time_order=True)`` and Foxglove order by log time through the
indexes) each followed by one MessageIndex record per channel (Foxglove refuses chunks without
them), DataEnd, the summary section (Schema, Channel, Statistics, ChunkIndex, AttachmentIndex,
MetadataIndex), SummaryOffset records and Footer.

Crash safety: a chunk ends at least every ``flush_every_s`` of simulated time (the streaming
:meth:`RunLogWriter.write_sample` buffers samples and encodes them a chunk at a time), so a
killed run loses at most that window. A file without footer (killed writer) is salvaged with
:func:`recover`, which copies the messages of every complete chunk, binary, with their schemas
and channels.

Format ``flightval-log/1`` (earlier logs, still read): the same topics, one JSON message per
sample (titled JSON schemas ``flightval.<topic>``, ``foxglove.FrameTransform`` and
``foxglove.LocationFix`` as JSON), NaN and infinity written as ``null`` and read back as NaN.

Reading: :func:`read_log` gives a :class:`LogData` (per topic a dict field -> numpy array, times
from the step counter, metadata, events); for a ``flightval-log/2`` file it walks the records
itself and decodes each channel with numpy, gathered by the MessageIndex offsets
(:mod:`~flightval.flightlog.reader_v2`); v1 and foreign files go through the ``mcap`` reader.
:func:`iter_log` streams one log message by message and :func:`iter_logs` reads files and
folders one log at a time; :func:`log_info` summarises a log (also a truncated one). Bad input
(not an MCAP file, truncated, no messages, a requested topic missing) raises
:class:`flightval.errors.InputError`.

Package layout: :mod:`~flightval.flightlog.schema` (topics, field names, constants, modes,
:func:`log_file_name`), :mod:`~flightval.flightlog.cdr` (CDR layouts and ``ros2msg`` schemas),
:mod:`~flightval.flightlog.encode` (a run's messages as numpy blocks),
:mod:`~flightval.flightlog.mcap_file` (the MCAP writer), :mod:`~flightval.flightlog.writer`
(:class:`RunLogWriter`, :func:`write_run_log`; :func:`run_metadata` in ``metadata``),
:mod:`~flightval.flightlog.mcap_scan` and :mod:`~flightval.flightlog.reader_v2` (the fast
reader), :mod:`~flightval.flightlog.reader` (:func:`read_log`, :func:`iter_log`,
:func:`iter_logs`, :func:`find_logs`), :mod:`~flightval.flightlog.info` (:func:`log_info`),
:mod:`~flightval.flightlog.recover` (:func:`recover`) and :mod:`~flightval.flightlog.foxglove`
(the /events schema, geodesy and quaternion helpers, :func:`foxglove_layout`). Every name is
re-exported here.
"""

from __future__ import annotations

from flightval.flightlog.encode import _stamp as _stamp
from flightval.flightlog.foxglove import _FOXGLOVE_SCHEMAS as _FOXGLOVE_SCHEMAS
from flightval.flightlog.foxglove import _TIME as _TIME
from flightval.flightlog.foxglove import _WGS84_A_M as _WGS84_A_M
from flightval.flightlog.foxglove import _WGS84_E2 as _WGS84_E2
from flightval.flightlog.foxglove import _mosaic as _mosaic
from flightval.flightlog.foxglove import euler_to_quaternion as euler_to_quaternion
from flightval.flightlog.foxglove import euler_to_quaternions as euler_to_quaternions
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
from flightval.flightlog.schema import LOG_FORMAT_V1 as LOG_FORMAT_V1
from flightval.flightlog.schema import LOG_META_NAME as LOG_META_NAME
from flightval.flightlog.schema import LOG_MODES as LOG_MODES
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
from flightval.flightlog.schema import TOPIC_PREDICTION as TOPIC_PREDICTION
from flightval.flightlog.schema import TOPIC_REFERENCE as TOPIC_REFERENCE
from flightval.flightlog.schema import TOPIC_STATE as TOPIC_STATE
from flightval.flightlog.schema import TOPIC_SURFACE as TOPIC_SURFACE
from flightval.flightlog.schema import LogMode as LogMode
from flightval.flightlog.schema import _check_magic as _check_magic
from flightval.flightlog.schema import log_file_name as log_file_name
from flightval.flightlog.schema import summary_decimation as summary_decimation
from flightval.flightlog.writer import RunLogWriter as RunLogWriter
from flightval.flightlog.writer import write_run_log as write_run_log

__all__ = [
    "DATA_TOPICS",
    "LogData",
    "LogEvent",
    "LogInfo",
    "LogMode",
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
