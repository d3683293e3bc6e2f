"""Modes computed elsewhere (Nastran SOL 103 OP2) -> reduced modal LinearModel -> FRF table.

For models too big to solve here, the real modes come from a Nastran run: the OP2's
eigenvector table (OUGV1/BOPHIG, ``DISPLACEMENT(PLOT)=ALL`` or a SET holding at least the
grids named below) and its eigenvalue table LAMA (eigenvalues and generalized masses; vectors
are mass-normalised here by 1/sqrt(generalized mass), so NORM=MASS and NORM=MAX both work).
Eigenvectors are taken in each grid's displacement system CD, as Nastran writes them.
The projection onto the declared inputs and outputs is :func:`solver.fe.reduce.reduced_model`
(the same as for modes computed here), so the table is the one ``table_from_bdf`` would build.

Two ways to describe the structure around the modes:

1. With the BDF alongside (``bdf=``): the declaration is exactly the one of
   :mod:`solver.fe.reduce` (road grids or grounded tyre elements). The BDF is assembled (no
   eigen solution) for the tyre stiffness/damping, the discrete damping matrix (CBUSH B,
   CDAMP: Nastran's SOL 103 ignores them), the constraint rows of the outputs and the static
   tyre loads under gravity. The OP2 must hold every grid those touch; the OP2 modes'
   mass orthogonality against the BDF's mass matrix is checked when it holds all grids.
2. Without the BDF: the modes are those of the structure on its tyres (tyre springs to
   SPC'd road grids in the Nastran model), and the declaration gives per contact the grid the
   tyre acts on and its properties, plus the discrete dampers between grids::

       [[contacts]]
       name = "LF"
       grid = 21                  # structural end of the tyre (wheel centre / contact patch)
       component = 3              # in the grid's CD system (default 3)
       k_t_N_per_m = 192000.0     # tyre stiffness (already in the OP2 modes), N/m
       c_t_Ns_per_m = 100.0       # tyre damping, N·s/m (default 0)
       static_load_N = 3900.0     # static wheel load, N (compression positive)
       x_m = 1.25                 # contact position, vehicle frame, m
       y_m = 0.74

       [[dampers]]                # optional viscous dampers (e.g. suspension), N·s/m
       grid = 11
       component = 3
       grid2 = 21                 # omit for a damper to ground
       component2 = 3             # default: component
       c_Ns_per_m = 1290.0

   Outputs are as in :mod:`solver.fe.reduce` (grid + component in CD, or contact forces).

In both cases a contact may override ``static_load_N``; ``modal_damping_ratio`` (fraction of
critical, every mode) adds to the discrete dampers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..modal import build_table
from ..models import LinearModel
from .assemble import FEModel, assemble
from .constraints import Reduction
from .eigen import Modes
from .reduce import (
    file_sha256,
    load_declaration,
    prescribed_dofs,
    read_declaration,
    reduced_model,
)

__all__ = ["OP2Modes", "model_from_op2", "read_op2_modes", "table_from_op2"]


@dataclass
class OP2Modes:
    """Real modes read from an OP2, mass-normalised.

    Attributes
    ----------
    grid_ids : (ng,) ndarray
        Grid ids with eigenvector output, ascending.
    phi : (ng, 6, m) ndarray
        Mode shapes (T1 T2 T3 R1 R2 R3 in each grid's CD system; m, rad per unit modal
        coordinate), scaled so that φᵀ M φ = 1.
    eigenvalues : (m,) ndarray
        ω² in (rad/s)².
    mode_numbers : (m,) ndarray
        Nastran mode numbers.
    info : dict
        File name, sha256, subcase, table names, generalized masses read.
    """

    grid_ids: np.ndarray
    phi: np.ndarray
    eigenvalues: np.ndarray
    mode_numbers: np.ndarray
    info: dict

    @property
    def freq_hz(self) -> np.ndarray:
        """(m,) natural frequencies, Hz (negative round-off eigenvalues give 0)."""
        return np.sqrt(np.clip(self.eigenvalues, 0.0, None)) / (2 * np.pi)


def read_op2_modes(path, subcase: int | None = None) -> OP2Modes:
    """Read SOL 103 eigenvectors and the LAMA eigenvalue table of an OP2 file.

    subcase: which eigenvector subcase (default: the only one; ValueError if several).
    Raises FileNotFoundError for a missing file and ValueError for a file pyNastran cannot
    read (truncated, not an OP2), one without real eigenvectors or without LAMA, or
    eigenvalue/eigenvector tables that do not match.
    """
    from cpylog import SimpleLogger
    from pyNastran.op2.op2 import OP2

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"OP2 file {str(path)!r} not found")
    op2 = OP2(debug=False, log=SimpleLogger(level="error"))
    try:
        # the reader prints table names on stdout; keep the CLI's output clean
        with contextlib.redirect_stdout(io.StringIO()):
            op2.read_op2(str(path), build_dataframe=False, skip_undefined_matrices=True)
    except Exception as exc:  # noqa: BLE001 - pyNastran raises OSError, struct.error, ...
        raise ValueError(f"{path}: not a readable OP2 file (truncated or corrupt?): "
                         f"{type(exc).__name__}: {exc}") from None
    vecs = {k: v for k, v in op2.eigenvectors.items() if v.data is not None}
    if not vecs:
        raise ValueError(f"{path}: no eigenvector table (SOL 103 with DISPLACEMENT(PLOT)=... "
                         "and PARAM,POST,-1 or -2 writes one)")
    if subcase is None:
        if len(vecs) > 1:
            raise ValueError(f"{path}: several eigenvector subcases {sorted(vecs)}: give subcase")
        subcase = next(iter(vecs))
    if subcase not in vecs:
        raise ValueError(f"subcase must be one of {sorted(vecs)}, got {subcase!r}")
    vec = vecs[subcase]
    if np.iscomplexobj(vec.data):
        raise ValueError(f"{path}: complex eigenvectors (SOL 107/110); real modes needed")
    data = np.asarray(vec.data, dtype=float)              # (m, ng, 6)
    grids = np.asarray(vec.node_gridtype[:, 0], dtype=int)
    gtype = np.asarray(vec.node_gridtype[:, 1], dtype=int)
    if np.any(gtype != 1):
        raise ValueError(f"{path}: scalar/extra points in the eigenvector table are not "
                         "supported (only GRID points)")
    modes = np.asarray(getattr(vec, "modes", np.arange(1, data.shape[0] + 1)), dtype=int)
    lama = _matching_lama(op2, vec, path)
    order = {int(n): i for i, n in enumerate(lama.mode)}
    missing = [int(n) for n in modes if int(n) not in order]
    if missing:
        raise ValueError(f"{path}: modes {missing} of the eigenvectors are not in LAMA")
    idx = np.array([order[int(n)] for n in modes])
    lam = np.asarray(lama.eigenvalues, dtype=float)[idx]
    gm = np.asarray(lama.generalized_mass, dtype=float)[idx]
    if not np.all(np.isfinite(gm)) or np.any(gm <= 0):
        raise ValueError(f"{path}: generalized masses must be > 0, got {gm.tolist()}")
    if not np.all(np.isfinite(data)) or not np.all(np.isfinite(lam)):
        raise ValueError(f"{path}: non-finite eigenvalues or eigenvector entries")
    srt = np.argsort(grids, kind="stable")
    if np.any(np.diff(grids[srt]) == 0):
        raise ValueError(f"{path}: repeated grid ids in the eigenvector table")
    phi = np.transpose(data[:, srt, :], (1, 2, 0)) / np.sqrt(gm)
    info = {"op2": path.name, "op2_sha256": file_sha256(path), "subcase": int(subcase),
            "eigenvector_table": str(vec.table_name_str), "n_grids": int(grids.size),
            "generalized_mass": gm.tolist()}
    return OP2Modes(grids[srt], phi, lam, modes, info)


def _matching_lama(op2, vec, path):
    """The eigenvalue table belonging to ``vec`` (by title if several)."""
    tables = [t for t in op2.eigenvalues.values() if hasattr(t, "generalized_mass")]
    if not tables:
        raise ValueError(f"{path}: no real eigenvalue table (LAMA): generalized masses "
                         "are needed to mass-normalise the eigenvectors")
    if len(tables) == 1:
        return tables[0]
    title = str(getattr(vec, "title", "")).strip()
    same = [t for t in tables if str(t.title).strip() == title]
    if len(same) != 1:
        raise ValueError(f"{path}: {len(tables)} eigenvalue tables and none (or several) "
                         f"titled like the eigenvectors ({title!r})")
    return same[0]


def _phi_on(grid_ids: np.ndarray, dofs: np.ndarray, modes: OP2Modes):
    """Mode shapes (len(dofs), m) at full DOF indices ``6 * grid_index + comp``, and a mask
    of the DOFs the OP2 does not hold (set to 0)."""
    g = grid_ids[dofs // 6]
    pos = np.searchsorted(modes.grid_ids, g).clip(max=modes.grid_ids.size - 1)
    have = modes.grid_ids[pos] == g
    phi = np.zeros((dofs.size, modes.eigenvalues.size))
    phi[have] = modes.phi[pos[have], dofs[have] % 6, :]
    return phi, ~have


def _check_coverage(fe: FEModel, missing: np.ndarray, decl: dict) -> None:
    """ValueError if the reduced model needs eigenvector entries the OP2 lacks.

    Probe: reduce one pseudo-mode that is a random positive field on the missing DOFs only.
    Every projection reduced_model forms (damping, contact couplings, output rows) is then
    zero iff none of them touches a missing DOF (B is positive semi-definite, so vᵀBv = 0
    means B v = 0; random weights rule out cancellations)."""
    if not missing.any():
        return
    w = np.zeros(missing.size)
    w[missing] = np.random.default_rng(1).uniform(1.0, 2.0, missing.sum())
    probe = reduced_model(fe, Modes(np.zeros(1), np.zeros(1), w[:, None], {}), decl,
                          modal_damping_ratio=0.0)
    scale = 1e-12
    bad = []
    if abs(probe.C[0, 0]) > scale * max(abs(fe.B).max(), 1e-300):
        bad.append("the discrete dampers (damping matrix)")
    bad += [f"contact {c.name}" for c in probe.contacts if np.abs(c.dof).max() > scale]
    bad += [f"output {r.name}" for r in probe.responses
            if isinstance(r.coefficients, np.ndarray)
            and np.abs(r.coefficients).max() > scale]
    if bad:
        grids = np.unique(fe.grid_ids[fe.red.free[missing] // 6])
        raise ValueError("the OP2 eigenvectors lack grids needed by " + ", ".join(bad)
                         + f" (OP2 misses {grids.size} model grids, e.g. "
                         f"{grids[:10].tolist()}); write DISPLACEMENT(PLOT) for them")


def _point_model(modes: OP2Modes, decl: dict) -> tuple[FEModel, dict]:
    """Without a BDF: an FEModel over the OP2 grids' DOFs (identity constraint map) with the
    declared tyre and other dampers as its B and each tyre as a grounded scalar element, and
    the declaration translated to reduce.py's ``grounded_elements`` form."""
    grid_ids = modes.grid_ids
    nd = 6 * grid_ids.size

    def dof(g, c, what):
        i = int(np.searchsorted(grid_ids, int(g)))
        if i >= grid_ids.size or grid_ids[i] != int(g):
            raise ValueError(f"{what}: grid {g} has no eigenvector in the OP2")
        if not 1 <= int(c) <= 6:
            raise ValueError(f"{what}: component must be 1..6, got {c}")
        return 6 * i + int(c) - 1

    rows, cols, vals = [], [], []
    grounded = {}
    contacts = []
    for k, c in enumerate(decl["contacts"]):
        what = f"contacts[{k}] ({c['name']})"
        for key in ("grid", "k_t_N_per_m", "static_load_N", "x_m", "y_m"):
            if key not in c:
                raise ValueError(f"{what}: without a BDF a contact needs {key!r}")
        kt, ct = float(c["k_t_N_per_m"]), float(c.get("c_t_Ns_per_m", 0.0))
        if not kt > 0:
            raise ValueError(f"{what}: k_t_N_per_m must be > 0, got {kt}")
        if not ct >= 0:
            raise ValueError(f"{what}: c_t_Ns_per_m must be >= 0, got {ct}")
        d = dof(c["grid"], c.get("component", 3), what)
        grounded[-(k + 1)] = (d, kt, ct)
        rows.append(d), cols.append(d), vals.append(ct)
        contacts.append({key: v for key, v in c.items()
                         if key not in ("grid", "component", "k_t_N_per_m", "c_t_Ns_per_m")}
                        | {"grounded_elements": [-(k + 1)]})
    for k, dmp in enumerate(decl.get("dampers", [])):
        what = f"dampers[{k}]"
        for key in ("grid", "c_Ns_per_m"):
            if key not in dmp:
                raise ValueError(f"{what}: missing {key!r}")
        cv = float(dmp["c_Ns_per_m"])
        if not cv >= 0:
            raise ValueError(f"{what}: c_Ns_per_m must be >= 0, got {cv}")
        a = dof(dmp["grid"], dmp.get("component", 3), what)
        ends = [a]
        if "grid2" in dmp:
            ends.append(dof(dmp["grid2"], dmp.get("component2", dmp.get("component", 3)), what))
        sgn = [1.0, -1.0][:len(ends)]
        for i, si in zip(ends, sgn):
            for j, sj in zip(ends, sgn):
                rows.append(i), cols.append(j), vals.append(cv * si * sj)
    B = sp.csr_matrix((vals, (rows, cols)), shape=(nd, nd))
    eye = sp.identity(nd, format="csr")
    empty = sp.csr_matrix((nd, 0))
    red = Reduction(eye, empty, np.arange(nd), np.zeros(0, int), np.zeros(0, int),
                    np.zeros(0, int))
    zero = sp.csr_matrix((nd, nd))
    # K = I and M = 0 make reduce.py's gravity solve return zero loads; the declared
    # static loads replace them afterwards
    fe = FEModel(K=eye, M=zero, B=B, K_fp=empty, B_fp=empty, M_fp=empty, red=red,
                 grid_ids=grid_ids, xyz=np.zeros((grid_ids.size, 3)),
                 beta=np.broadcast_to(np.eye(3), (grid_ids.size, 3, 3)).copy(),
                 grounded=grounded, info={"source": "op2 only", "n_dof_free": nd},
                 K_all=zero, M_all=zero, B_all=B)
    decl2 = {k: v for k, v in decl.items() if k != "dampers"} | {"contacts": contacts}
    return fe, decl2


def _load_op2_declaration(source, with_bdf: bool) -> dict:
    """Declaration as reduce.py's; without a BDF the contacts use the keys of the module
    docstring (checked in :func:`_point_model`), so only the rest is checked here."""
    if with_bdf:
        return load_declaration(source)
    # reduce.load_declaration insists on road_grid/grounded_elements: check a copy whose
    # contacts carry a placeholder, keep the original contacts
    doc = read_declaration(source)
    contacts = doc.get("contacts", [])
    for k, c in enumerate(contacts):
        if "road_grid" in c or "grounded_elements" in c:
            raise ValueError(f"contacts[{k}] ({c.get('name')}): road_grid/grounded_elements "
                             "need the BDF (bdf=...); without it give grid, k_t_N_per_m, "
                             "c_t_Ns_per_m, static_load_N, x_m, y_m")
    load_declaration(doc | {"contacts": [dict(c, grounded_elements=[0]) for c in contacts]})
    return doc


def model_from_op2(op2_path, decl, bdf=None, subcase: int | None = None,
                   modal_damping_ratio: float | None = None, mass: str | None = None,
                   spc_id: int | None = None, mass_check_tol: float | None = 0.05
                   ) -> tuple[LinearModel, OP2Modes]:
    """OP2 modes + declaration (+ BDF) -> (reduced modal LinearModel, OP2Modes).

    Parameters
    ----------
    op2_path : SOL 103 OP2 file. decl : declaration TOML path or dict (module docstring).
    bdf : the model's BDF (optional; see module docstring for what it provides).
    subcase : eigenvector subcase (default the only one).
    modal_damping_ratio : fraction of critical added on every mode, in [0, 1); default the
        declaration's (else 0).
    mass, spc_id : assembly options of :func:`solver.fe.assemble.assemble` (BDF only).
    mass_check_tol : with a BDF and an OP2 holding all free DOFs, the largest
        |φᵀ M φ − I| allowed (ValueError above it: mass or units differ from the Nastran
        run, e.g. COUPMASS or WTMASS); None skips the check. The value is in the params.
    """
    if modal_damping_ratio is not None and not 0 <= float(modal_damping_ratio) < 1:
        raise ValueError(f"modal_damping_ratio must be in [0, 1), got {modal_damping_ratio}")
    modes = read_op2_modes(op2_path, subcase)
    d = _load_op2_declaration(decl, bdf is not None)
    params = {"source": "op2", **modes.info}
    if bdf is not None:
        fe = assemble(bdf, prescribed=prescribed_dofs(d), mass=mass, spc_id=spc_id)
        phi, missing = _phi_on(fe.grid_ids, fe.red.free, modes)
        _check_coverage(fe, missing, d)
        params.update(source_bdf=Path(bdf).name, bdf_sha256=file_sha256(bdf))
        if not missing.any():
            ortho = phi.T @ (fe.M @ phi)
            err = float(np.abs(ortho - np.eye(ortho.shape[0])).max()) if ortho.size else 0.0
            params["mass_orthogonality_error"] = err
            if mass_check_tol is not None and err > mass_check_tol:
                raise ValueError(f"OP2 modes are not mass-orthonormal on the BDF's mass matrix "
                                 f"(max |phi^T M phi - I| = {err:.3g} > mass_check_tol="
                                 f"{mass_check_tol}); check COUPMASS/WTMASS/units or that "
                                 "the OP2 belongs to this BDF")
        # free DOFs the OP2 omits carry zero mode shape; the coverage check proved that
        # no projection uses them
        fe_decl = d
    else:
        fe, fe_decl = _point_model(modes, d)
        phi, _ = _phi_on(fe.grid_ids, fe.red.free, modes)
    m = Modes(modes.freq_hz, modes.eigenvalues, phi,
              {"method": "op2", "modes": modes.mode_numbers.tolist()})
    model = reduced_model(fe, m, fe_decl, name=d.get("name", Path(op2_path).stem),
                          modal_damping_ratio=modal_damping_ratio, params=params)
    loads = [c.get("static_load_N") for c in d["contacts"]]
    if any(x is not None for x in loads):
        model.contacts = [dataclasses.replace(ct, static_load_N=float(x)) if x is not None
                          else ct for ct, x in zip(model.contacts, loads)]
    return model, modes


def table_from_op2(op2_path, decl, bdf=None, band_hz=(0.1, 15.0), residual: bool = True,
                   subcase: int | None = None, modal_damping_ratio: float | None = None,
                   mass: str | None = None, spc_id: int | None = None):
    """OP2 (+ declaration, + BDF) -> :class:`solver.table.PoleResidueTable` through
    :func:`model_from_op2` and :func:`solver.modal.build_table` (modes kept in ``band_hz``,
    Hz; static residual of the other imported modes if ``residual``)."""
    model, _ = model_from_op2(op2_path, decl, bdf, subcase, modal_damping_ratio, mass, spc_id)
    return build_table(model, band_hz=band_hz, residual=residual)
