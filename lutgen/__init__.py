"""lutgen: the step-timing solvers and the offline policy-table generator.

The numerics (``LipParams``, the solvers, the flag rule) do no I/O; the
generator writes zarr stores and :func:`read_table` reads them. This module
is the package's public surface: ``lutserve`` uses nothing else of it. See
``docs/architecture.md``.
"""

import lazy_loader as _lazy

# Each public name is imported from its module on first use (__init__.pyi
# lists them): `import lutgen` then loads neither numba nor zarr.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)

__version__ = "0.1.0"
