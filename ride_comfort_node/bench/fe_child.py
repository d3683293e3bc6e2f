"""Child process of the FE build case: generate a vehicle deck and build its table, measuring
this process's own peak RSS.

Run as ``python -m ride_comfort_node.bench.fe_child DENSITY PATH`` (DENSITY in elements/m, PATH
of the BDF to write); prints one line ``BENCH-JSON {...}`` with the timings (s), sizes and peak
RSS (MB). A failed table build is reported in the JSON (``table_error``), not raised.
"""

from __future__ import annotations

import json
import sys
import time

from solver.fe.generator import generate_vehicle
from solver.fe.reduce import table_from_bdf

__all__ = ["PREFIX", "main", "peak_rss_mb"]

#: marks the result line on stdout
PREFIX = "BENCH-JSON "


def peak_rss_mb() -> float | None:
    """This process's peak RSS (VmHWM), MB; ru_maxrss would include the parent's, copied at fork."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return None


def build(density: float, path: str) -> dict:
    """Generate the deck at `density` elements/m into `path` and build its table; the figures."""
    out: dict = {}
    t0 = time.perf_counter()
    deck = generate_vehicle(density)
    bdf, _ = deck.write(path)
    out["generate_s"] = time.perf_counter() - t0
    out["dof"] = deck.n_dof
    out["grids"] = deck.n_grids
    out["elements"] = deck.n_elements
    out["rss_after_generate_mb"] = peak_rss_mb()
    try:
        t0 = time.perf_counter()
        table = table_from_bdf(bdf)
        out["table_s"] = time.perf_counter() - t0
        out["poles_kept"] = int(table.n_poles)
        out["modes_kept"] = len(table.modes)
        out["outputs"] = int(table.n_out)
        out["modes_total"] = table.provenance.get("modes_total")
    except Exception as exc:  # noqa: BLE001 - reported to the parent in the JSON
        out["table_error"] = f"{type(exc).__name__}: {exc}"
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``DENSITY PATH``; prints the result line."""
    args = sys.argv[1:] if argv is None else argv
    print(PREFIX + json.dumps(build(float(args[0]), args[1])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
