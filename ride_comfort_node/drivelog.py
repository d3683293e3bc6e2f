"""Read speed and acceleration from ROS 2 MCAP drive logs, without ROS.

A drive log is a bare ``.mcap`` file or a rosbag2 folder (``metadata.yaml`` plus one or more
``.mcap`` storage files). Messages are CDR-deserialised with the ``rosbags`` ROS 2 Jazzy type
store. The reader streams records in file order, so it reads a truncated file (a recorder that
was killed) up to the last complete record and reports the truncation instead of failing.

Supported input types (``SPEED_TYPES``, ``ACCEL_TYPES``) and the field each one maps to:

========================================  =========================================
speed (m/s, forward, signed)              acceleration (m/s^2, longitudinal)
========================================  =========================================
std_msgs/msg/Float32, Float64: ``data``   std_msgs/msg/Float32, Float64: ``data``
geometry_msgs/msg/TwistStamped            geometry_msgs/msg/AccelStamped
geometry_msgs/msg/TwistWithCovarianceStamped  geometry_msgs/msg/AccelWithCovarianceStamped
nav_msgs/msg/Odometry: twist.twist.linear.x   sensor_msgs/msg/Imu: linear_acceleration.x
========================================  =========================================

The ROS node (``ride_comfort_node.inputs``) has its own rclpy-side extraction for the same
types; both follow the table above.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SPEED_TYPES: tuple[str, ...] = (
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/TwistWithCovarianceStamped",
    "geometry_msgs/msg/TwistStamped",
    "std_msgs/msg/Float32",
    "std_msgs/msg/Float64",
)
ACCEL_TYPES: tuple[str, ...] = (
    "geometry_msgs/msg/AccelWithCovarianceStamped",
    "geometry_msgs/msg/AccelStamped",
    "sensor_msgs/msg/Imu",
    "std_msgs/msg/Float32",
    "std_msgs/msg/Float64",
)
#: Topics under this prefix are the tool's own outputs and never taken as inputs.
OUTPUT_PREFIX = "/ride_comfort"


class DriveLogError(ValueError):
    """The drive log cannot be used (missing file, no usable topic, unsupported type)."""


def normalize_type(msgtype: str) -> str:
    """Return the ROS 2 type name ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``."""
    parts = msgtype.strip().split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3:
        return msgtype.strip()
    raise ValueError(f"msgtype {msgtype!r}: expected 'pkg/msg/Type' or 'pkg/Type'")


def typestore():
    """The rosbags ROS 2 Jazzy type store (built once per call; cheap)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


# --------------------------------------------------------------------------- field extraction


def speed_from_msg(msg, msgtype: str) -> float:
    """Forward speed in m/s from a deserialised message of one of ``SPEED_TYPES``.

    Twist-based types give ``linear.x`` in the child (body) frame, signed, so reversing is
    visible to the caller. Works on rosbags and rclpy message objects alike (attribute access).
    """
    t = normalize_type(msgtype)
    if t in ("std_msgs/msg/Float32", "std_msgs/msg/Float64"):
        return float(msg.data)
    if t == "geometry_msgs/msg/TwistStamped":
        return float(msg.twist.linear.x)
    if t in ("geometry_msgs/msg/TwistWithCovarianceStamped", "nav_msgs/msg/Odometry"):
        return float(msg.twist.twist.linear.x)
    raise DriveLogError(f"speed topic type {t!r} is not supported; supported: {SPEED_TYPES}")


def accel_from_msg(msg, msgtype: str) -> float:
    """Longitudinal acceleration in m/s^2 from a message of one of ``ACCEL_TYPES``.

    For ``sensor_msgs/Imu`` this is ``linear_acceleration.x`` (specific force along the body
    x axis; gravity lies on z for a level vehicle, so x needs no gravity removal on a flat road).
    """
    t = normalize_type(msgtype)
    if t in ("std_msgs/msg/Float32", "std_msgs/msg/Float64"):
        return float(msg.data)
    if t == "geometry_msgs/msg/AccelStamped":
        return float(msg.accel.linear.x)
    if t == "geometry_msgs/msg/AccelWithCovarianceStamped":
        return float(msg.accel.accel.linear.x)
    if t == "sensor_msgs/msg/Imu":
        return float(msg.linear_acceleration.x)
    raise DriveLogError(f"accel topic type {t!r} is not supported; supported: {ACCEL_TYPES}")


def header_stamp_ns(msg) -> int | None:
    """``header.stamp`` in ns, or None for types without a header (Float32/Float64)."""
    header = getattr(msg, "header", None)
    if header is None:
        return None
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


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
            import yaml

            info = yaml.safe_load(meta.read_text()) or {}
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
    """Yield every message of a drive log in file order, tolerating truncation and damage.

    Problems (truncated file, bad chunk, unknown record) end the read of that file; they are
    recorded in ``report`` (if given) and the messages read so far stay valid.
    """
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    report = report if report is not None else ReadReport()
    for f in storage_files(path):
        report.files.append(f)
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, str]] = {}
        with open(f, "rb") as fh:
            try:
                for rec in StreamReader(fh, record_size_limit=1 << 30).records:
                    if isinstance(rec, Message):
                        ch = channels.get(rec.channel_id)
                        if ch is None:
                            continue
                        report.counts[ch[0]] = report.counts.get(ch[0], 0) + 1
                        yield RawMessage(ch[0], ch[1], rec.log_time, rec.publish_time, rec.data)
                    elif isinstance(rec, Schema):
                        schemas[rec.id] = rec.name
                    elif isinstance(rec, Channel):
                        msgtype = schemas.get(rec.schema_id, "")
                        if msgtype:
                            msgtype = normalize_type(msgtype)
                        channels[rec.id] = (rec.topic, msgtype)
                        report.topics.setdefault(rec.topic, msgtype)
                    elif isinstance(rec, Metadata):
                        report.metadata[rec.name] = dict(rec.metadata)
            except Exception as exc:  # noqa: BLE001 - any damage ends this file's read
                report.truncated = True
                pos = fh.tell()
                report.problems.append(
                    f"{f}: unreadable after byte {pos} ({type(exc).__name__}: {exc}); "
                    "messages before that point were read"
                )


# --------------------------------------------------------------------------- series


@dataclass
class Series:
    """A scalar signal from one topic: times (s) and values, in arrival order.

    ``t_s`` is the header stamp when the type has one (and it is set), else the log (receive)
    time; ``log_ns`` the log (receive) times in ns; ``data`` the raw CDR bytes of each message.
    """

    topic: str
    msgtype: str
    t_s: np.ndarray
    values: np.ndarray
    log_ns: np.ndarray
    data: list[bytes]


@dataclass
class DriveLog:
    """Speed (m/s) and acceleration (m/s^2) series read from a drive log, with the read report."""

    path: Path
    speed: Series
    accel: Series | None
    report: ReadReport


def _pick(candidates: dict[str, str], counts: dict[str, int], types: tuple[str, ...], word: str):
    """Choose a topic: preferred type first, then the topic name hint, then message count."""

    def score(topic: str):
        t = candidates[topic]
        typed = t not in ("std_msgs/msg/Float32", "std_msgs/msg/Float64")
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
                f"--{role}-topic {topic!r} has type {report.topics[topic]!r}; supported: {types}"
            )
    if speed_topic is None:
        speed_topic = _pick(report.topics, report.counts, SPEED_TYPES, "speed")
        if speed_topic is None:
            speed_topic = _pick(report.topics, report.counts, SPEED_TYPES, "vel")
    if speed_topic is None:
        raise DriveLogError(
            f"no speed topic found (supported types {SPEED_TYPES}; a Float32/Float64 topic "
            f"needs 'speed' in its name or --speed-topic); topics: {present or 'none'}"
        )
    if accel_topic is None:
        rest = {k: v for k, v in report.topics.items() if k != speed_topic}
        accel_topic = _pick(rest, report.counts, ACCEL_TYPES, "accel")
        if accel_topic is None:
            accel_topic = _pick(rest, report.counts, ACCEL_TYPES, "imu")
    return speed_topic, accel_topic


def read_drive_log(
    path: str | Path, speed_topic: str | None = None, accel_topic: str | None = None
) -> DriveLog:
    """Read the speed and (if present) acceleration series of a drive log.

    Topics are auto-detected unless given. A truncated or damaged file is read up to the damage;
    ``DriveLog.report.problems`` says what was lost. Raises FileNotFoundError or DriveLogError.
    """
    report = ReadReport()
    wanted = set(SPEED_TYPES) | set(ACCEL_TYPES)
    raw: dict[str, list[RawMessage]] = {}
    for m in iter_raw(path, report):
        if m.msgtype in wanted and not m.topic.startswith(OUTPUT_PREFIX):
            raw.setdefault(m.topic, []).append(m)
    if not report.topics and report.problems:
        raise DriveLogError(f"drive log {path} is unreadable: {report.problems[0]}")
    speed_topic, accel_topic = detect_topics(report, speed_topic, accel_topic)
    ts = typestore()
    speed = _series(ts, raw.get(speed_topic, []), speed_topic, report, speed_from_msg)
    if speed.t_s.size == 0:
        raise DriveLogError(f"speed topic {speed_topic!r} has no readable message")
    accel = None
    if accel_topic is not None:
        accel = _series(ts, raw.get(accel_topic, []), accel_topic, report, accel_from_msg)
    return DriveLog(Path(path), speed, accel, report)


def _series(ts, msgs: list[RawMessage], topic: str, report: ReadReport, extract) -> Series:
    msgtype = report.topics[topic]
    t = np.empty(len(msgs))
    v = np.empty(len(msgs))
    log_ns = np.empty(len(msgs), dtype=np.int64)
    data: list[bytes] = []
    k = 0
    bad = 0
    for m in msgs:
        try:
            msg = ts.deserialize_cdr(m.data, msgtype)
        except Exception:  # noqa: BLE001 - a corrupt message is skipped and counted
            bad += 1
            continue
        stamp = header_stamp_ns(msg)
        # A zero header stamp means the publisher left it unset: use the log time instead.
        t[k] = (stamp if stamp else m.log_time_ns) * 1e-9
        v[k] = extract(msg, msgtype)
        log_ns[k] = m.log_time_ns
        data.append(m.data)
        k += 1
    if bad:
        report.problems.append(f"{topic}: {bad} message(s) failed to deserialise as {msgtype}")
    return Series(topic, msgtype, t[:k], v[:k], log_ns[:k], data)

