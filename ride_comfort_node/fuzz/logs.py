"""Damaged drive logs (byte flips, truncations, both) of the bundled bags through `replay`.

For each damaged copy the outcome is a replay result or a `DriveLogError` (one line: the log is
unusable, e.g. no speed topic left); anything else is a traceback. The messages read are
compared with the undamaged log's (read once with mcap's own indexed reader): a message read
with other bytes than the original's at that log time and topic is a *corrupt value*, and
messages missing from the read with no report of it (no messages_lost, no truncation, no
problem line) are a *silent loss*.
"""

from __future__ import annotations

import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from ride_comfort_node.online.params import NodeParams
from ride_comfort_node.recording.drivelog import DriveLogError, ReadReport, iter_raw
from ride_comfort_node.recording.replay import replay

__all__ = ["LogFuzzResult", "damage", "fuzz_logs"]


@dataclass
class LogFuzzResult:
    """Counts of the drive-log fuzz."""

    logs: int = 0
    """Damaged copies made and read."""
    damage: Counter = field(default_factory=Counter)
    """Damaged copies per kind of damage: ``flip``, ``cut``, ``flip+cut``."""
    outcomes: Counter = field(default_factory=Counter)
    """Damaged copies per outcome: ``replayed`` (a replay result) or ``refused`` (a
    `DriveLogError`)."""
    messages_original: int = 0
    """Messages of the undamaged logs, summed over the copies (read by mcap's own reader)."""
    messages_read: int = 0
    """Messages our reader (`iter_raw`) read from the damaged copies."""
    messages_reported_lost: int = 0
    """Messages our reader reported lost (`ReadReport.messages_lost`)."""
    logs_truncated_reported: int = 0
    """Damaged copies our reader reported truncated."""
    states: int = 0
    """Vehicle states the replays of the replayed copies gave."""
    corrupt_values: int = 0
    """Messages read with other bytes than the original's at that log time and topic."""
    silent_losses: int = 0
    """Damaged copies missing messages with nothing reported (no messages lost, no truncation,
    no problem line)."""
    silent_examples: list = field(default_factory=list)
    """The first five silent losses: copy, kind of damage, messages missing."""
    tracebacks: int = 0
    """Damaged copies whose read or replay raised anything but a `DriveLogError`."""
    traceback_examples: list = field(default_factory=list)
    """The first five tracebacks' last lines, with the copy and its kind of damage."""
    refusals: list = field(default_factory=list)
    """The first five refusals' first lines (up to 200 characters each)."""

    def to_dict(self) -> dict:
        d = dict(vars(self))
        d["damage"], d["outcomes"] = dict(self.damage), dict(self.outcomes)
        for k in ("silent_examples", "traceback_examples", "refusals"):
            d[k] = d[k][:5]
        return d


def _messages(path: Path) -> tuple[list[tuple[str, int, bytes]], ReadReport]:
    rep = ReadReport()
    return [(m.topic, m.log_time_ns, m.data) for m in iter_raw(path, rep)], rep


def _reference(path: Path) -> list[tuple[str, int, bytes]]:
    """The undamaged log's messages, read by mcap's own indexed reader (not ours)."""
    with open(path, "rb") as fh:
        return [(c.topic, m.log_time, bytes(m.data))
                for _, c, m in make_reader(fh).iter_messages(log_time_order=False)]


def damage(raw: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    """A damaged copy of `raw`: 1-16 byte flips, a truncation, or both; and its kind."""
    kind = str(rng.choice(["flip", "cut", "flip+cut"]))
    data = bytearray(raw)
    if "flip" in kind:
        for _ in range(int(rng.integers(1, 17))):
            i = int(rng.integers(0, len(data)))
            data[i] ^= int(rng.integers(1, 256))
    if "cut" in kind:
        data = data[: int(rng.integers(1, len(data)))]
    return bytes(data), kind


def fuzz_logs(bags: list[Path], n_logs: int, work: Path, seed: int = 0,
              engine=None, params: NodeParams | None = None) -> LogFuzzResult:
    """Replay `n_logs` damaged copies of the MCAP files `bags` (cycled) written under `work`."""
    rng = np.random.default_rng(seed)
    params = params or NodeParams()
    result = LogFuzzResult()
    originals = {}
    for b in bags:
        msgs = _reference(b)
        by_key: dict = {}
        for t, lt, d in msgs:
            by_key.setdefault((t, lt), set()).add(d)
        originals[b] = (b.read_bytes(), msgs, by_key)
    work.mkdir(parents=True, exist_ok=True)
    for k in range(n_logs):
        src = bags[k % len(bags)]
        raw, msgs, by_key = originals[src]
        data, kind = damage(raw, rng)
        path = work / f"damaged_{k:03d}_{src.name}"
        path.write_bytes(data)
        result.logs += 1
        result.damage[kind] += 1
        _one(path, kind, msgs, by_key, engine, params, result)
        path.unlink()
    return result


def _one(path, kind, msgs, by_key, engine, params, result: LogFuzzResult) -> None:
    try:
        read, rep = _messages(path)
        result.messages_original += len(msgs)
        result.messages_read += len(read)
        result.messages_reported_lost += rep.messages_lost
        result.logs_truncated_reported += int(rep.truncated)
        result.corrupt_values += sum(1 for t, lt, d in read if d not in by_key.get((t, lt), ()))
        missing = len(msgs) - len(read) - rep.messages_lost
        if missing > 0 and not rep.truncated and not rep.problems:
            result.silent_losses += 1
            if len(result.silent_examples) < 5:
                result.silent_examples.append(f"{path.name} ({kind}): {missing} missing")
        try:
            res = replay(path, params=params, engine=engine)
        except DriveLogError as exc:
            result.outcomes["refused"] += 1
            if len(result.refusals) < 5:
                result.refusals.append(str(exc).splitlines()[0][:200])
            return
        result.outcomes["replayed"] += 1
        result.states += int(res.t_s.size)
    except Exception as exc:  # noqa: BLE001 - the finding this fuzz exists for
        result.tracebacks += 1
        if len(result.traceback_examples) < 5:
            result.traceback_examples.append(
                f"{path.name} ({kind}): {traceback.format_exception_only(exc)[-1].strip()}")
