"""MPC/MPCADD equations and the rigid elements RBAR and RROD as constraint rows.

Rows are :class:`~solver.fe.constraints.Constraint` (``u[dep] = coef @ u[indep]``, full DOF
indices in each grid's CD system), eliminated with the RBE2/RBE3 rows by
:func:`~solver.fe.constraints.build_transformation`.

* MPC ``Σ A_j u_j = 0``: the first term is dependent, ``u_1 = −Σ_{j>1} (A_j / A_1) u_j``
  (components in CD; 0 or blank for a scalar point).
* RBAR with all six independent DOFs at one end and the dependent ones at the other (the
  form pre-processors write: CNA = 123456, CMB = any, CNB = CMA = blank, or mirrored) is
  the RBE2 of that end; other splits of the independent DOFs are refused with the card id.
* RROD: the length between GA and GB is rigid; the one dependent translation (CMA or CMB)
  follows ``e·(u_B − u_A) = 0`` with e the unit vector from A to B.
* RSPLINE: the listed components of the dependent grids follow an elastic beam through
  the grids (:func:`rspline_rows`): a thin-walled circular tube of diameter
  D = DBYL · (sum of the segment lengths), Timoshenko (shear area A/2, ν = 0.3), loaded only
  at its independent grids (blank components; the first and last grid must be
  independent). E cancels; D/L sets how much shear softens the interpolation. Nastran
  does not publish its tube's section, so this is our reading of "elastic tube".
"""

from __future__ import annotations

import numpy as np

from .constraints import Constraint, rbe2_rows
from .elements import beam_matrices

__all__ = ["mpc_rows", "rbar_rows", "rbe1_rows", "rrod_rows", "rspline_rows"]


def _slot(index, spoints, g, c, what):
    if g not in index:
        raise ValueError(f"{what}: grid {g} is not in the model")
    c = int(c or 0)
    if g in spoints:
        if c not in (0, 1):
            raise ValueError(f"{what}: scalar point {g} has component 0, got {c}")
        return 6 * index[g]
    if not 1 <= c <= 6:
        raise ValueError(f"{what}: grid {g} needs a component 1..6, got {c}")
    return 6 * index[g] + c - 1


def mpc_rows(cards, index, spoints=()) -> list[Constraint]:
    """Rows of MPC cards (pyNastran objects with ``nodes``, ``components``, ``coefficients``)."""
    rows = []
    for card in cards:
        what = f"MPC {card.conid}"
        terms = [(_slot(index, spoints, g, c, what), float(a))
                 for g, c, a in zip(card.nodes, card.components, card.coefficients)]
        (dep, a0), rest = terms[0], terms[1:]
        if a0 == 0:
            raise ValueError(f"{what}: the first (dependent) coefficient is zero")
        if not rest:
            raise ValueError(f"{what}: a single term fixes the DOF; use an SPC")
        rows.append(Constraint(dep, np.array([d for d, _ in rest]),
                               np.array([-a / a0 for _, a in rest]), what))
    return rows


def rbar_rows(e, index, xyz, beta) -> list[Constraint]:
    """RBAR as the RBE2 of its independent end (see the module docstring)."""
    cna, cnb = str(e.cna or ""), str(e.cnb or "")
    cma, cmb = str(e.cma or ""), str(e.cmb or "")
    full = set("123456")
    if set(cna) == full and not cnb and not cma:
        return rbe2_rows(e.eid, e.ga, cmb or "123456", [e.gb], index, xyz, beta)
    if set(cnb) == full and not cna and not cmb:
        return rbe2_rows(e.eid, e.gb, cma or "123456", [e.ga], index, xyz, beta)
    raise ValueError(f"RBAR {e.eid}: only CNA = 123456 with dependent CMB (or the mirror) is "
                     f"supported, got CNA {cna or '-'} CNB {cnb or '-'} CMA {cma or '-'} "
                     f"CMB {cmb or '-'}")


def rbe1_rows(e, index, xyz, beta) -> list[Constraint]:
    """RBE1 whose independent DOFs are all six of one grid (GN1, CN1 = 123456): each UM grid's
    listed components follow that grid rigidly, as an RBE2. Other splits are refused."""
    gn, cn = list(e.Gni), [str(c) for c in e.Cni]
    if len(gn) != 1 or set(cn[0]) != set("123456"):
        raise ValueError(f"RBE1 {e.eid}: only one independent grid with CN 123456 is "
                         f"supported, got {', '.join(f'{g}:{c}' for g, c in zip(gn, cn))}")
    rows = []
    for gm, cm in zip(e.Gmi, e.Cmi):
        rows += rbe2_rows(e.eid, gn[0], str(cm), [gm], index, xyz, beta)
    for r in rows:
        r.source = f"RBE1 {e.eid}"
    return rows


def rrod_rows(e, index, xyz, beta) -> list[Constraint]:
    """RROD: one dependent translation (CMA at GA or CMB at GB) keeping the length."""
    ga, gb = (int(g) for g in e.nodes[:2])
    ia, ib = index[ga], index[gb]
    d = xyz[ib] - xyz[ia]
    L = np.linalg.norm(d)
    if L <= 0:
        raise ValueError(f"RROD {e.eid}: GA and GB coincide")
    n = d / L
    ea, eb = beta[ia] @ n, beta[ib] @ n          # the axis in each grid's CD
    cma, cmb = int(e.cma or 0), int(e.cmb or 0)
    if (cma == 0) == (cmb == 0) or max(cma, cmb) > 3:
        raise ValueError(f"RROD {e.eid}: exactly one of CMA, CMB must name a translation 1-3")
    # e·u_B − e·u_A = 0 in CD components: Σ eb_k u_B,k − Σ ea_k u_A,k = 0
    terms = [(6 * ib + k, eb[k]) for k in range(3)] + [(6 * ia + k, -ea[k]) for k in range(3)]
    dep = 6 * (ib if cmb else ia) + (cmb or cma) - 1
    a0 = dict(terms)[dep]
    if abs(a0) < 1e-6:
        raise ValueError(f"RROD {e.eid}: the dependent component is perpendicular to the rod")
    rest = [(j, a) for j, a in terms if j != dep and a != 0.0]
    return [Constraint(dep, np.array([j for j, _ in rest]), np.array([-a / a0 for _, a in rest]),
                       f"RROD {e.eid}")]


def _cd6(b):
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = b
    return out


def rspline_rows(e, index, xyz, beta) -> list[Constraint]:
    """RSPLINE: each dependent grid's listed components (in its CD) as the static response
    of the spline tube (see the module docstring) to the six motions of every independent
    grid (in theirs)."""
    what = f"RSPLINE {e.eid}"
    grids = [int(e.independent_nid)] + [int(g) for g in e.dependent_nids]
    comps = [""] + [str(c or "").strip() for c in e.dependent_components]
    if comps[-1]:
        raise ValueError(f"{what}: the last grid {grids[-1]} must be independent (blank "
                         "component)")
    for g in grids:
        if g not in index:
            raise ValueError(f"{what}: grid {g} is not in the model")
    idx = np.array([index[g] for g in grids])
    P = xyz[idx]
    d = np.diff(P, axis=0)
    seg = np.linalg.norm(d, axis=1)
    if np.any(seg <= 0):
        raise ValueError(f"{what}: two consecutive grids coincide")
    D = float(e.diameter_ratio if e.diameter_ratio is not None else 0.1) * seg.sum()
    if not D > 0:
        raise ValueError(f"{what}: DBYL must be > 0")
    A, nu = 1.0, 0.3                                # thin tube: A = π D t, t cancels
    inertia = A * D**2 / 8
    n = len(grids)
    # orientation vectors: any direction not along each segment
    ref = np.eye(3)[np.argmin(np.abs(d / seg[:, None]), axis=1)]
    K, _ = beam_matrices(P[:-1], P[1:], ref, A, inertia, inertia, 2 * inertia, 1.0,
                         1.0 / (2 * (1 + nu)), 0.0, 0.0, 0.5, 0.5)
    Kg = np.zeros((6 * n, 6 * n))
    for k in range(n - 1):
        Kg[6 * k:6 * k + 12, 6 * k:6 * k + 12] += K[k]
    ind = [k for k, c in enumerate(comps) if not c]
    dep = [k for k, c in enumerate(comps) if c]
    if not dep:
        return []
    di = np.concatenate([np.arange(6 * k, 6 * k + 6) for k in dep])
    bi = np.concatenate([np.arange(6 * k, 6 * k + 6) for k in ind])
    try:
        G = -np.linalg.solve(Kg[np.ix_(di, di)], Kg[np.ix_(di, bi)])   # basic -> basic
    except np.linalg.LinAlgError as exc:
        raise ValueError(f"{what}: the spline is singular (collinear grids need at least "
                         "two independent grids)") from exc
    Tb = np.zeros((6 * len(ind), 6 * len(ind)))
    for j, k in enumerate(ind):
        Tb[6 * j:6 * j + 6, 6 * j:6 * j + 6] = _cd6(beta[idx[k]]).T   # CD -> basic
    cols = np.concatenate([6 * idx[k] + np.arange(6) for k in ind])
    rows = []
    for j, k in enumerate(dep):
        A6 = _cd6(beta[idx[k]]) @ G[6 * j:6 * j + 6] @ Tb            # CD of k <- CDs
        for ch in comps[k]:
            c = int(ch) - 1
            if not 0 <= c <= 5:
                raise ValueError(f"{what}: component {ch} of grid {grids[k]}")
            rows.append(Constraint(6 * idx[k] + c, cols.copy(), A6[c].copy(), what))
    return rows
