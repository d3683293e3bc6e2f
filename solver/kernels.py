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
pair members and of their conjugates) and zr (2, Q, N) (real poles); ``scratch``
(SCRATCH_ROWS, N).

The forced part of an exact step over h of g' = λg + e^{iΩs(t)} with s linear in t is
w₀(e^{iωh} − e^{λh})/(iω − λ) = w₀·h·e^{λh}·φ₁(x), x = (iω − λ)h. The quotient loses about
ε/|x| digits, so for |x| < 1e-2 both paths use the series of φ₁ (6 terms: truncation below
1e-16) instead.

The speed between two states is linear or the cubic Hermite of their accelerations, so s(t)
is its chord s_a + v̄τ plus a deviation δ(τ) that vanishes at both ends. A plain step drops δ
(a phase error Ω·|δ| ≤ Ω·h²/8·max|dv/dt|); a *corrected* step keeps e^{iΩδ} to first order,
1 + iΩδ, integrated exactly (by parts: a short polynomial in 1/(iω − λ) per point, one
division as in the plain step; a series where |x| is small), leaving (Ω·δ)²/2. Per interval
:func:`step_plan` takes plain steps where their phase error stays below :data:`PHASE_TOL` at
the grid's top frequency (constant speed: one step, exact), else corrected steps, as many as
keep (Ω·δ)²/2 below it: one step per state interval at the usual accelerations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["BACKENDS", "CF_SIZE", "LINEAR_PHASE_TOL", "NUMBA", "NUMPY", "N_SERIES", "PHASE_TOL",
           "SCRATCH_ROWS", "SERIES_SWITCH", "Kernels", "correction_coefficients",
           "evolutionary_scratch", "is_linear_chord", "kernels", "real_basis",
           "speed_coefficients", "step_plan", "sub_geometry", "substeps", "switch_squared",
           "weighting_sections"]

#: |x| below which φ₁(x) = (e^x − 1)/x is summed as a series (both backends)
SERIES_SWITCH = 1e-2
#: bound on the phase term an evolutionary step leaves out, relative, at the grid's top 2πn
#: (:func:`step_plan`)
PHASE_TOL = 1e-5
#: most terms of the series of a corrected step's forced term (:func:`correction_coefficients`)
N_SERIES = 20
#: size of the coefficient array of a corrected step
CF_SIZE = 15 + N_SERIES
#: rows of the evolutionary scratch array (N,) each (:func:`evolutionary_scratch`)
SCRATCH_ROWS = 18
#: rounding the cancelling terms of a corrected step are held to, relative to h
_CANCEL_TOL = 1e-13
#: phase, rad, at the grid's top 2πn below which a step's cubic and quartic chord terms are
#: taken for rounding of a linear speed: equal accelerations a0 = a1 with v1 − v0 = a·dt
#: leave c2, c3 of :func:`speed_coefficients` at ~ε·v0, not 0 (:func:`is_linear_chord`)
LINEAR_PHASE_TOL = 1e-12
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
        exact sub-steps (≤ max_step, s; as many as :func:`step_plan` needs) of the mode
        states from one vehicle state to the next; returns the distance travelled, m.
    evo_state(z1, z2, zr, two_pi_n, s, v, a, powers, coef_t, xr, xi, widx, w2, q,
              phi, h_t, ybuf, psd, aw2)
        PSD and a_w² from the mode states at distance s, speed v, acceleration a: the pair
        columns (g₁ + g₂, i(g₁ − g₂)) of the basis, one product, the contraction.
    qs_real_run(two_pi_n, v, sig, wd, c, lr, powers, sections, coef_t, xr, xi, widx, q,
                phi, h_t, w2, ybuf, psd, aw2)
        ``qs_real`` for the T speeds v (T,) in one call: a_w² into aw2 (T, O); psd (T, O, N)
        keeps every state's PSD, psd (1, O, N) is scratch. A state at the speed of the one
        before it copies that one's result (the same steady state).
    evo_run(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t, v, a, has_a, k0,
            max_step, powers, coef_t, xr, xi, widx, w2, q, phi, h_t, ybuf, psd, aw2)
        ``evo_advance`` + ``evo_state`` along the states t, v, a, has_a (T,) from distance s0:
        state k (k ≥ k0) is advanced from state k − 1 (when k > 0; the accelerations count
        where both states have one) and evaluated (a = 0 where it has none) into row k − k0
        of aw2 (and of psd when it has T − k0 rows, else psd (1, O, N) is scratch); k0 = 0
        when state 0 is the start of the history, 1 when it is the state the modes are at.
        Returns the distance at the last state, m.

    ``qs_real_run`` and ``evo_run`` are None where a backend has no batch form (numpy): the
    engines then call the per-state functions state by state.
    """

    name: str
    qs_real: Callable
    qs_complex: Callable
    evo_advance: Callable
    evo_state: Callable
    qs_real_run: Callable | None
    evo_run: Callable | None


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


def substeps(t0, t1, v0, v1, max_step_s, a0=None, a1=None, omega_max=0.0):
    """Sub-step boundaries (times, distances from t0, speeds) between two states, as the
    kernels take them, and whether the steps carry the phase correction.

    Speed follows :func:`speed_coefficients`; the number of sub-steps is
    :func:`step_plan`'s for the grid's largest 2πn, ``omega_max`` (rad/m). Distances integrate
    the speed exactly.
    """
    has_a = a0 is not None and a1 is not None
    c = speed_coefficients(t1 - t0, v0, v1, a0 if has_a else 0.0, a1 if has_a else 0.0, has_a)
    m, corrected = step_plan(t1 - t0, c[1], c[2], c[3], max_step_s, omega_max)
    frac = np.arange(m + 1) / m
    ds = [sub_geometry(t1 - t0, *c, k, m)[0] for k in range(m)]
    v = c[0] + frac * (c[1] + frac * (c[2] + frac * c[3]))
    return t0 + (t1 - t0) * frac, np.concatenate([[0.0], np.cumsum(ds)]), v, corrected


# ----------------------------------------------------- the exact step: plan and coefficients
# Plain Python on scalars, so that one source serves both backends (numba compiles the same
# functions where the compiled kernels call them): the two paths decide the same sub-steps
# and corrections.
try:
    import numba as _numba
    from numba.extending import register_jitable as _jitable
except ImportError:  # the numpy path then serves (numba is a main dependency)
    _numba = None

    def _jitable(fn):
        return fn


@_jitable
def speed_coefficients(dt, v0, v1, a0, a1, has_a):
    """(c0, c1, c2, c3) of the speed v(f) = c0 + c1·f + c2·f² + c3·f³, f ∈ [0, 1] the fraction
    of the interval dt: the cubic Hermite matching the accelerations a0, a1 when given
    (``has_a``) and non-negative over the interval, else linear between v0 and v1."""
    if has_a:
        c1 = dt * a0
        c2 = -3.0 * v0 - 2.0 * dt * a0 + 3.0 * v1 - dt * a1
        c3 = 2.0 * v0 + dt * a0 - 2.0 * v1 + dt * a1
        if _cubic_min(v0, c1, c2, c3) >= 0.0:
            return v0, c1, c2, c3
    return v0, v1 - v0, 0.0, 0.0


@_jitable
def _cubic_min(c0, c1, c2, c3):
    """Minimum of c0 + c1 f + c2 f² + c3 f³ over f ∈ [0, 1] (ends and interior critical points)."""
    lo = min(c0, c0 + c1 + c2 + c3)
    a, b, c = 3.0 * c3, 2.0 * c2, c1  # v'(f) = a f² + b f + c
    r1 = r2 = -1.0  # critical points (−1: none)
    if a == 0.0:
        if b != 0.0:
            r1 = -c / b
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            r1, r2 = (-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)
    for f in (r1, r2):
        if 0.0 < f < 1.0:
            lo = min(lo, c0 + f * (c1 + f * (c2 + f * c3)))
    return lo


@_jitable
def _max_slope(c1, c2, c3):
    """max |dv/df| = max |c1 + 2c2 f + 3c3 f²| over f ∈ [0, 1]."""
    hi = max(abs(c1), abs(c1 + 2.0 * c2 + 3.0 * c3))
    if c3 != 0.0:
        f = -c2 / (3.0 * c3)
        if 0.0 < f < 1.0:
            hi = max(hi, abs(c1 + f * (2.0 * c2 + 3.0 * c3 * f)))
    return hi


@_jitable
def step_plan(dt, c1, c2, c3, max_step, omega_max):
    """(m, corrected): m equal sub-steps of the interval dt (at least dt/max_step of them) and
    whether they carry the first-order phase correction.

    A step of length h with the speed taken constant leaves out the phase Ω·δ, |δ| ≤
    h²/8·max|dv/dt| (the distance's deviation from its chord); with the correction it leaves
    out at most (Ω·δ)²/2. The plan keeps the left-out term at the grid's top Ω = omega_max
    below :data:`PHASE_TOL`: plain steps when that holds at m = dt/max_step (constant speed:
    always), else corrected steps, as many as the bound needs.
    """
    m0 = max(1, int(math.ceil(dt / max_step - 1e-9)))
    g = omega_max * _max_slope(c1, c2, c3) * dt / 8.0  # θ(m) = g / m²
    if g <= PHASE_TOL * m0 * m0:
        return m0, False
    m = int(math.ceil(math.sqrt(g / math.sqrt(2.0 * PHASE_TOL)) - 1e-9))
    return max(m0, m), True


@_jitable
def sub_geometry(dt, c0, c1, c2, c3, k, m):
    """(ds, D2, D3, D4) of sub-step k of m: its distance, m, and the coefficients of the
    distance's deviation from its chord, δ(u) = D1·u + D2·u² + D3·u³ + D4·u⁴ (u ∈ [0, 1] along
    the sub-step, D1 = −(D2 + D3 + D4) so that δ(0) = δ(1) = 0)."""
    w = 1.0 / m
    f = k * w
    # v(f + w·u) = e0 + e1·u + e2·u² + e3·u³, then the distance dt·w·∫v du
    e0 = c0 + f * (c1 + f * (c2 + f * c3))
    e1 = w * (c1 + f * (2.0 * c2 + 3.0 * c3 * f))
    e2 = w * w * (c2 + 3.0 * c3 * f)
    e3 = w * w * w * c3
    sc = dt * w
    d1, d2, d3, d4 = sc * e0, sc * e1 / 2.0, sc * e2 / 3.0, sc * e3 / 4.0
    return ((d1 + d2) + (d3 + d4)), d2, d3, d4


@_jitable
def is_linear_chord(d3, d4, omega_max):
    """Whether the cubic and quartic chord terms d3, d4, m (:func:`sub_geometry`) change the
    phase at ``omega_max``, rad/m, by less than :data:`LINEAR_PHASE_TOL`: the step then takes
    the linear-speed correction (the cheaper one; what it leaves out is below that phase)."""
    return omega_max * (abs(d3) + abs(d4)) < LINEAR_PHASE_TOL


@_jitable
def correction_coefficients(h, d2, d3, d4, omega_max, cf):
    """Fill cf (:data:`CF_SIZE`,) for a corrected step of length h with chord deviation
    (d2, d3, d4) (:func:`sub_geometry`): [degree, |x| switch at the top frequency, series
    terms, α1..α4, β1..β4, switch factors c1..c4, ρ0..], where the forced term is

        F = (E − e)/d + iΩ·D·Σ_k D^k (α_k·E − β_k·e),  D = 1/d, d = iω − λ, E = e^{iωh}, e = e^{λh}

    (integration by parts of ∫₀ʰ e^{λ(h−τ)} e^{iΩ(s_a + v̄τ)} (1 + iΩδ) dτ; α_k = (−h)^{−k}δ⁽ᵏ⁾(1),
    β_k = (−h)^{−k}δ⁽ᵏ⁾(0)) and, where |x| = |d|h is below the switch (the terms cancel:
    :func:`switch_squared`), F = h·e·(φ₁(x) + iΩ·Σ_j ρ_j x^j), ρ_j = Σ_m D_m/((m + j + 1)·j!)."""
    if is_linear_chord(d3, d4, omega_max):
        d3 = d4 = 0.0
    d1 = -((d2 + d3) + d4)
    deg = 2.0 if d3 == 0.0 and d4 == 0.0 else 4.0
    a_k = (d1 + 2.0 * d2 + 3.0 * d3 + 4.0 * d4, 2.0 * d2 + 6.0 * d3 + 12.0 * d4,
           6.0 * d3 + 24.0 * d4, 24.0 * d4)
    b_k = (d1, 2.0 * d2, 6.0 * d3, 24.0 * d4)
    x_sw = SERIES_SWITCH
    scale = 1.0
    for k in range(4):
        scale = -scale / h
        cf[3 + k] = a_k[k] * scale
        cf[7 + k] = b_k[k] * scale
        # rounding of the k-th term, ε·Ω(|A_k| + |B_k|)/|x|^{k+1} (relative to h), held below
        # _CANCEL_TOL: the |x| below which the series takes over
        amp = 4.0 * 2.220446049250313e-16 * (abs(a_k[k]) + abs(b_k[k]))
        # per frequency the switch is |x|² < max_k cf[11+k]·Ω^(2/(k+2)) (Ω's own rounding
        # scale: most points near a low pole's resonance lie at small Ω)
        cf[11 + k] = (amp / _CANCEL_TOL) ** (2.0 / (k + 2))
        if amp > 0.0:
            x_sw = max(x_sw, (amp * omega_max / _CANCEL_TOL) ** (1.0 / (k + 2)))
    n_terms = 6
    term = x_sw ** 6 / 720.0
    while term > 1e-18 and n_terms < N_SERIES:
        n_terms += 1
        term *= x_sw / n_terms
    fact = 1.0
    for j in range(N_SERIES):
        if j:
            fact *= j
        r = (d1 / (j + 2) + d2 / (j + 3)) + (d3 / (j + 4) + d4 / (j + 5))
        cf[15 + j] = r / fact
    cf[0], cf[1], cf[2] = deg, x_sw, float(n_terms)


def evolutionary_scratch(two_pi_n) -> np.ndarray:
    """The (SCRATCH_ROWS, N) scratch array of the evolutionary kernels: rows 0-12 per step,
    rows 13-16 Ω^(2/(k+2)) (k = 0..3, fixed for the grid), row 17 the step's switch."""
    sc = np.zeros((SCRATCH_ROWS, np.size(two_pi_n)))
    for k in range(4):
        sc[13 + k] = np.power(two_pi_n, 2.0 / (k + 2))
    return sc


@_jitable
def switch_squared(cf, sc, n):
    """|x|² below which point n of a corrected step takes the series: where the rounding of
    the k-th cancelling term, ε·Ω(|δ⁽ᵏ⁾(1)| + |δ⁽ᵏ⁾(0)|)/|x|^(k+1) relative to h, would exceed
    _CANCEL_TOL (cf, sc as filled by :func:`correction_coefficients` and
    :func:`evolutionary_scratch`)."""
    s2 = SERIES_SWITCH * SERIES_SWITCH
    for k in range(4):
        s2 = max(s2, cf[11 + k] * sc[13 + k, n])
    return s2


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


def _np_forced_corrected(lam, iw, e_lam, e_iw, h, two_pi_n, cf):
    """The forced term of a corrected step (:func:`correction_coefficients`) for λ (r, 1) and
    iω (1, N): the integration-by-parts form, the series where |x| is below the switch."""
    d = iw - lam
    x = d * h
    s2 = np.full(two_pi_n.size, SERIES_SWITCH * SERIES_SWITCH)
    for k in range(4):
        s2 = np.maximum(s2, cf[11 + k] * np.power(two_pi_n, 2.0 / (k + 2)))
    small = (x.real * x.real + x.imag * x.imag) < s2
    dd = 1.0 / np.where(small, 1.0, d)
    acc = 0.0
    for k in range(int(cf[0]), 0, -1):  # Σ_k D^k (α_k E − β_k e), Horner in D
        acc = (acc + (cf[2 + k] * e_iw - cf[6 + k] * e_lam)) * dd
    big = (e_iw - e_lam) * dd + 1j * two_pi_n * dd * acc
    xs = np.where(small, x, 0.0)
    n_terms = int(cf[2])
    p1 = np.zeros_like(xs)
    r = np.zeros_like(xs)
    for j in range(n_terms - 1, -1, -1):
        p1 = p1 * xs + 1.0 / math.factorial(j + 1)
        r = r * xs + cf[15 + j]
    return np.where(small, h * e_lam * (p1 + 1j * two_pi_n * r), big)


def _np_evo_advance(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t0, t1, v0, v1, a0,
                    a1, has_a, max_step):
    dt = t1 - t0
    c0, c1, c2, c3 = speed_coefficients(dt, v0, v1, a0, a1, has_a)
    omega_max = float(two_pi_n.max())
    m, corrected = step_plan(dt, c1, c2, c3, max_step, omega_max)
    h = dt / m
    cf = np.zeros(CF_SIZE)
    s_acc = 0.0
    for k in range(m):
        ds, d2, d3, d4 = sub_geometry(dt, c0, c1, c2, c3, k, m)
        sa = s0 + s_acc
        iw = (1j * (two_pi_n * (ds / h)))[None, :]
        w0 = np.exp(1j * (two_pi_n * sa))[None, :]
        e_iw = np.exp(iw * h)
        if corrected:
            correction_coefficients(h, d2, d3, d4, omega_max, cf)
        for z, poles in ((z1, lam), (z2, lam_conj), (zr, lr)):
            if poles.size:
                e_lam = np.exp(poles * h)[:, None]
                zc = z[0] + 1j * z[1]
                if corrected:
                    f = _np_forced_corrected(poles[:, None], iw, e_lam, e_iw, h, two_pi_n, cf)
                else:
                    f = _np_forced(poles[:, None], iw, e_lam, e_iw, h)
                zc = e_lam * zc + w0 * f
                z[0], z[1] = zc.real, zc.imag
        s_acc += ds
    return s_acc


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


# no batch forms: the engines loop over the states with the per-state kernels (the reference
# the compiled batch forms are tested against)
NUMPY = Kernels("numpy", _np_qs_real, _np_qs_complex, _np_evo_advance, _np_evo_state, None, None)


# --------------------------------------------------------------------------- numba backend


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


#: 1/(j + 1)!, the φ₁ series
_INV_FACT = np.array([1.0 / math.factorial(j + 1) for j in range(N_SERIES)])
#: |x|² up to which J terms of the series suffice (|x|^J/J! ≤ 1e-18), J = 0..N_SERIES
_TERMS_R2 = np.array([(1e-18 * math.factorial(j)) ** (2.0 / j) if j else 0.0
                      for j in range(N_SERIES + 1)])


@_jit
def _nb_exp_poles(lam, h):
    """e^{λh} of the poles lam (r,) as (2, r) [Re; Im]."""
    el = np.empty((2, lam.size))
    for k in range(lam.size):
        mag = math.exp(lam[k].real * h)
        el[0, k], el[1, k] = mag * math.cos(lam[k].imag * h), mag * math.sin(lam[k].imag * h)
    return el


@_jitable
def _pole_row(lam, el, z, k):
    """(−Re λ, Im λ, Re e^{λh}, Im e^{λh}, Re z, Im z) of pole k of a step (the z rows are
    views, (N,) each)."""
    return -lam[k].real, lam[k].imag, el[0, k], el[1, k], z[0, k], z[1, k]


@_jit
def _nb_step(z, lam, el, sc, h):
    """One exact sub-step over h of the mode states z (2, r, N) of the poles lam (r,), el
    (2, r) = e^{λh} ([Re; Im]); sc holds ω, w₀ and e^{iωh} per frequency (rows 0-4)."""
    nn = z.shape[2]
    om, w0r, w0i, er_, ei_ = sc[0], sc[1], sc[2], sc[3], sc[4]
    s2 = SERIES_SWITCH * SERIES_SWITCH
    h2 = h * h
    for k in range(lam.size):
        dr, li, elr, eli, zr_, zi_ = _pole_row(lam, el, z, k)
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


@_jitable
def _quotient(di, dr, nr, ni):
    """(|d|², Re D, Im D, Re f, Im f) of one point of a step: d = iω − λ = dr + i·di,
    D = 1/d, f = (E − e)·D with E − e = nr + i·ni."""
    d2 = dr * dr + di * di
    inv = 1.0 / d2
    pr, pi = dr * inv, -di * inv
    return d2, pr, pi, nr * pr - ni * pi, nr * pi + ni * pr


@_jitable
def _forced_update(a, b, elr, eli, w0r, w0i, fr, fi, ur, ui, w, small):
    """z = a + i·b after a corrected step: e^{λh}·z + w₀·F with F = f + i·w·u (f, u the
    step's terms at the point), or e^{λh}·z alone where the series takes the point
    (``small``: its forced term is added after)."""
    gr = 0.0 if small else fr - w * ui
    gi = 0.0 if small else fi + w * ur
    return elr * a - eli * b + (w0r * gr - w0i * gi), elr * b + eli * a + (w0r * gi + w0i * gr)


@_jit
def _nb_step_corrected(z, lam, el, sc, h, two_pi_n, cf):
    """One corrected exact sub-step (:func:`correction_coefficients`) of the mode states z
    (2, r, N) of the poles lam (r,); el and sc rows 0-4 as in `_nb_step`, sc rows 5-12
    α_k·E (Re, Im)."""
    nn = z.shape[2]
    om, w0r, w0i, er_, ei_ = sc[0], sc[1], sc[2], sc[3], sc[4]
    quartic = cf[0] > 2.0
    s2 = sc[17]  # the step's switch per frequency (|x|², switch_squared)
    h2 = h * h
    hh = 0.5 * h
    kap = cf[4]  # linear speed: α2 = a, the sub-step's acceleration (compact form)
    b1, b2, b3, b4 = cf[7], cf[8], cf[9], cf[10]
    ae1r, ae1i, ae2r, ae2i = sc[5], sc[6], sc[7], sc[8]
    ae3r, ae3i, ae4r, ae4i = sc[9], sc[10], sc[11], sc[12]
    for k in range(lam.size):
        dr, li, elr, eli, zr_, zi_ = _pole_row(lam, el, z, k)
        n_small = 0
        if quartic:
            for n in range(nn):
                d2, pr, pi, fr, fi = _quotient(om[n] - li, dr, er_[n] - elr, ei_[n] - eli)
                # Σ_k D^k (α_k E − β_k e), Horner in D; then F = f + iΩ·D·(that)
                cr, ci = ae4r[n] - b4 * elr, ae4i[n] - b4 * eli
                tr, ti = cr * pr - ci * pi, cr * pi + ci * pr
                cr, ci = tr + ae3r[n] - b3 * elr, ti + ae3i[n] - b3 * eli
                tr, ti = cr * pr - ci * pi, cr * pi + ci * pr
                cr, ci = tr + ae2r[n] - b2 * elr, ti + ae2i[n] - b2 * eli
                tr, ti = cr * pr - ci * pi, cr * pi + ci * pr
                cr, ci = tr + ae1r[n] - b1 * elr, ti + ae1i[n] - b1 * eli
                tr, ti = cr * pr - ci * pi, cr * pi + ci * pr
                ur, ui = tr * pr - ti * pi, tr * pi + ti * pr
                small = d2 * h2 < s2[n]
                n_small += small
                zr_[n], zi_[n] = _forced_update(zr_[n], zi_[n], elr, eli, w0r[n], w0i[n], fr, fi,
                                                ur, ui, two_pi_n[n], small)
        else:
            for n in range(nn):
                d2, pr, pi, fr, fi = _quotient(om[n] - li, dr, er_[n] - elr, ei_[n] - eli)
                # linear speed: F = f + iΩ·a·D²·(f − (h/2)(E + e))
                qr = fr - hh * (er_[n] + elr)
                qi = fi - hh * (ei_[n] + eli)
                p2r, p2i = pr * pr - pi * pi, 2.0 * pr * pi
                ur, ui = p2r * qr - p2i * qi, p2r * qi + p2i * qr
                small = d2 * h2 < s2[n]
                n_small += small
                zr_[n], zi_[n] = _forced_update(zr_[n], zi_[n], elr, eli, w0r[n], w0i[n], fr, fi,
                                                ur, ui, two_pi_n[n] * kap, small)
        if n_small:
            # where |x| = |iω − λ|·h is below the switch the terms above cancel: the forced
            # term from the series instead, h·e·(φ₁(x) + iΩ·Σ_j ρ_j x^j)
            n_terms = int(cf[2])
            e = complex(elr, eli)
            for n in range(nn):
                di = om[n] - li
                xa2 = (dr * dr + di * di) * h2
                if xa2 < s2[n]:
                    x = complex(dr * h, di * h)
                    p1 = complex(0.0, 0.0)
                    r = complex(0.0, 0.0)
                    nt = 6  # the terms this |x| needs (at most the step's n_terms)
                    while nt < n_terms and xa2 >= _TERMS_R2[nt]:
                        nt += 1
                    for j in range(nt - 1, -1, -1):
                        p1 = p1 * x + _INV_FACT[j]
                        r = r * x + cf[15 + j]
                    f = h * e * (p1 + complex(0.0, two_pi_n[n]) * r)
                    zn = complex(zr_[n], zi_[n]) + complex(w0r[n], w0i[n]) * f
                    zr_[n] = zn.real
                    zi_[n] = zn.imag


@_jit
def _nb_evo_advance(z1, z2, zr, lam, lam_conj, lr, scratch, two_pi_n, s0, t0, t1, v0, v1,
                    a0, a1, has_a, max_step):
    dt = t1 - t0
    c0, c1, c2, c3 = speed_coefficients(dt, v0, v1, a0, a1, has_a)
    nn = two_pi_n.size
    omega_max = 0.0
    for n in range(nn):
        omega_max = max(omega_max, two_pi_n[n])
    m, corrected = step_plan(dt, c1, c2, c3, max_step, omega_max)
    h = dt / m
    cf = np.zeros(CF_SIZE)
    # e^{λh} once per interval (the sub-steps are equal); a conjugate pole's is the conjugate
    el1, el2, elr = _nb_exp_poles(lam, h), np.empty((2, lam.size)), _nb_exp_poles(lr, h)
    for k in range(lam.size):
        el2[0, k], el2[1, k] = el1[0, k], -el1[1, k]
    s_acc = 0.0
    for k in range(m):
        ds, d2, d3, d4 = sub_geometry(dt, c0, c1, c2, c3, k, m)
        sa = s0 + s_acc
        vbar = ds / h
        for n in range(nn):
            om = two_pi_n[n] * vbar
            ph = two_pi_n[n] * sa
            scratch[0, n] = om
            scratch[1, n], scratch[2, n] = math.cos(ph), math.sin(ph)
            scratch[3, n], scratch[4, n] = math.cos(om * h), math.sin(om * h)
        if corrected:
            correction_coefficients(h, d2, d3, d4, omega_max, cf)
            for n in range(nn):
                scratch[17, n] = switch_squared(cf, scratch, n)
            for j in range(4):
                al = cf[3 + j]
                for n in range(nn):
                    scratch[5 + 2 * j, n] = al * scratch[3, n]
                    scratch[6 + 2 * j, n] = al * scratch[4, n]
            _nb_step_corrected(z1, lam, el1, scratch, h, two_pi_n, cf)
            _nb_step_corrected(z2, lam_conj, el2, scratch, h, two_pi_n, cf)
            _nb_step_corrected(zr, lr, elr, scratch, h, two_pi_n, cf)
        else:
            _nb_step(z1, lam, el1, scratch, h)
            _nb_step(z2, lam_conj, el2, scratch, h)
            _nb_step(zr, lr, elr, scratch, h)
        s_acc += ds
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
        if k and v[k] == v[k - 1]:  # the same speed: the same steady state (standstill)
            # element loops: numba compiles array-slice assignment slowly (seconds)
            for o in range(aw2.shape[1]):
                aw2[k, o] = aw2[k - 1, o]
                if keep:
                    for n in range(psd.shape[2]):
                        psd[k, o, n] = psd[k - 1, o, n]
            continue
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
