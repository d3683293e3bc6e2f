"""ISO 2631-1 comfort metrics: weighted RMS, point vibration total value, comfort reactions,
dose values (VDV, MSDV) and running RMS / MTVV.

Frequency-domain inputs are one-sided PSDs; time-domain inputs are already-weighted
acceleration histories (see :meth:`solver.weighting.Weighting.filter_time_history`).
Integrals over sampled data use the trapezoidal rule on the caller's grid.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping

import numpy as np
import scipy.signal

from solver.weighting import Weighting, _check_positive, weighting

__all__ = [
    "COMFORT_BANDS",
    "comfort_label",
    "comfort_reaction",
    "msdv",
    "msdv_from_sigma",
    "mtvv",
    "point_vibration_total_value",
    "running_rms",
    "vdv",
    "vdv_from_sigma",
    "weighted_rms",
    "weighted_rms_spatial",
]


# --------------------------------------------------------------------- validation helpers
def _axis_grid(x, name: str, *, nonneg: bool = True) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 points, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    if nonneg and arr[0] < 0.0:
        raise ValueError(f"{name} must be >= 0, got min {arr.min()!r}")
    if np.any(np.diff(arr) <= 0.0):
        raise ValueError(f"{name} must be strictly increasing")
    return arr


def _samples(y, name: str, n: int, grid_name: str, *, nonneg: bool = False) -> np.ndarray:
    arr = np.asarray(y, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ValueError(
            f"{name} must have last axis of length len({grid_name}) = {n}, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    if nonneg and np.any(arr < 0.0):
        raise ValueError(f"{name} must be >= 0 (a PSD or RMS), got min {arr.min()!r}")
    return arr


def _as_weighting(w) -> Weighting | None:
    if w is None:
        return None
    if isinstance(w, Weighting):
        return w
    if isinstance(w, str):
        return weighting(w)
    raise ValueError(f"w must be a Weighting, a weighting name or None, got {w!r}")


# --------------------------------------------------------------------- weighted RMS
def weighted_rms(f_hz, psd, w) -> np.ndarray:
    """Frequency-weighted RMS a_w = sqrt(int |W(f)|^2 G(f) df) (m/s^2, or rad/s^2).

    Trapezoidal rule on the given grid, so the grid must resolve both G and |W|^2.

    Parameters
    ----------
    f_hz : (N,) array_like
        Strictly increasing frequencies >= 0, Hz.
    psd : (..., N) array_like
        One-sided temporal acceleration PSD on that grid, (m/s^2)^2/Hz.
    w : Weighting, str or None
        A :class:`Weighting`, its name ("Wk", ...) or None for the unweighted RMS.

    Returns
    -------
    ndarray
        a_w, shape ``psd.shape[:-1]``.
    """
    f = _axis_grid(f_hz, "f_hz")
    g = _samples(psd, "psd", f.size, "f_hz", nonneg=True)
    wt = _as_weighting(w)
    w2 = 1.0 if wt is None else np.abs(wt.freqresp(f)) ** 2
    return np.sqrt(np.trapezoid(w2 * g, f, axis=-1))


def weighted_rms_spatial(n, psd_n, speed_mps, w) -> np.ndarray:
    """Weighted RMS from a spatial acceleration PSD at speed v: sqrt(int |W(v n)|^2 G(n) dn).

    With f = v n and G(f) = G(n)/v the variance integral over f equals this one over n. At
    v = 0 the weighting is evaluated at f = 0.

    Parameters
    ----------
    n : (N,) array_like
        Strictly increasing spatial frequencies >= 0, cycles/m.
    psd_n : (..., N) array_like
        One-sided spatial PSD of the acceleration, (m/s^2)^2/(cycles/m).
    speed_mps : float or array_like
        v >= 0, m/s: a scalar or an array broadcastable against ``psd_n.shape[:-1]`` (e.g.
        v(t) for a G(n, t) history).
    w : Weighting, str or None
        A :class:`Weighting`, its name or None for the unweighted RMS.

    Returns
    -------
    ndarray
        a_w, m/s^2, of the broadcast leading shape.
    """
    nn = _axis_grid(n, "n")
    g = _samples(psd_n, "psd_n", nn.size, "n", nonneg=True)
    v = np.asarray(speed_mps, dtype=float)
    if not np.all(np.isfinite(v)) or np.any(v < 0.0):
        raise ValueError("speed_mps must be finite and >= 0 m/s (reversing is out of scope)")
    wt = _as_weighting(w)
    if wt is None:
        w2 = 1.0
    else:
        w2 = np.abs(wt.freqresp(v[..., None] * nn)) ** 2
    return np.sqrt(np.trapezoid(w2 * g, nn, axis=-1))


def point_vibration_total_value(a_w, k=None):
    """Point vibration total value a_v = sqrt(sum_j k_j^2 a_wj^2) (m/s^2).

    Parameters
    ----------
    a_w : (..., n_axes) array_like or mapping
        Weighted RMS per axis (summed over the last axis), or a mapping axis -> value.
    k : (n_axes,) array_like, mapping or None
        Multiplying factors, of the same kind as ``a_w`` (a mapping must hold every key of
        ``a_w``); None = all 1. Rotational axes need k in m/rad (see
        :func:`solver.weighting.multiplying_factor`).

    Returns
    -------
    float or ndarray
        a_v, m/s^2 (a float for a mapping or a single row).
    """
    if isinstance(a_w, Mapping):
        if k is not None and not isinstance(k, Mapping):
            raise ValueError("k must be a mapping axis -> factor when a_w is a mapping")
        missing = [ax for ax in a_w if k is not None and ax not in k]
        if missing:
            raise ValueError(f"k has no factor for axes {missing}")
        keys = list(a_w)
        vals = np.array([float(a_w[ax]) for ax in keys])
        ks = np.array([1.0 if k is None else float(k[ax]) for ax in keys])
    else:
        vals = np.asarray(a_w, dtype=float)
        if vals.ndim == 0:
            raise ValueError("a_w must have a last axis over the measurement axes")
        ks = np.ones(vals.shape[-1]) if k is None else np.asarray(k, dtype=float)
        if ks.shape != (vals.shape[-1],):
            raise ValueError(
                f"k must have shape ({vals.shape[-1]},) to match a_w's last axis, got {ks.shape}"
            )
    if not np.all(np.isfinite(vals)) or np.any(vals < 0.0):
        raise ValueError("a_w must be finite and >= 0")
    if not np.all(np.isfinite(ks)) or np.any(ks < 0.0):
        raise ValueError("k must be finite and >= 0")
    out = np.sqrt(np.sum((ks * vals) ** 2, axis=-1))
    return float(out) if np.ndim(out) == 0 else out


# --------------------------------------------------------------------- comfort reactions
# ISO 2631-1:1997 Annex C.2.3 (public transport), overall vibration total value in m/s^2.
# Bands overlap in the standard; each is taken as [lower, upper).
COMFORT_BANDS: tuple[tuple[str, float, float], ...] = (
    ("not uncomfortable", 0.0, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, math.inf),
)


def comfort_reaction(a_v: float) -> tuple[str, ...]:
    """Likely reactions (ISO 2631-1 Annex C) to a vibration total value ``a_v`` (m/s^2).

    Annex C is informative and the bands overlap in the standard itself; this reports the
    overlap rather than choosing one label.

    Parameters
    ----------
    a_v : float
        Vibration total value, m/s^2, finite and >= 0.

    Returns
    -------
    tuple of str
        Every band containing a_v, in increasing order, each band taken as [lower, upper):
        e.g. 0.55 -> ("a little uncomfortable", "fairly uncomfortable"),
        0.63 -> ("fairly uncomfortable",).
    """
    try:
        val = float(a_v)
    except (TypeError, ValueError):
        raise ValueError(f"a_v must be a finite number >= 0 m/s^2, got {a_v!r}") from None
    if not (math.isfinite(val) and val >= 0.0):
        raise ValueError(f"a_v must be a finite number >= 0 m/s^2, got {a_v!r}")
    return tuple(label for label, lo, hi in COMFORT_BANDS if lo <= val < hi)


#: the band edges in increasing order, and the label of each interval [edge_i, edge_i+1): the
#: bands containing a value change only at an edge (the online estimator labels every state)
_EDGES = sorted({x for _, lo, hi in COMFORT_BANDS for x in (lo, hi)})
_EDGE_LABELS = [" / ".join(label for label, lo, hi in COMFORT_BANDS if lo <= e < hi)
                for e in _EDGES]


def comfort_label(a_v: float) -> str:
    """:func:`comfort_reaction` joined with " / " (e.g. "a little uncomfortable / fairly ..."),
    looked up by the interval between band edges that holds a_v."""
    val = float(a_v) if isinstance(a_v, (int, float)) else math.nan
    if not (val >= 0.0 and val < math.inf):  # not a finite number >= 0: its error message
        return " / ".join(comfort_reaction(a_v))
    return _EDGE_LABELS[bisect.bisect_right(_EDGES, val) - 1]


# --------------------------------------------------------------------- dose values
def vdv(t_s, a) -> np.ndarray:
    """Vibration dose value VDV = (int a^4 dt)^(1/4) (m/s^1.75) of a weighted history.

    Trapezoidal rule on a^4.

    Parameters
    ----------
    t_s : (T,) array_like
        Strictly increasing times, s.
    a : (..., T) array_like
        Weighted acceleration history on ``t_s``, m/s^2.
    """
    t = _axis_grid(t_s, "t_s", nonneg=False)
    x = _samples(a, "a", t.size, "t_s")
    return np.trapezoid(x**4, t, axis=-1) ** 0.25


def vdv_from_sigma(t_s, sigma_w) -> np.ndarray:
    """Expected fourth-power dose of a zero-mean Gaussian response, to the 1/4 power.

    Returns (E int a^4 dt)^(1/4) = (int 3 sigma_w(t)^4 dt)^(1/4) (m/s^1.75), using
    E a^4 = 3 sigma^4 for a Gaussian a with standard deviation sigma_w(t) (weighted RMS,
    m/s^2, e.g. from the transient PSD). This is the 1/4 power of the mean dose, not the
    mean VDV: by Jensen's inequality E[VDV] <= this value, the gap shrinking as the
    exposure gets long compared with the response correlation time.

    Parameters
    ----------
    t_s : (T,) array_like
        Strictly increasing times, s.
    sigma_w : (..., T) array_like
        Weighted RMS history >= 0, m/s^2.
    """
    t = _axis_grid(t_s, "t_s", nonneg=False)
    s = _samples(sigma_w, "sigma_w", t.size, "t_s", nonneg=True)
    return np.trapezoid(3.0 * s**4, t, axis=-1) ** 0.25


def msdv(t_s, a) -> np.ndarray:
    """Motion sickness dose value MSDV = (int a^2 dt)^(1/2) (m/s^1.5).

    ``a`` must be Wf-weighted vertical acceleration (ISO 2631-1 Annex D); (..., T) on t_s.
    """
    t = _axis_grid(t_s, "t_s", nonneg=False)
    x = _samples(a, "a", t.size, "t_s")
    return np.sqrt(np.trapezoid(x**2, t, axis=-1))


def msdv_from_sigma(t_s, sigma_w) -> np.ndarray:
    """Expected-square MSDV of a zero-mean response: (int sigma_w^2 dt)^(1/2) (m/s^1.5).

    Exact for the mean square dose (E a^2 = sigma^2, any distribution); sigma_w must be the
    Wf-weighted RMS history (m/s^2) on t_s.
    """
    t = _axis_grid(t_s, "t_s", nonneg=False)
    s = _samples(sigma_w, "sigma_w", t.size, "t_s", nonneg=True)
    return np.sqrt(np.trapezoid(s**2, t, axis=-1))


# --------------------------------------------------------------------- running RMS, MTVV
def running_rms(t_s, a, tau_s: float = 1.0, method: str = "linear") -> np.ndarray:
    """Running RMS of a weighted history (ISO 2631-1 clause 6.3.1), same shape as ``a``.

    method="linear" (ISO 2631-1 eq. 2): sqrt((1/tau) int_{t-tau}^{t} a^2 dt'), from the
    trapezoidal cumulative integral of a^2, linearly interpolated at t - tau; any grid.
    method="exponential" (eq. 3, ISO 8041): sqrt((1/tau) int_{-inf}^{t} a^2 e^{(t'-t)/tau}
    dt'), the exact response of the exponential averager to a^2 varying linearly between
    samples; needs uniform sampling (relative spread of dt < 1e-6).
    Both take a = 0 before t_s[0] (the history starts at rest) and always divide by tau,
    so the first tau seconds ramp up.

    Parameters
    ----------
    t_s : (T,) array_like
        Strictly increasing times, s.
    a : (..., T) array_like
        Weighted acceleration, m/s^2.
    tau_s : float
        Integration time tau > 0, s (ISO: 1 s).
    method : {"linear", "exponential"}
        The averager, as above.
    """
    t = _axis_grid(t_s, "t_s", nonneg=False)
    x = _samples(a, "a", t.size, "t_s")
    tau = _check_positive(tau_s, "tau_s")
    a2 = x * x
    if method == "linear":
        dt = np.diff(t)
        cum = np.concatenate(
            [
                np.zeros(a2.shape[:-1] + (1,)),
                np.cumsum(0.5 * (a2[..., 1:] + a2[..., :-1]) * dt, -1),
            ],
            axis=-1,
        )
        # cumulative integral at t - tau, zero before the start (np.interp clamps left to 0)
        tl = t - tau
        idx = np.clip(np.searchsorted(t, tl, side="right") - 1, 0, t.size - 2)
        frac = np.clip((tl - t[idx]) / (t[idx + 1] - t[idx]), 0.0, 1.0)
        before = tl < t[0]
        frac = np.where(before, 0.0, frac)
        # trapezoid-consistent value inside interval idx: a^2 linear, integral quadratic
        p, q = a2[..., idx], a2[..., idx + 1]
        h = t[idx + 1] - t[idx]
        part = h * (p * frac + 0.5 * (q - p) * frac * frac)
        lower = np.where(before, 0.0, cum[..., idx] + part)
        mean_sq = (cum - lower) / tau
    elif method == "exponential":
        dt = np.diff(t)
        h = (t[-1] - t[0]) / (t.size - 1)
        if np.max(np.abs(dt - h)) > 1e-6 * h:
            raise ValueError("t_s must be uniformly sampled for method='exponential'")
        xr = h / tau
        alpha = math.exp(-xr)
        # y_k = alpha y_{k-1} + c1 a2_k + c0 a2_{k-1} (exact for a2 linear over a step)
        c0 = (1.0 - alpha * (1.0 + xr)) / xr
        c1 = (1.0 - alpha) - c0
        # start: a2 is 0 before t_s[0]; the jump to a2[0] is taken as already in the first
        # sample's "linear" segment, so y_0 = c1 a2_0 (a ramp over the step before t_s[0])
        mean_sq = scipy.signal.lfilter([c1, c0], [1.0, -alpha], a2, axis=-1)
    else:
        raise ValueError(f"method must be 'linear' or 'exponential', got {method!r}")
    return np.sqrt(np.maximum(mean_sq, 0.0))  # max: round-off below zero after a burst


def mtvv(t_s, a, tau_s: float = 1.0, method: str = "linear") -> np.ndarray:
    """Maximum transient vibration value: max over time of :func:`running_rms` (m/s^2)."""
    return np.max(running_rms(t_s, a, tau_s=tau_s, method=method), axis=-1)
