"""Running jobs: the campaign runner and its executors (serial, process pool, Dask)."""
