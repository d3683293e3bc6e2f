"""Transient spatial PSD of vehicle responses by the pseudo-excitation method (PEM).

Under non-uniform speed the road is stationary in *space*, so the response to the pseudo
road input x̃_j(n)·e^{i2πn s(t)} gives the transient spatial PSD G_y(n, t) = Σ_j |ỹ_j(n, t)|².
With the table in pole–residue form H(s) = Σ_r R_r/(s − λ_r) + D0 + D1 s + D2 s² every pseudo
response has the same structure

    ỹ(n, o, j) = Σ_i H̃(n, o, i) · X(n, i, j),   H̃(n) = Σ_r g[n, r] · R_r + (polynomial terms)·w,

with X the road's pseudo-excitations, w = e^{i2πn s(t)} and g the state of the scalar mode
equation g' = λ_r g + w (one state per pole and spatial frequency, whatever the inputs):

* ``quasi-stationary`` (the paper's form): g is the steady state at the current speed,
  g = w / (i2πv(t)n − λ_r);
* ``evolutionary`` (exact for the linear system): g is integrated in time from static
  equilibrium with exact exponential steps (speed constant within a sub-step).

ISO 2631-1 weighting is applied by forming W(s)·H(s) in pole–residue form, i.e. by appending
the weighting filter's states as extra poles, so weighted results are exact in both forms.
Per state the work is one matrix product g·R over all n (BLAS-3) and N small H̃·X products;
the quasi-stationary g·R runs on real coefficients (``RealForm``, conjugate pairs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .profile import SpeedProfile

METHODS = ("quasi-stationary", "evolutionary")


@dataclass(frozen=True)
class PoleResidue:
    """H(s) = Σ_r R_r/(s − λ_r) + D0 + D1·s + D2·s² for a set of outputs (complex arrays).

    poles (r,), residues (r, O, I), direct (3, O, I); ``names`` label the O outputs.
    """

    poles: np.ndarray
    residues: np.ndarray
    direct: np.ndarray
    names: tuple[str, ...]

    def frf(self, s: np.ndarray) -> np.ndarray:
        """H at Laplace variables s (F,), returns (F, O, I)."""
        s = np.asarray(s, dtype=complex)
        g = 1.0 / (s[:, None] - self.poles[None, :])
        h = np.tensordot(g, self.residues, axes=(1, 0))
        return h + sum(self.direct[k][None] * s[:, None, None] ** k for k in range(3))

    def select(self, idx) -> PoleResidue:
        """The outputs at indices ``idx``."""
        return PoleResidue(
            self.poles, self.residues[:, idx], self.direct[:, idx], tuple(self.names[i] for i in idx)
        )


def table_response(table, outputs=None) -> PoleResidue:
    """The pole–residue form of a table's outputs (all, or those named in ``outputs``).

    A tabulated table gives its fitted rational model (``TabulatedTable.rational``), valid on
    its frequency grid only: see ``valid_speed_mps``.
    """
    names = [o["name"] for o in table.outputs]
    pick = list(range(len(names))) if outputs is None else [_index(names, o) for o in outputs]
    if hasattr(table, "rational"):
        poles, residues, direct = table.rational()
    else:
        poles, residues, direct = table.poles, table.residues, table.direct
    return PoleResidue(
        poles=np.asarray(poles, dtype=complex),
        residues=np.asarray(residues, dtype=complex)[:, pick, :],
        direct=np.asarray(direct, dtype=complex)[:, pick, :],
        names=tuple(names[i] for i in pick),
    )


def valid_speed_mps(table, road, method: str) -> float:
    """Highest speed, m/s, at which the table covers f = v·n_max (inf for pole–residue tables).

    Tabulated tables hold a frequency grid: their fitted model is valid on it only, and only
    for the quasi-stationary form (ValueError for the evolutionary one).
    """
    if not hasattr(table, "f_hz"):
        return np.inf
    if method != "quasi-stationary":
        raise ValueError("a tabulated FRF table supports method 'quasi-stationary' only (its "
                         "fitted poles need not be the system's); build a pole-residue table")
    return float(table.f_hz[-1]) / road.n_max


def _index(names, name):
    try:
        return names.index(name)
    except ValueError:
        raise ValueError(f"unknown output {name!r}; the table has {names}") from None


def apply_weightings(h: PoleResidue, weightings) -> PoleResidue:
    """W_o(s)·H_o(s) for each output o, in pole–residue form.

    ``weightings`` is a sequence of ``solver.weighting.Weighting`` (or None for unweighted),
    one per output. The result has the table's poles plus each distinct weighting's poles;
    residues follow from the partial fractions of the product (all poles simple):
    at λ_r the residue is R_r·W(λ_r), at a weighting pole μ_k it is ρ_k·H(μ_k). Every ISO
    weighting has relative degree ≥ 2, so only the s² term of H survives at infinity.
    """
    if len(weightings) != len(h.names):
        raise ValueError("one weighting (or None) per output is required")
    distinct = {w.name: w for w in weightings if w is not None}
    wpf = {name: w.poles_residues() for name, w in distinct.items()}
    poles = np.concatenate([h.poles] + [np.asarray(wpf[k][0], complex) for k in distinct])
    n_in = h.residues.shape[2]
    residues = np.zeros((poles.size, len(h.names), n_in), dtype=complex)
    direct = np.zeros_like(h.direct)
    r = h.poles.size
    offsets = {}
    for name in distinct:
        offsets[name] = r
        r += len(wpf[name][0])
    for o, w in enumerate(weightings):
        if w is None:
            residues[: h.poles.size, o] = h.residues[:, o]
            direct[:, o] = h.direct[:, o]
            continue
        num, den = (np.asarray(c, dtype=float) for c in w.tf())
        num = np.trim_zeros(num, "f")
        degree = (len(den) - 1) - (len(num) - 1)
        if degree < 2:
            raise ValueError(f"weighting {w.name} has relative degree {degree} < 2")
        w_at = np.polyval(num, h.poles) / np.polyval(den, h.poles)
        residues[: h.poles.size, o] = h.residues[:, o] * w_at[:, None]
        mu, rho = (np.asarray(x, complex) for x in wpf[w.name][:2])
        h_mu = h.select([o]).frf(mu)[:, 0, :]
        k0 = offsets[w.name]
        residues[k0 : k0 + mu.size, o] = rho[:, None] * h_mu
        # lim s→∞ s²·W(s) is the leading-coefficient ratio when the relative degree is 2
        c2 = num[0] / den[0] if degree == 2 else 0.0
        direct[0, o] = c2 * h.direct[2, o]
    return PoleResidue(poles, residues, direct, h.names)


class RealForm:
    """H(iω) = Φ(ω)·C of a real system: complex basis, *real* coefficients (QS hot path).

    A conjugate pole pair (λ, λ̄) with residues (R, R̄) contributes (A·s + B)/(s² + d·s + c)
    with A = 2 Re R, B = −2 Re(R·λ̄), d = −2 Re λ, c = |λ|²; a real pole R/(s − λ); the
    polynomial terms s^k·D_k. Φ is evaluated in real arithmetic (one reciprocal per pair), and
    H = Φ·C is one real matrix product on the stacked real and imaginary parts: about a quarter
    of the floating-point work of the complex sum Σ R_r/(s − λ_r).
    """

    def __init__(self, c, d, real_poles, coef, direct_powers):
        self.c, self.d, self.real_poles = c, d, real_poles
        self.coef = np.ascontiguousarray(coef)  # (2·pairs + reals + directs, O·I) real
        self.direct_powers = direct_powers

    @classmethod
    def from_pole_residue(cls, h: PoleResidue, rtol: float = 1e-9):
        """The real form of h, or None when h is not a real system (poles/residues unpaired)."""
        lam = h.poles
        res = h.residues.reshape(lam.size, -1)
        scale = max(np.abs(res).max(initial=0.0), 1e-300)
        tol = rtol * np.maximum(np.abs(lam), 1e-300)
        used = np.zeros(lam.size, dtype=bool)
        upper, reals = [], []
        for k in np.argsort(-lam.imag):
            if used[k]:
                continue
            if abs(lam[k].imag) <= tol[k]:
                if np.abs(res[k].imag).max(initial=0.0) > 1e-9 * scale:
                    return None
                used[k] = True
                reals.append(k)
                continue
            if lam[k].imag < 0:
                return None  # a lower-half pole without its partner
            # the partner: an unused conjugate pole whose residues are the conjugates (poles
            # repeat when several outputs share a weighting, so match the residues too)
            near = ~used & (np.abs(lam - np.conj(lam[k])) <= tol[k])
            near[k] = False
            cand = np.flatnonzero(near)
            if cand.size == 0:
                return None
            mismatch = np.abs(res[cand] - np.conj(res[k])).max(axis=1)
            m = int(cand[np.argmin(mismatch)])
            if mismatch.min() > 1e-9 * scale:
                return None
            used[k] = used[m] = True
            upper.append(k)
        if any(np.abs(h.direct[k].imag).max(initial=0.0) > 1e-9 * scale for k in range(3)):
            return None
        lu, ru = lam[upper], res[upper]
        powers = tuple(k for k in range(3) if np.any(h.direct[k]))
        coef = np.concatenate(
            [(-2.0 * (ru * np.conj(lu)[:, None]).real), 2.0 * ru.real, res[reals].real]
            + [h.direct[k].real.reshape(1, -1) for k in powers]
        )
        return cls(np.abs(lu) ** 2, -2.0 * lu.real, lam[reals].real, coef, powers)

    def frf(self, omega: np.ndarray) -> np.ndarray:
        """H at s = iω for ω (…, F) in rad/s, as (…, F, O·I) complex."""
        w = np.asarray(omega, dtype=float)[..., None]
        p, q = self.c.size, self.real_poles.size
        phi = np.empty((2,) + w.shape[:-1] + (self.coef.shape[0],))
        cm = self.c - w * w  # Re of s² + d·s + c
        dw = self.d * w  # Im of it
        inv = 1.0 / (cm * cm + dw * dw)
        re, im = phi[0, ..., :p], phi[1, ..., :p]
        np.multiply(cm, inv, out=re)  # 1/den = (cm − i·dw)/|den|²
        np.multiply(dw, -inv, out=im)
        np.multiply(im, -w, out=phi[0, ..., p:2 * p])  # s/den = iω/den
        np.multiply(re, w, out=phi[1, ..., p:2 * p])
        if q:
            lr = self.real_poles
            inv_r = 1.0 / (lr * lr + w * w)
            phi[0, ..., 2 * p:2 * p + q] = -lr * inv_r  # Re 1/(iω − λ)
            phi[1, ..., 2 * p:2 * p + q] = -w * inv_r
        for col, k in enumerate(self.direct_powers, start=2 * p + q):
            phi[0, ..., col] = (1.0, 0.0, -1.0)[k] * w[..., 0] ** k
            phi[1, ..., col] = w[..., 0] if k == 1 else 0.0
        h = np.matmul(phi, self.coef)
        out = np.empty(h.shape[1:], dtype=complex)
        out.real, out.imag = h[0], h[1]
        return out


class SpatialPEM:
    """Pseudo responses of a pole–residue model to a road's pseudo-excitations on a spatial grid.

    Parameters
    ----------
    h : PoleResidue with I inputs (4 ordered [LF, RF, LR, RR], or 1).
    n_cycles_per_m : (N,) spatial frequencies, cycles/m.
    x : (N, I, J) pseudo-excitations (road.pseudo_excitations), m/√(cycles/m).
    """

    def __init__(self, h: PoleResidue, n_cycles_per_m: np.ndarray, x: np.ndarray):
        self.h = h
        self.n = np.asarray(n_cycles_per_m, dtype=float)
        self.x = np.ascontiguousarray(x, dtype=complex)
        n_out, n_in = h.residues.shape[1:]
        self.shape = (n_out, n_in)
        # H(n) = g(n)·R is one (N × r')·(r' × O·I) matrix product per state (BLAS-3), the
        # non-zero polynomial terms D_k riding along as extra rows multiplied by s^k; the
        # pseudo responses are then ỹ(n) = H(n)·X(n), a small (O × I)·(I × J) product per n.
        self.direct_powers = tuple(k for k in range(3) if np.any(h.direct[k]))
        rows = [h.residues.reshape(h.poles.size, -1)]
        rows += [h.direct[k].reshape(1, -1) for k in self.direct_powers]
        self.r = np.ascontiguousarray(np.concatenate(rows, axis=0), dtype=complex)
        self.two_pi_n = 2.0 * np.pi * self.n
        self._slowest = float(np.min(np.abs(h.poles.real))) if h.poles.size else np.inf
        self.real_form = RealForm.from_pole_residue(h)

    def _psd(self, g: np.ndarray) -> np.ndarray:
        """Mode columns g (…, N, r') → (…, O, N) spatial PSD Σ_j |ỹ_j|², ỹ = (g·R)·X."""
        return self._psd_from_h(np.matmul(g, self.r))

    def _psd_from_h(self, h: np.ndarray) -> np.ndarray:
        """FRFs (…, N, O·I) → (…, O, N) spatial PSD Σ_j |(H·X)_j|²."""
        y = np.matmul(h.reshape(h.shape[:-1] + self.shape), self.x)  # (…, N, O, J)
        return np.moveaxis((y.real**2 + y.imag**2).sum(axis=-1), -1, -2)

    def _columns(self, g, powers):
        """Mode columns g (…, N, r) followed by the polynomial columns s^k of the kept terms."""
        if not self.direct_powers:
            return g
        return np.concatenate([g] + [powers[k][..., None] for k in self.direct_powers], axis=-1)

    def stationary(self, v_mps) -> np.ndarray:
        """Quasi-stationary spatial PSD at speed(s) v: scalar → (O, N); (T,) → (T, O, N)."""
        v = np.asarray(v_mps, dtype=float)
        if self.real_form is not None:
            return self._psd_from_h(self.real_form.frf(np.multiply.outer(v, self.two_pi_n)))
        s = 1j * np.multiply.outer(v, self.two_pi_n)  # (…, N)
        g = self._columns(1.0 / (s[..., None] - self.h.poles), (np.ones_like(s), s, s * s))
        return self._psd(g)

    # --- evolutionary form -------------------------------------------------------------
    def equilibrium(self, v_mps: float = 0.0) -> np.ndarray:
        """Mode states (N, r) in steady state at speed v on the road at s = 0 (static if v = 0)."""
        s = 1j * v_mps * self.two_pi_n
        return 1.0 / (s[:, None] - self.h.poles[None, :])

    def advance(self, z: np.ndarray, s0_m: float, s1_m: float, h_s: float) -> np.ndarray:
        """Exact step of g' = λg + e^{i2πn s(t)} over h_s with s linear from s0_m to s1_m.

        ∫₀ʰ e^{λ(h−τ)} w0 e^{iωτ} dτ = w0 (e^{iωh} − e^{λh}) / (iω − λ). |iω − λ| ≥ |Re λ|, so
        the quotient loses at most ε/(|Re λ|h) digits; below 1e-6 the φ₁ form is used instead.
        """
        e_lam = np.exp(self.h.poles * h_s)
        iw = 1j * self.two_pi_n * ((s1_m - s0_m) / h_s)
        w0 = np.exp(1j * self.two_pi_n * s0_m)
        if self._slowest * h_s > 1e-6:
            e_iw = np.exp(iw * h_s)
            forced = (e_iw[:, None] - e_lam) / (iw[:, None] - self.h.poles)
        else:
            x = (iw[:, None] - self.h.poles) * h_s
            small = np.abs(x) < 1e-8
            phi1 = np.where(small, 1.0 + x / 2, np.expm1(x) / np.where(small, 1.0, x))
            forced = h_s * e_lam * phi1
        return e_lam * z + w0[:, None] * forced

    def evolutionary_psd(self, z, s_m, v_mps, a_mps2) -> np.ndarray:
        """(O, N) PSD from mode states z (N, r) at distance s_m, speed v and acceleration a.

        The polynomial terms act on u = X·w, u' = iΩv·u and u'' = (iΩa + (iΩv)²)·u, Ω = 2πn.
        """
        w = np.exp(1j * self.two_pi_n * s_m)
        iwn = 1j * self.two_pi_n * v_mps  # d/dt of the phase
        return self._psd(self._columns(z, (w, iwn * w, (iwn * iwn + 1j * self.two_pi_n * a_mps2) * w)))


def substeps(t0, t1, v0, v1, max_step_s, a0=None, a1=None):
    """Sub-step boundaries (times, distances from t0, speeds) between two states.

    Speed is linear between the states, or the cubic Hermite matching both accelerations when
    a0 and a1 are given (unless that cubic would dip below zero). Distances integrate the speed
    exactly (Simpson's rule is exact for cubics).
    """
    m = max(1, int(np.ceil((t1 - t0) / max_step_s - 1e-9)))
    frac = np.linspace(0.0, 1.0, 2 * m + 1)  # boundaries and midpoints
    dt = t1 - t0
    v = v0 + (v1 - v0) * frac
    if a0 is not None and a1 is not None:
        h00, h10 = 2 * frac**3 - 3 * frac**2 + 1, frac**3 - 2 * frac**2 + frac
        h01, h11 = -2 * frac**3 + 3 * frac**2, frac**3 - frac**2
        cubic = h00 * v0 + h10 * dt * a0 + h01 * v1 + h11 * dt * a1
        if np.all(cubic >= 0):
            v = cubic
    ds = (v[:-2:2] + 4 * v[1:-1:2] + v[2::2]) * (dt / m) / 6.0
    return t0 + dt * frac[::2], np.concatenate([[0.0], np.cumsum(ds)]), v[::2]


def advance_between(engine, z, t0, t1, s0, v0, v1, max_substep_s, a0=None, a1=None):
    """Advance mode states from one state to the next through sub-steps of ≤ max_substep_s.

    Returns the new states and the distance travelled, m.
    """
    tt, ss, _ = substeps(t0, t1, v0, v1, max_substep_s, a0, a1)
    for i in range(tt.size - 1):
        z = engine.advance(z, s0 + ss[i], s0 + ss[i + 1], tt[i + 1] - tt[i])
    return z, ss[-1]


def run_profile(engine: SpatialPEM, profile: SpeedProfile, method: str, max_substep_s: float):
    """(T, O, N) PSDs along a profile with either method (vectorised over n, and over t for QS)."""
    if method == "quasi-stationary":
        return engine.stationary(profile.v_mps)
    if method != "evolutionary":
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    t, v, a = profile.t_s, profile.v_mps, profile.acceleration_mps2
    given = profile.a_mps2
    z, s = engine.equilibrium(v[0]), 0.0
    out = np.empty((t.size,) + (engine.shape[0], engine.n.size))
    out[0] = engine.evolutionary_psd(z, s, v[0], a[0])
    for k in range(1, t.size):
        a0, a1 = (None, None) if given is None else (given[k - 1], given[k])
        z, ds = advance_between(engine, z, t[k - 1], t[k], s, v[k - 1], v[k], max_substep_s, a0, a1)
        s += ds
        out[k] = engine.evolutionary_psd(z, s, v[k], a[k])
    return out


@dataclass
class TransientPSD:
    """Transient spatial PSDs of a batch run.

    t_s (T,), v_mps (T,), n_cycles_per_m (N,); ``psd`` (T, O, N) in output² per cycles/m and
    ``sigma`` (T, O) its RMS for ``names``; ``weighted_psd`` (T, W, N) and ``a_w`` (T, W), m/s²,
    for the ``weighted_names`` (acceleration outputs with an ISO 2631-1 weighting); ``a_v``
    maps each seat location to its point vibration total value (T,), m/s².
    """

    method: str
    t_s: np.ndarray
    v_mps: np.ndarray
    n_cycles_per_m: np.ndarray
    names: tuple[str, ...]
    psd: np.ndarray
    sigma: np.ndarray
    weighted_names: tuple[str, ...]
    weighted_psd: np.ndarray
    a_w: np.ndarray
    a_v: dict


def road_inputs(road, n_cycles_per_m: np.ndarray, table) -> np.ndarray:
    """Pseudo-excitations (N, I, J) for the table's inputs: the four wheels [LF, RF, LR, RR]
    (two tracks, J = 2), or one wheel on one track (J = 1, quarter car)."""
    n_in = len(table.inputs)
    if n_in == 4:
        return road.pseudo_excitations(n_cycles_per_m, table.wheelbase_m, table.track_m)
    if n_in == 1:
        return np.sqrt(road.psd(n_cycles_per_m))[:, None, None].astype(complex)
    raise ValueError(f"a table needs 4 road inputs [LF, RF, LR, RR] or 1, got {n_in}")


def trapezoid_weights(n_cycles_per_m: np.ndarray) -> np.ndarray:
    """Weights q with ∫ G dn ≈ G·q (the trapezoidal rule on the grid), cycles/m."""
    dn = np.diff(np.asarray(n_cycles_per_m, dtype=float))
    q = np.zeros(dn.size + 1)
    q[:-1] += dn / 2
    q[1:] += dn / 2
    return q


def rms(psd: np.ndarray, n_cycles_per_m: np.ndarray) -> np.ndarray:
    """√∫ G(n) dn over the last axis (trapezoidal rule on the given grid)."""
    return np.sqrt(psd @ trapezoid_weights(n_cycles_per_m))


def spatial_grid(road, size: int = 256) -> np.ndarray:
    """Log-spaced spatial frequencies over the road band, cycles/m."""
    if size < 8:
        raise ValueError(f"grid size must be >= 8, got {size}")
    return np.geomspace(road.n_min, road.n_max, size)


def transient_psd(
    table,
    road,
    profile: SpeedProfile,
    n_cycles_per_m: np.ndarray | None = None,
    method: str = "quasi-stationary",
    outputs=None,
    max_substep_s: float = 0.01,
) -> TransientPSD:
    """Transient spatial PSD of the table's responses along a speed profile.

    Parameters
    ----------
    table : pole–residue FRF table (solver.table), inputs [LF, RF, LR, RR].
    road : solver.road.Road (class, band, coherence).
    profile : speed history; speeds ≥ 0, times strictly increasing (checked).
    n_cycles_per_m : spatial grid (default 256 log-spaced points over the road band).
    method : "quasi-stationary" or "evolutionary".
    outputs : names of table outputs (default all).
    max_substep_s : largest evolutionary sub-step, s.
    """
    from .weighting import weighting

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    n = spatial_grid(road) if n_cycles_per_m is None else np.asarray(n_cycles_per_m, float)
    x = road_inputs(road, n, table)
    v_max = valid_speed_mps(table, road, method)
    if profile.v_mps.max() > v_max:
        raise ValueError(f"speed {profile.v_mps.max():.2f} m/s exceeds {v_max:.2f} m/s, where "
                         f"f = v·n_max leaves the table's frequency grid")
    h = table_response(table, outputs)
    meta = {o["name"]: o for o in table.outputs}
    psd = run_profile(SpatialPEM(h, n, x), profile, method, max_substep_s)
    wnames = tuple(k for k in h.names if _weighting_name(meta[k]))
    if wnames:
        hw = apply_weightings(h.select([h.names.index(k) for k in wnames]),
                              [weighting(_weighting_name(meta[k])) for k in wnames])
        wpsd = run_profile(SpatialPEM(hw, n, x), profile, method, max_substep_s)
    else:
        wpsd = np.zeros((profile.t_s.size, 0, n.size))
    a_w = rms(wpsd, n)
    return TransientPSD(
        method, profile.t_s, profile.v_mps, n, h.names, psd, rms(psd, n), wnames, wpsd, a_w,
        seat_totals(a_w, [meta[k] for k in wnames]),
    )


def _weighting_name(meta: dict) -> str | None:
    """An output's ISO weighting when it is an acceleration that carries one."""
    return meta.get("weighting") if meta.get("quantity") == "acceleration" else None


def seat_groups(metas) -> dict:
    """Seat location → (output indices, multiplying factors k) of its x/y/z outputs."""
    groups: dict[str, list[int]] = {}
    for i, m in enumerate(metas):
        if m.get("axis") in ("x", "y", "z") and "seat" in str(m.get("location", "")):
            groups.setdefault(m["location"], []).append(i)
    return {
        loc: (np.array(idx), np.array([float(metas[i].get("factor", 1.0)) for i in idx]))
        for loc, idx in groups.items()
    }


def seat_totals(a_w: np.ndarray, metas, groups=None) -> dict:
    """Point vibration total value per seat, √Σ k²·a_w² over its axes (last axis of a_w = outputs)."""
    groups = seat_groups(metas) if groups is None else groups
    return {loc: np.sqrt(((k * a_w[..., idx]) ** 2).sum(axis=-1)) for loc, (idx, k) in groups.items()}
