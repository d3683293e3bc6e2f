"""Modal reduction of a :class:`~solver.models.LinearModel` into a pole-residue FRF table.

Receptance ``G(s) = (K + s C + s^2 M)^-1`` is expanded over the poles of the first-order form
(state ``x = [z, z']``, ``A = [[0, I], [-M^-1 K, -M^-1 C]]``, ``A = V diag(lam) V^-1``)::

    G(s) = sum_r phi_r ell_r^T / (s - lam_r),   phi_r = V[:n, r],  ell_r^T = (V^-1)[r, n:] M^-1

which is exact for any (non-proportional) physical C as long as A is diagonalisable. With
``damping="modal"`` the real modes of ``K phi = w^2 M phi`` are used with modal damping
ratios instead (C replaced by its diagonal in modal coordinates, or by the ratios given).

The response is ``H(s) = sum_{a,b} s^(a+b) P_a G(s) Q_b + Du + s Dv`` with ``P = (Cz, Cv, Ca)``
and ``Q = (Fk, Fc)``. For the kept modes each ``s^k/(s - lam) = lam^k/(s - lam) + sum_j s^j
lam^(k-1-j)`` gives the residues ``R_r = (P(lam_r) phi_r)(ell_r^T Q(lam_r))`` and polynomial
(direct) terms; keeping all modes this reproduces the full model exactly.

Truncation (mode-displacement form): the receptance of the kept modes is used in the formula
above, so accelerations stay ``s^2 x`` of a consistent displacement and vanish at 0 Hz. The
optional residual (static) correction adds the truncated modes' static flexibility
``G_res = K^-1 - G_kept(0)`` at the displacement level: ``s^(a+b) P_a G_res Q_b`` enters D0
(displacements, tyre forces), D1 (velocities, or displacements driven through a tyre damper)
and D2 (accelerations), so every output is exact at 0 Hz and its truncation error starts at
order ``s`` above the displacement level. The single ``s^3 Ca G_res Fc`` term (acceleration
driven through a tyre damper) does not fit the quadratic direct part and is dropped.
Because the residual grows like ``w^2`` for accelerations, it helps below the first
truncated mode and hurts far above it; :func:`reduction_error` measures both.

Measured (``python -m solver.modal``, peak-normalised max error over 0.1-100 Hz): the
0.1-15 Hz band keeps every mode of both built-in models (7-DOF: 1.13-1.62 Hz body,
10.6-11.4 Hz wheel hops), error <= 1e-11 with or without residual. A 0.1-5 Hz band drops
the wheel hops, which dominate deflections and wheel loads: errors ~100 % (accelerations
4-5x the peak without residual, 25-30x with it, at 100 Hz). Truncation is only sound for
modes well above the evaluated frequencies (f = v n reaches 85 Hz at 30 m/s, 2.83 cycles/m).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

import solver
from solver.models import LinearModel, load_model
from solver.table import PoleResidueTable, modal_parameters

__all__ = ["ModalExpansion", "build_table", "expansion", "modes", "reduction_error"]


@dataclass
class ModalExpansion:
    """Receptance expansion ``G(s) = sum_r phi[:, r] ell[r, :] / (s - poles[r])``.

    Attributes
    ----------
    poles
        (r,) complex, rad/s; complex poles followed by their exact conjugates.
    phi
        (ndof, r) complex right (displacement) vectors.
    ell
        (r, ndof) complex left vectors, scaled so the expansion holds.
    mode_id
        (r,) int, the mode each pole belongs to (a conjugate pair is one mode).
    """

    poles: np.ndarray
    phi: np.ndarray
    ell: np.ndarray
    mode_id: np.ndarray


def _pairs_from_eig(lam: np.ndarray, phi: np.ndarray, ell: np.ndarray) -> ModalExpansion:
    """Keep upper-half-plane and real poles, rebuild the lower half as exact conjugates."""
    scale = np.maximum(np.abs(lam), 1e-300)
    is_real = np.abs(lam.imag) <= 1e-10 * scale
    up = np.flatnonzero(~is_real & (lam.imag > 0))
    re = np.flatnonzero(is_real)
    n_low = np.count_nonzero(~is_real & (lam.imag < 0))
    if n_low != up.size:
        raise ValueError("state matrix eigenvalues are not in conjugate pairs")
    order_up = up[np.argsort(np.abs(lam[up]))]
    order_re = re[np.argsort(np.abs(lam[re]))]
    poles, phis, ells, ids = [], [], [], []
    mode = 0
    for k in order_up:
        poles += [lam[k], np.conj(lam[k])]
        phis += [phi[:, k], np.conj(phi[:, k])]
        ells += [ell[k], np.conj(ell[k])]
        ids += [mode, mode]
        mode += 1
    for k in order_re:
        # a real eigenvalue's term phi ell^T is real: drop the arbitrary complex phase
        term_scale = phi[:, k][np.argmax(np.abs(phi[:, k]))]
        poles.append(complex(lam[k].real))
        phis.append((phi[:, k] / term_scale).real.astype(complex))
        ells.append((ell[k] * term_scale).real.astype(complex))
        ids.append(mode)
        mode += 1
    return ModalExpansion(np.array(poles), np.column_stack(phis), np.vstack(ells),
                          np.array(ids))


def expansion(model: LinearModel, damping: str = "physical",
              modal_damping_ratio: float | np.ndarray | None = None) -> ModalExpansion:
    """Receptance expansion of ``model`` (see module docstring).

    Parameters
    ----------
    damping
        ``"physical"`` (complex modes of the first-order form with the model's C) or
        ``"modal"`` (real modes with modal damping ratios).
    modal_damping_ratio
        with ``damping="modal"``, a ratio for all modes or one per mode
        (ndof,), each in [0, 1) or (1, inf); None takes ``diag(Phi^T C Phi) / (2 w)``.
    """
    M, C, K = model.dense()
    n = model.ndof
    if damping == "physical":
        if modal_damping_ratio is not None:
            raise ValueError("modal_damping_ratio is only used with damping='modal'")
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        lam, V = sla.eig(A)
        cond = np.linalg.cond(V)
        if not np.isfinite(cond) or cond > 1e12:
            raise ValueError(f"state matrix is (nearly) defective (eigenvector condition "
                             f"{cond:.3g}); use damping='modal'")
        Vinv = np.linalg.inv(V)
        return _pairs_from_eig(lam, V[:n], Vinv[:, n:] @ Minv)
    if damping != "modal":
        raise ValueError(f"damping must be 'physical' or 'modal', got {damping!r}")
    if not (np.allclose(M, M.T) and np.allclose(K, K.T)):
        raise ValueError("damping='modal' needs symmetric M and K")
    w2, Phi = sla.eigh(K, M)  # mass-normalised: Phi^T M Phi = I
    if np.any(w2 <= 0):
        raise ValueError("damping='modal' needs positive definite K (grounded model)")
    w = np.sqrt(w2)
    if modal_damping_ratio is None:
        zeta = np.diag(Phi.T @ C @ Phi) / (2 * w)
    else:
        zeta = np.broadcast_to(np.asarray(modal_damping_ratio, dtype=float), (n,)).copy()
    if np.any(~np.isfinite(zeta)) or np.any(zeta < 0) or np.any(np.isclose(zeta, 1.0)):
        raise ValueError(f"modal_damping_ratio must be >= 0 and not 1 (critical damping has a "
                         f"double pole), got {zeta}")
    root = np.sqrt((zeta * zeta - 1).astype(complex))
    lam_a = w * (-zeta + root)   # Im >= 0 for zeta < 1
    lam_b = w * (-zeta - root)
    lam = np.empty(2 * n, dtype=complex)
    lam[0::2], lam[1::2] = lam_a, lam_b
    phi = np.repeat(Phi, 2, axis=1).astype(complex)
    inv = 1.0 / (lam_a - lam_b)
    ell = np.empty((2 * n, n), dtype=complex)
    ell[0::2] = Phi.T * inv[:, None]
    ell[1::2] = -Phi.T * inv[:, None]
    return _pairs_from_eig(lam, phi, ell)


def modes(model: LinearModel, damping: str = "physical",
          modal_damping_ratio: float | np.ndarray | None = None) -> list[dict]:
    """Modes of ``model``: one dict per mode with ``natural_frequency_hz`` (|lam|/2pi) and
    ``damping_ratio`` (-Re lam/|lam|), ascending in frequency."""
    ex = expansion(model, damping, modal_damping_ratio)
    return _mode_list(ex, np.ones(ex.poles.size, dtype=bool))


def _mode_list(ex: ModalExpansion, keep: np.ndarray) -> list[dict]:
    out = []
    for mid in np.unique(ex.mode_id[keep]):
        k = np.flatnonzero(ex.mode_id == mid)[0]
        fn, zeta = modal_parameters(ex.poles[k:k + 1])
        out.append({"natural_frequency_hz": float(fn[0]), "damping_ratio": float(zeta[0]),
                    "real_pole": bool(ex.poles[k].imag == 0)})
    return sorted(out, key=lambda d: d["natural_frequency_hz"])


def build_table(model: LinearModel, band_hz: tuple[float, float] | None = (0.1, 15.0),
                n_modes: int | None = None, residual: bool = True, damping: str = "physical",
                modal_damping_ratio: float | np.ndarray | None = None) -> PoleResidueTable:
    """Reduced pole-residue FRF table of ``model`` (see module docstring for the method).

    Parameters
    ----------
    band_hz
        keep the modes whose undamped natural frequency |lam|/2pi (Hz) lies in
        ``[lo, hi]``; None keeps all (unless ``n_modes``).
    n_modes
        if given, keep the ``n_modes`` lowest modes instead of a band (a complex
        conjugate pair is one mode).
    residual
        add the static correction of the truncated modes (needs nonsingular K).
    damping, modal_damping_ratio
        see :func:`expansion`.
    """
    ex = expansion(model, damping, modal_damping_ratio)
    fn, _ = modal_parameters(ex.poles)
    n_total = int(ex.mode_id.max()) + 1 if ex.mode_id.size else 0
    if n_modes is not None:
        if not isinstance(n_modes, (int, np.integer)) or not 1 <= n_modes <= n_total:
            raise ValueError(f"n_modes must be an integer in [1, {n_total}], got {n_modes!r}")
        mode_f = np.array([fn[ex.mode_id == m][0] for m in range(n_total)])
        kept_ids = np.argsort(mode_f, kind="stable")[:n_modes]
        keep = np.isin(ex.mode_id, kept_ids)
        band_used = None
    elif band_hz is not None:
        lo, hi = (float(x) for x in band_hz)
        if not (0 <= lo < hi and np.isfinite(hi)):
            raise ValueError(f"band_hz must be (lo, hi) with 0 <= lo < hi, got {band_hz!r}")
        keep = (fn >= lo) & (fn <= hi)
        band_used = (lo, hi)
    else:
        keep = np.ones(ex.poles.size, dtype=bool)
        band_used = None
    if not np.any(keep):
        raise ValueError(f"no mode in band_hz={band_hz}; natural frequencies (Hz) are "
                         f"{sorted(set(np.round(fn, 4)))}")

    K = model.dense()[2]
    Fk, Fc = model.input_matrices()
    out = model.output_matrices()
    P = (out.Cz, out.Cv, out.Ca)
    Q = (Fk, Fc)
    lam = ex.poles[keep]
    Lo = [p @ ex.phi[:, keep] for p in P]        # (O, r) each
    Li = [ex.ell[keep] @ q for q in Q]           # (r, I) each
    n_out, n_in = out.Cz.shape[0], Fk.shape[1]
    R = np.zeros((lam.size, n_out, n_in), dtype=complex)
    D = np.zeros((3, n_out, n_in), dtype=complex)
    D[0] += out.Du
    D[1] += out.Dv
    mag = np.abs(D).max(initial=0.0)  # size of the summed terms, for the round-off check below
    for a in range(3):
        for b in range(2):
            k = a + b
            R += (lam ** k)[:, None, None] * np.einsum("or,ri->roi", Lo[a], Li[b])
            for j in range(min(k, 3)):
                # s^k/(s - lam) = lam^k/(s - lam) + sum_{j<k} s^j lam^(k-1-j)
                term = np.einsum("or,r,ri->oi", Lo[a], lam ** (k - 1 - j), Li[b])
                D[j] += term
                mag = max(mag, np.abs(np.einsum("or,r,ri->oi", np.abs(Lo[a]),
                                                np.abs(lam) ** (k - 1 - j), np.abs(Li[b]))).max())
    if residual:
        if np.linalg.cond(K) > 1e14:
            raise ValueError("residual=True needs a nonsingular K (tyres grounded); "
                             "use residual=False")
        # G_res = K^-1 - G_kept(0), G_kept(0) = -sum phi ell^T / lam
        G_kept0 = -(ex.phi[:, keep] / lam) @ ex.ell[keep]
        G_res = np.linalg.inv(K) - G_kept0
        for a in range(3):
            for b in range(2):
                if a + b <= 2:
                    D[a + b] += P[a] @ G_res @ Q[b]
                    mag = max(mag, np.abs(P[a] @ G_res @ Q[b]).max(initial=0.0))
    peak = max(np.abs(D).max(), 1e-12 * mag, 1e-300)
    # imaginary parts cancel between conjugate pairs; large ones would mean a pairing bug
    if np.abs(D.imag).max() > 1e-6 * peak:
        raise RuntimeError("direct terms are not real: conjugate pairing failed")
    provenance = {
        "source": "solver.modal.build_table",
        "model_name": model.name,
        "source_model_sha256": model.hash(),
        "parameters": model.params,
        "method": {"damping": damping, "residual": bool(residual),
                   "band_hz": list(band_used) if band_used else None, "n_modes": n_modes,
                   "modal_damping_ratio": None if modal_damping_ratio is None
                   else np.asarray(modal_damping_ratio, dtype=float).tolist()},
        "modes_total": n_total,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "software_version": solver.__version__,
    }
    return PoleResidueTable(model.input_names, model.input_positions_m,
                            [r.metadata() for r in model.responses], provenance,
                            poles=lam, residues=R, direct=D.real, band_hz=band_used,
                            modes=_mode_list(ex, keep))


def reduction_error(model: LinearModel, table: PoleResidueTable,
                    f_hz: np.ndarray | None = None) -> dict[str, float]:
    """Per-output error of ``table`` against ``model.direct_frf``, peak-normalised:
    ``max_{f, input} |H_table - H_direct| / max_{f, input} |H_direct|``.

    ``f_hz`` defaults to 400 log-spaced points over 0.1-100 Hz. Outputs are matched by name.
    """
    f = np.geomspace(0.1, 100.0, 400) if f_hz is None else np.asarray(f_hz, dtype=float)
    ref = model.select(table.output_names).direct_frf(f)
    err = np.abs(table.frf(f) - ref).max(axis=(0, 2))
    peak = np.maximum(np.abs(ref).max(axis=(0, 2)), 1e-300)
    return dict(zip(table.output_names, (err / peak).tolist()))


def _main() -> None:  # pragma: no cover - measurement script
    """Print the 0.1-15 Hz (and 0.1-5 Hz) reduction errors for the built-in models."""
    for name in ("quarter_car", "full_car_7dof"):
        model = load_model(name)
        for band in ((0.1, 15.0), (0.1, 5.0)):
            for res in (False, True):
                t = build_table(model, band_hz=band, residual=res)
                e = reduction_error(model, t)
                print(f"{name} band {band} Hz residual={res} modes kept {len(t.modes)}"
                      f"/{t.provenance['modes_total']}:")
                for k, v in e.items():
                    print(f"    {k:34s} {v:9.2e}")


if __name__ == "__main__":  # pragma: no cover
    _main()
