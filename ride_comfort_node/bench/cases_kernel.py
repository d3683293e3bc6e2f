"""Benchmark cases of the kernels: GEMM rates, the estimator per state (compiled and numpy paths,
fixed overhead, first-call compile cost), the FRF of one state."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

from ride_comfort_node.bench import compile_child
from ride_comfort_node.bench.config import BenchConfig
from ride_comfort_node.bench.machine import blas_threads
from ride_comfort_node.bench.rates import (
    best_gemm_rate,
    elementwise_rates,
    estimator_work,
    floor_seconds,
    frf_work,
    gemm_rate,
)
from ride_comfort_node.bench.tables import full_vehicle_table, seven_dof_table, synthetic_table
from ride_comfort_node.bench.timing import (
    describe_error,
    entry,
    stats,
    time_calls,
    time_interleaved,
    time_per_call,
    unavailable,
)
from solver.estimator import Estimator, EstimatorConfig
from solver.kernels import is_linear_chord, speed_coefficients, step_plan, sub_geometry
from solver.road import Road

__all__ = ["case_estimator", "case_frf", "case_gemm", "state_stream"]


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
    _ensure_rates(ctx)
    road = Road.from_class("A")
    tables = [("7dof", seven_dof_table(), "lumped 7-DOF table (solver.modal.build_table)")]
    out = []
    # the bundled table serves the full-vehicle cases and the overhead fit
    if any(cfg.wants_group(f"estimator/{m}/full-vehicle")
           or cfg.wants_group(f"estimator/overhead/{m}")
           for m in ("quasi-stationary", "evolutionary")):
        try:
            fv, label, note = full_vehicle_table()
        except Exception as exc:  # noqa: BLE001
            fv, label, note = None, "full-vehicle", f"building it failed: {describe_error(exc)}"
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
            out.append(unavailable(name, describe_error(exc), "error"))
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
            out.append(unavailable(name, describe_error(exc), "error"))
    return out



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
        with blas_threads(threads or 0) if threads else contextlib.nullcontext():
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


def _estimator_case(name, cfg, ctx, road, method, table, tnote, n_freq, backend, dt) -> dict:
    """One estimator case: per-state median against the physical floor of the same run."""
    est = Estimator(table, road, EstimatorConfig(method=method, n_frequencies=n_freq,
                                                 backend=backend))
    t, v, a = state_stream(cfg.n_states + 5, dt)
    samples = time_calls(_stepper(est, t, v, a), cfg.n_states, warmup=5)
    eng = est._engine
    # the sub-steps the kernel takes between two states of the stream (solver.kernels.step_plan)
    c = speed_coefficients(dt, v[0], v[1], a[0], a[1], True)
    nsub, corrected = step_plan(dt, c[1], c[2], c[3], est.config.max_substep_s,
                                float(eng.two_pi_n.max()))
    quartic = corrected and not is_linear_chord(*sub_geometry(dt, *c, 0, nsub)[2:],
                                                float(eng.two_pi_n.max()))
    work = estimator_work(eng, method, nsub, dt / nsub, corrected, quartic)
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
                "corrected_steps": bool(corrected) if method == "evolutionary" else False,
                "poles_incl_weighting": r, "outputs_x_inputs": k},
        metrics={"work": work, "same_shape_gemm": g,
                 "floor_at_peak_gemm_s": (work["flops"] / (peak * 1e9) if peak else None),
                 "states_per_s": 1.0 / st["median_s"]})


def _compile_case(name, cache_dir) -> dict:
    """First-call cost of the compiled kernels in a fresh process: with an empty numba cache
    ("cold": compilation) and then with the cache it left ("cached": loading)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    cp = subprocess.run([sys.executable, "-m", compile_child.__name__], check=False, capture_output=True,
                        text=True, timeout=900, env=env)
    line = [ln for ln in cp.stdout.splitlines() if ln.startswith(compile_child.PREFIX)]
    if cp.returncode or not line:
        tail = (cp.stderr.strip().splitlines() or ["no output"])[-1]
        return unavailable(name, f"child exited {cp.returncode}: {tail}", "error")
    info = json.loads(line[0][len(compile_child.PREFIX):])
    total = info["quasi-stationary"] + info["evolutionary"]
    return entry(name, median_s=total, p99_s=None, repeats=1,
                 params={"note": "estimator construction (kernel warm-up) and first state of "
                                 "each form, bundled table, N = 64, fresh process, "
                                 "NUMBA_CACHE_DIR " + ("empty" if name.endswith("cold")
                                                       else "as left by the cold run")},
                 metrics=info)


def _overhead_case(name, cfg, road, method, table, dt) -> dict:
    """Fixed cost per state: per-state medians at N = 32 ... 512, timed in interleaved blocks
    (`time_interleaved`: the VM's speed drift reaches all sizes alike), and the intercept of
    their least-squares line over N ≤ 256. At N = 512 the per-state arrays (~1.5 kB per
    frequency quasi-stationary, ~2.8 kB evolutionary) approach a core's L2 and the cost per
    frequency rises: that size's distance above the line is reported beside it."""
    sizes = np.array([32, 64, 128, 256, 512])
    steppers = []
    for n_freq in sizes:
        est = Estimator(table, road, EstimatorConfig(method=method, n_frequencies=int(n_freq)))
        steppers.append(_stepper(est, *state_stream(cfg.n_states + 5, dt)))
    meds = np.median(time_interleaved(steppers, cfg.n_states, warmup=5), axis=1)
    fit = sizes <= 256
    slope, intercept = np.polyfit(sizes[fit].astype(float), meds[fit], 1)
    resid = meds - (slope * sizes + intercept)
    return entry(name, median_s=float(intercept), p99_s=None, repeats=len(sizes),
                 params={"n_frequencies": sizes.tolist(), "fit_n_frequencies":
                         sizes[fit].tolist(), "table": "bundled full-vehicle table",
                         "note": "median_s = intercept of the per-state median against N "
                                 "(least squares over N <= 256; sizes timed in interleaved "
                                 "blocks): the fixed overhead of a call"},
                 metrics={"medians_s": meds.tolist(), "per_frequency_s": float(slope),
                          "max_fit_residual_s": float(np.abs(resid[fit]).max()),
                          "above_line_s": {int(n): float(r) for n, r in
                                           zip(sizes[~fit], resid[~fit])},
                          "target_s": 10e-6})
