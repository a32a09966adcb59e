"""lutgen: the step-timing solvers and the offline policy-table generator.

The numerics (``LipParams``, the solvers, the flag rule) do no I/O; the
generator writes zarr stores and :func:`read_table` reads them. This module
is the package's public surface: ``lutserve`` uses nothing else of it. See
``docs/architecture.md``.
"""

import importlib as _importlib
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

from ._errors import (
    ClusterError,
    ConfigError,
    InputError,
    LutError,
    MissingDependencyError,
    ParameterError,
    StoreError,
    TableError,
)
from .solvers._params import LipParams, LipParams3D
from .table._flags import REASON_CODES, SOURCE_CODES, Flag

if _TYPE_CHECKING:
    from .export._export import ExportSummary, export_table
    from .solvers._compile import (
        announce_compile,
        compile_elsewhere,
        live_kernels,
        precompile,
        uncached,
    )
    from .solvers._solve import (
        Plan,
        PlanBatch,
        T_s0_lower_bound,
        T_s0_lower_bounds,
        as_finite,
        as_states,
        as_v_d,
        plan_cost,
        plan_cost_batch,
        solve_holistic,
        solve_holistic_batch,
        solve_sequential,
        solve_sequential_batch,
    )
    from .solvers._solve3d import (
        Plan3D,
        PlanBatch3D,
        Stances,
        as_stances,
        footholds_3d,
        plan_cost_3d,
        plan_cost_3d_batch,
        solve_holistic_3d,
        solve_holistic_3d_batch,
        solve_sequential_3d,
        solve_sequential_3d_batch,
    )
    from .solvers._walker import PLANAR, SPATIAL, WALKERS, Walker, walker_for
    from .table._config import config_names, config_text, load_config
    from .table._generate import GenerateSummary, generate
    from .table._schema import AXIS_META, ELAPSED_TOL, GridAxis, TableConfig, parse_config
    from .table._store import FIELDS, FIELDS_3D, LoadedTable, StoredTable, load_table, read_table
    from .table._touchdown import Touchdown

__version__ = "0.1.0"

# Imported on first use: these load numba (a third of a second) and, for
# the store, zarr, which `import lutgen` and `import lutserve` should not
# pay for (tests/test_layers.py checks this map against the imports above).
_LAZY: dict[str, tuple[str, ...]] = {
    ".export._export": ("ExportSummary", "export_table"),
    ".solvers._compile": (
        "announce_compile", "compile_elsewhere", "live_kernels", "precompile", "uncached",
    ),
    ".solvers._solve": (
        "Plan", "PlanBatch", "T_s0_lower_bound", "T_s0_lower_bounds", "as_finite", "as_states",
        "as_v_d", "plan_cost", "plan_cost_batch", "solve_holistic", "solve_holistic_batch",
        "solve_sequential", "solve_sequential_batch",
    ),
    ".solvers._solve3d": (
        "Plan3D", "PlanBatch3D", "Stances", "as_stances", "footholds_3d", "plan_cost_3d",
        "plan_cost_3d_batch", "solve_holistic_3d", "solve_holistic_3d_batch", "solve_sequential_3d",
        "solve_sequential_3d_batch",
    ),
    ".solvers._walker": ("PLANAR", "SPATIAL", "WALKERS", "Walker", "walker_for"),
    ".table._config": ("config_names", "config_text", "load_config"),
    ".table._generate": ("GenerateSummary", "generate"),
    ".table._schema": ("AXIS_META", "ELAPSED_TOL", "GridAxis", "TableConfig", "parse_config"),
    ".table._store": (
        "FIELDS", "FIELDS_3D", "LoadedTable", "StoredTable", "load_table", "read_table",
    ),
    ".table._touchdown": ("Touchdown",),
}
_WHERE = {name: module for module, names in _LAZY.items() for name in names}


def __getattr__(name: str) -> _Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'lutgen' has no attribute {name!r}")
    value = getattr(_importlib.import_module(module, __name__), name)
    globals()[name] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_WHERE})


__all__ = [
    "AXIS_META",
    "ELAPSED_TOL",
    "FIELDS",
    "FIELDS_3D",
    "PLANAR",
    "SPATIAL",
    "WALKERS",
    "REASON_CODES",
    "SOURCE_CODES",
    "ClusterError",
    "ConfigError",
    "ExportSummary",
    "Flag",
    "GenerateSummary",
    "GridAxis",
    "InputError",
    "LipParams",
    "LipParams3D",
    "LoadedTable",
    "LutError",
    "MissingDependencyError",
    "ParameterError",
    "Plan",
    "Plan3D",
    "PlanBatch",
    "PlanBatch3D",
    "StoreError",
    "Stances",
    "StoredTable",
    "Touchdown",
    "Walker",
    "T_s0_lower_bound",
    "T_s0_lower_bounds",
    "TableConfig",
    "TableError",
    "__version__",
    "as_finite",
    "as_stances",
    "as_states",
    "as_v_d",
    "announce_compile",
    "compile_elsewhere",
    "config_names",
    "config_text",
    "export_table",
    "footholds_3d",
    "generate",
    "live_kernels",
    "load_config",
    "load_table",
    "parse_config",
    "plan_cost",
    "plan_cost_3d",
    "plan_cost_3d_batch",
    "plan_cost_batch",
    "precompile",
    "read_table",
    "solve_holistic",
    "solve_holistic_3d",
    "solve_holistic_3d_batch",
    "solve_holistic_batch",
    "solve_sequential",
    "solve_sequential_3d",
    "solve_sequential_3d_batch",
    "solve_sequential_batch",
    "uncached",
    "walker_for",
]
