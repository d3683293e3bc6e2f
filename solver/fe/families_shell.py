"""Shell families for the registry of :mod:`solver.fe.families`: CQUAD8, CTRIA6 (macro-
elements), CQUADR, CTRIAR (drilling stiffness) and CSHEAR/PSHEAR, with the kernels of
:mod:`solver.fe.elements_shell` (see there for the formulations).

Imported by :mod:`solver.fe.families` after its own definitions; import that module for
the registry.
"""

from __future__ import annotations

import numpy as np

from . import elements_shell as es
from .scatter import node_dofs

__all__ = ["shell_families"]


def _fam():
    # lazy: solver.fe.families imports this module at its end (an import cycle)
    from . import families

    return families


def _macro_kernel(parts):
    def matrices(X, props, mass):
        K, M = es.macro_shell_matrices(parts, X, props["t"], props["E"], props["nu"],
                                       props["rho"], props["nsm"], props["offset"], mass)
        return {"K": K, "M": M}

    matrices.__doc__ = "Macro-element shell :func:`solver.fe.elements_shell.macro_shell_matrices`."
    return matrices


def _drilling_kernel(kind):
    base = _fam()._shell_kernel(kind)

    def matrices(X, props, mass):
        out = base(X, props, mass)
        if "A" in props:                 # laminate: G t is its A66
            gt, t = props["A"][:, 2, 2], np.ones(X.shape[0])
        else:
            gt, t = props["E"] / (2 * (1 + props["nu"])), props["t"]
        out["K"] = out["K"] + es.drilling_matrices(X, t, gt)
        return out

    matrices.__doc__ = (f"CQUAD4/CTRIA3 kernel ({kind!r}) plus "
                        ":func:`solver.fe.elements_shell.drilling_matrices`.")
    return matrices


def _gather_shear(ctx, cards) -> list:
    """CSHEAR on PSHEAR (MAT1): thickness, G, density, NSM per element."""
    if not cards:
        return []
    fam = _fam()
    n = len(cards)
    t, G, rho, nsm = (np.zeros(n) for _ in range(4))
    for _, (pos, p) in fam._by_property(cards).items():
        eid = cards[pos[0]].eid
        if p.type != "PSHEAR":
            raise ValueError(f"CSHEAR {eid}: property {p.pid} is {p.type}, not PSHEAR")
        if float(p.f1 or 0.0) != 0.0 or float(p.f2 or 0.0) != 0.0:
            raise ValueError(f"PSHEAR {p.pid}: F1/F2 (extensional stiffness of the panel "
                             "edges) are not supported, only F1 = F2 = 0")
        _, Gm, _, rhom = fam.mat1(p.mid_ref, eid)
        t[pos], G[pos], rho[pos], nsm[pos] = float(p.t), Gm, rhom, float(p.nsm or 0.0)
    nodes = ctx.index(np.array([e.nodes for e in cards]), "CSHEAR")
    return [fam.ElementBatch("shear", np.array([e.eid for e in cards]), nodes,
                             node_dofs(nodes), {"t": t, "G": G, "rho": rho, "nsm": nsm})]


def _shear_kernel(X, props, mass):
    K, M = es.shear_panel_matrices(X, props["t"], props["G"], props["rho"], props["nsm"])
    return {"K": K, "M": M}


def shell_families() -> tuple:
    """The families of this module, for :data:`solver.fe.families.FAMILIES`."""
    fam = _fam()
    Family, gather = fam.Family, fam._gather_shell
    return (
        Family("quad8", ("CQUAD8",), lambda c, e: gather(c, e, "quad8", 8, 4),
               _macro_kernel(es.QUAD8_PARTS), ("PSHELL",)),
        Family("tria6", ("CTRIA6",), lambda c, e: gather(c, e, "tria6", 6, 3),
               _macro_kernel(es.TRIA6_PARTS), ("PSHELL",)),
        Family("quadr", ("CQUADR",), lambda c, e: gather(c, e, "quadr", 4),
               _drilling_kernel("quad"), ("PSHELL",)),
        Family("triar", ("CTRIAR",), lambda c, e: gather(c, e, "triar", 3),
               _drilling_kernel("tria"), ("PSHELL",)),
        Family("shear", ("CSHEAR",), _gather_shear, _shear_kernel, ("PSHEAR",)),
    )

