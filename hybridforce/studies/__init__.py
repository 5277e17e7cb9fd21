"""Many runs: verification, frontiers, Table I, basins, noise, the robot's evidence.

Built on both ``simulation`` and ``synthesis``; ``executors`` spreads the runs
over processes or a Dask cluster.
"""

__all__: list[str] = []
