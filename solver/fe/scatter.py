"""Element matrices (batched arrays) -> global sparse matrices, without per-element objects.

Every element family hands over, per batch of E elements, a DOF map ``dofs`` (E, k) of full
DOF indices and element matrices (E, k, k). :class:`SparseAccumulator` scatters them in
chunks straight into COO arrays (int32 indices when they fit), compresses each chunk to CSR
(summing duplicates) and merges the compressed parts geometrically, so the temporary memory
is bounded by one chunk plus about twice the final matrix, independent of the element count.

:func:`rotate_to_cd` turns element matrices from the basic system into the grids'
displacement (CD) systems, element by element, which is the block-diagonal transformation
``Tᵀ K T`` applied before the scatter instead of to the assembled matrix.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["CHUNK_ENTRIES", "SparseAccumulator", "chunks", "node_dofs", "rotate_to_cd"]

#: Matrix entries per scatter chunk (about 32 MB of float64 per matrix kind).
CHUNK_ENTRIES = 1 << 22


def node_dofs(nodes: np.ndarray, components=range(6)) -> np.ndarray:
    """Full DOF indices (E, nn·nc) of grid indices ``nodes`` (E, nn): for each node in turn
    the components (0-based, 0..5) listed, ``6 * node + component``."""
    nodes = np.asarray(nodes, dtype=np.int64)
    comp = np.asarray(list(components), dtype=np.int64)
    return (6 * nodes[..., None] + comp).reshape(nodes.shape[0], -1)


def chunks(n_elements: int, k: int, budget: int = CHUNK_ENTRIES):
    """Slices over ``n_elements`` elements of k×k matrices, each at most ``budget`` entries
    (at least one element per slice)."""
    step = max(1, budget // max(k * k, 1))
    for start in range(0, n_elements, step):
        yield slice(start, min(start + step, n_elements))


def rotate_to_cd(mat: np.ndarray, beta_blocks: np.ndarray) -> np.ndarray:
    """Element matrices (E, k, k) in basic -> in the grids' CD systems.

    ``beta_blocks`` (E, k/3, 3, 3): for each consecutive 3-DOF block of the element (a
    node's translations or rotations) the rows of that node's CD axes in basic (``beta``),
    so that u_cd = beta u_basic and K_cd = Tᵀ K_basic T with T = blockdiag(betaᵀ).
    """
    e, k, _ = mat.shape
    nb = k // 3
    m = mat.reshape(e, nb, 3, nb, 3)
    # K_cd[i b, j d] = Σ_ac beta_i[b, a] K[i a, j c] beta_j[d, c]
    m = np.einsum("eiba,eiajc->eibjc", beta_blocks, m)
    m = np.einsum("eibjc,ejdc->eibjd", m, beta_blocks)
    return m.reshape(e, k, k)


class SparseAccumulator:
    """Sum of scattered element blocks as one square CSR matrix of order ``n``.

    Chunks arrive as (dofs (E, k), mats (E, k, k)); each is compressed to CSR at once
    (duplicates summed). Parts are merged whenever their entries exceed the merged base,
    which keeps the total work linear in the number of entries (like a growing array).
    """

    def __init__(self, n: int):
        self.n = int(n)
        self._index = np.int32 if self.n < 2**31 - 1 else np.int64
        self._base: sp.csr_matrix | None = None
        self._parts: list[sp.csr_matrix] = []
        self._pending = 0

    def add(self, dofs: np.ndarray, mats: np.ndarray) -> None:
        """Add element blocks: ``dofs`` (E, k) full DOF indices, ``mats`` (E, k, k)."""
        dofs = np.asarray(dofs)
        e, k = dofs.shape
        if e == 0:
            return
        d = dofs.astype(self._index, copy=False)
        vals = np.asarray(mats, dtype=float).reshape(-1)
        keep = vals != 0  # element matrices are sparse too (zero couplings are not stored)
        rows = np.repeat(d, k, axis=1).ravel()[keep]
        cols = np.tile(d, (1, k)).ravel()[keep]
        part = sp.csr_matrix((vals[keep], (rows, cols)), shape=(self.n, self.n))
        part.sum_duplicates()
        self._parts.append(part)
        self._pending += part.nnz
        if self._pending > max(self._base.nnz if self._base is not None else 0, 1 << 20):
            self._merge()

    def _merge(self) -> None:
        mats = ([self._base] if self._base is not None else []) + self._parts
        self._parts, self._pending = [], 0
        if not mats:
            return
        if len(mats) == 1:
            mats[0].eliminate_zeros()
            self._base = mats[0]
            return
        rows = np.concatenate([np.repeat(np.arange(self.n, dtype=self._index),
                                         np.diff(m.indptr)) for m in mats])
        cols = np.concatenate([m.indices.astype(self._index, copy=False) for m in mats])
        vals = np.concatenate([m.data for m in mats])
        del mats
        base = sp.csr_matrix((vals, (rows, cols)), shape=(self.n, self.n))
        base.sum_duplicates()
        base.eliminate_zeros()
        self._base = base

    def tocsr(self) -> sp.csr_matrix:
        """The accumulated matrix (n, n), canonical CSR (sorted indices, no duplicates)."""
        self._merge()
        if self._base is None:
            return sp.csr_matrix((self.n, self.n))
        return self._base
