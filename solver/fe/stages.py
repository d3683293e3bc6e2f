"""Wall time and peak memory per stage of an FE build (assemble, factor, Lanczos, reduce).

Peak resident memory per stage comes from the kernel's high-water mark ``VmHWM`` of this
process, reset at the start of each stage through ``/proc/self/clear_refs`` (Linux; where
that is not possible the figure is the process peak so far, flagged ``peak_is_process``).
:func:`memory_available_bytes` and :func:`check_fits` turn a predicted peak into a one-line
:class:`ModelTooLargeError` before the build starts to swap.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

__all__ = ["ModelTooLargeError", "StageLog", "check_fits", "memory_available_bytes",
           "rss_bytes"]


class ModelTooLargeError(ValueError):
    """The predicted peak memory of a build exceeds what the machine has available (a
    ValueError: the input is too large for this machine; the CLI exits 2 with its line)."""


def _status_kb(key: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def rss_bytes() -> int | None:
    """Current resident set size of this process (bytes), None if unknown."""
    kb = _status_kb("VmRSS")
    return None if kb is None else 1024 * kb


def _hwm_bytes() -> int | None:
    kb = _status_kb("VmHWM")
    if kb is None:
        import resource

        return 1024 * resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return 1024 * kb


def _reset_hwm() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")  # 5: reset the peak RSS to the current RSS
        return True
    except OSError:
        return False


def memory_available_bytes() -> int | None:
    """MemAvailable of /proc/meminfo (bytes): memory a new allocation can get without
    swapping; None where unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return 1024 * int(line.split()[1])
    except OSError:
        return None
    return None


def check_fits(predicted_bytes: float, what: str, limit_bytes: float | None = None) -> None:
    """Raise :class:`ModelTooLargeError` (one line) when ``predicted_bytes`` of additional
    memory exceed ``limit_bytes`` (default: MemAvailable now)."""
    limit = memory_available_bytes() if limit_bytes is None else limit_bytes
    if limit is None:
        return
    if predicted_bytes > limit:
        raise ModelTooLargeError(
            f"{what}: needs about {_size(predicted_bytes)} more, {_size(limit)} available; "
            "not started (reduce the mesh, free memory or raise --max-memory)")


def _size(b: float) -> str:
    return f"{b / 2**30:.1f} GB" if b >= 2**30 else f"{b / 2**20:.0f} MB"


@dataclass
class StageLog:
    """Stages in order: name -> {"s": wall seconds, "cpu_s": CPU seconds, "peak_rss_mb": MB,
    ...extra}."""

    stages: dict = field(default_factory=dict)
    t0: float = field(default_factory=time.perf_counter)

    @contextmanager
    def stage(self, name: str):
        """Time the block and record its own peak RSS (MB)."""
        exact = _reset_hwm()
        t = time.perf_counter()
        c = time.process_time()
        entry = {}
        try:
            yield entry
        finally:
            hwm = _hwm_bytes()
            # cpu_s: this process's CPU time (all its threads): on a shared machine the wall
            # time also counts the waits for a core, the CPU time does not
            entry.update(s=time.perf_counter() - t, cpu_s=time.process_time() - c,
                         peak_rss_mb=None if hwm is None else hwm / 2**20)
            if not exact:
                entry["peak_is_process"] = True
            self.stages[name] = {**self.stages.get(name, {}), **entry}

    def as_dict(self) -> dict:
        """Plain JSON: the stages plus total wall time and the largest stage peak."""
        peaks = [s["peak_rss_mb"] for s in self.stages.values() if s.get("peak_rss_mb")]
        return {"stages": self.stages, "total_s": time.perf_counter() - self.t0,
                "total_cpu_s": sum(s.get("cpu_s", 0.0) for s in self.stages.values()),
                "peak_rss_mb": max(peaks) if peaks else None}
