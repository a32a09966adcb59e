"""lutgen: the step-timing solvers and the offline policy-table generator.

The numerics (``LipParams``, the solvers) do no I/O; the generator writes
zarr stores. See ``docs/architecture.md``.
"""

from ._params import LipParams
from ._solve import (
    Plan,
    PlanBatch,
    T_s0_lower_bound,
    plan_cost,
    plan_cost_batch,
    solve_holistic,
    solve_holistic_batch,
    solve_sequential,
    solve_sequential_batch,
)

__version__ = "0.1.0"

__all__ = [
    "LipParams",
    "Plan",
    "PlanBatch",
    "T_s0_lower_bound",
    "plan_cost",
    "plan_cost_batch",
    "solve_holistic",
    "solve_holistic_batch",
    "solve_sequential",
    "solve_sequential_batch",
    "__version__",
]
