"""Input validation policy of the node (ROS-free): reject or repair, and count.

Each incoming sample goes through `InputPolicy.check_speed` / `check_accel`, which returns a
`Decision`: ``action`` is ``"accept"``, ``"repair"`` (use ``value`` instead of the raw
value), ``"reset"`` (accept, but restart the estimator first) or ``"reject"``; ``reason``
names the rule. Every decision other than a plain accept increments ``counters[reason]``.

Rules, in order (per topic; times in s, speeds m/s, accelerations m/s^2):

=====================  ===========================================  ==================
reason                 condition                                    action
=====================  ===========================================  ==================
non_finite             stamp or value NaN/inf                       reject
negative_speed         v < -negative_speed_tolerance_mps            reject (reversing is
                                                                    out of scope of the
                                                                    spatial method)
negative_speed_repaired  -tolerance <= v < 0 (sensor noise at rest)  repair to 0
implausible_speed      v > max_speed_mps                            reject
implausible_accel      abs(a) > max_accel_mps2                      reject
time_reset             stamp < previous - backwards_reset_s         reset (bag loop,
                                                                    simulator restart)
time_backwards         previous - backwards_reset_s <= stamp < prev reject
duplicate_stamp        stamp == previous stamp                      reject
large_gap              stamp - previous > max_gap_s                 reset (the history
                                                                    in between is
                                                                    unknown)
burst                  stamp - last processed < min_interval_s      reject (decimation;
                                                                    only when > 0)
=====================  ===========================================  ==================

The burst rule is applied by the caller to processed states (`InputPolicy.check_burst`),
since a state may come from either input. A rejected sample does not move the topic's
"previous stamp"; a reset or accepted one does.

`decide_stream` is the batch form (the replay): the decisions on a whole stream at once, the
same as `check_speed` / `check_accel` sample by sample.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ACCEPT", "REJECT", "REPAIR", "RESET", "Decision", "InputPolicy", "PolicyConfig",
           "decide_stream"]


@dataclass(frozen=True)
class Decision:
    """Outcome of a policy check: action, the (possibly repaired) value and the rule's name."""

    action: str  # "accept" | "repair" | "reset" | "reject"
    value: float
    reason: str = ""

    @property
    def ok(self) -> bool:
        """True when the sample is to be used (accept, repair or reset)."""
        return self.action != "reject"


@dataclass
class PolicyConfig:
    """Thresholds of the policy (see the module table); defaults match `NodeParams`."""

    max_speed_mps: float = 100.0
    max_accel_mps2: float = 30.0
    negative_speed_tolerance_mps: float = 0.05
    max_gap_s: float = 1.0
    backwards_reset_s: float = 1.0
    min_interval_s: float = 0.0


@dataclass
class InputPolicy:
    """Stateful checker for the speed and acceleration streams; counts every non-accept."""

    config: PolicyConfig = field(default_factory=PolicyConfig)

    def __post_init__(self) -> None:
        self.counters: Counter[str] = Counter()
        self._last: dict[str, float] = {}
        self._last_processed_s: float | None = None

    def reset(self) -> None:
        """Forget the previous stamps (counters are kept)."""
        self._last.clear()
        self._last_processed_s = None

    def _time(self, stream: str, t_s: float) -> str | None:
        """Check `t_s` against the stream's previous stamp: None (ok) or a reason."""
        prev = self._last.get(stream)
        if prev is None:
            return None
        if t_s == prev:
            return "duplicate_stamp"
        if t_s < prev - self.config.backwards_reset_s:
            return "time_reset"
        if t_s < prev:
            return "time_backwards"
        if t_s - prev > self.config.max_gap_s:
            return "large_gap"
        return None

    def _decide(self, stream: str, t_s: float, value: float, value_rule) -> Decision:
        if not (math.isfinite(t_s) and math.isfinite(value)):
            return self._count(Decision("reject", value, "non_finite"))
        bad = value_rule(value)
        if bad is not None and bad.action == "reject":
            return self._count(bad)
        why = self._time(stream, t_s)
        if why in ("duplicate_stamp", "time_backwards"):
            return self._count(Decision("reject", value, why))
        self._last[stream] = t_s
        if why in ("time_reset", "large_gap"):
            self._count(Decision("reset", value, why))
            if bad is not None:  # a repair as well: count it, and report the reset
                self._count(bad)
                return Decision("reset", bad.value, why)
            return Decision("reset", value, why)
        if bad is not None:
            return self._count(bad)
        return Decision("accept", value)

    def _speed_rule(self, v: float) -> Decision | None:
        c = self.config
        if v < -c.negative_speed_tolerance_mps:
            return Decision("reject", v, "negative_speed")
        if v < 0.0:
            return Decision("repair", 0.0, "negative_speed_repaired")
        if v > c.max_speed_mps:
            return Decision("reject", v, "implausible_speed")
        return None

    def _accel_rule(self, a: float) -> Decision | None:
        if abs(a) > self.config.max_accel_mps2:
            return Decision("reject", a, "implausible_accel")
        return None

    def check_speed(self, t_s: float, v_mps: float) -> Decision:
        """Decide on a speed sample (stamp `t_s` s, speed `v_mps` m/s)."""
        return self._decide("speed", float(t_s), float(v_mps), self._speed_rule)

    def check_accel(self, t_s: float, a_mps2: float) -> Decision:
        """Decide on an acceleration sample (stamp `t_s` s, `a_mps2` m/s^2)."""
        return self._decide("accel", float(t_s), float(a_mps2), self._accel_rule)

    def check_burst(self, t_s: float) -> bool:
        """True if a state at `t_s` may be processed (records it); False counts a "burst"."""
        last = self._last_processed_s
        gap = self.config.min_interval_s
        if last is not None and gap > 0.0 and t_s - last < gap:
            self.counters["burst"] += 1
            return False
        self._last_processed_s = t_s
        return True

    def _count(self, d: Decision) -> Decision:
        self.counters[d.reason] += 1
        return d


#: action codes of `decide_stream`
REJECT, ACCEPT, REPAIR, RESET = 0, 1, 2, 3
_CODES = {"reject": REJECT, "accept": ACCEPT, "repair": REPAIR, "reset": RESET}


def decide_stream(config: PolicyConfig, stream: str, t_s, x) -> tuple[np.ndarray, np.ndarray,
                                                                       Counter]:
    """The decisions of a fresh `InputPolicy` on a whole stream ("speed" or "accel"): stamps
    `t_s` (K,) s and values `x` (K,) in arrival order, as K calls of `check_speed` /
    `check_accel` give them. Returns ``(action, value, counters)``: action (K,) codes
    `REJECT` / `ACCEPT` / `REPAIR` / `RESET`, the (possibly repaired) values, and the counts.

    Vectorised when the stamps left after the value rules strictly increase (then no sample
    is a duplicate or goes back, and resets are the large gaps); otherwise every sample goes
    through the per-sample rule.
    """
    t, v = np.asarray(t_s, dtype=float), np.asarray(x, dtype=float)
    c = config
    finite = np.isfinite(t) & np.isfinite(v)
    with np.errstate(invalid="ignore"):
        if stream == "speed":
            neg = finite & (v < -c.negative_speed_tolerance_mps)
            repaired = finite & ~neg & (v < 0.0)
            rejects = {"negative_speed": neg, "implausible_speed": finite & (v > c.max_speed_mps)}
        else:
            repaired = np.zeros(v.shape, dtype=bool)
            rejects = {"implausible_accel": finite & (np.abs(v) > c.max_accel_mps2)}
    kept = finite.copy()
    for mask in rejects.values():
        kept &= ~mask
    idx = np.flatnonzero(kept)
    step = np.diff(t[idx])
    if not np.all(step > 0.0):
        return _decide_each(config, stream, t, v)
    gap = np.zeros(v.shape, dtype=bool)
    gap[idx[1:]] = step > c.max_gap_s
    action = np.full(v.shape, REJECT, dtype=np.int8)
    action[kept] = ACCEPT
    action[kept & repaired] = REPAIR
    action[gap] = RESET
    counts = {"non_finite": int((~finite).sum()), "large_gap": int(gap.sum()),
              "negative_speed_repaired": int((kept & repaired).sum()),
              **{why: int(m.sum()) for why, m in rejects.items()}}
    return action, np.where(kept & repaired, 0.0, v), Counter({k: n for k, n in counts.items()
                                                                if n})


def _decide_each(config: PolicyConfig, stream: str, t, v):
    """`decide_stream` sample by sample through the per-sample rule."""
    policy = InputPolicy(config)
    check = policy.check_speed if stream == "speed" else policy.check_accel
    action = np.empty(v.shape, dtype=np.int8)
    value = np.empty(v.shape)
    for k, (tk, vk) in enumerate(zip(t.tolist(), v.tolist())):
        d = check(tk, vk)
        action[k], value[k] = _CODES[d.action], d.value
    return action, value, policy.counters
