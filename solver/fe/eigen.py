"""Real modes of K φ = ω² M φ by shift-invert Lanczos, and the statics of the same build,
all through ONE sparse factorisation of A = K − σM.

The factor (:class:`ShiftedFactor`): CHOLMOD (``sksparse_minimal`` wheel, supernodal LLᵀ of
an SPD matrix) when A is positive definite — always for σ < 0 with K positive semi-definite
and M positive definite on the free DOFs, which is why the default shift is negative:
rigid-body modes (ω = 0) are then found like any other — or scipy's SuperLU (``splu``)
otherwise or on request. The same factor serves

* Lanczos (ARPACK ``eigsh``, shift-invert mode, the factor as the operator (K − σM)⁻¹);
* statics K X = F for many right-hand sides at once (:func:`static_solve`): the modes
  found are taken out exactly and the rest converges by the iteration
  X ← A⁻¹(F − σ M X) (K = A + σM), whose error shrinks by |σ| / (λ − σ) per step on the remaining
  modes λ > λ_max (about 1e-3 per step for 30 Hz and a 1 Hz shift).

Modes up to the cut-off come from ONE block Lanczos run (:func:`block_lanczos`, the
default): it needs no mode count in advance, because Ritz values converge from the lowest
frequency upwards and the run stops once all those below the cut-off have converged and
one beyond it has. Each step solves a block of right-hand sides at once. The alternative,
ARPACK (``solver="arpack"``), needs the count: one run of ``n_below + 2`` modes when it is
given, else batches, each M-orthogonal to the modes already found, the next one sized from
the counting function N(λ) measured so far. (A Sturm count needs an LDLᵀ factor of the
indefinite K − λ_max M, which CHOLMOD's supernodal LLᵀ in ``sksparse_minimal`` cannot
give; see docs/PERFORMANCE.md.)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["Modes", "ShiftedFactor", "block_lanczos", "cholmod_blas", "default_shift",
           "factor_shifted", "factorize", "solve_modes", "static_solve"]


@dataclass
class Modes:
    """Mass-normalised real modes: Φᵀ M Φ = I, Φᵀ K Φ = diag(ω²).

    Attributes
    ----------
    freq_hz : (m,) ndarray
        Natural frequencies, Hz (negative round-off eigenvalues give 0).
    eigenvalues : (m,) ndarray
        ω² in (rad/s)².
    phi : (n, m) ndarray
        Mode shapes over the free DOFs.
    info : dict
        Solver, shift, factor and solve times (s), number of requests.
    """

    freq_hz: np.ndarray
    eigenvalues: np.ndarray
    phi: np.ndarray
    info: dict


@dataclass
class ShiftedFactor:
    """A factorisation of A = K − σM reused by every solve of one build.

    Attributes
    ----------
    solve : callable, b (n,) or (n, r) -> A⁻¹ b of the same shape.
    sigma : the shift σ, (rad/s)².
    method : "cholmod" or "splu".
    t_s : factorisation wall time, s.
    n : order of A.
    n_solves : right-hand sides solved so far (counted by :meth:`__call__`).
    """

    solve: object
    sigma: float
    method: str
    t_s: float
    n: int
    n_solves: int = field(default=0)

    def __call__(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        self.n_solves += 1 if b.ndim == 1 else b.shape[1]
        return self.solve(b)


def _cholmod_class():
    """``sksparse_minimal.SparseCholesky`` and the BLAS its supernodal kernels will use.

    The wheel bundles the reference (netlib) BLAS. When the system has OpenBLAS
    (Debian: ``libopenblas0-pthread``), it is loaded first into the global symbol scope, so
    CHOLMOD's dgemm/dsyrk/dtrsm calls resolve to it: measured 2× faster factorisation and
    1.6× faster multi-RHS solves at 314k DOF (docs/PERFORMANCE.md). Set
    ``RIDE_COMFORT_FE_BLAS=bundled`` to keep the bundled one. Must run before the first
    import of ``sksparse_minimal`` in the process to take effect.
    """
    import ctypes
    import ctypes.util
    import os
    import sys

    blas = "bundled reference BLAS"
    if "sksparse_minimal" not in sys.modules and \
            os.environ.get("RIDE_COMFORT_FE_BLAS", "") != "bundled":
        name = ctypes.util.find_library("openblas")
        if name:
            try:
                lib = ctypes.CDLL(name, mode=ctypes.RTLD_GLOBAL)
                # one thread unless asked otherwise: on a shared 2-core machine two BLAS
                # threads per process contend and small products slow down tenfold
                threads = int(os.environ.get("OPENBLAS_NUM_THREADS", "1") or 1)
                lib.openblas_set_num_threads(ctypes.c_int(threads))
                blas = f"system OpenBLAS ({name}, {threads} thread{'s' * (threads > 1)})"
            except (OSError, AttributeError, ValueError):
                pass
    elif "sksparse_minimal" in sys.modules:
        blas = _CHOLMOD_BLAS.get("blas", blas)
    from sksparse_minimal import SparseCholesky

    _CHOLMOD_BLAS.setdefault("blas", blas)
    return SparseCholesky


#: which BLAS CHOLMOD got in this process (set once, at its first import)
_CHOLMOD_BLAS: dict = {}


def cholmod_blas() -> str | None:
    """The BLAS behind CHOLMOD in this process ("system OpenBLAS (...)" or "bundled
    reference BLAS"), None before the first CHOLMOD factorisation."""
    return _CHOLMOD_BLAS.get("blas")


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
            SparseCholesky = _cholmod_class()
            # cholespy reads the lower triangle of a symmetric CSC matrix
            chol = SparseCholesky(sp.csc_matrix(sp.tril(A)))
            b = np.random.default_rng(0).standard_normal(A.shape[0])
            x = chol.solve_A(b)
            # normwise backward error (independent of the conditioning of A)
            anorm = abs(A).sum(axis=1).max()
            res = np.abs(A @ x - b).max() / (anorm * np.abs(x).max() + np.abs(b).max())
            if not np.isfinite(res) or res > 1e-6:
                raise np.linalg.LinAlgError(f"factorisation residual {res:.1e}")
            return (lambda rhs: chol.solve_A(np.ascontiguousarray(rhs, dtype=float))), "cholmod"
        except Exception as exc:  # not SPD, or the backend is missing
            if method == "cholmod":
                raise ValueError(f"CHOLMOD factorisation failed ({exc}); K - sigma*M must be "
                                 "positive definite (use a negative shift) or use 'splu'") from exc
    lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
    return lu.solve, "splu"


def default_shift(fmax_hz: float, shift_hz: float | None = None) -> float:
    """σ = −(2π·shift_hz)² (rad/s)²; ``shift_hz`` defaults to min(1 Hz, 0.1·fmax)."""
    if shift_hz is None:
        shift_hz = min(1.0, 0.1 * fmax_hz)
    if not shift_hz > 0:
        raise ValueError(f"shift_hz must be > 0 (the shift is -(2 pi shift_hz)^2), got {shift_hz}")
    return -(2 * np.pi * shift_hz) ** 2


def factor_shifted(K, M, sigma: float, method: str = "auto") -> ShiftedFactor:
    """Factor A = K − σM once (see :func:`factorize`)."""
    t0 = time.perf_counter()
    A = (sp.csr_matrix(K) - sigma * sp.csr_matrix(M)).tocsc()
    solve, used = factorize(A, method)
    del A
    return ShiftedFactor(solve, float(sigma), used, time.perf_counter() - t0, K.shape[0])


def static_solve(K, M, factor: ShiftedFactor, F, modes: Modes | None = None,
                 rtol: float = 1e-12, max_iter: int = 500) -> np.ndarray:
    """X with K X = F for F (n,) or (n, r), through the factor of K − σM.

    With ``modes`` (mass-normalised, the lowest ones), X = Φ Λ⁻¹ Φᵀ F + Y, Y solved on the
    remaining modes by Y ← P A⁻¹(G − σ M Y), G = F − M Φ Φᵀ F, P = I − Φ Φᵀ M; without, the
    same iteration on all modes (slower: rate |σ| / (λ₁ − σ)). ValueError if K is singular
    on F (a rigid-body mode loaded) or the iteration does not converge.
    """
    F = np.asarray(F, dtype=float)
    one = F.ndim == 1
    F = F[:, None] if one else F
    sigma = factor.sigma
    X0 = np.zeros_like(F)
    G = F
    proj = None
    if modes is not None and modes.phi.shape[1]:
        phi, lam = modes.phi, modes.eigenvalues
        c = phi.T @ F
        if np.any(lam <= 1e-9 * max(abs(lam).max(), 1.0)) and \
                np.abs(c[lam <= 1e-9 * max(abs(lam).max(), 1.0)]).max(initial=0.0) > \
                1e-9 * np.abs(F).max():
            raise ValueError("static load excites a rigid-body mode (K is singular on it)")
        ok = lam > 1e-9 * max(abs(lam).max(), 1.0)
        X0 = phi[:, ok] @ (c[ok] / lam[ok, None])
        G = F - M @ (phi @ c)
        proj = lambda Y: Y - phi @ (phi.T @ (M @ Y))  # noqa: E731
    Y = factor(G)
    if proj is not None:
        Y = proj(Y)
    scale = np.abs(Y).max(axis=0) + 1e-300
    for _ in range(max_iter):
        if sigma == 0.0:
            break
        Yn = factor(G - sigma * (M @ Y))
        if proj is not None:
            Yn = proj(Yn)
        step = np.abs(Yn - Y).max(axis=0) / scale
        Y = Yn
        if np.all(step <= rtol):
            break
    else:
        raise ValueError(f"static solve did not converge in {max_iter} iterations "
                         "(K singular or nearly so)")
    X = X0 + Y
    if not np.all(np.isfinite(X)):
        raise ValueError("static solve gave non-finite displacements (K singular)")
    return X[:, 0] if one else X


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


def _next_batch(w_found: np.ndarray, lam_max: float, n: int, k_prev: int) -> int:
    """Size of the next Lanczos batch from the counting function N(λ) of the modes found:
    N(λ) ≈ N₀ (λ/λ₀)^α fitted over the upper half, extrapolated to lam_max, +25 %."""
    m = w_found.size
    lam = np.clip(w_found, 1e-12 * lam_max, None)
    half = max(m // 2, 1)
    lo, hi = lam[half - 1], lam[-1]
    if hi > lo * 1.01:
        alpha = math.log(m / half) / math.log(hi / lo)
    else:
        alpha = 1.0
    alpha = min(max(alpha, 0.5), 3.0)
    est = m * (lam_max / hi) ** alpha
    return int(min(max(math.ceil(1.25 * est) - m + 2, k_prev // 2, 4), n - 1 - m))


def _lanczos(K, M, factor: ShiftedFactor, k: int, found, bar, tol):
    """One ARPACK run for k modes, M-orthogonal to ``found`` = (w, v) already known."""
    n = K.shape[0]
    if found[1].shape[1]:
        phi = found[1]

        def apply(x):
            y = factor(x)
            return y - phi @ (phi.T @ (M @ y))
    else:
        apply = factor

    def matvec(x):
        if bar is not None:
            bar.update(1)
        return apply(x)

    op = spla.LinearOperator((n, n), matvec=matvec, dtype=float)
    w, v = spla.eigsh(K, k=k, M=M, sigma=factor.sigma, which="LM", OPinv=op, tol=tol)
    order = np.argsort(w)
    return w[order], v[:, order]


def solve_modes(K, M, fmax_hz: float = 30.0, shift_hz: float | None = None,
                method: str = "auto", n_start: int | None = None,
                max_modes: int | None = None, progress: bool = False, tol: float = 0.0,
                factor: ShiftedFactor | None = None, n_below: int | None = None,
                solver: str = "block", block: int = 6) -> Modes:
    """All modes with frequency ≤ ``fmax_hz`` (Hz) of the pencil (K, M).

    Parameters
    ----------
    K, M : (n, n) sparse symmetric stiffness (N/m) and mass (kg).
    fmax_hz : cut-off frequency, Hz (> 0). The default 30 Hz covers the 0.1–15 Hz band
        with a factor-2 margin for the modes' residual effect.
    shift_hz : shift σ = −(2π·shift_hz)², i.e. ``shift_hz=1`` means σ = −(2π·1 Hz)².
        Default 1 Hz, or 0.1·fmax if smaller. Ignored when ``factor`` is given.
    method : factorisation "auto" | "cholmod" | "splu" (see :func:`factorize`).
    n_start : ARPACK only: first batch size when the count is not known (default 24).
    max_modes : upper limit on the number of modes (ValueError if reached below fmax);
        default min(n − 1, 2000).
    progress : tqdm bar over the operator solves.
    tol : ARPACK tolerance (0: machine precision). The block solver converges each Ritz
        pair to a residual of 1e-13 of the largest θ.
    factor : a :class:`ShiftedFactor` of K − σM to reuse (else one is made here).
    n_below : number of modes ≤ fmax if already known (ARPACK: then one run).
    solver : "block" (:func:`block_lanczos`: one run, the count found by the run, several
        right-hand sides per solve) or "arpack" (scipy ``eigsh``).
    block : block size of the block solver (6: the rigid-body modes of a free-free model
        are a 6-fold eigenvalue, which a block of 6 resolves in exact arithmetic).
    """
    if not fmax_hz > 0:
        raise ValueError(f"fmax_hz must be > 0 Hz, got {fmax_hz}")
    if solver not in ("block", "arpack"):
        raise ValueError(f"solver must be 'block' or 'arpack', got {solver!r}")
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    n = K.shape[0]
    lam_max = (2 * np.pi * fmax_hz) ** 2
    max_modes = min(n - 1, 2000) if max_modes is None else min(int(max_modes), n - 1)
    if factor is None:
        factor = factor_shifted(K, M, default_shift(fmax_hz, shift_hz), method)
    solves0 = factor.n_solves
    t1 = time.perf_counter()
    extra = {}
    if n <= 200:
        w, v = _dense_modes(K.toarray(), M.toarray(), factor.sigma)
        order = np.argsort(w)
        w, v, requests, how = w[order], v[:, order], 1, "dense"
    elif solver == "block":
        w, v, extra = block_lanczos(K, M, factor, lam_max, block=block, progress=progress,
                                    max_basis=min(n, 3 * max_modes + 8 * block), tol=1e-13)
        requests, how = 1, "block-lanczos"
        if w.size >= max_modes:
            raise ValueError(f"max_modes={max_modes} reached below fmax_hz={fmax_hz}")
    else:
        how = "arpack-given" if n_below is not None else "arpack-batches"
        w, v, requests = _modes_in_batches(K, M, factor, lam_max, n_below, n_start,
                                           max_modes, progress, tol)
        if w[-1] <= lam_max and w.size >= max_modes and w.size < n - 1:
            raise ValueError(f"max_modes={max_modes} reached below fmax_hz={fmax_hz} "
                             f"(highest {np.sqrt(max(w[-1], 0)) / 2 / np.pi:.2f} Hz)")
    t_solve = time.perf_counter() - t1
    keep = w <= lam_max
    w, v = w[keep], v[:, keep]
    # mass-normalise (the solvers return M-orthonormal vectors already; enforce exactly)
    mm = np.einsum("ij,ij->j", v, M @ v)
    v = v / np.sqrt(mm)
    f = np.sqrt(np.clip(w, 0.0, None)) / (2 * np.pi)
    info = {"method": factor.method, "blas": cholmod_blas() if factor.method == "cholmod"
            else None, "shift_rad2_s2": factor.sigma, "t_factor_s": factor.t_s,
            "t_eigsh_s": t_solve, "requests": requests, "n_dof": n, "solver": how,
            "n_below_fmax": int(w.size), "operator_solves": factor.n_solves - solves0,
            **extra}
    return Modes(f, w, v, info)


def _m_orthonormalize(W, M, basis=None):
    """W (n, b) -> (Q, R, h): W − basis·h = Q R with Qᵀ M Q = I, Q M-orthogonal to
    ``basis`` (two passes of classical Gram–Schmidt, then Cholesky QR twice)."""
    h = None
    for _ in range(2):
        if basis is not None and basis.shape[1]:
            c = basis.T @ (M @ W)
            W = W - basis @ c
            h = c if h is None else h + c
    R = np.eye(W.shape[1])
    for _ in range(2):
        G = W.T @ (M @ W)
        G = 0.5 * (G + G.T)
        try:
            L = np.linalg.cholesky(G)
        except np.linalg.LinAlgError:
            # (near) breakdown: the block has lost rank; keep what has norm
            w, U = np.linalg.eigh(G)
            w = np.clip(w, 1e-30 * max(w.max(), 1e-300), None)
            L = U * np.sqrt(w)
            W = W @ (U / np.sqrt(w))
            R = (np.sqrt(w)[:, None] * U.T) @ R
            continue
        W = np.linalg.solve(L, W.T).T
        R = L.T @ R
    return W, R, h


def block_lanczos(K, M, factor: ShiftedFactor, lam_max: float, block: int = 8,
                  max_basis: int | None = None, tol: float = 1e-10, progress: bool = False,
                  seed: int = 0):
    """Eigenpairs of (K, M) with λ ≤ lam_max by ONE block Lanczos run on the shift-inverted
    operator S = (K − σM)⁻¹ M (M-self-adjoint, eigenvalues θ = 1/(λ − σ)), with full
    M-orthogonalisation and no restarts.

    Each step solves ``block`` right-hand sides at once with the factor (a multi-RHS solve
    costs much less per vector than single solves). Ritz values converge from the largest
    θ (lowest λ) inwards; the run stops when every Ritz value with λ ≤ lam_max has a
    residual ‖S x − θ x‖_M ≤ tol·θ_max and converged Ritz values lie beyond the cut-off, so
    the number of modes in the band is found by the run itself (also when it is zero).

    Returns (λ (m,), X (n, m) M-orthonormal, info).
    """
    n = K.shape[0]
    sigma = factor.sigma
    theta_cut = 1.0 / (lam_max - sigma)
    max_basis = min(n, max_basis or 4000)
    rng = np.random.default_rng(seed)
    Q, _, _ = _m_orthonormalize(rng.standard_normal((n, block)), M)
    # basis vectors as rows of a preallocated array, grown by doubling (no copy per step)
    Vt = np.empty((min(max_basis, 16 * block), n))
    m = 0
    T = np.zeros((0, 0))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(desc="Lanczos", unit="solve", leave=False)
    steps = 0
    try:
        while True:
            steps += 1
            W = factor(M @ Q)
            if bar is not None:
                bar.update(Q.shape[1])
            b = Q.shape[1]
            if m + b > Vt.shape[0]:
                grown = np.empty((min(max(2 * Vt.shape[0], m + b), max_basis + b), n))
                grown[:m] = Vt[:m]
                Vt = grown
            Vt[m:m + b] = Q.T
            m0 = m + b
            Wq, R, h = _m_orthonormalize(W, M, Vt[:m0].T)
            # projected operator Vᵀ M S V: the Gram–Schmidt coefficients of this block
            Tn = np.zeros((m0, m0))
            Tn[:m, :m] = T
            Tn[:, m:] = h
            Tn[m:, :m] = h[:m].T
            Tn[m:, m:] = 0.5 * (h[m:] + h[m:].T)
            theta, Y = np.linalg.eigh(Tn)
            theta, Y = theta[::-1], Y[:, ::-1]
            resid = np.linalg.norm(R @ Y[m:, :], axis=0)  # ‖S x − θ x‖_M
            m, T, Q = m0, Tn, Wq
            conv = resid <= tol * max(theta[0], 1e-300)
            inband = theta >= theta_cut
            # stop once every Ritz value in the band has converged and the convergence
            # front (which moves from the largest θ inwards) has passed the cut-off by a
            # block of converged values: a missed mode would need a vanishing component in
            # the start block or a multiplicity above the block size
            done = (np.all(conv[inband]) and np.sum(conv & ~inband) >= min(b, 2)) \
                or m + b > max_basis
            if bar is not None:
                bar.set_postfix(basis=m, in_band=int((conv & inband).sum()))
            if done:
                break
    finally:
        if bar is not None:
            bar.close()
    keep = conv & inband
    if not np.all(conv[inband]):
        raise ValueError(f"block Lanczos: basis limit {max_basis} reached before the modes "
                         f"below {np.sqrt(lam_max) / 2 / np.pi:.2f} Hz converged")
    X = Vt[:m].T @ Y[:, keep]
    del Vt
    lam = sigma + 1.0 / theta[keep]
    order = np.argsort(lam)
    info = {"steps": steps, "basis": int(m), "block": block,
            "max_residual": float(resid[keep].max(initial=0.0) / max(theta[0], 1e-300))}
    return lam[order], X[:, order], info


def _modes_in_batches(K, M, factor, lam_max, n_below, n_start, max_modes, progress, tol):
    """Lanczos until the highest mode found exceeds lam_max: one run of n_below + 2 modes
    when the count is known, else batches each orthogonal to the modes already found."""
    n = K.shape[0]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(desc="Lanczos", unit="solve", leave=False)
    found = (np.zeros(0), np.zeros((n, 0)))
    k = min(n_below + 2 if n_below is not None else (n_start or 24), max_modes)
    requests = 0
    try:
        while True:
            requests += 1
            w, v = _lanczos(K, M, factor, max(k, 1), found, bar, tol)
            found = (np.concatenate([found[0], w]), np.hstack([found[1], v]))
            if bar is not None:
                bar.set_postfix(modes=found[0].size,
                                f_max=f"{np.sqrt(max(w[-1], 0)) / 2 / np.pi:.2f} Hz")
            if w[-1] > lam_max or found[0].size >= max_modes:
                break
            k = min(_next_batch(found[0], lam_max, n, k), max_modes - found[0].size)
            if k < 1:
                break
    finally:
        if bar is not None:
            bar.close()
    order = np.argsort(found[0])
    return found[0][order], found[1][:, order], requests
