"""The ``fleet`` benchmark case and its simulated drive logs.

``write_simulated_log`` writes one drive cycle (launches, cruising, braking, stops; seeded) as a
ROS 2 MCAP with the project's recorder (``McapSink.write_input``): geometry_msgs/TwistStamped
speed and geometry_msgs/AccelStamped acceleration with header stamps, as a vehicle interface
publishes them. ``case_fleet`` replays ``n`` such logs with ``ride-comfort fleet``'s engine on
a local cluster of 1 and of 2 workers, side by side in one run, and a direct replay of the same
logs in one process (no Dask), for the engine's overhead per log.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["case_fleet", "drive_cycle", "simulated_fleet", "write_simulated_log"]

T0_NS = 1_750_000_000_000_000_000  # an epoch-like start, ns


def drive_cycle(duration_s: float, seed: int, dt_s: float = 0.01):
    """(t_s, v_mps, a_mps2) of a random stop-and-go cycle on a fine grid, v >= 0.

    Segments: launch at 0.8-2 m/s^2 to 6-20 m/s, cruise 2-15 s, brake at 1-3 m/s^2 to rest,
    stand 1-6 s; acceleration smoothed over 0.5 s (a jerk limit), speed its integral.
    """
    rng = np.random.default_rng(seed)
    a: list[np.ndarray] = []
    n_total = int(round(duration_s / dt_s)) + 1
    n = 0
    while n < n_total:
        v_top = rng.uniform(6.0, 20.0)
        acc, dec = rng.uniform(0.8, 2.0), rng.uniform(1.0, 3.0)
        for value, dur in ((acc, v_top / acc), (0.0, rng.uniform(2.0, 15.0)),
                           (-dec, v_top / dec), (0.0, rng.uniform(1.0, 6.0))):
            k = max(1, int(round(dur / dt_s)))
            a.append(np.full(k, value))
            n += k
    acc_hist = np.concatenate(a)[:n_total]
    k = int(0.5 / dt_s)
    acc_hist = np.convolve(acc_hist, np.ones(k) / k, mode="same")
    t = np.arange(n_total) * dt_s
    v = np.maximum(np.concatenate([[0.0], np.cumsum(0.5 * (acc_hist[1:] + acc_hist[:-1]) * dt_s)]), 0.0)
    acc_hist = np.where((v > 0) | (acc_hist > 0), acc_hist, 0.0)
    return t, v, acc_hist


def write_simulated_log(path, duration_s: float = 30.0, seed: int = 0, speed_hz: float = 10.0,
                        accel_hz: float = 20.0) -> Path:
    """One simulated drive log (see the module docstring); returns its path."""
    from .messages.cdr import typestore
    from .recording.mcap_sink import McapSink

    ts = typestore()
    T = ts.types
    t, v, a = drive_cycle(duration_s, seed)
    rng = np.random.default_rng(seed + 1_000_003)

    def header(t_ns: int, frame: str):
        stamp = T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def vec(x: float):
        return T["geometry_msgs/msg/Vector3"](x=float(x), y=0.0, z=0.0)

    zero = vec(0.0)
    items = []
    for tk in np.arange(0.0, duration_s, 1.0 / speed_hz):
        vk = float(np.interp(tk, t, v)) + (rng.normal(0, 0.02) if tk > 0 else 0.0)
        t_ns = T0_NS + int(round(tk * 1e9))
        msg = T["geometry_msgs/msg/TwistStamped"](
            header=header(t_ns, "base_link"),
            twist=T["geometry_msgs/msg/Twist"](linear=vec(max(vk, 0.0)), angular=zero))
        items.append((t_ns + 1_500_000, "/vehicle/twist", "geometry_msgs/msg/TwistStamped", msg))
    for tk in np.arange(0.0, duration_s, 1.0 / accel_hz):
        ak = float(np.interp(tk, t, a)) + rng.normal(0, 0.05)
        t_ns = T0_NS + int(round(tk * 1e9))
        msg = T["geometry_msgs/msg/AccelStamped"](
            header=header(t_ns, "base_link"),
            accel=T["geometry_msgs/msg/Accel"](linear=vec(ak), angular=zero))
        items.append((t_ns + 1_000_000, "/vehicle/accel", "geometry_msgs/msg/AccelStamped", msg))
    items.sort(key=lambda x: x[0])
    with McapSink(path, {"generator": "ride_comfort_node.fleet_bench", "seed": seed,
                         "duration_s": duration_s}, psd_period_s=None) as sink:
        for log_ns, topic, msgtype, msg in items:
            sink.write_input(topic, msgtype, log_ns, msg)
    return Path(path)


def simulated_fleet(folder, n: int, duration_s: float = 30.0, seed: int = 0) -> list[Path]:
    """``n`` simulated logs ``folder/log_00000.mcap``... (seeds seed, seed+1, ...)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [write_simulated_log(folder / f"log_{k:05d}.mcap", duration_s, seed + k)
            for k in range(n)]


def _sumo_fleet(folder: Path, n: int, duration_s: float) -> list[Path] | None:
    """Logs from the SUMO co-simulation (issue 14), when its command is available."""
    try:
        from .cli import sim  # noqa: F401 - present once the SUMO work has merged
    except ImportError:
        return None
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "ride_comfort_node.cli", "sim", "sumo", "--out", str(folder),
           "--vehicles", str(n), "--duration", str(duration_s), "--seed", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    logs = sorted(folder.glob("*.mcap"))
    return logs if done.returncode == 0 and logs else None


def case_fleet(cfg, ctx: dict) -> list[dict]:
    """1000 logs (quick: 40) on a LocalCluster of 1 and 2 workers, and replayed directly."""
    from .bench.timing import entry, unavailable
    from .fleet import FleetConfig, run_fleet

    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        return [unavailable("fleet", f"Dask not installed (the fleet extra): {exc}")]
    n = 40 if cfg.quick else 1000
    duration = 60.0  # SUMO: departures over the first half, so logs of up to 60 s
    out = []
    with tempfile.TemporaryDirectory(prefix="rc-bench-fleet-") as tmp:
        tmp = Path(tmp)
        c0 = time.perf_counter()
        logs = _sumo_fleet(tmp / "sumo", n, duration)
        source = "SUMO (ride-comfort sim sumo --out)"
        if logs is None:
            logs = simulated_fleet(tmp / "logs", n, duration / 2)
            source = "simulated drive cycles (fleet_bench.write_simulated_log)"
        t_gen = time.perf_counter() - c0
        n = len(logs)  # SUMO writes no log for a trip that had not departed
        # ABBA over two halves of the logs: load drift on a shared machine cancels out
        half = [logs[: n // 2], logs[n // 2:]]
        runs: dict[int, list] = {1: [], 2: []}
        direct = _direct(half[0])  # the direct replays bracket the fleet runs, one half each
        for k, workers in enumerate((1, 2, 2, 1)):
            part = half[k % 2] if k < 2 else half[(k + 1) % 2]
            res = run_fleet(part, tmp / f"out_{k}.parquet", FleetConfig(), workers=workers)
            if res.interrupted:  # Ctrl-C / SIGTERM end the bench, not just this run
                raise KeyboardInterrupt
            runs[workers].append(res)
        direct += _direct(half[1])
        urban = _urban_replay()
    compute = {w: sum(r.elapsed_s - r.startup_s for r in rs) for w, rs in runs.items()}
    wall = {w: sum(r.elapsed_s for r in rs) for w, rs in runs.items()}
    states = {w: sum(r.states for r in rs) for w, rs in runs.items()}
    errors = sum(r.errors for rs in runs.values() for r in rs)
    speedup = compute[1] / compute[2]
    params = {"logs": n, "log_duration_s": duration, "source": source, "generate_s": t_gen,
              "states": states[1], "errors": errors,
              "note": "each worker count runs every log once (two halves, order 1-2-2-1); time "
                      "from the first task to the last row; cluster start-up excluded "
                      "(start-up s: " + ", ".join(f"{w} worker(s) {sum(r.startup_s for r in rs):.1f}"
                                                  for w, rs in runs.items()) + ")"}
    out.append(entry("fleet/1-worker", median_s=compute[1], p99_s=compute[1], n=1,
                     params=params, metrics={"states_per_s": states[1] / compute[1],
                                             "logs_per_s": n / compute[1],
                                             "wall_with_startup_s": wall[1]}))
    out.append(entry("fleet/2-workers", median_s=compute[2], p99_s=compute[2], n=1,
                     baseline="fleet/1-worker", ratio_to_baseline=compute[2] / compute[1],
                     target_ratio=1 / 1.8, meets_target=bool(speedup >= 1.8), params=params,
                     metrics={"speedup": speedup, "states_per_s": states[2] / compute[2],
                              "logs_per_s": n / compute[2], "wall_with_startup_s": wall[2]}))
    overhead = (compute[1] - direct) / n
    if urban is not None:
        ratio = overhead / urban
        out.append(entry("fleet/overhead-per-log", median_s=overhead, p99_s=overhead, n=1,
                         baseline="replay of the urban log", ratio_to_baseline=ratio,
                         target_ratio=0.05, meets_target=bool(ratio <= 0.05),
                         params={"direct_replay_of_all_logs_s": direct,
                                 "fleet_1_worker_s": compute[1], "urban_replay_s": urban,
                                 "note": "(fleet with 1 worker - the same logs replayed one "
                                         "after another in one process) / logs"}))
    return out


def _direct(logs) -> float:
    """Wall time of replaying the logs one after another in this process (one engine)."""
    from .online.engine import build_estimator
    from .online.params import NodeParams
    from .recording.replay import replay

    p = NodeParams().validate()
    c0 = time.perf_counter()
    engine = build_estimator(p)
    for log in logs:
        replay(log, params=p, engine=engine)
    return time.perf_counter() - c0


def _urban_replay() -> float | None:
    """Median wall time of a replay of the bundled urban stop-and-go log (3 runs)."""
    from .online.engine import build_estimator
    from .online.params import NodeParams
    from .recording.replay import replay

    log = Path("bags") / "urban_stop_and_go"  # relative to the working directory (the repository)
    if not log.exists():
        return None
    p = NodeParams().validate()
    engine = build_estimator(p)
    walls = []
    for _ in range(3):
        c0 = time.perf_counter()
        replay(log, params=p, engine=engine)
        walls.append(time.perf_counter() - c0)
    return float(np.median(walls)) if walls else math.nan
