"""Drive logs in and out: MCAP reading (`drivelog`; `mcap_scan` the CRC-checked scan of damaged
files, `recover` rebuilding an indexed file), the MCAP and Rerun sinks (`mcap_sink`,
`rerun_sink`, built from parameters by `sinks`; `rerun_view` serves a recorded view), the
offline replay (`replay`), the report (`report`), fleet replay on Dask (`fleet`,
`fleet_report`) and the simulated road-change drive (`road_drive`, `road_figure`)."""
