"""Hostile table files through `solver.table.load`, the loader the node, `analyze` and
`table info` use.

The cases are built from a valid table file: header fields of the wrong type or nested
100,000 deep, NaN literals, shapes or ``.npy`` headers claiming 10^12 poles, a zip bomb,
special files (FIFO, ``/dev/zero`` and a link to it, a folder), unstable poles, a non-finite
FRF on the band, residues of 1e200, pickled headers, byte flips, truncations and random JSON
values in random fields. Each load runs in a daemon thread with a time limit: the outcome is
*refused* (a one-line `TableFileError`), *accepted* (then checked usable: stable poles, finite
FRF), a *traceback* (any other exception) or a *hang*.
"""

from __future__ import annotations

import io
import json
import os
import threading
import traceback
import zipfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver import table as table_mod
from solver.table_file import TableFileError

__all__ = ["CASES", "TableFuzzResult", "fuzz_tables", "with_npy_claim"]

CASES = (
    "deep_json", "inputs_int", "shapes_str", "outputs_object", "version_str", "nan_literal",
    "header_claims_1e12_poles", "npy_claims_1e12_poles", "zip_bomb", "fifo", "dev_zero",
    "link_to_dev_zero", "directory", "unstable_poles", "nonfinite_frf", "residues_1e200",
    "pickled_header", "not_a_zip", "empty", "byte_flips", "truncated", "random_field",
)


@dataclass
class TableFuzzResult:
    """Counts of the table fuzz."""

    tables: int = 0
    cases: Counter = field(default_factory=Counter)
    outcomes: Counter = field(default_factory=Counter)  # refused / accepted
    tracebacks: int = 0
    traceback_examples: list = field(default_factory=list)
    hangs: int = 0
    multi_line_errors: int = 0
    unusable_accepted: int = 0
    refusals: dict = field(default_factory=dict)  # case -> first message

    def to_dict(self) -> dict:
        d = dict(vars(self))
        d["cases"], d["outcomes"] = dict(self.cases), dict(self.outcomes)
        d["traceback_examples"] = d["traceback_examples"][:5]
        return d


def _arrays(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _save(path: Path, arrays: dict, header=None, compressed: bool = False) -> Path:
    arrays = dict(arrays)
    if header is not None:
        arrays["header"] = np.array(header if isinstance(header, str) else json.dumps(header))
    with open(path, "wb") as fh:
        (np.savez_compressed if compressed else np.savez)(fh, **arrays)
    return path


def _random_json(rng: np.random.Generator, depth: int = 0):
    pick = int(rng.integers(0, 7 if depth < 3 else 5))
    if pick == 0:
        return None
    if pick == 1:
        return bool(rng.random() < 0.5)
    if pick == 2:
        return int(rng.integers(-10**12, 10**12))
    if pick == 3:
        return float(rng.normal() * 1e6)
    if pick == 4:
        return "x" * int(rng.integers(0, 5))
    if pick == 5:
        return [_random_json(rng, depth + 1) for _ in range(int(rng.integers(0, 3)))]
    return {"k": _random_json(rng, depth + 1)}


def with_npy_claim(src: Path, dst: Path, member: str, shape: tuple, descr: str = "<c16",
                   keep_bytes: int = 64) -> Path:
    """Copy the npz `src` to `dst` with `member`'s .npy header claiming `shape` (its last
    `keep_bytes` of data kept): the claim, not the bytes, says how much to allocate."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False,
                                               "shape": shape})
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            zout.writestr(info.filename, buf.getvalue() + data[-keep_bytes:]
                          if info.filename == member else data)
    return dst


def _make(case: str, base: Path, arrays: dict, work: Path, rng) -> Path:
    """The hostile file of `case` (under `work`)."""
    header = json.loads(str(arrays["header"]))
    p = work / f"{case}.npz"
    if case == "deep_json":
        return _save(p, arrays, json.dumps(header)[:-1] + ', "d": ' + "[" * 100_000
                     + "]" * 100_000 + "}")
    simple = {"inputs_int": ("inputs", 5), "shapes_str": ("shapes", "poles"),
              "outputs_object": ("outputs", {"name": "x"}), "version_str": ("version", "1")}
    if case in simple:
        key, value = simple[case]
        return _save(p, arrays, header | {key: value})
    if case == "nan_literal":
        return _save(p, arrays, json.dumps(header)[:-1] + ', "x": NaN}')
    if case == "header_claims_1e12_poles":
        header["shapes"]["poles"] = [10**12]
        return _save(p, arrays, header)
    if case == "npy_claims_1e12_poles":
        return with_npy_claim(base, p, "poles.npy", (10**12,))
    if case == "zip_bomb":
        bomb = dict(arrays)
        bomb["direct"] = np.zeros((3, 1, 1 << 21))
        header["shapes"]["direct"] = list(bomb["direct"].shape)
        return _save(p, bomb, header, compressed=True)
    if case == "fifo":
        p = work / "fifo.npz"
        os.mkfifo(p)
        return p
    if case == "dev_zero":
        return Path("/dev/zero")
    if case == "link_to_dev_zero":
        p = work / "zero.npz"
        p.symlink_to("/dev/zero")
        return p
    if case == "directory":
        p = work / "dir.npz"
        p.mkdir()
        return p
    poles = arrays["poles"]
    if case == "unstable_poles":
        return _save(p, arrays | {"poles": -poles.real + 1j * poles.imag})
    if case == "nonfinite_frf":
        return _save(p, arrays | {"poles": np.where(poles.real < 0, -1e-310, poles.real)
                                  + 1j * poles.imag})
    if case == "residues_1e200":
        return _save(p, arrays | {"residues": arrays["residues"] * 1e200})
    if case == "pickled_header":
        a = dict(arrays)
        a["header"] = np.array([header], dtype=object)
        with open(p, "wb") as fh:
            np.savez(fh, **a)
        return p
    if case == "not_a_zip":
        p.write_bytes(rng.bytes(int(rng.integers(1, 4096))))
        return p
    if case == "empty":
        p.write_bytes(b"")
        return p
    raw = bytearray(base.read_bytes())
    if case == "byte_flips":
        for _ in range(int(rng.integers(1, 17))):
            raw[int(rng.integers(0, len(raw)))] ^= int(rng.integers(1, 256))
        p.write_bytes(bytes(raw))
        return p
    if case == "truncated":
        p.write_bytes(bytes(raw[: int(rng.integers(1, len(raw)))]))
        return p
    if case == "random_field":
        where = header if rng.random() < 0.5 else header["outputs"][0]
        where[str(rng.choice(sorted(where)))] = _random_json(rng)
        return _save(p, arrays, header)
    raise ValueError(f"unknown case {case!r}")


def _load(path: Path, timeout_s: float):
    """('ok', table) | ('error', exc) | ('hang', None)."""
    box: list = []

    def target():
        try:
            box.append(("ok", table_mod.load(path)))
        except BaseException as exc:  # noqa: BLE001 - classified by the caller
            box.append(("error", exc))

    th = threading.Thread(target=target, daemon=True, name="fuzz-table-load")
    th.start()
    th.join(timeout_s)
    return box[0] if box else ("hang", None)


def _usable(t) -> bool:
    f = np.geomspace(0.1, 30, 64) if not isinstance(t, table_mod.TabulatedTable) else t.f_hz
    stable = not isinstance(t, table_mod.PoleResidueTable) or bool(np.all(t.poles.real < 0))
    return stable and bool(np.all(np.isfinite(t.frf(f))))


def fuzz_tables(n_tables: int, work: Path, seed: int = 0, base: Path | None = None,
                timeout_s: float = 20.0) -> TableFuzzResult:
    """Load `n_tables` hostile files (the cases cycled; random ones drawn anew each time)."""
    rng = np.random.default_rng(seed)
    base = Path(base or table_mod.default_table_path())
    arrays = _arrays(base)
    result = TableFuzzResult()
    for k in range(n_tables):
        case = CASES[k % len(CASES)]
        d = work / f"t{k:03d}"
        d.mkdir(parents=True, exist_ok=True)
        path = _make(case, base, arrays, d, rng)
        result.tables += 1
        result.cases[case] += 1
        kind, value = _load(path, timeout_s)
        if kind == "hang":
            result.hangs += 1
        elif kind == "ok":
            result.outcomes["accepted"] += 1
            result.unusable_accepted += int(not _usable(value))
        elif isinstance(value, TableFileError):
            result.outcomes["refused"] += 1
            result.multi_line_errors += int("\n" in str(value))
            result.refusals.setdefault(case, str(value)[:200])
        else:
            result.tracebacks += 1
            result.traceback_examples.append(
                f"{case}: {traceback.format_exception_only(value)[-1].strip()}")
        if path.is_symlink() or path.is_fifo():
            path.unlink()
    return result
