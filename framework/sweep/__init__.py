"""Robustness studies: many runs of a scenario over ranges of its keys (``biped-adrc sweep``).

- spec.py: the sweep file -- runs, axes (grids, lists, distributions), samples, seed;
- run.py: one sample, every run of it, as rows of the results table (in a worker);
- executors.py: where samples run -- a local process pool (the default, no setup), Dask or
  Ray (a cluster, or one on this machine);
- results.py: the results table (results.parquet), appended as samples finish, resumable;
- summary.py: medians, quartiles, the 95th percentile and the fraction completed, per run
  and per axis value.
"""
