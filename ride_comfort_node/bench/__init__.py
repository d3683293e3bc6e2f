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
``road_id``    online road identification per state and per IMU sample, beside the estimator
``frf``        one state of a 60-mode table: all outputs x 4 inputs at 512 frequencies
``batch``      transient PSD of the paper's 15 s run, both PEM forms vs Monte Carlo (N = 5000)
``replay``     offline replay of a bundled drive log, MCAP and Rerun logging on/off
``latency``    publish -> metric latency of the node over real DDS at 100 Hz and 1 kHz
``build``      table build: lumped models, FE generator at three mesh densities
``fleet``      ``ride-comfort fleet`` on 1000 logs: 2 local workers vs 1, overhead per log
``sim``        ``ride-comfort sim sumo --out``: 1000 SUMO vehicle logs (target < 2 min)

A case whose code is missing or fails is recorded with ``status`` "not available" or
"error" and the reason; no figure is ever filled in for it.

Modules: `config` (settings), `timing` (timing helpers, case records), `machine` (what it ran
on), `rates` (measured rates, work counts, floors), `tables` (the tables benchmarked),
`cases_kernel`, `cases_runs`, `cases_build`, `cases_road`, `cases_fleet`, `cases_sim` (the cases),
`fe_child` (the FE build's child process), `fe_scaling` (FE stage times and their power laws),
`compile_child` (cold/cached kernel compilation in a child process), `suite` (runs the cases),
`markdown` (the README table).
"""
