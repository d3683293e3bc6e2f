"""Fusion of the speed and acceleration inputs (ROS-free): a scalar Kalman filter on the speed.

`SpeedAccelFilter` is a scalar Kalman filter on the speed v with the measured acceleration as
the known input: between speed samples the speed is propagated as ``v += a·dt`` (acceleration
held from its last sample, zero-order hold), with variance ``P = P_post + (σ_a·τ)^2`` τ after the
last correction; a speed sample z then corrects it with gain ``K = P / (P + σ_v^2)``. Without a
fresh acceleration (none received, or older than ``accel_timeout_s``) nothing is propagated and
K = 1: the output is the measured speed itself. With ``σ_v = 0`` every speed sample is taken as
exact. Propagated speeds are floored at 0 m/s: a braking vehicle stops, it does not reverse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["SpeedAccelFilter"]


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

    def forget_accel(self) -> None:
        """Drop the held acceleration (its stream had a gap or a reset); the speed stays."""
        self.a_mps2 = self.t_a_s = None

    def configure(self, speed_noise_mps: float, accel_noise_mps2: float,
                  accel_timeout_s: float) -> None:
        """New noise levels and timeout (a run-time parameter change); the state is kept."""
        self.speed_noise_mps, self.accel_noise_mps2 = speed_noise_mps, accel_noise_mps2
        self.accel_timeout_s = accel_timeout_s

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
