"""`ride-comfort fuzz`: the three fuzz runs, memory and time, one verdict.

Sizes default to the figures of issue #16's done-when (10^5 messages, 100 damaged drive logs,
50 hostile tables); `FuzzSizes.quick()` is the test-sized run. Memory is the process's resident
set (``/proc/self/statm``, sampled ten times along the message run, and the peak from
``getrusage``), so the bound it shows includes numpy, numba and the estimator.
"""

from __future__ import annotations

import resource
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from ride_comfort_node.fuzz.inputs import fuzz_inputs
from ride_comfort_node.fuzz.logs import fuzz_logs
from ride_comfort_node.fuzz.tables import fuzz_tables
from ride_comfort_node.online.engine import build_estimator
from ride_comfort_node.online.params import NodeParams

__all__ = ["BUNDLED_BAGS", "FuzzSizes", "rss_mib", "run_fuzz", "verdict"]

#: the bundled drive logs damaged by the log fuzz (relative to the repository)
BUNDLED_BAGS = ("paper_accel_0_30.mcap", "hard_braking_autoware.mcap", "road_change_imu.mcap",
                "urban_stop_and_go/urban_stop_and_go.mcap")


@dataclass(frozen=True)
class FuzzSizes:
    """How much to fuzz."""

    messages: int = 100_000
    logs: int = 100
    tables: int = 50
    seed: int = 1

    @classmethod
    def quick(cls, seed: int = 1) -> FuzzSizes:
        """A run for the test suite: every class and case at least once, two short logs."""
        return cls(messages=3000, logs=6, tables=22, seed=seed)

    def validate(self) -> FuzzSizes:
        for name in ("messages", "logs", "tables"):
            if getattr(self, name) < 0:
                raise ValueError(f"--{name} must be >= 0, got {getattr(self, name)}")
        return self


def rss_mib() -> float:
    """Resident set size of this process now, MiB."""
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def verdict(doc: dict) -> dict:
    """The totals that must be zero, and whether they all are."""
    m, lg, t = doc["messages"], doc["logs"], doc["tables"]
    bad = {
        "tracebacks": m["tracebacks"] + lg["tracebacks"] + t["tracebacks"],
        "silent_losses": m["silent_losses"] + lg["silent_losses"],
        "nonfinite_outputs": m["nonfinite_outputs"],
        "stalls": m["stalls"],
        "corrupt_values": lg["corrupt_values"],
        "table_hangs": t["hangs"],
        "multi_line_errors": t["multi_line_errors"],
        "unusable_tables_accepted": t["unusable_accepted"],
    }
    return bad | {"ok": not any(bad.values())}


def run_fuzz(sizes: FuzzSizes, bags_dir: Path, progress=None) -> dict:
    """Run the message, drive-log and table fuzz; the JSON-ready result with its verdict."""
    sizes = sizes.validate()
    say = progress or (lambda line: None)
    bags = [bags_dir / b for b in BUNDLED_BAGS]
    missing = [str(b) for b in bags if not b.is_file()]
    if sizes.logs and missing:
        raise FileNotFoundError(f"--bags {bags_dir}: bundled drive logs missing: {missing}")
    if sizes.logs and sizes.logs < 20:  # quick runs: the short logs only
        bags = bags[:2]
    doc: dict = {"sizes": asdict(sizes), "elapsed_s": {}, "memory": {"rss_start_mib": rss_mib()}}
    params = NodeParams().validate()
    t0 = time.perf_counter()
    engine = build_estimator(params)
    doc["elapsed_s"]["engine"] = time.perf_counter() - t0
    doc["memory"]["rss_engine_mib"] = rss_mib()

    say(f"{sizes.messages} messages through the online pipeline")
    t0 = time.perf_counter()
    samples = []
    step = max(1, sizes.messages // 10)
    res = None
    done = 0
    while done < sizes.messages:
        part = fuzz_inputs(engine, min(step, sizes.messages - done), seed=sizes.seed + done)
        res = part if res is None else _merge(res, part)
        done = res.messages
        samples.append(round(rss_mib(), 1))
    doc["messages"] = (res.to_dict() if res is not None else fuzz_inputs(engine, 0).to_dict())
    doc["elapsed_s"]["messages"] = time.perf_counter() - t0
    doc["memory"]["rss_during_messages_mib"] = samples

    say(f"{sizes.logs} damaged drive logs through replay")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ride-comfort-fuzz-") as tmp:
        doc["logs"] = fuzz_logs(bags, sizes.logs, Path(tmp) / "logs", seed=sizes.seed,
                                engine=engine, params=params).to_dict()
        doc["elapsed_s"]["logs"] = time.perf_counter() - t0
        doc["memory"]["rss_after_logs_mib"] = rss_mib()
        say(f"{sizes.tables} hostile tables through the loader")
        t0 = time.perf_counter()
        doc["tables"] = fuzz_tables(sizes.tables, Path(tmp) / "tables",
                                    seed=sizes.seed).to_dict()
    doc["elapsed_s"]["tables"] = time.perf_counter() - t0
    doc["memory"]["rss_end_mib"] = rss_mib()
    doc["memory"]["peak_rss_mib"] = _peak_mib()
    doc["verdict"] = verdict(doc)
    return doc


def _merge(a, b):
    """Add the counts of message-fuzz result `b` into `a`."""
    for name, value in vars(b).items():
        cur = getattr(a, name)
        if isinstance(value, list):
            cur.extend(value[: max(0, 5 - len(cur))])
        elif hasattr(value, "update"):
            cur.update(value)
        else:
            setattr(a, name, cur + value)
    return a
