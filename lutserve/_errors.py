"""``lutgen.TableError``, which :meth:`lutserve.Policy.open` raises, for
``lutserve``'s own names."""

from lutgen import TableError

__all__ = ["TableError"]
