"""Offline replay of a drive log through the node's processing chain, as fast as possible (no ROS).

The samples of the speed and acceleration topics are fed in receive (log-time) order to a
`ride_comfort_node.online.pipeline.Pipeline` built from ``NodeParams`` by the constructor the
node uses (`Pipeline.from_params`: input policy, speed/acceleration fusion, estimator), each
decoded by the message registry as the node decodes it (IMU gravity compensation included) and
timed by its header stamp (or its receive time when the type has none), so a replay gives the
numbers the node would have published. Optional sinks: an output MCAP (inputs as received + metrics + PSD) and a Rerun
recording.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import queue
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ride_comfort_node.messages.registry import sample_time
from ride_comfort_node.online.engine import build_estimator
from ride_comfort_node.online.params import NodeParams
from ride_comfort_node.online.pipeline import Pipeline
from ride_comfort_node.recording import sinks as recording
from ride_comfort_node.recording.drivelog import DriveLog, read_drive_log
from solver.comfort import comfort_label, vdv_from_sigma
from solver.estimator import Metrics
from solver.road_id import RoadEstimate

__all__ = ["ReplayResult", "SeatSummary", "format_summary", "replay", "road_summary", "summarise"]


@dataclass
class SeatSummary:
    """Per-seat figures over the replay (m/s^2, VDV in m/s^1.75)."""

    max_a_w: dict[str, float]  # axis -> max weighted RMS over time
    max_a_v: float  # max point vibration total value
    t_max_a_v_s: float  # time of it, s since the first state
    a_v_eq: float  # energy-averaged a_v: sqrt(mean over time of a_v^2)
    vdv: dict[str, float]  # axis -> Gaussian-expected VDV from the sigma history
    label_max: str  # comfort reaction at max a_v
    label_eq: str  # comfort reaction at a_v_eq


@dataclass
class ReplayResult:
    """Time histories of the replayed states and the run's figures."""

    log: DriveLog
    t_s: np.ndarray  # state times (stamps), s
    v_mps: np.ndarray
    a_mps2: np.ndarray  # NaN where the state had no acceleration
    a_w: dict[str, dict[str, np.ndarray]]  # seat -> axis -> (T,)
    a_v: dict[str, np.ndarray]
    summary: dict[str, SeatSummary]
    stats: dict = field(default_factory=dict)  # pipeline counts (received, processed, dropped)
    elapsed_s: float = math.nan  # wall time of the replay loop and sink finalisation
    duration_s: float = math.nan  # span of the log's input stamps
    road: dict | None = None  # road_class auto: per-state histories (see `road_history`)

    @property
    def speedup(self) -> float:
        """Log duration / wall time of the replay loop (x real time)."""
        return self.duration_s / self.elapsed_s if self.elapsed_s > 0 else math.inf

    def to_dict(self) -> dict:
        """JSON-friendly summary (no time histories)."""
        return {
            "log": str(self.log.path),
            "speed_topic": self.log.speed.topic,
            "accel_topic": self.log.accel.topic if self.log.accel is not None else None,
            "states": int(self.t_s.size),
            "duration_s": self.duration_s,
            "elapsed_s": self.elapsed_s,
            "speedup": self.speedup,
            "stats": self.stats,
            "problems": list(self.log.report.problems),
            "seats": {s: vars(v) for s, v in self.summary.items()},
            **({"road": road_summary(self.road)} if self.road is not None else {}),
        }


def road_summary(road: dict) -> dict:
    """JSON keys of the identified road: the final estimate (``identified_class``,
    ``gd_n0_m3``, ``interval`` [lo, hi] m^3 or None, ``level``, ``dof``, ``status``), the IMU
    output and band, and the per-state history (t_s, gd_n0_m3, interval lo/hi, class)."""
    lo, hi = road["lo_m3"], road["hi_m3"]
    last = len(road["t_s"]) - 1
    final = None if last < 0 or not math.isfinite(lo[last]) else [float(lo[last]), float(hi[last])]
    return {
        "identified_class": road["class"][last] if last >= 0 else None,
        "gd_n0_m3": float(road["gd_n0_m3"][last]) if last >= 0 else None,
        "interval": final, "level": road["level"],
        "dof": float(road["dof"][last]) if last >= 0 else None,
        "status": road["status"][last] if last >= 0 else None,
        "imu_output": road["imu_output"], "band_hz": list(road["band_hz"]),
        "history": {"t_s": np.asarray(road["t_s"]).tolist(),
                    "gd_n0_m3": np.asarray(road["gd_n0_m3"]).tolist(),
                    "interval_lo_m3": [None if not math.isfinite(x) else x for x in lo],
                    "interval_hi_m3": [None if not math.isfinite(x) else x for x in hi],
                    "class": list(road["class"]), "status": list(road["status"])},
    }


def summarise(t_s, a_w: dict[str, dict[str, np.ndarray]], a_v: dict[str, np.ndarray]) -> dict:
    """Per-seat SeatSummary from time histories (needs >= 2 states for the time integrals)."""
    t = np.asarray(t_s, dtype=float)
    out = {}
    for seat, axes in a_w.items():
        av = np.asarray(a_v[seat])
        k = int(np.argmax(av)) if av.size else 0
        if t.size >= 2:
            span = t[-1] - t[0]
            eq = float(np.sqrt(np.trapezoid(av**2, t) / span))
            vdv = {ax: float(vdv_from_sigma(t, np.asarray(x))) for ax, x in axes.items()}
        else:
            eq = float(av[0]) if av.size else math.nan
            vdv = {ax: math.nan for ax in axes}
        mx = float(av[k]) if av.size else math.nan
        out[seat] = SeatSummary(
            max_a_w={ax: float(np.max(x)) if len(x) else math.nan for ax, x in axes.items()},
            max_a_v=mx,
            t_max_a_v_s=float(t[k] - t[0]) if t.size else math.nan,
            a_v_eq=eq,
            vdv=vdv,
            label_max=comfort_label(mx) if math.isfinite(mx) else "",
            label_eq=comfort_label(eq) if math.isfinite(eq) else "",
        )
    return out


class _InlineSinks:
    """The recording sinks called in this process (live Rerun modes), timed."""

    def __init__(self, mcap, rr, n_grid, owns_rr: bool):
        self.mcap, self.rr, self.n_grid, self.owns_rr = mcap, rr, n_grid, owns_rr
        self.t_mcap = self.t_rr = 0.0

    def input(self, topic, msgtype, stamp_ns, data) -> None:
        c0 = time.perf_counter()
        self.mcap.write_input(topic, msgtype, stamp_ns, data)
        self.t_mcap += time.perf_counter() - c0

    def metrics(self, m, stamp_ns) -> None:
        c0 = time.perf_counter()
        if self.mcap is not None:
            self.mcap.write_metrics(m, stamp_ns=stamp_ns)
        c1 = time.perf_counter()
        if self.rr is not None:
            self.rr.log_metrics(m, self.n_grid)
        self.t_mcap += c1 - c0
        self.t_rr += time.perf_counter() - c1

    def close(self) -> None:
        c0 = time.perf_counter()
        if self.mcap is not None:
            self.mcap.close()
        c1 = time.perf_counter()
        if self.rr is not None and self.owns_rr:
            self.rr.close()
        self.t_mcap += c1 - c0
        self.t_rr += time.perf_counter() - c1


def _decode(batch: dict) -> list:
    """Metrics of a batch sent by ``_SinkProcess`` (labels follow from a_v, as in the estimator)."""
    out = []
    keys, seats = batch["aw_keys"], batch["seats"]
    for k in range(batch["pos"].size):
        a_w: dict = {}
        for (seat, axis), val in zip(keys, batch["aw"][k].tolist()):
            a_w.setdefault(seat, {})[axis] = val
        a_v = dict(zip(seats, batch["av"][k].tolist()))
        a = float(batch["a"][k])
        road = None
        if batch.get("road") is not None:
            gd, lo, hi, dof, level = batch["road"][k].tolist()
            cls, status = batch["road_text"][k]
            road = RoadEstimate(float(batch["t"][k]), gd, None if math.isnan(lo) else (lo, hi),
                                cls, dof, status, level, math.nan, math.nan)
        out.append(Metrics(float(batch["t"][k]), float(batch["v"][k]), None if math.isnan(a) else a,
                           a_w, a_v, {s: comfort_label(x) for s, x in a_v.items()}, batch["psd"][k],
                           road))
    return out


def _sink_main(feed, result, make_sinks, n_grid, input_at, n_inputs, stamp_at) -> None:
    """Child process: build the file sinks, write the log's inputs (read from the memory it was
    forked with) and the metrics batches received, in receive order; finalise at the end (also
    when the parent dies); report timings or the error."""
    err = None
    sinks = None
    parent = os.getppid()
    try:
        mcap, rr = make_sinks()
        sinks = _InlineSinks(mcap, rr, n_grid, owns_rr=True)
    except BaseException:  # noqa: BLE001 - reported to the parent
        err = traceback.format_exc()
    written = 0  # inputs written so far (receive order)

    def inputs_upto(pos: int) -> int:
        for q in range(written, pos):
            if sinks.mcap is not None:
                sinks.input(*input_at(q))
        return max(written, pos)

    while True:  # after an error keep draining, so that the parent never blocks
        try:
            batch = feed.get(timeout=1.0)
        except queue.Empty:
            if os.getppid() != parent:  # the parent died: finalise what was recorded
                break
            continue
        if batch is None:
            break
        if err is not None:
            continue
        try:
            for pos, m in zip(batch["pos"].tolist(), _decode(batch)):
                written = inputs_upto(pos + 1)  # the input that produced the state comes first
                sinks.metrics(m, stamp_at(pos))
        except BaseException:  # noqa: BLE001
            err = traceback.format_exc()
    if sinks is not None:
        try:
            if err is None:
                written = inputs_upto(n_inputs)
            sinks.close()
        except BaseException:  # noqa: BLE001
            err = err or traceback.format_exc()
    result.put((err, 0.0 if sinks is None else sinks.t_mcap, 0.0 if sinks is None else sinks.t_rr))


def _road_row(e) -> list[float]:
    lo, hi = e.interval_m3 or (math.nan, math.nan)
    return [e.gd_n0_m3, lo, hi, e.dof, e.level]


class _SinkProcess:
    """File sinks (MCAP, .rrd) in a forked child: the pure-Python writers run on the second
    core while the estimator runs on this one. The child reads the log's input messages from
    the memory it was forked with; only the metrics travel, as stacked arrays in batches
    through a queue whose feeder thread keeps this loop from waiting on the child (a sink
    *thread* does not help: numpy does not release the GIL for arrays this small)."""

    def __init__(self, make_sinks, n_grid, input_at, n_inputs, stamp_at, batch: int = 256):
        ctx = multiprocessing.get_context("fork")
        self._feed, self._result = ctx.Queue(), ctx.Queue()
        self._proc = ctx.Process(
            target=_sink_main, name="replay-sinks",
            args=(self._feed, self._result, make_sinks, n_grid, input_at, n_inputs, stamp_at))
        self._proc.start()
        self._batch = batch
        self._rows: list = []
        self.t_mcap = self.t_rr = 0.0

    def metrics(self, pos: int, m) -> None:
        self._rows.append((pos, m))
        if len(self._rows) >= self._batch:
            self._send()

    def _send(self) -> None:
        rows, self._rows = self._rows, []
        first = rows[0][1]
        keys = [(s, ax) for s, axes in first.a_w.items() for ax in axes]
        self._feed.put({
            "pos": np.array([p for p, _ in rows]),
            "t": np.array([m.t_s for _, m in rows]),
            "v": np.array([m.v_mps for _, m in rows]),
            "a": np.array([math.nan if m.a_mps2 is None else m.a_mps2 for _, m in rows]),
            "aw_keys": keys,
            "aw": np.array([[m.a_w[s][ax] for s, ax in keys] for _, m in rows]),
            "seats": list(first.a_v),
            "av": np.array([[m.a_v[s] for s in first.a_v] for _, m in rows]),
            "psd": np.stack([m.psd for _, m in rows]),
            "road": None if first.road is None else np.array(
                [_road_row(m.road) for _, m in rows]),
            "road_text": None if first.road is None else [
                (m.road.identified_class, m.road.status) for _, m in rows],
        })

    def close(self) -> None:
        if self._rows:
            self._send()
        self._feed.put(None)
        err = None
        while err is None:
            try:
                err, self.t_mcap, self.t_rr = self._result.get(timeout=1.0)
                break
            except queue.Empty:
                if not self._proc.is_alive():
                    err = f"the sink process ended unexpectedly (exit code {self._proc.exitcode})"
        self._proc.join()
        if err:
            raise RuntimeError(f"recording failed in the sink process:\n{err}")


def replay(
    log_path,
    *,
    speed_topic: str | None = None,
    accel_topic: str | None = None,
    params=None,
    engine=None,
    out_mcap: str | Path | None = None,
    rrd: str | Path | None = None,
    rerun_sink=None,
    progress: bool = False,
) -> ReplayResult:
    """Replay a drive log through the node's pipeline; see the module docstring.

    params : `NodeParams` (defaults if None); engine : a prebuilt `Engine` (else built from
    params). ``out_mcap``/``rrd`` write the sinks;
    ``rerun_sink`` passes any RerunSink (spawn/connect/serve) instead of ``rrd``.
    Raises FileNotFoundError / DriveLogError for an unusable log.
    """
    params = (params or NodeParams()).validate()
    log = read_drive_log(log_path, speed_topic, accel_topic, params.imu_gravity_compensation)
    engine = engine or build_estimator(params)
    est = engine.estimator
    est.reset()
    p = params
    road_id = engine.road_id
    if road_id is not None:
        road_id.reset()
        if log.accel is None or log.accel.vertical is None:
            log.report.problems.append(
                "road auto: the log has no Imu acceleration topic; the configured road holds")
    pipe = Pipeline.from_params(params, est, road=road_id)

    n_grid = est.n_cycles_per_m
    for target in (out_mcap, rrd):  # create output folders now; fail now, not after the log
        if target is not None:
            folder = Path(target).parent
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise FileNotFoundError(f"cannot create output folder {folder}: {exc}") from None
    make_mcap = make_rr = None
    if out_mcap is not None:
        inputs = {"input_log": str(log.path), "speed_topic": log.speed.topic,
                  "accel_topic": log.accel.topic if log.accel is not None else ""}

        def make_mcap():
            return recording.mcap_sink(out_mcap, params, engine, inputs)

    if rerun_sink is None and rrd is not None:
        # the whole spectrogram image is re-logged per refresh: about 60 refreshes per replay
        span_s = float(np.ptp(log.speed.log_ns)) * 1e-9 if log.speed.log_ns.size else 0.0

        def make_rr():
            return recording.rerun_sink("save", engine, rrd, psd_refresh_s=max(1.0, span_s / 60.0))

    # Receive order: merge both topics by log time; equal log times (a recorder on a coarse or
    # simulated clock) keep the order the recorder wrote them in, else speed first.
    sp, ac = log.speed, log.accel
    kinds = [np.zeros(sp.t_s.size, dtype=np.int8)]
    logs = [sp.log_ns]
    pos = [sp.file_pos if sp.file_pos is not None else np.zeros(sp.t_s.size, dtype=np.int64)]
    if ac is not None:
        kinds.append(np.ones(ac.t_s.size, dtype=np.int8))
        logs.append(ac.log_ns)
        pos.append(ac.file_pos if ac.file_pos is not None else np.zeros(ac.t_s.size, dtype=np.int64))
    kind = np.concatenate(kinds)
    idx = np.concatenate([np.arange(x.size) for x in logs])
    lt = np.concatenate(logs)
    order = np.lexsort((kind, np.concatenate(pos), lt))
    use_stamp = p.use_header_stamp

    def input_at(pos: int):
        """(topic, msgtype, log time ns, CDR bytes) of the message received pos-th."""
        j = order[pos]
        ser = sp if kind[j] == 0 else ac
        return ser.topic, ser.msgtype, int(lt[j]), ser.data[idx[j]]

    inline = None  # sinks called in this process (a live Rerun viewer)
    child = None  # file sinks in a forked process
    if rerun_sink is not None:
        inline = _InlineSinks(make_mcap() if make_mcap else None, rerun_sink, n_grid, owns_rr=False)
    elif make_mcap or make_rr:
        child = _SinkProcess(lambda: (make_mcap() if make_mcap else None,
                                      make_rr() if make_rr else None),
                             n_grid, input_at, int(order.size), lambda pos: int(lt[order[pos]]))
    sinks = inline or child

    ts, vs, as_ = [], [], []
    road_rows: list[list[float]] = []
    road_text: list[tuple[str, str]] = []
    vertical = ac.vertical if (ac is not None and road_id is not None) else None
    aw: dict[str, dict[str, list[float]]] = {}
    av: dict[str, list[float]] = {}

    it = order
    bar = None
    if progress:
        from tqdm import tqdm  # lazy: only for an interactive progress bar

        bar = tqdm(total=order.size, unit="msg", desc=Path(log_path).name, mininterval=0.2)
    clock = time.perf_counter
    t_pipe = 0.0
    t_start = clock()
    step = 0
    try:
        for pos, j in enumerate(it):
            k, i = kind[j], idx[j]
            ser = sp if k == 0 else ac
            now = lt[j] * 1e-9
            t = sample_time(ser.t_s[i], now, use_stamp)
            if inline is not None and inline.mcap is not None:
                inline.input(*input_at(pos))
            c1 = clock()
            if k == 1 and vertical is not None:
                pipe.on_imu_vertical(t, vertical[i])
            m = (pipe.on_speed(t, ser.values[i], now) if k == 0
                 else pipe.on_accel(t, ser.values[i], now))
            t_pipe += clock() - c1
            if m is not None:
                ts.append(m.t_s)
                vs.append(m.v_mps)
                as_.append(math.nan if m.a_mps2 is None else m.a_mps2)
                for seat, axes in m.a_w.items():
                    d = aw.setdefault(seat, {})
                    for ax, val in axes.items():
                        d.setdefault(ax, []).append(val)
                    av.setdefault(seat, []).append(m.a_v[seat])
                if m.road is not None:
                    road_rows.append(_road_row(m.road))
                    road_text.append((m.road.identified_class, m.road.status))
                if inline is not None:
                    inline.metrics(m, int(lt[j]))
                elif child is not None:
                    child.metrics(pos, m)
            step += 1
            if bar is not None and step % 256 == 0:
                bar.update(256)
    finally:
        if sinks is not None:
            sinks.close()  # finalises the files (also after an error in the loop)
    elapsed = clock() - t_start
    t_mcap, t_rr = (sinks.t_mcap, sinks.t_rr) if sinks is not None else (0.0, 0.0)
    if bar is not None:
        bar.update(step % 256)
        bar.close()

    t_arr = np.asarray(ts)
    a_w = {s: {ax: np.asarray(x) for ax, x in d.items()} for s, d in aw.items()}
    a_v = {s: np.asarray(x) for s, x in av.items()}
    stamps = np.concatenate([sp.t_s] + ([ac.t_s] if ac is not None else []))
    st = pipe.stats
    stats = {
        "received": dict(st.received),
        "processed": st.processed,
        "dropped": dict(st.dropped),
        "policy": dict(pipe.policy.counters),
        "time_s": {"pipeline": t_pipe, "mcap": t_mcap, "rerun": t_rr},
    }
    road = None
    if road_id is not None:
        rr = np.asarray(road_rows, dtype=float).reshape(-1, 5)
        road = {"t_s": t_arr, "gd_n0_m3": rr[:, 0], "lo_m3": rr[:, 1], "hi_m3": rr[:, 2],
                "dof": rr[:, 3], "level": road_id.config.level,
                "class": [c for c, _ in road_text], "status": [s for _, s in road_text],
                "imu_output": road_id.imu_output, "band_hz": road_id.band_hz}
        stats["road_late_samples"] = road_id.late
    return ReplayResult(
        log=log, t_s=t_arr, v_mps=np.asarray(vs), a_mps2=np.asarray(as_), a_w=a_w, a_v=a_v,
        summary=summarise(t_arr, a_w, a_v) if t_arr.size else {}, stats=stats,
        elapsed_s=elapsed, duration_s=float(stamps.max() - stamps.min()), road=road,
    )


def _runs(classes, t_s) -> list[str]:
    """"B from 0 s", "D from 41 s" ...: the runs of equal class along the drive."""
    out, prev = [], None
    t0 = float(t_s[0]) if len(t_s) else 0.0
    for c, t in zip(classes, t_s):
        if c != prev:
            out.append(f"{c} from {t - t0:.0f} s")
            prev = c
    return out


def format_summary(res: ReplayResult) -> str:
    """Human-readable per-seat table and run figures."""
    lines = [
        f"log {res.log.path}: speed {res.log.speed.topic} [{res.log.speed.msgtype}], "
        + (f"accel {res.log.accel.topic} [{res.log.accel.msgtype}]" if res.log.accel else "no accel"),
        (f"{res.t_s.size} states over {res.duration_s:.1f} s in {res.elapsed_s:.3f} s "
        f"({res.speedup:.0f}x real time)"),
    ]
    for p in res.log.report.problems:
        lines.append(f"warning: {p}")
    dropped = res.stats.get("dropped", {})
    policy = {k: v for k, v in res.stats.get("policy", {}).items() if v}
    tm = res.stats.get("time_s", {})
    if tm:
        lines.append("time in " + ", ".join(f"{k} {v:.3f} s" for k, v in tm.items()))
    if dropped or policy:
        lines.append(f"dropped states {dropped or '{}'}; input policy {policy or '{}'}")
    if res.road is not None and len(res.road["t_s"]):
        r = road_summary(res.road)
        iv = r["interval"]
        lines.append(
            f"road (identified from {r['imu_output']}, {r['band_hz'][0]:g}-{r['band_hz'][1]:g} Hz):"
            f" class {r['identified_class']} ({r['status']}), G_d(n0) {r['gd_n0_m3'] * 1e6:.1f}e-6"
            " m^3" + (f", {r['level']:.0%} interval {iv[0] * 1e6:.1f}-{iv[1] * 1e6:.1f}e-6" if iv
                      else "") + " at the end; classes along the drive: "
            + " -> ".join(_runs(res.road["class"], res.road["t_s"])))
    lines.append(f"{'seat':<16} {'axis':>4} {'max a_w':>9} {'VDV':>9}   (m/s^2, m/s^1.75)")
    for seat, s in res.summary.items():
        for ax in s.max_a_w:
            lines.append(f"{seat:<16} {ax:>4} {s.max_a_w[ax]:9.4f} {s.vdv[ax]:9.4f}")
        lines.append(
            f"{seat:<16} {'a_v':>4} {s.max_a_v:9.4f}   max at t={s.t_max_a_v_s:.2f} s: "
            f"{s.label_max}; energy-averaged {s.a_v_eq:.4f}: {s.label_eq}"
        )
    return "\n".join(lines)
