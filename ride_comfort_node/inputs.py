"""Input message types and the speed/acceleration fusion (ROS-free).

Message types
-------------
`SPEED_TYPES` and `ACCEL_TYPES` map a ROS type name (``pkg/msg/Name``; ``pkg/Name`` is also
accepted, see `normalise_type`) to an `InputType` whose ``extract(msg)`` returns
``(stamp_s or None, value)``: the header stamp in seconds when the type has a header and the
stamp is not zero (drivers that leave it zero get receive time instead), and the longitudinal
speed (m/s) or acceleration (m/s^2) along the vehicle's x axis:

=====================================  ==========================  ======
type                                   value                       stamp
=====================================  ==========================  ======
std_msgs/msg/Float32, Float64          ``data``                    none
geometry_msgs/msg/TwistStamped         ``twist.linear.x``          header
geometry_msgs/msg/TwistWithCovarianceStamped  ``twist.twist.linear.x``  header
nav_msgs/msg/Odometry                  ``twist.twist.linear.x``    header
geometry_msgs/msg/AccelStamped         ``accel.linear.x``          header
geometry_msgs/msg/AccelWithCovarianceStamped  ``accel.accel.linear.x``  header
sensor_msgs/msg/Imu                    ``linear_acceleration.x``   header
=====================================  ==========================  ======

The extractors only read attributes, so they work on any object of that shape (tests use plain
namespaces). The message classes themselves are imported lazily by `message_class`.

IMU gravity handling
--------------------
An accelerometer measures specific force, which includes gravity (REP 145). On a grade or
with body pitch θ (ROS convention: rotation about y, positive nose *down*), the x reading is
``f_x = a_x - g·sin θ``. ``imu_gravity_compensation="none"`` uses ``f_x`` as is (right for a
level road or an IMU driver that already removes gravity; otherwise a bias of g·sin θ, 0.17
m/s^2 per degree); ``"orientation"`` adds back ``g·sin θ`` with θ from the message's
orientation quaternion, and raises ValueError when the message says it carries no orientation
(``orientation_covariance[0] == -1``) or the quaternion is not unit length.

Fusion
------
`SpeedAccelFilter` is a scalar Kalman filter on the speed v with the measured acceleration as
the known input: between speed samples the speed is propagated as ``v += a·dt`` (acceleration
held from its last sample, zero-order hold), with variance ``P = P_post + (σ_a·τ)^2`` τ after the
last correction; a speed sample z then corrects it with gain ``K = P / (P + σ_v^2)``. Without a fresh acceleration
(none received, or older than ``accel_timeout_s``) nothing is propagated and K = 1: the
output is the measured speed itself. With ``σ_v = 0`` every speed sample is taken as exact.
Propagated speeds are floored at 0 m/s: a braking vehicle stops, it does not reverse.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

G_MPS2 = 9.80665  # standard gravity
IMU_GRAVITY_MODES = ("none", "orientation")


@dataclass(frozen=True)
class InputType:
    """A supported input message type: its ROS name and how to read (stamp_s, value)."""

    name: str  # "pkg/msg/Name"
    extract: Callable[[Any], tuple[float | None, float]]
    has_header: bool


def normalise_type(name: str) -> str:
    """``"std_msgs/Float64"`` or ``"std_msgs/msg/Float64"`` -> ``"std_msgs/msg/Float64"``."""
    parts = str(name).strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    return "/".join(parts)


def message_class(type_name: str):
    """Import and return the ROS message class for ``pkg/msg/Name``."""
    pkg, _, cls = normalise_type(type_name).split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


def stamp_seconds(header) -> float | None:
    """Header stamp in seconds, or None when the stamp is zero (unset by the driver)."""
    sec, nsec = int(header.stamp.sec), int(header.stamp.nanosec)
    if sec == 0 and nsec == 0:
        return None
    return sec + nsec * 1e-9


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


SPEED_TYPES: dict[str, InputType] = {
    t.name: t for t in (
        InputType("std_msgs/msg/Float32", _data, False),
        InputType("std_msgs/msg/Float64", _data, False),
        InputType("geometry_msgs/msg/TwistStamped", _twist_stamped, True),
        InputType("geometry_msgs/msg/TwistWithCovarianceStamped", _twist_cov_stamped, True),
        InputType("nav_msgs/msg/Odometry", _twist_cov_stamped, True),
    )
}

ACCEL_TYPES: dict[str, InputType] = {
    t.name: t for t in (
        InputType("std_msgs/msg/Float32", _data, False),
        InputType("std_msgs/msg/Float64", _data, False),
        InputType("geometry_msgs/msg/AccelStamped", _accel_stamped, True),
        InputType("geometry_msgs/msg/AccelWithCovarianceStamped", _accel_cov_stamped, True),
        InputType("sensor_msgs/msg/Imu", _imu_raw, True),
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


@dataclass
class SpeedAccelFilter:
    """Scalar Kalman filter: speed samples corrected, acceleration samples propagate (see module).

    Parameters: ``speed_noise_mps`` σ_v (>= 0), ``accel_noise_mps2`` σ_a (> 0),
    ``accel_timeout_s``: an acceleration sample older than this is not used.
    Times must be non-decreasing per input (the caller's policy ensures it); an acceleration
    sample older than the filter's time only updates the held acceleration.

    Error model: the acceleration error is treated as a bias of standard deviation σ_a held
    between speed samples, so the predicted variance τ after the last correction is
    ``P = P_post + (σ_a·τ)^2`` whatever the acceleration sample rate. With speed samples
    every T the gain settles at ``K = P/(P + σ_v^2)``, ``P = (q + sqrt(q^2 + 4 q σ_v^2))/2``,
    ``q = (σ_a T)^2``.
    """

    speed_noise_mps: float = 0.05
    accel_noise_mps2: float = 0.5
    accel_timeout_s: float = 0.2

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the state (no speed yet, no acceleration)."""
        self.t_s: float | None = None  # time of the estimate
        self.v_mps: float | None = None
        self.t_corr_s: float | None = None  # time of the last speed correction
        self.var_post_m2ps2 = math.inf  # variance after that correction
        self.dead_reckoned = False  # True when propagated without a fresh acceleration
        self.a_mps2: float | None = None  # held acceleration
        self.t_a_s: float | None = None  # its stamp

    def fresh_accel(self, t_s: float) -> float | None:
        """The held acceleration if it is at most `accel_timeout_s` old at `t_s`, else None."""
        if self.a_mps2 is None or self.t_a_s is None:
            return None
        if t_s - self.t_a_s > self.accel_timeout_s:
            return None
        return self.a_mps2

    def _propagate(self, t_s: float) -> None:
        if self.t_s is None or self.v_mps is None or t_s <= self.t_s:
            return
        a = self.fresh_accel(self.t_s)
        if a is not None:
            # the held acceleration is valid up to accel_timeout_s after its stamp
            t_valid = min(t_s, self.t_a_s + self.accel_timeout_s)
            self.v_mps = max(0.0, self.v_mps + a * (t_valid - self.t_s))
        if a is None or self.fresh_accel(t_s) is None:
            self.dead_reckoned = True  # no model of the speed in between: trust the next sample
        self.t_s = t_s

    def on_speed(self, t_s: float, v_mps: float) -> tuple[float, float, float | None]:
        """Fuse a speed sample; returns the state ``(t_s, v_mps, a_mps2 or None)`` at `t_s`."""
        self._propagate(t_s)
        r = self.speed_noise_mps**2
        if self.v_mps is None or self.dead_reckoned or r == 0.0:
            self.v_mps, self.var_post_m2ps2 = float(v_mps), r
        else:
            tau = t_s - self.t_corr_s
            var = self.var_post_m2ps2 + (self.accel_noise_mps2 * tau) ** 2
            gain = var / (var + r)
            self.v_mps = max(0.0, self.v_mps + gain * (float(v_mps) - self.v_mps))
            self.var_post_m2ps2 = (1.0 - gain) * var
        self.t_s = t_s if self.t_s is None else max(t_s, self.t_s)
        self.t_corr_s, self.dead_reckoned = self.t_s, False
        return self.t_s, self.v_mps, self.fresh_accel(self.t_s)

    def on_accel(self, t_s: float, a_mps2: float) -> tuple[float, float, float | None] | None:
        """Take an acceleration sample; returns the propagated state at `t_s`, or None when
        there is no speed yet or the sample is not after the filter's time."""
        newer = self.t_s is not None and t_s > self.t_s
        if newer:
            self._propagate(t_s)
        if self.t_a_s is None or t_s >= self.t_a_s:
            self.a_mps2, self.t_a_s = float(a_mps2), t_s
        if self.v_mps is None or not newer:
            return None
        return self.t_s, self.v_mps, self.a_mps2
