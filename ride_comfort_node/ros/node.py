"""The rclpy node: a thin adapter around `ride_comfort_node.online.pipeline.Pipeline`.

Topics (``~`` is the node's namespace/name, default ``/ride_comfort``; seat names from the table):

============================  ==============================  =====================================
topic                         type                            content
============================  ==============================  =====================================
``speed_topic`` (in)          by ``speed_type``               longitudinal speed, m/s
``accel_topic`` (in, opt.)    by ``accel_type``               longitudinal acceleration, m/s^2
``~/<seat>/a_w/x|y|z``        std_msgs/Float64                ISO 2631-1 weighted RMS, m/s^2, one
                                                              per processed state (axes the table
                                                              has for that seat)
``~/<seat>/a_w/total``        std_msgs/Float64                point vibration total value a_v
``~/<seat>/psd``              std_msgs/Float64MultiArray      weighted spatial PSD (m/s^2)^2/(c/m),
                                                              dims ("axis", 3: x, y, z; NaN row
                                                              when the seat has no such axis),
                                                              ("n", N); at ``psd_rate_hz``
``~/spatial_frequency``       std_msgs/Float64MultiArray      the grid n, cycles/m, dim ("n", N);
                                                              transient local
``~/state``                   std_msgs/Float64MultiArray      the processed state, dim ("field", 4):
                                                              t_s, v_mps, a_mps2 (NaN if none),
                                                              estimator time s; after the a_w
``/diagnostics``              diagnostic_msgs/DiagnosticArray see `ride_comfort_node.online.diagnostics`
============================  ==============================  =====================================

Time: the header stamp when the type has one and it is non-zero (``use_header_stamp``), else
the receive time on the node clock (ROS time: ``use_sim_time`` + ``/clock`` work). Speed and
acceleration must be timed by the same clock: with one stamped and one unstamped type, set
``use_header_stamp`` false unless the stamps come from the node's clock source.
Start-up: invalid parameters -> exit code 2 with the reason. A missing or corrupt table file
at start-up does not stop the node: it runs, drops every state (``dropped.no_estimator``),
reports ERROR in diagnostics with the reason, and recovers when ``table_path`` is set to a
readable file. Run-time parameter changes are validated as a whole (`NodeParams.validate`);
a change of an engine parameter builds the new estimator inside the validation, so a missing
or corrupt table (or an unknown output) is rejected with its reason and the running estimator
stays. Topic/type/QoS parameters are read-only.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from ride_comfort_node.messages import topics
from ride_comfort_node.messages.registry import (
    accel_input,
    message_class,
    normalise_type,
    sample_time,
    speed_input,
)
from ride_comfort_node.online import diagnostics as diag
from ride_comfort_node.online.engine import build_estimator
from ride_comfort_node.online.params import ESTIMATOR_KEYS, READ_ONLY, NodeParams, defaults
from ride_comfort_node.online.pipeline import Pipeline
from ride_comfort_node.recording import sinks as recording
from solver.seats import AXES

try:  # the C++ EventsExecutor is in newer rclpy only
    from rclpy.experimental import EventsExecutor
except ImportError:  # pragma: no cover - depends on the rclpy build
    EventsExecutor = None

__all__ = ["RideComfortNode", "diagnostics_msg", "main", "make_executor", "multiarray"]

#: the node's own topics are relative to its name ("~" = /ride_comfort by default)
_PREFIX = "~"


def multiarray(data, dims: list[tuple[str, int]]) -> Float64MultiArray:
    """Float64MultiArray with a row-major layout: dims = [(label, size), ...]."""
    msg = Float64MultiArray()
    stride = 1
    strides = []
    for _, size in reversed(dims):
        stride *= size
        strides.append(stride)
    msg.layout.dim = [MultiArrayDimension(label=lab, size=size, stride=s)
                      for (lab, size), s in zip(dims, reversed(strides))]
    msg.data = [float(x) for x in data]
    return msg


def diagnostics_msg(statuses: list[diag.Status], stamp) -> DiagnosticArray:
    """A ``diagnostic_msgs/DiagnosticArray`` with `statuses`, header stamp `stamp` (a Time msg)."""
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    for s in statuses:
        arr.status.append(DiagnosticStatus(
            level=bytes([s.level]), name=s.name, message=s.message, hardware_id=diag.HARDWARE_ID,
            values=[KeyValue(key=k, value=v) for k, v in s.values.items()],
        ))
    return arr


class RideComfortNode(Node):
    """Subscribes to speed (and acceleration), publishes comfort metrics; see module docstring."""

    def __init__(self, **kwargs):
        super().__init__(topics.NODE_NAME, **kwargs)
        self._names = frozenset(defaults())
        for name, value in defaults().items():
            desc = ParameterDescriptor(read_only=name in READ_ONLY)
            if name == "outputs":  # [] would be typed as a byte array; [""] means "all seats"
                value = value or [""]
            self.declare_parameter(name, value, desc)
        self.params = NodeParams(**{k: self.get_parameter(k).value for k in defaults()}).validate()
        p = self.params
        self._speed_in = speed_input(p.speed_type)
        self._accel_in = accel_input(p.accel_type, p.imu_gravity_compensation) if p.accel_topic else None
        self.pipeline = Pipeline.from_params(p)
        self.diag = diag.DiagnosticsBuilder()
        self.engine, self.engine_error, self.last_metrics, self._psd_sent = None, "", None, None
        self._pubs: dict[str, object] = {}
        self._seat_pubs: dict[str, tuple] = {}
        out_qos = QoSProfile(depth=p.output_qos_depth, reliability=ReliabilityPolicy.RELIABLE)
        self._out_qos = out_qos
        self._grid_pub = self.create_publisher(
            Float64MultiArray, topics.spatial_frequency_topic(_PREFIX), QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._state_pub = self.create_publisher(Float64MultiArray, topics.state_topic(_PREFIX),
                                                out_qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, 10)
        self._load_engine()
        self._mcap, self._rerun = self._open_recording()
        in_qos = (QoSProfile(depth=p.qos_depth, reliability=ReliabilityPolicy.RELIABLE)
                  if p.qos_reliability == "reliable" else
                  QoSProfile(depth=p.qos_depth, reliability=qos_profile_sensor_data.reliability,
                             history=qos_profile_sensor_data.history))
        self.create_subscription(message_class(p.speed_type), p.speed_topic, self._on_speed, in_qos)
        if self._accel_in is not None:
            self.create_subscription(message_class(p.accel_type), p.accel_topic, self._on_accel, in_qos)
        self._timers = []
        self._pending, self._pending_engine = self.params, None
        self._make_timers()
        self.add_on_set_parameters_callback(self._validate_params)
        self.add_post_set_parameters_callback(self._apply_params)

    # --- engine and publishers --------------------------------------------------------------
    def _load_engine(self, engine=None) -> None:
        try:
            self.engine = engine if engine is not None else build_estimator(self.params)
            self.engine_error = ""
        except Exception as exc:  # noqa: BLE001 - any table failure must leave the node running
            self.engine, self.engine_error = None, f"no estimator: {type(exc).__name__}: {exc}"
            self.get_logger().error(self.engine_error)
        self.pipeline.set_estimator(self.engine.estimator if self.engine else None)
        self.last_metrics = None
        if self.engine is None:
            return
        est = self.engine.estimator
        # seat -> ({axis: publisher}, total publisher, psd publisher), resolved once: the
        # per-state path only looks them up
        self._seat_pubs = {}
        for seat in est.seats:
            axes = {k: self._pub(topics.a_w_topic(seat, k, _PREFIX), Float64) for k in AXES}
            self._seat_pubs[seat] = (axes, self._pub(topics.a_w_topic(seat, "total", _PREFIX), Float64),
                                     self._pub(topics.psd_topic(seat, _PREFIX), Float64MultiArray))
        n = est.n_cycles_per_m
        self._grid_pub.publish(multiarray(n, [("n", len(n))]))

    def _open_recording(self):
        """The MCAP and Rerun sinks asked for by the parameters (None when off or impossible:
        a recording that cannot be opened is an error in the log, not a reason to stop)."""
        p, e = self.params, self.engine
        if not (p.record_mcap or p.rerun):
            return None, None
        if e is None:
            self.get_logger().error("recording needs an estimator (no table loaded): off")
            return None, None
        self._rec_layout = (e.estimator.output_names, e.estimator.n_cycles_per_m.size)
        inputs = {"speed_topic": self.resolve_topic_name(p.speed_topic), "speed_type": p.speed_type,
                  "accel_topic": self.resolve_topic_name(p.accel_topic) if p.accel_topic else "",
                  "accel_type": p.accel_type if p.accel_topic else ""}
        sinks = []
        for enabled, make in ((p.record_mcap, lambda: recording.mcap_sink(p.record_mcap, p, e, inputs)),
                              (p.rerun, lambda: recording.rerun_sink(p.rerun, e, p.rerun_path or None,
                                                                     p.rerun_url or None))):
            sink = None
            if enabled:
                try:
                    sink = make()
                except Exception as exc:  # noqa: BLE001 - the node keeps running without it
                    self.get_logger().error(f"recording off: {type(exc).__name__}: {exc}")
            sinks.append(sink)
        return tuple(sinks)

    def close_recording(self) -> None:
        """Finalise the recordings (called at shutdown)."""
        for sink in (self._mcap, self._rerun):
            if sink is not None:
                sink.close()
        self._mcap = self._rerun = None

    def _record_input(self, topic: str, msgtype: str, msg) -> None:
        if self._mcap is None:
            return
        try:
            self._mcap.write_input(self.resolve_topic_name(topic), msgtype,
                                   self.get_clock().now().nanoseconds, msg)
        except Exception as exc:  # noqa: BLE001 - a recording problem never stops the node
            self.pipeline.count_record_error()
            self.get_logger().error(f"recording input failed: {exc}", throttle_duration_sec=5.0)

    def _pub(self, topic: str, msg_type):
        if topic not in self._pubs:
            self._pubs[topic] = self.create_publisher(msg_type, topic, self._out_qos)
        return self._pubs[topic]

    def _make_timers(self) -> None:
        for t in self._timers:
            self.destroy_timer(t)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timers = [self.create_timer(1.0 / self.params.diagnostics_rate_hz,
                                          self._publish_diagnostics, clock=steady)]
        if self.params.psd_rate_hz > 0:
            self._timers.append(self.create_timer(1.0 / self.params.psd_rate_hz,
                                                  self._publish_psd, clock=steady))

    # --- parameters ---------------------------------------------------------------------------
    def _validate_params(self, changes) -> SetParametersResult:
        self._pending_engine = None
        try:
            ours = {c.name: c.value for c in changes if c.name in self._names}  # not use_sim_time
            self._pending = self.params.replace(ours)
            if set(ours) & ESTIMATOR_KEYS:
                # build the new engine now, so that a bad table or output name is rejected
                # with its reason and the running engine stays in place
                self._pending_engine = build_estimator(self._pending)
        except Exception as exc:  # noqa: BLE001 - any failure is a rejection with its reason
            return SetParametersResult(successful=False, reason=f"{type(exc).__name__}: {exc}")
        return SetParametersResult(successful=True)

    def _apply_params(self, changes) -> None:
        old, self.params = self.params, self._pending
        self.pipeline.configure(self.params)
        if self._pending_engine is not None:
            self._load_engine(self._pending_engine)
        if (old.psd_rate_hz, old.diagnostics_rate_hz) != (self.params.psd_rate_hz,
                                                         self.params.diagnostics_rate_hz):
            self._make_timers()

    # --- inputs ---------------------------------------------------------------------------------
    def _sample(self, stream: str, spec, msg):
        """(t_s, value, now_s) of a message decoded by the registry, or None (counted)."""
        now = self.get_clock().now().nanoseconds * 1e-9
        try:
            stamp, value = spec.extract(msg)
        except (ValueError, AttributeError, TypeError):
            self.pipeline.count_unreadable(stream)
            return None
        return sample_time(stamp, now, self.params.use_header_stamp), value, now

    def _on_speed(self, msg) -> None:
        self._record_input(self.params.speed_topic, self._speed_in.name, msg)
        got = self._sample("speed", self._speed_in, msg)
        if got is not None:
            self._publish_metrics(self.pipeline.on_speed(*got))

    def _on_accel(self, msg) -> None:
        self._record_input(self.params.accel_topic, self._accel_in.name, msg)
        got = self._sample("accel", self._accel_in, msg)
        if got is not None:
            self._publish_metrics(self.pipeline.on_accel(*got))

    # --- outputs --------------------------------------------------------------------------------
    def _publish_metrics(self, m) -> None:
        if m is None:
            return
        self.last_metrics = m
        msg = Float64()
        for seat, axes in m.a_w.items():
            pubs, total, _ = self._seat_pubs[seat]
            for axis, value in axes.items():
                msg.data = float(value)
                pubs[axis].publish(msg)
            msg.data = float(m.a_v[seat])
            total.publish(msg)
        proc = self.pipeline.stats.proc_s[-1] if self.pipeline.stats.proc_s else math.nan
        a = math.nan if m.a_mps2 is None else m.a_mps2
        self._state_pub.publish(multiarray([m.t_s, m.v_mps, a, proc], [("field", 4)]))
        if self._mcap is not None or self._rerun is not None:
            self._record_metrics(m)

    def _record_metrics(self, m) -> None:
        est = self.engine.estimator
        if (est.output_names, est.n_cycles_per_m.size) != self._rec_layout:
            m = dataclasses.replace(m, psd=None)  # the engine changed: the PSD layout recorded no longer fits
        try:
            if self._mcap is not None:
                self._mcap.write_metrics(m, stamp_ns=self.get_clock().now().nanoseconds)
            if self._rerun is not None:
                self._rerun.log_metrics(m, est.n_cycles_per_m)
        except Exception as exc:  # noqa: BLE001 - a recording problem never stops the node
            self.pipeline.count_record_error()
            self.get_logger().error(f"recording failed: {exc}", throttle_duration_sec=5.0)

    def _publish_psd(self) -> None:
        m = self.last_metrics
        if m is None or m is self._psd_sent or self.engine is None or m.psd is None:
            return
        self._psd_sent = m
        n = m.psd.shape[1]
        for seat, rows in self.engine.seat_rows.items():
            data = []
            for axis in AXES:
                data.extend(m.psd[rows[axis]] if axis in rows else [math.nan] * n)
            self._seat_pubs[seat][2].publish(multiarray(data, [("axis", len(AXES)), ("n", n)]))

    def _wrong_types(self) -> list[str]:
        out = []
        for topic, spec in ((self.params.speed_topic, self._speed_in),
                            (self.params.accel_topic, self._accel_in)):
            if spec is None:
                continue
            name = self.resolve_topic_name(topic)
            for info in self.get_publishers_info_by_topic(name):
                if normalise_type(info.topic_type) != spec.name:
                    out.append(f"{name}: {info.topic_type} from {info.node_namespace.rstrip('/')}/"
                               f"{info.node_name} (expected {spec.name})")
        return out

    def _publish_diagnostics(self) -> None:
        p, e = self.params, self.engine
        snap = diag.Snapshot(
            now_s=self.get_clock().now().nanoseconds * 1e-9, pipeline=self.pipeline,
            speed_topic=self.resolve_topic_name(p.speed_topic), speed_type=self._speed_in.name,
            accel_topic=self.resolve_topic_name(p.accel_topic) if p.accel_topic else "",
            accel_type=self._accel_in.name if self._accel_in else "",
            stale_timeout_s=p.stale_timeout_s, max_lag_s=p.max_lag_s, engine_error=self.engine_error,
            table_source=e.table_source if e else "", provenance=e.provenance if e else {},
            method=p.method, n_frequencies=p.n_frequencies, seats=e.estimator.seats if e else (),
            last_metrics=self.last_metrics, wrong_types=self._wrong_types())
        self._diag_pub.publish(diagnostics_msg(self.diag.build(snap),
                                               self.get_clock().now().to_msg()))


def make_executor(context):
    """The C++ EventsExecutor when this rclpy has it (several times less overhead per message
    than the Python SingleThreadedExecutor; needed for 1 kHz input), else SingleThreadedExecutor."""
    if EventsExecutor is None:
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def main(args: list[str] | None = None) -> int:
    """Run the node until Ctrl-C/SIGTERM; `args` are rclpy arguments (``--ros-args ...``)."""
    context = rclpy.Context()
    # rclpy installs its SIGINT/SIGTERM handlers only for the default context unless asked
    rclpy.init(args=["ride-comfort-node", *(args or [])], context=context,
               signal_handler_options=SignalHandlerOptions.ALL)
    try:
        node = RideComfortNode(context=context)
    except (ValueError, ParameterException) as exc:  # invalid start-up parameters
        print(f"ride-comfort node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown(context=context)
        return 2
    executor = make_executor(context)
    executor.add_node(node)
    try:
        # spin_once in a loop: the signal handler shuts the context down, which ends the loop
        while context.ok():
            executor.spin_once(timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close_recording()  # a normal stop always finalises the recording
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


def console_main() -> None:
    """The ``ride_comfort_node`` executable (``ros2 run ride_comfort_node ride_comfort_node``,
    the launch files): the process arguments go to rclpy."""
    sys.exit(main(sys.argv[1:]))


if __name__ == "__main__":
    console_main()
