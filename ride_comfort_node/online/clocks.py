"""Do the speed and the acceleration inputs run on the same clock? (ROS-free.)

Each sample's lag ``receive time - its time`` (s) is tracked per input. On one clock both
lags are transport delays (ms); when one input is timed by its header stamps from another
clock (a log's 2024 stamps played beside a speed timed on receipt in 2026, a simulator's time
beside wall time) the two lags differ by the clock offset. `ClockCheck` estimates that offset
(the difference of the median lags over the last ``window`` samples of each input) and, beyond
``tolerance_s``, reports the inputs as mixed and maps the acceleration onto the speed's clock
(its times shifted by the offset), so the fusion sees acceleration samples at the right speed
samples instead of discarding all of them as older than ``accel_timeout_s``.

The speed is the reference: its lags are recorded only for samples the input policy accepted
(within ``stamp_tolerance_s`` of the node's clock, `ride_comfort_node.online.policy`), so a
stray speed stamp never moves it. The acceleration's lags are recorded for every sample (a
second clock must be seen before its samples can be accepted); the policy then judges the
mapped times against the node's clock. A single far-stamped acceleration sample does not move
the median; a majority of the last ``window`` acceleration samples on another clock is a second
clock, reported as mixed clocks and mapped.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from statistics import median

import numpy as np

__all__ = ["ClockCheck", "accel_times"]


@dataclass
class ClockCheck:
    """Offset between the clocks of the speed and acceleration inputs (see module).

    Parameters
    ----------
    tolerance_s : offsets up to this are transport delay, not a second clock, s (> 0).
    window : samples per input in the medians (>= 1).
    min_samples : samples of each input needed before an offset is estimated (>= 1).
    """

    tolerance_s: float = 0.5
    window: int = 50
    min_samples: int = 5
    _lags: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.tolerance_s > 0:
            raise ValueError(f"tolerance_s={self.tolerance_s}: must be > 0 s")
        if self.window < 1 or not 1 <= self.min_samples <= self.window:
            raise ValueError(f"window={self.window}, min_samples={self.min_samples}: need "
                             "1 <= min_samples <= window")
        self.reset()

    def reset(self) -> None:
        """Forget the lags (a time reset)."""
        self._lags = {"speed": deque(maxlen=self.window), "accel": deque(maxlen=self.window)}

    def observe(self, stream: str, t_s: float, now_s: float) -> None:
        """Record a sample of `stream` ("speed"/"accel") timed `t_s`, received at `now_s`
        (a non-finite lag, an invalid stamp, is not recorded)."""
        lag = now_s - t_s
        if math.isfinite(lag):
            self._lags[stream].append(lag)

    def offset_s(self) -> float | None:
        """Acceleration lag minus speed lag (s): how far the acceleration's clock is behind
        the speed's; None until both inputs have ``min_samples`` samples."""
        sp, ac = self._lags["speed"], self._lags["accel"]
        if len(sp) < self.min_samples or len(ac) < self.min_samples:
            return None
        return median(ac) - median(sp)

    def mixed(self) -> bool:
        """True when the offset exceeds ``tolerance_s``."""
        off = self.offset_s()
        return off is not None and abs(off) > self.tolerance_s

    def accel_time(self, t_s: float) -> float:
        """An acceleration time mapped onto the speed's clock (unchanged unless mixed)."""
        return t_s + self.offset_s() if self.mixed() else t_s


def accel_times(check: ClockCheck, is_speed, t_s, now_s, observed=None) -> np.ndarray:
    """The batch form of `ClockCheck.observe` + `ClockCheck.accel_time` over a whole stream in
    receive order, from a fresh check with the settings of `check`: the sample times (K,), s,
    acceleration samples mapped onto the speed's clock as the pipeline maps them one by one.
    `observed` (K,) bool: the speed samples the pipeline records (those the policy accepted;
    default all); every acceleration sample is recorded.

    A median lies within its window, so no offset can exceed the largest difference between
    any acceleration lag and any speed lag: when that is within ``tolerance_s`` no time moves.
    Otherwise the samples go through a fresh check one by one.
    """
    sp = np.asarray(is_speed, dtype=bool)
    obs = np.ones(sp.shape, dtype=bool) if observed is None else np.asarray(observed, dtype=bool)
    t = np.array(t_s, dtype=float)
    lag = np.asarray(now_s, dtype=float) - t
    if not (sp & obs).any() or sp.all():
        return t
    ls, la = lag[sp & obs], lag[~sp]
    bound = max(abs(la.max() - ls.min()), abs(la.min() - ls.max()))
    if bound <= check.tolerance_s:  # False for NaN: then one by one
        return t
    fresh = dataclasses.replace(check)
    for k in range(t.size):
        if sp[k] and not obs[k]:
            continue
        stream = "speed" if sp[k] else "accel"
        fresh.observe(stream, float(t[k]), float(now_s[k]))
        if not sp[k]:
            t[k] = fresh.accel_time(float(t[k]))
    return t
