"""Latency of the node over real DDS: input published -> processed state received.

`measure_latency(rate_hz, duration_s)` starts the node in a child process (its own ROS domain),
publishes ``geometry_msgs/TwistStamped`` speeds at `rate_hz` from a thread of this process
with the header stamp set to the wall-clock publish time, and receives the node's ``~/state``
(published right after the a_w topics of the same state, carrying the input stamp). Latency
of a state = receive wall time - stamp; both ends are on this machine's clock. A published
stamp that never comes back is a drop.

The node runs in a child process started by `ride_comfort_node.ros.process`.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from ride_comfort_node.messages import topics
from ride_comfort_node.ros.node import make_executor
from ride_comfort_node.ros.process import domain_for, start_node, stop_process, wait_until

__all__ = ["LatencyResult", "measure_latency"]


@dataclass
class LatencyResult:
    """Latency figures (s) and the drop fraction of one run."""

    rate_hz: float
    duration_s: float
    published: int
    received: int
    p50_s: float
    p99_s: float
    max_s: float
    drop_fraction: float
    settings: dict

    def summary(self) -> str:
        return (f"{self.rate_hz:g} Hz x {self.duration_s:g} s: published {self.published}, "
                f"received {self.received}, drop {self.drop_fraction:.4%}, latency p50 "
                f"{self.p50_s * 1e3:.3f} ms, p99 {self.p99_s * 1e3:.3f} ms, max "
                f"{self.max_s * 1e3:.3f} ms ({self.settings})")


def measure_latency(rate_hz: float, duration_s: float, *, method: str = "evolutionary",
                    table_path: str = "", qos_reliability: str = "best_effort",
                    domain_id: int | None = None, discovery_timeout_s: float = 20.0,
                    drain_s: float = 1.0, log_path: str | None = None) -> LatencyResult:
    """Publish speeds at `rate_hz` for `duration_s` to a node in a child process; see module.

    Input QoS of the node follows `qos_reliability` (our publisher matches it); the node's
    outputs are reliable. Raises RuntimeError if discovery does not complete.
    """
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    domain_id = domain_for(17) if domain_id is None else domain_id
    depth = max(10, int(rate_hz))
    settings = {"method": method, "qos": qos_reliability, "table": table_path or "default",
                "domain": domain_id}
    node_proc = start_node(domain_id, {
        "speed_topic": "/bench/speed", "speed_type": "geometry_msgs/msg/TwistStamped",
        "method": method, "table_path": table_path, "qos_reliability": qos_reliability,
        "qos_depth": depth, "output_qos_depth": depth, "psd_rate_hz": 1.0,
    }, log_path=log_path)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = rclpy.create_node("latency_probe", context=ctx)
        rel = (ReliabilityPolicy.RELIABLE if qos_reliability == "reliable"
               else ReliabilityPolicy.BEST_EFFORT)
        pub = node.create_publisher(TwistStamped, "/bench/speed", QoSProfile(depth=depth,
                                                                              reliability=rel))
        received: dict[int, float] = {}

        def on_state(msg) -> None:
            received[round(msg.data[0] * 1e6)] = time.time()  # float64 s: 0.24 us resolution

        node.create_subscription(Float64MultiArray, topics.state_topic(), on_state,
                                 QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE))
        node_diag: dict[str, str] = {}

        def on_diag(arr) -> None:  # keep the node's own timing figures for the report
            for st in arr.status:
                if st.name == "ride_comfort: estimator":
                    node_diag.update({kv.key: kv.value for kv in st.values
                                      if kv.key.startswith(("proc_ms", "lag_ms", "util"))})

        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, on_diag, 10)
        ex = make_executor(ctx)
        ex.add_node(node)
        ok = wait_until(lambda: pub.get_subscription_count() > 0
                        and node.count_publishers(topics.state_topic()) > 0,
                        discovery_timeout_s, spin=lambda s: ex.spin_once(timeout_sec=s))
        if not ok:
            raise RuntimeError("discovery with the node did not complete "
                               f"(node exit code {node_proc.poll()})")
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:  # let the subscriptions settle
            ex.spin_once(timeout_sec=0.05)
        sent: list[int] = []

        def publisher() -> None:
            period = 1.0 / rate_hz
            t0 = time.monotonic()
            n = round(rate_hz * duration_s)
            for k in range(n):
                target = t0 + k * period
                while (d := target - time.monotonic()) > 0:
                    time.sleep(min(d, 0.0005) if d < 0.002 else d - 0.001)
                msg = TwistStamped()
                ns = time.time_ns() // 1000 * 1000  # whole microseconds, see on_state
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
                msg.twist.linear.x = 20.0 + 5.0 * math.sin(0.5 * k * period)
                pub.publish(msg)
                sent.append(ns)

        th = threading.Thread(target=publisher, daemon=True)
        th.start()
        while th.is_alive():
            ex.spin_once(timeout_sec=0.01)
        t_end = time.monotonic() + drain_s
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
        lat = sorted(received[ns // 1000] - ns * 1e-9 for ns in sent if ns // 1000 in received)
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        stop_process(node_proc)

    def pct(q: float) -> float:
        if not lat:
            return math.nan
        k = (len(lat) - 1) * q
        lo = math.floor(k)
        hi = min(lo + 1, len(lat) - 1)
        return lat[lo] + (lat[hi] - lat[lo]) * (k - lo)

    n_sent = len(sent)
    settings["node"] = node_diag
    return LatencyResult(rate_hz, duration_s, n_sent, len(lat), pct(0.5), pct(0.99),
                         lat[-1] if lat else math.nan,
                         1.0 - len(lat) / n_sent if n_sent else math.nan, settings)


if __name__ == "__main__":  # python -m ride_comfort_node.ros.latency RATE_HZ DURATION_S [method]
    r = measure_latency(float(sys.argv[1]), float(sys.argv[2]),
                        method=sys.argv[3] if len(sys.argv) > 3 else "evolutionary")
    print(r.summary())
