"""Linear constraints (RBE2, RBE3, SPC) eliminated by a transformation u = T u_independent.

Constraint equations are rows ``u[d] = Σ_j c_j u[j]`` (a dependent DOF in terms of others,
which may themselves be dependent: chains are resolved). Single-point constraints fix DOFs
to zero; *prescribed* DOFs (road inputs) stay independent but are split off as inputs:

    u_all = T_f z + T_p u_p

with ``z`` the free DOFs and ``u_p`` the prescribed ones. Full DOF indices everywhere are
``6 * grid_index + (component - 1)`` in each grid's displacement (CD) system.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .elements import rigid_offset

__all__ = ["Constraint", "Reduction", "build_transformation", "rbe2_rows", "rbe3_rows"]


@dataclass
class Constraint:
    """u[dep] = coef @ u[indep] (full DOF indices); ``source`` names the card for errors."""

    dep: int
    indep: np.ndarray
    coef: np.ndarray
    source: str


@dataclass
class Reduction:
    """Result of constraint elimination: u_all = T_f z + T_p u_p."""

    T_f: sp.csr_matrix
    T_p: sp.csr_matrix
    free: np.ndarray        # full indices of the free DOFs (columns of T_f)
    prescribed: np.ndarray  # full indices of the prescribed DOFs (columns of T_p)
    dependent: np.ndarray   # full indices eliminated by constraint equations
    fixed: np.ndarray       # full indices fixed to zero


def _cd_block(beta: np.ndarray) -> np.ndarray:
    """6×6 map basic -> CD for one grid: u_cd = blockdiag(beta, beta) u_basic."""
    b = np.zeros((6, 6))
    b[:3, :3] = beta
    b[3:, 3:] = beta
    return b


def rbe2_rows(eid, gn, cm, gms, index, xyz, beta) -> list[Constraint]:
    """RBE2: components ``cm`` (e.g. "123456") of each dependent grid follow the rigid
    motion of the independent grid ``gn``. ``index``: grid id -> grid index; ``xyz`` (ng, 3)
    basic positions (m); ``beta`` (ng, 3, 3) rows = CD axes in basic."""
    rows = []
    n = index[gn]
    Tn = _cd_block(beta[n]).T  # CD -> basic for the independent grid
    comps = [int(c) - 1 for c in str(cm)]
    for gm in gms:
        m = index[gm]
        A = _cd_block(beta[m]) @ rigid_offset(xyz[m] - xyz[n]) @ Tn  # u_m,cd = A u_n,cd
        for c in comps:
            rows.append(Constraint(6 * m + c, 6 * n + np.arange(6), A[c].copy(),
                                   f"RBE2 {eid}"))
    return rows


def rbe3_rows(eid, refgrid, refc, groups, index, xyz, beta) -> list[Constraint]:
    """RBE3: the reference grid's components ``refc`` follow the weighted least-squares
    rigid-body fit of the independent grids' motions.

    ``groups``: list of (weight, components str, grid ids). Rotational components of the
    independent grids are weighted by w·Lc², Lc the mean distance of the independent grids
    from the reference grid, which makes the fit independent of the length unit. Raises
    ValueError when a requested reference component is not determined by the independent
    grids (e.g. rotation about the line through collinear grids).
    """
    r = index[refgrid]
    S_blocks, w_list, cols = [], [], []
    grids = [g for _, _, gs in groups for g in gs]
    dist = np.array([np.linalg.norm(xyz[index[g]] - xyz[r]) for g in grids])
    Lc = float(dist.mean()) if dist.size and dist.mean() > 0 else 1.0
    for wt, comps, gs in groups:
        cc = [int(c) - 1 for c in str(comps)]
        for g in gs:
            i = index[g]
            # motion of grid i (its CD) produced by a rigid motion of the reference (basic)
            Si = _cd_block(beta[i]) @ rigid_offset(xyz[i] - xyz[r])
            for c in cc:
                S_blocks.append(Si[c])
                w_list.append(wt * (Lc**2 if c >= 3 else 1.0))
                cols.append(6 * i + c)
    S = np.array(S_blocks)
    W = np.array(w_list)
    A = S.T @ (W[:, None] * S)
    # least-squares rigid motion of the reference (basic) = P @ u_indep
    evals, evecs = np.linalg.eigh(A)
    tol = 1e-10 * max(evals.max(), 1e-300)
    keep = evals > tol
    Ainv = (evecs[:, keep] / evals[keep]) @ evecs[:, keep].T
    P = _cd_block(beta[r]) @ Ainv @ S.T @ np.diag(W)  # reference in its CD
    null = _cd_block(beta[r]) @ evecs[:, ~keep]
    rows = []
    for c in (int(ch) - 1 for ch in str(refc)):
        if null.size and np.any(np.abs(null[c]) > 1e-8):
            raise ValueError(f"RBE3 {eid}: reference component {c + 1} of grid {refgrid} is "
                             "not determined by the independent grids and components")
        rows.append(Constraint(6 * r + c, np.array(cols), P[c].copy(), f"RBE3 {eid}"))
    return rows


def build_transformation(ndof: int, constraints: list[Constraint], fixed, prescribed,
                         max_chain: int = 200) -> Reduction:
    """Eliminate constraint equations and single-point constraints.

    Parameters
    ----------
    ndof : number of full DOFs.
    constraints : dependent-DOF equations (RBE2/RBE3 rows).
    fixed : full indices fixed to zero (SPC, GRID PS, AUTOSPC).
    prescribed : full indices kept as inputs (road grids); a prescribed DOF also listed in
        ``fixed`` is prescribed, not fixed.
    max_chain : longest chain of dependent-on-dependent equations resolved.
    """
    prescribed = np.unique(np.asarray(prescribed, dtype=int))
    fixed = np.setdiff1d(np.unique(np.asarray(fixed, dtype=int)), prescribed)
    deps = np.array([c.dep for c in constraints], dtype=int)
    if deps.size:
        u, cnt = np.unique(deps, return_counts=True)
        if np.any(cnt > 1):
            d = u[cnt > 1][0]
            src = [c.source for c in constraints if c.dep == d]
            raise ValueError(f"DOF (grid index {d // 6}, component {d % 6 + 1}) is dependent "
                             f"in more than one rigid element: {src}")
        for name, s in (("single-point constrained", fixed), ("a road input", prescribed)):
            bad = np.intersect1d(deps, s)
            if bad.size:
                src = [c.source for c in constraints if c.dep == bad[0]]
                raise ValueError(f"DOF (grid index {bad[0] // 6}, component {bad[0] % 6 + 1}) "
                                 f"is dependent in {src} and also {name}")
    is_dep = np.zeros(ndof, dtype=bool)
    is_dep[deps] = True
    indep = np.flatnonzero(~is_dep)
    pos = -np.ones(ndof, dtype=int)
    pos[deps] = np.arange(deps.size)
    ipos = -np.ones(ndof, dtype=int)
    ipos[indep] = np.arange(indep.size)
    rows, cols, vals = [], [], []
    for k, c in enumerate(constraints):
        rows.append(np.full(c.indep.size, k))
        cols.append(c.indep)
        vals.append(c.coef)
    if constraints:
        r = np.concatenate(rows)
        cidx = np.concatenate(cols)
        v = np.concatenate(vals)
        nz = v != 0
        r, cidx, v = r[nz], cidx[nz], v[nz]
        dd = is_dep[cidx]
        A = sp.csr_matrix((v[dd], (r[dd], pos[cidx[dd]])), shape=(deps.size, deps.size))
        H = sp.csr_matrix((v[~dd], (r[~dd], ipos[cidx[~dd]])), shape=(deps.size, indep.size))
        X = H.copy()
        Ak = A.copy()
        for _ in range(max_chain):
            if Ak.nnz == 0:
                break
            X = H + A @ X
            Ak = A @ Ak
            Ak.eliminate_zeros()
        else:
            raise ValueError("rigid elements form a cycle of dependent DOFs")
    else:
        X = sp.csr_matrix((0, indep.size))
    T = sp.vstack([sp.identity(indep.size, format="csr"), X]).tocsr()
    order = np.concatenate([indep, deps])
    perm = np.empty(ndof, dtype=int)
    perm[order] = np.arange(ndof)
    T = T[perm]  # rows back to full DOF order
    col_free = ~np.isin(indep, fixed) & ~np.isin(indep, prescribed)
    col_pres = np.isin(indep, prescribed)
    missing = np.setdiff1d(prescribed, indep[col_pres])
    if missing.size:
        raise ValueError(f"road input DOF (grid index {missing[0] // 6}) is not independent")
    T_f = T[:, np.flatnonzero(col_free)].tocsr()
    p_cols = np.flatnonzero(col_pres)
    # order the prescribed columns as the caller's sorted unique prescribed list
    T_p = T[:, p_cols].tocsr()
    return Reduction(T_f, T_p, indep[col_free], indep[p_cols], deps, np.intersect1d(indep, fixed))
