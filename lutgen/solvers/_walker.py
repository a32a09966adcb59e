"""The walker models: the planar LIP, and the LIP in both planes with one
step timing.

What the table, the policy, the export and the HTTP layer need to know
about a table's kind (its state axes, the plan fields it stores, its
parameters, its solvers, how a left stance mirrors) is one :class:`Walker`,
found from the table's axes by :func:`walker_for`, so that they ask the
model rather than whether the table is 3-D.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ._inner import stage1_T0, stage1_T0_3d
from ._kernels import N_SEQ_GRID
from ._params import PARAM_FIELDS, PARAM_FIELDS_3D, LipParams, LipParams3D
from ._search import search_T1_stage2_fast, stage2_grid
from ._solve import (
    plan_cost_batch,
    solve_holistic,
    solve_holistic_batch,
    solve_sequential,
    solve_sequential_batch,
)
from ._solve3d import (
    plan_cost_3d_batch,
    solve_holistic_3d,
    solve_holistic_3d_batch,
    solve_sequential_3d,
    solve_sequential_3d_batch,
)

__all__ = ["PLANAR", "SPATIAL", "WALKERS", "OfWalker", "Walker", "walker_for"]


@dataclass(frozen=True)
class Walker:
    """One walker model.

    Attributes
    ----------
    name : str
        ``"2d"`` or ``"3d"`` (``/v1/table``'s ``kind``).
    description : str
        How a message names a table of this kind.
    state_axes : tuple of str
        The CoM state's axes relative to the stance foot, in array order;
        any phase and speed axes follow them.
    fields : tuple of str
        The plan fields a table stores, in the order of ``Table.values``.
    params : type
        The parameter class: :class:`LipParams` or :class:`LipParams3D`.
    param_fields : tuple of str
        Its fields (a config's ``[params]`` keys).
    mirrored : tuple of int
        The state entries negated for a left stance (the lateral plane; a
        table holds right stances), and ``mirrored_fields`` the plan fields
        negated back (``p_y``).
    chunk : int
        The default chunk edge along a state axis (about 20,000 states a
        chunk in 3-D).
    cost_batch : callable
        The holistic objective of given plans,
        ``cost_batch(states, *fields, params, v_d=...)``.
    """

    name: str
    description: str
    state_axes: tuple[str, ...]
    fields: tuple[str, ...]
    params: type[LipParams]
    param_fields: tuple[str, ...]
    mirrored: tuple[int, ...]
    mirrored_fields: tuple[int, ...]
    chunk: int
    cost_batch: Callable[..., Any]
    _solvers: dict[str, tuple[Callable[..., Any], Callable[..., Any]]]

    @property
    def state_dims(self) -> int:
        """The CoM state's size: 2 or 4."""
        return len(self.state_axes)

    @property
    def is_3d(self) -> bool:
        """Whether it walks in both planes (queries take ``y``, ``ydot`` and a stance)."""
        return self.state_dims == 4

    def solvers(self, approach: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
        """The scalar and the batch solver of ``approach`` (``"holistic"`` or
        ``"sequential"``)."""
        if approach not in self._solvers:
            raise ValueError(f"approach must be 'sequential' or 'holistic', got {approach!r}")
        return self._solvers[approach]

    def compile_sequential_stage(self, stage: int) -> None:
        """Compile (or load) one stage of the sequential solver alone, with the
        argument types the solvers give it: stage 1 (the quartic in
        ``T_s0``) or stage 2 (the ``T_s1`` search). The two share no kernel,
        so two processes can compile them at once (``Policy.warm``)."""
        prm = self.params().as_array()
        if stage == 1:
            if self.is_3d:
                stage1_T0_3d(np.zeros(4), 0.0, prm)
            else:
                stage1_T0(0.0, 0.0, 0.0, prm)
        elif stage == 2:
            search_T1_stage2_fast(np.zeros(self.state_dims // 2), prm,
                                  stage2_grid(prm, N_SEQ_GRID))
        else:
            raise ValueError(f"stage must be 1 or 2, got {stage!r}")

    def compile_solvers(self, approaches: tuple[str, ...] = ("holistic", "sequential"), *,
                        cost: bool = True) -> None:
        """Call the scalar and the batch solver of each of ``approaches``, with
        and without an elapsed time, and :attr:`cost_batch` (if ``cost``),
        once each, as the table generator and ``lutserve.Policy`` call them: numba
        compiles them into its on-disk cache, or loads them from it (see
        :func:`lutgen.precompile`)."""
        for approach in approaches:
            self.solvers(approach)  # a bad approach raises before anything runs
        P = self.params()
        states = np.zeros((2, self.state_dims))
        te = np.full(2, 0.5 * P.T_min)
        for approach in approaches:
            one, batch = self.solvers(approach)
            one(*states[0], P, t_elapsed=None)
            one(*states[0], P, t_elapsed=0.5 * P.T_min)
            plan = batch(states, P, None)
            batch(states, P, te)
            if cost:
                self.cost_batch(states, *(getattr(plan, f) for f in self.fields), P)


PLANAR = Walker(
    name="2d", description="a 2-D table (x, xdot)", state_axes=("x", "xdot"),
    fields=("T_s0", "T_s1", "p"), params=LipParams, param_fields=PARAM_FIELDS,
    mirrored=(), mirrored_fields=(), chunk=64, cost_batch=plan_cost_batch,
    _solvers={"holistic": (solve_holistic, solve_holistic_batch),
              "sequential": (solve_sequential, solve_sequential_batch)})
SPATIAL = Walker(
    name="3d", description="a 3-D table (x, xdot, y, ydot)",
    state_axes=("x", "xdot", "y", "ydot"), fields=("T_s0", "T_s1", "p_x", "p_y"),
    params=LipParams3D, param_fields=PARAM_FIELDS_3D, mirrored=(2, 3), mirrored_fields=(3,),
    chunk=12, cost_batch=plan_cost_3d_batch,
    _solvers={"holistic": (solve_holistic_3d, solve_holistic_3d_batch),
              "sequential": (solve_sequential_3d, solve_sequential_3d_batch)})
#: Every walker model.
WALKERS = (PLANAR, SPATIAL)


def walker_for(axis_names: tuple[str, ...] | list[str]) -> Walker:
    """The walker of a table with these grid axes: :data:`SPATIAL` when they
    include ``y``, else :data:`PLANAR`."""
    return SPATIAL if "y" in axis_names else PLANAR


class OfWalker:
    """What a table config or a loaded table says of its kind, from its
    ``axis_names`` (which the class provides)."""

    if TYPE_CHECKING:
        @property
        def axis_names(self) -> tuple[str, ...]: ...

    @property
    def walker(self) -> Walker:
        """The walker model of the table's kind (planar, or both planes)."""
        return walker_for(self.axis_names)

    @property
    def is_3d(self) -> bool:
        """Whether the table has both planes (axes ``y``, ``ydot``)."""
        return self.walker.is_3d

    @property
    def fields(self) -> tuple[str, ...]:
        """The plan's stored fields: ``T_s0, T_s1, p`` (2-D) or ``T_s0, T_s1,
        p_x, p_y`` (3-D), the order of ``values``' last axis."""
        return self.walker.fields

    @property
    def state_dims(self) -> int:
        """The CoM state's size: 2 (``x, xdot``) or 4 (``x, xdot, y, ydot``)."""
        return self.walker.state_dims
