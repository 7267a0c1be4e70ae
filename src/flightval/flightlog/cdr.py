"""ROS 2 CDR encoding of run-log messages (format ``flightval-log/2``): ``ros2msg`` schema
texts, fixed-size message layouts as numpy structured dtypes, and their decoders.

Every message is little-endian CDR: the 4-byte encapsulation header ``00 01 00 00`` and then
the fields, each aligned to its own size relative to the first byte after the header. A data
topic's message is its float64 fields in order (no padding); ``/aircraft/pose``
(``foxglove_msgs/msg/FrameTransform``) and ``/aircraft/fix`` (``foxglove_msgs/msg/LocationFix``)
have constant frame ids, so all their messages have one size too. Fixed-size messages of a
channel are rows of one numpy structured array: a whole run (or a chunk) is encoded and decoded
without per-message Python.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from flightval.flightlog.schema import (
    TOPIC_COMMAND,
    TOPIC_CONTROLLER_STATE,
    TOPIC_GAINS,
    TOPIC_GUST,
    TOPIC_MEASURED,
    TOPIC_NOISE,
    TOPIC_OUTPUTS,
    TOPIC_PREDICTION,
    TOPIC_REFERENCE,
    TOPIC_STATE,
    TOPIC_SURFACE,
)

MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"
#: CDR encapsulation header: representation CDR_LE (0x0001), options 0.
ENCAPSULATION = b"\x00\x01\x00\x00"
#: Channel metadata key holding the field names when they are not valid ROS 2 field names.
FIELDS_KEY = "flightval_fields"
DATA_PACKAGE = "flightval_msgs/msg/"

_DATA_SCHEMA_NAMES = {
    TOPIC_STATE: "AircraftState",
    TOPIC_OUTPUTS: "AircraftOutputs",
    TOPIC_COMMAND: "ControlsCommand",
    TOPIC_SURFACE: "ControlsSurface",
    TOPIC_CONTROLLER_STATE: "ControllerState",
    TOPIC_GAINS: "ControllerGains",
    TOPIC_REFERENCE: "Reference",
    TOPIC_GUST: "Gust",
    TOPIC_MEASURED: "SensorsMeasured",
    TOPIC_NOISE: "SensorsNoise",
    TOPIC_PREDICTION: "LinearPrediction",
}
# ROS 2 (rosidl) field names: lower case, digits, single underscores, not ending in one
_ROS_FIELD = re.compile(r"^(?!.*__)(?!.*_$)[a-z][a-z0-9_]*$")
_SEPARATOR = "=" * 80

_TIME_MSG = "int32 sec\nuint32 nanosec\n"
_VECTOR3_MSG = "float64 x\nfloat64 y\nfloat64 z\n"
_QUATERNION_MSG = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"


def _with_dependencies(text: str, deps: Sequence[tuple[str, str]]) -> str:
    """A ros2msg schema text with its dependencies appended in the concatenated form."""
    return text + "".join(f"{_SEPARATOR}\nMSG: {name}\n{body}" for name, body in deps)


FRAME_TRANSFORM_SCHEMA = "foxglove_msgs/msg/FrameTransform"
FRAME_TRANSFORM_TEXT = _with_dependencies(
    "builtin_interfaces/Time timestamp\nstring parent_frame_id\nstring child_frame_id\n"
    "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    [
        ("builtin_interfaces/Time", _TIME_MSG),
        ("geometry_msgs/Vector3", _VECTOR3_MSG),
        ("geometry_msgs/Quaternion", _QUATERNION_MSG),
    ],
)
LOCATION_FIX_SCHEMA = "foxglove_msgs/msg/LocationFix"
LOCATION_FIX_TEXT = _with_dependencies(
    "uint8 UNKNOWN=0\nuint8 APPROXIMATED=1\nuint8 DIAGONAL_KNOWN=2\nuint8 KNOWN=3\n"
    "builtin_interfaces/Time timestamp\nstring frame_id\nfloat64 latitude\nfloat64 longitude\n"
    "float64 altitude\nfloat64[9] position_covariance\nuint8 position_covariance_type\n",
    [("builtin_interfaces/Time", _TIME_MSG)],
)


def data_schema_name(topic: str) -> str:
    """Schema name of a data topic, e.g. ``/aircraft/state`` ->
    ``flightval_msgs/msg/AircraftState`` (other topics: their parts in CamelCase)."""
    name = _DATA_SCHEMA_NAMES.get(topic)
    if name is None:
        parts = [p for p in re.split(r"[^A-Za-z0-9]+", topic) if p]
        name = "".join(p[0].upper() + p[1:] for p in parts) or "Topic"
        if not name[0].isalpha():
            name = "Topic" + name
    return DATA_PACKAGE + name


def ros_field_names(fields: Sequence[str]) -> tuple[str, ...]:
    """Valid, distinct ROS 2 field names for ``fields`` (valid names are kept as they are)."""
    out: list[str] = []
    for f in fields:
        name = f
        if not _ROS_FIELD.match(name):
            name = re.sub(r"_+", "_", re.sub(r"[^a-z0-9_]", "_", f.lower())).strip("_")
            if not name or not name[0].isalpha():
                name = "f_" + name if name else "f"
        base, i = name, 2
        while name in out:
            name, i = f"{base}_{i}", i + 1
        out.append(name)
    return tuple(out)


def data_schema_text(ros_fields: Sequence[str]) -> str:
    """ros2msg text of a data message: one float64 per field."""
    return "".join(f"float64 {f}\n" for f in ros_fields)


def schema_fields(encoding: str, data: bytes) -> tuple[str, ...]:
    """Top-level field names of a ros2msg schema (constants and dependencies left out)."""
    if encoding != SCHEMA_ENCODING:
        return ()
    names = []
    for line in data.decode(errors="replace").splitlines():
        line = line.split("#", 1)[0].strip()
        if line.startswith("==="):
            break
        parts = line.split()
        if len(parts) >= 2 and "=" not in parts[1] and "=" not in parts[0]:
            names.append(parts[1])
    return tuple(names)


def flat_float64_fields(encoding: str, data: bytes) -> tuple[str, ...] | None:
    """Field names of a schema whose fields are all plain float64 (else None)."""
    if encoding != SCHEMA_ENCODING:
        return None
    names = []
    for line in data.decode(errors="replace").splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2 or parts[0] != "float64" or "=" in parts[1]:
            return None
        names.append(parts[1])
    return tuple(names) or None


def channel_field_names(
    encoding: str, data: bytes, metadata: Mapping[str, str]
) -> tuple[str, ...] | None:
    """The flightval field names of a flat float64 channel (metadata names win), else None."""
    fields = flat_float64_fields(encoding, data)
    if fields is None:
        return None
    if FIELDS_KEY in metadata:
        try:
            names = tuple(str(f) for f in json.loads(metadata[FIELDS_KEY]))
        except ValueError:
            return fields
        if len(names) == len(fields):
            return names
    return fields


# --------------------------------------------------------------------------------------------
# Fixed-size layouts
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Layout:
    """A fixed-size CDR message: its numpy dtype (fields at their byte offsets, the 4-byte
    encapsulation header included) and the constant bytes (header, string lengths and text)."""

    dtype: np.dtype
    template: bytes

    @property
    def size(self) -> int:
        return int(self.dtype.itemsize)


class _Builder:
    """Builds a fixed-size CDR layout field by field (alignment relative to the body)."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)
        self.names: list[str] = []
        self.formats: list[str] = []
        self.offsets: list[int] = []

    def _align(self, n: int) -> None:
        while (len(self.buf) - 4) % n:
            self.buf.append(0)

    def num(self, name: str, fmt: str, count: int = 1) -> None:
        size = np.dtype(fmt).itemsize
        self._align(size)
        self.names.append(name)
        self.formats.append(fmt if count == 1 else f"({count},){fmt}")
        self.offsets.append(len(self.buf))
        self.buf += bytes(size * count)

    def string(self, text: str) -> None:
        raw = text.encode() + b"\x00"
        self._align(4)
        self.buf += len(raw).to_bytes(4, "little") + raw

    def layout(self) -> Layout:
        dtype = np.dtype(
            {
                "names": self.names,
                "formats": self.formats,
                "offsets": self.offsets,
                "itemsize": len(self.buf),
            }
        )
        return Layout(dtype, bytes(self.buf))


def data_layout(n_fields: int) -> Layout:
    """A data message: ``v`` holds the ``n_fields`` float64 values."""
    b = _Builder()
    b.num("v", "<f8", n_fields)
    return b.layout()


def frame_transform_layout(parent: str, child: str) -> Layout:
    """``foxglove_msgs/msg/FrameTransform`` with constant frame ids: fields sec, nanosec,
    t (translation x y z) and q (rotation x y z w)."""
    b = _Builder()
    b.num("sec", "<i4")
    b.num("nanosec", "<u4")
    b.string(parent)
    b.string(child)
    b.num("t", "<f8", 3)
    b.num("q", "<f8", 4)
    return b.layout()


def location_fix_layout(frame_id: str) -> Layout:
    """``foxglove_msgs/msg/LocationFix`` with a constant frame id: fields sec, nanosec, lla
    (latitude [deg], longitude [deg], altitude [m]), cov (9) and cov_type."""
    b = _Builder()
    b.num("sec", "<i4")
    b.num("nanosec", "<u4")
    b.string(frame_id)
    b.num("lla", "<f8", 3)
    b.num("cov", "<f8", 9)
    b.num("cov_type", "u1")
    return b.layout()


def new_messages(layout: Layout, n: int) -> np.ndarray:
    """``n`` messages of ``layout`` holding its constant bytes (fields zero)."""
    out = np.empty(n, dtype=layout.dtype)
    out.view(np.uint8).reshape(n, layout.size)[:] = np.frombuffer(layout.template, np.uint8)
    return out


def stamp_fields(out: np.ndarray, t_ns: np.ndarray) -> None:
    """Fill the ``builtin_interfaces/Time`` fields sec, nanosec from times [ns]."""
    sec, nsec = np.divmod(np.asarray(t_ns, dtype=np.int64), 1_000_000_000)
    out["sec"] = sec
    out["nanosec"] = nsec


def encode_data(values: np.ndarray) -> np.ndarray:
    """CDR messages of a data topic from its values (n, n_fields) [float64]."""
    values = np.asarray(values, dtype=np.float64)
    out = new_messages(data_layout(values.shape[1]), values.shape[0])
    out["v"] = values.reshape(out["v"].shape)  # one field: no subarray axis
    return out


def decode_one(data: bytes, n_fields: int) -> tuple[float, ...]:
    """Values of one data message (the streaming reader's decoder)."""
    if len(data) != 4 + 8 * n_fields or data[:2] != ENCAPSULATION[:2]:
        raise ValueError(f"a {len(data)} B message is not {n_fields} little-endian float64")
    return tuple(np.frombuffer(data, "<f8", n_fields, 4).tolist())
