"""Predicted memory of an FE build, per stage, from the number of DOFs.

The coefficients are fits to measured peaks (``ride-comfort bench --only build``: the
generated shell/beam vehicle, consistent mass, see docs/PERFORMANCE.md): each stage's peak
resident memory above the process baseline as ``a · n^p`` bytes for n free DOFs. They are a
guard against starting a build that cannot fit (it would swap the machine for an hour),
not an exact figure: models with many solids fill in more per DOF than shells do, hence
the margin.
"""

from __future__ import annotations

__all__ = ["COEFFICIENTS", "MARGIN", "predict_bytes"]

#: stage -> (a, p): peak bytes above baseline ≈ a · n_dof^p (fitted, see module docstring).
COEFFICIENTS = {
    "assemble": (3.0e3, 1.0),
    "factor": (1.2e3, 1.1),
    "lanczos": (1.0e3, 1.0),
}

#: Factor applied to the fitted figure before comparing with the memory available.
MARGIN = 1.2


def predict_bytes(n_dof: int, fmax_hz: float = 30.0) -> dict[str, float]:
    """Predicted additional peak memory (bytes) of each stage for ``n_dof`` DOFs.

    ``fmax_hz`` is accepted for the Lanczos basis, whose size grows with the number of
    modes below the cut-off (fitted at 30 Hz; scaled linearly in fmax above that).
    """
    n = float(max(n_dof, 1))
    out = {k: MARGIN * a * n**p for k, (a, p) in COEFFICIENTS.items()}
    out["lanczos"] *= max(1.0, fmax_hz / 30.0)
    return out
