"""Element matrices in the basic coordinate system, vectorised over elements.

Every function returns element matrices ordered node by node with six degrees of freedom
per node ``(u_x, u_y, u_z, r_x, r_y, r_z)`` in the basic (global rectangular) system, in SI
units: stiffness in N/m, N/rad, N·m/rad; mass in kg, kg·m, kg·m²; viscous damping in N·s/m.

Mass matrices are either ``"consistent"`` (shape-function based) or ``"lumped"``
(translational mass split equally to the nodes, no rotary inertia, like Nastran's default
``COUPMASS`` off). Shells: CQUAD4 is a MITC4 Reissner–Mindlin shell, CTRIA3 a CST membrane
+ DKT (discrete Kirchhoff) plate; these, beams, solids, bushings and concentrated masses are
all written here.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "beam_matrices",
    "beam_section",
    "bush_matrix",
    "conm2_matrix",
    "isotropic_elasticity",
    "rigid_offset",
    "shell_matrices",
    "skew",
    "solid_matrices",
    "solid_strain_matrix",
    "translations_to_six",
]


def skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrix S(r) with S(r) @ a = r × a, for r of shape (..., 3)."""
    r = np.asarray(r, dtype=float)
    s = np.zeros(r.shape[:-1] + (3, 3))
    s[..., 0, 1], s[..., 0, 2] = -r[..., 2], r[..., 1]
    s[..., 1, 0], s[..., 1, 2] = r[..., 2], -r[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -r[..., 1], r[..., 0]
    return s


def rigid_offset(r: np.ndarray) -> np.ndarray:
    """6×6 map from grid motion to the motion of a point rigidly offset by r (m) from it.

    u_point = u_grid + θ_grid × r, θ_point = θ_grid. Shape (..., 6, 6) for r of shape (..., 3).
    """
    r = np.asarray(r, dtype=float)
    t = np.zeros(r.shape[:-1] + (6, 6))
    t[..., :3, :3] = np.eye(3)
    t[..., 3:, 3:] = np.eye(3)
    t[..., :3, 3:] = -skew(r)
    return t


def _block_rotation(R: np.ndarray, n_nodes: int) -> np.ndarray:
    """Block-diagonal (e, 6n, 6n) matrix with the 3×3 rotations R (e, 3, 3) on the diagonal."""
    e = R.shape[0]
    T = np.zeros((e, 6 * n_nodes, 6 * n_nodes))
    for k in range(2 * n_nodes):
        T[:, 3 * k:3 * k + 3, 3 * k:3 * k + 3] = R
    return T


# --------------------------------------------------------------------------- beams

def beam_section(beam_type: str, dim) -> dict[str, float]:
    """Section properties of a PBARL/PBEAML standard section.

    Nastran dimension conventions as read by pyNastran: I1 bends in plane 1 (element x–y),
    I2 in plane 2 (element x–z). Returns ``A`` (m²), ``I1``, ``I2``, ``J`` (m⁴). J is the
    Saint-Venant torsion constant: exact series approximation for a solid rectangle
    (Roark), Bredt's thin-walled formula for BOX, exact for ROD/TUBE, thin open-section
    sum (1/3 Σ b t³) for I.
    """
    d = [float(x) for x in dim]
    t = beam_type.upper()
    if t == "ROD":
        (r,) = d
        A = np.pi * r**2
        I1 = I2 = np.pi * r**4 / 4
        J = np.pi * r**4 / 2
    elif t == "TUBE":
        ro, ri = d
        if not ro > ri >= 0:
            raise ValueError(f"TUBE: need DIM1 > DIM2 >= 0, got {d}")
        A = np.pi * (ro**2 - ri**2)
        I1 = I2 = np.pi * (ro**4 - ri**4) / 4
        J = np.pi * (ro**4 - ri**4) / 2
    elif t == "BAR":
        b, h = d
        A = b * h
        I1 = b * h**3 / 12
        I2 = h * b**3 / 12
        a, c = max(b, h), min(b, h)
        J = a * c**3 * (1 / 3 - 0.21 * c / a * (1 - c**4 / (12 * a**4)))
    elif t == "BOX":
        b, h, t1, t2 = d
        if not (b > 2 * t2 and h > 2 * t1):
            raise ValueError(f"BOX: need DIM1 > 2*DIM4 and DIM2 > 2*DIM3, got {d}")
        bi, hi = b - 2 * t2, h - 2 * t1
        A = b * h - bi * hi
        I1 = (b * h**3 - bi * hi**3) / 12
        I2 = (h * b**3 - hi * bi**3) / 12
        # Bredt–Batho on the wall mid-line rectangle (b - t2) × (h - t1).
        J = 2 * t1 * t2 * (b - t2) ** 2 * (h - t1) ** 2 / (b * t2 + h * t1 - t2**2 - t1**2)
    elif t == "I":
        h, a, b, tw, ta, tb = d
        hw = h - ta - tb
        if hw <= 0:
            raise ValueError(f"I: need DIM1 > DIM5 + DIM6, got {d}")
        hf = h - 0.5 * (ta + tb)
        A = ta * a + hw * tw + b * tb
        # neutral axis measured from the bottom flange mid-line
        yc = (0.5 * hw * (hw + ta) * tw + hf * tb * b) / A
        I1 = ((a * ta**3 + b * tb**3 + tw * hw**3) / 12 + (hf - yc) ** 2 * b * tb
              + yc**2 * a * ta + (yc - 0.5 * (hw + ta)) ** 2 * hw * tw)
        I2 = (tb * b**3 + ta * a**3 + hw * tw**3) / 12
        J = (a * ta**3 + b * tb**3 + hf * tw**3) / 3
    else:
        raise ValueError(f"beam section type {beam_type!r} not supported (ROD, TUBE, BAR, BOX, I)")
    return {"A": A, "I1": I1, "I2": I2, "J": J}


def beam_matrices(xa, xb, v, A, I1, I2, J, E, G, rho, nsm=0.0, k1=None, k2=None,
                  mass="consistent"):
    """Stiffness and mass of 2-node beams (CBAR/CBEAM without warping), basic system.

    Parameters
    ----------
    xa, xb : (e, 3) end positions (m). v : (e, 3) orientation vector (element x–y plane).
    A (m²), I1 (plane 1, about element z), I2 (plane 2, about element y), J (m⁴),
    E, G (Pa), rho (kg/m³), nsm (kg/m) : arrays (e,) or scalars.
    k1, k2 : shear area factors (shear area = k·A) for Timoshenko shear flexibility in
        planes 1 and 2; None or 0 means rigid in shear (Euler–Bernoulli), as Nastran.
    mass : "consistent" (Euler–Bernoulli cubic shape functions plus polar rotary inertia
        ρ(I1+I2) in torsion) or "lumped" (half the mass at each node, translations only).

    Returns K, M : (e, 12, 12).
    """
    xa, xb, v = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (xa, xb, v))
    e = xa.shape[0]
    bc = lambda a: np.broadcast_to(np.asarray(a, dtype=float), (e,)).copy()
    A, I1, I2, J, E, G, rho, nsm = map(bc, (A, I1, I2, J, E, G, rho, nsm))
    dx = xb - xa
    L = np.linalg.norm(dx, axis=1)
    if np.any(L <= 0):
        raise ValueError("beam with coincident end grids (zero length)")
    ex = dx / L[:, None]
    ez = np.cross(ex, v)
    nz = np.linalg.norm(ez, axis=1)
    if np.any(nz <= 1e-12 * np.linalg.norm(v, axis=1)) or np.any(nz == 0):
        raise ValueError("beam orientation vector is parallel to the beam axis")
    ez /= nz[:, None]
    ey = np.cross(ez, ex)
    R = np.stack([ex, ey, ez], axis=1)  # rows: element axes in basic -> u_el = R u_basic

    def phi(k, I):  # noqa: E741 - I is the section inertia, as in the formulas
        if k is None:
            return np.zeros(e)
        kk = bc(k)
        out = np.zeros(e)
        ok = kk > 0
        out[ok] = 12 * E[ok] * I[ok] / (G[ok] * kk[ok] * A[ok] * L[ok] ** 2)
        return out

    py, pz = phi(k1, I1), phi(k2, I2)  # plane 1 (v, rz) uses I1; plane 2 (w, ry) uses I2
    K = np.zeros((e, 12, 12))
    ea = E * A / L
    gj = G * J / L
    for i, j, val in ((0, 0, ea), (6, 6, ea), (0, 6, -ea), (3, 3, gj), (9, 9, gj), (3, 9, -gj)):
        K[:, i, j] = val
    # plane 1: v (1, 7), rz (5, 11), EI1
    c = E * I1 / (L**3 * (1 + py))
    b1 = {(1, 1): 12, (1, 5): 6 * L, (1, 7): -12, (1, 11): 6 * L,
          (5, 5): (4 + py) * L**2, (5, 7): -6 * L, (5, 11): (2 - py) * L**2,
          (7, 7): 12, (7, 11): -6 * L, (11, 11): (4 + py) * L**2}
    for (i, j), val in b1.items():
        K[:, i, j] = c * val
    # plane 2: w (2, 8), ry (4, 10), EI2 (sign flips because ry = -dw/dx)
    c = E * I2 / (L**3 * (1 + pz))
    b2 = {(2, 2): 12, (2, 4): -6 * L, (2, 8): -12, (2, 10): -6 * L,
          (4, 4): (4 + pz) * L**2, (4, 8): 6 * L, (4, 10): (2 - pz) * L**2,
          (8, 8): 12, (8, 10): 6 * L, (10, 10): (4 + pz) * L**2}
    for (i, j), val in b2.items():
        K[:, i, j] = c * val
    iu = np.triu_indices(12, 1)
    K[:, iu[1], iu[0]] = K[:, iu[0], iu[1]]

    m = (rho * A + nsm) * L
    Mm = np.zeros((e, 12, 12))
    if mass == "lumped":
        for k in (0, 1, 2, 6, 7, 8):
            Mm[:, k, k] = m / 2
    elif mass == "consistent":
        for i, j, val in ((0, 0, 2), (6, 6, 2), (0, 6, 1)):
            Mm[:, i, j] = m * val / 6
        ip = rho * (I1 + I2) * L
        for i, j, val in ((3, 3, 2), (9, 9, 2), (3, 9, 1)):
            Mm[:, i, j] = ip * val / 6
        c = m / 420
        for (i, j), val in {(1, 1): 156, (1, 5): 22 * L, (1, 7): 54, (1, 11): -13 * L,
                            (5, 5): 4 * L**2, (5, 7): 13 * L, (5, 11): -3 * L**2,
                            (7, 7): 156, (7, 11): -22 * L, (11, 11): 4 * L**2}.items():
            Mm[:, i, j] = c * val
        for (i, j), val in {(2, 2): 156, (2, 4): -22 * L, (2, 8): 54, (2, 10): 13 * L,
                            (4, 4): 4 * L**2, (4, 8): -13 * L, (4, 10): -3 * L**2,
                            (8, 8): 156, (8, 10): 22 * L, (10, 10): 4 * L**2}.items():
            Mm[:, i, j] = c * val
        Mm[:, iu[1], iu[0]] = Mm[:, iu[0], iu[1]]
    else:
        raise ValueError(f"mass must be 'consistent' or 'lumped', got {mass!r}")
    T = _block_rotation(R, 2)
    Tt = np.transpose(T, (0, 2, 1))
    return Tt @ K @ T, Tt @ Mm @ T


# --------------------------------------------------------------------------- CBUSH

def bush_matrix(k6, R, xa, xb, xs):
    """Two-node 6-DOF spring (CBUSH) in the basic system.

    k6 : (6,) diagonal stiffness (or damping) in element axes; R : (3, 3) whose rows are the
    element axes in basic; xa, xb : node positions (m), ``xb=None`` for a grounded bush;
    xs : spring location (m). Rigid links join each node to the spring point, so a bush whose
    spring point is off the line of its nodes couples translations and rotations, as
    Nastran's CBUSH. Returns (12, 12) (or (6, 6) when grounded).
    """
    T6 = np.zeros((6, 6))
    T6[:3, :3] = R
    T6[3:, 3:] = R
    kel = np.diag(np.asarray(k6, dtype=float))
    Ta = T6 @ rigid_offset(np.asarray(xs) - np.asarray(xa))
    if xb is None:
        return Ta.T @ kel @ Ta
    Tb = T6 @ rigid_offset(np.asarray(xs) - np.asarray(xb))
    D = np.hstack([-Ta, Tb])  # relative motion B - A at the spring point, element axes
    return D.T @ kel @ D


# --------------------------------------------------------------------------- CONM2

def conm2_matrix(m, offset, inertia):
    """6×6 mass of a CONM2 at its grid (basic): mass m (kg) at offset (m) from the grid,
    inertia tensor (3, 3) about the mass centre in basic axes (kg·m², positive-definite
    form, i.e. off-diagonals already carry Nastran's minus sign)."""
    Mc = np.zeros((6, 6))
    Mc[:3, :3] = m * np.eye(3)
    Mc[3:, 3:] = inertia
    T = rigid_offset(offset)
    return T.T @ Mc @ T


# --------------------------------------------------------------------------- solids

def _gauss(n):
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def _hex_rule():
    x, w = _gauss(2)
    p = np.array([[a, b, c] for c in x for b in x for a in x])
    wt = np.array([wa * wb * wc for wc in w for wb in w for wa in w])
    return p, wt


_HEX_NODES = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                       [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)


def _hex_shape(p):
    n = 0.125 * np.prod(1 + p[:, None, :] * _HEX_NODES[None], axis=2)  # (q, 8)
    dn = np.empty((p.shape[0], 8, 3))
    for k in range(3):
        o = [j for j in range(3) if j != k]
        dn[:, :, k] = 0.125 * _HEX_NODES[None, :, k] * np.prod(
            1 + p[:, None, o] * _HEX_NODES[None][:, :, o], axis=2)
    return n, dn


def _penta_shape():
    # 2 × 3-point rule: triangle (1/6, 1/6), (2/3, 1/6), (1/6, 2/3) weights 1/6, Gauss in ζ.
    tri = np.array([[1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])
    zx, zw = _gauss(2)
    pts, wts = [], []
    for z, wz in zip(zx, zw):
        for r, s in tri:
            pts.append((r, s, z))
            wts.append(wz / 6)
    pts, wts = np.array(pts), np.array(wts)
    r, s, z = pts.T
    L = np.stack([1 - r - s, r, s], axis=1)
    dL = np.array([[-1, -1], [1, 0], [0, 1]], dtype=float)
    n = np.concatenate([L * (1 - z)[:, None] / 2, L * (1 + z)[:, None] / 2], axis=1)
    dn = np.zeros((len(z), 6, 3))
    for a in range(3):
        for half, sg in ((0, -1), (1, 1)):
            k = a + 3 * half
            dn[:, k, 0] = dL[a, 0] * (1 + sg * z) / 2
            dn[:, k, 1] = dL[a, 1] * (1 + sg * z) / 2
            dn[:, k, 2] = sg * L[:, a] / 2
    return n, dn, wts


def _tet_shape():
    a, b = 0.5854101966249685, 0.1381966011250105
    pts = np.array([[b, b, b], [a, b, b], [b, a, b], [b, b, a]])
    w = np.full(4, 1 / 24)
    r, s, t = pts.T
    n = np.stack([1 - r - s - t, r, s, t], axis=1)
    dn = np.broadcast_to(np.array([[-1, -1, -1], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float),
                         (4, 4, 3)).copy()
    return n, dn, w


def solid_matrices(kind, X, E, nu, rho, mass="consistent"):
    """Linear isoparametric solids: kind "hexa" (8 nodes, 2×2×2 Gauss), "penta" (6 nodes,
    3×2 points) or "tetra" (4 nodes). X : (e, nn, 3) node positions (m); E (Pa), nu, rho
    (kg/m³) arrays (e,). Full integration (no incompatible modes): stiff in bending for
    coarse meshes, exact for constant strain. Returns K, M (e, 6nn, 6nn) with the node
    rotations carrying no stiffness or mass (they are removed by AUTOSPC in assembly).
    """
    X = np.asarray(X, dtype=float)
    e, nn, _ = X.shape
    if kind == "hexa":
        p, w = _hex_rule()
        N, dN = _hex_shape(p)
    elif kind == "penta":
        N, dN, w = _penta_shape()
    elif kind == "tetra":
        N, dN, w = _tet_shape()
    else:
        raise ValueError(f"unknown solid kind {kind!r}")
    E, nu, rho = (np.broadcast_to(np.asarray(a, float), (e,)) for a in (E, nu, rho))
    D = isotropic_elasticity(E, nu)
    K3 = np.zeros((e, 3 * nn, 3 * nn))
    M3 = np.zeros((e, 3 * nn, 3 * nn))
    for q in range(len(w)):
        B, detJ = solid_strain_matrix(dN[q], X, "solid element with non-positive Jacobian "
                                      "(check node order)")
        wd = w[q] * detJ
        K3 += np.einsum("e,eki,ekl,elj->eij", wd, B, D, B)
        if mass == "consistent":
            nn_ = np.outer(N[q], N[q])
            M3 += (rho * wd)[:, None, None] * np.kron(nn_, np.eye(3))[None]
        else:
            M3 += (rho * wd)[:, None, None] * np.kron(np.diag(N[q] * 0 + 1 / nn),
                                                       np.eye(3))[None]
    if mass not in ("consistent", "lumped"):
        raise ValueError(f"mass must be 'consistent' or 'lumped', got {mass!r}")
    return translations_to_six(K3), translations_to_six(M3)


def isotropic_elasticity(E, nu) -> np.ndarray:
    """Isotropic 3-D elasticity matrices D (e, 6, 6) from E (Pa) and nu arrays (e,).

    Strain order xx, yy, zz, xy, yz, zx with engineering shear strains (the order of
    :func:`solid_strain_matrix`).
    """
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    D = np.zeros((E.shape[0], 6, 6))
    D[:, :3, :3] = lam[:, None, None]
    D[:, [0, 1, 2], [0, 1, 2]] += 2 * mu[:, None]
    D[:, [3, 4, 5], [3, 4, 5]] = mu[:, None]
    return D


def solid_strain_matrix(dN, X, bad_jacobian: str) -> tuple[np.ndarray, np.ndarray]:
    """Strain-displacement matrices of isoparametric solids at one integration point.

    Parameters
    ----------
    dN : (nn, 3) ndarray
        Shape-function derivatives with respect to the parent coordinates at the point.
    X : (e, nn, 3) ndarray
        Node positions, m.
    bad_jacobian : str
        The ValueError message when a Jacobian determinant is not positive.

    Returns
    -------
    B : (e, 6, 3 nn) ndarray
        Strains (xx, yy, zz, xy, yz, zx) from the nodes' translations (x, y, z per node).
    detJ : (e,) ndarray
        Jacobian determinants.
    """
    e, nn, _ = X.shape
    Jm = np.einsum("ai,eaj->eij", dN, X)  # (e, 3, 3): d x_j / d xi_i
    detJ = np.linalg.det(Jm)
    if np.any(detJ <= 0):
        raise ValueError(bad_jacobian)
    dx = np.linalg.solve(Jm, np.broadcast_to(dN.T, (e, 3, nn)))  # (e, 3, nn)
    B = np.zeros((e, 6, 3 * nn))
    B[:, 0, 0::3] = dx[:, 0]
    B[:, 1, 1::3] = dx[:, 1]
    B[:, 2, 2::3] = dx[:, 2]
    B[:, 3, 0::3], B[:, 3, 1::3] = dx[:, 1], dx[:, 0]
    B[:, 4, 1::3], B[:, 4, 2::3] = dx[:, 2], dx[:, 1]
    B[:, 5, 0::3], B[:, 5, 2::3] = dx[:, 2], dx[:, 0]
    return B, detJ


def translations_to_six(A3: np.ndarray) -> np.ndarray:
    """(e, 3nn, 3nn) matrices over the nodes' translations as (e, 6nn, 6nn) over all six
    components of each node, the rotation rows and columns zero."""
    e, n3, _ = A3.shape
    nn = n3 // 3
    idx = (6 * np.arange(nn)[:, None] + np.arange(3)[None]).ravel()
    A = np.zeros((e, 6 * nn, 6 * nn))
    A[:, idx[:, None], idx[None, :]] = A3
    return A


# --------------------------------------------------------------------------- shells

def shell_matrices(kind, X, t, E, nu, rho, nsm=0.0, offset=0.0, mass="consistent",
                   laminate=None):
    """Shell element stiffness and mass, basic system.

    kind "quad" (CQUAD4 -> :func:`mitc4_matrices`) or "tria" (CTRIA3 ->
    :func:`tria3_matrices`, CST membrane + DKT plate); X (e, nn, 3) node positions (m);
    t thickness (m), E (Pa), nu, rho (kg/m³), nsm (kg/m²), offset (m, ZOFFS) arrays (e,);
    ``laminate`` a dict of laminate arrays (see :func:`mitc4_matrices`) or None.
    Returns K, M (e, 6nn, 6nn).
    """
    X = np.asarray(X, dtype=float)
    if kind == "quad":
        return mitc4_matrices(X, t, E, nu, rho, nsm, offset, mass, laminate=laminate)
    if kind == "tria":
        return tria3_matrices(X, t, E, nu, rho, nsm, offset, mass, laminate=laminate)
    raise ValueError(f"unknown shell kind {kind!r} (allowed: 'quad', 'tria')")


def _shell_frame(X):
    """Local frames of flat quadrilaterals: rows e_x, e_y, e_z (e, 3, 3) and the 2-D local
    coordinates of the nodes (e, 4, 2), projected on the mean plane through the centroid."""
    c = X.mean(axis=1)
    ez = np.cross(X[:, 2] - X[:, 0], X[:, 3] - X[:, 1])
    ez /= np.linalg.norm(ez, axis=1)[:, None]
    ex = X[:, 1] - X[:, 0] + X[:, 2] - X[:, 3]
    ex -= np.einsum("ei,ei->e", ex, ez)[:, None] * ez
    ex /= np.linalg.norm(ex, axis=1)[:, None]
    ey = np.cross(ez, ex)
    R = np.stack([ex, ey, ez], axis=1)
    xl = np.einsum("eaj,ekj->eak", X - c[:, None], R[:, :2])
    return R, xl


_Q4_NODES = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)


def _q4_shape(xi, eta):
    n = 0.25 * (1 + _Q4_NODES[:, 0] * xi) * (1 + _Q4_NODES[:, 1] * eta)
    dn = np.stack([0.25 * _Q4_NODES[:, 0] * (1 + _Q4_NODES[:, 1] * eta),
                   0.25 * _Q4_NODES[:, 1] * (1 + _Q4_NODES[:, 0] * xi)])  # (2, 4)
    return n, dn


def mitc4_matrices(X, t, E, nu, rho, nsm=0.0, offset=0.0, mass="consistent",
                   drill=1e-3, kappa=5 / 6, laminate=None):
    """Flat 4-node shell: bilinear membrane (2×2 Gauss) + Reissner–Mindlin plate with the
    MITC4 assumed transverse shear strains (Bathe & Dvorkin 1985), free of shear locking
    and of spurious zero-energy modes. Basic system, 6 DOFs per node.

    X (e, 4, 3) m; t m; E Pa; nu; rho kg/m³; nsm kg/m²; offset m (ZOFFS, rigid offset of the
    reference plane along the normal). ``drill``: drilling-rotation penalty as a fraction of
    G·t·A (N·m/rad), acting on the deviation of each node's r_z from the element mean (like
    Nastran's K6ROT, it only removes the singularity). Consistent mass: ρt (+nsm) on the
    translations and ρt³/12 on the two bending rotations; lumped: translations only, A/4 each.
    ``laminate``: None (homogeneous, from t, E, nu) or a dict of arrays in the element axes
    (:mod:`solver.fe.laminate`): "A", "B", "D" (e, 3, 3), "H" (e, 2, 2), "mt" (e,) mass per
    area (kg/m², nsm included) and "mr" (e,) rotary inertia per area (kg); E, nu then only
    set the drilling penalty through A66.
    Returns K, M (e, 24, 24).
    """
    X = np.asarray(X, dtype=float)
    e = X.shape[0]
    bc = lambda a: np.broadcast_to(np.asarray(a, float), (e,))
    t, E, nu, rho, nsm, offset = map(bc, (t, E, nu, rho, nsm, offset))
    R, xl = _shell_frame(X)
    G = E / (2 * (1 + nu))
    Dm = np.zeros((e, 3, 3))
    f = (E * t / (1 - nu**2))
    Dm[:, 0, 0] = Dm[:, 1, 1] = f
    Dm[:, 0, 1] = Dm[:, 1, 0] = f * nu
    Dm[:, 2, 2] = f * (1 - nu) / 2
    Db = Dm * (t**2 / 12)[:, None, None]
    Hs = (kappa * G * t)[:, None, None] * np.eye(2)
    Bc = None
    mt = rho * t + nsm
    mr = rho * t**3 / 12
    gt = G * t
    if laminate is not None:
        Dm, Bc, Db, Hs = (np.asarray(laminate[k], float) for k in ("A", "B", "D", "H"))
        mt, mr = np.asarray(laminate["mt"], float), np.asarray(laminate["mr"], float)
        gt = Dm[:, 2, 2]
    gp = np.array([-1, 1]) / np.sqrt(3)

    def jac(xi, eta):
        _, dn = _q4_shape(xi, eta)
        J = np.einsum("ka,eaj->ekj", dn, xl)  # (e, 2, 2) rows d/dxi, d/deta
        return J, dn

    # covariant transverse shear at the tying points, as rows over the 24 local DOFs:
    # gamma_r = w,r + beta_x x,r + beta_y y,r with beta_x = r_y, beta_y = -r_x
    def cov_shear(xi, eta, comp):
        n, dn = _q4_shape(xi, eta)
        J, _ = jac(xi, eta)
        row = np.zeros((e, 24))
        for a in range(4):
            row[:, 6 * a + 2] = dn[comp, a]
            row[:, 6 * a + 4] = n[a] * J[:, comp, 0]
            row[:, 6 * a + 3] = -n[a] * J[:, comp, 1]
        return row

    gA, gC = cov_shear(0, 1, 0), cov_shear(0, -1, 0)
    gB, gD = cov_shear(1, 0, 1), cov_shear(-1, 0, 1)
    K = np.zeros((e, 24, 24))
    Ml = np.zeros((e, 24, 24))
    area = np.zeros(e)
    for xi in gp:
        for eta in gp:
            n, _ = _q4_shape(xi, eta)
            J, dn = jac(xi, eta)
            detJ = np.linalg.det(J)
            if np.any(detJ <= 0):
                raise ValueError("CQUAD4 with non-positive Jacobian (check node order)")
            Ji = np.linalg.inv(J)
            dx = np.einsum("eij,ja->eia", Ji, dn)  # (e, 2, 4) d/dx, d/dy
            Bm = np.zeros((e, 3, 24))
            Bb = np.zeros((e, 3, 24))
            for a in range(4):
                Bm[:, 0, 6 * a] = dx[:, 0, a]
                Bm[:, 1, 6 * a + 1] = dx[:, 1, a]
                Bm[:, 2, 6 * a] = dx[:, 1, a]
                Bm[:, 2, 6 * a + 1] = dx[:, 0, a]
                Bb[:, 0, 6 * a + 4] = dx[:, 0, a]
                Bb[:, 1, 6 * a + 3] = -dx[:, 1, a]
                Bb[:, 2, 6 * a + 4] = dx[:, 1, a]
                Bb[:, 2, 6 * a + 3] = -dx[:, 0, a]
            cov = np.stack([0.5 * (1 + eta) * gA + 0.5 * (1 - eta) * gC,
                            0.5 * (1 + xi) * gB + 0.5 * (1 - xi) * gD], axis=1)
            Bs = np.einsum("eij,ejk->eik", Ji, cov)  # (e, 2, 24) gamma_xz, gamma_yz
            K += detJ[:, None, None] * (
                np.einsum("eki,ekl,elj->eij", Bm, Dm, Bm)
                + np.einsum("eki,ekl,elj->eij", Bb, Db, Bb)
                + np.einsum("eki,ekl,elj->eij", Bs, Hs, Bs))
            if Bc is not None:
                c = np.einsum("eki,ekl,elj->eij", Bm, Bc, Bb)
                K += detJ[:, None, None] * (c + np.transpose(c, (0, 2, 1)))
            area += detJ
            if mass == "consistent":
                nn_ = np.outer(n, n)
                for c, m in ((0, mt), (1, mt), (2, mt), (3, mr), (4, mr)):
                    Ml[:, c::6, c::6] += (m * detJ)[:, None, None] * nn_[None]
    if mass == "lumped":
        for c in (0, 1, 2):
            Ml[:, np.arange(c, 24, 6), np.arange(c, 24, 6)] = (mt * area / 4)[:, None]
    elif mass != "consistent":
        raise ValueError(f"mass must be 'consistent' or 'lumped', got {mass!r}")
    kd = drill * gt * area
    P = np.eye(4) - 0.25
    idx = np.arange(5, 24, 6)
    K[:, idx[:, None], idx[None, :]] += kd[:, None, None] * P[None]
    T = _block_rotation(R, 4)
    if np.any(offset):
        T = T @ _offset_blocks(offset[:, None] * R[:, 2])
    Tt = np.transpose(T, (0, 2, 1))
    return Tt @ K @ T, Tt @ Ml @ T


def _offset_blocks(r, n_nodes=4):
    """Block-diagonal (e, 6n, 6n) rigid offsets of the n nodes of each element by r (e, 3)."""
    e = r.shape[0]
    out = np.zeros((e, 6 * n_nodes, 6 * n_nodes))
    ro = rigid_offset(r)
    for a in range(n_nodes):
        out[:, 6 * a:6 * a + 6, 6 * a:6 * a + 6] = ro
    return out


# --------------------------------------------------------------------------- CTRIA3

def _tria_frame(X):
    """Local frames of triangles: rows e_x (G1 -> G2, as Nastran's CTRIA3), e_y, e_z (normal,
    right-handed with the node order), shape (e, 3, 3), and the 2-D local node coordinates
    about the centroid (e, 3, 2)."""
    ez = np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])
    nz = np.linalg.norm(ez, axis=1)
    d12 = np.linalg.norm(X[:, 1] - X[:, 0], axis=1)
    if np.any(nz <= 1e-12 * np.maximum(d12, 1e-300) ** 2):
        raise ValueError("CTRIA3 with collinear or coincident grids (zero area)")
    ez /= nz[:, None]
    ex = (X[:, 1] - X[:, 0]) / d12[:, None]
    ey = np.cross(ez, ex)
    R = np.stack([ex, ey, ez], axis=1)
    xl = np.einsum("eaj,ekj->eak", X - X.mean(axis=1)[:, None], R[:, :2])
    return R, xl


# DKT quadratic field: corners 0, 1, 2 then mid-sides of the edges (0,1), (1,2), (2,0)
_TRI_EDGES = ((0, 1), (1, 2), (2, 0))


def _dkt_rotation_map(xl):
    """Map (e, 6, 2, 18) from the 18 local DOFs to the rotations (beta_x, beta_y) at the six
    nodes of the DKT quadratic field (Batoz, Bathe & Ho 1980).

    beta_x = r_y and beta_y = -r_x at the corners (so that Kirchhoff's beta = -grad w). At the
    mid-side k of edge (i, j), of length L and unit tangent s: the tangential component is
    -dw/ds of the cubic w along the edge (Kirchhoff constraint at the mid-side), the normal
    component is the mean of the corner values (linear along the edge). Together:
    beta_k = (beta_i + beta_j)/2 - (3/4) s s^T (beta_i + beta_j) - (3 / (2 L)) s (w_j - w_i).
    """
    e = xl.shape[0]
    Bq = np.zeros((e, 6, 2, 18))
    for a in range(3):
        Bq[:, a, 0, 6 * a + 4] = 1.0
        Bq[:, a, 1, 6 * a + 3] = -1.0
    for k, (i, j) in enumerate(_TRI_EDGES):
        d = xl[:, j] - xl[:, i]
        L = np.linalg.norm(d, axis=1)
        s = d / L[:, None]
        A = 0.5 * np.eye(2)[None] - 0.75 * np.einsum("ei,ej->eij", s, s)
        Bq[:, 3 + k] = np.einsum("eij,ejd->eid", A, Bq[:, i] + Bq[:, j])
        g = (1.5 / L)[:, None] * s
        Bq[:, 3 + k, :, 6 * j + 2] -= g
        Bq[:, 3 + k, :, 6 * i + 2] += g
    return Bq


def _quadratic_tri_gradients(lam, dL):
    """Gradients (e, 6, 2) of the six quadratic triangle shape functions (corner
    L_i (2 L_i - 1), mid-side 4 L_i L_j on ``_TRI_EDGES``) at area coordinates lam (3,),
    given the constant gradients of the area coordinates dL (e, 3, 2)."""
    g = np.empty(dL.shape[:1] + (6, 2))
    for a in range(3):
        g[:, a] = (4 * lam[a] - 1) * dL[:, a]
    for k, (i, j) in enumerate(_TRI_EDGES):
        g[:, 3 + k] = 4 * (lam[j] * dL[:, i] + lam[i] * dL[:, j])
    return g


def tria3_matrices(X, t, E, nu, rho, nsm=0.0, offset=0.0, mass="consistent", drill=1e-3,
                   laminate=None):
    """Flat 3-node shell: constant-strain (CST) membrane + discrete Kirchhoff triangle (DKT,
    Batoz, Bathe & Ho 1980) plate. Basic system, 6 DOFs per node, node by node.

    The DKT interpolates the rotations quadratically and imposes the Kirchhoff constraint
    at the corners and edge mid-sides, so it has no transverse-shear energy (thin-plate
    theory, no shear locking), passes the constant-curvature patch test and has exactly
    the rigid-body zero-energy modes. Curvatures are linear; a 3-point mid-side rule
    integrates the bending energy exactly.

    X (e, 3, 3) m; t m; E Pa; nu; rho kg/m³; nsm kg/m²; offset m (ZOFFS, rigid offset of the
    reference plane along the normal). ``drill``: drilling-rotation penalty as a fraction of
    G·t·A (N·m/rad) on the deviation of each node's r_z from the element mean, the same as
    :func:`mitc4_matrices`. Consistent mass: linear shape functions, ρt (+nsm) on the
    translations and ρt³/12 on the two bending rotations (as the CQUAD4); lumped:
    translations only, A/3 each. ``laminate``: as :func:`mitc4_matrices` (its "H" is not
    used: the DKT has no transverse shear). Returns K, M (e, 18, 18).
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 3 or X.shape[1:] != (3, 3):
        raise ValueError(f"X must have shape (e, 3, 3), got {X.shape}")
    if mass not in ("consistent", "lumped"):
        raise ValueError(f"mass must be 'consistent' or 'lumped', got {mass!r}")
    e = X.shape[0]
    bc = lambda a: np.broadcast_to(np.asarray(a, float), (e,))
    t, E, nu, rho, nsm, offset = map(bc, (t, E, nu, rho, nsm, offset))
    R, xl = _tria_frame(X)
    x, y = xl[..., 0], xl[..., 1]
    # area coordinates L_i = (a_i + b_i x + c_i y) / (2A); (i, j, k) cyclic
    b = np.stack([y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]], axis=1)
    c = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], axis=1)
    area2 = b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1]   # 2A > 0: e_z follows the node order
    area = 0.5 * area2
    dL = np.stack([b, c], axis=2) / area2[:, None, None]   # (e, 3, 2)
    G = E / (2 * (1 + nu))
    Dm = np.zeros((e, 3, 3))
    f = E * t / (1 - nu**2)
    Dm[:, 0, 0] = Dm[:, 1, 1] = f
    Dm[:, 0, 1] = Dm[:, 1, 0] = f * nu
    Dm[:, 2, 2] = f * (1 - nu) / 2
    Db = Dm * (t**2 / 12)[:, None, None]
    Bc = None
    mt, mr, gt = rho * t + nsm, rho * t**3 / 12, G * t
    if laminate is not None:
        Dm, Bc, Db = (np.asarray(laminate[k], float) for k in ("A", "B", "D"))
        mt, mr = np.asarray(laminate["mt"], float), np.asarray(laminate["mr"], float)
        gt = Dm[:, 2, 2]

    Bm = np.zeros((e, 3, 18))
    for a in range(3):
        Bm[:, 0, 6 * a] = dL[:, a, 0]
        Bm[:, 1, 6 * a + 1] = dL[:, a, 1]
        Bm[:, 2, 6 * a] = dL[:, a, 1]
        Bm[:, 2, 6 * a + 1] = dL[:, a, 0]
    K = area[:, None, None] * np.einsum("eki,ekl,elj->eij", Bm, Dm, Bm)

    Bq = _dkt_rotation_map(xl)
    for lam in ((0.5, 0.5, 0.0), (0.0, 0.5, 0.5), (0.5, 0.0, 0.5)):
        dN = _quadratic_tri_gradients(np.array(lam), dL)   # (e, 6, 2)
        # curvatures (d beta_x/dx, d beta_y/dy, d beta_x/dy + d beta_y/dx)
        Bb = np.stack([np.einsum("ea,ead->ed", dN[..., 0], Bq[:, :, 0]),
                       np.einsum("ea,ead->ed", dN[..., 1], Bq[:, :, 1]),
                       np.einsum("ea,ead->ed", dN[..., 1], Bq[:, :, 0])
                       + np.einsum("ea,ead->ed", dN[..., 0], Bq[:, :, 1])], axis=1)
        K += (area / 3)[:, None, None] * np.einsum("eki,ekl,elj->eij", Bb, Db, Bb)
        if Bc is not None:
            cpl = np.einsum("eki,ekl,elj->eij", Bm, Bc, Bb)
            K += (area / 3)[:, None, None] * (cpl + np.transpose(cpl, (0, 2, 1)))

    kd = drill * gt * area
    idx = np.arange(5, 18, 6)
    K[:, idx[:, None], idx[None, :]] += kd[:, None, None] * (np.eye(3) - 1 / 3)[None]

    Ml = np.zeros((e, 18, 18))
    if mass == "consistent":
        nn_ = (np.ones((3, 3)) + np.eye(3)) / 12        # integral of N_a N_b over A, / A
        for comp, m in ((0, mt), (1, mt), (2, mt), (3, mr), (4, mr)):
            Ml[:, comp::6, comp::6] = (m * area)[:, None, None] * nn_[None]
    else:
        for comp in (0, 1, 2):
            Ml[:, np.arange(comp, 18, 6), np.arange(comp, 18, 6)] = (mt * area / 3)[:, None]
    T = _block_rotation(R, 3)
    if np.any(offset):
        T = T @ _offset_blocks(offset[:, None] * R[:, 2], 3)
    Tt = np.transpose(T, (0, 2, 1))
    return Tt @ K @ T, Tt @ Ml @ T
