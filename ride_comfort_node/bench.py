"""The project's benchmark suite: every performance figure from one reproducible run.

``run_suite(config)`` measures each case side by side in one process (the machines are shared
and noisy, so every case reports the median and the 99th percentile of repeated runs, and a
ratio to a baseline measured in the same run) and returns a plain-JSON dict;
``to_markdown(result)`` renders it as the table the README includes.

Cases (``--only`` selects by group name or by case-name prefix):

``gemm``       this machine's matrix-multiply rates (complex and real, the shapes used below)
``estimator``  online estimator, one state per call: quasi-stationary and evolutionary, the
               lumped 7-DOF table and a full-vehicle table, 256/512 spatial frequencies;
               against a *physical floor* (the floating-point work per state divided by the
               measured rate of each kind of operation on this machine)
``frf``        one state of a 60-mode table: all outputs x 4 inputs at 512 frequencies
``batch``      transient PSD of the paper's 15 s run, both PEM forms vs Monte Carlo (N = 5000)
``replay``     offline replay of a bundled drive log, MCAP and Rerun logging on/off
``latency``    publish -> metric latency of the node over real DDS at 100 Hz and 1 kHz
``build``      table build: lumped models, FE generator at three mesh densities
``fleet``      ``ride-comfort fleet`` on 1000 logs: 2 local workers vs 1, overhead per log

A case whose code is missing or fails is recorded with ``status`` "not available" or
"error" and the reason; no figure is ever filled in for it.
"""

from __future__ import annotations

import datetime as _dt
import gc
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "ride-comfort-bench"
VERSION = 1
GROUPS = ("gemm", "estimator", "frf", "batch", "replay", "latency", "build", "fleet")
REPO = Path(__file__).resolve().parents[1]

#: flops per elementary complex operation, the usual convention (a complex multiply-add is
#: 4 real multiplies and 4 adds)
FLOPS_CMAC = 8
FLOPS_CMUL = 6
FLOPS_CADD = 2


@dataclass(frozen=True)
class BenchConfig:
    """Suite settings.

    quick : small repeat counts, a short Monte Carlo (N = 100, 3 s profile), one FE size,
        2 s latency runs: proves the suite runs (CI), asserts nothing about speed.
    only : groups or case-name prefixes to run; None = all.
    states : estimator calls timed per case (default 2000, quick 200).
    mc_samples : Monte Carlo realisations of the batch case (default 5000, quick 100).
    latency_s : duration of each latency run, s (default 60, quick 2).
    fe_densities : FE generator mesh densities, elements per metre.
    """

    quick: bool = False
    only: tuple[str, ...] | None = None
    states: int | None = None
    mc_samples: int | None = None
    latency_s: float | None = None
    fe_densities: tuple[float, ...] | None = None
    fe_timeout_s: float = 3600.0

    def __post_init__(self):
        for k in ("states", "mc_samples"):
            v = getattr(self, k)
            if v is not None and not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{k} must be an integer >= 1, got {v!r}")
        if self.latency_s is not None and not (self.latency_s > 0 and math.isfinite(self.latency_s)):
            raise ValueError(f"latency_s must be > 0 s, got {self.latency_s}")
        if self.only is not None:
            bad = [o for o in self.only if not any(o == g or o.startswith(g + "/") or
                                                   g.startswith(o) for g in GROUPS)]
            if bad:
                raise ValueError(f"only: unknown case(s) {bad}; groups are {GROUPS} "
                                 "(or a case-name prefix such as 'estimator/evolutionary')")

    @property
    def n_states(self) -> int:
        return self.states or (200 if self.quick else 2000)

    @property
    def n_mc(self) -> int:
        return self.mc_samples or (100 if self.quick else 5000)

    @property
    def latency_duration_s(self) -> float:
        return self.latency_s or (2.0 if self.quick else 60.0)

    @property
    def densities(self) -> tuple[float, ...]:
        # full run: the bundled size, a mid size and the ~300k-DOF size of issue 5
        return self.fe_densities or ((2.0,) if self.quick else (5.0, 20.0, 46.67))

    def wants(self, name: str) -> bool:
        """Whether the case ``name`` (e.g. "estimator/evolutionary/7dof/N256") is selected."""
        if not self.only:
            return True
        return any(name == o or name.startswith((o.rstrip("/") + "/", o))
                   for o in self.only)

    def wants_group(self, group: str) -> bool:
        if not self.only:
            return True
        return any(o == group or o.startswith(group + "/") or group.startswith(o)
                   for o in self.only)


# ----------------------------------------------------------------------------- helpers

def stats(samples_s) -> dict:
    """median, p99, min, mean and count of timing samples (s)."""
    x = np.asarray(samples_s, dtype=float)
    return {"median_s": float(np.median(x)), "p99_s": float(np.percentile(x, 99)),
            "min_s": float(x.min()), "mean_s": float(x.mean()), "repeats": int(x.size)}


def time_calls(fn, repeats: int, warmup: int = 2) -> np.ndarray:
    """Wall time (s) of each of ``repeats`` calls of ``fn()`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    clock = time.perf_counter
    for k in range(repeats):
        t0 = clock()
        fn()
        out[k] = clock() - t0
    return out


def time_per_call(fn, min_time_s: float = 0.2, repeats: int = 7) -> np.ndarray:
    """Per-call time (s) of a fast ``fn``: ``repeats`` batches of enough calls to last
    ``min_time_s`` each (the timer's resolution then does not matter)."""
    fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    loops = max(1, int(min_time_s / one / repeats))
    out = np.empty(repeats)
    for k in range(repeats):
        t0 = time.perf_counter()
        for _ in range(loops):
            fn()
        out[k] = (time.perf_counter() - t0) / loops
    return out


def entry(name: str, **kw) -> dict:
    """A case record; ``status`` defaults to "ok"."""
    d = {"case": name, "group": name.split("/")[0], "status": "ok"}
    d.update(kw)
    return d


def unavailable(name: str, reason: str, status: str = "not available") -> dict:
    return entry(name, status=status, reason=reason)


def _err(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


# ----------------------------------------------------------------------------- machine

def _openblas_runtime() -> dict:
    """Core type and thread count OpenBLAS actually selected at run time (ctypes, if found)."""
    import ctypes
    import glob

    libdir = Path(np.__file__).parent.parent / "numpy.libs"
    for lib in sorted(glob.glob(str(libdir / "*openblas*"))):
        try:
            so = ctypes.CDLL(lib)
        except OSError:
            continue
        out = {}
        for prefix, suffix in (("scipy_openblas_", "64_"), ("openblas_", "64_"), ("openblas_", "")):
            f = getattr(so, f"{prefix}get_corename{suffix}", None)
            if f is None:
                continue
            f.restype = ctypes.c_char_p
            out["corename"] = f().decode()
            g = getattr(so, f"{prefix}get_num_threads{suffix}", None)
            if g is not None:
                g.restype = ctypes.c_int
                out["num_threads"] = int(g())
            c = getattr(so, f"{prefix}get_config{suffix}", None)
            if c is not None:
                c.restype = ctypes.c_char_p
                out["config"] = c().decode().strip()
            return out
    return {}


class blas_threads:
    """Context manager setting OpenBLAS's thread count (ctypes; a no-op if not found).

    Small products on a loaded 2-core machine can be far slower multi-threaded (the helper
    thread must be scheduled), so the cases that use BLAS are measured both ways.
    """

    def __init__(self, n: int):
        self.n, self._set, self._old = n, None, None

    def __enter__(self):
        import ctypes
        import glob

        libdir = Path(np.__file__).parent.parent / "numpy.libs"
        for lib in sorted(glob.glob(str(libdir / "*openblas*"))):
            so = ctypes.CDLL(lib)
            for prefix, suffix in (("scipy_openblas_", "64_"), ("openblas_", "")):
                setter = getattr(so, f"{prefix}set_num_threads{suffix}", None)
                getter = getattr(so, f"{prefix}get_num_threads{suffix}", None)
                if setter is not None and getter is not None:
                    getter.restype = ctypes.c_int
                    self._old, self._set = int(getter()), setter
                    setter(ctypes.c_int(self.n))
                    return self
        return self

    def __exit__(self, *exc):
        if self._set is not None:
            import ctypes

            self._set(ctypes.c_int(self._old))
        return False

    @property
    def active(self) -> bool:
        return self._set is not None


def machine_info() -> dict:
    """Cores, CPU model, numpy and its BLAS, relevant environment, date, git commit, load."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    blas = {}
    try:
        cfg = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = {k: cfg.get(k) for k in ("name", "version", "openblas configuration")}
    except Exception as exc:  # noqa: BLE001 - informational only
        blas = {"error": _err(exc)}
    try:
        import threadpoolctl

        blas["threadpoolctl"] = threadpoolctl.threadpool_info()
    except ImportError:
        blas["threadpoolctl"] = "not installed"
    blas["runtime"] = _openblas_runtime()
    import scipy

    try:
        commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                                check=False, capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                               check=False, capture_output=True, text=True, timeout=10).stdout.strip() != ""
    except (OSError, subprocess.SubprocessError):
        commit, dirty = "", None
    return {
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "hostname": platform.node(),
        "cores": os.cpu_count(),
        "affinity_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "cpu_model": cpu,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas": blas,
        "env": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS",
                                               "OMP_NUM_THREADS", "MKL_NUM_THREADS")},
        "git_commit": commit,
        "git_dirty": dirty,
        "loadavg_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


# ----------------------------------------------------------------------------- rates

def best_gemm_rate(m: int, k: int, n: int, dtype=complex, min_time_s: float = 0.1) -> dict:
    """:func:`gemm_rate` with the default BLAS threads and with one thread; the faster one
    (the floor is what this machine can do at best), with both recorded."""
    multi = gemm_rate(m, k, n, dtype, min_time_s)
    with blas_threads(1) as bt:
        one = gemm_rate(m, k, n, dtype, min_time_s) if bt.active else None
    best = multi if one is None or multi["gflops"] >= one["gflops"] else one
    return best | {"threads_used": "default" if best is multi else 1,
                   "gflops_default_threads": multi["gflops"],
                   "gflops_1_thread": None if one is None else one["gflops"]}


def gemm_rate(m: int, k: int, n: int, dtype=complex, min_time_s: float = 0.2) -> dict:
    """Measured rate of numpy's (m x k) @ (k x n) product on this machine.

    Returns median seconds per product and GFLOP/s (8 flops per complex MAC, 2 per real MAC).
    """
    rng = np.random.default_rng(0)
    if np.dtype(dtype).kind == "c":
        a = rng.standard_normal((m, k)) + 1j * rng.standard_normal((m, k))
        b = rng.standard_normal((k, n)) + 1j * rng.standard_normal((k, n))
        per_mac = FLOPS_CMAC
    else:
        a, b = rng.standard_normal((m, k)), rng.standard_normal((k, n))
        per_mac = 2
    out = np.empty((m, n), dtype=a.dtype)
    t = time_per_call(lambda: np.matmul(a, b, out=out), min_time_s)
    med = float(np.median(t))
    flops = per_mac * m * k * n
    return {"shape": [m, k, n], "dtype": np.dtype(a.dtype).name, "flops": flops,
            "median_s": med, "gflops": flops / med / 1e9}


def elementwise_rates(size: int = 1 << 16) -> dict:
    """Throughput (ns per element) of the elementwise complex operations of the per-state path
    (numpy's own kernels on a ``size`` array, i.e. this machine's best case for them)."""
    rng = np.random.default_rng(1)
    z = (rng.standard_normal(size) + 1j * rng.standard_normal(size)) * 0.3
    w = rng.standard_normal(size) + 1j * rng.standard_normal(size) + 3.0
    out = np.empty_like(z)
    ops = {
        "exp": lambda: np.exp(z, out=out),
        "expm1": lambda: np.expm1(z, out=out),
        "divide": lambda: np.divide(z, w, out=out),
        "multiply": lambda: np.multiply(z, w, out=out),
        "divide_real": lambda: np.divide(z.real, w.real, out=out.real),
        "cos": lambda: np.cos(z.real, out=out.real),
    }
    return {k: float(np.median(time_per_call(f, 0.1))) / size * 1e9 for k, f in ops.items()}


# ----------------------------------------------------------------------------- tables

def seven_dof_table():
    """The lumped 7-DOF table (all modes in 0.1-15 Hz, residual correction), as the node uses."""
    from solver.modal import build_table
    from solver.models import load_model

    return build_table(load_model("full_car_7dof"))


def synthetic_table(n_modes: int = 60, seed: int = 0, like=None):
    """A random stable pole-residue table with ``n_modes`` conjugate pole pairs and the six seat
    acceleration outputs (driver/passenger x, y, z with their ISO weightings).

    For *evaluation cost* only (the numbers it gives are meaningless as comfort figures): the
    cost of the per-state path depends on the shapes (poles, outputs, inputs), not the values.
    Natural frequencies are log-spaced over 0.5-30 Hz, damping ratios 1-20 %; input geometry
    is that of ``like`` (default the 7-DOF car).
    """
    from solver.table import PoleResidueTable

    like = like or seven_dof_table()
    rng = np.random.default_rng(seed)
    fn = np.geomspace(0.5, 30.0, n_modes)
    zeta = rng.uniform(0.01, 0.2, n_modes)
    wn = 2 * np.pi * fn
    lam = -zeta * wn + 1j * wn * np.sqrt(1 - zeta**2)
    outputs = []
    for seat in ("driver_seat", "passenger_seat"):
        for axis, w in (("z", "Wk"), ("x", "Wd"), ("y", "Wd")):
            outputs.append({"name": f"{seat}.{axis}", "quantity": "acceleration",
                            "unit": "m/s^2", "location": seat, "axis": axis, "weighting": w,
                            "factor": 1.0})
    n_out, n_in = len(outputs), 4
    # acceleration per road displacement ~ wn^2 near resonance: scale residues accordingly
    r_up = (rng.standard_normal((n_modes, n_out, n_in)) + 1j * rng.standard_normal(
        (n_modes, n_out, n_in))) * (wn**2 * 0.05)[:, None, None]
    poles = np.concatenate([lam, lam.conj()])
    residues = np.concatenate([r_up, r_up.conj()])
    direct = np.zeros((3, n_out, n_in))
    return PoleResidueTable(list(like.inputs), like.input_positions_m, outputs,
                            {"source": "ride_comfort_node.bench.synthetic_table",
                             "n_modes": n_modes, "seed": seed,
                             "note": "random stable table for evaluation-cost benchmarks only"},
                            poles=poles, residues=residues, direct=direct)


def full_vehicle_table(density: float = 5.0):
    """(table, label, note): the bundled full-vehicle table if the package ships one, else one
    built now from the FE generator (``solver.fe``) at ``density`` elements/m, else None."""
    from solver import table as table_mod

    candidates = []
    default = getattr(table_mod, "default_table_path", None)
    if callable(default):
        try:
            p = default()
            if p is not None:
                candidates.append(Path(p))
        except Exception:  # noqa: BLE001, S110 - a missing bundled table is a normal state here
            pass
    data = REPO / "solver" / "data"
    candidates += sorted(p for p in data.rglob("*.npz") if "7dof" not in p.name)
    for p in candidates:
        if p.is_file():
            t = table_mod.load(p)
            if t.transient_ok:  # a pole-residue table (a tabulated one has no modes)
                return t, "full-vehicle", f"bundled table {p.relative_to(REPO)}"
    try:
        from solver.fe.generator import generate_vehicle
        from solver.fe.reduce import table_from_bdf
    except ImportError as exc:
        return None, "full-vehicle", f"no bundled table and no FE path ({exc})"
    with tempfile.TemporaryDirectory(prefix="rc-bench-fv-") as tmp:
        deck = generate_vehicle(density)
        bdf, _ = deck.write(Path(tmp) / "vehicle.bdf")
        t = table_from_bdf(bdf)
    return t, "full-vehicle", (f"no bundled table: built now by solver.fe from "
                               f"generate_vehicle(density={density:g}) ({deck.n_dof:,} DOF, "
                               f"{len(t.modes)} modes kept, {t.n_out} outputs)")


# ----------------------------------------------------------------------------- floors

def estimator_work(engine, method: str, substeps: int, h_s: float = 0.01) -> dict:
    """Floating-point work of one ``Estimator.update``, from the engine's array shapes.

    N spatial frequencies, P conjugate pole pairs and Q real poles (table, plus the appended
    weighting poles in the evolutionary form), T non-zero polynomial terms, m = 2P + Q + T
    basis columns, O outputs, I road inputs, J pseudo-excitations, K weightings of S
    sections (quasi-stationary: |W|² per frequency). Both forms: one real product
    Cᵀ·Φᵀ (2·O·I·m·2N flops; complex 8·O·I·m·N for a tabulated table's complex form) and the
    contraction (I complex MACs and |y|² per (n, o, j), 3 flops per (n, o)).
    Quasi-stationary basis: 14 flops and one division per (n, pair), 4 and one per (n, real
    pole) (complex form: 6 and one per (n, pole)); |W|²: 9 flops and one division per
    (n, k, section). Evolutionary, per sub-step of h_s and (n, pole): the quotient
    (12 flops, one division) and the state update (12 flops); 4 cos/sin per n and 3 per pole;
    then 4 flops per (n, pair) for the basis. ``divide_real`` counts real divisions, ``cos``
    real cos/sin/exp (the series used at a few points near resonance is left out).
    """
    from solver.frf import RealForm

    form = engine.form
    n = int(engine.n.size)
    o, i = (int(x) for x in engine.shape)
    jj = int(engine.xr.shape[1])
    real = isinstance(form, RealForm)
    n_direct = len(form.direct_powers)
    if real:
        p, q = int(form.pair_poles.size), int(form.real_poles.size)
        r = 2 * p + q
    else:
        r = int(form.poles.size)
        p, q = 0, r
    m = r + n_direct
    flops = (8 * i + 3) * n * o * jj + 3 * n * o
    macs = n * o * i * jj
    div = trig = 0
    if real:
        flops += 2 * o * i * m * 2 * n
    else:
        flops += 8 * o * i * m * n
        macs += n * m * o * i
    if method == "quasi-stationary":
        if real:
            flops += 14 * n * p + 4 * n * q
            div += n * (p + q)
        else:
            flops += 6 * n * r
            div += n * r
        secs = engine._sections
        k_w = int(secs.shape[0])
        s_w = int(secs.shape[1]) if k_w else 0
        flops += 9 * n * k_w * s_w
        div += n * k_w * s_w
    else:
        flops += substeps * 24 * n * r + 4 * n * p
        div += substeps * n * r
        trig += substeps * (4 * n + 3 * r)
    return {"N": n, "r": r, "pairs": p, "real_poles": q, "O": o, "I": i, "J": jj,
            "direct_terms": n_direct, "real_form": real, "complex_macs": macs, "flops": flops,
            "divide_real": div, "cos": trig}


def floor_seconds(work: dict, gflops: float, elem_ns: dict) -> float:
    """Work at this machine's measured rates: flops at the GEMM rate, plus each elementwise
    transcendental/division at numpy's measured per-element throughput."""
    t = work["flops"] / (gflops * 1e9)
    for op in ("exp", "expm1", "divide", "divide_real", "cos"):
        t += work.get(op, 0) * elem_ns.get(op, 0.0) * 1e-9
    return t


# ----------------------------------------------------------------------------- cases

def case_gemm(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """Reference matrix-multiply rates (the floors use the same-shape ones, measured in the cases)."""
    big = gemm_rate(512, 512, 512, complex)
    big_r = gemm_rate(1024, 1024, 1024, float)
    ctx["elem_ns"] = elementwise_rates()
    ctx["peak_complex_gflops"] = big["gflops"]
    ctx["peak_real_gflops"] = big_r["gflops"]
    return [
        entry("gemm/complex/512", **{k: big[k] for k in ("median_s",)}, p99_s=None,
              metrics={"gflops": big["gflops"], "shape": big["shape"]}),
        entry("gemm/real/1024", median_s=big_r["median_s"], p99_s=None,
              metrics={"gflops": big_r["gflops"], "shape": big_r["shape"]}),
        entry("gemm/elementwise", median_s=None, p99_s=None,
              metrics={"ns_per_element": ctx["elem_ns"], "array_size": 1 << 16}),
    ]


def _ensure_rates(ctx):
    if "elem_ns" not in ctx:
        ctx["elem_ns"] = elementwise_rates()


def state_stream(n_states: int, dt_s: float = 0.01, v0: float = 5.0, a: float = 1.0):
    """(t, v, a) of a steady start-up at ``a`` m/s² sampled at 1/dt_s Hz."""
    t = dt_s * np.arange(1, n_states + 1)
    return t, v0 + a * t, np.full(n_states, a)


def _stepper(est, t, v, a):
    """A callable feeding the next state of (t, v, a) to ``est.update`` on each call."""
    it = iter(range(t.size))

    def one():
        i = next(it)
        est.update(t[i], v[i], a[i])

    return one


def case_estimator(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """Per-state cost of ``Estimator.update`` against the physical floor (compiled kernels,
    and the numpy reference path on the bundled table), and the fixed overhead per call."""
    from solver.road import Road

    _ensure_rates(ctx)
    road = Road.from_class("A")
    tables = [("7dof", seven_dof_table(), "lumped 7-DOF table (solver.modal.build_table)")]
    out = []
    if any(cfg.wants(f"estimator/{m}/full-vehicle") for m in ("quasi-stationary", "evolutionary")):
        try:
            fv, label, note = full_vehicle_table()
        except Exception as exc:  # noqa: BLE001
            fv, label, note = None, "full-vehicle", f"building it failed: {_err(exc)}"
        if fv is None:
            out.append(unavailable("estimator/full-vehicle", note))
        else:
            tables.append((label, fv, note))
    tables.append(("synthetic-60-mode", synthetic_table(),
                   ("random stable 60-mode pole-residue table, six seat outputs "
                   "(evaluation cost only)")))
    dt = 0.01
    runs = [(method, tname, table, tnote, n_freq, "auto")
            for method in ("quasi-stationary", "evolutionary")
            for tname, table, tnote in tables for n_freq in (256, 512)]
    # the pure-numpy reference path beside the compiled one, on the bundled table
    runs += [(method, tname, table, tnote, 256, "numpy")
             for method in ("quasi-stationary", "evolutionary")
             for tname, table, tnote in tables if tname == "full-vehicle"]
    for method, tname, table, tnote, n_freq, backend in runs:
        name = f"estimator/{method}/{tname}/N{n_freq}" + ("/numpy" if backend == "numpy" else "")
        if not cfg.wants(name):
            continue
        try:
            out.append(_estimator_case(name, cfg, ctx, road, method, table, tnote, n_freq,
                                       backend, dt))
        except Exception as exc:  # noqa: BLE001
            out.append(unavailable(name, _err(exc), "error"))
    for label in ("cold", "cached"):
        name = f"estimator/compile/{label}"
        if cfg.wants(name):
            ctx.setdefault("_numba_cache", tempfile.mkdtemp(prefix="rc-bench-numba-"))
            out.append(_compile_case(name, ctx["_numba_cache"]))
    if "_numba_cache" in ctx:
        shutil.rmtree(ctx.pop("_numba_cache"), ignore_errors=True)
    for method in ("quasi-stationary", "evolutionary"):
        name = f"estimator/overhead/{method}"
        fv = [t for t in tables if t[0] == "full-vehicle"]
        if not fv or not cfg.wants(name):
            continue
        try:
            out.append(_overhead_case(name, cfg, road, method, fv[0][1], dt))
        except Exception as exc:  # noqa: BLE001
            out.append(unavailable(name, _err(exc), "error"))
    return out


def _estimator_case(name, cfg, ctx, road, method, table, tnote, n_freq, backend, dt) -> dict:
    """One estimator case: per-state median against the physical floor of the same run."""
    from solver.estimator import Estimator, EstimatorConfig

    est = Estimator(table, road, EstimatorConfig(method=method, n_frequencies=n_freq,
                                                 backend=backend))
    t, v, a = state_stream(cfg.n_states + 5, dt)
    samples = time_calls(_stepper(est, t, v, a), cfg.n_states, warmup=5)
    eng = est._engine
    nsub = max(1, int(np.ceil(dt / est.config.max_substep_s - 1e-9)))
    work = estimator_work(eng, method, nsub, dt / nsub)
    n, r = work["N"], work["r"]
    k = work["O"] * work["I"]
    # this machine's rate for the same-shape product: real (O·I x m) @ (m x 2N) on the real
    # form, else complex (O·I x m) @ (m x N)
    m_cols = r + work["direct_terms"]
    g = (best_gemm_rate(k, m_cols, 2 * n, float) if work["real_form"]
         else best_gemm_rate(k, m_cols, n, complex))
    floor = floor_seconds(work, g["gflops"], ctx["elem_ns"])
    peak = ctx.get("peak_real_gflops")
    st = stats(samples)
    return entry(
        name, **st, baseline="physical floor (same run)", floor_s=floor,
        ratio_to_baseline=st["median_s"] / floor,
        params={"table": tnote, "outputs": list(est.output_names), "backend": est.backend,
                "n_frequencies": n_freq, "state_interval_s": dt,
                "substeps_per_state": nsub if method == "evolutionary" else 0,
                "poles_incl_weighting": r, "outputs_x_inputs": k},
        metrics={"work": work, "same_shape_gemm": g,
                 "floor_at_peak_gemm_s": (work["flops"] / (peak * 1e9) if peak else None),
                 "states_per_s": 1.0 / st["median_s"]})


_COMPILE_CHILD = r"""
import json, time
import solver.comfort, solver.weighting  # imports are not what is measured
from solver import kernels
from solver.estimator import Estimator, EstimatorConfig
from solver.road import Road
from solver.table import default_table_path, load
t, r = load(default_table_path()), Road.from_class("A")
out = {"backend": "numba" if kernels.NUMBA else "numpy"}
for m in ("quasi-stationary", "evolutionary"):
    t0 = time.perf_counter()
    Estimator(t, r, EstimatorConfig(m, 64)).update(0.0, 5.0, 1.0)
    out[m] = time.perf_counter() - t0
print("BENCH-JSON " + json.dumps(out))
"""


def _compile_case(name, cache_dir) -> dict:
    """First-call cost of the compiled kernels in a fresh process: with an empty numba cache
    ("cold": compilation) and then with the cache it left ("cached": loading)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    cp = subprocess.run([sys.executable, "-c", _COMPILE_CHILD], check=False, capture_output=True,
                        text=True, timeout=900, env=env)
    line = [ln for ln in cp.stdout.splitlines() if ln.startswith("BENCH-JSON ")]
    if cp.returncode or not line:
        tail = (cp.stderr.strip().splitlines() or ["no output"])[-1]
        return unavailable(name, f"child exited {cp.returncode}: {tail}", "error")
    info = json.loads(line[0][len("BENCH-JSON "):])
    total = info["quasi-stationary"] + info["evolutionary"]
    return entry(name, median_s=total, p99_s=None, repeats=1,
                 params={"note": "estimator construction (kernel warm-up) and first state of "
                                 "each form, bundled table, N = 64, fresh process, "
                                 "NUMBA_CACHE_DIR " + ("empty" if name.endswith("cold")
                                                       else "as left by the cold run")},
                 metrics=info)


def _overhead_case(name, cfg, road, method, table, dt) -> dict:
    """Fixed cost per state: medians at N = 32 ... 512 and the intercept of their line."""
    from solver.estimator import Estimator, EstimatorConfig

    sizes = (32, 64, 128, 256, 512)
    meds = []
    for n_freq in sizes:
        est = Estimator(table, road, EstimatorConfig(method=method, n_frequencies=n_freq))
        t, v, a = state_stream(cfg.n_states + 5, dt)
        meds.append(float(np.median(time_calls(_stepper(est, t, v, a), cfg.n_states,
                                               warmup=5))))
    slope, intercept = np.polyfit(np.array(sizes, float), np.array(meds), 1)
    resid = np.array(meds) - (slope * np.array(sizes) + intercept)
    return entry(name, median_s=float(intercept), p99_s=None, repeats=len(sizes),
                 params={"n_frequencies": list(sizes), "table": "bundled full-vehicle table",
                         "note": "median_s = intercept of the per-state median against N "
                                 "(least squares): the fixed overhead of a call"},
                 metrics={"medians_s": meds, "per_frequency_s": float(slope),
                          "max_fit_residual_s": float(np.abs(resid).max()),
                          "target_s": 10e-6})


def frf_work(table, n_freq: int) -> dict:
    """Work of ``PoleResidueTable.frf`` at n_freq frequencies: one real (2F x m) @ (m x O·I)
    product, m = 2·pairs + real poles + polynomial terms, plus building Φ (about 14 flops per
    pair and f)."""
    m, oi = table.form.coef.shape
    flops = 2 * (2 * n_freq) * m * oi + 14 * n_freq * table.form.pair_poles.size
    return {"F": n_freq, "m": m, "OI": oi, "flops": flops}


def case_frf(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """One state of a 60-mode table: all outputs x 4 inputs at 512 frequencies (issue 3: < 50 us),
    with the default BLAS threads and with one thread."""
    table = synthetic_table()
    f = np.geomspace(0.011, 2.83, 512) * 20.0  # f = v n at 20 m/s over the road band, Hz
    work = frf_work(table, f.size)
    g = best_gemm_rate(2 * f.size, work["m"], work["OI"], float)
    floor = work["flops"] / (g["gflops"] * 1e9)
    out = []
    for label, threads in (("default-threads", None), ("1-thread", 1)):
        name = f"frf/60-mode/F512/{label}"
        if not cfg.wants(name):
            continue
        with blas_threads(threads or 0) if threads else _nullcontext():
            samples = time_per_call(lambda: table.frf(f), 0.05 if cfg.quick else 0.3,
                                    repeats=20 if cfg.quick else 60)
        st = stats(samples)
        out.append(entry(name, **st, baseline="physical floor (same run)", floor_s=floor,
                         ratio_to_baseline=st["median_s"] / floor, target_s=50e-6,
                         meets_target=bool(st["median_s"] < 50e-6),
                         params={"modes": table.form.pair_poles.size, "poles": table.n_poles,
                                 "outputs": table.n_out, "inputs": table.n_in,
                                 "frequencies": f.size, "blas_threads": threads or "default",
                                 "note": "synthetic random stable 60-mode table (evaluation "
                                         "cost); median of batches of back-to-back calls"},
                         metrics={"work": work, "same_shape_real_gemm": g}))
    return out


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def case_batch(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """The paper's run: transient PSD (151 times) by both PEM forms vs Monte Carlo, one run."""
    from solver import montecarlo, paper, pem
    from solver.modal import build_table
    from solver.models import load_model
    from solver.profile import constant_acceleration
    from solver.road import Road

    model = load_model("full_car_7dof")
    names = list(paper.response_names(model))
    table = build_table(model.select(names))
    road = Road.from_class("A")
    dur = 3.0 if cfg.quick else 15.0
    profile = constant_acceleration(0.0, 2.0, dur, 0.1)
    n = pem.spatial_grid(road, 256)
    settings = {"model": model.name, "responses": names, "road_class": "A",
                "profile": f"0 -> {2 * dur:g} m/s at 2 m/s^2 over {dur:g} s, "
                           f"{profile.t_s.size} time points",
                "n_frequencies": n.size, "mc_samples": cfg.n_mc, "mc_dt_s": 1e-3,
                "evolutionary_max_substep_s": 0.01}
    out = []
    reps = 3 if cfg.quick else 15
    res = {}
    for method in pem.METHODS:
        samples = time_calls(lambda m=method: pem.transient_psd(table, road, profile, n, m),
                             reps, warmup=1)
        res[method] = stats(samples)
    t0 = time.perf_counter()
    mc = montecarlo.simulate(model, road, profile, cfg.n_mc, 1e-3, 0, names, weighted=False)
    mc_s = time.perf_counter() - t0
    out.append(entry("batch/monte-carlo", median_s=mc_s, p99_s=None, repeats=1,
                     params=settings | {"note": "run once (too slow to repeat)"},
                     metrics={"max_rel_std_error": float(np.max(mc.rel_error[1:]))}))
    targets = {"quasi-stationary": 1e-3, "evolutionary": 1 / 20}
    for method in pem.METHODS:
        st = res[method]
        ratio = st["median_s"] / mc_s
        out.append(entry(f"batch/{method}", **st, baseline="batch/monte-carlo",
                         ratio_to_baseline=ratio, target_ratio=targets[method],
                         meets_target=bool(ratio <= targets[method]), paper_ratio=0.096,
                         params=settings))
    return out


def _bag(quick: bool) -> Path | None:
    """The 230 s urban stop-and-go log for the full run (start-up costs of the sinks, ~0.4 s,
    would dominate a 15 s log), the paper's 15 s run for --quick."""
    p = REPO / "bags" / ("paper_accel_0_30.mcap" if quick else "urban_stop_and_go")
    return p if p.exists() else None


def case_replay(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """States per second and x real time of the offline replay, logging off / MCAP / Rerun / both."""
    try:
        from ride_comfort_node.replay import replay
    except ImportError as exc:
        return [unavailable("replay", f"ride_comfort_node.replay not importable: {exc}")]
    log = _bag(cfg.quick)
    if log is None:
        return [unavailable("replay", "bundled drive log not found in bags/")]
    out = []
    reps = 1 if cfg.quick else 3
    from ride_comfort_node.params import NodeParams

    # the default (evolutionary) form with each sink combination, and the quasi-stationary
    # form without sinks
    variants = (("off", False, False, None), ("off/quasi-stationary", False, False,
                                               "quasi-stationary"),
                ("mcap", True, False, None), ("rerun", False, True, None),
                ("mcap+rerun", True, True, None))
    base = None
    with tempfile.TemporaryDirectory(prefix="rc-bench-") as tmp:
        for label, with_mcap, with_rr, method in variants:
            name = f"replay/{label}"
            if not cfg.wants(name):
                continue
            params = NodeParams(method=method) if method else NodeParams()
            try:
                walls, loops, res = [], [], None
                for k in range(reps + 1):  # first run warms up (imports, table build)
                    mc = Path(tmp) / f"out_{k}.mcap" if with_mcap else None
                    rr = Path(tmp) / f"out_{k}.rrd" if with_rr else None
                    t0 = time.perf_counter()
                    res = replay(log, out_mcap=mc, rrd=rr, params=params)
                    wall = time.perf_counter() - t0
                    if k:
                        walls.append(wall)
                        loops.append(res.elapsed_s)
                states = int(res.t_s.size)
                st = stats(walls)
                loop_med = float(np.median(loops))
                e = entry(name, **st,
                          params={"log": str(log.relative_to(REPO)), "states": states,
                                  "method": params.method,
                                  "log_duration_s": res.duration_s, "mcap": with_mcap,
                                  "rerun": "save .rrd" if with_rr else False,
                                  "note": "median_s = whole call (read log, build, loop, close "
                                          "sinks); loop = the replay loop only"},
                          metrics={"states_per_s": states / loop_med,
                                   "x_real_time_loop": res.duration_s / loop_med,
                                   "x_real_time_end_to_end": res.duration_s / st["median_s"],
                                   "loop_median_s": loop_med})
                if label == "off":
                    base = e
                elif base is not None and method is None:
                    e["baseline"] = "replay/off"
                    e["ratio_to_baseline"] = st["median_s"] / base["median_s"]
                out.append(e)
            except Exception as exc:  # noqa: BLE001
                out.append(unavailable(name, _err(exc), "error"))
    return out


def case_latency(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """Publish -> metric latency over real DDS (node in a child process)."""
    try:
        from ride_comfort_node.latency import measure_latency
    except ImportError as exc:
        return [unavailable("latency", f"ride_comfort_node.latency not importable: {exc}")]
    out = []
    rates = (100.0,) if cfg.quick else (100.0, 1000.0)
    for rate in rates:
        name = f"latency/{rate:g}Hz"
        if not cfg.wants(name):
            continue
        try:
            r = measure_latency(rate, cfg.latency_duration_s)
            if r.received == 0:
                out.append(unavailable(name, f"no metric received of {r.published} published "
                                       f"({r.settings})", "error"))
                continue
            out.append(entry(name, median_s=r.p50_s, p99_s=r.p99_s, repeats=r.received,
                             params={"rate_hz": rate, "duration_s": r.duration_s,
                                     **{k: str(v) for k, v in r.settings.items()}},
                             metrics={"published": r.published, "received": r.received,
                                      "drop_fraction": r.drop_fraction, "max_s": r.max_s},
                             target_p99_s=5e-3 if rate == 100 else None))
        except Exception as exc:  # noqa: BLE001
            out.append(unavailable(name, _err(exc), "error"))
    return out


_FE_CHILD = r"""
import json, sys, time
density, path = float(sys.argv[1]), sys.argv[2]
out = {}
def hwm_mb():
    # VmHWM: this process's own peak RSS (ru_maxrss would include the parent's, copied at fork)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return None
t0 = time.perf_counter()
from solver.fe.generator import generate_vehicle
deck = generate_vehicle(density)
bdf, _ = deck.write(path)
out["dof"] = deck.n_dof
out["grids"] = deck.n_grids
out["elements"] = deck.n_elements
del deck
out["generate_s"] = time.perf_counter() - t0
out["rss_after_generate_mb"] = hwm_mb()
try:
    from solver.fe.reduce import model_from_bdf
    from solver.fe.stages import StageLog
    from solver.modal import build_table
    log = StageLog()
    t0 = time.perf_counter()
    model, fe, modes = model_from_bdf(bdf, stages=log)
    with log.stage("table"):
        table = build_table(model, band_hz=(0.1, 15.0), residual=True)
    out["table_s"] = time.perf_counter() - t0
    out["stages"] = log.as_dict()["stages"]
    out["eigen"] = {k: v for k, v in modes.info.items() if not isinstance(v, float) or k.startswith("t_")}
    if fe.n_free <= 60000:
        # cross-check: ARPACK (scipy eigsh) on the same pencil, told the count
        from solver.fe.eigen import solve_modes
        ref = solve_modes(fe.K, fe.M, 30.0, solver="arpack", n_below=len(modes.freq_hz))
        n = min(len(ref.freq_hz), len(modes.freq_hz))
        out["arpack_cross_check"] = {
            "modes": [len(modes.freq_hz), len(ref.freq_hz)],
            "max_rel_freq_diff": float(max(abs(a - b) / max(b, 1e-3) for a, b in
                                           zip(modes.freq_hz[:n], ref.freq_hz[:n])))}
    del model, fe, modes
    out["poles_kept"] = int(table.n_poles)
    out["modes_kept"] = len(table.modes)
    out["outputs"] = int(table.n_out)
    out["modes_total"] = table.provenance.get("modes_total")
except Exception as exc:
    out["table_error"] = f"{type(exc).__name__}: {exc}"
out["peak_rss_mb"] = hwm_mb()
print("BENCH-JSON " + json.dumps(out))
"""


def build_stage_row(info: dict) -> dict:
    """One row of the FE build stage table (README, docs/PERFORMANCE.md) from a
    ``build/fe/*`` case's metrics: DOF, seconds per stage, total, peak RSS (GB)."""
    st = info.get("stages", {})
    sec = lambda k: st.get(k, {}).get("s")  # noqa: E731
    row = {"dof": info.get("dof"), "read_s": sec("read"), "assemble_s": sec("assemble"),
           "factor_s": sec("factor"), "lanczos_s": sec("lanczos"),
           "reduce_s": (sec("reduce") or 0.0) + (sec("table") or 0.0),
           "total_s": info.get("table_s"),
           "peak_rss_gb": None if info.get("peak_rss_mb") is None
           else info["peak_rss_mb"] / 1024}
    return row


def case_build(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """Table build: lumped models (in process, repeated) and the FE generator (subprocess each,
    so its peak RSS is its own)."""
    from solver.modal import build_table
    from solver.models import load_model

    out = []
    base = None
    for mname in ("quarter_car", "full_car_7dof"):
        name = f"build/lumped/{mname}"
        if not cfg.wants(name):
            continue
        model = load_model(mname)
        samples = time_calls(lambda m=model: build_table(m), 5 if cfg.quick else 30, 1)
        t = build_table(model)
        e = entry(name, **stats(samples), params={"dof": model.ndof},
                  metrics={"modes_kept": len(t.modes), "poles_kept": t.n_poles,
                           "outputs": t.n_out})
        if mname == "full_car_7dof":
            base = e
        out.append(e)
    try:
        import solver.fe.generator  # noqa: F401
    except ImportError as exc:
        out.append(unavailable("build/fe", f"solver.fe.generator not importable: {exc}"))
        return out
    with tempfile.TemporaryDirectory(prefix="rc-bench-fe-") as tmp:
        for d in cfg.densities:
            name = f"build/fe/density{d:g}"
            if not cfg.wants(name):
                continue
            t0 = time.perf_counter()
            try:
                cp = subprocess.run([sys.executable, "-c", _FE_CHILD, str(d),
                                     str(Path(tmp) / f"vehicle_{d:g}.bdf")],
                                    check=False, capture_output=True, text=True,
                                    timeout=cfg.fe_timeout_s, cwd=str(REPO))
            except subprocess.TimeoutExpired:
                out.append(unavailable(name, f"timed out after {cfg.fe_timeout_s:g} s", "error"))
                continue
            wall = time.perf_counter() - t0
            line = [ln for ln in cp.stdout.splitlines() if ln.startswith("BENCH-JSON ")]
            if cp.returncode or not line:
                tail = (cp.stderr.strip().splitlines() or ["no output"])[-1]
                out.append(unavailable(name, f"child exited {cp.returncode}: {tail}", "error"))
                continue
            info = json.loads(line[0][len("BENCH-JSON "):])
            if "stages" in info:
                info["stage_row"] = build_stage_row(info)
            e = entry(name, median_s=wall, p99_s=None, repeats=1,
                      params={"density_per_m": d, "note": "one run in a fresh subprocess "
                              "(wall time includes interpreter start and imports)"},
                      metrics=info)
            if "table_error" in info:
                e["status"] = "partial"
                e["reason"] = "generator ran; FE table build failed: " + info["table_error"]
            elif base is not None:
                e["baseline"] = "build/lumped/full_car_7dof"
                e["ratio_to_baseline"] = wall / base["median_s"]
            out.append(e)
    return out


def case_fleet(cfg: BenchConfig, ctx: dict) -> list[dict]:
    """``ride-comfort fleet``: 2 local workers vs 1, overhead per log (fleet_bench)."""
    from ride_comfort_node.fleet_bench import case_fleet as run

    return run(cfg, ctx)


CASES = {
    "gemm": case_gemm,
    "estimator": case_estimator,
    "frf": case_frf,
    "batch": case_batch,
    "replay": case_replay,
    "latency": case_latency,
    "build": case_build,
    "fleet": case_fleet,
}


def run_suite(config: BenchConfig = BenchConfig(), log=print) -> dict:
    """Run the selected cases; returns the plain-JSON result (see module docstring)."""
    t_start = time.perf_counter()
    result = {"format": FORMAT, "version": VERSION, "quick": config.quick,
              "command": "ride-comfort bench" + (" --quick" if config.quick else ""),
              "machine": machine_info(), "cases": []}
    ctx: dict = {}
    for group, fn in CASES.items():
        if not config.wants_group(group):
            continue
        t0 = time.perf_counter()
        log(f"[bench] {group} ...")
        try:
            entries = fn(config, ctx)
        except Exception as exc:  # noqa: BLE001 - one broken case must not hide the others
            entries = [unavailable(group, _err(exc), "error")]
        gc.collect()
        for e in entries:
            log("[bench]   " + _one_line(e))
        result["cases"].extend(entries)
        log(f"[bench] {group} done in {time.perf_counter() - t0:.1f} s")
    result["machine"]["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    result["elapsed_s"] = time.perf_counter() - t_start
    return result


# ----------------------------------------------------------------------------- output

def _fmt_s(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if x < 1e-3:
        return f"{x * 1e6:.1f} µs"
    if x < 1:
        return f"{x * 1e3:.2f} ms"
    return f"{x:.2f} s"


def _fmt_ratio(x) -> str:
    if x is None:
        return "-"
    if x < 0.01:
        return f"{x:.2e}"
    return f"{x:.2f}"


def _note(e: dict) -> str:
    m = e.get("metrics", {})
    g = e["group"]
    if e["status"] != "ok" and e.get("reason"):
        return e["reason"]
    if g == "gemm":
        if "gflops" in m:
            return f"{m['gflops']:.1f} GFLOP/s, shape {m['shape']}"
        return ", ".join(f"{k} {v:.2f} ns/elt" for k, v in m.get("ns_per_element", {}).items())
    if g == "estimator" and "quasi-stationary" in m:
        return (f"{m['backend']}: first state {m['quasi-stationary']:.2f} s quasi-stationary, "
                f"{m['evolutionary']:.2f} s evolutionary (construction included)")
    if g == "estimator" and "per_frequency_s" in m:
        return (f"fixed overhead per call (intercept over N = "
                f"{', '.join(str(x) for x in e['params']['n_frequencies'])}); "
                f"{m['per_frequency_s'] * 1e9:.0f} ns per frequency; target ≤ 10 µs: "
                f"{'met' if e['median_s'] <= 10e-6 else 'NOT met'}")
    if g == "estimator":
        w = m["work"]
        return (f"{e['params'].get('backend', 'numpy')}; "
                f"{m['states_per_s']:,.0f} states/s; N={w['N']} r={w['r']} O·I={w['O'] * w['I']}"
                f"{' real form' if w.get('real_form') else ''}: "
                f"{w['flops'] / 1e6:.2f} MFLOP; GEMM {m['same_shape_gemm']['gflops']:.1f} GFLOP/s")
    if g == "frf":
        w = m["work"]
        return (f"target < 50 µs: {'met' if e['meets_target'] else 'NOT met'}; "
                f"{w['flops'] / 1e6:.2f} MFLOP; real GEMM "
                f"{m['same_shape_real_gemm']['gflops']:.1f} GFLOP/s")
    if g == "batch":
        if "target_ratio" in e:
            return (f"ratio to MC {e['ratio_to_baseline']:.2e} (target ≤ {e['target_ratio']:g}, "
                    f"{'met' if e['meets_target'] else 'NOT met'}; paper 0.096)")
        return f"N = {e['params']['mc_samples']}, run once"
    if g == "replay":
        return (f"{m['states_per_s']:,.0f} states/s, {m['x_real_time_loop']:,.0f}x real time "
                f"(loop), {m['x_real_time_end_to_end']:,.0f}x end to end")
    if g == "fleet":
        if "speedup" in m:
            return (f"speedup {m['speedup']:.2f}x over 1 worker (target ≥ 1.8: "
                    f"{'met' if e['meets_target'] else 'NOT met'}), {m['logs_per_s']:.1f} logs/s")
        if "logs_per_s" in m:
            return f"{e['params']['logs']} logs, {m['logs_per_s']:.1f} logs/s, {m['states_per_s']:,.0f} states/s"
        return (f"overhead {e['ratio_to_baseline']:.2%} of the urban replay (target ≤ 5 %: "
                f"{'met' if e['meets_target'] else 'NOT met'})")
    if g == "latency":
        return (f"received {m['received']}/{m['published']}, drops "
                f"{m['drop_fraction']:.2%}, max {_fmt_s(m['max_s'])}")
    if g == "build":
        if "dof" in m:
            s = f"{m['dof']:,} DOF, generate {m['generate_s']:.1f} s"
            if "modes_kept" in m:
                s += f", table {m['table_s']:.1f} s, {m['modes_kept']} modes kept"
            r = m.get("stage_row")
            if r:
                s += (f" (assemble {r['read_s'] + r['assemble_s']:.1f} s incl. read, factor "
                      f"{r['factor_s']:.1f} s, Lanczos {r['lanczos_s']:.1f} s, reduce "
                      f"{r['reduce_s']:.1f} s)")
            return s + f", peak RSS {m['peak_rss_mb']:.0f} MB"
        return f"{e['params']['dof']} DOF, {m['modes_kept']} modes kept, {m['outputs']} outputs"
    return ""


def _one_line(e: dict) -> str:
    if e["status"] not in ("ok", "partial"):
        return f"{e['case']}: {e['status']}: {e.get('reason')}"
    return (f"{e['case']}: median {_fmt_s(e.get('median_s'))}, p99 {_fmt_s(e.get('p99_s'))}, "
            f"ratio {_fmt_ratio(e.get('ratio_to_baseline'))}  {_note(e)}")


def to_markdown(result: dict) -> str:
    """The README's performance table (and machine line) from a suite result."""
    m = result["machine"]
    rt = m["blas"].get("runtime", {})
    lines = [
        (f"Measured {m['date_utc']} on {m['cores']} cores ({m['cpu_model']}), Python "
        f"{m['python']}, numpy {m['numpy']} with {m['blas'].get('name')} "
        f"{m['blas'].get('version')} (core {rt.get('corename', '?')}, "
        f"{rt.get('num_threads', '?')} threads; OPENBLAS_CORETYPE="
        f"{m['env'].get('OPENBLAS_CORETYPE') or 'unset'}), commit {m['git_commit']}"
        f"{' (dirty tree)' if m.get('git_dirty') else ''}; load average "
        f"{', '.join(f'{x:.1f}' for x in (m.get('loadavg_start') or [])[:1])} at start, "
        f"{', '.join(f'{x:.1f}' for x in (m.get('loadavg_end') or [])[:1])} at end (shared machine)."),
        "",
        (f"Reproduce: `{result['command']} --json bench.json --markdown bench.md` "
        f"({'quick' if result['quick'] else 'full'} run, {result['elapsed_s']:.0f} s)."),
        "",
        "| case | median | p99 | baseline | ratio | notes |",
        "|---|---:|---:|---|---:|---|",
    ]
    for e in result["cases"]:
        ok = e["status"] in ("ok", "partial")
        base = e.get("baseline") or "-"
        if base.startswith("physical floor"):
            base = f"floor {_fmt_s(e.get('floor_s'))}"
        lines.append(
            f"| `{e['case']}` | {_fmt_s(e.get('median_s')) if ok else e['status']} | "
            f"{_fmt_s(e.get('p99_s')) if ok else '-'} | {base} | "
            f"{_fmt_ratio(e.get('ratio_to_baseline'))} | {_note(e).replace('|', '/')} |")
    lines += [
        "",
        ("Ratio: median / baseline measured in the same run. *floor*: the floating-point work "
        "of the call (counted from the array shapes) at this machine's measured rate for a "
        "matrix product of the same shape plus numpy's measured per-element cost of each "
        "exp/expm1/division; ratio = how far the call is from that floor."),
    ]
    return "\n".join(lines) + "\n"


def write_json(result: dict, path) -> None:
    Path(path).write_text(json.dumps(result, indent=2, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
