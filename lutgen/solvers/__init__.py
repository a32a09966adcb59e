"""The numerics: the LIP, its costs, and the exact global solvers (holistic
and sequential, planar and 3-D), compiled with numba. No I/O.

A layer, not an API: :mod:`lutgen` re-exports what a user calls."""
