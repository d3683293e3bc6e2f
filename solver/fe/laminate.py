"""Classical lamination theory for PCOMP/PCOMPG: ply stiffnesses -> A, B, D and shear H.

For plies k = 1..n from the bottom (``z0`` = PCOMP Z0, default −h/2) with reduced in-plane
stiffness ``Q_k`` (material axes 1-2) rotated by the ply angle θ_k to the element's material
axes (x, y):

    A = Σ Q̄_k (z_k − z_{k−1})          membrane (N/m)
    B = ½ Σ Q̄_k (z_k² − z_{k−1}²)      membrane-bending coupling (N)
    D = ⅓ Σ Q̄_k (z_k³ − z_{k−1}³)      bending (N·m)
    H = κ Σ Ḡ_k (z_k − z_{k−1})        transverse shear (N/m), κ = 5/6

with the strain vector (ε_x, ε_y, γ_xy) and curvatures of the shell kernels (engineering
shear strain), so N = A ε + B κ and M = B ε + D κ. H uses the first-order shear factor 5/6
on the thickness-weighted ply shear moduli (Nastran derives it from the laminate's
bending stress distribution instead; both agree for a single homogeneous ply).

Ply materials: MAT8 (E1, E2, ν12, G12, G1Z, G2Z), MAT1 (isotropic), MAT2 (G11..G33 in-plane;
its transverse shear is taken as G33 — an assumption, MAT2 has no transverse terms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Ply", "Laminate", "laminate", "q_isotropic", "q_orthotropic", "rotate_q",
           "rotate_shear"]


@dataclass
class Ply:
    """One ply: reduced stiffness Q (3, 3) Pa and transverse shear Gs (2, 2) Pa
    ((γ_1z, γ_2z) in material axes), thickness t (m), angle θ (deg), density ρ (kg/m³)."""

    Q: np.ndarray
    Gs: np.ndarray
    t: float
    theta_deg: float
    rho: float = 0.0


@dataclass
class Laminate:
    """Stiffness resultants in the element's material axes and the mass per area.

    Attributes
    ----------
    A, B, D : (3, 3) N/m, N, N·m. H : (2, 2) N/m (γ_xz, γ_yz).
    thickness : total h (m). z0 : bottom surface from the reference plane (m).
    mass_per_area : Σ ρ_k t_k (kg/m²). rotary : Σ ρ_k (z_k³ − z_{k−1}³)/3 (kg).
    """

    A: np.ndarray
    B: np.ndarray
    D: np.ndarray
    H: np.ndarray
    thickness: float
    z0: float
    mass_per_area: float
    rotary: float


def q_orthotropic(E1, E2, nu12, G12, G1z=None, G2z=None):
    """Reduced stiffness of an orthotropic ply in plane stress (MAT8) and its transverse
    shear moduli (G1Z, G2Z; blank → G12, the common vendor default)."""
    nu21 = nu12 * E2 / E1
    d = 1.0 - nu12 * nu21
    Q = np.array([[E1 / d, nu12 * E2 / d, 0.0], [nu12 * E2 / d, E2 / d, 0.0],
                  [0.0, 0.0, G12]])
    Gs = np.diag([G12 if G1z is None else G1z, G12 if G2z is None else G2z])
    return Q, Gs


def q_isotropic(E, nu, G=None):
    """Reduced stiffness and transverse shear of an isotropic ply (MAT1)."""
    G = E / (2 * (1 + nu)) if G is None else G
    return q_orthotropic(E, E, nu, G, G, G)


def rotate_q(Q, theta_deg):
    """Q̄ in axes rotated by −θ from the ply's: the ply's 1-axis at θ (deg, counter-clockwise
    about the normal) from x. Engineering shear strain."""
    c, s = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
    # strain transformation (x, y, γxy) -> (1, 2, γ12)
    Te = np.array([[c * c, s * s, c * s], [s * s, c * c, -c * s],
                   [-2 * c * s, 2 * c * s, c * c - s * s]])
    return Te.T @ Q @ Te


def rotate_shear(Gs, theta_deg):
    """Transverse shear moduli (γ_xz, γ_yz) of a ply at θ (deg)."""
    c, s = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
    r = np.array([[c, s], [-s, c]])     # (γ1z, γ2z) = r (γxz, γyz)
    return r.T @ Gs @ r


def laminate(plies: list[Ply], z0: float | None = None, kappa: float = 5 / 6,
             theta_offset_deg: float = 0.0) -> Laminate:
    """A, B, D, H of a stack of plies (bottom first); ``z0`` None = −h/2 (symmetric about
    the reference plane); ``theta_offset_deg`` adds the element's material angle."""
    t = np.array([p.t for p in plies], dtype=float)
    if np.any(t <= 0):
        raise ValueError("ply thickness must be > 0")
    h = float(t.sum())
    z0 = -h / 2 if z0 is None else float(z0)
    z = z0 + np.concatenate([[0.0], np.cumsum(t)])
    A, B, D, H = (np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((2, 2)))
    m = r = 0.0
    for k, p in enumerate(plies):
        Qb = rotate_q(p.Q, p.theta_deg + theta_offset_deg)
        a, b = z[k], z[k + 1]
        A += Qb * (b - a)
        B += Qb * (b**2 - a**2) / 2
        D += Qb * (b**3 - a**3) / 3
        H += kappa * rotate_shear(p.Gs, p.theta_deg + theta_offset_deg) * (b - a)
        m += p.rho * (b - a)
        r += p.rho * (b**3 - a**3) / 3
    return Laminate(A, B, D, H, h, z0, m, r)
