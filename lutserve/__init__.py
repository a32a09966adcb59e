"""lutserve: the online policy layer over a lutgen table, and its HTTP shell.

See ``docs/policy.md`` and ``docs/http.md``.
"""

from ._app import create_app
from ._policy import LiveMode, Policy, PolicyPlan, PolicyPlans
from ._table import Table, TableError, open_table

__all__ = [
    "LiveMode",
    "Policy",
    "PolicyPlan",
    "PolicyPlans",
    "Table",
    "TableError",
    "create_app",
    "open_table",
]
