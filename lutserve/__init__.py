"""lutserve: the online policy layer over a lutgen table, and its HTTP shell.

``TableError`` is :class:`lutgen.TableError`, re-exported here because
:meth:`Policy.open` raises it.

See ``docs/policy.md`` and ``docs/http.md``.
"""

from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

from lutgen import TableError

from .policy._policy import (
    REASON_CODES,
    SOURCE_CODES,
    LiveMode,
    Policy,
    PolicyPlan,
    PolicyPlan3D,
    PolicyPlans,
    PolicyPlans3D,
    precompile,
)
from .policy._table import Table, open_table

if _TYPE_CHECKING:
    from .server import create_app


def __getattr__(name: str) -> _Any:
    # the HTTP shell (FastAPI, pydantic, prometheus: 0.4 s) is imported when
    # asked for, not by a controller that only wants Policy
    if name == "create_app":
        from .server import create_app

        return create_app
    raise AttributeError(f"module 'lutserve' has no attribute {name!r}")

__all__ = [
    "REASON_CODES",
    "SOURCE_CODES",
    "LiveMode",
    "Policy",
    "PolicyPlan",
    "PolicyPlan3D",
    "PolicyPlans",
    "PolicyPlans3D",
    "Table",
    "TableError",
    "create_app",
    "open_table",
    "precompile",
]
