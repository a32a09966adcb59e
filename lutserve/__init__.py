"""lutserve: the online policy layer over a lutgen table, and its HTTP shell.

``TableError`` is :class:`lutgen.TableError`, re-exported here because
:meth:`Policy.open` raises it.

See ``docs/policy.md`` and ``docs/http.md``.
"""

import importlib as _importlib
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

from lutgen import TableError

if _TYPE_CHECKING:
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
    from .server import create_app

# Imported on first use: the policy loads numba (a third of a second), the
# HTTP shell FastAPI, pydantic and prometheus (0.4 s), neither of which
# `import lutserve` should pay for (tests/test_layers.py checks this map
# against the imports above).
_LAZY: dict[str, tuple[str, ...]] = {
    ".policy._policy": ("REASON_CODES", "SOURCE_CODES", "LiveMode", "Policy", "PolicyPlan",
                        "PolicyPlan3D", "PolicyPlans", "PolicyPlans3D", "precompile"),
    ".policy._table": ("Table", "open_table"),
    ".server": ("create_app",),
}
_WHERE = {name: module for module, names in _LAZY.items() for name in names}


def __getattr__(name: str) -> _Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'lutserve' has no attribute {name!r}")
    value = getattr(_importlib.import_module(module, __name__), name)
    globals()[name] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_WHERE})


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
