"""ROS 2 MCAP recording of the inputs, the comfort metrics, the PSD per seat and run metadata.

The file follows what ``ros2 bag`` (rosbag2_storage_mcap) writes, so ``ros2 bag``, Foxglove and
``rosbags`` open it: profile ``ros2``, messages CDR-encoded (``rosbags`` serialiser), schemas
``ros2msg`` named ``pkg/msg/Type`` with their dependencies appended after ``====`` / ``MSG:``
separators, channel metadata ``offered_qos_profiles``, chunk/message indexes and statistics.

Crash safety: the file is opened unbuffered and every chunk is self-contained (its schemas and
channels are repeated inside it), so a killed process leaves a file that a streaming reader
(`ride_comfort_node.recording.drivelog.iter_raw`) reads up to its last complete chunk. A chunk is closed
when it reaches ``chunk_size`` bytes, ``flush_interval_s`` seconds (wall clock) after the last
one, or when its messages span ``chunk_duration_s`` of log time (a fast replay writes ~1 s of data
per chunk, so damage or a cut loses about that much).
``close()`` (or leaving the ``with`` block, or interpreter exit) writes the summary section.

Topics written by ``write_metrics`` (``seat`` = an estimator seat, e.g. ``driver_seat``):

- ``/ride_comfort/<seat>/a_w/{x,y,z}`` std_msgs/Float64 — ISO 2631-1 weighted RMS, m/s^2
- ``/ride_comfort/<seat>/a_w/total`` std_msgs/Float64 — point vibration total value a_v, m/s^2
- ``/ride_comfort/<seat>/comfort`` std_msgs/String — ISO 2631-1 Annex C comfort reaction
- ``/ride_comfort/<seat>/psd`` std_msgs/Float64MultiArray — weighted spatial PSD of that seat's
  x, y, z outputs (NaN rows for an axis the seat lacks), (m/s^2)^2/(cycles/m); layout dims
  ``("axis", 3)``, ``("n", N)`` as the node publishes it; written every ``psd_period_s``
- ``/ride_comfort/input/speed`` (m/s) and ``/ride_comfort/input/accel`` (m/s^2), std_msgs/Float64:
  the values the estimator used for the state.

Metadata records: ``ride_comfort`` (the caller's run metadata, values JSON-encoded when not
strings, plus ``software_version``) and ``ride_comfort.psd`` (``n_cycles_per_m`` grid and the
output names of each PSD topic, JSON).
"""

from __future__ import annotations

import json
import math
import struct
import time
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from ride_comfort_node.messages.cdr import typestore
from ride_comfort_node.messages.registry import normalise_type
from ride_comfort_node.messages.topics import (
    ACCEL_INPUT_TOPIC,
    SPEED_INPUT_TOPIC,
    a_w_topic,
    comfort_topic,
    psd_topic,
    road_topic,
    spatial_frequency_topic,
    state_topic,
)
from ride_comfort_node.recording.mcap_copy import ChunkSpan
from solver import __version__
from solver.seats import AXES

__all__ = ["McapSink", "PsdLayout", "float64_cdr", "json_default", "metadata_record",
           "to_rosbags"]
_CDR_LE = b"\x00\x01\x00\x00"  # CDR encapsulation header, little endian

#: QoS offered by our publishers, as rosbag2 (Jazzy) serialises it in channel metadata.
DEFAULT_QOS_YAML = (
    "- history: keep_last\n"
    "  depth: 10\n"
    "  reliability: reliable\n"
    "  durability: volatile\n"
    "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  liveliness: automatic\n"
    "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  avoid_ros_namespace_conventions: false\n"
)


def float64_cdr(x: float) -> bytes:
    """CDR (little endian) of ``std_msgs/msg/Float64``: header then one float64, no padding."""
    return _CDR_LE + struct.pack("<d", x)


@dataclass(frozen=True)
class PsdLayout:
    """How rows of ``Metrics.psd`` map to per-seat PSD topics.

    ``n_cycles_per_m`` (N,) spatial grid; ``output_names`` the rows in order; ``groups`` maps a
    group name (a seat, or ``"all"`` for rows matching no seat) to its row indices.
    """

    n_cycles_per_m: np.ndarray
    output_names: tuple[str, ...]
    groups: dict[str, tuple[int, ...]]

    @classmethod
    def from_seat_rows(cls, n_cycles_per_m, output_names, seat_rows: dict[str, dict[str, int]]):
        """Layout from ``Engine.seat_rows`` (`solver.seats.seat_rows` (seat -> axis -> row); other rows -> "all".

        A seat's block has the rows x, y, z in that order (as the node publishes it); an axis
        the seat lacks is row -1, written as NaN.
        """
        groups: dict[str, tuple[int, ...]] = {
            s: tuple(r.get(ax, -1) for ax in AXES) for s, r in seat_rows.items() if r
        }
        used = {i for rows in groups.values() for i in rows}
        rest = tuple(i for i in range(len(output_names)) if i not in used)
        if rest:
            groups["all"] = rest
        return cls(np.asarray(n_cycles_per_m, dtype=float), tuple(output_names), groups)

    def to_json(self) -> dict[str, str]:
        topics = {
            psd_topic(None if g == "all" else g):
                [self.output_names[i] if i >= 0 else "" for i in rows]
            for g, rows in self.groups.items()
        }
        return {
            "n_cycles_per_m": json.dumps(self.n_cycles_per_m.tolist()),
            "topics": json.dumps(topics),
            "unit": "(m/s^2)^2/(cycles/m)",
        }


class _Unbuffered:
    """Write-through file: every ``write`` reaches the OS before returning (crash safety).

    Not a RawIOBase on purpose: ``mcap.writer.Writer`` would wrap one in a BufferedWriter.
    """

    def __init__(self, path: Path):
        self._raw = open(path, "wb", buffering=0)  # noqa: SIM115 - closed by close()
        self._pos = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:  # a raw write may be partial
            n = self._raw.write(view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    @property
    def closed(self) -> bool:
        return self._raw.closed

    def close(self) -> None:
        self._raw.close()


def _finish(writer, fh) -> None:
    if not fh.closed:
        writer.finish()
        fh.close()


class McapSink:
    """Record inputs and metrics to a ROS 2 MCAP file (see module docstring for the layout).

    Parameters
    ----------
    path : output ``.mcap`` path (parent folders are created).
    metadata : run metadata (table provenance, road, band, method, ...), written as the
        ``ride_comfort`` metadata record; non-string values are JSON-encoded.
    psd_layout : grouping of PSD rows per seat; without it, ``write_metrics`` groups rows by
        seat-name prefix from the first Metrics (``metrics.a_w`` keys) and needs
        ``n_cycles_per_m`` from the metadata to record the grid.
    compression : ``"zstd"``, ``"lz4"`` or ``"none"``.
    chunk_size : bytes of uncompressed messages per chunk (> 0).
    flush_interval_s : close the open chunk when it is older than this (wall clock, s, > 0),
        bounding what a crash can lose.
    chunk_duration_s : close the open chunk before a message whose log time is more than this
        after the chunk's first message (s, > 0), bounding the data a damaged chunk holds.
    psd_period_s : data time between PSD messages, s (0 = every state, None = no PSD); the
        node publishes the PSD at ``psd_rate_hz`` (default 1 Hz), so replay passes 1/rate.
    """

    def __init__(
        self,
        path: str | Path,
        metadata: Mapping | None = None,
        *,
        psd_layout: PsdLayout | None = None,
        compression: str = "zstd",
        chunk_size: int = 512 * 1024,
        flush_interval_s: float = 1.0,
        chunk_duration_s: float = 1.0,
        qos_yaml: str = DEFAULT_QOS_YAML,
        psd_period_s: float | None = 0.0,
    ):
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in comp:
            raise ValueError(f"compression={compression!r}: allowed 'zstd', 'lz4', 'none'")
        if not chunk_size > 0:
            raise ValueError(f"chunk_size={chunk_size}: must be > 0 bytes")
        if psd_period_s is not None and not psd_period_s >= 0:
            raise ValueError(f"psd_period_s={psd_period_s}: must be >= 0 s or None")
        if not flush_interval_s > 0:
            raise ValueError(f"flush_interval_s={flush_interval_s}: must be > 0 s")
        self._span = ChunkSpan(chunk_duration_s)  # validates chunk_duration_s
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # Unbuffered: every record the writer emits reaches the OS at once (crash safety).
        self._fh = _Unbuffered(self.path)
        self._writer = Writer(self._fh, chunk_size=chunk_size, compression=comp[compression])
        self._writer.start(profile="ros2", library=f"ride-comfort {__version__} (python mcap)")
        self._finalizer = weakref.finalize(self, _finish, self._writer, self._fh)
        self._ts = typestore()
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._seq: dict[int, int] = {}
        self._qos = qos_yaml
        self._flush_interval = float(flush_interval_s)
        self._last_flush = time.monotonic()
        self._labels: dict[str, str] = {}
        self._layout = psd_layout
        self._layout_written = False
        self._spatial_grid: np.ndarray | None = None  # written once, at the next state
        self._state_cdr: bytes | None = None
        self._psd_prefix: dict[str, bytes] | None = None
        self._psd_period = psd_period_s
        self._next_psd_t = -np.inf
        self.messages_written = 0

        self._writer.add_metadata("ride_comfort", metadata_record(metadata))
        if psd_layout is not None:
            self._write_layout(psd_layout)

    # ------------------------------------------------------------------ registration

    def _schema_id(self, msgtype: str) -> int:
        sid = self._schemas.get(msgtype)
        if sid is None:
            text, _ = self._ts.generate_msgdef(msgtype, ros_version=2)
            sid = self._writer.register_schema(msgtype, "ros2msg", text.encode())
            self._schemas[msgtype] = sid
        return sid

    def _channel_id(self, topic: str, msgtype: str) -> int:
        key = (topic, msgtype)
        cid = self._channels.get(key)
        if cid is None:
            cid = self._writer.register_channel(
                topic, "cdr", self._schema_id(msgtype), {"offered_qos_profiles": self._qos}
            )
            self._channels[key] = cid
            self._seq[cid] = 0
        return cid

    def _add(self, cid: int, stamp_ns: int, data: bytes) -> None:
        if self._span.due(stamp_ns):
            self.flush()
        seq = self._seq[cid]
        self._seq[cid] = seq + 1
        self._writer.add_message(cid, stamp_ns, data, stamp_ns, sequence=seq)
        self._span.add(stamp_ns)
        self.messages_written += 1

    def _maybe_flush(self) -> None:
        now = time.monotonic()
        if now - self._last_flush > self._flush_interval:
            self._writer.flush()
            self._last_flush = now
            self._span.reset()

    # ------------------------------------------------------------------ public API

    def write_input(self, topic: str, msgtype: str, stamp_ns: int, msg_or_fields) -> None:
        """Record one input message as received, at log time ``stamp_ns`` (ns).

        ``msg_or_fields`` is CDR bytes (passed through, e.g. from a drive log or
        ``rclpy.serialization.serialize_message``), a rosbags message, or any object/dict
        with the message's fields (rclpy messages included; converted field by field).
        """
        msgtype = normalise_type(msgtype)
        if msgtype not in self._ts.types:
            raise ValueError(f"msgtype {msgtype!r} is not a ROS 2 Jazzy type known to rosbags")
        if isinstance(msg_or_fields, bytes | bytearray | memoryview):
            data = bytes(msg_or_fields)
        else:
            msg = msg_or_fields
            if getattr(msg, "__msgtype__", None) != msgtype:
                msg = to_rosbags(self._ts, msgtype, msg)
            data = bytes(self._ts.serialize_cdr(msg, msgtype))
        self._add(self._channel_id(topic, msgtype), int(stamp_ns), data)
        self._maybe_flush()

    def write_metrics(self, metrics, stamp_ns: int | None = None) -> None:
        """Record one estimator state (``solver.estimator.Metrics``) at ``stamp_ns``.

        ``stamp_ns`` defaults to ``metrics.t_s`` in ns. The comfort label is written on the
        first state and whenever it changes (a text event, not a stream).
        """
        t = int(round(metrics.t_s * 1e9)) if stamp_ns is None else int(stamp_ns)
        f64 = "std_msgs/msg/Float64"
        self._add(self._channel_id(SPEED_INPUT_TOPIC, f64), t, float64_cdr(metrics.v_mps))
        if metrics.a_mps2 is not None:
            self._add(self._channel_id(ACCEL_INPUT_TOPIC, f64), t, float64_cdr(metrics.a_mps2))
        for seat, axes in metrics.a_w.items():
            for axis, value in axes.items():
                self._add(self._channel_id(a_w_topic(seat, axis), f64), t, float64_cdr(value))
            if seat in metrics.a_v:
                self._add(self._channel_id(a_w_topic(seat, "total"), f64), t, float64_cdr(metrics.a_v[seat]))
        for seat, label in metrics.label.items():
            if self._labels.get(seat) != label:
                self._labels[seat] = label
                msg = self._ts.types["std_msgs/msg/String"](data=label)
                self._add(self._channel_id(comfort_topic(seat), "std_msgs/msg/String"), t,
                          bytes(self._ts.serialize_cdr(msg, "std_msgs/msg/String")))
        a = math.nan if metrics.a_mps2 is None else float(metrics.a_mps2)
        # the node's ~/state fields; the estimator time per state is not known to a recording
        self._add(self._channel_id(state_topic(), "std_msgs/msg/Float64MultiArray"), t,
                  self._state_prefix() + struct.pack("<4d", metrics.t_s, metrics.v_mps, a, math.nan))
        road = getattr(metrics, "road", None)
        if road is not None:
            self._write_road(road, t)
        if metrics.psd is not None and self._psd_period is not None and metrics.t_s >= self._next_psd_t:
            self._next_psd_t = metrics.t_s + self._psd_period
            self._write_psd(np.asarray(metrics.psd, dtype=np.float64), metrics, t)
        if self._spatial_grid is not None:
            self._write_grid(t)
        self._maybe_flush()

    def _state_prefix(self) -> bytes:
        """CDR of a 4-field Float64MultiArray up to its values (fixed for the run)."""
        if self._state_cdr is None:
            self._state_cdr = self._array_msg([("field", 4, 4)], np.zeros(4))[:-32]
        return self._state_cdr
    def _write_road(self, est, t: int) -> None:
        """The identified road (``solver.road_id.RoadEstimate``): level, class + status when it
        changes (an event), interval [lo, hi, level, dof]."""
        self._add(self._channel_id(road_topic("gd_n0"), "std_msgs/msg/Float64"), t,
                  float64_cdr(est.gd_n0_m3))
        label = f"{est.identified_class} {est.status}"
        if self._labels.get("\0road") != label:
            self._labels["\0road"] = label
            msg = self._ts.types["std_msgs/msg/String"](data=label)
            self._add(self._channel_id(road_topic("class"), "std_msgs/msg/String"), t,
                      bytes(self._ts.serialize_cdr(msg, "std_msgs/msg/String")))
        lo, hi = est.interval_m3 or (math.nan, math.nan)
        Arr = self._ts.types["std_msgs/msg/Float64MultiArray"]
        Lay = self._ts.types["std_msgs/msg/MultiArrayLayout"]
        Dim = self._ts.types["std_msgs/msg/MultiArrayDimension"]
        msg = Arr(layout=Lay(dim=[Dim(label="field", size=4, stride=4)], data_offset=0),
                  data=np.array([lo, hi, est.level, est.dof], dtype=np.float64))
        self._add(self._channel_id(road_topic("interval"), "std_msgs/msg/Float64MultiArray"), t,
                  bytes(self._ts.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray")))

    def _write_layout(self, layout: PsdLayout) -> None:
        self._writer.add_metadata("ride_comfort.psd", layout.to_json())
        self._layout_written = True
        # the grid as a message too, so plotting tools (Foxglove) have the n axis of the PSD
        self._spatial_grid = np.ascontiguousarray(layout.n_cycles_per_m, dtype="<f8")

    def _write_grid(self, t: int) -> None:
        """``P/spatial_frequency`` (cycles/m, dim "n") once, at the first state after the layout."""
        grid = self._spatial_grid
        msg = self._array_msg([("n", grid.size, grid.size)], grid)
        self._add(self._channel_id(spatial_frequency_topic(), "std_msgs/msg/Float64MultiArray"), t,
                  msg)
        self._spatial_grid = None

    def _array_msg(self, dims, values: np.ndarray) -> bytes:
        """CDR of a Float64MultiArray with ``dims`` (label, size, stride) and ``values``."""
        ts = self._ts
        Dim = ts.types["std_msgs/msg/MultiArrayDimension"]
        msg = ts.types["std_msgs/msg/Float64MultiArray"](
            layout=ts.types["std_msgs/msg/MultiArrayLayout"](
                dim=[Dim(label=a, size=b, stride=c) for a, b, c in dims], data_offset=0),
            data=np.asarray(values, dtype=np.float64))
        return bytes(ts.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray"))


    def _write_psd(self, psd: np.ndarray, metrics, t: int) -> None:
        if psd.ndim != 2:
            raise ValueError(f"metrics.psd has shape {psd.shape}: expected (n_outputs, N)")
        if self._layout is None:
            # No explicit layout: one group with every row; grid unknown (index only).
            self._layout = PsdLayout(np.arange(psd.shape[1], dtype=float),
                                     tuple(f"output_{i}" for i in range(psd.shape[0])),
                                     {"all": tuple(range(psd.shape[0]))})
        if not self._layout_written:
            self._write_layout(self._layout)
        n = psd.shape[1]
        if self._psd_prefix is None:
            self._psd_prefix = {g: self._array_prefix(len(rows), n) for g, rows in self._layout.groups.items()}
        for group, rows in self._layout.groups.items():
            block = np.ascontiguousarray(psd[list(rows)], dtype="<f8")
            if min(rows) < 0:
                block[np.asarray(rows) < 0] = np.nan
            topic = psd_topic(None if group == "all" else group)
            self._add(self._channel_id(topic, "std_msgs/msg/Float64MultiArray"), t,
                      self._psd_prefix[group] + block.tobytes())

    def _array_prefix(self, n_rows: int, n: int) -> bytes:
        """CDR bytes of a (n_rows, n) Float64MultiArray up to its data, from rosbags.

        The layout and the sequence length are fixed for the run, so a message is this prefix
        followed by the n_rows*n little-endian float64 values (rosbags is the reference).
        """
        ts = self._ts
        Arr = ts.types["std_msgs/msg/Float64MultiArray"]
        Lay = ts.types["std_msgs/msg/MultiArrayLayout"]
        Dim = ts.types["std_msgs/msg/MultiArrayDimension"]
        msg = Arr(
            layout=Lay(dim=[Dim(label="axis", size=n_rows, stride=n_rows * n),
                            Dim(label="n", size=n, stride=n)], data_offset=0),
            data=np.zeros(n_rows * n),
        )
        full = bytes(ts.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray"))
        return full[: len(full) - 8 * n_rows * n]

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS (does not fsync)."""
        if not self._fh.closed:
            self._writer.flush()
            self._last_flush = time.monotonic()
            self._span.reset()

    def close(self) -> None:
        """Finalise the file (summary, indexes, statistics, footer). Idempotent."""
        self._finalizer()

    @property
    def closed(self) -> bool:
        return self._fh.closed

    def __enter__(self) -> McapSink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def json_default(o):
    """``json.dumps(default=...)`` for numpy arrays and scalars and paths (lists, Python
    numbers, strings); TypeError for anything else."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _metadata_json(o):
    try:
        return json_default(o)
    except TypeError:
        return repr(o)  # metadata keeps any value given, as its text


def metadata_record(metadata: Mapping | None) -> dict[str, str]:
    """The ``ride_comfort`` MCAP metadata record of a drive log: the software version and each
    entry of `metadata`, a string as it is, anything else as JSON (numpy values as lists and
    numbers, other objects as their repr)."""
    md = {"software_version": __version__}
    for k, v in (metadata or {}).items():
        md[str(k)] = v if isinstance(v, str) else json.dumps(v, default=_metadata_json)
    return md


def to_rosbags(ts, msgtype: str, src):
    """Build a rosbags message of ``msgtype`` from an object or dict with the same fields.

    Reads fields by attribute (rclpy messages, dataclasses) or key (dicts), recursively.
    Raises ValueError naming the missing field.
    """
    cls = ts.types[msgtype]
    _, fields = ts.fielddefs[msgtype]
    kwargs = {}
    for name, desc in fields:
        try:
            val = src[name] if isinstance(src, Mapping) else getattr(src, name)
        except (KeyError, AttributeError):
            raise ValueError(f"{msgtype}: field {name!r} missing in {type(src).__name__}") from None
        kwargs[name] = _convert(ts, desc, val, f"{msgtype}.{name}")
    return cls(**kwargs)


def _convert(ts, desc, val, where: str):
    kind, detail = desc
    kind = int(kind)
    if kind == 1:  # BASE
        return val
    if kind == 2:  # NAME (nested message)
        if getattr(val, "__msgtype__", None) == detail:
            return val
        return to_rosbags(ts, detail, val)
    # ARRAY (3) / SEQUENCE (4)
    (ekind, edetail), _size = detail
    if int(ekind) == 1:
        base = edetail[0]
        if base in ("string", "bool"):
            return list(val)
        return np.asarray(val, dtype=_NUMPY.get(base, np.float64))
    return [_convert(ts, (ekind, edetail), v, where) for v in val]


_NUMPY = {
    "float64": np.float64, "float32": np.float32, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "byte": np.uint8, "char": np.uint8, "octet": np.uint8,
}
