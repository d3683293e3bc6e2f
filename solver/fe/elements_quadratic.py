"""Quadratic solids: 10-node tetrahedron (CTETRA10), 15-node pentahedron (CPENTA15) and
20-node hexahedron (CHEXA20).

Isoparametric, full integration: the tetrahedron with a collapsed-cube (Stroud conical)
4×4×4 Gauss rule, exact for the consistent mass (degree 4) and the stiffness of curved
elements to high order; the pentahedron with a collapsed-square 3×3 rule on the triangle
(exact to degree 5) times 3-point Gauss through the thickness; the hexahedron with 3×3×3
Gauss. Shape functions (natural
coordinates, node order as Nastran's cards):

* CTETRA10: corners G1-G4 at L1..L4 = 1 (L1 = 1 − r − s − t, L2 = r, L3 = s, L4 = t),
  N = L(2L − 1); mid-side G5 (1-2), G6 (2-3), G7 (3-1), G8 (1-4), G9 (2-4), G10 (3-4),
  N = 4 Li Lj.
* CPENTA15: corners G1-G3 on the face ζ = −1 and G4-G6 on ζ = +1 (area coordinates
  L1 = 1 − r − s, L2 = r, L3 = s), N = L(2L − 1)(1 + ζζi)/2 − L(1 − ζ²)/2; mid-edge G7-G9
  (triangle edges 1-2, 2-3, 3-1 at ζ = −1), G10-G12 (edges 1-4, 2-5, 3-6), G13-G15 (edges
  4-5, 5-6, 6-4), N = 2 Li Lj (1 + ζζk) on the triangle edges and Li (1 − ζ²) on the
  edges through the thickness.
* CHEXA20: corners G1-G8 of the cube [−1, 1]³ (G1-G4 at ζ = −1), serendipity
  N = (1 + ξξi)(1 + ηηi)(1 + ζζi)(ξξi + ηηi + ζζi − 2)/8; mid-edge G9-G12 (bottom face
  edges 1-2, 2-3, 3-4, 4-1), G13-G16 (vertical edges 1-5 ... 4-8), G17-G20 (top face edges
  5-6 ... 8-5), N = (1 − ξ²)(1 + ηηi)(1 + ζζi)/4 and permutations.

The kernels return the natural-coordinate rule and shape functions consumed by
:func:`solid_matrices_q`, which forms K, M (e, 6nn, 6nn) as
:func:`solver.fe.elements.solid_matrices` (rotations carry nothing; AUTOSPC removes them).
"""

from __future__ import annotations

import numpy as np

from .elements import isotropic_elasticity, solid_strain_matrix, translations_to_six

__all__ = ["hexa20_rule", "penta15_rule", "solid_matrices_q", "tetra10_rule"]

_TET_EDGES = ((0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3))


def _tet_points(n: int = 4):
    """Collapsed-cube rule on the unit tetrahedron (volume 1/6): points (q, 3), weights."""
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = (x + 1) / 2, w / 2
    pts, wts = [], []
    for u, wu in zip(x, w):
        for v, wv in zip(x, w):
            for z, wz in zip(x, w):
                pts.append((u, v * (1 - u), z * (1 - u) * (1 - v)))
                wts.append(wu * wv * wz * (1 - u) ** 2 * (1 - v))
    return np.array(pts), np.array(wts)


def tetra10_rule(n: int = 4):
    """(N (q, 10), dN/d(r, s, t) (q, 10, 3), weights (q,)) of the 10-node tetrahedron."""
    p, w = _tet_points(n)
    L = np.stack([1 - p.sum(axis=1), p[:, 0], p[:, 1], p[:, 2]], axis=1)     # (q, 4)
    dL = np.array([[-1, -1, -1], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    q = p.shape[0]
    N = np.zeros((q, 10))
    dN = np.zeros((q, 10, 3))
    for a in range(4):
        N[:, a] = L[:, a] * (2 * L[:, a] - 1)
        dN[:, a] = (4 * L[:, a] - 1)[:, None] * dL[a]
    for k, (i, j) in enumerate(_TET_EDGES):
        N[:, 4 + k] = 4 * L[:, i] * L[:, j]
        dN[:, 4 + k] = 4 * (L[:, j, None] * dL[i] + L[:, i, None] * dL[j])
    return N, dN, w


_TRI_EDGES = ((0, 1), (1, 2), (2, 0))


def _tri_points(n: int = 3):
    """Collapsed-square rule on the unit triangle (area 1/2): points (q, 2), weights."""
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = (x + 1) / 2, w / 2
    pts = [(u, v * (1 - u)) for u in x for v in x]
    wts = [wu * wv * (1 - u) for u, wu in zip(x, w) for wv in w]
    return np.array(pts), np.array(wts)


def penta15_rule(n: int = 3):
    """(N (q, 15), dN/d(r, s, ζ) (q, 15, 3), weights (q,)) of the 15-node pentahedron."""
    tp, tw = _tri_points(n)
    zx, zw = np.polynomial.legendre.leggauss(n)
    p = np.array([[r, s, z] for z in zx for r, s in tp])
    w = np.array([a * b for b in zw for a in tw])
    q = p.shape[0]
    r, s, z = p.T
    L = np.stack([1 - r - s, r, s], axis=1)
    dL = np.array([[-1, -1], [1, 0], [0, 1]], dtype=float)
    N = np.zeros((q, 15))
    dN = np.zeros((q, 15, 3))
    for a in range(3):
        for half, zi in ((0, -1.0), (1, 1.0)):
            k = a + 3 * half
            La, fz = L[:, a], 1 + zi * z
            N[:, k] = 0.5 * La * ((2 * La - 1) * fz - (1 - z**2))
            dNdL = 0.5 * ((4 * La - 1) * fz - (1 - z**2))
            dN[:, k, :2] = dNdL[:, None] * dL[a]
            dN[:, k, 2] = 0.5 * La * ((2 * La - 1) * zi + 2 * z)
        # edge through the thickness a - (a + 3): G10-G12
        N[:, 9 + a] = L[:, a] * (1 - z**2)
        dN[:, 9 + a, :2] = (1 - z**2)[:, None] * dL[a]
        dN[:, 9 + a, 2] = -2 * z * L[:, a]
    for m, (i, j) in enumerate(_TRI_EDGES):
        for base, zi in ((6, -1.0), (12, 1.0)):      # G7-G9 bottom, G13-G15 top
            fz = 1 + zi * z
            N[:, base + m] = 2 * L[:, i] * L[:, j] * fz
            dN[:, base + m, :2] = (2 * fz)[:, None] * (L[:, j, None] * dL[i] + L[:, i, None] * dL[j])
            dN[:, base + m, 2] = 2 * L[:, i] * L[:, j] * zi
    return N, dN, w


_HEX_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                         [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
_HEX_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 5), (2, 6), (3, 7),
              (4, 5), (5, 6), (6, 7), (7, 4))


def hexa20_rule(n: int = 3):
    """(N (q, 20), dN/d(ξ, η, ζ) (q, 20, 3), weights (q,)) of the 20-node hexahedron."""
    x, w = np.polynomial.legendre.leggauss(n)
    p = np.array([[a, b, c] for c in x for b in x for a in x])
    wt = np.array([wa * wb * wc for wc in w for wb in w for wa in w])
    q = p.shape[0]
    N = np.zeros((q, 20))
    dN = np.zeros((q, 20, 3))
    for a, c in enumerate(_HEX_CORNERS):
        f = 1 + p * c                                    # (q, 3)
        s = (p * c).sum(axis=1) - 2
        N[:, a] = f.prod(axis=1) * s / 8
        for k in range(3):
            o = [j for j in range(3) if j != k]
            dN[:, a, k] = c[k] * f[:, o].prod(axis=1) * (s + f[:, k]) / 8
    for m, (i, j) in enumerate(_HEX_EDGES):
        mid = (_HEX_CORNERS[i] + _HEX_CORNERS[j]) / 2     # one coordinate is 0
        k0 = int(np.flatnonzero(mid == 0)[0])
        o = [j2 for j2 in range(3) if j2 != k0]
        g = 1 + p[:, o] * mid[o]                          # (q, 2)
        N[:, 8 + m] = (1 - p[:, k0] ** 2) * g.prod(axis=1) / 4
        dN[:, 8 + m, k0] = -2 * p[:, k0] * g.prod(axis=1) / 4
        dN[:, 8 + m, o[0]] = (1 - p[:, k0] ** 2) * mid[o[0]] * g[:, 1] / 4
        dN[:, 8 + m, o[1]] = (1 - p[:, k0] ** 2) * mid[o[1]] * g[:, 0] / 4
    return N, dN, wt


#: the integration rule (shape functions, their derivatives, weights) of each quadratic solid
_RULES = {"tetra10": tetra10_rule, "hexa20": hexa20_rule, "penta15": penta15_rule}


def solid_matrices_q(kind: str, X, E, nu, rho, mass: str = "consistent"):
    """K, M (e, 6nn, 6nn), basic system, of quadratic solids.

    Parameters
    ----------
    kind : "tetra10", "penta15" or "hexa20".
    X : (e, nn, 3) node positions (m), Nastran node order.
    E (Pa), nu, rho (kg/m³) : arrays (e,).
    mass : "consistent" or "lumped" (row sums of the consistent matrix scaled to the
        element mass; for quadratic elements the corner row sums are negative, so lumped
        uses the diagonal scaling of Hinton, Rock & Zienkiewicz 1976 instead).
    """
    X = np.asarray(X, dtype=float)
    e, nn, _ = X.shape
    if kind not in _RULES:
        raise ValueError(f"unknown quadratic solid {kind!r}")
    N, dN, w = _RULES[kind]()
    if N.shape[1] != nn:
        raise ValueError(f"{kind}: {nn} nodes given, {N.shape[1]} needed")
    E, nu, rho = (np.broadcast_to(np.asarray(a, float), (e,)) for a in (E, nu, rho))
    D = isotropic_elasticity(E, nu)
    K3 = np.zeros((e, 3 * nn, 3 * nn))
    Ms = np.zeros((e, nn, nn))                      # scalar mass, per unit density
    for q in range(len(w)):
        B, detJ = solid_strain_matrix(dN[q], X, f"{kind} element with non-positive Jacobian "
                                      "(node order or mid-side node placement)")
        wd = w[q] * detJ
        K3 += np.einsum("e,eki,ekl,elj->eij", wd, B, D, B)
        Ms += (rho * wd)[:, None, None] * np.outer(N[q], N[q])[None]
    if mass == "lumped":
        total = Ms.sum(axis=(1, 2))
        d = np.einsum("eii->ei", Ms)
        Ms = np.einsum("ei,ij->eij", d * (total / d.sum(axis=1))[:, None], np.eye(nn))
    elif mass != "consistent":
        raise ValueError(f"mass must be 'consistent' or 'lumped', got {mass!r}")
    M3 = np.einsum("eab,ij->eaibj", Ms, np.eye(3)).reshape(e, 3 * nn, 3 * nn)
    return translations_to_six(K3), translations_to_six(M3)
