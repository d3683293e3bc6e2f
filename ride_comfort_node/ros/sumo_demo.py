"""``ride-comfort demo --sim sumo``: SUMO live, the node over DDS with ``use_sim_time``, recording,
report — the co-simulation end to end, as ``demo`` does with a drive log.

Two child processes on a private ROS domain (UDPv4 only): the node (recording MCAP and Rerun)
and ``ride-comfort sim sumo --live`` publishing the ego vehicle and /clock. When the ego leaves
the network the node is stopped (SIGTERM: it finalises the recording) and the report is written.
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ride_comfort_node.ros.demo import report_recorded_run
from ride_comfort_node.ros.process import domain_for, ros_env, start_node, stop_process
from ride_comfort_node.sim.scenario import ScenarioSettings

__all__ = ["SumoDemoResult", "demo_sumo", "ODOM_TOPIC", "IMU_TOPIC"]

ODOM_TOPIC = "/odom"
IMU_TOPIC = "/imu/data"
#: the node's input queue: a loaded machine's node may fall far behind a fast-paced SUMO
NODE_QUEUE_DEPTH = 10_000


def _wait_until_quiet(recording: Path, quiet_s: float = 2.5, timeout_s: float = 120.0) -> None:
    """Wait until the node's recording has not grown for ``quiet_s`` (its sink closes a chunk
    every second while states come in), at most ``timeout_s``."""
    end = time.monotonic() + timeout_s
    last, since = -1, time.monotonic()
    while time.monotonic() < end:
        size = recording.stat().st_size if recording.exists() else 0
        if size != last:
            last, since = size, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.2)


@dataclass
class SumoDemoResult:
    """Files written and the run's figures (max a_v per seat, m/s^2, from the recording)."""

    recording: Path
    rrd: Path
    figures: list
    max_a_v: dict
    states: int
    sim_output: str


def _live_command(s: ScenarioSettings, ego, rate: float, scenario_dir: Path) -> list[str]:
    cmd = [sys.executable, "-m", "ride_comfort_node.cli", "sim", "sumo", "--live",
           "--vehicles", str(s.vehicles), "--duration", repr(s.duration_s), "--seed", str(s.seed),
           "--grid", str(s.grid_n), "--spacing", repr(s.spacing_m), "--step", repr(s.step_s),
           "--rate", repr(rate), "--wait", "30", "--odom-topic", ODOM_TOPIC,
           "--imu-topic", IMU_TOPIC, "--scenario-dir", str(scenario_dir)]
    return cmd + (["--ego", ego] if ego else [])


def demo_sumo(out_dir, settings: ScenarioSettings, *, ego: str | None = None, rate: float = 1.0,
              road_class: str = "A", method: str = "quasi-stationary",
              timeout_s: float = 900.0) -> SumoDemoResult:
    """Run SUMO live into a freshly started node recording into ``out_dir``; see module."""

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec, rrd = out / "run.mcap", out / "run.rrd"
    for f in (rec, rrd):
        f.unlink(missing_ok=True)
    params = {"speed_topic": ODOM_TOPIC, "speed_type": "nav_msgs/msg/Odometry",
              "accel_topic": IMU_TOPIC, "accel_type": "sensor_msgs/msg/Imu",
              "use_sim_time": True, "road_class": road_class, "method": method,
              "qos_reliability": "reliable", "qos_depth": NODE_QUEUE_DEPTH,
              "record_mcap": str(rec), "rerun": "save", "rerun_path": str(rrd),
              # the recording is compared with the offline replay: every state (ros.demo)
              "newest_state_only": False}
    domain = domain_for(int(time.time()) % 97)
    node = start_node(domain, params, log_path=str(out / "node.log"))
    try:
        live = subprocess.run(_live_command(settings, ego, rate, out / "scenario"),
                              env=ros_env(domain), capture_output=True, text=True, timeout=timeout_s)
        (out / "sim.log").write_text(live.stdout + live.stderr)
        if live.returncode != 0:
            raise RuntimeError(f"sim sumo --live failed: {(live.stderr or live.stdout).strip()}")
        _wait_until_quiet(rec)  # a node that fell behind works through its queue
    finally:
        code = stop_process(node)  # SIGTERM: the node finalises its recording
    figures, max_a_v, states = report_recorded_run(code, rec, out)
    return SumoDemoResult(rec, rrd, figures, max_a_v, states, live.stdout)
