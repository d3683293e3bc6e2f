"""Element families: Nastran element cards -> batched arrays -> batched element matrices.

An element *family* is one entry of :data:`FAMILIES`, a :class:`Family` with

* ``cards`` / ``property_cards``: the bulk data cards it reads (they count as supported);
* ``gather(ctx, cards) -> list[ElementBatch]``: the only place that touches pyNastran card
  objects; it returns plain arrays (grid indices, DOF map, per-element properties), looking
  each property/material up once per property id, not once per element;
* ``matrices(X, props, mass) -> {"K": (E, k, k), "M": ..., "B": ...}``: the vectorised
  kernel, with ``X`` (E, nn, 3) the node positions (m, basic), ``props`` the batch's arrays
  (first axis E) and ``mass`` "consistent" | "lumped". Units SI.

The assembler (:func:`solver.fe.assemble.assemble`) slices each batch into chunks, calls the
kernel, rotates basic-frame matrices to the grids' CD systems and scatters them by the
batch's DOF map: see :mod:`solver.fe.scatter`. A family that only touches some components
of its nodes (solids: translations) lists them in its DOF map, so no zero rows are stored.

To add a family: write the kernel (usually in :mod:`solver.fe.elements`), a gather
function that builds :class:`ElementBatch` arrays from the cards, and append a
``Family(name, cards, gather, matrices, property_cards)`` to :data:`FAMILIES`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import elements as el
from .coords import coord_axes
from .elements_quadratic import solid_matrices_q
from .scatter import node_dofs

__all__ = ["FAMILIES", "ElementBatch", "Family", "GatherContext", "family_cards", "gather_scalar",
           "mat1"]

_RECT = ("CORD1R", "CORD2R")


@dataclass
class GatherContext:
    """What gather functions need besides the cards.

    Attributes
    ----------
    model : the cross-referenced pyNastran ``BDF``.
    grid_ids : (ng,) sorted grid ids; grid index = position in this array.
    xyz : (ng, 3) basic positions (m). beta : (ng, 3, 3) rows = CD axes in basic.
    rotated : (ng,) bool, derived: CD is not the basic system.
    """

    model: object
    grid_ids: np.ndarray
    xyz: np.ndarray
    beta: np.ndarray
    rotated: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        # grids whose CD system is not the basic one (their element blocks get rotated)
        self.rotated = np.abs(self.beta - np.eye(3)).max(axis=(1, 2)) > 0

    def index(self, ids, what: str = "element") -> np.ndarray:
        """Grid indices of grid ids (any shape); ValueError naming ``what`` if unknown."""
        ids = np.asarray(ids, dtype=np.int64)
        i = np.searchsorted(self.grid_ids, ids)
        i = np.clip(i, 0, self.grid_ids.size - 1)
        bad = self.grid_ids[i] != ids
        if np.any(bad):
            raise ValueError(f"{what}: grid {int(ids[bad].flat[0])} is not in the model")
        return i

    def coord_beta(self, cid, what: str, at=None) -> np.ndarray:
        """Rows = axes of coordinate system ``cid`` in basic (identity for 0): rectangular
        systems anywhere; cylindrical/spherical ones only with ``at``, the basic point
        (3,) where their axes are taken (solver.fe.coords)."""
        if at is not None and cid not in (None, 0) and cid in self.model.coords and \
                self.model.coords[cid].type[-1] in "CS":
            return coord_axes(self.model.coords[cid], np.asarray(at, float)[None])[0]
        return coord_beta(self.model, cid, what)


def coord_beta(model, cid, what: str) -> np.ndarray:
    """Rows = axes of rectangular system ``cid`` in basic; ValueError for other types."""
    if cid in (None, 0):
        return np.eye(3)
    coord = model.coords[cid]
    if coord.type not in _RECT:
        raise ValueError(f"{what}: coordinate system {cid} is {coord.type}; only rectangular "
                         "systems (CORD1R, CORD2R) are supported here")
    return np.asarray(coord.beta(), dtype=float)


@dataclass
class ElementBatch:
    """E elements of one family as arrays.

    Attributes
    ----------
    family : name of the :class:`Family` whose kernel forms the matrices.
    eids : (E,) element ids.
    nodes : (E, nn) grid indices (positions in ``grid_ids``) whose coordinates the kernel
        receives as ``X``.
    dofs : (E, k) full DOF indices (``6 * grid_index + component``) of the rows/columns of
        the element matrices.
    props : per-element arrays, first axis E, handed to the kernel.
    frame : "basic" (matrices in the basic system, rotated to CD by the assembler; ``dofs``
        then come in whole 3-DOF blocks of one node) or "cd" (already in CD components).
    """

    family: str
    eids: np.ndarray
    nodes: np.ndarray
    dofs: np.ndarray
    props: dict = field(default_factory=dict)
    frame: str = "basic"

    def __len__(self) -> int:
        return int(self.eids.size)

    def take(self, sl) -> ElementBatch:
        """The sub-batch of elements ``sl`` (slice or index array)."""
        return ElementBatch(self.family, self.eids[sl], self.nodes[sl], self.dofs[sl],
                            {k: v[sl] for k, v in self.props.items()}, self.frame)


@dataclass(frozen=True)
class Family:
    """One element family: see the module docstring."""

    name: str
    cards: tuple[str, ...]
    gather: Callable[[GatherContext, list], list[ElementBatch]]
    matrices: Callable[[np.ndarray, dict, str], dict]
    property_cards: tuple[str, ...] = ()


def mat1(mat, eid) -> tuple[float, float, float, float]:
    """(E Pa, G Pa, nu, rho kg/m³) of a MAT1; ValueError naming the element otherwise."""
    if mat.type != "MAT1":
        raise ValueError(f"element {eid}: material {mat.mid} is {mat.type}, only MAT1")
    E, G, nu, rho = mat.e, mat.g, mat.nu, mat.rho or 0.0
    if E is None or G is None:
        raise ValueError(f"MAT1 {mat.mid}: E and G (or nu) needed")
    return float(E), float(G), float(nu if nu is not None else E / (2 * G) - 1), float(rho)


def _by_property(cards):
    """Group positions of ``cards`` by property id: {pid: (positions, property card)}."""
    groups: dict[int, list[int]] = {}
    refs = {}
    for k, e in enumerate(cards):
        groups.setdefault(e.pid, []).append(k)
        refs.setdefault(e.pid, e.pid_ref)
    return {pid: (np.array(pos), refs[pid]) for pid, pos in groups.items()}


# --------------------------------------------------------------------------- scalar

def gather_scalar(ctx: GatherContext, cards, family: str, value,
                  what: str | None = None) -> list[ElementBatch]:
    """CELAS1/2, CDAMP1/2, CMASS1/2: one or two (grid, component) ends in CD components; a
    batch of two-ended and one of grounded (one-ended) elements, ``props["value"]`` the
    float ``value(card)``; ``what`` (default ``family``) names them in the unknown-grid error."""
    two, one = [], []
    for e in cards:
        ends = []
        for g, c in zip(e.nodes, (e.c1, e.c2)):
            if g in (None, 0):
                continue
            if g in ctx.model.spoints:          # scalar point: component 0 or blank
                c = 1
            if not c or int(c) == 0:
                raise ValueError(f"{e.type} {e.eid}: grid {g} needs a component 1..6")
            ends.append((g, int(c) - 1))
        if not ends:
            raise ValueError(f"{e.type} {e.eid}: no grid")
        (two if len(ends) == 2 else one).append((e.eid, ends, value(e)))
    out = []
    for rows in (two, one):
        if not rows:
            continue
        eids = np.array([r[0] for r in rows])
        grids = np.array([[g for g, _ in r[1]] for r in rows])
        comps = np.array([[c for _, c in r[1]] for r in rows])
        nodes = ctx.index(grids, what or family)
        out.append(ElementBatch(family, eids, nodes, 6 * nodes + comps,
                                {"value": np.array([r[2] for r in rows], dtype=float)}, "cd"))
    return out


def _scalar_matrix(X, props):
    v = props["value"]
    if X.shape[1] == 1:
        return v[:, None, None].copy()
    return v[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]])


def _gather_celas(ctx, cards):
    return gather_scalar(ctx, cards, "celas",
                         lambda e: float(e.pid_ref.k) if e.type == "CELAS1" else float(e.k))


def _gather_cdamp(ctx, cards):
    return gather_scalar(ctx, cards, "cdamp",
                         lambda e: float(e.pid_ref.b) if e.type == "CDAMP1" else float(e.b))


# --------------------------------------------------------------------------- CBUSH

def _bush_frame(ctx: GatherContext, e, xa, xb, ia) -> np.ndarray:
    """Rows = CBUSH element axes in basic (CID, else GA-GB with the orientation vector,
    else basic for coincident grids)."""
    coincident = xb is None or np.linalg.norm(xb - xa) < 1e-4
    if e.cid is not None and e.cid >= 0:
        return ctx.coord_beta(e.cid, f"CBUSH {e.eid} CID")
    if coincident:
        return np.eye(3)
    if e.g0 not in (None, 0):
        v = ctx.xyz[ctx.index(e.g0, f"CBUSH {e.eid} G0")] - xa
    elif e.x is not None and any(x not in (None, 0.0) for x in e.x):
        v = ctx.beta[ia].T @ np.array(e.x, dtype=float)
    else:
        raise ValueError(f"CBUSH {e.eid}: non-coincident grids need CID or an "
                         "orientation vector")
    ex = (xb - xa) / np.linalg.norm(xb - xa)
    ez = np.cross(ex, v)
    if np.linalg.norm(ez) < 1e-12:
        raise ValueError(f"CBUSH {e.eid}: orientation vector parallel to GA-GB")
    ez /= np.linalg.norm(ez)
    return np.array([ex, np.cross(ez, ex), ez])


def _gather_bush(ctx: GatherContext, cards) -> list[ElementBatch]:
    two, one = [], []
    for e in cards:
        p = e.pid_ref
        if p.type != "PBUSH":
            raise ValueError(f"CBUSH {e.eid}: property {p.pid} is {p.type}, only PBUSH")
        k6 = [float(x or 0.0) for x in (list(p.Ki) + [0] * 6)[:6]]
        b6 = [float(x or 0.0) for x in (list(p.Bi) + [0] * 6)[:6]]
        ga, gb = e.nodes[0], e.nodes[1]
        ia = int(ctx.index(ga, f"CBUSH {e.eid}"))
        xa = ctx.xyz[ia]
        grounded = gb in (None, 0)
        xb = None if grounded else ctx.xyz[ctx.index(gb, f"CBUSH {e.eid}")]
        R = _bush_frame(ctx, e, xa, xb, ia)
        if e.ocid is not None and e.ocid >= 0:
            Ro = ctx.coord_beta(e.ocid, f"CBUSH {e.eid} OCID")
            xs = xa + Ro.T @ np.array([float(s or 0.0) for s in e.si])
        elif grounded:
            xs = xa
        else:
            s = 0.5 if e.s is None else float(e.s)
            xs = xa + s * (xb - xa)
        (one if grounded else two).append((e.eid, [ga] if grounded else [ga, gb], k6, b6, R, xs))
    out = []
    for rows in (two, one):
        if not rows:
            continue
        nodes = ctx.index(np.array([r[1] for r in rows]), "CBUSH")
        out.append(ElementBatch("bush", np.array([r[0] for r in rows]), nodes,
                                node_dofs(nodes),
                                {"k6": np.array([r[2] for r in rows]),
                                 "b6": np.array([r[3] for r in rows]),
                                 "R": np.array([r[4] for r in rows]),
                                 "xs": np.array([r[5] for r in rows])}))
    return out


def _bush_matrices(X, props, mass):
    """CBUSH: diagonal springs/dampers in element axes at the spring point, joined rigidly
    to each node (see :func:`solver.fe.elements.bush_matrix`), vectorised."""
    R, xs = props["R"], props["xs"]
    e = R.shape[0]
    T6 = np.zeros((e, 6, 6))
    T6[:, :3, :3] = R
    T6[:, 3:, 3:] = R
    D = T6 @ el.rigid_offset(xs - X[:, 0])
    if X.shape[1] == 2:
        D = np.concatenate([-D, T6 @ el.rigid_offset(xs - X[:, 1])], axis=2)
    Dt = np.transpose(D, (0, 2, 1))
    return {"K": Dt @ (props["k6"][:, :, None] * D), "B": Dt @ (props["b6"][:, :, None] * D)}


# --------------------------------------------------------------------------- CONM2

def _gather_conm2(ctx: GatherContext, cards) -> list[ElementBatch]:
    if not cards:
        return []
    nodes = ctx.index(np.array([[e.nid] for e in cards]), "CONM2")
    off = np.zeros((len(cards), 3))
    inertia = np.zeros((len(cards), 3, 3))
    for k, e in enumerate(cards):
        X = np.array(e.X, dtype=float)
        I6 = np.array(e.I, dtype=float)
        It = np.array([[I6[0], -I6[1], -I6[3]], [-I6[1], I6[2], -I6[4]],
                       [-I6[3], -I6[4], I6[5]]])
        if e.cid == -1:
            off[k], inertia[k] = X - ctx.xyz[nodes[k, 0]], It
        else:
            R = ctx.coord_beta(e.cid, f"CONM2 {e.eid} CID", at=ctx.xyz[nodes[k, 0]])
            off[k], inertia[k] = R.T @ X, R.T @ It @ R
    mass = np.array([float(e.mass) for e in cards])
    return [ElementBatch("conm2", np.array([e.eid for e in cards]), nodes, node_dofs(nodes),
                         {"mass": mass, "offset": off, "inertia": inertia})]


def _conm2_matrices(X, props, mass):
    """Concentrated mass m (kg) at an offset (m) from its grid with its inertia tensor
    (kg·m², basic axes) about the mass centre: Tᵀ diag(m I, I_c) T."""
    e = props["mass"].shape[0]
    Mc = np.zeros((e, 6, 6))
    Mc[:, [0, 1, 2], [0, 1, 2]] = props["mass"][:, None]
    Mc[:, 3:, 3:] = props["inertia"]
    T = el.rigid_offset(props["offset"])
    return {"M": np.transpose(T, (0, 2, 1)) @ Mc @ T}


# --------------------------------------------------------------------------- bars, beams

_BEAM_KEYS = ("A", "I1", "I2", "J", "E", "G", "rho", "nsm", "k1", "k2")


def beam_props(p, eid) -> dict:
    """Section and material of a PBAR/PBARL/PBEAM/PBEAML as plain floats (SI)."""
    E, G, nu, rho = mat1(p.mid_ref, eid)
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


def _gather_beam(ctx: GatherContext, cards) -> list[ElementBatch]:
    if not cards:
        return []
    n = len(cards)
    nodes = ctx.index(np.array([e.nodes[:2] for e in cards]), "CBAR/CBEAM")
    wa, wb, v = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    for k, e in enumerate(cards):
        if getattr(e, "pa", 0) or getattr(e, "pb", 0):
            raise ValueError(f"{e.type} {e.eid}: pin flags PA/PB are not supported")
        if e.type == "CBEAM" and getattr(e, "bit", None) is not None:
            raise ValueError(f"CBEAM {e.eid}: BIT is not supported, use an orientation "
                             "vector or G0")
        offt = getattr(e, "offt", "GGG") or "GGG"
        a = np.array(e.wa if e.wa is not None else [0.0] * 3, dtype=float)
        b = np.array(e.wb if e.wb is not None else [0.0] * 3, dtype=float)
        if (np.any(a) or np.any(b)) and offt[1:] != "GG":
            raise ValueError(f"{e.type} {e.eid}: offsets in element axes (OFFT {offt}) "
                             "are not supported")
        ia, ib = nodes[k]
        wa[k], wb[k] = ctx.beta[ia].T @ a, ctx.beta[ib].T @ b
        if e.g0 not in (None, 0):
            v[k] = ctx.xyz[ctx.index(e.g0, f"{e.type} {e.eid} G0")] - ctx.xyz[ia]
        else:
            v[k] = np.array(e.x, dtype=float)
            if offt[0] == "G":
                v[k] = ctx.beta[ia].T @ v[k]
    props = {key: np.zeros(n) for key in _BEAM_KEYS}
    for _, (pos, p) in _by_property(cards).items():
        row = beam_props(p, cards[pos[0]].eid)
        for key in _BEAM_KEYS:
            props[key][pos] = float(row[key])
    props.update(wa=wa, wb=wb, v=v, cbeam=np.array([e.type == "CBEAM" for e in cards]))
    return [ElementBatch("beam", np.array([e.eid for e in cards]), nodes, node_dofs(nodes),
                         props)]


def _beam_matrices(X, props, mass):
    """CBAR/CBEAM: :func:`solver.fe.elements.beam_matrices` between the offset ends, then
    the rigid offsets WA/WB (basic) back to the grids."""
    wa, wb = props["wa"], props["wb"]
    K, M = el.beam_matrices(X[:, 0] + wa, X[:, 1] + wb, props["v"],
                            *(props[k] for k in _BEAM_KEYS[:8]), props["k1"], props["k2"],
                            mass)
    cb = props.get("cbeam")
    if mass == "lumped" and cb is not None and cb.any():
        # Nastran's lumped CBEAM mass carries the polar inertia ρ (I1 + I2) L / 2 about the
        # axis at each end (its CBAR has none; checked against MSC Nastran's GPWG output)
        d = (X[cb, 1] + wb[cb]) - (X[cb, 0] + wa[cb])
        L = np.linalg.norm(d, axis=1)
        ax = d / L[:, None]
        ip = props["rho"][cb] * (props["I1"][cb] + props["I2"][cb]) * L / 2
        blk = ip[:, None, None] * np.einsum("ei,ej->eij", ax, ax)
        Mc = M[cb]
        Mc[:, 3:6, 3:6] += blk
        Mc[:, 9:12, 9:12] += blk
        M[cb] = Mc
    offs = np.any(wa, axis=1) | np.any(wb, axis=1)
    if offs.any():
        T = np.zeros((int(offs.sum()), 12, 12))
        T[:, :6, :6] = el.rigid_offset(wa[offs])
        T[:, 6:, 6:] = el.rigid_offset(wb[offs])
        Tt = np.transpose(T, (0, 2, 1))
        K[offs], M[offs] = Tt @ K[offs] @ T, Tt @ M[offs] @ T
    return {"K": K, "M": M}


# --------------------------------------------------------------------------- shells

def _pshell(p, etype, eid) -> tuple[float, float, float, float, float]:
    """(t m, E Pa, nu, rho kg/m³, nsm kg/m²) of a homogeneous PSHELL."""
    if p.type != "PSHELL":
        raise ValueError(f"{etype} {eid}: property {p.pid} is {p.type}, only PSHELL")
    if p.mid1 is None or p.mid2 not in (p.mid1,) or abs(p.twelveIt3 - 1.0) > 1e-12:
        raise ValueError(f"PSHELL {p.pid}: only MID1 = MID2 with 12I/T**3 = 1 "
                         "(homogeneous shell) is supported")
    E, _, nu, rho = mat1(p.mid1_ref, eid)
    return float(p.t) if p.t is not None else np.nan, E, nu, rho, float(p.nsm or 0.0)


def _gather_shell(ctx: GatherContext, cards, family: str, nn: int,
                  corners: int | None = None) -> list[ElementBatch]:
    """Shells on PSHELL (PCOMP/PCOMPG: :func:`solver.fe.families_more.gather_laminate_shells`)
    with ``nn`` grids, of which the first ``corners`` (default nn) carry T1, T2, ..."""
    if not cards:
        return []
    corners = nn if corners is None else corners
    etype = cards[0].type
    lam = [e for e in cards if e.pid_ref.type in ("PCOMP", "PCOMPG")]
    if lam and corners != nn:
        raise ValueError(f"{etype} {lam[0].eid}: property {lam[0].pid} is "
                         f"{lam[0].pid_ref.type}; {etype} is supported on PSHELL only")
    if lam:  # laminates: their own batch (A, B, D, H arrays), see solver.fe.families_more
        # lazy: solver.fe.families_more imports this module at its end (an import cycle)
        from .families_more import gather_laminate_shells

        rest = [e for e in cards if e.pid_ref.type not in ("PCOMP", "PCOMPG")]
        return _gather_shell(ctx, rest, family, nn) + gather_laminate_shells(ctx, lam, family)
    for e in cards:
        if len(e.nodes) != nn or any(g in (None, 0) for g in e.nodes):
            raise ValueError(f"{etype} {e.eid}: all {nn} grids are needed (a missing mid-side "
                             "grid is not supported)")
    n = len(cards)
    nodes = ctx.index(np.array([e.nodes for e in cards]), etype)
    corner = np.array([[np.nan if getattr(e, f"T{k}") is None else getattr(e, f"T{k}")
                        for k in range(1, corners + 1)] for e in cards], dtype=float)
    tflag = np.array([bool(getattr(e, "tflag", 0)) for e in cards])
    off = np.array([float(e.zoffset or 0.0) for e in cards])
    pt, E, nu, rho, nsm = (np.zeros(n) for _ in range(5))
    for _, (pos, p) in _by_property(cards).items():
        pt[pos], E[pos], nu[pos], rho[pos], nsm[pos] = _pshell(p, etype, cards[pos[0]].eid)
    have = ~np.isnan(corner)
    t = np.where(have.any(axis=1),
                 np.where(have, corner, 0.0).sum(axis=1) / np.maximum(have.sum(axis=1), 1), pt)
    t = np.where(tflag, t * pt, t)
    return [ElementBatch(family, np.array([e.eid for e in cards]), nodes, node_dofs(nodes),
                         {"t": t, "E": E, "nu": nu, "rho": rho, "nsm": nsm, "offset": off})]


def _shell_kernel(kind):
    def matrices(X, props, mass):
        lam = None
        if "A" in props:  # a PCOMP batch
            lam = {k: props[k] for k in ("A", "B", "D", "H", "mt", "mr")}
        K, M = el.shell_matrices(kind, X, props["t"], props["E"], props["nu"], props["rho"],
                                 props["nsm"], props["offset"], mass, laminate=lam)
        return {"K": K, "M": M}

    matrices.__doc__ = f"Shell kernel :func:`solver.fe.elements.shell_matrices` ({kind!r})."
    return matrices


# --------------------------------------------------------------------------- solids

def _gather_solid(ctx: GatherContext, cards, family: str, nn: int) -> list[ElementBatch]:
    if not cards:
        return []
    etype = cards[0].type
    quad = _QUADRATIC.get(etype)
    count = [len([g for g in e.nodes if g]) for e in cards]
    if quad is not None and quad[0] != nn and quad[0] in count:   # 10-node tets, 15-node pentas, 20-node hexas
        lin = [e for e, c in zip(cards, count) if c != quad[0]]
        hi = [e for e, c in zip(cards, count) if c == quad[0]]
        return _gather_solid(ctx, lin, family, nn) + _gather_solid(ctx, hi, quad[1], quad[0])
    for e, c in zip(cards, count):
        if c != nn:
            extra = f" or {quad[0]}" if quad is not None else ""
            raise ValueError(f"{etype} {e.eid}: {c} grids; only the {nn}{extra}-node element "
                             "is supported (all mid-side grids or none)")
    n = len(cards)
    nodes = ctx.index(np.array([e.nodes[:nn] for e in cards]), etype)
    E, nu, rho = np.zeros(n), np.zeros(n), np.zeros(n)
    for _, (pos, p) in _by_property(cards).items():
        Em, _, num, rhom = mat1(p.mid_ref, cards[pos[0]].eid)
        E[pos], nu[pos], rho[pos] = Em, num, rhom
    return [ElementBatch(family, np.array([e.eid for e in cards]), nodes,
                         node_dofs(nodes, range(3)), {"E": E, "nu": nu, "rho": rho})]


#: quadratic variants of the solid cards: (grids, family name)
_QUADRATIC = {"CTETRA": (10, "tetra10"), "CHEXA": (20, "hexa20"), "CPENTA": (15, "penta15")}


def _solid_q_kernel(kind, nn):
    idx = (6 * np.arange(nn)[:, None] + np.arange(3)[None]).ravel()

    def matrices(X, props, mass):
        K, M = solid_matrices_q(kind, X, props["E"], props["nu"], props["rho"], mass)
        return {"K": K[:, idx[:, None], idx[None, :]], "M": M[:, idx[:, None], idx[None, :]]}

    matrices.__doc__ = f"Quadratic solid :func:`solver.fe.elements_quadratic.solid_matrices_q` ({kind!r})."
    return matrices


def _solid_kernel(kind, nn):
    idx = (6 * np.arange(nn)[:, None] + np.arange(3)[None]).ravel()

    def matrices(X, props, mass):
        K, M = el.solid_matrices(kind, X, props["E"], props["nu"], props["rho"], mass)
        # translations only: the kernel's rotation rows are zero
        return {"K": K[:, idx[:, None], idx[None, :]], "M": M[:, idx[:, None], idx[None, :]]}

    matrices.__doc__ = f"Solid kernel :func:`solver.fe.elements.solid_matrices` ({kind!r})."
    return matrices


# --------------------------------------------------------------------------- registry

FAMILIES: tuple[Family, ...] = (
    Family("celas", ("CELAS1", "CELAS2"), _gather_celas,
           lambda X, p, mass: {"K": _scalar_matrix(X, p)}, ("PELAS",)),
    Family("cdamp", ("CDAMP1", "CDAMP2"), _gather_cdamp,
           lambda X, p, mass: {"B": _scalar_matrix(X, p)}, ("PDAMP",)),
    Family("bush", ("CBUSH",), _gather_bush, _bush_matrices, ("PBUSH",)),
    Family("conm2", ("CONM2",), _gather_conm2, _conm2_matrices),
    Family("beam", ("CBAR", "CBEAM"), _gather_beam, _beam_matrices,
           ("PBAR", "PBARL", "PBEAM", "PBEAML")),
    Family("quad4", ("CQUAD4",), lambda c, e: _gather_shell(c, e, "quad4", 4),
           _shell_kernel("quad"), ("PSHELL",)),
    Family("tria3", ("CTRIA3",), lambda c, e: _gather_shell(c, e, "tria3", 3),
           _shell_kernel("tria"), ("PSHELL",)),
    Family("hexa8", ("CHEXA",), lambda c, e: _gather_solid(c, e, "hexa8", 8),
           _solid_kernel("hexa", 8), ("PSOLID",)),
    Family("penta6", ("CPENTA",), lambda c, e: _gather_solid(c, e, "penta6", 6),
           _solid_kernel("penta", 6), ("PSOLID",)),
    Family("tetra4", ("CTETRA",), lambda c, e: _gather_solid(c, e, "tetra4", 4),
           _solid_kernel("tetra", 4), ("PSOLID",)),
    # kernels only: their batches come from the CTETRA/CHEXA gathers (by grid count)
    Family("tetra10", (), lambda c, e: [], _solid_q_kernel("tetra10", 10)),
    Family("hexa20", (), lambda c, e: [], _solid_q_kernel("hexa20", 20)),
    Family("penta15", (), lambda c, e: [], _solid_q_kernel("penta15", 15)),
)


def _more_families() -> tuple:
    # rods, scalar masses, CONM1
    # lazy: solver.fe.families_more uses this module's classes, defined above (an import cycle)
    from .families_more import more_families

    return more_families()


def _shell_families() -> tuple:
    # CQUAD8/CTRIA6, CQUADR/CTRIAR, CSHEAR
    # lazy: solver.fe.families_shell uses this module's classes and shell gather (a cycle)
    from .families_shell import shell_families

    return shell_families()


FAMILIES = FAMILIES + _more_families() + _shell_families()
#: shells also read these property cards (laminates), through the CQUAD4/CTRIA3 families
_EXTRA_PROPERTY_CARDS = ("PCOMP", "PCOMPG", "MAT8", "MAT2")


def family_cards() -> frozenset[str]:
    """Element and property cards read by the registered families."""
    return frozenset(c for f in FAMILIES for c in f.cards + f.property_cards) | \
        frozenset(_EXTRA_PROPERTY_CARDS)
