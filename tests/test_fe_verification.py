"""Verification of the FE path (solver.fe) against published and closed-form references.

Each case prints its per-mode relative errors (run ``pytest -s`` to see them).
"""

from __future__ import annotations

import numpy as np
import pytest
from pyNastran.bdf.bdf import BDF

from solver.fe.assemble import assemble
from solver.fe.eigen import solve_modes


def _report(case, f, ref):
    err = (np.asarray(f) / np.asarray(ref) - 1) * 100
    print(f"\n{case}: " + ", ".join(f"{a:.4f} Hz (ref {b:.4f}, {e:+.2f} %)"
                                    for a, b, e in zip(f, ref, err)))
    return err


def _plate_bdf(n: int, path) -> None:
    m = BDF(debug=None)
    L = 10.0
    for j in range(n + 1):
        for i in range(n + 1):
            m.add_grid(1 + i + j * (n + 1), [L * i / n, L * j / n, 0.0])
    for j in range(n):
        for i in range(n):
            g = 1 + i + j * (n + 1)
            m.add_cquad4(1 + i + j * n, 1, [g, g + 1, g + n + 2, g + n + 1])
    m.add_pshell(1, mid1=1, t=0.05, mid2=1)
    m.add_mat1(1, 200e9, None, 0.3, rho=8000.0)
    m.write_bdf(str(path))


def test_nafems_fv12_free_square_plate(tmp_path):
    """NAFEMS FV12: free thin square plate 10 x 10 x 0.05 m, E 200 GPa, nu 0.3,
    rho 8000 kg/m^3. Reference modes 4-9 (NAFEMS, thin-plate theory): 1.622, 2.360, 2.922,
    4.233, 4.233, 7.416 Hz. 16 x 16 CQUAD4 (MITC4), consistent mass; tolerance 2 %
    (the Mindlin elements converge to ~0.8 % below the thin-plate value for modes 7-8)."""
    path = tmp_path / "fv12.bdf"
    _plate_bdf(16, path)
    fe = assemble(path)
    modes = solve_modes(fe.K, fe.M, fmax_hz=8.0)
    f = modes.freq_hz
    assert f.size >= 12
    # six rigid-body modes, well separated from the first elastic one
    assert np.all(f[:6] < 1e-3 * f[6])
    ref = np.array([1.622, 2.360, 2.922, 4.233, 4.233, 7.416])
    err = _report("FV12", f[6:12], ref)
    assert np.all(np.abs(err) < 2.0)
