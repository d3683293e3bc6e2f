"""Child process of the kernel compile case: the first-call cost of the estimator's kernels.

Run as ``python -m ride_comfort_node.bench.compile_child`` with ``NUMBA_CACHE_DIR`` set by the
parent (empty: compilation; as left by a previous run: loading from the cache). It builds the
estimator on the bundled table for each form and feeds one state, and prints one line
``BENCH-JSON {...}``: the backend and the seconds of each form. The imports happen before the
timing: they are not what is measured.
"""

from __future__ import annotations

import json
import sys
import time

from solver import kernels
from solver.estimator import Estimator, EstimatorConfig
from solver.road import Road
from solver.table import default_table_path, load

__all__ = ["PREFIX", "main"]

#: marks the result line on stdout
PREFIX = "BENCH-JSON "


def main() -> int:
    """Time construction plus the first state of each form; print the result line."""
    table, road = load(default_table_path()), Road.from_class("A")
    out: dict = {"backend": "numba" if kernels.NUMBA else "numpy"}
    for method in ("quasi-stationary", "evolutionary"):
        t0 = time.perf_counter()
        Estimator(table, road, EstimatorConfig(method, 64)).update(0.0, 5.0, 1.0)
        out[method] = time.perf_counter() - t0
    print(PREFIX + json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
