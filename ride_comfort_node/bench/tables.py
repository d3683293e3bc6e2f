"""The tables the benchmarks run on: the lumped 7-DOF, a synthetic many-mode one, the full vehicle."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import solver
from solver import table as table_mod
from solver.fe.generator import generate_vehicle
from solver.fe.reduce import table_from_bdf
from solver.modal import build_table
from solver.models import load_model
from solver.table import PoleResidueTable

__all__ = ["full_vehicle_table", "seven_dof_table", "synthetic_table"]


def seven_dof_table():
    """The lumped 7-DOF table (all modes in 0.1-15 Hz, residual correction), as the node uses."""
    return build_table(load_model("full_car_7dof"))


def synthetic_table(n_modes: int = 60, seed: int = 0, like=None):
    """A random stable pole-residue table with ``n_modes`` conjugate pole pairs and the six seat
    acceleration outputs (driver/passenger x, y, z with their ISO weightings).

    For *evaluation cost* only (the numbers it gives are meaningless as comfort figures): the
    cost of the per-state path depends on the shapes (poles, outputs, inputs), not the values.
    Natural frequencies are log-spaced over 0.5-30 Hz, damping ratios 1-20 %; input geometry
    is that of ``like`` (default the 7-DOF car).
    """
    like = like or seven_dof_table()
    rng = np.random.default_rng(seed)
    fn = np.geomspace(0.5, 30.0, n_modes)
    zeta = rng.uniform(0.01, 0.2, n_modes)
    wn = 2 * np.pi * fn
    lam = -zeta * wn + 1j * wn * np.sqrt(1 - zeta**2)
    outputs = []
    for seat in ("driver_seat", "passenger_seat"):
        for axis, w in (("z", "Wk"), ("x", "Wd"), ("y", "Wd")):
            outputs.append({"name": f"{seat}.{axis}", "quantity": "acceleration",
                            "unit": "m/s^2", "location": seat, "axis": axis, "weighting": w,
                            "factor": 1.0})
    n_out, n_in = len(outputs), 4
    # acceleration per road displacement ~ wn^2 near resonance: scale residues accordingly
    r_up = (rng.standard_normal((n_modes, n_out, n_in)) + 1j * rng.standard_normal(
        (n_modes, n_out, n_in))) * (wn**2 * 0.05)[:, None, None]
    poles = np.concatenate([lam, lam.conj()])
    residues = np.concatenate([r_up, r_up.conj()])
    direct = np.zeros((3, n_out, n_in))
    return PoleResidueTable(list(like.inputs), like.input_positions_m, outputs,
                            {"source": "ride_comfort_node.bench.tables.synthetic_table",
                             "n_modes": n_modes, "seed": seed,
                             "note": "random stable table for evaluation-cost benchmarks only"},
                            poles=poles, residues=residues, direct=direct)


def full_vehicle_table(density: float = 5.0):
    """(table, label, note): the bundled full-vehicle table if the package ships one, else one
    built now from the FE generator (``solver.fe``) at ``density`` elements/m."""
    candidates = [Path(table_mod.default_table_path())]
    data = Path(solver.__file__).parent / "data"  # the package's own data, wherever installed
    candidates += sorted(p for p in data.rglob("*.npz") if "7dof" not in p.name)
    for p in candidates:
        if p.is_file():
            t = table_mod.load(p)
            if t.transient_ok:  # a pole-residue table (a tabulated one has no modes)
                return t, "full-vehicle", f"bundled table {p.name}"
    with tempfile.TemporaryDirectory(prefix="rc-bench-fv-") as tmp:
        deck = generate_vehicle(density)
        bdf, _ = deck.write(Path(tmp) / "vehicle.bdf")
        t = table_from_bdf(bdf)
    return t, "full-vehicle", (f"no bundled table: built now by solver.fe from "
                               f"generate_vehicle(density={density:g}) ({deck.n_dof:,} DOF, "
                               f"{len(t.modes)} modes kept, {t.n_out} outputs)")
