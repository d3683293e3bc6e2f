"""CWELD/PWELD spot welds, read from the deck's text (pyNastran 1.3.4 does not parse them).

A CWELD is a shear-flexible beam of diameter D (PWELD) and MAT1 E, G between two pierce
points A and B, represented as the CFAST is (:mod:`solver.fe.fastener`): six springs at the
mid-point in the weld axes (x from A to B), joined rigidly to A and B, whose motions are
the shape functions of the patch grids. The springs are the exact midpoint form of a
Timoshenko beam of effective length Le (this reproduces its 12 × 12 stiffness):
axial E A / Le, shear 1 / (Le³ / (12 E I) + Le / (κ G A)), torsion G J / Le, bending
E I / Le, with A = π D² / 4, I = π D⁴ / 64, J = 2 I, κ = 6 (1 + ν) / (7 + 6 ν) (solid
circle, Cowper). Le is the distance A-B limited to LDMIN·D … LDMAX·D (defaults 0.2, 5.0);
with PWELD TYPE = SPOT and a shell format, Le = (tA + tB) / 2 from the two shells'
thicknesses. Mass ρ A Le, half at each pierce point. MSET ON and OFF give the same matrices
(the constraints are in the stiffness). MCID is read and not needed: the section is round.

Formats (field 5 of the CWELD):

* ALIGN: GA to GB directly (both required, distinct).
* ELEMID: the location GS (or GA) projected on shell elements SHIDA and SHIDB.
* PARTPAT: the location (XS, YS, ZS, else GS) projected on the elements of shell
  properties PIDA and PIDB that contain it (as CFAST TYPE = PROP).
* ELPAT: as ELEMID, and when the point falls outside SHIDA (SHIDB), the element of the
  same property that contains it. Nastran's ELPAT/PARTPAT spread the connection over a
  D × D patch across several elements; here each side is one element's grids.
* GRIDID: patches given by their grids, SPTYP QQ, QT, TQ or TT (4- or 3-grid patches;
  the 8- and 6-grid ones are refused).

Patch shells: CQUAD4, CTRIA3, CQUADR, CTRIAR.
"""

from __future__ import annotations

import numpy as np

from . import fastener
from .cardtext import TextCard, integer, real
from .families import ElementBatch, mat1
from .families_more import shell_patch
from .scatter import node_dofs

__all__ = ["WELD_CARDS", "weld_batches", "weld_springs"]

#: the cards this module reads from the text
WELD_CARDS = ("CWELD", "PWELD")
_FORMATS = ("ALIGN", "ELEMID", "ELPAT", "PARTPAT", "GRIDID")


def weld_springs(D: float, Le: float, E: float, G: float) -> np.ndarray:
    """(6,) KT1-3 (N/m), KR1-3 (N·m/rad) of a round Timoshenko beam of diameter D (m),
    effective length Le (m), E, G (Pa), in its axes (x along the weld)."""
    A = np.pi * D**2 / 4
    inertia = np.pi * D**4 / 64
    nu = E / (2 * G) - 1
    kappa = 6 * (1 + nu) / (7 + 6 * nu)
    kt = 1.0 / (Le**3 / (12 * E * inertia) + Le / (kappa * G * A))
    return np.array([E * A / Le, kt, kt, 2 * G * inertia / Le, E * inertia / Le,
                     E * inertia / Le])


def _pwelds(cards: list[TextCard]) -> dict:
    out = {}
    for c in cards:
        what = f"PWELD {c.get(0)}"
        pid = integer(c.get(0), what)
        flags = [c.get(k).upper() for k in range(3, 8)]
        if any(f.startswith("DTAB") for f in flags) or c.get(8).upper().startswith("DTAB"):
            raise ValueError(f"{what}: a diameter table (DTAB) is not supported")
        out[pid] = {"mid": integer(c.get(1), what), "D": real(c.get(2), what),
                    "spot": "SPOT" in flags,
                    "ldmin": real(c.get(8), what, 0.2), "ldmax": real(c.get(9), what, 5.0)}
        if not (out[pid]["D"] or 0) > 0:
            raise ValueError(f"{what}: D must be > 0")
    return out


def _grid_xyz(ctx, gid, what):
    i = int(ctx.index(gid, what))
    return i, ctx.xyz[i]


def _point(ctx, c: TextCard, what, xyz_first: bool):
    """The weld location: (XS, YS, ZS) of the third line if ``xyz_first`` and given, else GS,
    else GA."""
    if xyz_first and c.get(16):
        return np.array([real(c.get(16 + k), what, 0.0) for k in range(3)])
    for k in (2, 4):
        g = integer(c.get(k), what)
        if g:
            return _grid_xyz(ctx, g, what)[1]
    raise ValueError(f"{what}: no location (GS, GA or XS/YS/ZS)")


def _thickness(card) -> float:
    p = card.pid_ref
    t = getattr(p, "t", None)
    if t is None:
        raise ValueError(f"{card.type} {card.eid}: property {p.pid} has no thickness T")
    return float(t)


def _patch_sides(ctx, c: TextCard, kind: str, what: str, cache):
    """[(grid indices, weights, pierce point, normal, thickness or None)] for sides A, B."""
    if kind == "ALIGN":
        out = []
        for k in (4, 5):
            g = integer(c.get(k), what)
            if not g:
                raise ValueError(f"{what}: ALIGN needs GA and GB")
            i, x = _grid_xyz(ctx, g, what)
            out.append((np.array([i]), np.array([1.0]), x, None, None))
        return out
    if kind == "GRIDID":
        sptyp = c.get(6).upper()
        if len(sptyp) != 2 or set(sptyp) - set("QT"):
            raise ValueError(f"{what}: GRIDID with SPTYP {sptyp or 'blank'} (QQ, QT, TQ or TT "
                             "supported)")
        point = _point(ctx, c, what, False)
        out = []
        for side, base in zip(sptyp, (8, 16)):
            n = 4 if side == "Q" else 3
            gids = [integer(c.get(base + k), what) for k in range(n)]
            if not all(gids):
                raise ValueError(f"{what}: GRIDID patch needs {n} grids")
            idx = ctx.index(gids, what)
            w, q, nrm, inside = fastener.patch_weights(ctx.xyz[idx], point)
            if not inside:
                raise ValueError(f"{what}: the point projects outside the grid patch")
            out.append((idx, w, q, nrm, None))
        return out
    point = _point(ctx, c, what, kind in ("PARTPAT", "ELPAT"))
    out = []
    for k in (8, 9):
        ident = integer(c.get(k), what)
        if not ident:
            need = "properties" if kind == "PARTPAT" else "elements"
            raise ValueError(f"{what}: {kind} needs two shell {need}")
        if kind == "ELPAT":
            try:
                side = shell_patch(ctx, what, "ELEM", ident, point, cache)
            except ValueError:
                el = ctx.model.elements.get(ident)
                if el is None:
                    raise
                side = shell_patch(ctx, what, "PROP", el.pid, point, cache)
        else:
            side = shell_patch(ctx, what, "ELEM" if kind == "ELEMID" else "PROP", ident,
                               point, cache)
        idx, w, q, nrm, card = side
        out.append((idx, w, q, nrm, _thickness(card)))
    return out


def _one_weld(ctx, c: TextCard, props: dict, cache):
    what = f"CWELD {c.get(0)}"
    eid = integer(c.get(0), what)
    pid = integer(c.get(1), what)
    if pid not in props:
        raise ValueError(f"{what}: PWELD {pid} is not defined")
    p = props[pid]
    kind = c.get(3).upper()
    if kind not in _FORMATS:
        raise ValueError(f"{what}: format {kind or 'blank'} is not supported "
                         f"({', '.join(_FORMATS)})")
    mat = ctx.model.materials.get(p["mid"])
    if mat is None:
        raise ValueError(f"PWELD {pid}: material {p['mid']} is not defined")
    E, G, _, rho = mat1(mat, eid)
    (ia, wa, qa, na, ta), (ib, wb, qb, _, tb) = _patch_sides(ctx, c, kind, what, cache)
    if kind != "ALIGN":       # GA/GB, when given, are the pierce points
        for k, side in ((4, "a"), (5, "b")):
            g = integer(c.get(k), what)
            if g:
                x = _grid_xyz(ctx, g, what)[1]
                qa, qb = (x, qb) if side == "a" else (qa, x)
    L = float(np.linalg.norm(qb - qa))
    D = p["D"]
    if kind == "ALIGN" and L < 1e-9 * D:
        raise ValueError(f"{what}: ALIGN with coincident GA and GB")
    if p["spot"] and ta is not None:
        Le = 0.5 * (ta + tb)
    else:
        Le = min(max(L, p["ldmin"] * D), p["ldmax"] * D)
    normal = na if na is not None else (qb - qa) / L
    R = fastener.fastener_frame(qa, qb, normal)
    K = fastener.fastener_matrices(weld_springs(D, Le, E, G), R, qa, qb, wa, wb)
    m = rho * np.pi * D**2 / 4 * Le
    n = wa.size + wb.size
    M = np.zeros((6 * n, 6 * n))
    for W in (np.r_[wa, np.zeros(wb.size)], np.r_[np.zeros(wa.size), wb]):
        blk = 0.5 * m * np.outer(W, W)          # a point mass m/2 at each pierce point
        for comp in range(3):
            M[comp::6, comp::6] += blk
    return eid, np.r_[ia, ib], K, M


def weld_batches(ctx, cards: list[TextCard]) -> list[ElementBatch]:
    """The CWELD cards (with their PWELD) as "cweld" batches of precomputed matrices over
    the patch grids, grouped by patch sizes."""
    props = _pwelds([c for c in cards if c.name == "PWELD"])
    groups: dict = {}
    cache: dict = {}
    for c in cards:
        if c.name != "CWELD":
            continue
        eid, nodes, K, M = _one_weld(ctx, c, props, cache)
        groups.setdefault(nodes.size, []).append((eid, nodes, K, M))
    out = []
    for rows in groups.values():
        nodes = np.array([r[1] for r in rows])
        out.append(ElementBatch("cweld", np.array([r[0] for r in rows]), nodes,
                                node_dofs(nodes), {"K": np.array([r[2] for r in rows]),
                                                   "M": np.array([r[3] for r in rows])}))
    return out
