"""CFAST/PFAST fasteners: a six-spring connector between two shell patches.

The fastener location (GS, or XS/YS/ZS) is projected normally onto patch A and patch B, each
a CQUAD4 or CTRIA3 given by element id (TYPE = ELEM) or found as the nearest element of a
shell property (TYPE = PROP) whose projection contains the point. The pierce points'
motions are the shell shape functions (bilinear, area coordinates) of the patch grids for
all six DOFs; between the two pierce points sit the six springs KT1-3, KR1-3 of PFAST in
the fastener axes (x from A to B — or the normal of patch A when they coincide — with y
the basic axis least aligned with x projected normal to it), at the mid-point, joined
rigidly to both ends as a CBUSH. The element matrices are therefore over the patch grids
(3 or 4 of A, then of B), nothing is eliminated. PFAST MASS and MCID ≥ 0 are refused.
"""

from __future__ import annotations

import numpy as np

from . import elements as el

__all__ = ["fastener_matrices", "fastener_frame", "patch_weights"]


def _quad_natural(xl, p, iters: int = 20):
    """Natural coordinates (ξ, η) of the 2-D point p in the bilinear quad xl (4, 2)."""
    nodes = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    xi = np.zeros(2)
    for _ in range(iters):
        n = 0.25 * (1 + nodes[:, 0] * xi[0]) * (1 + nodes[:, 1] * xi[1])
        dn = np.stack([0.25 * nodes[:, 0] * (1 + nodes[:, 1] * xi[1]),
                       0.25 * nodes[:, 1] * (1 + nodes[:, 0] * xi[0])])
        r = n @ xl - p
        J = dn @ xl                      # rows d/dxi, d/deta
        step = np.linalg.solve(J.T, r)
        xi = xi - step
        if np.abs(step).max() < 1e-13:
            break
    n = 0.25 * (1 + nodes[:, 0] * xi[0]) * (1 + nodes[:, 1] * xi[1])
    return xi, n


def patch_weights(X, point):
    """Shape-function weights (n,) of the projection of ``point`` (3,) onto the flat patch
    X (n, 3) (n = 3 or 4), the projected point (3,), the unit normal (3,) and whether the
    projection lies inside (tolerance 1e-6 in natural coordinates)."""
    X = np.asarray(X, dtype=float)
    c = X.mean(axis=0)
    if X.shape[0] == 4:
        nrm = np.cross(X[2] - X[0], X[3] - X[1])
    else:
        nrm = np.cross(X[1] - X[0], X[2] - X[0])
    nrm /= np.linalg.norm(nrm)
    q = point - ((point - c) @ nrm) * nrm
    ex = X[1] - X[0]
    ex -= (ex @ nrm) * nrm
    ex /= np.linalg.norm(ex)
    ey = np.cross(nrm, ex)
    xl = np.stack([(X - c) @ ex, (X - c) @ ey], axis=1)
    ql = np.array([(q - c) @ ex, (q - c) @ ey])
    if X.shape[0] == 4:
        xi, w = _quad_natural(xl, ql)
        inside = bool(np.all(np.abs(xi) <= 1 + 1e-6))
    else:
        T = np.array([xl[1] - xl[0], xl[2] - xl[0]]).T
        rs = np.linalg.solve(T, ql - xl[0])
        w = np.array([1 - rs.sum(), rs[0], rs[1]])
        inside = bool(np.all(w >= -1e-6))
    return w, q, nrm, inside


def fastener_frame(pa, pb, normal_a) -> np.ndarray:
    """Rows = fastener axes in basic: x from pa to pb (or the patch normal if they
    coincide), y the basic axis least aligned with x made normal to it, z = x × y."""
    d = pb - pa
    ex = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else normal_a
    ref = np.eye(3)[np.argmin(np.abs(ex))]
    ey = ref - (ref @ ex) * ex
    ey /= np.linalg.norm(ey)
    return np.array([ex, ey, np.cross(ex, ey)])


def fastener_matrices(k6, R, pa, pb, wa, wb) -> np.ndarray:
    """(6(na + nb), 6(na + nb)) basic stiffness of one fastener over its patch grids.

    Parameters
    ----------
    k6 : (6,) KT1-3 (N/m), KR1-3 (N·m/rad) in the fastener axes R (3, 3) rows.
    pa, pb : (3,) pierce points; wa (na,), wb (nb,) their shape-function weights.
    """
    kb = el.bush_matrix(np.asarray(k6, float), R, pa, pb, 0.5 * (pa + pb))   # (12, 12)
    na, nb = len(wa), len(wb)
    T = np.zeros((12, 6 * (na + nb)))
    for i, w in enumerate(wa):
        T[:6, 6 * i:6 * i + 6] = w * np.eye(6)
    for j, w in enumerate(wb):
        T[6:, 6 * (na + j):6 * (na + j) + 6] = w * np.eye(6)
    return T.T @ kb @ T
