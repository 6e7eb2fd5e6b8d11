"""Sweeps of eta over a type's parameter space: the plan of chunk tasks, the zarr store, and the parallel run."""
