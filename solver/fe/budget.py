"""Predicted peak memory of an FE build, per stage, from the number of DOFs.

Fitted to the measured per-stage peaks of the whole process (``ride-comfort bench --only
build``, the generated shell/beam vehicle, consistent mass, modes to 30 Hz; see
docs/PERFORMANCE.md): ``base + a · n · (n / n_ref)^q`` bytes for n free DOFs. They guard
against starting a build that cannot fit (it would swap the machine for an hour); they are
not exact: a mesh of solids fills in more per DOF than shells do, and more modes below the
cut-off make the Lanczos basis larger, hence :data:`MARGIN`.
"""

from __future__ import annotations

__all__ = ["COEFFICIENTS", "MARGIN", "predict_bytes"]

#: stage -> (base bytes, a bytes per DOF, q fill exponent) at n_ref = 449k DOF, fitted to the
#: peaks measured at 51k, 314k and 449k DOF (335/556/779 MB assembling, 246/1050/1502 MB
#: factoring, 326/1708/2234 MB in Lanczos).
COEFFICIENTS = {
    "assemble": (250e6, 1.2e3, 0.0),
    "factor": (250e6, 2.9e3, 0.1),
    "lanczos": (300e6, 4.5e3, 0.05),
}
_N_REF = 449e3

#: Factor applied to the fitted figure before comparing with the memory available.
MARGIN = 1.2


def predict_bytes(n_dof: int, fmax_hz: float = 30.0) -> dict[str, float]:
    """Predicted peak resident memory (bytes) of the process in each stage for ``n_dof``
    DOFs (``MARGIN`` included). The Lanczos basis grows with the number of modes below
    ``fmax_hz`` (fitted at 30 Hz; scaled linearly above)."""
    n = float(max(n_dof, 1))
    out = {k: MARGIN * (base + a * n * (n / _N_REF) ** q)
           for k, (base, a, q) in COEFFICIENTS.items()}
    out["lanczos"] *= max(1.0, fmax_hz / 30.0)
    return out
