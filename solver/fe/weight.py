"""Grid point weight generator (Nastran's PARAM GRDPNT): mass, CG and inertia of a model.

Computed, as Nastran does, from the g-set mass matrix (before constraints) and the rigid-body
motions of every grid about a reference point, in the basic system:

    MO = Dᵀ M_gg D                      (6, 6) rigid-body mass matrix about the point
    S  = principal axes of MO[:3, :3]   identity when the translational mass is isotropic

then per mass direction i (in S axes) the mass ``m_i`` and the centre of gravity
``cg[i]`` (the component along direction i itself is not defined and is 0, as printed by
Nastran), the inertia ``I(S)`` about the centre of gravity and its principal values
``I(Q)`` with axes ``Q`` (columns). Inertias are the tensor (products of inertia with a minus
sign, ``I12 = -Σ m x y``). Values are in the deck's input units: the WTMASS scale applied to
the mass matrix is divided out again, as in Nastran's output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .elements import rigid_offset

__all__ = ["WeightSummary", "rigid_body_modes", "weight_summary"]


@dataclass
class WeightSummary:
    """Nastran-style GPWG output (input units: mass, length, mass·length²).

    Attributes
    ----------
    reference_grid : GRDPNT value (0 = basic origin).
    reference_point : (3,) basic coordinates of the reference point.
    MO : (6, 6) rigid-body mass matrix about the reference point, basic system.
    S : (3, 3) principal mass axes (columns) in basic.
    mass : (3,) mass in each S direction.
    cg : (3, 3) row i = centre of gravity of the direction-i mass relative to the
        reference point, S axes; the diagonal (undefined) is 0.
    center_of_gravity : (3,) the centre of gravity in basic coordinates (isotropic mass).
    I_S : (3, 3) inertia tensor about the centre of gravity in S axes.
    I_Q : (3,) principal inertias; Q : (3, 3) their axes (columns, S axes).
    wtmass : the PARAM WTMASS divided out.
    """

    reference_grid: int
    reference_point: np.ndarray
    MO: np.ndarray
    S: np.ndarray
    mass: np.ndarray
    cg: np.ndarray
    center_of_gravity: np.ndarray
    I_S: np.ndarray
    I_Q: np.ndarray
    Q: np.ndarray
    wtmass: float

    def to_dict(self) -> dict:
        """JSON-ready dictionary (lists of floats)."""
        out = {}
        for k, v in self.__dict__.items():
            out[k] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    def lines(self) -> list[str]:
        """Printed summary, in the order of Nastran's OUTPUT FROM GRID POINT WEIGHT
        GENERATOR."""
        def f(x):
            return f"{x + 0.0:13.6e}"  # + 0.0: no "-0.000000e+00"

        out = [f"weight summary (PARAM GRDPNT {self.reference_grid}, reference point "
               f"{' '.join(f(x) for x in self.reference_point)}; input units"
               + (f", mass / WTMASS {self.wtmass:g}" if self.wtmass != 1.0 else "") + ")"]
        out.append("  MO, rigid-body mass matrix about the reference point:")
        out += ["   " + " ".join(f(x) for x in row) for row in self.MO]
        out.append("  direction        mass        X-C.G.        Y-C.G.        Z-C.G.")
        for i, d in enumerate("XYZ"):
            out.append(f"  {d}        " + " ".join(f(x) for x in
                                                  [self.mass[i], *self.cg[i]]))
        out.append("  I(S), inertia about the C.G.:")
        out += ["   " + " ".join(f(x) for x in row) for row in self.I_S]
        out.append("  I(Q), principal inertias: " + " ".join(f(x) for x in self.I_Q))
        return out


def rigid_body_modes(xyz: np.ndarray, beta: np.ndarray, ref_point) -> np.ndarray:
    """(6 ng, 6) g-set displacements (each grid's CD system) of unit rigid-body motions:
    translations along basic x, y, z and rotations about basic axes through ``ref_point``.

    Parameters
    ----------
    xyz : (ng, 3) basic positions.
    beta : (ng, 3, 3) rows = CD axes in basic (u_cd = beta u_basic).
    ref_point : (3,) basic coordinates.
    """
    xyz = np.asarray(xyz, dtype=float)
    ng = xyz.shape[0]
    T = rigid_offset(xyz - np.asarray(ref_point, dtype=float))     # (ng, 6, 6) basic
    B = np.zeros((ng, 6, 6))
    B[:, :3, :3] = beta
    B[:, 3:, 3:] = beta
    return (B @ T).reshape(6 * ng, 6)


def weight_summary(M_gg, xyz, beta, grid_ids, grdpnt: int = 0,
                   wtmass: float = 1.0, scalar_points=()) -> WeightSummary:
    """Grid point weight generator output for the g-set mass matrix ``M_gg``.

    Parameters
    ----------
    M_gg : (6 ng, 6 ng) sparse mass matrix over all grid DOFs (WTMASS applied), CD systems.
    xyz, beta, grid_ids : grid positions (basic), CD axes and sorted ids.
    grdpnt : reference grid id; 0 (or an id that is not a grid, as in Nastran) = origin.
    wtmass : PARAM WTMASS; divided out so the output is in input units.
    scalar_points : ids of SPOINTs among ``grid_ids``: left out, as Nastran's GPWG does.
    """
    grid_ids = np.asarray(grid_ids)
    i = int(np.searchsorted(grid_ids, grdpnt)) if grdpnt > 0 else -1
    ref = xyz[i].copy() if 0 <= i < grid_ids.size and grid_ids[i] == grdpnt else np.zeros(3)
    D = rigid_body_modes(xyz, beta, ref)
    if len(scalar_points):
        slots = np.searchsorted(grid_ids, np.asarray(scalar_points))
        D.reshape(-1, 6, 6)[slots] = 0.0
    MO = D.T @ (M_gg @ D) / wtmass
    MO = 0.5 * (MO + MO.T)
    Mt, Mtr, Mr = MO[:3, :3], MO[:3, 3:], MO[3:, 3:]
    if np.allclose(Mt - np.diag(np.diag(Mt)), 0.0, atol=1e-12 * max(abs(Mt).max(), 1e-300)):
        S = np.eye(3)
    else:
        _, S = np.linalg.eigh(Mt)
    Mt_s, Mtr_s, Mr_s = S.T @ Mt @ S, S.T @ Mtr @ S, S.T @ Mr @ S
    m = np.diag(Mt_s).copy()
    safe = np.where(np.abs(m) > 0, m, 1.0)
    # u_x = θy z − θz y, u_y = θz x − θx z, u_z = θx y − θy x (about the reference point)
    cg = np.zeros((3, 3))
    cg[0, 1], cg[0, 2] = -Mtr_s[0, 2] / safe[0], Mtr_s[0, 1] / safe[0]
    cg[1, 0], cg[1, 2] = Mtr_s[1, 2] / safe[1], -Mtr_s[1, 0] / safe[1]
    cg[2, 0], cg[2, 1] = -Mtr_s[2, 1] / safe[2], Mtr_s[2, 0] / safe[2]
    cg[m == 0] = 0.0
    (x2, z2), (x3, y3) = (cg[1, 0], cg[1, 2]), (cg[2, 0], cg[2, 1])
    y1, z1 = cg[0, 1], cg[0, 2]
    I_S = Mr_s.copy()
    I_S[0, 0] -= m[1] * z2**2 + m[2] * y3**2
    I_S[1, 1] -= m[0] * z1**2 + m[2] * x3**2
    I_S[2, 2] -= m[0] * y1**2 + m[1] * x2**2
    I_S[0, 1] += m[2] * x3 * y3
    I_S[0, 2] += m[1] * x2 * z2
    I_S[1, 2] += m[0] * y1 * z1
    I_S[1, 0], I_S[2, 0], I_S[2, 1] = I_S[0, 1], I_S[0, 2], I_S[1, 2]
    I_Q, Q = np.linalg.eigh(I_S)
    c_s = np.array([0.5 * (cg[1, 0] + cg[2, 0]), 0.5 * (cg[0, 1] + cg[2, 1]),
                    0.5 * (cg[0, 2] + cg[1, 2])])
    center = ref + S @ c_s
    return WeightSummary(reference_grid=int(grdpnt), reference_point=ref, MO=MO, S=S, mass=m,
                         cg=cg, center_of_gravity=center, I_S=I_S, I_Q=I_Q, Q=Q,
                         wtmass=float(wtmass))
