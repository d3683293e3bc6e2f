"""Cost of the online road identification (solver.road_id) per state and per IMU sample,
measured side by side with the evolutionary estimator on the same table."""

from __future__ import annotations

import numpy as np

from ride_comfort_node.bench.config import BenchConfig
from ride_comfort_node.bench.tables import seven_dof_table
from ride_comfort_node.bench.timing import describe_error, entry, stats, time_calls, unavailable
from solver import table as table_mod
from solver.estimator import Estimator, EstimatorConfig
from solver.road import Road
from solver.road_id import RoadIdConfig, RoadIdentifier

__all__ = ["case_road_id"]


def _tables(ctx: dict):
    out = [("7dof", seven_dof_table())]
    try:
        out.append(("full-vehicle", table_mod.load(table_mod.default_table_path())))
    except (OSError, ValueError, KeyError) as exc:
        ctx.setdefault("notes", []).append(f"bundled table not loaded: {exc}")
    return out


def _feeder(call, t, v):
    """A callable passing the next state (t, v, a = 0.5 m/s²) to `call` on each call."""
    it = iter(range(t.size))

    def one():
        i = next(it)
        call(t[i], v[i], 0.5)

    return one


def case_road_id(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """``road_id/<table>/state``: one ``on_state`` (the unit-roughness evolutionary prediction
    of the IMU output, band-passed, plus the window bookkeeping) at 50 Hz states, next to
    ``Estimator.update`` (evolutionary, same grid) as the baseline; ``road_id/imu_sample``: one
    ``on_imu`` (the digital band-pass and the window) at 100 Hz."""
    out = []
    road = Road.from_class("B")
    n = cfg.n_states
    dt = 0.02
    t = dt * np.arange(1, n + 6)
    v = 12.0 + 0.5 * t
    for name, table in _tables(ctx):
        key = f"road_id/{name}/state"
        if not cfg.wants(key):
            continue
        try:
            rid = RoadIdentifier(table, road, config=RoadIdConfig(n_frequencies=256))
            est = Estimator(table, road, EstimatorConfig(method="evolutionary", n_frequencies=256))
            base = stats(time_calls(_feeder(est.update, t, v), n, warmup=5))
            st = stats(time_calls(_feeder(rid.on_state, t, v), n, warmup=5))
            out.append(entry(
                key, **st, baseline="Estimator.update, evolutionary, same table and grid",
                baseline_median_s=base["median_s"],
                ratio_to_baseline=st["median_s"] / base["median_s"],
                params={"imu_output": rid.imu_output, "n_frequencies": 256,
                        "poles_incl_band_pass": rid.predictor.n_poles,
                        "state_interval_s": dt, "band_hz": list(rid.band_hz),
                        "estimator_outputs": list(est.output_names)},
                metrics={"states_per_s": 1.0 / st["median_s"]}))
        except Exception as exc:  # noqa: BLE001 - reported, the suite goes on
            out.append(unavailable(key, describe_error(exc), "error"))
    key = "road_id/imu_sample"
    if cfg.wants(key):
        try:
            table = seven_dof_table()
            rid = RoadIdentifier(table, road)
            ti = 0.01 * np.arange(1, 20 * n + 100)
            rng = np.random.default_rng(0)
            ai = rng.normal(0.0, 0.3, ti.size)
            for k in range(50):  # design the filter (first 16 samples) before timing
                rid.on_imu(ti[k], ai[k])
            it = iter(range(50, ti.size))

            def one_i():
                i = next(it)
                rid.on_imu(ti[i], ai[i])

            st = stats(time_calls(one_i, 10 * n, warmup=5))
            out.append(entry(key, **st, params={"imu_rate_hz": 100.0},
                             metrics={"samples_per_s": 1.0 / st["median_s"]}))
        except Exception as exc:  # noqa: BLE001
            out.append(unavailable(key, describe_error(exc), "error"))
    return out
