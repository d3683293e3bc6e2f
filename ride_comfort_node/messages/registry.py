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
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from solver.road_id import vertical_acceleration

__all__ = [
    "ACCEL_TYPES",
    "FLOAT_TYPES",
    "G_MPS2",
    "IMU_GRAVITY_MODES",
    "SPEED_TYPES",
    "InputType",
    "accel_input",
    "imu_accel_gravity_compensated",
    "imu_vertical",
    "imu_pitch_rad",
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
    """A supported input message type: its ROS name and how to read ``(stamp_s, value)``."""

    name: str  # "pkg/msg/Name"
    extract: Callable[[Any], tuple[float | None, float]]
    has_header: bool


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
    """Header stamp in seconds, or None when the stamp is zero (unset by the driver)."""
    sec, nsec = int(header.stamp.sec), int(header.stamp.nanosec)
    if sec == 0 and nsec == 0:
        return None
    return sec + nsec * 1e-9


def sample_time(stamp_s: float | None, receive_s: float, use_header_stamp: bool = True) -> float:
    """The time a sample is processed at: its stamp, or its receive time (no or zero stamp, or
    ``use_header_stamp`` false), s."""
    return stamp_s if (stamp_s is not None and use_header_stamp) else receive_s


def _data(msg) -> tuple[float | None, float]:
    return None, float(msg.data)


def _twist_stamped(msg) -> tuple[float | None, float]:
    return stamp_seconds(msg.header), float(msg.twist.linear.x)


def _twist_cov_stamped(msg) -> tuple[float | None, float]:
    return stamp_seconds(msg.header), float(msg.twist.twist.linear.x)


def _accel_stamped(msg) -> tuple[float | None, float]:
    return stamp_seconds(msg.header), float(msg.accel.linear.x)


def _accel_cov_stamped(msg) -> tuple[float | None, float]:
    return stamp_seconds(msg.header), float(msg.accel.accel.linear.x)


def _imu_raw(msg) -> tuple[float | None, float]:
    return stamp_seconds(msg.header), float(msg.linear_acceleration.x)


def imu_pitch_rad(orientation) -> float:
    """Pitch θ (rad, about y, positive nose down) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(orientation.x), float(orientation.y), float(orientation.z),
                  float(orientation.w))
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise ValueError(f"Imu orientation must be a unit quaternion, got norm {norm}")
    s = 2.0 * (w * y - z * x) / (norm * norm)
    return math.asin(max(-1.0, min(1.0, s)))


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
        InputType("nav_msgs/msg/Odometry", _twist_cov_stamped, True),
        InputType("geometry_msgs/msg/TwistWithCovarianceStamped", _twist_cov_stamped, True),
        InputType("geometry_msgs/msg/TwistStamped", _twist_stamped, True),
        InputType("std_msgs/msg/Float32", _data, False),
        InputType("std_msgs/msg/Float64", _data, False),
    )
}

ACCEL_TYPES: dict[str, InputType] = {
    t.name: t for t in (
        InputType("geometry_msgs/msg/AccelWithCovarianceStamped", _accel_cov_stamped, True),
        InputType("geometry_msgs/msg/AccelStamped", _accel_stamped, True),
        InputType("sensor_msgs/msg/Imu", _imu_raw, True),
        InputType("std_msgs/msg/Float32", _data, False),
        InputType("std_msgs/msg/Float64", _data, False),
    )
}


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
        return InputType(name, imu_accel_gravity_compensated, True)
    return ACCEL_TYPES[name]
