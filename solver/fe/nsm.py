"""Non-structural mass: NSM, NSM1 (mass per area or length), NSML, NSML1 (a total spread by
area or length) and NSMADD, applied when the case control selects the set (``NSM = sid``),
as Nastran does.

Each selected entry names elements by property (PSHELL, PCOMP, PCOMPG, PBAR, PBARL, PBEAM,
PBEAML, PROD, PTUBE: the ids or ALL) or directly (ELEMENT, CONROD). Shell elements (CQUAD4,
CTRIA3) are measured by area, line elements (CBAR, CBEAM, CROD, CONROD, CTUBE) by length; the
element's share is lumped equally on its grids' translations (kg, before WTMASS, which
scales it as all structural mass). Other element types in a selection are an error naming
the entry.
"""

from __future__ import annotations

import numpy as np

from .families import ElementBatch, GatherContext
from .scatter import node_dofs

__all__ = ["NSM_CARDS", "nsm_batches", "nsm_set_ids", "nsm_nodal_masses"]

NSM_CARDS = frozenset(["NSM", "NSM1", "NSML", "NSML1", "NSMADD"])
_AREA = ("CQUAD4", "CTRIA3")
_LINE = ("CBAR", "CBEAM", "CROD", "CONROD", "CTUBE")
_PROPS = ("PSHELL", "PCOMP", "PCOMPG", "PBAR", "PBARL", "PBEAM", "PBEAML", "PROD", "PTUBE")


def nsm_set_ids(model, sid: int) -> list[int]:
    """The NSM set ids behind ``sid`` (NSMADD resolved); ValueError if undefined."""
    if sid in model.nsmadds:
        out = [s for add in model.nsmadds[sid] for s in add.sets]
    else:
        out = [sid]
    for s in out:
        if s not in model.nsms:
            raise ValueError(f"NSM set {s} (case control NSM = {sid}) is not defined")
    return out


def _measure(e, xyz_of) -> float:
    X = xyz_of(e.nodes)
    if e.type == "CQUAD4":
        return 0.5 * float(np.linalg.norm(np.cross(X[2] - X[0], X[3] - X[1])))
    if e.type == "CTRIA3":
        return 0.5 * float(np.linalg.norm(np.cross(X[1] - X[0], X[2] - X[0])))
    return float(np.linalg.norm(X[1] - X[0]))


def _selected(model, card) -> list:
    kind = str(card.nsm_type).upper()
    ids = list(card.ids)
    every = any(str(i).upper() == "ALL" for i in ids)
    what = f"{card.type} {card.sid} ({kind})"
    if kind in ("ELEMENT", "CONROD"):
        if every:
            els = [e for e in model.elements.values() if e.type in _AREA + _LINE
                   and (kind == "ELEMENT" or e.type == "CONROD")]
        else:
            missing = [i for i in ids if i not in model.elements]
            if missing:
                raise ValueError(f"{what}: element {missing[0]} is not defined")
            els = [model.elements[i] for i in ids]
    elif kind in _PROPS:
        pids = None if every else set(int(i) for i in ids)
        els = [e for e in model.elements.values() if e.type in _AREA + _LINE
               and e.type != "CONROD" and e.pid_ref.type == kind
               and (pids is None or e.pid in pids)]
    else:
        raise ValueError(f"{what}: type {kind} is not supported")
    bad = [e for e in els if e.type not in _AREA + _LINE]
    if bad:
        raise ValueError(f"{what}: element {bad[0].eid} is a {bad[0].type}; only shells "
                         f"({', '.join(_AREA)}) and lines ({', '.join(_LINE)})")
    return els


def nsm_nodal_masses(model, sid: int, xyz_of) -> dict[int, float]:
    """Grid id -> non-structural mass (kg) of the selected set ``sid``.

    ``xyz_of(grid ids) -> (n, 3)`` basic positions."""
    out: dict[int, float] = {}
    for s in nsm_set_ids(model, sid):
        for card in model.nsms[s]:
            els = _selected(model, card)
            if not els:
                continue
            meas = np.array([_measure(e, xyz_of) for e in els])
            per_unit = float(card.value)
            if card.type in ("NSML", "NSML1"):
                total = meas.sum()
                if total <= 0:
                    raise ValueError(f"{card.type} {card.sid}: the selected elements have no "
                                     "area or length")
                per_unit = per_unit / total
            for e, mu in zip(els, meas):
                g = [int(x) for x in e.nodes if x]
                for gid in g:
                    out[gid] = out.get(gid, 0.0) + per_unit * mu / len(g)
    return out


def nsm_batches(ctx: GatherContext, sid: int) -> list[ElementBatch]:
    """Point masses on the grids' translations from the selected NSM set (solver.fe.nsm)."""
    masses = nsm_nodal_masses(ctx.model, sid,
                              lambda ids: ctx.xyz[ctx.index(list(ids), f"NSM {sid}")])
    if not masses:
        return []
    gids = np.array(sorted(masses))
    nodes = ctx.index(gids[:, None], f"NSM {sid}")
    return [ElementBatch("nsm", gids, nodes, node_dofs(nodes, range(3)),
                         {"m": np.array([masses[int(g)] for g in gids])})]
