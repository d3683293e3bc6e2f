"""Displacement axes of Nastran coordinate systems at points: rectangular, cylindrical,
spherical (CORD1R/1C/1S, CORD2R/2C/2S).

A curvilinear system's axes depend on the point: cylindrical (R, θ, Z) has unit vectors
e_R, e_θ, e_Z; spherical (R, θ, φ), θ from the system's z axis and φ about it from x, has
e_R, e_θ, e_φ (Nastran's convention). At a point on the axis (R = 0) the angles are taken
as 0, as Nastran does. Results are rows = axes in basic, so ``u_cd = beta @ u_basic``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axes_at", "coord_axes"]


def axes_at(kind: str, origin, beta, points) -> np.ndarray:
    """(n, 3, 3) rows = displacement axes in basic of a system at ``points`` (n, 3) basic.

    Parameters
    ----------
    kind : "R" rectangular, "C" cylindrical, "S" spherical.
    origin : (3,) basic origin of the system. beta : (3, 3) rows = its x, y, z in basic.
    points : (n, 3) basic coordinates where the axes are wanted.
    """
    beta = np.asarray(beta, dtype=float)
    points = np.atleast_2d(np.asarray(points, dtype=float))
    n = points.shape[0]
    if kind == "R":
        return np.broadcast_to(beta, (n, 3, 3)).copy()
    p = (points - np.asarray(origin, dtype=float)) @ beta.T      # local rectangular
    phi = np.arctan2(p[:, 1], p[:, 0])
    c, s = np.cos(phi), np.sin(phi)
    zero, one = np.zeros(n), np.ones(n)
    if kind == "C":
        local = np.stack([np.stack([c, s, zero], 1), np.stack([-s, c, zero], 1),
                          np.stack([zero, zero, one], 1)], axis=1)
    elif kind == "S":
        th = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
        ct, st = np.cos(th), np.sin(th)
        local = np.stack([np.stack([st * c, st * s, ct], 1), np.stack([ct * c, ct * s, -st], 1),
                          np.stack([-s, c, zero], 1)], axis=1)
    else:
        raise ValueError(f"coordinate system kind must be R, C or S, got {kind!r}")
    return local @ beta          # rows: local unit vectors expressed in basic


def coord_axes(coord, points) -> np.ndarray:
    """:func:`axes_at` for a cross-referenced pyNastran coordinate card (CORD1x/CORD2x)."""
    kind = coord.type[-1]
    return axes_at(kind, np.asarray(coord.origin, dtype=float),
                   np.asarray(coord.beta(), dtype=float), points)
