"""ISO 2631-1:1997 frequency weightings as exact rational filters.

Each weighting is the product of up to four analog sections (s = i 2 pi f, omega_k = 2 pi f_k):

    band-limiting high pass  H_h = 1 / (1 + sqrt2 omega1/s + (omega1/s)^2)
    band-limiting low pass   H_l = 1 / (1 + sqrt2 s/omega2 + (s/omega2)^2)
    a-v transition           H_t = (1 + s/omega3) / (1 + s/(Q4 omega4) + (s/omega4)^2)
    upward step              H_s = (1 + s/(Q5 omega5) + (s/omega5)^2)
                                   / (1 + s/(Q6 omega6) + (s/omega6)^2) * (omega5/omega6)^2

A parameter given as ``None`` (infinite in the standard) drops its term: ``f3=None`` leaves
the numerator of H_t equal to 1, ``f4=None`` drops H_t altogether, ``f5=f6=None`` drops H_s.

The same filter is offered as a direct frequency response (:meth:`Weighting.freqresp`, the
reference), a transfer function, a state space, partial fractions (used to append the
weighting to a pole-residue FRF table) and a digital filter for sampled time histories.

Seated comfort (ISO 2631-1 clause 8, Table 1 and Annex A): :func:`comfort_weighting` maps a
(location, axis) to the weighting name, :func:`multiplying_factor` gives the factor k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.signal

__all__ = [
    "COMFORT_AXES",
    "COMFORT_LOCATIONS",
    "WEIGHTING_NAMES",
    "Weighting",
    "comfort_weighting",
    "multiplying_factor",
    "weighting",
]

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class Weighting:
    """Parameters of one ISO 2631-1 weighting (frequencies in Hz, Q dimensionless).

    ``None`` marks a parameter the standard lists as absent (infinite frequency).
    """

    name: str
    f1: float | None
    f2: float | None
    f3: float | None
    f4: float | None
    Q4: float | None
    f5: float | None
    Q5: float | None
    f6: float | None
    Q6: float | None

    def __post_init__(self):
        for attr in ("f1", "f2", "f3", "f4", "Q4", "f5", "Q5", "f6", "Q6"):
            val = getattr(self, attr)
            if val is not None and not (math.isfinite(val) and val > 0.0):
                raise ValueError(f"{attr} must be a finite positive number or None, got {val!r}")
        if (self.f4 is None) != (self.Q4 is None):
            raise ValueError("f4 and Q4 must be both given or both None")
        if self.f3 is not None and self.f4 is None:
            raise ValueError("f3 needs f4 (the a-v transition section)")
        h_s = (self.f5, self.Q5, self.f6, self.Q6)
        if any(v is None for v in h_s) and not all(v is None for v in h_s):
            raise ValueError("f5, Q5, f6, Q6 must be all given or all None")

    # ------------------------------------------------------------------ sections
    def sections(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Second-order sections ``[(num, den), ...]``, polynomials in s, highest power first.

        Every ``den`` is monic of degree 2; ``num`` has degree <= 2. Their product is W(s)
        including the (omega5/omega6)^2 gain of H_s (which cancels against the
        normalisation: H_s = (s^2 + omega5/Q5 s + omega5^2) / (s^2 + omega6/Q6 s + omega6^2)).
        """
        out = []
        if self.f1 is not None:
            w1 = 2.0 * math.pi * self.f1
            out.append((np.array([1.0, 0.0, 0.0]), np.array([1.0, _SQRT2 * w1, w1 * w1])))
        if self.f2 is not None:
            w2 = 2.0 * math.pi * self.f2
            out.append((np.array([w2 * w2]), np.array([1.0, _SQRT2 * w2, w2 * w2])))
        if self.f4 is not None:
            w4 = 2.0 * math.pi * self.f4
            if self.f3 is not None:
                w3 = 2.0 * math.pi * self.f3
                num = np.array([w4 * w4 / w3, w4 * w4])  # w4^2 (1 + s/w3)
            else:
                num = np.array([w4 * w4])
            out.append((num, np.array([1.0, w4 / self.Q4, w4 * w4])))
        if self.f5 is not None:
            w5 = 2.0 * math.pi * self.f5
            w6 = 2.0 * math.pi * self.f6
            out.append(
                (np.array([1.0, w5 / self.Q5, w5 * w5]), np.array([1.0, w6 / self.Q6, w6 * w6]))
            )
        return out

    # ------------------------------------------------------------------ reference
    def freqresp(self, f_hz) -> np.ndarray:
        """Complex W(i 2 pi f) evaluated directly from the ISO factor formulas.

        ``f_hz`` (Hz) is any array-like of non-negative finite frequencies; the result has
        its shape. W(0) = 0 for every weighting with a high-pass section.
        """
        f = _check_freq(f_hz, "f_hz")
        s = 2j * np.pi * f
        w = np.ones(f.shape, dtype=complex)
        # written as in the standard (ratios), but multiplied out at s = 0 safely
        if self.f1 is not None:
            w1 = 2.0 * math.pi * self.f1
            w = w * s * s / (s * s + _SQRT2 * w1 * s + w1 * w1)
        if self.f2 is not None:
            w2 = 2.0 * math.pi * self.f2
            w = w / (1.0 + _SQRT2 * s / w2 + (s / w2) ** 2)
        if self.f4 is not None:
            w4 = 2.0 * math.pi * self.f4
            num = 1.0 + s / (2.0 * math.pi * self.f3) if self.f3 is not None else 1.0
            w = w * num / (1.0 + s / (self.Q4 * w4) + (s / w4) ** 2)
        if self.f5 is not None:
            w5 = 2.0 * math.pi * self.f5
            w6 = 2.0 * math.pi * self.f6
            w = (
                w
                * (1.0 + s / (self.Q5 * w5) + (s / w5) ** 2)
                / (1.0 + s / (self.Q6 * w6) + (s / w6) ** 2)
                * (w5 / w6) ** 2
            )
        return w

    # ------------------------------------------------------------------ rational forms
    def tf(self) -> tuple[np.ndarray, np.ndarray]:
        """Transfer function ``(num, den)``: coefficients in s, highest power first, den monic."""
        num = np.array([1.0])
        den = np.array([1.0])
        for b, a in self.sections():
            num = np.polymul(num, b)
            den = np.polymul(den, a)
        return num, den

    def ss(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Continuous state space ``(A, B, C, D)`` with W(s) = C (sI - A)^-1 B + D.

        Built as a series cascade of the second-order sections (each in controllable
        canonical form), which is far better conditioned than one 8th-order companion form.
        States of section k come before those of section k+1; the input enters section 0.
        """
        blocks = [_section_ss(b, a) for b, a in self.sections()]
        if not blocks:
            return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
        A, B, C, D = blocks[0]
        for A2, B2, C2, D2 in blocks[1:]:
            # u -> (A,B,C,D) -> y1 -> (A2,B2,C2,D2) -> y
            n1, n2 = A.shape[0], A2.shape[0]
            A = np.block([[A, np.zeros((n1, n2))], [B2 @ C, A2]])
            B = np.vstack([B, B2 @ D])
            C = np.hstack([D2 @ C, C2])
            D = D2 @ D
        return A, B, C, D

    def poles_residues(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Partial fractions W(s) = sum_k residues[k] / (s - poles[k]) + direct.

        Poles come in closed form from each section's quadratic (conjugate pairs, both
        members kept, ordered as [p, conj(p)] per section); residues are
        N(p_k) / prod_{j != k} (p_k - p_j) with N the product of the section numerators,
        evaluated factor by factor to avoid forming high-order polynomials. All ISO
        weightings are strictly proper, so ``direct`` is 0.0 (it is computed, not assumed).
        """
        secs = self.sections()
        poles = []
        for _, a in secs:
            # monic s^2 + a1 s + a0, a1^2 < 4 a0 for every ISO section (Q > 1/2)
            a1, a0 = a[1], a[2]
            disc = complex(a1 * a1 - 4.0 * a0)
            r = np.sqrt(disc)
            p = (-a1 + r) / 2.0
            if p.imag < 0:
                p = p.conjugate()
            poles.extend([p, (-a1 - r) / 2.0 if p.imag == 0 else p.conjugate()])
        poles = np.asarray(poles, dtype=complex)
        k = poles.size
        diff = poles[:, None] - poles[None, :]
        np.fill_diagonal(diff, 1.0)
        scale = np.abs(poles)[:, None] + np.abs(poles)[None, :]
        if np.any(np.abs(diff) < 1e-9 * scale):
            raise ValueError(f"weighting {self.name}: repeated poles, partial fractions undefined")
        num_at_p = np.ones(k, dtype=complex)
        for b, _ in secs:
            num_at_p *= np.polyval(b, poles)
        residues = num_at_p / np.prod(diff, axis=1)
        num_deg = sum(len(np.trim_zeros(b, "f")) - 1 for b, _ in secs)
        if num_deg < k:
            direct = 0.0
        else:
            direct = float(np.prod([b[0] for b, _ in secs]))
        return poles, residues, direct

    # ------------------------------------------------------------------ digital filter
    def discrete(self, dt_s: float) -> np.ndarray:
        """Causal digital filter as second-order sections for :func:`scipy.signal.sosfilt`.

        Each analog section is mapped by the bilinear transform, prewarped at
        min(f_k, fs/14) with f_k its natural frequency: sections inside the useful band are
        exact at their own corner, sections above it (e.g. the 100 Hz low pass) are
        prewarped where the mapping error over 0..fs/10 is balanced (about +-1.6 %).

        Accuracy (max |H_d(f)/W(f) - 1|, complex, so gain and phase together), measured with
        scipy.signal.sosfreqz over the ISO band (0.5-80 Hz; Wf 0.1-0.5 Hz) up to fs/10 for
        fs = 10...2000 Hz: <= 4 % for Wk, Wd, Wc, We, Wj; Wf <= 1 % for fs >= 10 Hz (8 % at
        fs = 5 Hz). Up to fs/30 the error is <= 0.8 %. This is the usual ISO 8041-style
        recursive filter; use ``filter_time_history(..., method="fft")`` when the exact
        analog gain and phase are needed.
        """
        dt = _check_positive(dt_s, "dt_s")
        fs = 1.0 / dt
        rows = []
        for b, a in self.sections():
            fk = math.sqrt(a[2]) / (2.0 * math.pi)  # natural frequency of the section (Hz)
            rows.append(_bilinear_section(b, a, fs, min(fk, fs / 14.0)))
        if not rows:
            return np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
        return np.vstack(rows)

    def decay_time_s(self) -> float:
        """Slowest time constant 1/min|Re p| of the weighting's impulse response (s)."""
        poles = self.poles_residues()[0]
        return float(1.0 / np.min(np.abs(poles.real)))

    def filter_time_history(
        self, a, fs_hz: float, axis: int = -1, method: str = "bilinear"
    ) -> np.ndarray:
        """Weight a time history ``a`` sampled at ``fs_hz`` Hz along ``axis``; filter at rest.

        method="bilinear": causal recursive filter :meth:`discrete` (streaming-capable;
        accuracy as stated there).
        method="fft": multiplies the zero-padded spectrum by the exact W(f) at the FFT bins,
        padding by 25 decay times so the circular convolution equals the linear one to
        ~e^-25. The result is the analog weighting of the band-limited (sinc) interpolant of
        the samples: a sampled sine below fs/2 gets exactly W's gain and phase in steady
        state. Not causal at the ~1/fs scale (band-limited impulse response), offline only;
        the imaginary part of W at the Nyquist bin is dropped.
        """
        fs = _check_positive(fs_hz, "fs_hz")
        arr = np.asarray(a, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError("a must be finite (no NaN or inf)")
        if method == "bilinear":
            return scipy.signal.sosfilt(self.discrete(1.0 / fs), arr, axis=axis)
        if method != "fft":
            raise ValueError(f"method must be 'bilinear' or 'fft', got {method!r}")
        arr = np.moveaxis(arr, axis, -1)
        n = arr.shape[-1]
        pad = math.ceil(25.0 * self.decay_time_s() * fs)
        nfft = scipy.fft.next_fast_len(n + pad, real=True)
        spec = scipy.fft.rfft(arr, n=nfft, axis=-1)
        spec *= self.freqresp(scipy.fft.rfftfreq(nfft, d=1.0 / fs))
        out = scipy.fft.irfft(spec, n=nfft, axis=-1)[..., :n]
        return np.moveaxis(out, -1, axis)


def _bilinear_section(b, a, fs: float, fw: float) -> np.ndarray:
    """Bilinear transform of one analog section with prewarping at ``fw`` Hz -> sos row."""
    # s = c (z - 1)/(z + 1) with c = omega_w / tan(omega_w / (2 fs)) makes the digital
    # response exact at fw.
    ww = 2.0 * math.pi * fw
    c = ww / math.tan(ww / (2.0 * fs))
    b3 = np.concatenate([np.zeros(3 - len(b)), b])  # b2 s^2 + b1 s + b0
    a3 = np.asarray(a, dtype=float)

    def z_poly(p):
        p2, p1, p0 = p
        # multiply by (z + 1)^2: s^2 -> c^2 (z-1)^2, s -> c (z-1)(z+1), 1 -> (z+1)^2
        return np.array(
            [
                p2 * c * c + p1 * c + p0,
                -2.0 * p2 * c * c + 2.0 * p0,
                p2 * c * c - p1 * c + p0,
            ]
        )

    bz = z_poly(b3)
    az = z_poly(a3)
    return np.concatenate([bz / az[0], az / az[0]])


def _section_ss(b, a):
    """Controllable canonical state space of num b / monic den a (deg a = 2, deg b <= 2)."""
    b3 = np.concatenate([np.zeros(3 - len(b)), b])
    a1, a0 = a[1], a[2]
    d = b3[0]
    # strictly proper remainder: (b1 - d a1) s + (b0 - d a0)
    r1 = b3[1] - d * a1
    r0 = b3[2] - d * a0
    A = np.array([[0.0, 1.0], [-a0, -a1]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[r0, r1]])
    D = np.array([[d]])
    return A, B, C, D


# ISO 2631-1:1997 Tables 3, 4 and Annex A (frequencies in Hz); None = absent (infinite).
_PARAMS = {
    "Wk": (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": (0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),
    "Wc": (0.4, 100.0, 8.0, 8.0, 0.63, None, None, None, None),
    "We": (0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None),
    "Wj": (0.4, 100.0, None, None, None, 3.75, 0.91, 5.32, 0.91),
    "Wf": (0.08, 0.63, None, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80),
}

WEIGHTING_NAMES: tuple[str, ...] = tuple(_PARAMS)


def weighting(name: str) -> Weighting:
    """The ISO 2631-1 weighting ``name``: one of "Wk", "Wd", "Wc", "We", "Wj", "Wf"."""
    if isinstance(name, Weighting):
        return name
    if name not in _PARAMS:
        raise ValueError(f"unknown weighting {name!r}; allowed: {', '.join(WEIGHTING_NAMES)}")
    return Weighting(name, *_PARAMS[name])


# --------------------------------------------------------------------- seated comfort
COMFORT_LOCATIONS: tuple[str, ...] = ("seat", "backrest", "feet")
COMFORT_AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")

# ISO 2631-1 clause 8.2 (comfort, seated): weighting and multiplying factor k per axis.
# Rotations (rad/s^2) are measured on the seat only; their k has units m/rad.
_COMFORT = {
    ("seat", "x"): ("Wd", 1.0),
    ("seat", "y"): ("Wd", 1.0),
    ("seat", "z"): ("Wk", 1.0),
    ("seat", "rx"): ("We", 0.63),
    ("seat", "ry"): ("We", 0.4),
    ("seat", "rz"): ("We", 0.2),
    ("backrest", "x"): ("Wc", 0.8),
    ("backrest", "y"): ("Wd", 0.5),
    ("backrest", "z"): ("Wd", 0.4),
    ("feet", "x"): ("Wk", 0.25),
    ("feet", "y"): ("Wk", 0.25),
    ("feet", "z"): ("Wk", 0.4),
}


def _comfort_entry(location: str, axis: str):
    if location not in COMFORT_LOCATIONS:
        raise ValueError(f"unknown location {location!r}; allowed: {', '.join(COMFORT_LOCATIONS)}")
    if axis not in COMFORT_AXES:
        raise ValueError(f"unknown axis {axis!r}; allowed: {', '.join(COMFORT_AXES)}")
    try:
        return _COMFORT[(location, axis)]
    except KeyError:
        allowed = [a for (loc, a) in _COMFORT if loc == location]
        raise ValueError(
            f"axis {axis!r} is not defined for location {location!r}; allowed: {', '.join(allowed)}"
        ) from None


def multiplying_factor(location: str, axis: str) -> float:
    """ISO 2631-1 seated-comfort multiplying factor k for (location, axis).

    Translational axes are dimensionless; rotational axes ("rx", "ry", "rz", seat only)
    are in m/rad, converting rad/s^2 to m/s^2 in the point vibration total value.
    """
    return _comfort_entry(location, axis)[1]


def comfort_weighting(location: str, axis: str) -> str:
    """ISO 2631-1 seated-comfort weighting name for (location, axis), e.g. ("seat","z") -> "Wk"."""
    return _comfort_entry(location, axis)[0]


# --------------------------------------------------------------------- validation
def _check_freq(f_hz, name: str) -> np.ndarray:
    f = np.asarray(f_hz, dtype=float)
    if not np.all(np.isfinite(f)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    if np.any(f < 0.0):
        raise ValueError(f"{name} must be >= 0 Hz, got min {f.min()!r}")
    return f


def _check_positive(x, name: str) -> float:
    try:
        val = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {x!r}") from None
    if not (math.isfinite(val) and val > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {x!r}")
    return val
