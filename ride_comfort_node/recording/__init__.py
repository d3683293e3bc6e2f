"""Drive logs in and out: MCAP reading (`drivelog`), the MCAP and Rerun sinks (`mcap_sink`,
`rerun_sink`, built from parameters by `sinks`), the offline replay (`replay`) and the report
(`report`)."""
