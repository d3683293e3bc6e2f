"""What one state costs the estimator, against the input period (ROS-free).

A run-time parameter change must not make the node slower than its input: ``n_frequencies =
100000`` costs ~0.3 s per state, so the node would evaluate a few states per second of a 100 Hz
input (and, before the newest-state queue of `ride_comfort_node.online.pipeline`, build a
backlog). The node therefore checks every engine change against a budget:

* the budget is the period of the inputs that make states (the speed rate, plus the
  acceleration rate with ``fusion_trigger: any``, measured over the last 5 s), or
  `IDLE_BUDGET_S` (0.1 s) while no input arrives;
* a change is refused, with the figures in the reason, when its per-state cost is above the
  budget and above the running estimator's own cost (a change that costs no more than what
  runs now is never refused, whatever the input rate);
* the cost is estimated before the new estimator is built, from the running one's measured
  cost scaled by the grid size (`CostModel.estimate_s`: the per-state work is linear in the
  number of spatial frequencies; with a fixed overhead the scaled figure is an upper bound
  when the grid grows), so a heavy grid is refused in milliseconds without allocating it; a
  change that passes is built and its cost measured (`CostModel.measure`: a few states timed
  on the new estimator, which is then reset), and refused if the measured cost is above
  `MEASURE_MARGIN` (2) times the budget and the running cost (a new table or method, whose
  cost the scaling cannot know; the margin absorbs the timing noise of a few states measured
  beside a busy estimator thread, so that a change of the road class is not refused by chance).

The running estimator's cost is measured the same way when it is built (start-up, table
change) and shown in diagnostics (``cost_ms_per_state``). Start-up parameters are not refused
(they are the user's explicit choice; diagnostics then report the node falling behind).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from statistics import median

__all__ = ["IDLE_BUDGET_S", "MEASURE_MARGIN", "CostModel", "check_cost", "check_grid",
           "check_measured", "state_budget_s"]

#: budget per state (s) while no input arrives: the latency the node aims at under overload
IDLE_BUDGET_S = 0.1
#: a measured cost is refused only beyond this factor of the budget and of the running cost
MEASURE_MARGIN = 2.0


@dataclass(frozen=True)
class CostModel:
    """Measured per-state cost `s_per_state` (s) of an estimator on `n_frequencies` points."""

    s_per_state: float
    n_frequencies: int

    @classmethod
    def measure(cls, estimator, n_frequencies: int, period_s: float = 0.01, states: int = 5,
                clock: Callable[[], float] = time.perf_counter) -> CostModel:
        """Time `states` updates of `estimator` at 20 m/s (or half the speed its table allows),
        `period_s` apart (after one untimed start), take the median, and reset the estimator
        (its history is not kept)."""
        v = min(20.0, 0.5 * float(getattr(estimator, "max_speed_mps", 40.0)))
        estimator.reset()
        try:
            estimator.update(0.0, v, 0.0)
            times = []
            for k in range(1, states + 1):
                t0 = clock()
                estimator.update(k * period_s, v, 0.0)
                times.append(clock() - t0)
        finally:
            estimator.reset()
        return cls(float(median(times)), int(n_frequencies))

    def estimate_s(self, n_frequencies: int) -> float:
        """Per-state cost (s) of the same estimator on `n_frequencies` points (linear scaling)."""
        return self.s_per_state * n_frequencies / self.n_frequencies


def state_budget_s(speed_rate_hz: float, accel_rate_hz: float, trigger: str) -> float:
    """Time available per state (s): the period of the state-making inputs, else the idle
    budget (see the module)."""
    rate = speed_rate_hz + (accel_rate_hz if trigger == "any" else 0.0)
    return 1.0 / rate if rate > 0 and math.isfinite(rate) else IDLE_BUDGET_S


def check_grid(model: CostModel, n_frequencies: int, budget_s: float) -> None:
    """Before building: raise ValueError when `n_frequencies` points would cost more than the
    budget (and more than the running estimator), with the largest grid that fits."""
    est = model.estimate_s(n_frequencies)
    n_max = int(budget_s / model.s_per_state * model.n_frequencies) if model.s_per_state > 0 else 0
    check_cost(est, budget_s, model.s_per_state,
               f"n_frequencies={n_frequencies} (estimated from {model.s_per_state * 1e3:.3g} ms "
               f"per state at {model.n_frequencies}; about {n_max} fit)")


def check_measured(measured: CostModel, budget_s: float, running: CostModel, what: str) -> None:
    """After building: raise ValueError when the measured cost exceeds `MEASURE_MARGIN` times
    both the budget and the running estimator's cost."""
    check_cost(measured.s_per_state, budget_s, running.s_per_state, f"{what}: measured",
               MEASURE_MARGIN)


def check_cost(cost_s: float, budget_s: float, running_s: float, what: str,
               factor: float = 1.0) -> None:
    """Raise ValueError naming `what` when `cost_s` (s per state) exceeds `factor` times both
    the budget and the running estimator's cost `running_s` (see the module)."""
    if cost_s <= factor * budget_s or cost_s <= factor * running_s:
        return
    times = "" if factor == 1.0 else f"{factor:g} times "
    raise ValueError(
        f"{what}: {cost_s * 1e3:.3g} ms per state exceeds {times}the input period "
        f"{budget_s * 1e3:.3g} ms (the running estimator: {running_s * 1e3:.3g} ms); "
        "the node would fall behind its input")
