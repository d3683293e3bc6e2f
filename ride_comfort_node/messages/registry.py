"""The message registry: every supported input type and how to read a sample from it (ROS-free).

`SPEED_TYPES` and `ACCEL_TYPES` map a ROS type name (``pkg/msg/Name``; ``pkg/Name`` is also
accepted, see `normalise_type`) to an `InputType` whose ``extract(msg)`` returns
``(stamp_s or None, value)``: the header stamp in seconds when the type has a header and the
stamp is not zero (drivers that leave it zero get receive time instead, see `sample_time`), and
the longitudinal speed (m/s) or acceleration (m/s^2) along the vehicle's x axis. The node
(rclpy message objects) and the replay (``rosbags`` objects deserialised from MCAP CDR,
`ride_comfort_node.messages.cdr`) read their samples through the same `InputType`, so both get
the same numbers, gravity compensation included.

=====================================  ==========================  ======
type                                   value                       stamp
=====================================  ==========================  ======
nav_msgs/msg/Odometry                  ``twist.twist.linear.x``    header
geometry_msgs/msg/TwistWithCovarianceStamped  ``twist.twist.linear.x``  header
geometry_msgs/msg/TwistStamped         ``twist.linear.x``          header
geometry_msgs/msg/AccelWithCovarianceStamped  ``accel.accel.linear.x``  header
geometry_msgs/msg/AccelStamped         ``accel.linear.x``          header
sensor_msgs/msg/Imu                    ``linear_acceleration.x``   header
std_msgs/msg/Float32, Float64          ``data``                    none
=====================================  ==========================  ======

Each registry lists its types in order of preference for topic auto-detection (typed before
bare floats). The extractors only read attributes, so they work on any object of that shape
(tests use plain namespaces). The rclpy message classes are imported lazily by `message_class`
(only the ROS adapters need them; the rest of the package runs without ROS).

IMU gravity handling
--------------------
An accelerometer measures specific force, which includes gravity (REP 145). On a grade or
with body pitch θ (ROS convention: rotation about y, positive nose *down*), the x reading is
``f_x = a_x - g·sin θ``. ``imu_gravity_compensation="none"`` uses ``f_x`` as is (right for a
level road or an IMU driver that already removes gravity; otherwise a bias of g·sin θ, 0.17
m/s^2 per degree); ``"orientation"`` adds back ``g·sin θ`` with θ from the message's
orientation quaternion, and raises ValueError when the message says it carries no orientation
(``orientation_covariance[0] == -1``) or the quaternion is not unit length.
"""

from __future__ import annotations

import importlib
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.road_id import vertical_acceleration

__all__ = [
    "ACCEL_TYPES",
    "FLOAT_TYPES",
    "G_MPS2",
    "IMU_GRAVITY_MODES",
    "SPEED_TYPES",
    "InputType",
    "accel_input",
    "column_fields",
    "extract_columns",
    "imu_accel_gravity_compensated",
    "imu_vertical",
    "imu_pitch_rad",
    "imu_pitch_rad_array",
    "message_class",
    "normalise_type",
    "sample_time",
    "speed_input",
    "stamp_seconds",
]

G_MPS2 = 9.80665  # standard gravity, m/s^2
IMU_GRAVITY_MODES = ("none", "orientation")
#: Header-less types: a topic of these is only auto-detected when its name says what it is.
FLOAT_TYPES = ("std_msgs/msg/Float32", "std_msgs/msg/Float64")


@dataclass(frozen=True)
class InputType:
    """A supported input message type: its ROS name and how to read ``(stamp_s, value)``;
    ``value_field`` the dotted path of the value (the batch reader `extract_columns` reads it
    from decoded columns), ``gravity`` true for the gravity-compensated Imu reader."""

    name: str  # "pkg/msg/Name"
    extract: Callable[[Any], tuple[float | None, float]]
    has_header: bool
    value_field: str = ""
    gravity: bool = False


def normalise_type(name: str) -> str:
    """``"std_msgs/Float64"`` or ``"std_msgs/msg/Float64"`` -> ``"std_msgs/msg/Float64"``.

    Raises ValueError for a name of neither form.
    """
    parts = str(name).strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"message type {name!r}: expected 'pkg/msg/Type' or 'pkg/Type'")
    return "/".join(parts)


def message_class(type_name: str):
    """Import and return the rclpy message class for ``pkg/msg/Name`` (needs ROS)."""
    pkg, _, cls = normalise_type(type_name).split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


def stamp_seconds(header) -> float | None:
    """Header stamp in seconds, or None when the stamp is zero (unset by the driver).

    A stamp whose ``nanosec`` is outside [0, 1e9) is not a time (builtin_interfaces/Time
    keeps the fraction below one second; 4294967295 is an unset uint32 seen in the wild): it
    decodes as NaN, which the input policy rejects and counts as ``invalid_stamp``
    (`ride_comfort_node.online.policy`) instead of reading it as up to 4.3 s later.
    """
    sec, nsec = int(header.stamp.sec), int(header.stamp.nanosec)
    if sec == 0 and nsec == 0:
        return None
    if not 0 <= nsec < 1_000_000_000:
        return math.nan
    return sec + nsec * 1e-9


def sample_time(stamp_s: float | None, receive_s: float, use_header_stamp: bool = True) -> float:
    """The time a sample is processed at: its stamp, or its receive time (no or zero stamp, or
    ``use_header_stamp`` false), s."""
    return stamp_s if (stamp_s is not None and use_header_stamp) else receive_s


def _input(name: str, value_field: str, has_header: bool = True) -> InputType:
    """The `InputType` reading ``value_field`` (and the header stamp when it has one)."""
    get = operator.attrgetter(value_field)
    if has_header:
        def extract(msg) -> tuple[float | None, float]:
            return stamp_seconds(msg.header), float(get(msg))
    else:
        def extract(msg) -> tuple[float | None, float]:
            return None, float(get(msg))
    return InputType(name, extract, has_header, value_field)


_IMU = _input("sensor_msgs/msg/Imu", "linear_acceleration.x")
_imu_raw = _IMU.extract


def imu_pitch_rad(orientation) -> float:
    """Pitch θ (rad, about y, positive nose down) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(orientation.x), float(orientation.y), float(orientation.z),
                  float(orientation.w))
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise ValueError(f"Imu orientation must be a unit quaternion, got norm {norm}")
    s = 2.0 * (w * y - z * x) / (norm * norm)
    return math.asin(max(-1.0, min(1.0, s)))


def imu_pitch_rad_array(x, y, z, w) -> tuple[np.ndarray, np.ndarray]:
    """`imu_pitch_rad` of many quaternions (arrays): ``(pitch, unit)``, ``unit`` false where
    `imu_pitch_rad` raises (not a unit quaternion; pitch meaningless there)."""
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    unit = np.isfinite(norm) & ~(np.abs(norm - 1.0) > 1e-3)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = 2.0 * (w * y - z * x) / (norm * norm)
    return np.arcsin(np.clip(np.where(unit, s, 0.0), -1.0, 1.0)), unit


def imu_accel_gravity_compensated(msg) -> tuple[float | None, float]:
    """(stamp_s, a_x) from an Imu with gravity removed using its orientation: f_x + g·sin θ."""
    if float(msg.orientation_covariance[0]) == -1.0:
        raise ValueError("Imu message carries no orientation (orientation_covariance[0] == -1); "
                         "set imu_gravity_compensation to 'none'")
    stamp, f_x = _imu_raw(msg)
    return stamp, f_x + G_MPS2 * math.sin(imu_pitch_rad(msg.orientation))


def imu_vertical(msg, imu_gravity_compensation: str = "none") -> tuple[float | None, float]:
    """(stamp_s, a_z) from an Imu: the vertical acceleration, m/s², gravity removed.

    "orientation": world-vertical component of the specific force by the message's quaternion,
    minus g (ValueError when the message says it has no orientation); "none": the IMU z axis
    taken as vertical, f_z − g (see `solver.road_id.vertical_acceleration`, the one home of
    this rule). Used by the road identification (``road_class: auto``).
    """
    la = msg.linear_acceleration
    f = (float(la.x), float(la.y), float(la.z))
    stamp = stamp_seconds(msg.header)
    if imu_gravity_compensation == "orientation":
        if float(msg.orientation_covariance[0]) == -1.0:
            raise ValueError("Imu message carries no orientation (orientation_covariance[0] == "
                             "-1); set imu_gravity_compensation to 'none'")
        o = msg.orientation
        q = (float(o.x), float(o.y), float(o.z), float(o.w))
        return stamp, float(vertical_acceleration(f, q))
    return stamp, float(vertical_acceleration(f))


SPEED_TYPES: dict[str, InputType] = {
    t.name: t for t in (
        _input("nav_msgs/msg/Odometry", "twist.twist.linear.x"),
        _input("geometry_msgs/msg/TwistWithCovarianceStamped", "twist.twist.linear.x"),
        _input("geometry_msgs/msg/TwistStamped", "twist.linear.x"),
        _input("std_msgs/msg/Float32", "data", has_header=False),
        _input("std_msgs/msg/Float64", "data", has_header=False),
    )
}

ACCEL_TYPES: dict[str, InputType] = {
    t.name: t for t in (
        _input("geometry_msgs/msg/AccelWithCovarianceStamped", "accel.accel.linear.x"),
        _input("geometry_msgs/msg/AccelStamped", "accel.linear.x"),
        _IMU,
        _input("std_msgs/msg/Float32", "data", has_header=False),
        _input("std_msgs/msg/Float64", "data", has_header=False),
    )
}

_STAMP = ("header.stamp.sec", "header.stamp.nanosec")
_IMU_FIELDS = ("orientation.x", "orientation.y", "orientation.z", "orientation.w",
               "orientation_covariance[0]", "linear_acceleration.x", "linear_acceleration.y",
               "linear_acceleration.z")


def column_fields(spec: InputType) -> tuple[str, ...]:
    """The fields `extract_columns` needs decoded for `spec` (an Imu: also the orientation and
    the whole linear acceleration, for the gravity compensation and `imu_vertical`)."""
    stamp = _STAMP if spec.has_header else ()
    return stamp + (spec.value_field,) + (_IMU_FIELDS if spec.name == _IMU.name else ())


def extract_columns(spec: InputType, cols: dict, imu_gravity_compensation: str = "none"):
    """`InputType.extract` and, for an Imu, `imu_vertical` on decoded columns
    (`ride_comfort_node.messages.cdr.decode_columns` of `column_fields`), all rows at once.

    Returns ``(stamp_s, value, vertical, ok)`` (K,): stamp NaN where `extract` gives None;
    vertical None unless Imu (NaN where `imu_vertical` raises); ``ok`` false where `extract`
    raises (read those messages one by one for its error).
    """
    value = np.asarray(cols[spec.value_field], dtype=float)
    ok = np.ones(value.size, dtype=bool)
    stamp = np.full(value.size, np.nan)
    if spec.has_header:
        sec = cols["header.stamp.sec"].astype(np.int64)
        nsec = cols["header.stamp.nanosec"].astype(np.int64)
        stamp = np.where((sec == 0) & (nsec == 0), np.nan, sec + nsec * 1e-9)
    if spec.name != _IMU.name:
        return stamp, value, None, ok
    f = np.stack([cols[f"linear_acceleration.{k}"] for k in "xyz"], axis=-1).astype(float)
    q = np.stack([cols[f"orientation.{k}"] for k in "xyzw"], axis=-1).astype(float)
    has_q = cols["orientation_covariance[0]"] != -1.0
    pitch, unit = imu_pitch_rad_array(*q.T)
    if spec.gravity:
        ok = has_q & unit
        value = value + G_MPS2 * np.sin(pitch)
    vertical = np.full(value.size, np.nan)
    if imu_gravity_compensation == "orientation":
        # vertical_acceleration's own unit test (|norm - 1| < 1e-3 on the normalised sum)
        norm = np.sqrt((q * q).sum(axis=-1))
        use = has_q & (np.abs(norm - 1.0) < 1e-3)
        if use.any():
            vertical[use] = vertical_acceleration(f[use], q[use])
    else:
        vertical = vertical_acceleration(f)
    return stamp, value, vertical, ok


def speed_input(type_name: str) -> InputType:
    """The speed `InputType` for a type name (ValueError lists the supported ones)."""
    name = normalise_type(type_name)
    if name not in SPEED_TYPES:
        raise ValueError(f"speed_type must be one of {list(SPEED_TYPES)}, got {type_name!r}")
    return SPEED_TYPES[name]


def accel_input(type_name: str, imu_gravity_compensation: str = "none") -> InputType:
    """The acceleration `InputType`; for Imu with "orientation" the gravity-compensated reader."""
    name = normalise_type(type_name)
    if name not in ACCEL_TYPES:
        raise ValueError(f"accel_type must be one of {list(ACCEL_TYPES)}, got {type_name!r}")
    if imu_gravity_compensation not in IMU_GRAVITY_MODES:
        raise ValueError(f"imu_gravity_compensation must be one of {list(IMU_GRAVITY_MODES)}, "
                         f"got {imu_gravity_compensation!r}")
    if name == "sensor_msgs/msg/Imu" and imu_gravity_compensation == "orientation":
        return InputType(name, imu_accel_gravity_compensated, True, _IMU.value_field, True)
    return ACCEL_TYPES[name]
