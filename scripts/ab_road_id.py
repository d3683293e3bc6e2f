"""Side-by-side A/B of the road identification's per-state cost between two source trees.

Run: ``python scripts/ab_road_id.py TREE_A TREE_B [--rounds 4] [--states 400]`` with each tree a
checkout (or ``git archive`` snapshot) holding ``solver/``. Child processes alternate A, B, A,
B, ... (each with its tree first on PYTHONPATH, ``OPENBLAS_NUM_THREADS=1``); each builds a
``RoadIdentifier`` on the 7-DOF table and on the bundled FE vehicle table, times ``on_state``
at 50 Hz states (t, v = 12 + 0.5 t m/s, a = 0.5 m/s², as ``ride-comfort bench --only road_id``)
and records the unit-roughness prediction (σ₁², ∫G₁²df) of a 30 s drive with speed changes.
Printed: the median per state of every round, the median over rounds, and the largest relative
difference of the predictions between the trees.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

_CHILD = r"""
import json, sys, time
import numpy as np
from solver import table as tm
from solver.modal import build_table
from solver.models import load_model
from solver.road import Road
from solver.road_id import RoadIdentifier

n_states, out = int(sys.argv[1]), sys.argv[2]
res = {}
for name in ("7dof", "fe"):
    tab = (build_table(load_model("full_car_7dof")) if name == "7dof"
           else tm.load(tm.default_table_path()))
    rid = RoadIdentifier(tab, Road.from_class("B"))
    t = 0.02 * np.arange(1, n_states + 6)
    v = 12.0 + 0.5 * t
    dt = []
    for k in range(t.size):
        t0 = time.perf_counter()
        rid.on_state(t[k], v[k], 0.5)
        dt.append(time.perf_counter() - t0)
    p = RoadIdentifier(tab, Road.from_class("B")).predictor
    tt = 0.1 * np.arange(1, 301)
    vv = 15 + 8 * np.sin(2 * np.pi * tt / 12)
    aa = 8 * 2 * np.pi / 12 * np.cos(2 * np.pi * tt / 12)
    pred = [p.update(tt[k], vv[k], aa[k] if k >= 150 else None) for k in range(tt.size)]
    res[name] = {"median_s": float(np.median(dt[5:])), "pred": pred}
json.dump(res, open(out, "w"))
"""


def _run(tree: str, n_states: int) -> dict:
    with tempfile.NamedTemporaryFile(suffix=".json") as fh:
        env = dict(os.environ, PYTHONPATH=tree, OPENBLAS_NUM_THREADS="1")
        subprocess.run([sys.executable, "-c", _CHILD, str(n_states), fh.name], env=env,
                       check=True, cwd=tree)
        with open(fh.name) as f:
            return json.load(f)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tree_a")
    ap.add_argument("tree_b")
    ap.add_argument("--rounds", type=int, default=4, help="A/B pairs (default 4)")
    ap.add_argument("--states", type=int, default=400, help="timed states per run")
    args = ap.parse_args(argv)
    import numpy as np

    runs = {"A": [], "B": []}
    for r in range(args.rounds):
        for side, tree in (("A", args.tree_a), ("B", args.tree_b)):
            runs[side].append(_run(tree, args.states))
            row = runs[side][-1]
            print(f"round {r + 1} {side}: " + "  ".join(
                f"{k} {row[k]['median_s'] * 1e6:7.1f} us/state" for k in ("7dof", "fe")),
                flush=True)
    for k in ("7dof", "fe"):
        med = {s: float(np.median([x[k]["median_s"] for x in runs[s]])) for s in runs}
        a, b = (np.array(runs[s][0][k]["pred"]) for s in ("A", "B"))
        rel = float(np.max(np.abs(a - b) / np.abs(a)))
        print(f"{k}: median over rounds A {med['A'] * 1e6:.1f} us, B {med['B'] * 1e6:.1f} us "
              f"(A/B {med['A'] / med['B']:.2f}x); prediction max relative difference {rel:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
