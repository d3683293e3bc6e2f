"""Mass elements beyond CONM2: CONM1 (a general 6×6 mass matrix) and scalar masses (CMASS1-4).

All batched; units kg, kg·m, kg·m² (times PARAM WTMASS, applied by the assembler with every
other mass term, as Nastran does).
"""

from __future__ import annotations

import numpy as np

__all__ = ["conm1_matrices", "conm1_from_fields", "scalar_mass_matrices"]


def conm1_from_fields(m) -> np.ndarray:
    """Symmetric (E, 6, 6) from the 21 lower-triangle fields of CONM1, row by row
    (M11; M21 M22; M31 M32 M33; ...; M61 ... M66), blanks 0."""
    m = np.asarray(m, dtype=float).reshape(-1, 21)
    out = np.zeros((m.shape[0], 6, 6))
    rows, cols = np.tril_indices(6)
    out[:, rows, cols] = m
    out[:, cols, rows] = m
    return out


def conm1_matrices(M6, R) -> np.ndarray:
    """CONM1 mass matrices in the basic system.

    Parameters
    ----------
    M6 : (E, 6, 6) mass matrix in the card's CID axes (translations then rotations).
    R : (E, 3, 3) rows = CID axes in basic (identity for the basic system).

    Returns
    -------
    (E, 6, 6) Tᵀ M6 T with T = blockdiag(R, R), so that u_cid = T u_basic.
    """
    R = np.asarray(R, dtype=float)
    T = np.zeros(R.shape[:1] + (6, 6))
    T[:, :3, :3] = R
    T[:, 3:, 3:] = R
    return np.transpose(T, (0, 2, 1)) @ np.asarray(M6, dtype=float) @ T


def scalar_mass_matrices(m, two_ended: bool) -> np.ndarray:
    """CMASS scalar masses m (E,) kg: ``[[m, -m], [-m, m]]`` between two DOFs (Nastran's
    scalar mass acts on the relative motion) or ``[[m]]`` on one (grounded)."""
    m = np.asarray(m, dtype=float)
    if not two_ended:
        return m[:, None, None].copy()
    return m[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]])
