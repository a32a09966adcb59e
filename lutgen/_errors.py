"""The project's exceptions: one root, :class:`LutError`, whose ``exit_code``
the commands exit with.

Errors about bad values also derive from ``ValueError``, so that callers who
catch that keep working.
"""

from __future__ import annotations

__all__ = [
    "ClusterError",
    "ConfigError",
    "InputError",
    "LutError",
    "MissingDependencyError",
    "ParameterError",
    "StoreError",
    "TableError",
]


class LutError(Exception):
    """Root of every error lutgen and lutserve raise on purpose.

    Attributes
    ----------
    exit_code : int
        The status the ``lutgen`` and ``lutserve`` commands exit with: 2 for
        bad input (the user can fix the call), 1 for a resource that cannot be
        used as asked (a store, a table, a cluster, a missing package).
    """

    exit_code: int = 1


class InputError(LutError, ValueError):
    """A bad argument: a non-finite state, a negative ``t_elapsed``, ..."""

    exit_code = 2


class ParameterError(InputError):
    """A :class:`lutgen.LipParams` field that breaks its rule.

    Attributes
    ----------
    field : str
        The offending field's name (``"T_min"``, ``"W1"``, ...).
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class ConfigError(InputError):
    """A table config that breaks the schema; the message names the key."""


class StoreError(LutError):
    """A store that cannot be written as asked (another config's table, a
    foreign folder, chunks left unwritten)."""


class TableError(LutError, ValueError):
    """A table that cannot be read or served: missing, incomplete, of an
    unknown schema, or damaged."""


class ClusterError(LutError):
    """The Dask scheduler cannot be reached."""


class MissingDependencyError(LutError):
    """An optional package (matplotlib, dask.distributed) is not installed."""
