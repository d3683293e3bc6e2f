#!/usr/bin/env python
"""Write the bundled FE vehicle models, or a large generated one, and optionally check them.

    python scripts/make_fe_models.py                     # bundled: solver/data/fe/7dof.bdf,
                                                         #   full_vehicle.bdf (+ .toml sidecars)
    python scripts/make_fe_models.py --out big.bdf --dof 300000   # a large model elsewhere
    python scripts/make_fe_models.py --out m.bdf --density 20 --check

``--check`` assembles the model, solves its modes up to ``--fmax`` Hz and prints each mode
with its design label (bounce, pitch, roll, seat, powertrain, wheel hop, torsion, bending...).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from solver.fe.assemble import assemble  # noqa: E402 - after the sys.path set-up
from solver.fe.eigen import solve_modes  # noqa: E402
from solver.fe.generator import (  # noqa: E402
    classify_vehicle_modes,
    density_for_dof,
    generate_vehicle,
    write_seven_dof,
)

BUNDLED_DENSITY = 5.0   # elements per metre: a few thousand DOF, fast tests


def check(path: Path, deck, fmax_hz: float) -> None:
    t0 = time.perf_counter()
    roads = [(g, 3) for g in deck.params["grid_base"] + 31 + np.arange(4)]
    fe = assemble(path, prescribed=roads)
    t1 = time.perf_counter()
    modes = solve_modes(fe.K, fe.M, fmax_hz=fmax_hz, progress=True)
    t2 = time.perf_counter()
    print(f"{deck.n_dof} DOF ({fe.n_free} free), design mass {deck.mass_kg:.1f} kg; "
          f"assemble {t1 - t0:.1f} s, modes to {fmax_hz:g} Hz {t2 - t1:.1f} s")
    for c in classify_vehicle_modes(fe, modes.freq_hz, modes.phi, deck.params):
        if c["label"] != "local":
            print(f"  mode {c['mode']:3d} {c['freq_hz']:7.2f} Hz  {c['label']}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write one generated vehicle BDF here "
                    "(sidecar .toml beside it) instead of the bundled models")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--density", type=float, help="mesh density, elements per metre (1..100)")
    g.add_argument("--dof", type=int, help="target DOF count (picks the density)")
    ap.add_argument("--check", action="store_true", help="solve and label the modes")
    ap.add_argument("--fmax", type=float, default=40.0, help="cut-off for --check, Hz")
    args = ap.parse_args(argv)

    if args.out is None:
        data = ROOT / "solver" / "data" / "fe"
        print("wrote", *write_seven_dof(data))
        density = args.density or BUNDLED_DENSITY
        out = data / "full_vehicle.bdf"
    else:
        density = args.density or (density_for_dof(args.dof) if args.dof else BUNDLED_DENSITY)
        out = args.out
    t0 = time.perf_counter()
    deck = generate_vehicle(density)
    paths = deck.write(out)
    print(f"wrote {paths[0]} and {paths[1]}: density {density:g}/m, {deck.n_grids} grids, "
          f"{deck.n_dof} DOF, {deck.n_elements} elements, {deck.mass_kg:.1f} kg, "
          f"{paths[0].stat().st_size / 1e6:.2f} MB in {time.perf_counter() - t0:.2f} s")
    if args.check:
        check(paths[0], deck, args.fmax)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
