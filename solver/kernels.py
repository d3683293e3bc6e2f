"""The per-state hot path of the PEM, compiled (numba) and in plain numpy, same numbers.

One vehicle state costs, whichever PEM form:

1. the basis Φ of the table's real form at the N spatial frequencies (quasi-stationary: the
   steady state at the current speed; evolutionary: the mode states advanced from the
   previous vehicle state by exact exponential sub-steps), and |W_k(i2πvn)|²;
2. one BLAS product Hᵀ = Cᵀ·Φᵀ, (O·I × m) @ (m × 2N), into a preallocated buffer (left to
   OpenBLAS: hand-written accumulation loops reach a fraction of its GEMM rate);
3. the contraction G_o(n) = |W_o|² Σ_j |Σ_i H(n, o, i) X(n, i, j)|² and the trapezoid sum
   a_w,o² = Σ_n q_n G_o(n), fused.

Each function exists twice: :data:`NUMBA` (``numba.njit``: nopython,
``error_model='numpy'`` so that loops with divisions vectorise, ``cache=True`` so that the
compilation is paid once per machine; the product by ``np.dot`` into the buffer) and
:data:`NUMPY` (vectorised numpy, the reference path). Both take the same arguments, write
into the same preallocated arrays and agree to rounding (the tests check 1e-12).

Array layouts (frequency innermost, so that every loop runs over n contiguously):
two_pi_n (N,) rad/m; basis ``phi`` (m, 2, N) real ([Re; Im] per column) or ``phic`` (m, N)
complex; ``coef_t`` (O·I, m); product ``h_t`` (O·I, 2N) or ``hc`` (O·I, N); road inputs
``xr``, ``xi`` (I, J, N); weightings ``sections`` (K, S, 6), ``w2`` (K, N) and ``widx`` (O,)
(row of w2 per output, −1 unweighted); trapezoid weights ``q`` (N,); scratch ``ybuf`` (2, N);
outputs ``psd`` (O, N) and ``aw2`` (O,); mode states z1, z2 (2, P, N) ([Re; Im] of the upper
pair members and of their conjugates) and zr (2, Q, N) (real poles); ``scratch`` (7, N).

The forced part of an exact step over h of g' = λg + e^{iΩs(t)} with s linear in t is
w₀(e^{iωh} − e^{λh})/(iω − λ) = w₀·h·e^{λh}·φ₁(x), x = (iω − λ)h. The quotient loses about
ε/|x| digits, so for |x| < 1e-2 both paths use the series of φ₁ (6 terms: truncation below
1e-16) instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["BACKENDS", "NUMBA", "NUMPY", "SERIES_SWITCH", "Kernels", "kernels", "real_basis",
           "substeps", "weighting_sections"]

#: |x| below which φ₁(x) = (e^x − 1)/x is summed as a series (both backends)
SERIES_SWITCH = 1e-2
BACKENDS = ("numba", "numpy")


@dataclass(frozen=True)
class Kernels:
    """The per-state functions of one backend (array layouts in the module docstring).

    qs_real(two_pi_n, v, sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
            phi, h_t, w2, ybuf, psd, aw2)
        quasi-stationary state of a real form (pairs λ = sig + i·wd, c = |λ|², real poles lr,
        polynomial powers) at speed v: basis, |W|², product, contraction.
    qs_complex(two_pi_n, v, poles, powers, sections, coef_t, xr, xi, widx, q,
               phic, hc, h_t, w2, ybuf, psd, aw2)
        the same for a complex pole–residue form (tabulated tables).
    evo_advance(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t0, t1, v0, v1, a0, a1,
                has_a, max_step)
        exact sub-steps (≤ max_step, s) of the mode states from one vehicle state to the
        next; returns the distance travelled, m.
    evo_state(z1, z2, zr, two_pi_n, s, v, a, powers, coef_t, xr, xi, widx, w2, q,
              phi, h_t, ybuf, psd, aw2)
        PSD and a_w² from the mode states at distance s, speed v, acceleration a: the pair
        columns (g₁ + g₂, i(g₁ − g₂)) of the basis, one product, the contraction.
    qs_real_run(two_pi_n, v, sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                phi, h_t, w2, ybuf, psd, aw2)
        ``qs_real`` for the T speeds v (T,) in one call: a_w² into aw2 (T, O); psd (T, O, N)
        keeps every state's PSD, psd (1, O, N) is scratch.
    evo_run(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t, v, a, has_a, k0,
            max_step, powers, coef_t, xr, xi, widx, w2, q, phi, h_t, ybuf, psd, aw2)
        ``evo_advance`` + ``evo_state`` along the states t, v, a, has_a (T,) from distance s0:
        state k (k ≥ k0) is advanced from state k − 1 (when k > 0; the accelerations count
        where both states have one) and evaluated (a = 0 where it has none) into row k − k0
        of aw2 (and of psd when it has T − k0 rows, else psd (1, O, N) is scratch); k0 = 0
        when state 0 is the start of the history, 1 when it is the state the modes are at.
        Returns the distance at the last state, m.
    """

    name: str
    qs_real: Callable
    qs_complex: Callable
    evo_advance: Callable
    evo_state: Callable
    qs_real_run: Callable
    evo_run: Callable


def weighting_sections(weightings) -> np.ndarray:
    """(K, S, 6) second-order sections [b2, b1, b0, a2, a1, a0] of K weightings, padded with
    identity sections, for |W(iω)|² = Π_s ((b0 − b2ω²)² + b1²ω²)/((a0 − a2ω²)² + a1²ω²)."""
    secs = [w.sections() for w in weightings]
    s_max = max((len(s) for s in secs), default=0)
    out = np.zeros((len(secs), max(s_max, 1), 6))
    out[:, :, 2] = out[:, :, 5] = 1.0
    for k, ss in enumerate(secs):
        for j, (b, a) in enumerate(ss):
            out[k, j, 3 - len(b):3] = b
            out[k, j, 6 - len(a):6] = a
    return out


def substeps(t0, t1, v0, v1, max_step_s, a0=None, a1=None):
    """Sub-step boundaries (times, distances from t0, speeds) between two states.

    Speed is linear between the states, or the cubic Hermite matching both accelerations when
    a0 and a1 are given (unless that cubic would dip below zero). Distances integrate the speed
    exactly (Simpson's rule is exact for cubics).
    """
    m = max(1, int(math.ceil((t1 - t0) / max_step_s - 1e-9)))
    frac = np.arange(2 * m + 1) / (2 * m)  # boundaries and midpoints
    dt = t1 - t0
    v = v0 + (v1 - v0) * frac
    if a0 is not None and a1 is not None:
        f2, f3 = frac * frac, frac * frac * frac
        cubic = ((2 * f3 - 3 * f2 + 1) * v0 + (f3 - 2 * f2 + frac) * dt * a0
                 + (-2 * f3 + 3 * f2) * v1 + (f3 - f2) * dt * a1)
        if np.all(cubic >= 0):
            v = cubic
    ds = (v[:-2:2] + 4.0 * v[1:-1:2] + v[2::2]) * (dt / m) / 6.0
    return t0 + dt * frac[::2], np.concatenate([[0.0], np.cumsum(ds)]), v[::2]


# --------------------------------------------------------------------------- numpy backend

def _np_weights(omega, sections, w2):
    if sections.shape[0] == 0:
        return
    o2 = (omega * omega)[None, :]
    w2[:] = 1.0
    for j in range(sections.shape[1]):
        b2, b1, b0, a2, a1, a0 = (sections[:, j, k, None] for k in range(6))
        nr, dr = b0 - b2 * o2, a0 - a2 * o2
        w2 *= (nr * nr + b1 * b1 * o2) / (dr * dr + a1 * a1 * o2)


def _np_contract(h_t, xr, xi, widx, w2, q, psd, aw2):
    n_in, nn = xr.shape[0], xr.shape[2]
    h = (h_t[:, :nn] + 1j * h_t[:, nn:]).reshape(-1, n_in, nn)  # (O, I, N)
    y = np.einsum("oin,ijn->ojn", h, xr + 1j * xi)
    g = (y.real**2 + y.imag**2).sum(axis=1)
    for o in range(g.shape[0]):
        if widx[o] >= 0:
            g[o] *= w2[widx[o]]
    psd[:] = g
    aw2[:] = g @ q


def _np_real_basis(w, sig, wd, c, lr, powers, phi):
    p, q = sig.size, lr.size
    sig, wd, c = sig[:, None], wd[:, None], c[:, None]
    dr = c - w * w
    di = -2.0 * sig * w
    inv = 1.0 / (dr * dr + di * di)
    phi[:p, 0] = (-2.0 * sig * dr + 2.0 * w * di) * inv
    phi[:p, 1] = (2.0 * sig * di + 2.0 * w * dr) * inv
    phi[p:2 * p, 0] = -2.0 * wd * dr * inv
    phi[p:2 * p, 1] = 2.0 * wd * di * inv
    if q:
        lrr = lr[:, None]
        inv_r = 1.0 / (lrr * lrr + w * w)
        phi[2 * p:2 * p + q, 0] = -lrr * inv_r
        phi[2 * p:2 * p + q, 1] = -w * inv_r
    for col, k in enumerate(powers, start=2 * p + q):
        phi[col, 0] = (1.0, 0.0, -1.0)[k] * w**k
        phi[col, 1] = w if k == 1 else 0.0


def _np_qs_real(two_pi_n, v, sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                phi, h_t, w2, ybuf, psd, aw2):
    w = two_pi_n * v
    _np_real_basis(w, sig, wd, c, lr, powers, phi)
    _np_weights(w, sections, w2)
    n = two_pi_n.size
    np.matmul(coef_t, phi.reshape(phi.shape[0], 2 * n), out=h_t)
    _np_contract(h_t, xr, xi, widx, w2, q, psd, aw2)


def _np_qs_complex(two_pi_n, v, poles, powers, sections, coef_t, xr, xi, widx, q,
                   phic, hc, h_t, w2, ybuf, psd, aw2):
    w = two_pi_n * v
    s = 1j * w
    r = poles.size
    phic[:r] = 1.0 / (s[None, :] - poles[:, None])
    for col, k in enumerate(powers, start=r):
        phic[col] = s**k
    _np_weights(w, sections, w2)
    np.matmul(coef_t, phic, out=hc)
    n = two_pi_n.size
    h_t[:, :n], h_t[:, n:] = hc.real, hc.imag
    _np_contract(h_t, xr, xi, widx, w2, q, psd, aw2)


def _np_forced(lam, iw, e_lam, e_iw, h):
    """(e^{iωh} − e^{λh})/(iω − λ) for λ (r, 1) and iω (1, N), the φ₁ series where |x| small."""
    d = iw - lam
    x = d * h
    small = np.abs(x) < SERIES_SWITCH
    quotient = (e_iw - e_lam) / np.where(small, 1.0, d)
    xs = np.where(small, x, 0.0)
    # φ₁(x) = 1 + x/2 + x²/6 + x³/24 + x⁴/120 + x⁵/720 (Horner)
    phi1 = 1.0 + xs * (1 / 2 + xs * (1 / 6 + xs * (1 / 24 + xs * (1 / 120 + xs / 720))))
    return np.where(small, h * e_lam * phi1, quotient)


def _np_evo_advance(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t0, t1, v0, v1, a0,
                    a1, has_a, max_step):
    tt, ss, _ = substeps(t0, t1, v0, v1, max_step, *((a0, a1) if has_a else (None, None)))
    for k in range(tt.size - 1):
        h = tt[k + 1] - tt[k]
        sa, sb = s0 + ss[k], s0 + ss[k + 1]
        iw = (1j * (two_pi_n * ((sb - sa) / h)))[None, :]
        w0 = np.exp(1j * (two_pi_n * sa))[None, :]
        e_iw = np.exp(iw * h)
        for z, poles in ((z1, lam), (z2, lam_conj), (zr, lr)):
            if poles.size:
                e_lam = np.exp(poles * h)[:, None]
                zc = z[0] + 1j * z[1]
                zc = e_lam * zc + w0 * _np_forced(poles[:, None], iw, e_lam, e_iw, h)
                z[0], z[1] = zc.real, zc.imag
    return ss[-1]


def _np_evo_state(z1, z2, zr, two_pi_n, s, v, a, powers, coef_t, xr, xi, widx, w2, q,
                  phi, h_t, ybuf, psd, aw2):
    p, nq = z1.shape[1], zr.shape[1]
    phi[:p, 0], phi[:p, 1] = z1[0] + z2[0], z1[1] + z2[1]
    phi[p:2 * p, 0], phi[p:2 * p, 1] = z2[1] - z1[1], z1[0] - z2[0]  # i(g1 − g2)
    phi[2 * p:2 * p + nq, 0], phi[2 * p:2 * p + nq, 1] = zr[0], zr[1]
    if powers.size:
        w = np.exp(1j * (two_pi_n * s))
        iwn = 1j * (two_pi_n * v)
        factors = (w, iwn * w, (iwn * iwn + 1j * (two_pi_n * a)) * w)
        for col, k in enumerate(powers, start=2 * p + nq):
            phi[col, 0], phi[col, 1] = factors[k].real, factors[k].imag
    n = two_pi_n.size
    np.matmul(coef_t, phi.reshape(phi.shape[0], 2 * n), out=h_t)
    _np_contract(h_t, xr, xi, widx, w2, q, psd, aw2)


def _np_qs_real_run(two_pi_n, v, sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                    phi, h_t, w2, ybuf, psd, aw2):
    keep = psd.shape[0] == v.size
    for k in range(v.size):
        _np_qs_real(two_pi_n, v[k], sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                    phi, h_t, w2, ybuf, psd[k if keep else 0], aw2[k])


def _np_evo_run(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t, v, a, has_a, k0,
                max_step, powers, coef_t, xr, xi, widx, w2, q, phi, h_t, ybuf, psd, aw2):
    keep = psd.shape[0] == t.size - k0
    s = s0
    for k in range(k0, t.size):
        if k > 0:
            both = bool(has_a[k - 1] and has_a[k])
            s += _np_evo_advance(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s,
                                 t[k - 1], t[k], v[k - 1], v[k], a[k - 1] if both else 0.0,
                                 a[k] if both else 0.0, both, max_step)
        _np_evo_state(z1, z2, zr, two_pi_n, s, v[k], a[k] if has_a[k] else 0.0, powers, coef_t,
                      xr, xi, widx, w2, q, phi, h_t, ybuf, psd[k - k0 if keep else 0],
                      aw2[k - k0])
    return s


NUMPY = Kernels("numpy", _np_qs_real, _np_qs_complex, _np_evo_advance, _np_evo_state,
                _np_qs_real_run, _np_evo_run)


# --------------------------------------------------------------------------- numba backend
try:
    import numba as _numba
except ImportError:  # the numpy path then serves (numba is a main dependency)
    _numba = None


def _jit(fn):
    """numba.njit with the kernel options, or ``fn`` unchanged without numba (then unused)."""
    if _numba is None:
        return fn
    return _numba.njit(cache=True, error_model="numpy", nogil=True)(fn)


@_jit
def _nb_weights(two_pi_n, v, sections, w2):
    nn = two_pi_n.size
    for k in range(sections.shape[0]):
        row = w2[k]
        for n in range(nn):
            row[n] = 1.0
        for j in range(sections.shape[1]):
            b2, b1, b0 = sections[k, j, 0], sections[k, j, 1], sections[k, j, 2]
            a2, a1, a0 = sections[k, j, 3], sections[k, j, 4], sections[k, j, 5]
            for n in range(nn):
                w = two_pi_n[n] * v
                o2 = w * w
                nr = b0 - b2 * o2
                dr = a0 - a2 * o2
                row[n] *= (nr * nr + b1 * b1 * o2) / (dr * dr + a1 * a1 * o2)


@_jit
def _nb_contract_4x2(h_t, xr, xi, psd):
    """Σ_j |Σ_i H X|² for I = 4 inputs and J = 2 pseudo-excitations into psd (O, N)."""
    nn = xr.shape[2]
    x0r, x1r, x2r, x3r = xr[0, 0], xr[1, 0], xr[2, 0], xr[3, 0]
    x0i, x1i, x2i, x3i = xi[0, 0], xi[1, 0], xi[2, 0], xi[3, 0]
    u0r, u1r, u2r, u3r = xr[0, 1], xr[1, 1], xr[2, 1], xr[3, 1]
    u0i, u1i, u2i, u3i = xi[0, 1], xi[1, 1], xi[2, 1], xi[3, 1]
    for o in range(psd.shape[0]):
        r0, r1, r2, r3 = h_t[4 * o], h_t[4 * o + 1], h_t[4 * o + 2], h_t[4 * o + 3]
        g = psd[o]
        for n in range(nn):
            a0, a1, a2, a3 = r0[n], r1[n], r2[n], r3[n]
            b0, b1, b2, b3 = r0[nn + n], r1[nn + n], r2[nn + n], r3[nn + n]
            yr = a0 * x0r[n] - b0 * x0i[n] + a1 * x1r[n] - b1 * x1i[n] \
                + a2 * x2r[n] - b2 * x2i[n] + a3 * x3r[n] - b3 * x3i[n]
            yi = a0 * x0i[n] + b0 * x0r[n] + a1 * x1i[n] + b1 * x1r[n] \
                + a2 * x2i[n] + b2 * x2r[n] + a3 * x3i[n] + b3 * x3r[n]
            zr = a0 * u0r[n] - b0 * u0i[n] + a1 * u1r[n] - b1 * u1i[n] \
                + a2 * u2r[n] - b2 * u2i[n] + a3 * u3r[n] - b3 * u3i[n]
            zi = a0 * u0i[n] + b0 * u0r[n] + a1 * u1i[n] + b1 * u1r[n] \
                + a2 * u2i[n] + b2 * u2r[n] + a3 * u3i[n] + b3 * u3r[n]
            g[n] = (yr * yr + yi * yi) + (zr * zr + zi * zi)


@_jit
def _nb_weigh_sum(widx, w2, q, psd, aw2):
    """psd[o] *= |W|² of its weighting (if any); aw2[o] = Σ_n q_n psd[o, n]."""
    nn = psd.shape[1]
    for o in range(psd.shape[0]):
        g = psd[o]
        k = widx[o]
        if k >= 0:
            wk = w2[k]
            for n in range(nn):
                g[n] *= wk[n]
        acc = 0.0
        for n in range(nn):
            acc += q[n] * g[n]
        aw2[o] = acc


@_jit
def _nb_contract(h_t, xr, xi, widx, w2, q, ybuf, psd, aw2):
    # h_t is one C-contiguous (O·I, 2N) array, [Re | Im] per row: with unit strides known to
    # the compiler the loops over n vectorise (strided views of it would not)
    n_in, n_j = xr.shape[0], xr.shape[1]
    nn = xr.shape[2]
    n_out = psd.shape[0]
    if n_in == 4 and n_j == 2:  # the four-wheel road: sums unrolled, y kept in registers
        _nb_contract_4x2(h_t, xr, xi, psd)
        _nb_weigh_sum(widx, w2, q, psd, aw2)
        return
    yr, yi = ybuf[0], ybuf[1]
    for o in range(n_out):
        g = psd[o]
        for n in range(nn):
            g[n] = 0.0
        for j in range(n_j):
            for n in range(nn):
                yr[n] = 0.0
                yi[n] = 0.0
            for i in range(n_in):
                row = h_t[o * n_in + i]
                br, bi = xr[i, j], xi[i, j]
                for n in range(nn):
                    ar = row[n]
                    ai = row[nn + n]
                    yr[n] += ar * br[n] - ai * bi[n]
                    yi[n] += ar * bi[n] + ai * br[n]
            for n in range(nn):
                g[n] += yr[n] * yr[n] + yi[n] * yi[n]
    _nb_weigh_sum(widx, w2, q, psd, aw2)


@_jit
def _nb_qs_real(two_pi_n, v, sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                phi, h_t, w2, ybuf, psd, aw2):
    nn = two_pi_n.size
    _nb_real_basis(two_pi_n, v, sig, wd, c, lr, powers, phi)
    _nb_weights(two_pi_n, v, sections, w2)
    np.dot(coef_t, phi.reshape((phi.shape[0], 2 * nn)), h_t)
    _nb_contract(h_t, xr, xi, widx, w2, q, ybuf, psd, aw2)


@_jit
def _nb_real_basis(two_pi_n, v, sig, wd, c, lr, powers, phi):
    """Real-form basis at s = i·two_pi_n·v into phi (m, 2, N) (see solver.frf.RealForm)."""
    nn = two_pi_n.size
    p, nq = sig.size, lr.size
    for k in range(p):
        s_, d_, c_ = sig[k], wd[k], c[k]
        a0, a1, b0, b1 = phi[k, 0], phi[k, 1], phi[p + k, 0], phi[p + k, 1]
        for n in range(nn):
            w = two_pi_n[n] * v
            dr = c_ - w * w
            di = -2.0 * s_ * w
            inv = 1.0 / (dr * dr + di * di)
            a0[n] = (-2.0 * s_ * dr + 2.0 * w * di) * inv
            a1[n] = (2.0 * s_ * di + 2.0 * w * dr) * inv
            b0[n] = -2.0 * d_ * dr * inv
            b1[n] = 2.0 * d_ * di * inv
    for k in range(nq):
        r0, r1 = phi[2 * p + k, 0], phi[2 * p + k, 1]
        lk = lr[k]
        for n in range(nn):
            w = two_pi_n[n] * v
            inv_r = 1.0 / (lk * lk + w * w)
            r0[n] = -lk * inv_r
            r1[n] = -w * inv_r
    for j in range(powers.size):
        r0, r1 = phi[2 * p + nq + j, 0], phi[2 * p + nq + j, 1]
        for n in range(nn):
            w = two_pi_n[n] * v
            if powers[j] == 0:
                r0[n], r1[n] = 1.0, 0.0
            elif powers[j] == 1:
                r0[n], r1[n] = 0.0, w
            else:
                r0[n], r1[n] = -(w * w), 0.0


@_jit
def _nb_qs_complex(two_pi_n, v, poles, powers, sections, coef_t, xr, xi, widx, q,
                   phic, hc, h_t, w2, ybuf, psd, aw2):
    nn = two_pi_n.size
    r = poles.size
    for k in range(r):
        pr, pi = poles[k].real, poles[k].imag
        row = phic[k]
        for n in range(nn):
            dr = -pr
            di = two_pi_n[n] * v - pi
            inv = 1.0 / (dr * dr + di * di)
            row[n] = complex(dr * inv, -di * inv)
    for j in range(powers.size):
        row = phic[r + j]
        for n in range(nn):
            w = two_pi_n[n] * v
            if powers[j] == 0:
                row[n] = 1.0
            elif powers[j] == 1:
                row[n] = complex(0.0, w)
            else:
                row[n] = -(w * w)
    _nb_weights(two_pi_n, v, sections, w2)
    np.dot(coef_t, phic, hc)
    for r_ in range(hc.shape[0]):
        for n in range(nn):
            h_t[r_, n] = hc[r_, n].real
            h_t[r_, nn + n] = hc[r_, n].imag
    _nb_contract(h_t, xr, xi, widx, w2, q, ybuf, psd, aw2)


@_jit
def _nb_hermite(f, dt, v0, v1, a0, a1):
    f2 = f * f
    f3 = f2 * f
    return ((2 * f3 - 3 * f2 + 1) * v0 + (f3 - 2 * f2 + f) * dt * a0
            + (-2 * f3 + 3 * f2) * v1 + (f3 - f2) * dt * a1)


@_jit
def _nb_speed(f, dt, v0, v1, a0, a1, cubic):
    if cubic:
        return _nb_hermite(f, dt, v0, v1, a0, a1)
    return v0 + (v1 - v0) * f


@_jit
def _nb_step(z, lam, sc, h):
    """One exact sub-step over h of the mode states z (2, r, N) of the poles lam (r,);
    sc holds ω, w₀ and e^{iωh} per frequency (rows 0-4)."""
    nn = z.shape[2]
    om, w0r, w0i, er_, ei_ = sc[0], sc[1], sc[2], sc[3], sc[4]
    s2 = SERIES_SWITCH * SERIES_SWITCH
    h2 = h * h
    for k in range(lam.size):
        lr_, li = lam[k].real, lam[k].imag
        mag = math.exp(lr_ * h)
        elr, eli = mag * math.cos(li * h), mag * math.sin(li * h)
        zr_, zi_ = z[0, k], z[1, k]
        dr = -lr_
        n_small = 0
        # z ← e^{λh} z + w₀ (E − e^{λh})/(iω − λ): one vectorised pass
        for n in range(nn):
            di = om[n] - li
            nr = er_[n] - elr
            ni = ei_[n] - eli
            d2 = dr * dr + di * di
            inv = 1.0 / d2
            fr = (nr * dr + ni * di) * inv
            fi = (ni * dr - nr * di) * inv
            a, b = zr_[n], zi_[n]
            zr_[n] = elr * a - eli * b + (w0r[n] * fr - w0i[n] * fi)
            zi_[n] = elr * b + eli * a + (w0r[n] * fi + w0i[n] * fr)
            n_small += d2 * h2 < s2
        if n_small:
            # where |x| = |iω − λ|·h is small (a few points near resonance) the quotient
            # loses digits: swap its forced term for h·e^{λh}·φ₁(x), recomputing the quotient
            # with the same operations so that it cancels
            e = complex(elr, eli)
            for n in range(nn):
                di = om[n] - li
                d2 = dr * dr + di * di
                if d2 * h2 < s2:
                    nr = er_[n] - elr
                    ni = ei_[n] - eli
                    inv = 1.0 / d2
                    f_q = complex((nr * dr + ni * di) * inv, (ni * dr - nr * di) * inv)
                    x = complex(dr * h, di * h)
                    phi1 = 1.0 + x * (1 / 2 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x / 720))))
                    zn = complex(zr_[n], zi_[n]) + complex(w0r[n], w0i[n]) * (h * e * phi1 - f_q)
                    zr_[n] = zn.real
                    zi_[n] = zn.imag


@_jit
def _nb_evo_advance(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t0, t1, v0, v1,
                    a0, a1, has_a, max_step):
    dt = t1 - t0
    m = max(1, int(math.ceil(dt / max_step - 1e-9)))
    cubic = has_a
    if has_a:
        for k in range(2 * m + 1):
            if _nb_hermite(k / (2 * m), dt, v0, v1, a0, a1) < 0.0:
                cubic = False
                break
    nn = two_pi_n.size
    s_acc = 0.0
    t_a = t0
    for k in range(m):
        f0, fm, f1 = (2 * k) / (2 * m), (2 * k + 1) / (2 * m), (2 * k + 2) / (2 * m)
        ds = (_nb_speed(f0, dt, v0, v1, a0, a1, cubic)
              + 4.0 * _nb_speed(fm, dt, v0, v1, a0, a1, cubic)
              + _nb_speed(f1, dt, v0, v1, a0, a1, cubic)) * (dt / m) / 6.0
        t_b = t0 + dt * f1
        h = t_b - t_a
        sa, sb = s0 + s_acc, s0 + (s_acc + ds)
        for n in range(nn):
            om = two_pi_n[n] * ((sb - sa) / h)
            ph = two_pi_n[n] * sa
            scratch[0, n] = om
            scratch[1, n], scratch[2, n] = math.cos(ph), math.sin(ph)
            scratch[3, n], scratch[4, n] = math.cos(om * h), math.sin(om * h)
        _nb_step(z1, lam, scratch, h)
        _nb_step(z2, lam_conj, scratch, h)
        _nb_step(zr, lr, scratch, h)
        s_acc += ds
        t_a = t_b
    return s_acc


@_jit
def _nb_evo_state(z1, z2, zr, two_pi_n, s, v, a, powers, coef_t, xr, xi, widx, w2, q,
                  phi, h_t, ybuf, psd, aw2):
    nn = two_pi_n.size
    p, nq = z1.shape[1], zr.shape[1]
    for k in range(p):
        g1r, g1i, g2r, g2i = z1[0, k], z1[1, k], z2[0, k], z2[1, k]
        a0, a1, b0, b1 = phi[k, 0], phi[k, 1], phi[p + k, 0], phi[p + k, 1]
        for n in range(nn):
            a0[n] = g1r[n] + g2r[n]
            a1[n] = g1i[n] + g2i[n]
            b0[n] = g2i[n] - g1i[n]  # Re i(g1 − g2)
            b1[n] = g1r[n] - g2r[n]  # Im i(g1 − g2)
    for k in range(nq):
        r0, r1 = phi[2 * p + k, 0], phi[2 * p + k, 1]
        for n in range(nn):
            r0[n] = zr[0, k, n]
            r1[n] = zr[1, k, n]
    for j in range(powers.size):
        r0, r1 = phi[2 * p + nq + j, 0], phi[2 * p + nq + j, 1]
        for n in range(nn):
            w = complex(math.cos(two_pi_n[n] * s), math.sin(two_pi_n[n] * s))
            iwn = complex(0.0, two_pi_n[n] * v)
            if powers[j] == 0:
                f = w
            elif powers[j] == 1:
                f = iwn * w
            else:
                f = (iwn * iwn + complex(0.0, two_pi_n[n] * a)) * w
            r0[n], r1[n] = f.real, f.imag
    np.dot(coef_t, phi.reshape((phi.shape[0], 2 * nn)), h_t)
    _nb_contract(h_t, xr, xi, widx, w2, q, ybuf, psd, aw2)


@_jit
def _nb_qs_real_run(two_pi_n, v, sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                    phi, h_t, w2, ybuf, psd, aw2):
    keep = psd.shape[0] == v.size
    for k in range(v.size):
        _nb_qs_real(two_pi_n, v[k], sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                    phi, h_t, w2, ybuf, psd[k if keep else 0], aw2[k])


@_jit
def _nb_evo_run(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t, v, a, has_a, k0,
                max_step, powers, coef_t, xr, xi, widx, w2, q, phi, h_t, ybuf, psd, aw2):
    keep = psd.shape[0] == t.size - k0
    s = s0
    for k in range(k0, t.size):
        if k > 0:
            both = has_a[k - 1] and has_a[k]
            s += _nb_evo_advance(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s,
                                 t[k - 1], t[k], v[k - 1], v[k], a[k - 1] if both else 0.0,
                                 a[k] if both else 0.0, both, max_step)
        _nb_evo_state(z1, z2, zr, two_pi_n, s, v[k], a[k] if has_a[k] else 0.0, powers, coef_t,
                      xr, xi, widx, w2, q, phi, h_t, ybuf, psd[k - k0 if keep else 0],
                      aw2[k - k0])
    return s


def real_basis(omega, sig, wd, c, lr, powers, phi) -> None:
    """Real-form basis at s = iω, ω (N,) rad/s, into phi (m, 2, N): compiled when numba is
    there, else numpy (used by :meth:`solver.frf.RealForm.frf`)."""
    if _numba is None:
        _np_real_basis(omega[None, :], sig, wd, c, lr, powers, phi)
    else:
        _nb_real_basis(omega, 1.0, sig, wd, c, lr, powers, phi)


NUMBA = (None if _numba is None else
         Kernels("numba", _nb_qs_real, _nb_qs_complex, _nb_evo_advance, _nb_evo_state,
                 _nb_qs_real_run, _nb_evo_run))


def kernels(backend: str = "auto") -> Kernels:
    """The kernels of ``backend``: "numba", "numpy", or "auto" (numba when importable)."""
    if backend == "auto":
        return NUMBA or NUMPY
    if backend == "numpy":
        return NUMPY
    if backend == "numba":
        if NUMBA is None:
            raise ValueError("backend 'numba' needs the numba package (pip install numba)")
        return NUMBA
    raise ValueError(f"backend must be one of {('auto',) + BACKENDS}, got {backend!r}")
