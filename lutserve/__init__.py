"""lutserve: the online policy layer over a lutgen table, and its HTTP shell.

``TableError`` is :class:`lutgen.TableError`, re-exported here because
:meth:`Policy.open` raises it.

See ``docs/policy.md`` and ``docs/http.md``.
"""

from lutgen import TableError

from ._app import create_app
from ._policy import (
    REASON_CODES,
    SOURCE_CODES,
    LiveMode,
    Policy,
    PolicyPlan,
    PolicyPlan3D,
    PolicyPlans,
    PolicyPlans3D,
)
from ._table import Table, open_table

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
]
