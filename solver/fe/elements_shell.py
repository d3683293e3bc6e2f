"""More shell kernels: CQUAD8/CTRIA6 (as macro-elements), CQUADR/CTRIAR (drilling
stiffness), CSHEAR (shear panel). Basic system, 6 DOFs per node, SI, vectorised over
elements like :mod:`solver.fe.elements`.

* **CQUAD8 / CTRIA6** are macro-elements over all their grids, built from DKT triangles
  (Kirchhoff plates: no transverse shear flexibility, thin shells) on the corner and
  mid-side grids: the CTRIA6 as four CTRIA3 (CST membrane + DKT), the CQUAD8 as four DKT
  triangles at the corners plus the inner quadrilateral of the mid-side grids (the mean
  of its two diagonal splits), with the curved isoparametric Q8 membrane (strains in the
  local tangent frame, 2 × 2 Gauss: 3 × 3 locks the curved membrane). All parts are DKT
  so that the constant-curvature patch test is passed (a MITC4 inner part fails it: its
  edge moments do not match the DKT's); the plate is piecewise along the edges through
  the mid-side grid (the same on both, so they conform). Accuracy: the DKT's on the
  mid-side grid spacing, not that of Nastran's isoparametric quadratic plates; the CQUAD8
  membrane represents in-plane bending, the CTRIA6's (CST facets) converges as the CTRIA3's
  on the half spacing. The CTRIA6 keeps flat facets because its quadratic membrane locks on
  curved geometry with every rule tried (3, 4, 9 points: +18 … +86 % on a 60° cylindrical
  panel). The 2 × 2 Q8 membrane has the one non-communicating zero-energy mode of a lone
  element (a mesh of two or more has none).
* **CQUADR / CTRIAR** are the CQUAD4 / CTRIA3 kernels plus a drilling stiffness that
  ties the element's mean drilling rotation θz to the membrane's in-plane rotation
  ω = ½(∂v/∂x − ∂u/∂y) at the centroid, energy ½ γ G t A (θz − ω)² with γ = 1 (the
  penalty of Hughes & Brezzi 1989, one point). A rigid rotation about the normal carries
  no energy, a uniform drilling rotation alone does, so a free flat CQUADR shell has
  exactly six rigid-body modes (the CQUAD4 one has a seventh, massless). Nastran's CQUADR
  has a richer membrane (drilling interpolation); this one's membrane is the CQUAD4's.
* **CSHEAR** (PSHEAR with F1 = F2 = 0): a panel carrying only in-plane shear, energy
  ½ G t A γ² with γ the covariant shear of the bilinear field at the centroid
  (:func:`shear_panel_matrices`; the constant shear flow of Garvey's panel for
  rectangles and parallelograms, an approximation of Nastran's for tapered panels);
  mass ρ t + NSM lumped a quarter at each corner (both mass options).
"""

from __future__ import annotations

import numpy as np

from . import elements as el

__all__ = ["HB_GAMMA", "QUAD8_PARTS", "TRIA6_PARTS", "drilling_matrices",
           "macro_shell_matrices", "quadratic_membrane", "shear_panel_matrices"]

#: DKT sub-triangles (local node indices, weight) of the macro-elements' plate, Nastran node
#: order (CTRIA6: G1-G3 corners, G4 on 1-2, G5 on 2-3, G6 on 3-1; CQUAD8: G1-G4 corners,
#: G5-G8 on the edges 1-2, 2-3, 3-4, 4-1); every part keeps the parent's normal. The
#: CQUAD8's inner quadrilateral G5-G8 is the mean of its two diagonal splits (no preferred
#: diagonal).
TRIA6_PARTS = (((0, 3, 5), 1.0), ((3, 1, 4), 1.0), ((5, 4, 2), 1.0), ((3, 4, 5), 1.0))
QUAD8_PARTS = (((0, 4, 7), 1.0), ((4, 1, 5), 1.0), ((5, 2, 6), 1.0), ((7, 6, 3), 1.0),
               ((4, 5, 6), 0.5), ((4, 6, 7), 0.5), ((4, 5, 7), 0.5), ((5, 6, 7), 0.5))
#: drilling penalty factor γ of CQUADR/CTRIAR (energy ½ γ G t A (θz − ω)²)
HB_GAMMA = 1.0


def _dofs(nodes) -> np.ndarray:
    return (6 * np.asarray(nodes)[:, None] + np.arange(6)[None]).ravel()


def _quad8_shape(p):
    """Serendipity Q8 at natural points p (q, 2): N (q, 8), dN/d(ξ, η) (q, 8, 2)."""
    xi, eta = p[:, 0:1], p[:, 1:2]
    c = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    N = np.zeros((p.shape[0], 8))
    dN = np.zeros((p.shape[0], 8, 2))
    a, b = c[:, 0][None], c[:, 1][None]
    N[:, :4] = 0.25 * (1 + a * xi) * (1 + b * eta) * (a * xi + b * eta - 1)
    dN[:, :4, 0] = 0.25 * a * (1 + b * eta) * (2 * a * xi + b * eta)
    dN[:, :4, 1] = 0.25 * b * (1 + a * xi) * (a * xi + 2 * b * eta)
    x, e = xi[:, 0], eta[:, 0]
    for k, (sx, se) in enumerate(((0, -1), (1, 0), (0, 1), (-1, 0))):
        if sx == 0:
            N[:, 4 + k] = 0.5 * (1 - x**2) * (1 + se * e)
            dN[:, 4 + k] = np.stack([-x * (1 + se * e), 0.5 * se * (1 - x**2)], axis=1)
        else:
            N[:, 4 + k] = 0.5 * (1 + sx * x) * (1 - e**2)
            dN[:, 4 + k] = np.stack([0.5 * sx * (1 - e**2), -(1 + sx * x) * e], axis=1)
    return N, dN


def _membrane_rule():
    """Weights and shape gradients of the CQUAD8 membrane rule: 2 × 2 Gauss (reduced: the
    3 × 3 rule locks the curved element's membrane in inextensional bending — measured
    +16 … +54 % on a 60° cylindrical panel, 8 × 8 — while 2 × 2 is within 3.3 % there)."""
    x, w = np.polynomial.legendre.leggauss(2)
    p = np.array([[a, b] for b in x for a in x])
    wt = np.array([wa * wb for wb in w for wa in w])
    return wt, _quad8_shape(p)[1]


def quadratic_membrane(X, t, E, nu) -> np.ndarray:
    """(e, 48, 48) plane-stress membrane stiffness of curved 8-node isoparametric shells
    (translations only, :func:`_membrane_rule`): at each point the strains are taken in an
    orthonormal tangent frame (e1 along ∂x/∂ξ), so the curvature of the element couples its
    normal motion into the membrane as in a curved shell. X (e, 8, 3) m; t m, E Pa, nu (e,)."""
    X = np.asarray(X, dtype=float)
    e, nn, _ = X.shape
    wt, dN = _membrane_rule()
    t, E, nu = (np.broadcast_to(np.asarray(a, float), (e,)) for a in (t, E, nu))
    f = E * t / (1 - nu**2)
    D = np.zeros((e, 3, 3))
    D[:, 0, 0] = D[:, 1, 1] = f
    D[:, 0, 1] = D[:, 1, 0] = f * nu
    D[:, 2, 2] = f * (1 - nu) / 2
    K3 = np.zeros((e, 3 * nn, 3 * nn))
    for q in range(wt.size):
        g = np.einsum("ak,eaj->ekj", dN[q], X)                  # (e, 2, 3) ∂x/∂ξ, ∂x/∂η
        n = np.cross(g[:, 0], g[:, 1])
        det = np.linalg.norm(n, axis=1)
        if np.any(det <= 1e-300):
            raise ValueError("CQUAD8/CTRIA6 with a degenerate (zero-area) point")
        e1 = g[:, 0] / np.linalg.norm(g[:, 0], axis=1)[:, None]
        e2 = np.cross(n / det[:, None], e1)
        J = np.einsum("eki,eli->ekl", g, np.stack([e1, e2], axis=1))   # (e, 2, 2)
        dx = np.linalg.solve(J, np.broadcast_to(dN[q].T, (e, 2, nn)))  # (e, 2, nn) d/dx1, d/dx2
        B = np.zeros((e, 3, nn, 3))
        B[:, 0] = dx[:, 0, :, None] * e1[:, None]
        B[:, 1] = dx[:, 1, :, None] * e2[:, None]
        B[:, 2] = dx[:, 1, :, None] * e1[:, None] + dx[:, 0, :, None] * e2[:, None]
        B = B.reshape(e, 3, 3 * nn)
        K3 += np.einsum("e,eki,ekl,elj->eij", wt[q] * det, B, D, B)
    idx = (6 * np.arange(nn)[:, None] + np.arange(3)[None]).ravel()
    K = np.zeros((e, 6 * nn, 6 * nn))
    K[:, idx[:, None], idx[None, :]] = K3
    return K


def _mean_normal(X):
    nn = X.shape[1]
    c = (X[:, 2] - X[:, 0]) if nn == 6 else (X[:, 2] - X[:, 0])
    d = (X[:, 1] - X[:, 0]) if nn == 6 else (X[:, 3] - X[:, 1])
    n = np.cross(d, c) if nn == 6 else np.cross(c, d)
    return n / np.linalg.norm(n, axis=1)[:, None]


def macro_shell_matrices(parts, X, t, E, nu, rho, nsm=0.0, offset=0.0, mass="consistent",
                         drill: float = 1e-3):
    """K, M (e, 6nn, 6nn) of the CQUAD8 (nn = 8) or CTRIA6 (nn = 6) over its grids X
    (e, nn, 3) m, from the weighted DKT triangles ``parts`` (:data:`QUAD8_PARTS`,
    :data:`TRIA6_PARTS`): for the CQUAD8 their bending and mass plus the curved quadratic
    membrane :func:`quadratic_membrane` and a drilling penalty ``drill``·G t A on each grid's
    rotation about the mean normal less the element mean (as the CQUAD4); for the CTRIA6
    the whole CTRIA3 (CST membrane + DKT) of each part. ZOFFS ``offset`` (m) along the mean
    normal. t m, E Pa, nu, rho kg/m³, nsm kg/m² arrays (e,)."""
    X = np.asarray(X, dtype=float)
    e, nn, _ = X.shape
    bc = lambda a: np.broadcast_to(np.asarray(a, float), (e,))
    t, E, nu, rho, nsm, offset = map(bc, (t, E, nu, rho, nsm, offset))
    G = E / (2 * (1 + nu))
    quad = nn == 8
    bending = None
    if quad:
        Db = np.zeros((e, 3, 3))
        f = E * t**3 / (12 * (1 - nu**2))
        Db[:, 0, 0] = Db[:, 1, 1] = f
        Db[:, 0, 1] = Db[:, 1, 0] = f * nu
        Db[:, 2, 2] = f * (1 - nu) / 2
        bending = {"A": np.zeros((e, 3, 3)), "B": np.zeros((e, 3, 3)), "D": Db,
                   "mt": rho * t + nsm, "mr": rho * t**3 / 12}
        K = quadratic_membrane(X, t, E, nu)
    else:
        K = np.zeros((e, 6 * nn, 6 * nn))
    M = np.zeros((e, 6 * nn, 6 * nn))
    area = np.zeros(e)
    zero = np.zeros(e)
    for nodes, weight in parts:
        Xs = X[:, list(nodes)]
        Ks, Ms = el.shell_matrices("tria", Xs, t, E, nu, rho, nsm, zero, mass, laminate=bending)
        idx = _dofs(nodes)
        K[:, idx[:, None], idx[None, :]] += weight * Ks
        M[:, idx[:, None], idx[None, :]] += weight * Ms
        area += weight * _frame(Xs)[2]
    n = _mean_normal(X)
    if quad:      # the parts carry no drilling penalty without their membrane
        P = (np.eye(nn) - 1.0 / nn)[None, :, None, :, None] * \
            np.einsum("ei,ej->eij", n, n)[:, None, :, None, :]         # (e, nn, 3, nn, 3)
        rot = (6 * np.arange(nn)[:, None] + np.arange(3, 6)[None]).ravel()
        K[:, rot[:, None], rot[None, :]] += (drill * G * t * area)[:, None, None] * \
            P.reshape(e, 3 * nn, 3 * nn)
    if np.any(offset):
        T = el._offset_blocks(offset[:, None] * n, nn)
        Tt = np.transpose(T, (0, 2, 1))
        K, M = Tt @ K @ T, Tt @ M @ T
    return K, M


def _frame(X):
    """(R (e, 3, 3) rows = element axes, centroid shape-function gradients (e, nn, 2) in
    element axes, area (e,)) of flat 3- or 4-node elements, in the frames of
    :mod:`solver.fe.elements` (CTRIA3: x along G1→G2; CQUAD4: mean edge direction)."""
    nn = X.shape[1]
    if nn == 3:
        R, xl = el._tria_frame(X)
        dn = np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])          # d/dr, d/ds
    else:
        R, xl = el._shell_frame(X)
        dn = 0.25 * np.array([[-1.0, 1.0, 1.0, -1.0], [-1.0, -1.0, 1.0, 1.0]])  # at ξ = η = 0
    J = np.einsum("ka,eaj->ekj", dn, xl)                          # (e, 2, 2)
    det = np.linalg.det(J)
    if np.any(det <= 0):
        raise ValueError("shell element with non-positive Jacobian (check node order)")
    grad = np.einsum("eij,ja->eai", np.linalg.inv(J), dn)          # (e, nn, 2) d/dx, d/dy
    area = det * (0.5 if nn == 3 else 4.0)
    return R, grad, area


def _to_basic(R, Kl):
    n = Kl.shape[1] // 6
    T = el._block_rotation(R, n)
    return np.transpose(T, (0, 2, 1)) @ Kl @ T


def drilling_matrices(X, t, G, gamma: float = HB_GAMMA) -> np.ndarray:
    """(e, 6nn, 6nn) drilling stiffness γ G t A bᵀb, b the row giving θz − ω at the
    centroid (element axes), for 3- or 4-node flat shells X (e, nn, 3) m; t m, G Pa (e,)."""
    X = np.asarray(X, dtype=float)
    e, nn, _ = X.shape
    R, grad, area = _frame(X)
    b = np.zeros((e, 6 * nn))
    b[:, 5::6] = 1.0 / nn
    b[:, 0::6] = 0.5 * grad[..., 1]            # −ω contains +½ ∂u/∂y
    b[:, 1::6] = -0.5 * grad[..., 0]           # and −½ ∂v/∂x
    k = gamma * np.asarray(G, float) * np.asarray(t, float) * area
    return _to_basic(R, k[:, None, None] * np.einsum("ei,ej->eij", b, b))


def shear_panel_matrices(X, t, G, rho, nsm=0.0):
    """K, M (e, 24, 24) of CSHEAR panels X (e, 4, 3) m, basic system: shear only, energy
    ½ G t A γ², γ = 4 (g_ξ·∂u/∂η + g_η·∂u/∂ξ) / A at the centroid (the covariant shear of
    the bilinear field, g the natural base vectors, A the area): invariant to rigid
    motions, equal to the constant shear flow of a parallelogram (Garvey) panel;
    t m, G Pa, rho kg/m³, nsm kg/m² arrays (e,); lumped mass a quarter per corner."""
    X = np.asarray(X, dtype=float)
    e = X.shape[0]
    dxi = 0.25 * np.array([-1.0, 1.0, 1.0, -1.0])
    deta = 0.25 * np.array([-1.0, -1.0, 1.0, 1.0])
    gx, ge = np.einsum("a,eaj->ej", dxi, X), np.einsum("a,eaj->ej", deta, X)
    area = 4 * np.linalg.norm(np.cross(gx, ge), axis=1)
    if np.any(area <= 0):
        raise ValueError("CSHEAR with zero area (check node order)")
    b = np.zeros((e, 4, 6))
    b[:, :, :3] = (4 / area)[:, None, None] * (deta[None, :, None] * gx[:, None]
                                                + dxi[None, :, None] * ge[:, None])
    b = b.reshape(e, 24)
    k = np.asarray(G, float) * np.asarray(t, float) * area
    K = k[:, None, None] * np.einsum("ei,ej->eij", b, b)
    m = (np.asarray(rho, float) * np.asarray(t, float) + np.asarray(nsm, float)) * area / 4
    M = np.zeros((e, 24, 24))
    for c in (0, 1, 2):
        M[:, np.arange(c, 24, 6), np.arange(c, 24, 6)] = m[:, None]
    return K, M
