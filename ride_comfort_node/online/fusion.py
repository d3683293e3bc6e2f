"""Fusion of the speed and acceleration inputs (ROS-free): a scalar Kalman filter on the speed.

`SpeedAccelFilter` is a scalar Kalman filter on the speed v with the measured acceleration as
the known input: between speed samples the speed is propagated as ``v += a·dt`` (acceleration
held from its last sample, zero-order hold), with variance ``P = P_post + (σ_a·τ)^2`` τ after the
last correction; a speed sample z then corrects it with gain ``K = P / (P + σ_v^2)``. Without a
fresh acceleration (none received, or older than ``accel_timeout_s``) nothing is propagated and
K = 1: the output is the measured speed itself. With ``σ_v = 0`` every speed sample is taken as
exact. Propagated speeds are floored at 0 m/s: a braking vehicle stops, it does not reverse.

The rule is written once, as scalar step functions on a state vector (`fuse_speed`,
`fuse_accel`; NaN stands for "none"): `SpeedAccelFilter` runs them interpreted, one sample at
a time (the node), and `fuse_stream` runs the same functions compiled with numba over a whole
stream of samples (the replay's batch form; plain Python without numba).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SpeedAccelFilter", "forget_accel", "fresh_accel", "fuse_accel", "fuse_speed",
           "fuse_stream", "new_state", "reset_state"]

try:  # numba compiles the same step functions for the batch form; without it they run as is
    from numba import njit as _njit
    from numba.extending import register_jitable as _both
except ImportError:
    _njit = None

    def _both(fn):
        return fn


# fields of the state vector (NaN: none)
_T, _V, _TC, _VAR, _DR, _A, _TA = range(7)
_NONE = math.nan


def new_state() -> list[float]:
    """A filter state with no speed and no acceleration yet (see `fuse_speed`)."""
    return [_NONE, _NONE, _NONE, math.inf, 0.0, _NONE, _NONE]


@_both
def reset_state(s) -> None:
    """Forget the speed and the acceleration of state ``s`` (in place)."""
    s[_T] = _NONE
    s[_V] = _NONE
    s[_TC] = _NONE
    s[_A] = _NONE
    s[_TA] = _NONE
    s[_VAR] = math.inf
    s[_DR] = 0.0


@_both
def forget_accel(s) -> None:
    """Drop the held acceleration of state ``s``; the speed stays."""
    s[_A] = _NONE
    s[_TA] = _NONE


@_both
def fresh_accel(s, t_s: float, timeout_s: float) -> float:
    """The held acceleration if at most ``timeout_s`` old at ``t_s``, else NaN."""
    if math.isnan(s[_A]) or math.isnan(s[_TA]):
        return _NONE
    if t_s - s[_TA] > timeout_s:
        return _NONE
    return s[_A]


@_both
def _propagate(s, t_s: float, timeout_s: float) -> None:
    if math.isnan(s[_T]) or math.isnan(s[_V]) or t_s <= s[_T]:
        return
    a = fresh_accel(s, s[_T], timeout_s)
    if not math.isnan(a):
        # the held acceleration is valid up to timeout_s after its stamp
        t_valid = min(t_s, s[_TA] + timeout_s)
        s[_V] = max(0.0, s[_V] + a * (t_valid - s[_T]))
    if math.isnan(a) or math.isnan(fresh_accel(s, t_s, timeout_s)):
        s[_DR] = 1.0  # no model of the speed in between: trust the next sample
    s[_T] = t_s


@_both
def fuse_speed(s, t_s: float, v_mps: float, speed_noise_mps: float, accel_noise_mps2: float,
               timeout_s: float) -> None:
    """Fuse a speed sample into state ``s`` (in place); the state is then at ``s[0]`` with
    speed ``s[1]`` and acceleration ``fresh_accel(s, s[0], timeout_s)``."""
    _propagate(s, t_s, timeout_s)
    r = speed_noise_mps**2
    if math.isnan(s[_V]) or s[_DR] != 0.0 or r == 0.0:
        s[_V] = v_mps
        s[_VAR] = r
    else:
        tau = t_s - s[_TC]
        var = s[_VAR] + (accel_noise_mps2 * tau) ** 2
        gain = var / (var + r)
        s[_V] = max(0.0, s[_V] + gain * (v_mps - s[_V]))
        s[_VAR] = (1.0 - gain) * var
    s[_T] = t_s if math.isnan(s[_T]) else max(t_s, s[_T])
    s[_TC] = s[_T]
    s[_DR] = 0.0


@_both
def fuse_accel(s, t_s: float, a_mps2: float, timeout_s: float) -> bool:
    """Take an acceleration sample into state ``s`` (in place); True when it gives a state
    (``s[0]``, speed ``s[1]``, the held acceleration ``s[5]``): there is a speed and the sample
    is after the filter's time."""
    newer = not math.isnan(s[_T]) and t_s > s[_T]
    if newer:
        _propagate(s, t_s, timeout_s)
    if math.isnan(s[_TA]) or t_s >= s[_TA]:
        s[_A] = a_mps2
        s[_TA] = t_s
    return newer and not math.isnan(s[_V])


def _fuse_stream(is_speed, t_s, value, reset, forget, speed_noise_mps, accel_noise_mps2,
                 timeout_s, st, sv, sa, made):
    s = np.empty(7)
    reset_state(s)
    for k in range(t_s.size):
        if reset[k]:
            reset_state(s)
        if forget[k]:
            forget_accel(s)
        if is_speed[k]:
            fuse_speed(s, t_s[k], value[k], speed_noise_mps, accel_noise_mps2, timeout_s)
            a = fresh_accel(s, s[_T], timeout_s)
            made[k] = True
        else:
            made[k] = fuse_accel(s, t_s[k], value[k], timeout_s)
            a = s[_A]
        st[k] = s[_T]
        sv[k] = s[_V]
        sa[k] = a


_fuse_stream_run = _fuse_stream if _njit is None else _njit(cache=True, nogil=True)(_fuse_stream)


def fuse_stream(is_speed, t_s, value, reset, forget, speed_noise_mps: float,
                accel_noise_mps2: float, accel_timeout_s: float):
    """The filter over a whole stream of accepted samples in receive order, from no state.

    is_speed (K,) bool (else an acceleration sample), t_s (K,) s, value (K,) m/s or m/s^2;
    reset (K,): `SpeedAccelFilter.reset` before the sample; forget (K,):
    `SpeedAccelFilter.forget_accel` before it. Returns ``(made, t_s, v_mps, a_mps2)`` (K,):
    whether the sample gave a state (a speed sample always does; an acceleration sample as
    `SpeedAccelFilter.on_accel`) and that state, acceleration NaN where none.
    """
    n = len(t_s)
    st, sv, sa = np.empty(n), np.empty(n), np.empty(n)
    made = np.zeros(n, dtype=np.bool_)
    _fuse_stream_run(np.ascontiguousarray(is_speed, dtype=np.bool_),
                     np.ascontiguousarray(t_s, dtype=float), np.ascontiguousarray(value, dtype=float),
                     np.ascontiguousarray(reset, dtype=np.bool_),
                     np.ascontiguousarray(forget, dtype=np.bool_), float(speed_noise_mps),
                     float(accel_noise_mps2), float(accel_timeout_s), st, sv, sa, made)
    return made, st, sv, sa


def _opt(x: float) -> float | None:
    return None if math.isnan(x) else x


def _state_field(index: int, doc: str) -> property:
    """A read-only property: the filter state's field ``index``, None while it has none."""
    def get(self) -> float | None:
        return _opt(self._s[index])
    return property(get, doc=doc)


@dataclass
class SpeedAccelFilter:
    """Scalar Kalman filter: speed samples corrected, acceleration samples propagate (see module).

    Times must be non-decreasing per input (the caller's policy ensures it); an acceleration
    sample older than the filter's time only updates the held acceleration.

    Error model: the acceleration error is treated as a bias of standard deviation σ_a held
    between speed samples, so the predicted variance τ after the last correction is
    ``P = P_post + (σ_a·τ)^2`` whatever the acceleration sample rate. With speed samples
    every T the gain settles at ``K = P/(P + σ_v^2)``, ``P = (q + sqrt(q^2 + 4 q σ_v^2))/2``,
    ``q = (σ_a T)^2``.

    Parameters
    ----------
    speed_noise_mps : float
        σ_v >= 0, m/s.
    accel_noise_mps2 : float
        σ_a > 0, m/s².
    accel_timeout_s : float
        An acceleration sample older than this (s) is not used.
    """

    speed_noise_mps: float = 0.05
    accel_noise_mps2: float = 0.5
    accel_timeout_s: float = 0.2

    def __post_init__(self) -> None:
        self._s = new_state()

    def reset(self) -> None:
        """Forget the state (no speed yet, no acceleration)."""
        reset_state(self._s)

    def forget_accel(self) -> None:
        """Drop the held acceleration (its stream had a gap or a reset); the speed stays."""
        forget_accel(self._s)

    t_s = _state_field(_T, "Time of the estimate, s (None before the first speed).")
    v_mps = _state_field(_V, "The speed estimate, m/s.")
    a_mps2 = _state_field(_A, "The held acceleration, m/s^2.")
    t_a_s = _state_field(_TA, "Stamp of the held acceleration, s.")

    @property
    def dead_reckoned(self) -> bool:
        """True when propagated without a fresh acceleration."""
        return self._s[_DR] != 0.0

    def configure(self, speed_noise_mps: float, accel_noise_mps2: float,
                  accel_timeout_s: float) -> None:
        """New noise levels and timeout (a run-time parameter change); the state is kept."""
        self.speed_noise_mps, self.accel_noise_mps2 = speed_noise_mps, accel_noise_mps2
        self.accel_timeout_s = accel_timeout_s

    def fresh_accel(self, t_s: float) -> float | None:
        """The held acceleration if it is at most `accel_timeout_s` old at `t_s`, else None."""
        return _opt(fresh_accel(self._s, t_s, self.accel_timeout_s))

    def on_speed(self, t_s: float, v_mps: float) -> tuple[float, float, float | None]:
        """Fuse a speed sample; returns the state ``(t_s, v_mps, a_mps2 or None)`` at `t_s`."""
        s = self._s
        fuse_speed(s, float(t_s), float(v_mps), self.speed_noise_mps, self.accel_noise_mps2,
                   self.accel_timeout_s)
        return s[_T], s[_V], self.fresh_accel(s[_T])

    def on_accel(self, t_s: float, a_mps2: float) -> tuple[float, float, float | None] | None:
        """Take an acceleration sample; returns the propagated state at `t_s`, or None when
        there is no speed yet or the sample is not after the filter's time."""
        s = self._s
        if not fuse_accel(s, float(t_s), float(a_mps2), self.accel_timeout_s):
            return None
        return s[_T], s[_V], s[_A]
