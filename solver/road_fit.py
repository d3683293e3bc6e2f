"""Measured roads: a two-track longitudinal profile -> its ISO 8608 road model, with uncertainty.

Input: the left and right wheel-track elevations along the road on a uniform grid (CSV with
columns x, z_left, z_right in m; or an OpenCRG .crg file, read by ``read_crg``). Output: a
``RoadFit`` holding G_d(n0), the waviness w, the ISO 8608 class and a fitted track coherence,
each with its uncertainty, and the ``solver.road.Road`` they define (written as ``road.toml``
by ``RoadFit.to_toml``, read back by ``load_road``).

Method
------
* Spectra: Welch's method (Hann window, 50 % overlap, linear detrend per segment) on each
  track's slope (first difference, which pre-whitens an n^-2 spectrum so that the window's
  leakage does not bias the short waves), the difference filter divided out again;
  one-sided, so G_d(n) is in m³ (m² per cycle/m); the cross-spectrum likewise. The real
  normalised cross-spectral density ρ̂(n) = Re Ĝ_LR / √(Ĝ_LL Ĝ_RR) estimates the coherence
  model's ρ(n) (``solver.road`` convention).
* Band the profile supports: from 4 cycles per segment (window and detrending bias the lowest
  bins) to a quarter of the sampling rate 1/dx (profilometers low-pass near Nyquist), within
  the ISO band 0.011-2.83 cycles/m unless told otherwise.
* Level and waviness: the Welch bins averaged into log-spaced bands (``bands_per_decade``),
  then a least-squares line ln Ḡ = ln G_d(n0) − w ln(n/n0) over both tracks' mean. The
  standard errors come from the residual scatter about the line (so they include what the
  correlation between the two tracks and between neighbouring bins does), with Student-t
  quantiles for the interval.
* Coherence: the Ammon/Bormann form ρ = (1 + (Ω·B/ω_p)^w)^(−p) (a = 1) fitted to ρ̂ of the
  same log-spaced bands by least squares (``scipy.optimize.least_squares``), standard errors from the Jacobian
  and the residual variance.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.optimize
import scipy.signal
import scipy.stats

from .road import ISO8608_GD_N0, N0_CYCLES_PER_M, AmmonBormann, Independent, Isotropic, Road
from .road_id import class_of

__all__ = [
    "ProfileError",
    "RoadFit",
    "TwoTrackProfile",
    "fit_profile",
    "load_road",
    "read_crg",
    "read_csv",
    "read_profile",
]

ROAD_FILE_FORMAT = "ride-comfort-road"
ROAD_FILE_VERSION = 1


class ProfileError(ValueError):
    """A profile or road file cannot be used; the message names what is wrong."""


# --------------------------------------------------------------------------- profiles


@dataclass(frozen=True)
class TwoTrackProfile:
    """Left and right track elevations z_m (2, N), m, at x_m = x0 + k·dx_m (m, uniform)."""

    x_m: np.ndarray
    z_m: np.ndarray
    source: str = ""
    track_m: float | None = None  # distance between the two tracks, m, when the file says

    def __post_init__(self) -> None:
        x = np.asarray(self.x_m, dtype=float)
        z = np.asarray(self.z_m, dtype=float)
        if x.ndim != 1 or z.shape != (2, x.size):
            raise ProfileError(f"a profile needs x (N,) and z (2, N), got {x.shape} and {z.shape}")
        if x.size < 64:
            raise ProfileError(f"a profile needs at least 64 points, got {x.size}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
            raise ProfileError("profile values must be finite (no NaN or inf)")
        dx = np.diff(x)
        if not np.all(dx > 0):
            raise ProfileError("profile x must be strictly increasing")
        if np.ptp(dx) > 1e-6 * max(dx.mean(), 1e-12) + 1e-9:
            raise ProfileError(f"profile x must be uniformly spaced (steps {dx.min():.6g} to "
                               f"{dx.max():.6g} m); resample it first")
        object.__setattr__(self, "x_m", x)
        object.__setattr__(self, "z_m", z)

    @property
    def dx_m(self) -> float:
        """Sample spacing, m."""
        return float((self.x_m[-1] - self.x_m[0]) / (self.x_m.size - 1))

    @property
    def length_m(self) -> float:
        """Profile length N·dx, m."""
        return self.dx_m * self.x_m.size


def read_csv(path: str | Path) -> TwoTrackProfile:
    """Profile from a CSV with a header naming x, z_left, z_right (m); '#' lines are comments."""
    p = Path(path)
    try:
        lines = [ln for ln in p.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    except OSError as exc:
        raise ProfileError(f"{p}: cannot read ({exc})") from exc
    if not lines:
        raise ProfileError(f"{p}: empty profile")
    head = [h.strip().lower() for h in lines[0].split(",")]
    need = ("x", "z_left", "z_right")
    if any(h not in head for h in need):
        raise ProfileError(f"{p}: the header must name columns {list(need)}, got {head}")
    cols = [head.index(h) for h in need]
    try:
        data = np.array([[float(r.split(",")[c]) for c in cols] for r in lines[1:]])
    except (ValueError, IndexError) as exc:
        raise ProfileError(f"{p}: a row is not numeric or lacks a column ({exc})") from exc
    if data.ndim != 2 or data.shape[0] == 0:
        raise ProfileError(f"{p}: no data rows")
    return TwoTrackProfile(data[:, 0], data[:, 1:].T, str(p))


# --------------------------------------------------------------------------- OpenCRG


def _crg_header(raw: bytes, path: Path):
    """Split an OpenCRG file into its header blocks and the data bytes after the separator.

    The header is text: blocks opened by a line ``$NAME`` and closed by a line ``$``; lines
    starting with ``*`` are comments, ``!`` starts a trailing comment. A line of at least four
    ``$`` ends the header; the data follow it.
    """
    blocks: dict[str, list[str]] = {}
    pos, current = 0, None
    while True:
        end = raw.find(b"\n", pos)
        if end < 0:
            raise ProfileError(f"{path}: no '$$$$' separator between the header and the data")
        line = raw[pos:end].decode("latin-1").rstrip("\r")
        pos = end + 1
        s = line.strip()
        if len(s) >= 4 and set(s) == {"$"}:
            return blocks, raw[pos:]
        if s.startswith("$"):
            name = s[1:].split("!")[0].split()[0].upper() if len(s) > 1 else ""
            current = name or None
            if current:
                blocks.setdefault(current, [])
            continue
        if current and not s.startswith("*"):
            body = s.split("!", 1)[0].strip()
            if body:
                blocks[current].append(body)


def _crg_values(blocks) -> dict[str, float]:
    out = {}
    for line in blocks.get("ROAD_CRG", []):
        if "=" in line:
            k, v = line.split("=", 1)
            try:
                out[k.strip().upper()] = float(v.strip().replace("D", "E").replace("d", "e"))
            except ValueError:
                continue
    return out


def _crg_data(data: bytes, fmt: str, nc: int, path: Path) -> np.ndarray:
    """Records (nu, nc) of the data section in one of the four OpenCRG encodings.

    LRFI / LDFI: text, values in fixed fields of 10 / 20 characters, 8 / 4 per line, each
    record starting on a new line; fields of '*' are missing values (NaN); Fortran 'D'
    exponents are accepted. KRBI / KDBI: big-endian float32 / float64 values, records packed
    one after the other, the file padded with NaN to a multiple of 80 bytes.
    """
    if fmt in ("KRBI", "KDBI"):
        dtype = np.dtype(">f4" if fmt == "KRBI" else ">f8")
        count = len(data) // dtype.itemsize
        vals = np.frombuffer(data[: count * dtype.itemsize], dtype=dtype).astype(float)
        nu = vals.size // nc
        rec = vals[: nu * nc].reshape(nu, nc)
        while nu and np.all(np.isnan(rec[nu - 1])):  # padding
            nu -= 1
        return rec[:nu]
    if fmt not in ("LRFI", "LDFI"):
        raise ProfileError(f"{path}: data format {fmt!r} is not an OpenCRG format "
                           "(KRBI, KDBI, LRFI, LDFI)")
    width = 10 if fmt == "LRFI" else 20
    per_line = 80 // width
    lines_per_rec = -(-nc // per_line)
    lines = [ln.rstrip("\r") for ln in data.decode("latin-1").split("\n")]
    while lines and not lines[-1].strip():
        lines.pop()
    if len(lines) % lines_per_rec:
        raise ProfileError(f"{path}: the data has {len(lines)} lines, not a multiple of "
                           f"{lines_per_rec} per record (truncated?)")
    out = np.empty((len(lines) // lines_per_rec, nc))
    for r in range(out.shape[0]):
        fields = []
        for ln in lines[r * lines_per_rec:(r + 1) * lines_per_rec]:
            fields += [ln[k:k + width] for k in range(0, per_line * width, width)]
        for c in range(nc):
            f = fields[c].strip() if c < len(fields) else ""
            try:
                out[r, c] = math.nan if (not f or "*" in f) else float(
                    f.replace("D", "E").replace("d", "e"))
            except ValueError as exc:
                raise ProfileError(f"{path}: record {r + 1}, channel {c + 1}: {f!r} is not a "
                                   "number") from exc
    return out


def read_crg(path: str | Path, track_m: float = 1.5) -> TwoTrackProfile:
    """The two wheel tracks (v = ±track_m/2 about the reference line) of an OpenCRG file.

    Reads the ``$ROAD_CRG`` keys (REFERENCE_LINE_INCREMENT, REFERENCE_LINE_START_U,
    LONG_SECTION_V_RIGHT / _LEFT / _INCREMENT) and the ``$KD_DEFINITION`` channels
    (``#:FORMAT``, ``D:name,unit``): the reference line's phi, slope and banking channels
    when present, then one channel per long section (at ``v = value`` when named so, else
    evenly spaced from V_RIGHT to V_LEFT). The track elevations are the long sections
    interpolated linearly in v, plus the reference-line elevation (slope integrated along u)
    and banking·v. The heading (phi) does not change elevations and is not used. Missing
    values (NaN) in a used long section are an error.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ProfileError(f"{p}: cannot read ({exc})") from exc
    blocks, data = _crg_header(raw, p)
    kd = blocks.get("KD_DEFINITION")
    if kd is None:
        raise ProfileError(f"{p}: no $KD_DEFINITION block (is this an OpenCRG file?)")
    fmt = next((ln[2:].strip().upper() for ln in kd if ln[:2] == "#:"), "KRBI")
    names = [ln[2:].split(",")[0].strip().lower() for ln in kd if ln[:2].upper() == "D:"]
    if not names:
        raise ProfileError(f"{p}: $KD_DEFINITION declares no data channel (D:)")
    keys = _crg_values(blocks)
    du = keys.get("REFERENCE_LINE_INCREMENT")
    u_def = next((ln for ln in kd if ln[:2].upper() == "U:"), None)
    if du is None and u_def is not None:  # U:reference line u,m,start,increment
        parts = u_def[2:].split(",")
        if len(parts) >= 4:
            du = float(parts[3])
            keys.setdefault("REFERENCE_LINE_START_U", float(parts[2]))
    if not du or du <= 0:
        raise ProfileError(f"{p}: REFERENCE_LINE_INCREMENT (m) is missing or not > 0")
    rec = _crg_data(data, fmt, len(names), p)
    ref = {k: names.index(f"reference line {k}") for k in ("phi", "slope", "banking")
           if f"reference line {k}" in names}
    sec = [i for i, n in enumerate(names) if i not in ref.values()]
    if len(sec) < 2:
        raise ProfileError(f"{p}: needs at least two long sections, has {len(sec)}")
    v = []
    for i in sec:
        n = names[i]
        if "v =" in n or "v=" in n:
            v.append(float(n.split("=")[1].split(",")[0]))
    if len(v) != len(sec):
        if "LONG_SECTION_V_RIGHT" not in keys or "LONG_SECTION_V_LEFT" not in keys:
            raise ProfileError(f"{p}: long-section positions unknown (need LONG_SECTION_V_RIGHT "
                               "and _LEFT, or channels named 'long section at v = ...')")
        v = list(np.linspace(keys["LONG_SECTION_V_RIGHT"], keys["LONG_SECTION_V_LEFT"], len(sec)))
    v = np.asarray(v)
    order = np.argsort(v)
    v, z = v[order], rec[:, np.asarray(sec)[order]]
    half = 0.5 * float(track_m)
    if not (v[0] <= -half and half <= v[-1]):
        raise ProfileError(f"{p}: the long sections span v = {v[0]:g}..{v[-1]:g} m; the wheel "
                           f"tracks at ±{half:g} m lie outside (set track_m)")
    u = keys.get("REFERENCE_LINE_START_U", 0.0) + du * np.arange(rec.shape[0])
    z_ref = np.zeros(u.size)
    if "slope" in ref:
        slope = rec[:, ref["slope"]]
        z_ref[1:] = np.cumsum(0.5 * (slope[1:] + slope[:-1]) * du)
    tracks = np.empty((2, u.size))
    for k, vt in enumerate((half, -half)):  # left is +v
        j = min(max(int(np.searchsorted(v, vt)) - 1, 0), v.size - 2)
        f = (vt - v[j]) / (v[j + 1] - v[j])
        tracks[k] = z[:, j] * (1 - f) + z[:, j + 1] * f + z_ref
        if "banking" in ref:
            tracks[k] += rec[:, ref["banking"]] * vt
    if not np.all(np.isfinite(tracks)):
        bad = int((~np.isfinite(tracks)).sum())
        raise ProfileError(f"{p}: {bad} missing (NaN) elevation(s) on the wheel tracks")
    return TwoTrackProfile(u, tracks, str(p), float(track_m))


def read_profile(path: str | Path, track_m: float = 1.5) -> TwoTrackProfile:
    """A profile from a .crg (OpenCRG) or a .csv file (by suffix)."""
    p = Path(path)
    if not p.exists():
        raise ProfileError(f"{p}: no such file")
    if p.suffix.lower() == ".crg":
        return read_crg(p, track_m)
    if p.suffix.lower() == ".csv":
        return read_csv(p)
    raise ProfileError(f"{p}: unknown profile type {p.suffix!r} (use .csv or .crg)")


# --------------------------------------------------------------------------- fit


@dataclass
class RoadFit:
    """Fitted road model of a profile, with uncertainties (see the module docstring).

    gd_n0_m3, gd_n0_interval_m3 (lo, hi) at ``level``; se_log_gd (standard error of
    ln G_d(n0)); waviness, waviness_se; iso_class; band_cycles_per_m (lo, hi) of the fit;
    coherence (AmmonBormann, a = 1), coherence_se {"omega_p", "p", "w"};
    n_cycles_per_m (F,), psd_m3 (2, F) per track, rho (F,) estimated coherence on the band's
    Welch bins; segment_m, n_segments; track_m.
    """

    gd_n0_m3: float
    gd_n0_interval_m3: tuple[float, float]
    se_log_gd: float
    waviness: float
    waviness_se: float
    iso_class: str
    level: float
    band_cycles_per_m: tuple[float, float]
    coherence: AmmonBormann | None
    coherence_se: dict
    n_cycles_per_m: np.ndarray
    psd_m3: np.ndarray
    rho: np.ndarray
    segment_m: float
    n_segments: int
    track_m: float
    source: str = ""
    sha256: str = ""
    notes: list[str] = field(default_factory=list)

    def road(self, n_min: float = 0.011, n_max: float = 2.83) -> Road:
        """The fitted road over [n_min, n_max] cycles/m (outside the fit band: extrapolated)."""
        coh = self.coherence if self.coherence is not None else Isotropic(self.waviness)
        return Road(self.gd_n0_m3, self.waviness, n_min, n_max, coh)

    def to_toml(self) -> str:
        """The ``road.toml`` text: [road] (what node, replay and analyze use) and [fit]."""
        lo, hi = self.band_cycles_per_m
        c = self.coherence
        lines = [
            f'format = "{ROAD_FILE_FORMAT}"', f"version = {ROAD_FILE_VERSION}",
            f'description = "fitted from {Path(self.source).name}"', "",
            "[road]",
            f"gd_n0_m3 = {self.gd_n0_m3:.6e}  # G_d(n0), n0 = 0.1 cycles/m",
            f"waviness = {self.waviness:.4f}",
            "n_min_cycles_per_m = 0.011  # model band; the fit band is [fit].band_cycles_per_m",
            "n_max_cycles_per_m = 2.83",
            f'iso_class = "{self.iso_class}"',
        ]
        if c is not None:
            lines += ["", "[road.coherence]", 'model = "ammon_bormann"',
                      f"omega_p = {c.omega_p:.6g}", f"p = {c.p:.6g}", f"a = {c.a:g}",
                      f"w = {c.w:.6g}"]
        else:
            lines += ["", "[road.coherence]", 'model = "isotropic"']
        lines += [
            "", "[fit]",
            f'source = "{self.source}"', f'sha256 = "{self.sha256}"',
            f"band_cycles_per_m = [{lo:.6g}, {hi:.6g}]",
            f"segment_m = {self.segment_m:.6g}", f"n_segments = {self.n_segments}",
            f"track_m = {self.track_m:.6g}",
            f"level = {self.level}",
            f"gd_n0_interval_m3 = [{self.gd_n0_interval_m3[0]:.6e}, {self.gd_n0_interval_m3[1]:.6e}]",
            f"se_log_gd_n0 = {self.se_log_gd:.6g}",
            f"waviness_se = {self.waviness_se:.6g}",
        ]
        for k, v in self.coherence_se.items():
            lines.append(f"coherence_{k}_se = {v:.6g}")
        for n in self.notes:
            lines.append(f"# note: {n}")
        return "\n".join(lines) + "\n"


def _band(profile: TwoTrackProfile, nperseg: int, band) -> tuple[float, float]:
    seg = nperseg * profile.dx_m
    lo = max(4.0 / seg, 0.011)
    hi = min(0.25 / profile.dx_m, 2.83)
    if band is not None:
        lo, hi = max(lo, float(band[0])), min(hi, float(band[1]))
    if not hi > 2.0 * lo:
        raise ProfileError(f"the profile supports no usable band: from {lo:.3g} (4 cycles per "
                           f"{seg:.3g} m segment) to {hi:.3g} cycles/m (a quarter of 1/dx); "
                           "use a longer or finer profile")
    return lo, hi


def fit_profile(profile: TwoTrackProfile, segment_m: float | None = None, band=None,
                bands_per_decade: int = 10, level: float = 0.9,
                fit_coherence: bool = True) -> RoadFit:
    """Fit G_d(n0), waviness and coherence to a two-track profile (see the module docstring).

    Parameters
    ----------
    segment_m
        Welch segment length, m (default: the largest power-of-two number of samples
        within a quarter of the profile, i.e. at least 7 half-overlapping segments).
    band
        (lo, hi) cycles/m to restrict the fit band further.
    """
    n_pts = profile.x_m.size
    if segment_m is None:
        nperseg = 1 << int(math.floor(math.log2(n_pts / 4)))
    else:
        nperseg = int(round(float(segment_m) / profile.dx_m))
        if not 16 <= nperseg <= n_pts:
            raise ProfileError(f"segment_m must hold 16..{n_pts} samples, got {segment_m} m")
    fs = 1.0 / profile.dx_m
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=nperseg // 2, detrend="linear")
    # Pre-whitening: the slope profile (first difference) has a nearly flat spectrum for
    # w ≈ 2, so the window's leakage from the strong long waves into the short ones (which
    # biases both the level and the coherence upwards) is negligible; the difference
    # filter |2 sin(π n dx)/dx|² is divided out again.
    slope = np.diff(profile.z_m, axis=-1) / profile.dx_m
    n, g = scipy.signal.welch(slope, axis=-1, **kw)
    _, cross = scipy.signal.csd(slope[0], slope[1], **kw)
    with np.errstate(divide="ignore", invalid="ignore"):  # n = 0 is outside every band
        gain = (2.0 * np.sin(np.pi * n * profile.dx_m) / profile.dx_m) ** 2
        g, cross = g / gain, cross / gain
    lo, hi = _band(profile, nperseg, band)
    inb = (n >= lo) & (n <= hi)
    n_b, g_b, cross_b = n[inb], g[:, inb], cross[inb]
    g_mean = g_b.mean(axis=0)
    notes: list[str] = []
    # log-spaced bands: mean of the Welch bins in each (empty bands skipped)
    edges = np.geomspace(lo, hi, max(3, int(round(bands_per_decade * math.log10(hi / lo)))) + 1)
    idx = np.clip(np.searchsorted(edges, n_b, side="right") - 1, 0, edges.size - 2)
    counts = np.bincount(idx, minlength=edges.size - 1)
    keep = counts > 0
    ln_g = np.log(np.bincount(idx, weights=g_mean, minlength=edges.size - 1)[keep] / counts[keep])
    ln_n = np.bincount(idx, weights=np.log(n_b / N0_CYCLES_PER_M),
                       minlength=edges.size - 1)[keep] / counts[keep]
    if ln_g.size < 4:
        raise ProfileError(f"only {ln_g.size} spectral bands in {lo:.3g}..{hi:.3g} cycles/m; "
                           "the profile is too short for a fit")
    # weighted least squares: a band mean of m Welch bins has var(ln) ∝ 1/m; the scale of
    # the variance comes from the weighted residuals
    m = counts[keep].astype(float)
    X = np.column_stack([np.ones_like(ln_n), -ln_n])
    sw = np.sqrt(m)
    u = np.log(n_b / N0_CYCLES_PER_M)
    jensen = np.zeros_like(ln_g)
    for _ in range(3):
        coef, *_ = np.linalg.lstsq(X * sw[:, None], (ln_g - jensen) * sw, rcond=None)
        # a band's mean of G over its bins exceeds G at the bins' mean ln n (convexity of
        # n^-w): ln mean(e^{-w u}) + w mean(u), recomputed with the current w
        ew = np.bincount(idx, weights=np.exp(-coef[1] * u), minlength=edges.size - 1)[keep]
        jensen = np.log(ew / counts[keep]) + coef[1] * ln_n
    resid = ln_g - jensen - X @ coef
    dof = ln_g.size - 2
    s2 = float((m * resid) @ resid) / dof  # variance of ln for a single-bin band
    cov = s2 * np.linalg.inv(X.T @ (X * m[:, None]))
    # E[ln of a band mean] lies below ln of the true mean by about half its variance,
    # b = -s2/(2m) per band (lognormal); remove what that bias does to the fitted line.
    xtwx = X.T @ (X * m[:, None])
    coef = coef - np.linalg.solve(xtwx, X.T @ (m * (-0.5 * s2 / m)))
    ln_g0 = float(coef[0])
    se_g, se_w = float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1]))
    t = float(scipy.stats.t.ppf(0.5 * (1 + level), dof))
    g0 = math.exp(ln_g0)
    coh, coh_se = None, {}
    track = profile.track_m or 1.5
    rho = (cross_b.real / np.sqrt(g_b[0] * g_b[1]))
    if fit_coherence:
        # on the log-spaced bands too, so each decade weighs the same
        def band_mean(v):
            return np.bincount(idx, weights=v, minlength=edges.size - 1)[keep] / counts[keep]

        rho_band = band_mean(cross_b.real) / np.sqrt(band_mean(g_b[0]) * band_mean(g_b[1]))
        n_band = N0_CYCLES_PER_M * np.exp(ln_n)
        coh, coh_se, note = _fit_coherence(n_band, rho_band, track)
        if note:
            notes.append(note)
    sha = hashlib.sha256(Path(profile.source).read_bytes()).hexdigest() if (
        profile.source and Path(profile.source).is_file()) else ""
    n_seg = 1 + (n_pts - nperseg) // (nperseg - nperseg // 2)
    return RoadFit(g0, (g0 * math.exp(-t * se_g), g0 * math.exp(t * se_g)), se_g,
                   float(coef[1]), se_w, class_of(g0), level, (lo, hi), coh, coh_se, n_b, g_b,
                   rho, nperseg * profile.dx_m, n_seg, track, profile.source, sha, notes)


def _fit_coherence(n, rho, track_m):
    """Ammon/Bormann (a = 1) fit to the estimated coherence; (model, se, note)."""
    omega_b = 2.0 * np.pi * n * track_m

    def model(par):
        op, p, w = np.exp(par)
        return (1.0 + (omega_b / op) ** w) ** (-p)

    start = np.log([4.318, 4.625, 1.479])  # the isotropic preset of solver.road
    try:
        res = scipy.optimize.least_squares(lambda par: model(par) - rho, start,
                                           bounds=(np.log([1e-3, 1e-3, 0.2]),
                                                   np.log([1e3, 1e3, 10.0])))
    except (ValueError, np.linalg.LinAlgError) as exc:
        return None, {}, f"coherence fit failed ({exc}); isotropic coherence used"
    if not res.success:
        return None, {}, f"coherence fit did not converge ({res.message}); isotropic used"
    m = max(rho.size - 3, 1)
    s2 = float(res.fun @ res.fun) / m
    try:
        cov = s2 * np.linalg.inv(res.jac.T @ res.jac)
        se_log = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        se_log = np.full(3, math.inf)
    op, p, w = (float(x) for x in np.exp(res.x))
    # se of a log-parameter times the parameter is its se (delta method)
    se = {"omega_p": op * se_log[0], "p": p * se_log[1], "w": w * se_log[2]}
    return AmmonBormann(op, p, 1.0, w), se, ""


# --------------------------------------------------------------------------- road files


def load_road(path: str | Path) -> Road:
    """The ``solver.road.Road`` of a ``road.toml`` file (written by ``RoadFit.to_toml``).

    [road]: gd_n0_m3 (or iso_class alone), waviness, n_min_cycles_per_m, n_max_cycles_per_m;
    [road.coherence]: model = isotropic | independent | ammon_bormann (omega_p, p, a, w).
    """
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ProfileError(f"{p}: cannot read road file ({exc})") from exc
    if doc.get("format") != ROAD_FILE_FORMAT:
        raise ProfileError(f"{p}: not a road file (format = {doc.get('format')!r}, expected "
                           f"{ROAD_FILE_FORMAT!r})")
    r = doc.get("road")
    if not isinstance(r, dict):
        raise ProfileError(f"{p}: no [road] table")
    try:
        if "gd_n0_m3" in r:
            g = float(r["gd_n0_m3"])
        else:
            g = ISO8608_GD_N0[str(r["iso_class"]).upper()]
        w = float(r.get("waviness", 2.0))
        c = r.get("coherence", {"model": "isotropic"})
        kind = c.get("model", "isotropic")
        if kind == "isotropic":
            coh = Isotropic(w)
        elif kind == "independent":
            coh = Independent()
        elif kind == "ammon_bormann":
            coh = AmmonBormann(float(c["omega_p"]), float(c["p"]), float(c.get("a", 1.0)),
                               float(c.get("w", 2.0)))
        else:
            raise ProfileError(f"{p}: [road.coherence] model {kind!r} is not isotropic, "
                               "independent or ammon_bormann")
        return Road(g, w, float(r.get("n_min_cycles_per_m", 0.011)),
                    float(r.get("n_max_cycles_per_m", 2.83)), coh)
    except KeyError as exc:
        raise ProfileError(f"{p}: missing key {exc} in [road]") from exc
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ProfileError):
            raise
        raise ProfileError(f"{p}: {exc}") from exc
