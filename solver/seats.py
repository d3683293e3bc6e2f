"""What a seat is: the one definition used by the batch PEM, the online estimator and the sinks.

A table output (its metadata dict, see `solver.table`) is a *seat output* when

- its ``location`` ends with ``"seat"`` (``driver_seat``, ``passenger_seat``); a location that
  only contains the word, such as ``driver_seat_floor`` (the floor under the feet, a separate
  ISO 2631-1 measuring point), is not a seat, and
- its ``axis`` is ``x``, ``y`` or ``z``.

A seat's point vibration total value is ``a_v = sqrt(sum_k (k_i a_w,i)^2)`` over its seat
outputs (ISO 2631-1 eq. 10), with the multiplying factor ``k_i`` from the output's ``factor``
(default 1). `seat_rows` maps each seat to the row of each axis; it is what the node and the
sinks use to lay out per-seat PSD topics.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["AXES", "is_seat", "seat_groups", "seat_rows", "seat_totals", "weighted_seat_outputs"]

#: Translational axes of a seat, in the order the node publishes them.
AXES = ("x", "y", "z")


def is_seat(meta: Mapping) -> bool:
    """True when the output described by `meta` is a seat output (see the module docstring).

    Parameters
    ----------
    meta : mapping
        Output metadata with ``location`` and ``axis``.
    """
    return str(meta.get("location", "")).endswith("seat") and meta.get("axis") in AXES


def weighted_seat_outputs(metas: Sequence[Mapping]) -> tuple[str, ...]:
    """Names of the seat outputs that are accelerations carrying an ISO 2631-1 weighting.

    This is the default output selection of the online estimator.
    """
    return tuple(
        str(m["name"]) for m in metas
        if is_seat(m) and m.get("quantity") == "acceleration" and m.get("weighting")
    )


def seat_groups(metas: Sequence[Mapping]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Seat -> (indices into `metas`, multiplying factors k) of its seat outputs.

    Parameters
    ----------
    metas : sequence of mapping
        Metadata of the evaluated outputs, in row order.
    """
    groups: dict[str, list[int]] = {}
    for i, m in enumerate(metas):
        if is_seat(m):
            groups.setdefault(str(m["location"]), []).append(i)
    return {
        loc: (np.array(idx), np.array([float(metas[i].get("factor", 1.0)) for i in idx]))
        for loc, idx in groups.items()
    }


def seat_rows(metas: Sequence[Mapping]) -> dict[str, dict[str, int]]:
    """Seat -> axis -> row (index into `metas`); the first output of an axis wins."""
    rows: dict[str, dict[str, int]] = {}
    for i, m in enumerate(metas):
        if is_seat(m):
            rows.setdefault(str(m["location"]), {}).setdefault(str(m["axis"]), i)
    return rows


def seat_totals(a_w: np.ndarray, metas: Sequence[Mapping], groups=None) -> dict[str, np.ndarray]:
    """Point vibration total value per seat, ``sqrt(sum k^2 a_w^2)`` over its axes, m/s^2.

    Parameters
    ----------
    a_w : ndarray, (..., O)
        Weighted RMS accelerations, m/s^2; the last axis follows `metas`.
    metas : sequence of mapping
        Metadata of the O outputs.
    groups : dict, optional
        A precomputed `seat_groups(metas)` (the estimator computes it once).
    """
    groups = seat_groups(metas) if groups is None else groups
    return {loc: np.sqrt(((k * a_w[..., idx]) ** 2).sum(axis=-1)) for loc, (idx, k) in groups.items()}
