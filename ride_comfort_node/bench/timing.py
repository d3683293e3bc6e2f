"""Timing helpers and the case record of the benchmark suite (medians, p99, status)."""

from __future__ import annotations

import time
import traceback
from pathlib import Path

import numpy as np

__all__ = ["describe_error", "entry", "stats", "time_calls", "time_interleaved", "time_per_call",
           "unavailable"]


def stats(samples_s) -> dict:
    """median, p99, min, mean and count of timing samples (s)."""
    x = np.asarray(samples_s, dtype=float)
    return {"median_s": float(np.median(x)), "p99_s": float(np.percentile(x, 99)),
            "min_s": float(x.min()), "mean_s": float(x.mean()), "repeats": int(x.size)}


def time_calls(fn, repeats: int, warmup: int = 2) -> np.ndarray:
    """Wall time (s) of each of ``repeats`` calls of ``fn()`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    clock = time.perf_counter
    for k in range(repeats):
        t0 = clock()
        fn()
        out[k] = clock() - t0
    return out


def time_interleaved(fns, repeats: int, warmup: int = 2, block: int = 25) -> np.ndarray:
    """Wall time (s) of ``repeats`` calls of each of ``fns``, (len(fns), repeats), taken in
    rounds of ``block`` consecutive calls of each function: a slow drift of the machine's speed
    then reaches every function alike (consecutive `time_calls` runs do not see it), while
    within a block the function runs on warm caches as it would alone."""
    for _ in range(warmup):
        for fn in fns:
            fn()
    out = np.empty((len(fns), repeats))
    clock = time.perf_counter
    for k0 in range(0, repeats, block):
        for i, fn in enumerate(fns):
            for k in range(k0, min(k0 + block, repeats)):
                t0 = clock()
                fn()
                out[i, k] = clock() - t0
    return out


def time_per_call(fn, min_time_s: float = 0.2, repeats: int = 7) -> np.ndarray:
    """Per-call time (s) of a fast ``fn``: ``repeats`` batches of enough calls to last
    ``min_time_s`` each (the timer's resolution then does not matter)."""
    fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    loops = max(1, int(min_time_s / one / repeats))
    out = np.empty(repeats)
    for k in range(repeats):
        t0 = time.perf_counter()
        for _ in range(loops):
            fn()
        out[k] = (time.perf_counter() - t0) / loops
    return out


def entry(name: str, **kw) -> dict:
    """A case record; ``status`` defaults to "ok"."""
    d = {"case": name, "group": name.split("/")[0], "status": "ok"}
    d.update(kw)
    return d


def unavailable(name: str, reason: str, status: str = "not available") -> dict:
    """A case record without figures: the case could not run (``status``) and why."""
    return entry(name, status=status, reason=reason)


def describe_error(exc: BaseException) -> str:
    """One line: the exception, its message and where it was raised."""
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"
