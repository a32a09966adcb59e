"""The solvers against the paper's tables and against brute force."""

import math

import numpy as np
import pytest
from _reference import (
    brute_holistic,
    brute_stage1,
    brute_stage2,
    holistic_cost,
    stage1_cost,
    stage2_cost,
)

from lutgen import (
    LipParams,
    plan_cost,
    plan_cost_batch,
    solve_holistic,
    solve_holistic_batch,
    solve_sequential,
    solve_sequential_batch,
)

PAPER = LipParams()

# Parameter sets the global check runs on: the paper's, its Table II
# weights, and random-looking robots (short and long legs, fixed duration).
PARAM_SETS = [
    PAPER,
    LipParams(W1=(10.0, 1.0), W2=(10.0, 1.0)),
    LipParams(z_c=0.6, T_sd=0.5, v_d=0.6, T_min=0.3, T_max=1.2, L_max=0.35,
              W1=(30.0, 2.0), W2=(5.0, 0.5)),
    LipParams(z_c=1.2, T_sd=1.0, v_d=-0.4, T_min=0.4, T_max=2.5, L_max=0.7,
              W1=(0.2, 8.0), W2=(40.0, 1.0)),
    LipParams(T_min=0.8, T_max=0.8),
]


# --- The paper's numbers (docs/paper.md, paper Tables I and II) -------------

def test_table_I_left_state():
    s = solve_holistic(0.03, -0.12)
    assert s.T_s0 == pytest.approx(0.311, abs=1e-3)  # paper prints 0.309
    assert s.T_s1 == pytest.approx(2.000, abs=1e-3)
    assert s.p == pytest.approx(-0.025, abs=1e-3)


def test_table_I_right_state():
    s = solve_holistic(0.04, -0.12)
    assert s.T_s0 == pytest.approx(1.891, abs=1e-3)
    assert s.T_s1 == pytest.approx(0.795, abs=1e-3)
    assert s.p == pytest.approx(0.266, abs=1e-3)


def test_table_II_holistic():
    P = LipParams(W1=(10.0, 1.0), W2=(10.0, 1.0))
    s = solve_holistic(0.35, -1.90, P)
    assert (s.T_s0, s.T_s1, s.p) == pytest.approx((0.17, 2.00, -0.50), abs=5e-3)
    assert s.x_end == pytest.approx((0.06, -1.56), abs=5e-3)
    assert s.x_next == pytest.approx((0.29, 0.91), abs=5e-3)
    # docs/paper.md: the optimum is J = 7.0321; a plan 5e-4 worse ends at 0.921.
    assert s.cost == pytest.approx(7.0321, abs=1e-4)


def test_table_II_sequential():
    P = LipParams(W1=(58.0, 1.0), W2=(58.0, 1.0))
    s = solve_sequential(0.35, -1.90, P)
    assert (s.T_s0, s.T_s1, s.p) == pytest.approx((0.08, 0.60, -0.50), abs=5e-3)
    assert s.x_end == pytest.approx((0.21, -1.69), abs=5e-3)
    assert s.x_next[0] == pytest.approx(-0.05, abs=5e-3)
    assert s.x_next[1] == pytest.approx(-0.66, abs=1e-2)


# --- Global optimality against brute force ----------------------------------

def _random_states(rng, n):
    return np.column_stack([rng.uniform(-0.55, 0.55, n), rng.uniform(-2.2, 2.2, n)])


@pytest.mark.parametrize("k", range(len(PARAM_SETS)))
@pytest.mark.parametrize("with_elapsed", [False, True])
def test_holistic_is_global(k, with_elapsed):
    P = PARAM_SETS[k]
    rng = np.random.default_rng(100 + k)
    for x, xd in _random_states(rng, 12):
        t_el = float(rng.uniform(0, P.T_max)) if with_elapsed else None
        lo0 = 0.0 if t_el is None else max(P.T_min - t_el, 0.0)
        s = solve_holistic(x, xd, P, t_elapsed=t_el)
        ref = brute_holistic(x, xd, P, lo0)
        assert s.cost <= ref * (1 + 1e-9) + 1e-12, (x, xd, t_el, s, ref)
        # the reported cost is the plan's true cost and the plan is feasible
        assert s.cost == pytest.approx(holistic_cost(x, xd, s.T_s0, s.T_s1, s.p, P), rel=1e-12)
        assert lo0 - 1e-12 <= s.T_s0 <= P.T_max + 1e-12
        assert P.T_min - 1e-12 <= s.T_s1 <= P.T_max + 1e-12
        assert abs(s.p) <= P.L_max + 1e-15


def test_holistic_beats_or_equals_sequential_everywhere():
    rng = np.random.default_rng(7)
    st = _random_states(rng, 2000)
    for P in PARAM_SETS[:3]:
        h = solve_holistic_batch(st, P)
        s = solve_sequential_batch(st, P)
        assert np.all(h.cost <= s.cost * (1 + 1e-9) + 1e-12)


def _random_robot(rng):
    """A robot and weights as benchmarks/validate_global.py draws them."""
    return LipParams(z_c=rng.uniform(0.5, 1.2), T_sd=rng.uniform(0.4, 1.0),
                     v_d=rng.uniform(-1, 1.5), T_min=rng.uniform(0.2, 0.6),
                     T_max=rng.uniform(0.8, 2.5), L_max=rng.uniform(0.2, 0.8),
                     W1=tuple(rng.uniform(0.05, 60, 2)), W2=tuple(rng.uniform(0.05, 60, 2)))


def test_the_fast_search_finds_the_dense_ones_optimum_on_random_robots():
    """Issue 29's holistic search (13 points denser towards T_min, false
    position from the Hermite fit) against the tables' (29 uniform points,
    Illinois): on 200 random robots x 40 states, half with t_elapsed, never
    worse by 1e-9 relative, and the two optima are the same point where
    they are the same minimum (T_s1 within 1e-9 s, T_s0 within 1e-7 s)."""
    rng = np.random.default_rng(2930)
    same = 0
    for _ in range(200):
        P = _random_robot(rng)
        st = _random_states(rng, 40)
        te = np.where(rng.random(40) < 0.5, P.T_min, rng.uniform(0, P.T_max, 40))
        fast = solve_holistic_batch(st, P, te)
        dense = solve_holistic_batch(st, P, te, search="dense")
        assert np.all(fast.cost <= dense.cost * (1 + 1e-9) + 1e-12)
        assert np.all(dense.cost <= fast.cost * (1 + 1e-9) + 1e-12)
        near = np.abs(fast.T_s1 - dense.T_s1) <= 1e-9
        assert np.all(np.abs(fast.T_s0 - dense.T_s0)[near] <= 1e-7)
        same += int(near.sum())
    # ties between two basins are rare: nearly every state has one optimum
    assert same >= 0.99 * 200 * 40


@pytest.mark.parametrize("search", ["fast", "dense"])
def test_both_searches_are_global_against_the_brute_force(search):
    rng = np.random.default_rng(31)
    for k in range(24):
        P = _random_robot(rng) if k % 3 else PAPER
        x, xd = _random_states(rng, 1)[0]
        t_el = None if k % 2 else float(rng.uniform(0, P.T_max))
        lo0 = 0.0 if t_el is None else max(P.T_min - t_el, 0.0)
        s = solve_holistic(x, xd, P, t_elapsed=t_el, search=search)
        assert s.cost <= brute_holistic(x, xd, P, lo0) * (1 + 1e-9) + 1e-12, (k, P)


def test_the_sharp_state():
    """docs/paper.md: a plan 5e-4 worse than the optimum ends the next step at
    xdot = 0.921 instead of 0.915; the global solve must find the 0.915 one."""
    P = LipParams(W1=(10.0, 1.0), W2=(10.0, 1.0))
    s = solve_holistic(0.35, -1.90, P)
    assert s.x_next[1] == pytest.approx(0.915, abs=1e-3)


def test_clipped_foothold_is_exact_for_fixed_durations():
    """For fixed durations J is a convex quadratic in p: the clipped
    least-squares foothold beats every p on a dense grid."""
    rng = np.random.default_rng(3)
    P = PARAM_SETS[2]
    ps = np.linspace(-P.L_max, P.L_max, 20001)
    for _ in range(20):
        x, xd = rng.uniform(-0.5, 0.5), rng.uniform(-2, 2)
        T0, T1 = rng.uniform(0, P.T_max), rng.uniform(P.T_min, P.T_max)
        from _reference import _objective

        J_clip, _ = _objective(x, xd, np.float64(T0), np.float64(T1), P)
        J_grid = min(holistic_cost(x, xd, T0, T1, p, P) for p in ps[::50])
        J_dense = _objective(x, xd, np.float64(T0), np.full_like(ps, T1), P, p=ps)[0].min()
        assert J_clip <= min(J_grid, J_dense) * (1 + 1e-12) + 1e-14


# --- The sequential approach: each stage exact --------------------------------

@pytest.mark.parametrize("k", range(len(PARAM_SETS)))
def test_sequential_stages_are_exact(k):
    P = PARAM_SETS[k]
    rng = np.random.default_rng(200 + k)
    for x, xd in _random_states(rng, 15):
        s = solve_sequential(x, xd, P)
        best = brute_stage1(x, xd, P)
        assert stage1_cost(x, xd, s.T_s0, P) <= best * (1 + 1e-9) + 1e-12
        v1 = s.x_end[1]
        got, p_got = stage2_cost(v1, s.T_s1, P)
        assert got <= brute_stage2(v1, P) * (1 + 1e-9) + 1e-12
        assert s.p == pytest.approx(p_got, abs=1e-12)


def test_sequential_with_distinct_Q_uses_Q_for_the_foothold():
    # A fixed next-step duration, so that the foothold cannot reach x_d
    # exactly and the weights of the least squares matter.
    P = LipParams(T_min=1.0, T_max=1.0, Q=(50.0, 0.1))
    s = solve_sequential(-0.1, 0.8, P)
    s_w2 = solve_sequential(-0.1, 0.8, LipParams(T_min=1.0, T_max=1.0))
    assert s.T_s0 == s_w2.T_s0  # stage 1 does not see Q
    Tc, (xdes, vdes), v1 = P.T_c, P.x_d, s.x_end[1]
    C1, S1 = math.cosh(1.0 / Tc), math.sinh(1.0 / Tc)
    e0, e1 = Tc * S1 * v1 - xdes, C1 * v1 - vdes
    for plan, (qx, qv) in ((s, (50.0, 0.1)), (s_w2, (1.0, 1.0))):
        p_ls = (qx * C1 * e0 + qv * S1 / Tc * e1) / (qx * C1**2 + qv * S1**2 / Tc**2)
        assert abs(p_ls) < P.L_max and plan.p == pytest.approx(p_ls, rel=1e-12)
    # with Q != W2 the clipped foothold is no longer the W2 optimum
    assert s.cost > s_w2.cost


# --- Batch equals scalar -------------------------------------------------------

@pytest.mark.parametrize("holistic", [True, False])
def test_batch_equals_scalar(holistic):
    rng = np.random.default_rng(11)
    st = _random_states(rng, 200)
    t_el = rng.uniform(0, 1.0, 200)
    P = PARAM_SETS[1]
    batch = (solve_holistic_batch if holistic else solve_sequential_batch)(st, P, t_el)
    one = solve_holistic if holistic else solve_sequential
    # the same kernel on the same inputs: equal to the last bit, every row
    for i in range(200):
        s = one(st[i, 0], st[i, 1], P, t_elapsed=float(t_el[i]))
        assert (batch.T_s0[i], batch.T_s1[i], batch.p[i], batch.cost[i]) == \
            (s.T_s0, s.T_s1, s.p, s.cost), i
    scalar_t = (solve_holistic_batch if holistic else solve_sequential_batch)(st[:5], P, 0.2)
    for i in range(5):
        s = one(st[i, 0], st[i, 1], P, t_elapsed=0.2)
        assert (scalar_t.T_s0[i], scalar_t.T_s1[i], scalar_t.p[i]) == (s.T_s0, s.T_s1, s.p)
    # and without t_elapsed (the kernel's bound 0)
    none = (solve_holistic_batch if holistic else solve_sequential_batch)(st[:20], P)
    for i in range(20):
        s = one(st[i, 0], st[i, 1], P)
        assert (none.T_s0[i], none.T_s1[i], none.p[i], none.cost[i]) == \
            (s.T_s0, s.T_s1, s.p, s.cost)


@pytest.mark.parametrize("three_d", [False, True])
def test_batch_kernel_with_rows_of_other_step_bounds(three_d):
    """The batch kernels compute the sequential stage-2 grid (its cosh and
    sinh) once and again only when a row's T_c, T_min or T_max change: rows
    that alternate between parameter sets answer as each solved alone."""
    from lutgen import LipParams3D, solve_sequential_3d
    from lutgen.solvers._kernels import (
        N_SEQ_GRID,
        solve_sequential_3d_batch_kernel,
        solve_sequential_3d_kernel,
        solve_sequential_batch_kernel,
        solve_sequential_kernel,
        stage2_grid,
    )
    from lutgen.solvers._solve import T_s0_lower_bound
    rng = np.random.default_rng(21)
    if three_d:
        sets = [LipParams3D(), LipParams3D(T_min=0.4, T_max=1.6), LipParams3D(z_c=0.8)]
        st = np.column_stack([_random_states(rng, 60), rng.uniform(-0.1, 0.3, 60),
                              rng.uniform(-0.6, 0.6, 60)])
    else:
        sets = [PARAM_SETS[0], LipParams(**{**PARAM_SETS[0].to_dict(), "T_min": 0.3,
                                            "T_max": 1.5, "W1": PARAM_SETS[0].W1,
                                            "W2": PARAM_SETS[0].W2, "Q": PARAM_SETS[0].Q}),
                PARAM_SETS[1]]
        st = _random_states(rng, 60)
    which = rng.integers(0, 3, 60)
    which[:4] = [0, 0, 1, 0]  # a change and a change back
    prms = np.ascontiguousarray([sets[k].as_array() for k in which])
    te = rng.uniform(0.0, 0.6, 60)
    lo0 = np.array([T_s0_lower_bound(sets[k], t) for k, t in zip(which, te, strict=True)])
    width = 5 if three_d else 4
    out = np.empty((60, width))
    (solve_sequential_3d_batch_kernel if three_d else solve_sequential_batch_kernel)(
        st, lo0, prms, out)
    for i in range(60):
        ref = np.empty(width)
        if three_d:
            solve_sequential_3d_kernel(np.ascontiguousarray(st[i]), lo0[i], prms[i],
                                       stage2_grid(prms[i], N_SEQ_GRID), ref)
        else:
            solve_sequential_kernel(st[i, 0], st[i, 1], lo0[i], prms[i],
                                    stage2_grid(prms[i], N_SEQ_GRID), ref)
        assert np.array_equal(out[i], ref), (i, which[i])
        # and the scalar solves, whose grid is cached per (T_c, T_min, T_max)
        if three_d:
            s3 = solve_sequential_3d(*st[i], sets[which[i]], t_elapsed=te[i])
            assert (s3.T_s0, s3.T_s1, s3.p_x, s3.p_y) == tuple(ref[:4]), i
        else:
            s = solve_sequential(st[i, 0], st[i, 1], sets[which[i]], t_elapsed=te[i])
            assert (s.T_s0, s.T_s1, s.p) == tuple(ref[:3]), i


@pytest.mark.parametrize("holistic", [True, False])
def test_v_d_per_state_is_the_params_with_that_v_d(holistic):
    rng = np.random.default_rng(13)
    st = _random_states(rng, 40)
    v = rng.uniform(0.3, 1.5, 40)
    t_el = rng.uniform(0, 0.8, 40)
    P = PARAM_SETS[2]
    batch = (solve_holistic_batch if holistic else solve_sequential_batch)(st, P, t_el, v_d=v)
    one = solve_holistic if holistic else solve_sequential
    for i in range(40):
        Pv = LipParams(**{**P.to_dict(), "v_d": float(v[i]), "W1": P.W1, "W2": P.W2,
                          "Q": P.Q})
        ref = one(st[i, 0], st[i, 1], Pv, t_elapsed=float(t_el[i]))
        got = one(st[i, 0], st[i, 1], P, t_elapsed=float(t_el[i]), v_d=float(v[i]))
        assert (got.T_s0, got.T_s1, got.p, got.cost) == (ref.T_s0, ref.T_s1, ref.p, ref.cost)
        assert (batch.T_s0[i], batch.T_s1[i], batch.p[i], batch.cost[i]) == \
            (ref.T_s0, ref.T_s1, ref.p, ref.cost)
        assert plan_cost_batch(st[i:i + 1], [ref.T_s0], [ref.T_s1], [ref.p], P,
                               v_d=v[i])[0] == ref.cost
    with pytest.raises(ValueError, match="v_d must be finite; non-finite rows: \\[3\\]"):
        solve_holistic_batch(st[:5], P, v_d=[1, 1, 1, np.nan, 1])
    with pytest.raises(ValueError, match="v_d must be a scalar or have shape"):
        solve_holistic_batch(st[:5], P, v_d=[1, 1])
    with pytest.raises(ValueError, match="v_d must be"):
        solve_holistic(0.0, 0.0, P, v_d=float("inf"))


def test_plan_cost_batch_equals_the_independent_objective():
    rng = np.random.default_rng(12)
    st = _random_states(rng, 300)
    P = PARAM_SETS[2]
    T0 = rng.uniform(0, P.T_max, 300)
    T1 = rng.uniform(P.T_min, P.T_max, 300)
    p = rng.uniform(-P.L_max, P.L_max, 300)
    got = plan_cost_batch(st, T0, T1, p, P)
    for i in range(300):
        ref = holistic_cost(st[i, 0], st[i, 1], T0[i], T1[i], p[i], P)
        assert got[i] == pytest.approx(ref, rel=1e-12, abs=1e-14)
        assert got[i] == plan_cost(st[i, 0], st[i, 1], T0[i], T1[i], p[i], P)
    with pytest.raises(ValueError, match="T_s1 must have shape"):
        plan_cost_batch(st, T0, T1[:3], p, P)


def test_t_elapsed_bound_is_respected():
    P = PAPER
    # a state whose unconstrained optimum steps at once (T_s0 = 0)
    s = solve_holistic(-0.2, -1.0, P)
    assert s.T_s0 < 0.1
    s2 = solve_holistic(-0.2, -1.0, P, t_elapsed=0.25)
    assert s2.T_s0 >= P.T_min - 0.25 - 1e-12
    s3 = solve_holistic(-0.2, -1.0, P, t_elapsed=5.0)
    assert s3.T_s0 == pytest.approx(s.T_s0)


def test_empty_batch():
    b = solve_holistic_batch(np.empty((0, 2)))
    assert len(b) == 0 and b.T_s0.shape == (0,)


# --- Bad input ------------------------------------------------------------------

@pytest.mark.parametrize("solver", [solve_holistic, solve_sequential])
@pytest.mark.parametrize(
    "args, kwargs, words",
    [
        ((float("nan"), 0.0), {}, "x must be finite"),
        ((0.0, float("inf")), {}, "xdot must be finite"),
        (("a", 0.0), {}, "x must be a finite number"),
        ((0.0, 0.0), {"t_elapsed": -0.1}, "t_elapsed must be >= 0"),
        ((0.0, 0.0), {"t_elapsed": float("nan")}, "t_elapsed must be finite"),
        ((0.0, 0.0, "paper"), {}, "params must be a LipParams"),
    ],
)
def test_bad_scalar_input(solver, args, kwargs, words):
    with pytest.raises(ValueError, match=words):
        solver(*args, **kwargs)


@pytest.mark.parametrize("solver", [solve_holistic_batch, solve_sequential_batch])
@pytest.mark.parametrize(
    "states, t_el, words",
    [
        ([[0.0, 0.0], [np.nan, 0.0]], None, r"non-finite rows: \[1\]"),
        ([[0.0, 0.0, 0.0]], None, "shape"),
        ([0.0, 0.0], None, "shape"),
        ([["a", "b"]], None, "states must be an array of numbers"),
        ([[0.0, 0.0]] * 3, [0.1, 0.2], r"shape \(3,\)"),
        ([[0.0, 0.0]] * 2, [0.1, -0.2], r"negative rows: \[1\]"),
        ([[0.0, 0.0]] * 2, [0.1, np.inf], r"non-finite rows: \[1\]"),
    ],
)
def test_bad_batch_input(solver, states, t_el, words):
    with pytest.raises(ValueError, match=words):
        solver(states, None, t_el)


@pytest.mark.parametrize("search", ["Fast", "", None, 13, "table"])
def test_bad_search_is_refused(search):
    with pytest.raises(ValueError, match="search must be 'fast' or 'dense'"):
        solve_holistic(0.0, 0.0, search=search)
    with pytest.raises(ValueError, match="search must be 'fast' or 'dense'"):
        solve_holistic_batch([[0.0, 0.0]], search=search)


@pytest.mark.parametrize("finite", [1, "no", None, np.bool_(True)])
def test_as_states_refuses_a_finite_flag_that_is_not_a_bool(finite):
    from lutgen import as_states

    with pytest.raises(ValueError, match="finite must be True or False"):
        as_states([[0.0, 0.0]], finite=finite)
    # the check it stands for: False leaves the rows to the caller, True checks them
    assert as_states([[np.nan, 0.0]], finite=False).shape == (1, 2)
    with pytest.raises(ValueError, match=r"non-finite rows: \[0\]"):
        as_states([[np.nan, 0.0]])
