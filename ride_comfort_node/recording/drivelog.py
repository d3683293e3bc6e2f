"""Read speed and acceleration from ROS 2 MCAP drive logs, without ROS.

A drive log is a bare ``.mcap`` file or a rosbag2 folder (``metadata.yaml`` plus one or more
``.mcap`` storage files). Messages are CDR-deserialised with the ``rosbags`` ROS 2 Jazzy type
store. The reader streams records in file order, so it reads a truncated file (a recorder that
was killed) up to the last complete record and reports the truncation instead of failing.

The supported input types and the field each one maps to are those of the message registry
(`ride_comfort_node.messages.registry`), the same the node reads; with
``imu_gravity_compensation="orientation"`` an Imu's x acceleration is gravity-compensated as in
the node. A message that cannot be decoded or read is skipped and counted in
``ReadReport.problems``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema

from ride_comfort_node.messages.cdr import decode_columns, deserialize
from ride_comfort_node.messages.registry import (
    ACCEL_TYPES,
    FLOAT_TYPES,
    SPEED_TYPES,
    InputType,
    accel_input,
    column_fields,
    extract_columns,
    imu_vertical,
    normalise_type,
    speed_input,
)
from ride_comfort_node.messages.topics import OUTPUT_PREFIX
from ride_comfort_node.recording.mcap_scan import ScanReport, scan

__all__ = [
    "DriveLog",
    "DriveLogError",
    "RawMessage",
    "ReadReport",
    "Series",
    "detect_topics",
    "iter_raw",
    "read_drive_log",
    "storage_files",
]


class DriveLogError(ValueError):
    """The drive log cannot be used (missing file, no usable topic, unsupported type)."""


# --------------------------------------------------------------------------- raw reading


@dataclass
class RawMessage:
    """One message record: topic, type, log time (ns), publish time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class ReadReport:
    """What a tolerant read found: files read, per-topic type and count, problems met."""

    files: list[Path] = field(default_factory=list)
    topics: dict[str, str] = field(default_factory=dict)  # topic -> msgtype
    counts: dict[str, int] = field(default_factory=dict)  # topic -> messages read
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    truncated: bool = False
    messages_lost: int = 0  # in chunks failing their CRC, or on undefined channels
    problems: list[str] = field(default_factory=list)


def storage_files(path: str | Path) -> list[Path]:
    """The ``.mcap`` files of a drive log: the file itself, or a rosbag2 folder's storage files.

    For a folder, ``metadata.yaml`` ``relative_file_paths`` gives the order; without it (or if
    it is unreadable) the folder's ``*.mcap`` files are taken in name order.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"drive log {p} does not exist")
    if p.is_file():
        return [p]
    meta = p / "metadata.yaml"
    files: list[Path] = []
    if meta.exists():
        try:
            # the C loader when libyaml is there: the pure-Python one takes ~50 ms here
            info = yaml.load(meta.read_text(), Loader=getattr(yaml, "CSafeLoader",
                                                              yaml.SafeLoader)) or {}
            rel = info.get("rosbag2_bagfile_information", {}).get("relative_file_paths", [])
            files = [p / r for r in rel if (p / r).exists()]
        except Exception:  # a damaged metadata.yaml: fall back to globbing
            files = []
    if not files:
        files = sorted(p.glob("*.mcap"))
    if not files:
        raise DriveLogError(f"drive log folder {p} holds no .mcap storage file")
    return files


def iter_raw(path: str | Path, report: ReadReport | None = None) -> Iterator[RawMessage]:
    """Yield every readable message of a drive log in file order, tolerating truncation and damage.

    The files are scanned record by record (`ride_comfort_node.recording.mcap_scan.scan`):
    chunk CRCs are checked (a chunk that fails is dropped and its messages counted as lost), a
    chunk cut by the end of the file is decoded as far as its stream goes, and the scan skips
    damaged records to the next valid chunk. Every loss is a line in ``report.problems``.
    """
    report = report if report is not None else ReadReport()
    for f in storage_files(path):
        report.files.append(f)
        schemas, channels = _summary_channels(f)  # for chunks whose own definitions are lost
        for topic, msgtype in channels.values():
            report.topics.setdefault(topic, msgtype)
        scanned = ScanReport()
        orphans = 0
        try:
            for rec in scan(f, scanned):
                if isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        orphans += 1
                        continue
                    report.counts[ch[0]] = report.counts.get(ch[0], 0) + 1
                    yield RawMessage(ch[0], ch[1], rec.log_time, rec.publish_time, rec.data)
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    msgtype = schemas.get(rec.schema_id, "")
                    if msgtype:
                        msgtype = normalise_type(msgtype)
                    channels[rec.id] = (rec.topic, msgtype)
                    report.topics.setdefault(rec.topic, msgtype)
                elif isinstance(rec, Metadata):
                    report.metadata[rec.name] = dict(rec.metadata)
        except (OSError, ValueError) as exc:  # not an MCAP file, unreadable
            report.problems.append(f"{f}: unreadable ({exc})")
        report.truncated = report.truncated or scanned.truncated
        report.messages_lost += scanned.messages_lost + orphans
        report.problems.extend(f"{f}: {p}" for p in scanned.problems)
        if orphans:
            report.problems.append(f"{f}: {orphans} message(s) on a channel never defined, skipped")


def _summary_channels(f: Path) -> tuple[dict[int, str], dict[int, tuple[str, str]]]:
    """Schemas (id -> name) and channels (id -> (topic, type)) of the file's summary section,
    which repeats them: a damaged first chunk then loses its messages but not the channel
    definitions the later chunks rely on. Empty when the summary is missing or unreadable."""
    try:
        with open(f, "rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:  # noqa: BLE001 - a cut or damaged summary: the scan alone decides
        return {}, {}
    if summary is None:
        return {}, {}
    schemas = {i: s.name for i, s in summary.schemas.items()}
    channels = {}
    for i, c in summary.channels.items():
        name = schemas.get(c.schema_id, "")
        channels[i] = (c.topic, normalise_type(name) if name else "")
    return schemas, channels


# --------------------------------------------------------------------------- series


@dataclass
class Series:
    """A scalar signal from one topic: times (s) and values, in arrival order.

    ``t_s`` is the header stamp when the type has one (and it is set), else the log (receive)
    time; ``log_ns`` the log (receive) times in ns; ``data`` the raw CDR bytes of each message;
    ``file_pos`` each message's position among all messages of the log, in file order (the
    recorder's write order, which breaks ties between equal log times);
    ``vertical`` for an Imu topic the vertical acceleration, gravity removed
    (`ride_comfort_node.messages.registry.imu_vertical`; NaN where unreadable), else None.
    """

    topic: str
    msgtype: str
    t_s: np.ndarray
    values: np.ndarray
    log_ns: np.ndarray
    data: list[bytes]
    file_pos: np.ndarray | None = None
    vertical: np.ndarray | None = None


@dataclass
class DriveLog:
    """Speed (m/s) and acceleration (m/s^2) series read from a drive log, with the read report."""

    path: Path
    speed: Series
    accel: Series | None
    report: ReadReport


def _pick(candidates: dict[str, str], counts: dict[str, int], registry: dict, word: str):
    """Choose a topic: preferred type first, then the topic name hint, then message count."""
    types = list(registry)

    def score(topic: str):
        t = candidates[topic]
        typed = t not in FLOAT_TYPES
        hinted = word in topic.lower()
        return (hinted or typed, typed and hinted, -types.index(t), counts.get(topic, 0))

    usable = [
        tp
        for tp, t in candidates.items()
        if t in types and not tp.startswith(OUTPUT_PREFIX) and counts.get(tp, 0) > 0
    ]
    # A bare Float32/Float64 topic is only taken when its name says what it is.
    usable = [tp for tp in usable if score(tp)[0]]
    return max(usable, key=score) if usable else None


def detect_topics(
    report: ReadReport, speed_topic: str | None = None, accel_topic: str | None = None
) -> tuple[str, str | None]:
    """Resolve the speed and acceleration topics (given, or auto-detected among supported types).

    Raises DriveLogError naming the topics present when no speed topic can be found, or when a
    given topic is absent or of an unsupported type.
    """
    present = ", ".join(f"{t} [{m or 'unknown schema'}]" for t, m in sorted(report.topics.items()))
    for role, topic, types in (("speed", speed_topic, SPEED_TYPES), ("accel", accel_topic, ACCEL_TYPES)):
        if topic is None:
            continue
        if topic not in report.topics:
            raise DriveLogError(f"--{role}-topic {topic!r} is not in the log; topics: {present}")
        if report.topics[topic] not in types:
            raise DriveLogError(
                f"--{role}-topic {topic!r} has type {report.topics[topic]!r}; supported: {list(types)}"
            )
    if speed_topic is None:
        speed_topic = _pick(report.topics, report.counts, SPEED_TYPES, "speed")
        if speed_topic is None:
            speed_topic = _pick(report.topics, report.counts, SPEED_TYPES, "vel")
    if speed_topic is None:
        raise DriveLogError(
            f"no speed topic found (supported types {list(SPEED_TYPES)}; a Float32/Float64 topic "
            f"needs 'speed' in its name or --speed-topic); topics: {present or 'none'}"
        )
    if accel_topic is None:
        rest = {k: v for k, v in report.topics.items() if k != speed_topic}
        accel_topic = _pick(rest, report.counts, ACCEL_TYPES, "accel")
        if accel_topic is None:
            accel_topic = _pick(rest, report.counts, ACCEL_TYPES, "imu")
    return speed_topic, accel_topic


def read_drive_log(
    path: str | Path, speed_topic: str | None = None, accel_topic: str | None = None,
    imu_gravity_compensation: str = "none",
) -> DriveLog:
    """Read the speed and (if present) acceleration series of a drive log.

    Topics are auto-detected unless given. A truncated or damaged file is read up to the damage;
    ``DriveLog.report.problems`` says what was lost. `imu_gravity_compensation` as the node's
    parameter of that name. Raises FileNotFoundError or DriveLogError.
    """
    report = ReadReport()
    wanted = set(SPEED_TYPES) | set(ACCEL_TYPES)
    raw: dict[str, list[RawMessage]] = {}
    pos: dict[str, list[int]] = {}
    for i, m in enumerate(iter_raw(path, report)):
        if m.msgtype in wanted and not m.topic.startswith(OUTPUT_PREFIX):
            raw.setdefault(m.topic, []).append(m)
            pos.setdefault(m.topic, []).append(i)
    if not report.topics and report.problems:
        raise DriveLogError(f"drive log {path} is unreadable: {report.problems[0]}")
    speed_topic, accel_topic = detect_topics(report, speed_topic, accel_topic)
    speed = _series(raw.get(speed_topic, []), pos.get(speed_topic, []), speed_topic, report,
                    speed_input(report.topics[speed_topic]))
    if speed.t_s.size == 0:
        raise DriveLogError(f"speed topic {speed_topic!r} has no readable message")
    accel = None
    if accel_topic is not None:
        accel = _series(raw.get(accel_topic, []), pos.get(accel_topic, []), accel_topic, report,
                        accel_input(report.topics[accel_topic], imu_gravity_compensation),
                        imu_gravity_compensation)
    return DriveLog(Path(path), speed, accel, report)


_INT64_END = 1 << 63


def _series(msgs: list[RawMessage], positions: list[int], topic: str, report: ReadReport,
            spec: InputType, imu_gravity_compensation: str = "none") -> Series:
    """The samples of one topic, read by the registry's `spec` exactly as the node reads them;
    a message that cannot be deserialised or read is skipped and counted in the report.
    ``positions`` are the messages' places in the whole log (file order). For an Imu the
    vertical acceleration is read too (`Series.vertical`).

    The messages are decoded all at once where their layout allows
    (`ride_comfort_node.messages.cdr.decode_columns`, `registry.extract_columns`), the others
    one by one through rosbags and `spec.extract` (the same values, and the errors)."""
    msgtype = report.topics[topic]
    n = len(msgs)
    log_u64 = np.fromiter((m.log_time_ns for m in msgs), dtype=np.uint64, count=n)
    in_range = log_u64 < np.uint64(_INT64_END)
    lt = np.where(in_range, log_u64, 0).astype(np.int64)
    datas = [m.data for m in msgs]
    t, v = np.full(n, np.nan), np.full(n, np.nan)
    vert = np.full(n, np.nan) if msgtype == "sensor_msgs/msg/Imu" else None
    done = np.zeros(n, dtype=bool)
    try:
        ok, cols = decode_columns(datas, msgtype, column_fields(spec))
    except ValueError:  # a layout without column decoding: every message one by one
        ok = None
    if ok is not None:
        stamp, value, vertical, readable = extract_columns(spec, cols, imu_gravity_compensation)
        done = ok & readable & in_range
        t[done], v[done] = stamp[done], value[done]
        if vert is not None:
            vert[done] = vertical[done]
    good = done.copy()
    bad: dict[str, int] = {}
    for k in np.flatnonzero(~done).tolist():
        why = _one(msgs[k], msgtype, spec, imu_gravity_compensation, t, v, vert, k)
        if why is None:
            good[k] = True
        else:
            bad[why] = bad.get(why, 0) + 1
    for why, count in bad.items():
        report.problems.append(f"{topic}: {count} message(s) of {msgtype} {why}, skipped")
    # No or a zero header stamp (unset by the publisher): the log (receive) time instead.
    t = np.where(np.isnan(t) & good, lt * 1e-9, t)
    return Series(topic, msgtype, t[good], v[good], lt[good],
                  [d for d, g in zip(datas, good.tolist()) if g],
                  np.asarray(positions, dtype=np.int64)[good] if n else np.zeros(0, np.int64),
                  None if vert is None else vert[good])


def _one(m: RawMessage, msgtype: str, spec: InputType, imu_gravity_compensation: str, t, v,
         vert, k: int) -> str | None:
    """Read message k one by one into t, v, vert (t NaN: no stamp); the reason it is skipped,
    or None."""
    if not 0 <= m.log_time_ns < _INT64_END:  # a damaged time in a file without CRCs
        return "with a log time beyond int64 ns"
    try:
        msg = deserialize(m.data, msgtype)
    except Exception:  # noqa: BLE001 - a corrupt message is skipped and counted
        return "failed to deserialise"
    try:
        stamp_s, v[k] = spec.extract(msg)
    except (ValueError, AttributeError, TypeError) as exc:  # as the node: unreadable
        return f"unreadable ({exc})"
    if vert is not None:
        try:
            vert[k] = imu_vertical(msg, imu_gravity_compensation)[1]
        except (ValueError, AttributeError, TypeError):
            vert[k] = np.nan  # counted by the pipeline as a non-finite vertical sample
    t[k] = np.nan if stamp_s is None else stamp_s
    return None
