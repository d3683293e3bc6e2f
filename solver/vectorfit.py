"""Vector fitting: a common-pole rational model of sampled FRFs (tabulated tables).

Gustavsen & Semlyen (1999): poles are relocated iteratively by fitting σ(s)·H(s) with a
common σ, then residues follow from one linear least-squares solve. The fitted model is a
:class:`solver.frf.PoleResidue`, the evaluator of tabulated tables.
"""

from __future__ import annotations

import numpy as np

from .frf import PoleResidue

__all__ = ["elem_scale", "fit_grid", "vector_fit"]


def _basis(s: np.ndarray, poles: np.ndarray) -> np.ndarray:
    return np.column_stack([1.0 / (s[:, None] - poles[None, :]), np.ones_like(s), s])


def elem_scale(H: np.ndarray) -> np.ndarray:
    """Per-element RMS magnitude (floor: 1e-12 of the largest) used to weight the fit."""
    scale = np.sqrt(np.mean(np.abs(H) ** 2, axis=0))
    return np.maximum(scale, 1e-12 * max(scale.max(), 1e-300))


def vector_fit(f_hz: np.ndarray, H: np.ndarray, n_poles: int, n_iter: int = 12,
               weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Common-pole rational fit of K sampled FRFs by vector fitting (Gustavsen & Semlyen 1999).

    Parameters
    ----------
    f_hz : (G,) ndarray
        Frequencies, Hz.
    H : (G, K) complex ndarray
        Samples.
    n_poles : int
        Number of (complex) poles N; starting poles are lightly damped and spread
        logarithmically over the band.
    n_iter : int
        Pole-relocation iterations.
    weight : (K,) ndarray, optional
        Per-element scale; each column is divided by it (relative fit).

    Returns
    -------
    poles : (N,) complex ndarray
        The fitted poles, rad/s; positive-real-part poles are reflected.
    coef : (N + 2, K) complex ndarray
        Residues c_r, then d and e, with ``H ~ sum c_r/(s - a_r) + d + e s``.
    rms : float
        Weighted relative RMS misfit on the samples.
    """
    f = np.asarray(f_hz, dtype=float)
    s = 2j * np.pi * f
    w = np.ones(H.shape[1]) if weight is None else np.asarray(weight, dtype=float)
    Hw = H / w
    g, k = Hw.shape
    fmin = max(f[f > 0].min() if np.any(f > 0) else 1.0, 1e-3)
    beta = 2 * np.pi * np.geomspace(fmin, max(f.max(), 2 * fmin), n_poles)
    poles = -beta / 100 + 1j * beta
    for _ in range(n_iter):
        phi = 1.0 / (s[:, None] - poles[None, :])                 # (G, N)
        base = np.column_stack([phi, np.ones(g), s])                # (G, N+2)
        q, _ = np.linalg.qr(base)                                   # (G, N+2)
        # sigma(s) H(s) - H_fit(s) = H: project out the per-element unknowns and
        # solve for sigma's residues from the stacked orthogonal complement.
        blocks = []
        rhs = []
        for j in range(k):
            A2 = -Hw[:, j:j + 1] * phi
            blocks.append(A2 - q @ (q.conj().T @ A2))
            rhs.append(Hw[:, j] - q @ (q.conj().T @ Hw[:, j]))
        ct, *_ = np.linalg.lstsq(np.vstack(blocks), np.concatenate(rhs), rcond=None)
        new = np.linalg.eigvals(np.diag(poles) - np.ones((n_poles, 1)) @ ct[None, :])
        new = np.where(new.real > 0, -new.real + 1j * new.imag, new)
        poles = new
    base = _basis(s, poles)
    coef, *_ = np.linalg.lstsq(base, Hw, rcond=None)
    rms = float(np.sqrt(np.mean(np.abs(base @ coef - Hw) ** 2)))
    return poles, coef * w, rms


def fit_grid(f_hz: np.ndarray, H: np.ndarray, n_poles: int | None, tol: float,
             names=()) -> tuple[PoleResidue, float]:
    """Fit (G, O, I) FRF samples on a grid: the smallest pole count of 4, 8, ... 60 (or
    ``n_poles``) reaching the relative RMS misfit ``tol``, else the best one.

    Returns the fitted model H(s) = Σ c_r/(s − a_r) + d + e·s as a :class:`PoleResidue`
    (valid on the grid only) and its relative RMS misfit.
    """
    shape = H.shape[1:]
    Hk = H.reshape(H.shape[0], -1)
    scale = elem_scale(H).reshape(-1)
    candidates = [n_poles] if n_poles else list(range(4, 61, 4))
    best = None
    for n in candidates:
        if n + 2 > f_hz.size:
            break
        poles, coef, rms = vector_fit(f_hz, Hk, n, weight=scale)
        if best is None or rms < best[2]:
            best = (poles, coef, rms, n)
        if rms <= tol:
            break
    if best is None:
        raise ValueError(f"grid of {f_hz.size} points too short for a rational fit")
    poles, coef = best[0], best[1]
    r = poles.size
    o, i = shape
    direct = np.zeros((3, o, i), dtype=complex)
    direct[0], direct[1] = coef[r].reshape(o, i), coef[r + 1].reshape(o, i)
    return PoleResidue(poles, coef[:r].reshape(r, o, i), direct, tuple(names)), best[2]
