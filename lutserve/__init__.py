"""lutserve: the online policy layer over a lutgen table, and its HTTP shell.

``TableError`` is :class:`lutgen.TableError`, re-exported here because
:meth:`Policy.open` raises it.

See ``docs/policy.md`` and ``docs/http.md``.
"""

import lazy_loader as _lazy

# Each public name is imported from its module on first use (__init__.pyi
# lists them): `import lutserve` then loads neither numba nor zarr nor the HTTP stack.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
