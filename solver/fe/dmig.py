"""DMIG matrices selected by K2GG, M2GG, B2GG: direct g-set stiffness, mass and damping.

Each DMIG lists terms (column grid/component, row grid/component, value). Matrix form 6
(symmetric) gives one triangle, mirrored here; form 1 (square) is used as written; other
forms are refused. Terms on grids or scalar points outside the model are errors naming the
matrix. The case control's scale factors (``K2GG = 1.2*KAAX``) and PARAM CK2/CM2/CB2
multiply the matrices; WTMASS does not apply to M2GG (as in Nastran).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["dmig_gset"]


def _slots(gc, index, spoints, name):
    out = np.empty(len(gc), dtype=np.int64)
    for k, (g, c) in enumerate(np.asarray(gc, dtype=np.int64).reshape(-1, 2)):
        if int(g) not in index:
            raise ValueError(f"DMIG {name}: grid {int(g)} is not in the model")
        c = int(c)
        if int(g) in spoints:
            c = 1 if c in (0, 1) else -1
        if not 1 <= c <= 6:
            raise ValueError(f"DMIG {name}: grid {int(g)} component {c} is not 1..6")
        out[k] = 6 * index[int(g)] + c - 1
    return out


def dmig_gset(model, selection, grid_ids, scale: float = 1.0) -> sp.csr_matrix:
    """Sum of ``scale * factor * DMIG`` over ``selection`` [(factor, name), ...] as a
    (6 ng, 6 ng) csr matrix in the g-set numbering of ``grid_ids`` (CD components)."""
    n = 6 * len(grid_ids)
    total = sp.csr_matrix((n, n))
    index = {int(g): i for i, g in enumerate(grid_ids)}
    spoints = set(int(s) for s in model.spoints)
    for factor, name in selection:
        d = model.dmig[name]
        if not d.is_real:
            raise ValueError(f"DMIG {name}: complex matrices are not supported")
        form = int(d.matrix_form)
        if form not in (1, 6):
            raise ValueError(f"DMIG {name}: matrix form {form} is not supported (1 square, "
                             "6 symmetric)")
        cols = _slots(d.GCj, index, spoints, name)
        rows = _slots(d.GCi, index, spoints, name)
        vals = np.asarray(d.Real, dtype=float) * factor * scale
        A = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        if form == 6:
            A = A + A.T - sp.diags(A.diagonal())
        total = total + A
    return total.tocsr()
