"""The policy: a table read back, interpolated, and solved live where the
table cannot be trusted. Numerics only, no I/O beyond opening the store;
no web framework. ``lutserve`` re-exports what a user calls."""

from ._policy import (
    REASON_CODES,
    SOURCE_CODES,
    TIME_SHIFT_CHOICES,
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
    "TIME_SHIFT_CHOICES",
    "LiveMode",
    "Policy",
    "PolicyPlan",
    "PolicyPlan3D",
    "PolicyPlans",
    "PolicyPlans3D",
    "Table",
    "open_table",
]
