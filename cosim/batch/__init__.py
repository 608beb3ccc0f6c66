"""Many runs of one scenario: sweeps and optimisation, cached and resumable, on Dask.

    python -m cosim sweep dip_lqr_ic1 --vary plant.m3=0:1.2:25   # results/sweeps/sweep_dip_lqr_ic1/
    python -m cosim sweep dip_working_range                        # scenarios/sweeps/<name>.yaml

Modules: `axes` (values and points), `spec` (a sweep from a file or flags), `overrides`
(a point written into the scenario document), `jobs` (self-contained jobs + FMU bytes),
`worker` (one point -> one row, on any worker), `cache` (finished points on disk),
`cluster` (serial / LocalCluster / a scheduler), `table` (CSV + Parquet), `plots`,
`sweep` (the whole command), `measures` and `optimise` (GA and DE on the same runner).
"""
