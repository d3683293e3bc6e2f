"""Reduced FRF tables: the file the online node runs on.

Two kinds of table share one interface, :class:`FRFTable` (``inputs``, ``input_positions_m``,
``wheelbase_m``, ``track_m``, ``outputs``, ``provenance``, ``form``, ``f_max_hz``,
``transient_ok``, ``frf``, ``select``, ``save``), each with one FRF evaluator (``form``):

:class:`PoleResidueTable`
    ``H(s) = sum_r R_r / (s - lam_r) + D0 + D1 s + D2 s^2`` with ``s = i 2 pi f``; exact at any
    frequency for the modes it keeps. Built by :func:`solver.modal.build_table`. Its poles are
    paired into conjugate pairs once, on construction: ``form`` is a
    :class:`solver.frf.RealForm`.
:class:`TabulatedTable`
    a frequency grid with complex ``H`` (imported FRFs), evaluated through a common-pole
    rational fit of the grid (:mod:`solver.vectorfit`), which follows the shape of resonances
    between grid points much better than polynomial interpolation: ``form`` is a
    :class:`solver.frf.PoleResidue`, valid on the grid only.

``H`` maps road elevation at the inputs (m) to each output in its unit (``outputs[i]["unit"]``),
shape ``(F, n_out, n_in)``.

File format (``.npz``, loaded with ``allow_pickle=False``): array ``header`` holds a JSON
document with ``"format": "ride-comfort-table"``, ``"version": 1``, ``"type"``
(``"pole_residue"`` | ``"tabulated"``), ``inputs``, ``outputs`` (with units), ``band_hz``,
``modes`` (natural frequency Hz and damping ratio of each kept mode), ``provenance``
(source model sha256, parameters, UTC date, software version) and ``shapes``; the numeric
arrays are ``input_positions_m`` and either ``poles``/``residues``/``direct`` or ``f_hz``/``H``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from .frf import PoleResidue, RealForm, UnpairedPolesError
from .table_file import (
    DEFAULT_LIMITS,
    FORMAT,
    VERSION,
    TableFileError,
    TableLimits,
    TableSchemaError,
    check_usable,
    read_table_file,
)
from .vectorfit import elem_scale, fit_grid

__all__ = ["FORMAT", "OUTPUT_KEYS", "UNITS", "VERSION", "FRFTable", "PoleResidueTable",
           "TableFileError", "TabulatedTable", "default_table_path", "load", "modal_parameters"]

UNITS = {
    "displacement": "m",
    "velocity": "m/s",
    "acceleration": "m/s^2",
    "relative_displacement": "m",
    "force": "N",
    "relative_force": "1",
}
OUTPUT_KEYS = ("name", "quantity", "unit", "location", "axis", "weighting", "factor")


@runtime_checkable
class FRFTable(Protocol):
    """What the PEM needs of a table, whatever its kind.

    ``form`` evaluates H (a :class:`RealForm` or a :class:`PoleResidue`); ``f_max_hz`` is the
    highest frequency it is valid at (inf for pole–residue tables); ``transient_ok`` tells
    whether its poles are the system's (then the evolutionary form applies).
    """

    inputs: list[str]
    outputs: list[dict]
    transient_ok: bool

    @property
    def form(self) -> RealForm | PoleResidue: ...

    @property
    def f_max_hz(self) -> float: ...

    @property
    def wheelbase_m(self) -> float: ...

    @property
    def track_m(self) -> float: ...

    def frf(self, f_hz: np.ndarray) -> np.ndarray: ...


def modal_parameters(poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequency (Hz) and damping ratio of each pole: ``|lam|/2pi``,
    ``-Re(lam)/|lam|``."""
    p = np.asarray(poles, dtype=complex)
    wn = np.abs(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -p.real / wn, 0.0)
    return wn / (2 * np.pi), zeta


def _check_outputs(outputs: list[dict]) -> list[dict]:
    clean = []
    for k, o in enumerate(outputs):
        if not isinstance(o, dict):
            raise ValueError(f"outputs[{k}] must be a dict, got {type(o).__name__}")  # noqa: TRY004
        missing = [key for key in OUTPUT_KEYS if key not in o]
        if missing:
            raise ValueError(f"outputs[{k}] ({o.get('name')!r}): missing keys {missing}")
        q = o["quantity"]
        if q not in UNITS:
            raise ValueError(f"outputs[{k}] ({o['name']!r}): unknown quantity {q!r}")
        if o["unit"] != UNITS[q]:
            raise ValueError(f"outputs[{k}] ({o['name']!r}): unit {o['unit']!r} inconsistent "
                             f"with quantity {q!r} (expected {UNITS[q]!r})")
        clean.append({key: o[key] for key in OUTPUT_KEYS} | {"factor": float(o["factor"])})
    names = [o["name"] for o in clean]
    if len(set(names)) != len(names):
        raise ValueError(f"output names must be unique, got {names}")
    return clean


@dataclass
class _TableBase:
    inputs: list[str]
    input_positions_m: np.ndarray
    outputs: list[dict]
    provenance: dict

    def _check_base(self, n_out: int, n_in: int) -> None:
        self.inputs = [str(i) for i in self.inputs]
        self.input_positions_m = np.asarray(self.input_positions_m, dtype=float)
        if len(self.inputs) != n_in:
            raise ValueError(f"{len(self.inputs)} input names for {n_in} inputs in the arrays")
        if self.input_positions_m.shape != (n_in, 2):
            raise ValueError(f"input_positions_m has shape {self.input_positions_m.shape}, "
                             f"expected ({n_in}, 2)")
        self.outputs = _check_outputs(list(self.outputs))
        if len(self.outputs) != n_out:
            raise ValueError(f"{len(self.outputs)} output descriptions for {n_out} outputs in "
                             f"the arrays")

    @property
    def wheelbase_m(self) -> float:
        """Front-to-rear contact distance along x, m (0 for a single axle)."""
        x = self.input_positions_m[:, 0]
        return float(x.max() - x.min())

    @property
    def track_m(self) -> float:
        """Left-to-right contact distance along y, m (0 for a single track)."""
        y = self.input_positions_m[:, 1]
        return float(y.max() - y.min())

    @property
    def output_names(self) -> list[str]:
        return [o["name"] for o in self.outputs]

    def _indices(self, names: list[str]) -> list[int]:
        avail = self.output_names
        missing = [n for n in names if n not in avail]
        if missing:
            raise ValueError(f"unknown outputs {missing}; available: {avail}")
        return [avail.index(n) for n in names]

    def _header(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "inputs": self.inputs,
            "outputs": self.outputs,
            "provenance": self.provenance,
        }


@dataclass
class PoleResidueTable(_TableBase):
    """Pole-residue FRF table ``H(s) = sum_r R_r/(s - lam_r) + D0 + D1 s + D2 s^2``.

    Attributes
    ----------
    poles : (r,) complex ndarray
        rad/s; complex poles appear with their conjugates (the conjugate pole carries the
        conjugate residue), real poles carry real residues.
    residues : (r, n_out, n_in) complex ndarray
    direct : (3, n_out, n_in) ndarray
        D0, D1 (s), D2 (s^2) in output units per m.
    band_hz : tuple of 2 float or None
        The band used to select the modes.
    modes : list of dict
        One dict per kept mode (``natural_frequency_hz``, ``damping_ratio``).
    inputs, input_positions_m, outputs, provenance
        See the module docstring.
    """

    poles: np.ndarray = None  # type: ignore[assignment]
    residues: np.ndarray = None  # type: ignore[assignment]
    direct: np.ndarray = None  # type: ignore[assignment]
    band_hz: tuple[float, float] | None = None
    modes: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.poles = np.asarray(self.poles, dtype=complex).reshape(-1)
        self.residues = np.asarray(self.residues, dtype=complex)
        self.direct = np.asarray(self.direct)
        if np.iscomplexobj(self.direct):
            raise ValueError("direct must be real (3, n_out, n_in)")
        self.direct = self.direct.astype(float)
        r = self.poles.size
        if self.residues.ndim != 3 or self.residues.shape[0] != r:
            raise ValueError(f"residues has shape {self.residues.shape}, expected ({r}, n_out, "
                             f"n_in) for {r} poles")
        n_out, n_in = self.residues.shape[1:]
        if self.direct.shape != (3, n_out, n_in):
            raise ValueError(f"direct has shape {self.direct.shape}, expected (3, {n_out}, "
                             f"{n_in})")
        if not (np.all(np.isfinite(self.poles)) and np.all(np.isfinite(self.residues))
                and np.all(np.isfinite(self.direct))):
            raise ValueError("poles, residues and direct must be finite")
        self._check_base(n_out, n_in)
        try:
            self._form = RealForm.from_pole_residue(self.poles, self.residues, self.direct,
                                                    self.output_names, rtol=1e-7)
        except UnpairedPolesError as exc:
            raise ValueError(f"poles must come in complex-conjugate pairs with conjugate "
                             f"residues (plus real poles with real residues): {exc}") from exc

    #: the poles are the system's: the evolutionary PEM form applies
    transient_ok: ClassVar[bool] = True

    @property
    def form(self) -> RealForm:
        """The FRF evaluator: poles paired (once, on construction), real coefficients."""
        return self._form

    @property
    def f_max_hz(self) -> float:
        """Highest valid frequency, Hz: any (the pole-residue form holds at every f)."""
        return np.inf

    @property
    def n_poles(self) -> int:
        return self.poles.size

    @property
    def n_out(self) -> int:
        return self.residues.shape[1]

    @property
    def n_in(self) -> int:
        return self.residues.shape[2]

    def frf(self, f_hz: np.ndarray) -> np.ndarray:
        """FRF ``H(i 2 pi f)``, (F, n_out, n_in) complex, for frequencies ``f_hz`` (Hz, any sign).

        Cost: the real-form basis and one real (2F x m) @ (m x n_out n_in) product,
        m = 2 pairs + real poles + non-zero polynomial terms (:meth:`RealForm.frf`).
        """
        return self._form.frf(f_hz)

    def modal_parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """(natural frequency Hz, damping ratio) of the poles with Im >= 0, ascending."""
        p = self.poles[self.poles.imag >= 0]
        fn, zeta = modal_parameters(p)
        order = np.argsort(fn)
        return fn[order], zeta[order]

    def select(self, names: list[str]) -> PoleResidueTable:
        """Copy keeping only the named outputs, in that order."""
        idx = self._indices(list(names))
        return dataclasses.replace(self, residues=self.residues[:, idx],
                                   direct=self.direct[:, idx],
                                   outputs=[self.outputs[i] for i in idx])

    def save(self, path: str | Path) -> None:
        """Write the table as ``.npz`` with a JSON header (see module docstring)."""
        header = self._header() | {
            "type": "pole_residue",
            "band_hz": None if self.band_hz is None else [float(x) for x in self.band_hz],
            "modes": self.modes,
            "shapes": {"poles": list(self.poles.shape), "residues": list(self.residues.shape),
                       "direct": list(self.direct.shape)},
        }
        _write(path, header, poles=self.poles, residues=self.residues, direct=self.direct,
               input_positions_m=self.input_positions_m)


@dataclass
class TabulatedTable(_TableBase):
    """FRF table from a frequency grid (quasi-stationary use only).

    Attributes
    ----------
    f_hz : (G,) ndarray
        Strictly increasing grid, Hz (>= 0).
    H : (G, n_out, n_in) complex ndarray
        FRF on the grid.
    fit_poles : int or None
        Number of poles of the rational fit (even); None picks the smallest of 4, 8, ... 60
        reaching ``fit_tol``.
    fit_tol : float
        Target relative RMS misfit of the fit on the grid.

    Notes
    -----
    ``frf(f)`` evaluates a common-pole rational model fitted to all grid FRFs by vector
    fitting (:func:`solver.vectorfit.vector_fit`), which is exact to ``fit_rms_error`` at the grid points and
    follows resonance peaks between them. Frequencies outside ``[f_hz[0], f_hz[-1]]`` raise
    ValueError (include 0 Hz in the grid for use from standstill). ``fit_rms_error`` is the
    relative RMS misfit on the grid, ``holdout_error`` the relative RMS error at the midpoints
    of a fit made on every other grid point (an estimate of the interpolation error).

    Measured (tests/test_table.py): quarter car with damping ratio ~0.05 (half-power
    bandwidth 0.13 Hz) tabulated every 0.25 Hz over 0-30 Hz: max error between grid points
    1e-13 of the peak (linear interpolation of real/imaginary parts: 54 %); 7-DOF car on the
    same grid: 3e-8 (linear: 12 %), fit time ~2 s. These data are exactly rational; for
    measured or noisy FRFs check ``fit_rms_error`` and ``holdout_error``.
    """

    f_hz: np.ndarray = None  # type: ignore[assignment]
    H: np.ndarray = None  # type: ignore[assignment]
    fit_poles: int | None = None
    fit_tol: float = 1e-6

    def __post_init__(self) -> None:
        self.f_hz = np.asarray(self.f_hz, dtype=float).reshape(-1)
        self.H = np.asarray(self.H, dtype=complex)
        g = self.f_hz.size
        if g < 8:
            raise ValueError(f"f_hz needs at least 8 grid points, got {g}")
        if not np.all(np.isfinite(self.f_hz)) or self.f_hz[0] < 0 or np.any(
                np.diff(self.f_hz) <= 0):
            raise ValueError("f_hz must be finite, >= 0 and strictly increasing")
        if self.H.ndim != 3 or self.H.shape[0] != g:
            raise ValueError(f"H has shape {self.H.shape}, expected ({g}, n_out, n_in)")
        if not np.all(np.isfinite(self.H)):
            raise ValueError("H must be finite")
        self._check_base(self.H.shape[1], self.H.shape[2])
        self._fit: PoleResidue | None = None
        self.fit_rms_error: float | None = None

    #: fitted poles need not be the system's: quasi-stationary use only
    transient_ok: ClassVar[bool] = False

    @property
    def form(self) -> PoleResidue:
        """The FRF evaluator: the rational fit of the grid (made on first use), valid on the
        grid [f_hz[0], f_hz[-1]] only."""
        if self._fit is None:
            self._fit, self.fit_rms_error = fit_grid(self.f_hz, self.H, self.fit_poles,
                                                     self.fit_tol, self.output_names)
        return self._fit

    @property
    def f_max_hz(self) -> float:
        """Highest valid frequency, Hz: the end of the grid."""
        return float(self.f_hz[-1])

    def holdout_error(self) -> float:
        """Relative RMS error at odd grid points of a fit made on the even ones."""
        f, H = self.f_hz, self.H
        fit, _ = fit_grid(f[::2], H[::2], self.fit_poles, self.fit_tol)
        ref = H[1::2]
        err = fit.frf(f[1::2]) - ref
        return float(np.sqrt(np.mean(np.abs(err) ** 2 / elem_scale(H)[None] ** 2)))

    def frf(self, f_hz: np.ndarray) -> np.ndarray:
        """Interpolated FRF, (F, n_out, n_in) complex, for ``f_hz`` within the grid (Hz)."""
        f = np.asarray(f_hz, dtype=float).reshape(-1)
        lo, hi = self.f_hz[0], self.f_hz[-1]
        tol = 1e-9 * max(hi, 1.0)
        if f.size and (f.min() < lo - tol or f.max() > hi + tol):
            raise ValueError(f"f_hz must lie within the tabulated grid [{lo}, {hi}] Hz, got "
                             f"[{f.min()}, {f.max()}]")
        return self.form.frf(f)

    def select(self, names: list[str]) -> TabulatedTable:
        """Copy keeping only the named outputs, in that order."""
        idx = self._indices(list(names))
        return TabulatedTable(self.inputs, self.input_positions_m,
                              [self.outputs[i] for i in idx], self.provenance, self.f_hz,
                              self.H[:, idx], self.fit_poles, self.fit_tol)

    def save(self, path: str | Path) -> None:
        """Write the table as ``.npz`` with a JSON header (see module docstring)."""
        header = self._header() | {
            "type": "tabulated",
            "fit_poles": self.fit_poles,
            "fit_tol": self.fit_tol,
            "shapes": {"f_hz": list(self.f_hz.shape), "H": list(self.H.shape)},
        }
        _write(path, header, f_hz=self.f_hz, H=self.H, input_positions_m=self.input_positions_m)


# -- file I/O ---------------------------------------------------------------------------------
def _write(path: str | Path, header: dict, **arrays: np.ndarray) -> None:
    text = json.dumps(header, sort_keys=True)
    with open(path, "wb") as fh:
        np.savez(fh, header=np.array(text), **arrays)


def load(path: str | Path,
         limits: TableLimits = DEFAULT_LIMITS) -> PoleResidueTable | TabulatedTable:
    """Read a table written by ``save``, whatever the file holds.

    The file is read by :func:`solver.table_file.read_table_file` (regular files only, every
    size bounded before reading, header checked against its schema), the table built from it,
    then checked by :func:`solver.table_file.check_usable` (stable poles, finite FRF on its
    band). Raises `TableFileError` (a ValueError) with a one-line message naming the file and
    the reason; the underlying exception, if any, is its ``__cause__``.
    """
    path = os.fspath(path)
    header, data = read_table_file(path, limits)
    try:
        if header["type"] == "pole_residue":
            band = header.get("band_hz")
            table = PoleResidueTable(header["inputs"], data["input_positions_m"],
                                     header["outputs"], header["provenance"],
                                     poles=data["poles"], residues=data["residues"],
                                     direct=data["direct"],
                                     band_hz=None if band is None else tuple(band),
                                     modes=header.get("modes", []))
        else:
            table = TabulatedTable(header["inputs"], data["input_positions_m"],
                                   header["outputs"], header["provenance"], f_hz=data["f_hz"],
                                   H=data["H"], fit_poles=header.get("fit_poles"),
                                   fit_tol=float(header.get("fit_tol", 1e-6)))
    except (ValueError, TypeError, KeyError) as exc:
        raise TableSchemaError(" ".join(f"{path}: inconsistent table: {exc}".split())) from exc
    _check_usable(path, table)
    return table


def _check_usable(path: str, table: PoleResidueTable | TabulatedTable) -> None:
    """Stable poles and a finite FRF on the table's band (the band of its modes, or its grid)."""
    if isinstance(table, TabulatedTable):
        check_usable(path, None, lambda f: table.H, table.f_hz, (table.H,))
        return
    lo, hi = table.band_hz if table.band_hz is not None else (0.1, 15.0)
    fn, _ = table.modal_parameters()
    f = np.union1d(np.geomspace(max(lo, 1e-3), max(hi, 2e-3), 256),
                   fn[(fn >= lo) & (fn <= hi)])
    check_usable(path, table.poles, table.frf, f, (table.residues, table.direct))


def default_table_path() -> Path:
    """The bundled table of the flexible full-vehicle FE model (the node's default).

    Built by ``ride-comfort fe table solver/data/fe/full_vehicle.bdf --zeta 0.02`` (2 % added
    modal damping stands for the structural damping the BDF does not carry).
    """
    return Path(__file__).resolve().parent / "data" / "full_vehicle_table.npz"
