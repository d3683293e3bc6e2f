"""Real modes of K φ = ω² M φ by shift-invert Lanczos (ARPACK via scipy ``eigsh``).

The operator (K − σM)⁻¹ is applied through a sparse factorisation: CHOLMOD (from the
``sksparse_minimal`` wheel, LLᵀ of an SPD matrix) when K − σM is positive definite — always
for σ < 0 with K positive semi-definite and M positive definite on the free DOFs, which is
why the default shift is negative: rigid-body modes (ω = 0) of free-free models are then
found like any other — or scipy's SuperLU (``splu``, general LU) otherwise or on request.

Modes up to a cut-off frequency are found by repeated requests with a growing number of
modes until the highest one found exceeds the cut-off (reusing the factorisation).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["Modes", "factorize", "solve_modes"]


@dataclass
class Modes:
    """Mass-normalised real modes: Φᵀ M Φ = I, Φᵀ K Φ = diag(ω²).

    Attributes:
        freq_hz: (m,) natural frequencies, Hz (negative round-off eigenvalues give 0).
        eigenvalues: (m,) ω² in (rad/s)².
        phi: (n, m) mode shapes over the free DOFs.
        info: solver, shift, factor and solve times (s), number of requests.
    """

    freq_hz: np.ndarray
    eigenvalues: np.ndarray
    phi: np.ndarray
    info: dict


def factorize(A: sp.spmatrix, method: str = "auto"):
    """Return (solve function, method used) for the sparse symmetric matrix A.

    method: "cholmod" (SPD only; ValueError if not positive definite), "splu", or "auto"
    (CHOLMOD, falling back to splu when A is not positive definite).
    """
    if method not in ("auto", "cholmod", "splu"):
        raise ValueError(f"method must be 'auto', 'cholmod' or 'splu', got {method!r}")
    A = sp.csc_matrix(A)
    if method in ("auto", "cholmod"):
        try:
            from sksparse_minimal import SparseCholesky

            # cholespy reads the lower triangle of a symmetric CSC matrix
            chol = SparseCholesky(sp.csc_matrix(sp.tril(A)))
            b = np.random.default_rng(0).standard_normal(A.shape[0])
            x = chol.solve_A(b)
            # normwise backward error (independent of the conditioning of A)
            anorm = abs(A).sum(axis=1).max()
            res = np.abs(A @ x - b).max() / (anorm * np.abs(x).max() + np.abs(b).max())
            if not np.isfinite(res) or res > 1e-6:
                raise np.linalg.LinAlgError(f"factorisation residual {res:.1e}")
            return chol.solve_A, "cholmod"
        except Exception as exc:  # not SPD, or the backend is missing
            if method == "cholmod":
                raise ValueError(f"CHOLMOD factorisation failed ({exc}); K - sigma*M must be "
                                 "positive definite (use a negative shift) or use 'splu'") from exc
    lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
    return lu.solve, "splu"


def _dense_modes(K, M, sigma):
    """All finite eigenpairs of a small pencil with M possibly singular (massless DOFs):
    eigenvalues μ of L⁻¹ M L⁻ᵀ, K − σM = LLᵀ, give λ = σ + 1/μ (μ → 0: infinite modes)."""
    import scipy.linalg as sla

    L = np.linalg.cholesky(K - sigma * M)
    C = sla.solve_triangular(L, sla.solve_triangular(L, M, lower=True).T, lower=True)
    mu, y = np.linalg.eigh(0.5 * (C + C.T))
    keep = mu > 1e-12 * max(mu.max(), 1e-300)
    v = sla.solve_triangular(L.T, y[:, keep], lower=False)
    return sigma + 1.0 / mu[keep], v


def solve_modes(K, M, fmax_hz: float = 30.0, shift_hz: float | None = None,
                method: str = "auto", n_start: int = 20, max_modes: int | None = None,
                progress: bool = False, tol: float = 0.0) -> Modes:
    """All modes with frequency ≤ ``fmax_hz`` (Hz) of the pencil (K, M).

    Parameters
    ----------
    K, M : (n, n) sparse symmetric stiffness (N/m) and mass (kg).
    fmax_hz : cut-off frequency, Hz (> 0). The default 30 Hz covers the 0.1–15 Hz band
        with a factor-2 margin for the modes' residual effect.
    shift_hz : shift σ = −(2π·shift_hz)² if given as a positive number of Hz below zero,
        i.e. ``shift_hz=1`` means σ = −(2π·1 Hz)². Default 1 Hz, or 0.1·fmax if smaller.
    method : factorisation "auto" | "cholmod" | "splu" (see :func:`factorize`).
    n_start : modes requested at first; doubled until the cut-off is passed.
    max_modes : upper limit on the number of modes (ValueError if reached below fmax);
        default min(n − 1, 2000).
    progress : show a tqdm bar over the requests.
    """
    if not fmax_hz > 0:
        raise ValueError(f"fmax_hz must be > 0 Hz, got {fmax_hz}")
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    n = K.shape[0]
    if shift_hz is None:
        shift_hz = min(1.0, 0.1 * fmax_hz)
    if not shift_hz > 0:
        raise ValueError(f"shift_hz must be > 0 (the shift is -(2 pi shift_hz)^2), got {shift_hz}")
    sigma = -(2 * np.pi * shift_hz) ** 2
    t0 = time.perf_counter()
    solve, used = factorize(K - sigma * M, method)
    t_fact = time.perf_counter() - t0
    op = spla.LinearOperator((n, n), matvec=solve, dtype=float)
    lam_max = (2 * np.pi * fmax_hz) ** 2
    max_modes = min(n - 1, 2000) if max_modes is None else min(int(max_modes), n - 1)
    k = min(max(int(n_start), 1), max_modes)
    requests = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(desc="eigsh", unit="request", leave=False)
    t1 = time.perf_counter()
    while True:
        requests += 1
        if n <= 200:
            w, v = _dense_modes(K.toarray(), M.toarray(), sigma)
        else:
            w, v = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", OPinv=op, tol=tol)
        order = np.argsort(w)
        w, v = w[order], v[:, order]
        if bar is not None:
            bar.update(1)
            bar.set_postfix(modes=k, f_max=f"{np.sqrt(max(w[-1], 0)) / 2 / np.pi:.2f} Hz")
        if w[-1] > lam_max or k >= max_modes:
            break
        k = min(2 * k, max_modes)
    if bar is not None:
        bar.close()
    t_solve = time.perf_counter() - t1
    if w[-1] <= lam_max and k >= max_modes and k < n - 1:
        raise ValueError(f"max_modes={max_modes} reached below fmax_hz={fmax_hz} "
                         f"(highest {np.sqrt(max(w[-1], 0)) / 2 / np.pi:.2f} Hz)")
    keep = w <= lam_max
    w, v = w[keep], v[:, keep]
    # mass-normalise (eigsh returns M-orthonormal vectors already; enforce exactly)
    mm = np.einsum("ij,ij->j", v, M @ v)
    v = v / np.sqrt(mm)
    f = np.sqrt(np.clip(w, 0.0, None)) / (2 * np.pi)
    info = {"method": used, "shift_rad2_s2": sigma, "t_factor_s": t_fact,
            "t_eigsh_s": t_solve, "requests": requests, "n_dof": n}
    return Modes(f, w, v, info)
