"""Nastran bulk data -> sparse stiffness K, mass M and viscous damping B.

The BDF is read by pyNastran (small/large/free field, continuations, INCLUDE). Every grid
carries six DOFs in its displacement coordinate system CD (rectangular systems only), full
index ``6 * grid_index + component - 1`` with grids sorted by id — the same convention as
Nastran's g-set. Element matrices are formed in the basic system and rotated to CD.

Supported cards: GRID, CORD1R/CORD2R (CD and CP; CP may also be CORD1C/2C/1S/2S), CONM2,
CELAS1/CELAS2/PELAS, CDAMP1/CDAMP2/PDAMP, CBUSH/PBUSH (K, B), CBAR/PBAR/PBARL,
CBEAM/PBEAM/PBEAML (BOX, TUBE, BAR, ROD, I), CQUAD4/CTRIA3/PSHELL, CHEXA/CPENTA/CTETRA
(linear)/PSOLID, MAT1, RBE2, RBE3, SPC/SPC1/SPCADD, PARAM (WTMASS and COUPMASS honoured,
others ignored), EIGRL/EIGR (ignored: the cut-off is given to the eigensolver). Any other card
raises ValueError listing each unsupported card with its count.

Mass: ``mass="consistent"`` (default unless PARAM COUPMASS ≤ 0 says lumped) or
``"lumped"``; PARAM WTMASS multiplies every mass term (structural and CONM2).
Structural damping (GE, PARAM G) is not converted to viscous damping.
"""

from __future__ import annotations

import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from . import elements as el
from .constraints import Constraint, Reduction, build_transformation, rbe2_rows, rbe3_rows

__all__ = ["SUPPORTED_CARDS", "FEModel", "assemble", "dof_index", "read_model"]

SUPPORTED_CARDS = frozenset(["GRID", "CORD1R", "CORD2R", "CORD1C", "CORD2C", "CORD1S", "CORD2S", "CONM2", "CELAS1", "CELAS2", "PELAS", "CDAMP1", "CDAMP2", "PDAMP", "CBUSH", "PBUSH", "CBAR", "PBAR", "PBARL", "CBEAM", "PBEAM", "PBEAML", "CQUAD4", "CTRIA3", "PSHELL", "CHEXA", "CPENTA", "CTETRA", "PSOLID", "MAT1", "RBE2", "RBE3", "SPC", "SPC1", "SPCADD", "PARAM", "EIGRL", "EIGR", "ENDDATA"])

_RECT = ("CORD1R", "CORD2R")


@dataclass
class FEModel:
    """Assembled FE model reduced to the free DOFs (``z``) plus prescribed inputs (``u_p``).

    ``M z'' + B z' + K z = -(M_fp u_p'' + B_fp u_p' + K_fp u_p)``, full DOFs
    ``u_all = T_f z + T_p u_p``. Units SI (N/m, kg, N·s/m; rotations rad).

    Attributes:
        K, M, B: (nf, nf) csr free-free matrices.
        K_fp, B_fp, M_fp: (nf, np) coupling to the prescribed DOFs.
        red: the constraint :class:`~solver.fe.constraints.Reduction`.
        grid_ids: (ng,) sorted grid ids; xyz: (ng, 3) basic positions (m);
        beta: (ng, 3, 3) rows = CD axes in basic.
        grounded: element id -> (full DOF index, stiffness N/m, damping N·s/m) of scalar
            springs/dampers with one grounded end.
        info: counts of cards, DOFs, AUTOSPC'd DOFs, mass option, WTMASS.
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    B: sp.csr_matrix
    K_fp: sp.csr_matrix
    B_fp: sp.csr_matrix
    M_fp: sp.csr_matrix
    red: Reduction
    grid_ids: np.ndarray
    xyz: np.ndarray
    beta: np.ndarray
    grounded: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    K_all: sp.csr_matrix | None = None
    M_all: sp.csr_matrix | None = None
    B_all: sp.csr_matrix | None = None

    @property
    def n_free(self) -> int:
        return self.K.shape[0]

    def dof(self, grid: int, component: int) -> int:
        """Full DOF index of (grid id, component 1..6)."""
        return dof_index(self.grid_ids, grid, component)

    def free_row(self, grid: int, component: int) -> np.ndarray:
        """Dense row r (nf,) with u(grid, component) = r @ z + (T_p row) @ u_p."""
        return np.asarray(self.red.T_f[self.dof(grid, component)].toarray()).ravel()


def dof_index(grid_ids: np.ndarray, grid: int, component: int) -> int:
    """Full DOF index ``6 * grid_index + component - 1``; ValueError for unknown ids."""
    i = int(np.searchsorted(grid_ids, grid))
    if i >= grid_ids.size or grid_ids[i] != grid:
        raise ValueError(f"grid {grid} is not in the model")
    if not 1 <= int(component) <= 6:
        raise ValueError(f"component must be 1..6, got {component}")
    return 6 * i + int(component) - 1


def read_model(path: str | os.PathLike):
    """Read a BDF with pyNastran (cross-referenced). Files with no executive/case control
    (no ``BEGIN BULK``) are read as bulk data only."""
    from pyNastran.bdf.bdf import read_bdf

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"BDF file {str(path)!r} not found")
    text = path.read_text(errors="replace")
    punch = re.search(r"^\s*BEGIN\s+BULK", text, re.IGNORECASE | re.MULTILINE) is None
    return read_bdf(str(path), xref=True, punch=punch, debug=None)


def _check_cards(model) -> Counter:
    counts = Counter({k: v for k, v in model.card_count.items() if v})
    bad = {k: v for k, v in counts.items() if k not in SUPPORTED_CARDS}
    if bad:
        listing = ", ".join(f"{k} ({v})" for k, v in sorted(bad.items()))
        raise ValueError(f"unsupported bulk data cards: {listing}")
    return counts


def _coord_beta(model, cid: int, what: str) -> np.ndarray:
    if cid in (None, 0):
        return np.eye(3)
    coord = model.coords[cid]
    if coord.type not in _RECT:
        raise ValueError(f"{what}: coordinate system {cid} is {coord.type}; only rectangular "
                         "systems (CORD1R, CORD2R) are supported here")
    return np.asarray(coord.beta(), dtype=float)


def _param(model, name, default):
    p = model.params.get(name)
    return default if p is None else p.values[0]


class _Acc:
    """COO accumulator for a square sparse matrix."""

    def __init__(self, n):
        self.n, self.r, self.c, self.v = n, [], [], []

    def add_blocks(self, dofs, mats):
        """dofs (e, k) full indices, mats (e, k, k)."""
        dofs = np.asarray(dofs)
        k = dofs.shape[1]
        self.r.append(np.repeat(dofs, k, axis=1).ravel())
        self.c.append(np.tile(dofs, (1, k)).ravel())
        self.v.append(np.asarray(mats).reshape(-1))

    def tocsr(self):
        if not self.r:
            return sp.csr_matrix((self.n, self.n))
        return sp.csr_matrix((np.concatenate(self.v), (np.concatenate(self.r),
                                                       np.concatenate(self.c))),
                             shape=(self.n, self.n))


def _node_dofs(idx):
    idx = np.asarray(idx)
    return (6 * idx[..., None] + np.arange(6)).reshape(idx.shape[0], -1)


def _mat1(mat, eid):
    if mat.type != "MAT1":
        raise ValueError(f"element {eid}: material {mat.mid} is {mat.type}, only MAT1")
    E, G, nu, rho = mat.e, mat.g, mat.nu, mat.rho or 0.0
    if E is None or G is None:
        raise ValueError(f"MAT1 {mat.mid}: E and G (or nu) needed")
    return float(E), float(G), float(nu if nu is not None else E / (2 * G) - 1), float(rho)


def assemble(source, prescribed=(), mass: str | None = None, spc_id: int | None = None,
             autospc: bool = True) -> FEModel:
    """Assemble K, M, B and eliminate constraints.

    Parameters
    ----------
    source : BDF path or a pyNastran ``BDF`` object.
    prescribed : iterable of (grid id, component) road-input DOFs: kept as inputs, not fixed
        (they may or may not be SPC'd in the BDF).
    mass : "consistent" | "lumped" | None (PARAM COUPMASS if present, else consistent).
    spc_id : SPC set to apply; None = the case control's SPC, else the only set present.
    autospc : fix free DOFs with zero stiffness and zero mass (e.g. solid-element grid
        rotations), as Nastran's AUTOSPC.
    """
    model = read_model(source) if isinstance(source, (str, os.PathLike)) else source
    counts = _check_cards(model)
    if mass is None:
        coup = _param(model, "COUPMASS", None)
        mass = "consistent" if coup is None or int(coup) > 0 else "lumped"
    if mass not in ("consistent", "lumped"):
        raise ValueError(f"mass must be 'consistent' or 'lumped', got {mass!r}")
    wtmass = float(_param(model, "WTMASS", 1.0))

    grid_ids = np.array(sorted(model.nodes), dtype=int)
    if grid_ids.size == 0:
        raise ValueError("the model has no GRID")
    if model.spoints:
        raise ValueError("SPOINT scalar points are not supported")
    index = {g: i for i, g in enumerate(grid_ids)}
    ng = grid_ids.size
    nd = 6 * ng
    xyz = np.array([model.nodes[g].get_position() for g in grid_ids], dtype=float)
    beta = np.array([_coord_beta(model, model.nodes[g].cd, f"GRID {g} CD") for g in grid_ids])

    Kb, Mb, Bb = _Acc(nd), _Acc(nd), _Acc(nd)      # basic system, per grid
    Ks, Bs = _Acc(nd), _Acc(nd)                     # scalar elements, CD components
    grounded: dict[int, tuple[int, float, float]] = {}
    by_type: dict[str, list] = {}
    for e in model.elements.values():
        by_type.setdefault(e.type, []).append(e)
    for e in model.masses.values():
        by_type.setdefault(e.type, []).append(e)

    # ---- scalar springs and dampers
    for e in by_type.get("CELAS1", []) + by_type.get("CELAS2", []) + \
            by_type.get("CDAMP1", []) + by_type.get("CDAMP2", []):
        if e.type == "CELAS1":
            val = float(e.pid_ref.k)
        elif e.type == "CELAS2":
            val = float(e.k)
        elif e.type == "CDAMP1":
            val = float(e.pid_ref.b)
        else:
            val = float(e.b)
        acc = Ks if e.type.startswith("CELAS") else Bs
        ends = []
        for g, c in zip(e.nodes, (e.c1, e.c2)):
            if g in (None, 0):
                continue
            if not c or int(c) == 0:
                raise ValueError(f"{e.type} {e.eid}: grid {g} needs a component 1..6")
            ends.append(dof_index(grid_ids, g, int(c)))
        if len(ends) == 2:
            acc.add_blocks([ends], np.array([[[val, -val], [-val, val]]]))
        elif len(ends) == 1:
            acc.add_blocks([ends], np.array([[[val]]]))
            k0, b0 = grounded.get(e.eid, (ends[0], 0.0, 0.0))[1:]
            grounded[e.eid] = (ends[0], k0 + (val if acc is Ks else 0.0),
                               b0 + (val if acc is Bs else 0.0))
        else:
            raise ValueError(f"{e.type} {e.eid}: no grid")

    # ---- CBUSH
    for e in by_type.get("CBUSH", []):
        p = e.pid_ref
        if p.type != "PBUSH":
            raise ValueError(f"CBUSH {e.eid}: property {p.pid} is {p.type}, only PBUSH")
        k6 = np.array([float(x or 0.0) for x in (list(p.Ki) + [0] * 6)[:6]])
        b6 = np.array([float(x or 0.0) for x in (list(p.Bi) + [0] * 6)[:6]])
        ga, gb = e.nodes[0], e.nodes[1]
        ia = index[ga]
        xa = xyz[ia]
        xb = xyz[index[gb]] if gb not in (None, 0) else None
        coincident = xb is None or np.linalg.norm(xb - xa) < 1e-4
        if e.cid is not None and e.cid >= 0:
            R = _coord_beta(model, e.cid, f"CBUSH {e.eid} CID")
        elif coincident:
            R = np.eye(3)
        else:
            if e.g0 not in (None, 0):
                v = xyz[index[e.g0]] - xa
            elif e.x is not None and any(x not in (None, 0.0) for x in e.x):
                v = beta[ia].T @ np.array(e.x, dtype=float)
            else:
                raise ValueError(f"CBUSH {e.eid}: non-coincident grids need CID or an "
                                 "orientation vector")
            ex = (xb - xa) / np.linalg.norm(xb - xa)
            ez = np.cross(ex, v)
            if np.linalg.norm(ez) < 1e-12:
                raise ValueError(f"CBUSH {e.eid}: orientation vector parallel to GA-GB")
            ez /= np.linalg.norm(ez)
            R = np.array([ex, np.cross(ez, ex), ez])
        if e.ocid is not None and e.ocid >= 0:
            Ro = _coord_beta(model, e.ocid, f"CBUSH {e.eid} OCID")
            xs = xa + Ro.T @ np.array([float(s or 0.0) for s in e.si])
        elif xb is None:
            xs = xa
        else:
            s = 0.5 if e.s is None else float(e.s)
            xs = xa + s * (xb - xa)
        if xb is None:
            dofs = [6 * ia + np.arange(6)]
        else:
            dofs = [np.concatenate([6 * ia + np.arange(6), 6 * index[gb] + np.arange(6)])]
        Kb.add_blocks(dofs, el.bush_matrix(k6, R, xa, xb, xs)[None])
        Bb.add_blocks(dofs, el.bush_matrix(b6, R, xa, xb, xs)[None])

    # ---- CONM2
    for e in by_type.get("CONM2", []):
        i = index[e.nid]
        X = np.array(e.X, dtype=float)
        I6 = np.array(e.I, dtype=float)
        It = np.array([[I6[0], -I6[1], -I6[3]], [-I6[1], I6[2], -I6[4]],
                       [-I6[3], -I6[4], I6[5]]])
        if e.cid == -1:
            off, Ib = X - xyz[i], It
        else:
            R = _coord_beta(model, e.cid, f"CONM2 {e.eid} CID")
            off, Ib = R.T @ X, R.T @ It @ R
        Mb.add_blocks([6 * i + np.arange(6)], el.conm2_matrix(float(e.mass), off, Ib)[None])

    # ---- bars and beams
    bars = by_type.get("CBAR", []) + by_type.get("CBEAM", [])
    if bars:
        rows = []
        for e in bars:
            p = e.pid_ref
            if getattr(e, "pa", 0) or getattr(e, "pb", 0):
                raise ValueError(f"{e.type} {e.eid}: pin flags PA/PB are not supported")
            ia, ib = index[e.nodes[0]], index[e.nodes[1]]
            offt = getattr(e, "offt", "GGG") or "GGG"
            if e.type == "CBEAM" and getattr(e, "bit", None) is not None:
                raise ValueError(f"CBEAM {e.eid}: BIT is not supported, use an orientation "
                                 "vector or G0")
            wa = np.array(e.wa if e.wa is not None else [0.0] * 3, dtype=float)
            wb = np.array(e.wb if e.wb is not None else [0.0] * 3, dtype=float)
            if (np.any(wa) or np.any(wb)) and offt[1:] != "GG":
                raise ValueError(f"{e.type} {e.eid}: offsets in element axes (OFFT {offt}) "
                                 "are not supported")
            wa, wb = beta[ia].T @ wa, beta[ib].T @ wb
            if e.g0 not in (None, 0):
                v = xyz[index[e.g0]] - xyz[ia]
            else:
                v = np.array(e.x, dtype=float)
                if offt[0] == "G":
                    v = beta[ia].T @ v
            props = _beam_props(p, e.eid)
            rows.append((ia, ib, xyz[ia] + wa, xyz[ib] + wb, v, wa, wb, props))
        ia = np.array([r[0] for r in rows])
        ib = np.array([r[1] for r in rows])
        xa = np.array([r[2] for r in rows])
        xb = np.array([r[3] for r in rows])
        v = np.array([r[4] for r in rows])
        pr = {k: np.array([r[7][k] for r in rows], dtype=float)
              for k in ("A", "I1", "I2", "J", "E", "G", "rho", "nsm", "k1", "k2")}
        K, M = el.beam_matrices(xa, xb, v, pr["A"], pr["I1"], pr["I2"], pr["J"], pr["E"],
                                pr["G"], pr["rho"], pr["nsm"], pr["k1"], pr["k2"], mass)
        offs = np.array([np.any(r[5]) or np.any(r[6]) for r in rows])
        if offs.any():
            T = np.zeros((len(rows), 12, 12))
            T[:, :6, :6] = el.rigid_offset(np.array([r[5] for r in rows]))
            T[:, 6:, 6:] = el.rigid_offset(np.array([r[6] for r in rows]))
            Tt = np.transpose(T, (0, 2, 1))
            K, M = Tt @ K @ T, Tt @ M @ T
        dofs = np.hstack([_node_dofs(ia), _node_dofs(ib)])
        Kb.add_blocks(dofs, K)
        Mb.add_blocks(dofs, M)

    # ---- shells
    for etype, kind, nn in (("CQUAD4", "quad", 4), ("CTRIA3", "tria", 3)):
        es = by_type.get(etype, [])
        if not es:
            continue
        nodes = np.array([[index[g] for g in e.nodes] for e in es])
        t, E, nu, rho, nsm, off = [], [], [], [], [], []
        for e in es:
            p = e.pid_ref
            if p.type != "PSHELL":
                raise ValueError(f"{etype} {e.eid}: property {p.pid} is {p.type}, only PSHELL")
            if p.mid1 is None or p.mid2 not in (p.mid1,) or abs(p.twelveIt3 - 1.0) > 1e-12:
                raise ValueError(f"PSHELL {p.pid}: only MID1 = MID2 with 12I/T**3 = 1 "
                                 "(homogeneous shell) is supported")
            Em, Gm, num, rhom = _mat1(p.mid1_ref, e.eid)
            tc = [getattr(e, f"T{k}") for k in range(1, nn + 1)]
            te = float(np.mean([x for x in tc if x is not None])) if any(
                x is not None for x in tc) else float(p.t)
            if getattr(e, "tflag", 0):
                te *= float(p.t)
            t.append(te)
            E.append(Em)
            nu.append(num)
            rho.append(rhom)
            nsm.append(float(p.nsm or 0.0))
            off.append(float(e.zoffset or 0.0))
        K, M = el.shell_matrices(kind, xyz[nodes], t, E, nu, rho, nsm, off, mass)
        dofs = _node_dofs(nodes)
        Kb.add_blocks(dofs, K)
        Mb.add_blocks(dofs, M)

    # ---- solids
    for etype, kind, nn in (("CHEXA", "hexa", 8), ("CPENTA", "penta", 6),
                            ("CTETRA", "tetra", 4)):
        es = by_type.get(etype, [])
        if not es:
            continue
        for e in es:
            if len([g for g in e.nodes if g]) != nn:
                raise ValueError(f"{etype} {e.eid}: only the {nn}-node (linear) element is "
                                 "supported")
        nodes = np.array([[index[g] for g in e.nodes[:nn]] for e in es])
        mats = [_mat1(e.pid_ref.mid_ref, e.eid) for e in es]
        K, M = el.solid_matrices(kind, xyz[nodes], [m[0] for m in mats], [m[2] for m in mats],
                                 [m[3] for m in mats], mass)
        dofs = _node_dofs(nodes)
        Kb.add_blocks(dofs, K)
        Mb.add_blocks(dofs, M)

    # ---- to CD systems: u_basic = Tcd u_cd
    blocks = np.zeros((ng, 2, 3, 3))
    blocks[:, 0] = np.transpose(beta, (0, 2, 1))
    blocks[:, 1] = np.transpose(beta, (0, 2, 1))
    Tcd = sp.block_diag(list(blocks.reshape(2 * ng, 3, 3)), format="csr")
    K_all = (Tcd.T @ Kb.tocsr() @ Tcd + Ks.tocsr()).tocsr()
    M_all = (wtmass * (Tcd.T @ Mb.tocsr() @ Tcd)).tocsr()
    B_all = (Tcd.T @ Bb.tocsr() @ Tcd + Bs.tocsr()).tocsr()

    # ---- constraints
    cons: list[Constraint] = []
    for e in model.rigid_elements.values():
        if e.type == "RBE2":
            cons += rbe2_rows(e.eid, e.gn, e.cm, e.Gmi, index, xyz, beta)
        elif e.type == "RBE3":
            if e.Gmi:
                raise ValueError(f"RBE3 {e.eid}: UM (alternative dependent DOFs) not supported")
            groups = [(float(w), c, list(g)) for w, c, g in zip(e.weights, e.comps, e.Gijs)]
            cons += rbe3_rows(e.eid, e.refgrid, e.refc, groups, index, xyz, beta)
        else:
            raise ValueError(f"rigid element {e.type} not supported")
    fixed = [6 * index[g] + int(c) - 1 for g in grid_ids for c in str(model.nodes[g].ps or "")]
    fixed += _spc_dofs(model, grid_ids, spc_id)
    pres = [dof_index(grid_ids, g, c) for g, c in prescribed]
    red = build_transformation(nd, cons, fixed, pres)
    n_auto = 0
    if autospc:
        Kd = _diag_ttat(red.T_f, K_all)
        Md = _diag_ttat(red.T_f, M_all)
        kt = 1e-12 * max(np.abs(Kd).max(initial=0.0), 1e-300)
        mt = 1e-12 * max(np.abs(Md).max(initial=0.0), 1e-300)
        zero = (np.abs(Kd) <= kt) & (np.abs(Md) <= mt)
        n_auto = int(zero.sum())
        if n_auto:
            red = build_transformation(nd, cons, np.concatenate([fixed, red.free[zero]]), pres)
    Tf, Tp = red.T_f, red.T_p
    info = {"cards": dict(sorted(counts.items())), "n_grids": int(ng), "n_dof_g": int(nd),
            "n_dof_free": int(Tf.shape[1]), "n_dependent": int(red.dependent.size),
            "n_spc": int(red.fixed.size), "n_autospc": n_auto, "mass": mass,
            "wtmass": wtmass}
    return FEModel(
        K=(Tf.T @ K_all @ Tf).tocsr(), M=(Tf.T @ M_all @ Tf).tocsr(),
        B=(Tf.T @ B_all @ Tf).tocsr(), K_fp=(Tf.T @ K_all @ Tp).tocsr(),
        B_fp=(Tf.T @ B_all @ Tp).tocsr(), M_fp=(Tf.T @ M_all @ Tp).tocsr(), red=red,
        grid_ids=grid_ids, xyz=xyz, beta=beta, grounded=grounded, info=info,
        K_all=K_all, M_all=M_all, B_all=B_all)


def _diag_ttat(T, A):
    """diag(Tᵀ A T) without forming the product."""
    AT = A @ T
    return np.asarray(T.multiply(AT).sum(axis=0)).ravel()


def _beam_props(p, eid) -> dict:
    E, G, nu, rho = _mat1(p.mid_ref, eid)
    if p.type == "PBAR":
        if p.i12:
            raise ValueError(f"PBAR {p.pid}: I12 != 0 is not supported")
        k1 = None if not p.k1 or p.k1 >= 1e8 else float(p.k1)
        k2 = None if not p.k2 or p.k2 >= 1e8 else float(p.k2)
        return dict(A=p.A, I1=p.i1, I2=p.i2, J=p.j, E=E, G=G, rho=rho, nsm=p.nsm or 0.0,
                    k1=k1 or 0.0, k2=k2 or 0.0)
    if p.type == "PBEAM":
        for name in ("A", "i1", "i2", "j", "nsm"):
            vals = np.array(getattr(p, name), dtype=float)
            if np.ptp(vals) > 1e-9 * max(abs(vals).max(), 1e-300):
                raise ValueError(f"PBEAM {p.pid}: tapered sections are not supported")
        if np.any(np.asarray(p.i12, dtype=float)):
            raise ValueError(f"PBEAM {p.pid}: I12 != 0 is not supported")
        return dict(A=p.A[0], I1=p.i1[0], I2=p.i2[0], J=p.j[0], E=E, G=G, rho=rho,
                    nsm=p.nsm[0] or 0.0, k1=float(p.k1 or 0.0), k2=float(p.k2 or 0.0))
    if p.type in ("PBARL", "PBEAML"):
        if p.type == "PBEAML":
            dims = [list(d) for d in p.dim]
            if any(not np.allclose(d, dims[0]) for d in dims):
                raise ValueError(f"PBEAML {p.pid}: tapered sections are not supported")
            dim, nsm = dims[0], float(p.nsm[0] or 0.0)
        else:
            dim, nsm = list(p.dim), float(p.nsm or 0.0)
        s = el.beam_section(p.beam_type, dim)
        return dict(A=s["A"], I1=s["I1"], I2=s["I2"], J=s["J"], E=E, G=G, rho=rho, nsm=nsm,
                    k1=0.0, k2=0.0)
    raise ValueError(f"beam property {p.type} {p.pid} not supported")


def _spc_dofs(model, grid_ids, spc_id) -> list[int]:
    ids = sorted(model.spcs) + sorted(model.spcadds)
    if spc_id is None:
        cc = getattr(model, "case_control_deck", None)
        if cc is not None:
            for sc in cc.subcases.values():
                if "SPC" in sc.params:
                    spc_id = int(sc.get_parameter("SPC")[0])
                    break
    if spc_id is None:
        if not ids:
            return []
        if len(set(ids)) > 1:
            raise ValueError(f"several SPC sets {sorted(set(ids))}: give spc_id")
        spc_id = ids[0]
    sets = [spc_id]
    if spc_id in model.spcadds:
        sets = []
        for add in model.spcadds[spc_id]:
            sets += list(add.sets)
    out = []
    for sid in sets:
        if sid not in model.spcs:
            raise ValueError(f"SPC set {sid} not found")
        for card in model.spcs[sid]:
            if card.type == "SPC1":
                for g in card.nodes:
                    out += [dof_index(grid_ids, g, int(c)) for c in str(card.components)]
            elif card.type == "SPC":
                for g, comp in zip(card.nodes, card.components):
                    out += [dof_index(grid_ids, g, int(c)) for c in str(comp) if c != "0"]
            else:
                raise ValueError(f"constraint card {card.type} not supported")
    return out
