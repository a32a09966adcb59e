"""The policy table: its config schema, the flag rule, the touchdown table,
one chunk of work (a tile), the zarr store and the generator that fills it
on local processes or Dask. Imports the solvers, never the reverse.

A layer, not an API: :mod:`lutgen` re-exports what a user calls."""
