"""What is run: the registry of the thesis's experiments and claims, the
sweeps (upright limit, basin map, push envelope), the controller comparison,
the reference tapes, and the runner that spreads runs over a process pool or
a Dask cluster and stores each finished one."""
