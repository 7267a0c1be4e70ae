"""Encoding a run's messages for :class:`flightval.flightlog.writer.RunLogWriter`: the
fixed-size CDR messages of a channel as one :class:`Series` (built by numpy, cut into chunks by
step), /aircraft/pose and /aircraft/fix from /aircraft/state, and the JSON /events block."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flightval.flightlog import cdr
from flightval.flightlog.foxglove import euler_to_quaternions, ned_to_geodetic
from flightval.flightlog.mcap_file import (
    MESSAGE_HEAD,
    MessageBlock,
    fixed_size_block,
    variable_size_block,
)
from flightval.flightlog.schema import EVENT_LEVELS, FT2M

#: /aircraft/state fields the pose and fix are made of.
POSE_FIELDS = ("north_ft", "east_ft", "alt_ft", "phi_rad", "theta_rad", "psi_rad")


def _stamp(t_ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


@dataclass(frozen=True)
class Series:
    """Fixed-size messages of one channel at increasing steps (one Message record of ``size``
    bytes each), cut into chunks by step."""

    steps: np.ndarray
    block: MessageBlock
    size: int

    def cut(self, windows: np.ndarray) -> list[MessageBlock]:
        """The messages at steps in each window [lo, hi) of ``windows`` (w, 2)."""
        b, size = self.block, self.size
        out = []
        for i, j in np.searchsorted(self.steps, windows).tolist():
            data = b.data[i * size : j * size]
            out.append(MessageBlock(b.channel_id, data, b.offsets[: j - i], b.log_time[i:j]))
        return out


def fixed_series(channel_id: int, steps: np.ndarray, dt_ns: int, payload: np.ndarray) -> Series:
    """A :class:`Series` of fixed-size messages (``payload``: one structured row per step)."""
    log_time = steps.astype(np.uint64) * np.uint64(dt_ns)
    block = fixed_size_block(channel_id, log_time, payload)
    return Series(steps, block, MESSAGE_HEAD + payload.dtype.itemsize)


def pose_series(
    steps: np.ndarray,
    fields: Sequence[str],
    values: np.ndarray,
    dt_ns: int,
    *,
    pose_channel: int,
    fix_channel: int | None,
    origin: tuple[float, float, float] | None,
    with_world: bool,
) -> list[Series]:
    """/aircraft/pose (and /aircraft/fix when ``origin`` is given) at the samples of
    /aircraft/state whose position and attitude are finite.

    Parameters
    ----------
    steps : (n,) sample counters
    fields, values : the /aircraft/state field names and values (n, n_fields)
    dt_ns : sample time [ns]
    pose_channel, fix_channel : channel ids
    origin : geodetic origin (lat_deg, lon_deg, alt_m) of north = east = alt = 0
    with_world : add the one world -> ned transform (a half turn about x) at the first sample
    """
    cols = [list(fields).index(f) for f in POSE_FIELDS]
    ok = np.isfinite(values[:, cols]).all(axis=1)
    steps, pos = (steps, values[:, cols]) if ok.all() else (steps[ok], values[ok][:, cols])
    if steps.size == 0:
        return []
    north, east, alt, phi, theta, psi = pos.T
    t_ns = steps.astype(np.int64) * dt_ns
    out = []
    if with_world:
        world = cdr.new_messages(cdr.frame_transform_layout("world", "ned"), 1)
        world["q"] = (1.0, 0.0, 0.0, 0.0)  # z up -> z down; the timestamp stays 0
        out.append(fixed_series(pose_channel, steps[:1], dt_ns, world))
    pose = cdr.new_messages(cdr.frame_transform_layout("ned", "aircraft"), steps.size)
    cdr.stamp_fields(pose, t_ns)
    pose["t"] = np.column_stack((north * FT2M, east * FT2M, -alt * FT2M))
    pose["q"] = euler_to_quaternions(phi, theta, psi)
    out.append(fixed_series(pose_channel, steps, dt_ns, pose))
    if origin is not None and fix_channel is not None:
        lat, lon = ned_to_geodetic(north * FT2M, east * FT2M, origin)
        fix = cdr.new_messages(cdr.location_fix_layout("aircraft"), steps.size)
        cdr.stamp_fields(fix, t_ns)
        fix["lla"] = np.column_stack((lat, lon, origin[2] + alt * FT2M))
        fix["cov"] = 0.0
        fix["cov_type"] = 0  # UNKNOWN
        out.append(fixed_series(fix_channel, steps, dt_ns, fix))
    return out


def event_block(
    channel_id: int, events: Sequence[tuple[int, str, str]], dt_ns: int
) -> MessageBlock:
    """``foxglove.Log`` JSON messages of events (step, level, text) at ``step * dt_ns``."""
    times = [step * dt_ns for step, _lv, _tx in events]
    payloads = [
        json.dumps(
            {
                "timestamp": _stamp(t),
                "level": EVENT_LEVELS[level],
                "message": str(text),
                "name": "flightval",
                "file": "",
                "line": 0,
            }
        ).encode()
        for t, (_s, level, text) in zip(times, events, strict=True)
    ]
    return variable_size_block(channel_id, times, payloads)
