"""Accuracy of the policy against the exact holistic optimum.

Pure numerics over an opened table: no I/O.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from lutgen import (
    CONE_ABS,
    CONE_COMMAND,
    InputError,
    LipParams,
    LipParams3D,
    axis,
    plan_cone_excess_batch,
    plan_cost_3d_batch,
    plan_cost_batch,
    solve_holistic_3d_batch,
    solve_holistic_batch,
    split_commands,
)

from ..policy._policy import LiveMode, Policy, _check_time_shift
from ..policy._table import Table

__all__ = ["PolicyScore", "evaluate", "WITHIN_REL", "WITHIN_ABS"]

# "within 1% (+1e-3) of the optimal cost"
WITHIN_REL = 0.01
WITHIN_ABS = 1e-3


@dataclass(frozen=True)
class PolicyScore:
    """Accuracy figures of one policy.

    Attributes
    ----------
    live : str
        ``"holistic"``, ``"sequential"`` or ``"none"`` (plain interpolation).
    within : float
        Share of all sampled states whose plan costs at most
        ``(1 + 0.01) * J* + 1e-3``; ``within_without_t_elapsed`` and
        ``within_with_t_elapsed`` the same over each half.
    worst_regret, p999_regret : float
        Largest and 99.9th-percentile ``cost - J*``.
    fallback_rate : float
        Share of the queries without ``t_elapsed`` answered live.
    elapsed_fallback_rate : float
        Share of the queries with ``t_elapsed`` answered live, and
        ``elapsed_bound_rate`` the share of those that went live for the
        elapsed-time bound alone.
    violations : int
        Plans outside the bounds (``t_elapsed`` included; both footholds' for
        a 3-D table).
    cone_violations : int
        With a friction cone (a ``mu`` axis, or the table's own ``mu``):
        plans that leave the row's cone by more than :data:`lutgen.CONE_ABS`
        beyond the exact optimum's own excess (0 where a plan inside exists),
        counted as not within either; 0 without a cone.
    fallback_by_t_elapsed : list of (float, float, float)
        ``(lo, hi, rate)``: the fallback rate of the queries with
        ``t_elapsed`` in ``[lo, hi)``, in six bins over ``[0, T_min]``.
    fallback_by_v_d : list of (float, float, float)
        For a table with a ``v_d`` axis, the fallback rate of all queries by
        speed command, one bin per interval of the axis; empty otherwise.
    fallback_by_mu : list of (float, float, float)
        The same by friction, for a table with a ``mu`` axis.
    """

    live: str
    samples: int
    within: float
    within_without_t_elapsed: float
    within_with_t_elapsed: float
    worst_regret: float
    p999_regret: float
    fallback_rate: float
    elapsed_fallback_rate: float
    elapsed_bound_rate: float
    violations: int
    fallback_by_t_elapsed: list[tuple[float, float, float]]
    fallback_by_v_d: list[tuple[float, float, float]]
    cone_violations: int = 0
    fallback_by_mu: list[tuple[float, float, float]] = dataclasses.field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def sample_states(table: Table, n: int, seed: int) -> tuple[
        np.ndarray, np.ndarray, dict[str, np.ndarray], np.ndarray | None]:
    """Uniform states over the table's state domain (``x, xdot``, and ``y,
    ydot`` for a 3-D table); the second half get a ``t_elapsed`` uniform in
    ``[0, T_min]`` (where the bound binds), the first half none (NaN). For
    each command axis (``v_d``) every state also gets a command uniform over
    it (off the grid nodes): the third item, by name. On a 3-D table half the
    states, at random, are left stances: the mirror image of a sample of the
    right-stance domain (``y``, ``ydot`` negated); the last item is then the
    stances, None otherwise."""
    rng = np.random.default_rng(seed)
    axes = dict(zip(table.axis_names, table.axes, strict=True))
    names = table.walker.state_axes
    lo = np.array([axes[k][0] for k in names])
    hi = np.array([axes[k][-1] for k in names])
    states = rng.uniform(lo, hi, size=(n, len(names)))
    t_el = np.full(n, np.nan)
    half = n // 2
    t_el[half:] = rng.uniform(0.0, table.params.T_min, n - half)
    commands = {name: rng.uniform(a[0], a[-1], n) for name, a in axes.items()
                if axis(name).role == "command"}
    stance = None
    if table.is_3d:
        left = rng.random(n) < 0.5
        states[left, 2:] *= -1.0
        stance = np.where(left, "left", "right")
    return states, t_el, commands, stance


def optimum(P: LipParams, states: np.ndarray, t_elapsed: np.ndarray,
            stance: np.ndarray | None, commands: dict[str, np.ndarray]) -> tuple[
                np.ndarray, np.ndarray]:
    """The exact holistic optimum (dense search) of every row, each with its
    commands: its cost, and its cone excess [m] (0 inside the cone, or
    without one)."""
    out = np.empty(states.shape[0])
    excess = np.empty(states.shape[0])
    for rows, Pg, v in split_commands(P, commands):
        at: Any = slice(None) if rows is None else rows
        if isinstance(Pg, LipParams3D):
            assert stance is not None
            sol: Any = solve_holistic_3d_batch(states[at], Pg, t_elapsed[at], stance[at],
                                               v_d=v, search="dense")
        else:
            sol = solve_holistic_batch(states[at], Pg, t_elapsed[at], v_d=v, search="dense")
        out[at], excess[at] = sol.cost, sol.cone_excess
    return out, excess


def plan_costs(P: LipParams, states: np.ndarray, plan: tuple[np.ndarray, ...],
               stance: np.ndarray | None, commands: dict[str, np.ndarray]) -> np.ndarray:
    """The holistic objective of the plans ``plan`` (the walker's fields) of
    every row, each with its commands."""
    out = np.empty(states.shape[0])
    for rows, Pg, v in split_commands(P, commands):
        at: Any = slice(None) if rows is None else rows
        f = [a[at] for a in plan]
        if isinstance(Pg, LipParams3D):
            assert stance is not None
            out[at] = plan_cost_3d_batch(states[at], f[0], f[1], f[2], f[3], Pg, stance[at],
                                         v_d=v)
        else:
            out[at] = plan_cost_batch(states[at], f[0], f[1], f[2], Pg, v_d=v)
    return out


def _outside(p: np.ndarray, bounds: tuple[float, float]) -> np.ndarray:
    """Where a foothold is outside its bounds (by more than rounding)."""
    return (p < bounds[0] - 1e-12) | (p > bounds[1] + 1e-12)


def _binned(values: np.ndarray, live: np.ndarray,
            edges: np.ndarray) -> list[tuple[float, float, float]]:
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (values >= a) & ((values < b) | (b == edges[-1]))
        out.append((float(a), float(b), float(np.mean(live[sel])) if sel.any() else 0.0))
    return out


def evaluate(table: Table, samples: int = 100_000, seed: int = 0,
             modes: tuple[LiveMode, ...] = ("holistic", "sequential", None),
             time_shift: bool | None = None) -> list[PolicyScore]:
    """Score each policy mode on the same random states (see :class:`PolicyScore`);
    ``time_shift`` as in :class:`Policy`."""
    if samples < 2:
        raise InputError(f"samples must be >= 2, got {samples}")
    _check_time_shift(time_shift)  # before the exact solves
    P = table.params
    states, t_el, commands, stance = sample_states(table, samples, seed)
    half = samples // 2
    # t_elapsed = T_min gives the lower bound 0, the same problem as None
    te_exact = np.where(np.isnan(t_el), P.T_min, t_el)
    opt, opt_excess = optimum(P, states, te_exact, stance, commands)
    # the friction of every row, for the cone check (None: no cone)
    mu: Any = commands.get(CONE_COMMAND, None if np.isinf(P.mu) else P.mu)
    lo0 = np.where(np.isnan(t_el), 0.0, np.maximum(P.T_min - te_exact, 0.0))
    ca = {k: a[:half] for k, a in commands.items()} or None
    cb = {k: a[half:] for k, a in commands.items()} or None
    v_d = commands.get("v_d")
    sa: dict[str, Any] = {} if stance is None else {"stance": stance[:half]}
    sb: dict[str, Any] = {} if stance is None else {"stance": stance[half:]}
    t_edges = np.linspace(0.0, P.T_min, 7)
    v_axis = dict(zip(table.axis_names, table.axes, strict=True)).get("v_d")
    mu_axis = dict(zip(table.axis_names, table.axes, strict=True)).get(CONE_COMMAND)
    scores = []
    for mode in modes:
        pol = Policy(table, live=mode, time_shift=time_shift)
        a = pol.query_batch(states[:half], commands=ca, **sa)
        b = pol.query_batch(states[half:], t_el[half:], commands=cb, **sb)
        T0 = np.concatenate([a.T_s0, b.T_s0])
        T1 = np.concatenate([a.T_s1, b.T_s1])
        live = np.concatenate([a.source, b.source]) == "live"
        viol = ((T0 < lo0 - 1e-12) | (T0 > P.T_max + 1e-12) | (T1 < P.T_min - 1e-12)
                | (T1 > P.T_max + 1e-12))
        if isinstance(P, LipParams3D):
            assert stance is not None
            px = np.concatenate([a.p_x, b.p_x])
            py = np.concatenate([a.p_y, b.p_y])
            cost = plan_costs(P, states, (T0, T1, px, py), stance, commands)
            feet: np.ndarray = np.column_stack([px, py])
            own = np.where(stance == "left", -py, py)  # the foothold on its own side
            viol |= (_outside(px, P.foothold_bounds) | (own < P.Ly_min - 1e-12)
                     | (own > P.Ly_max + 1e-12))
        else:
            p = np.concatenate([a.p, b.p])
            cost = plan_costs(P, states, (T0, T1, p), None, commands)
            feet = p
            viol |= _outside(p, P.foothold_bounds)
        regret = cost - opt
        cone_out = np.zeros(samples, dtype=bool)
        if mu is not None:
            # a plan that leaves the cone can cost less than the optimum in it
            cone_out = plan_cone_excess_batch(states, T0, T1, feet, P,
                                              mu=mu) > opt_excess + CONE_ABS
        ok = (cost <= (1 + WITHIN_REL) * opt + WITHIN_ABS) & ~cone_out
        scores.append(PolicyScore(
            live="none" if mode is None else mode,
            samples=samples,
            within=float(np.mean(ok)),
            within_without_t_elapsed=float(np.mean(ok[:half])),
            within_with_t_elapsed=float(np.mean(ok[half:])),
            worst_regret=float(np.max(regret)),
            p999_regret=float(np.quantile(regret, 0.999)),
            fallback_rate=float(np.mean(a.source == "live")),
            elapsed_fallback_rate=float(np.mean(b.source == "live")),
            elapsed_bound_rate=float(np.mean(b.reason == "elapsed_bound")),
            violations=int(viol.sum()),
            fallback_by_t_elapsed=_binned(t_el[half:], live[half:], t_edges),
            fallback_by_v_d=([] if v_axis is None or v_d is None
                             else _binned(v_d, live, v_axis)),
            cone_violations=int(cone_out.sum()),
            fallback_by_mu=([] if mu_axis is None else
                            _binned(commands[CONE_COMMAND], live, mu_axis)),
        ))
    return scores
