"""The 3-D solvers (sagittal and lateral planes, one timing) against an
independent brute force, the 2-D solver and their own mirror symmetry."""

import numpy as np
import pytest
from _reference import (
    brute_holistic_3d,
    cost_3d,
    lateral_targets,
    objective_3d,
    stage2_optimum,
    stage2_reference,
    wide_robot,
)
from scipy.optimize import minimize_scalar

from lutgen import (
    InputError,
    LipParams,
    LipParams3D,
    ParameterError,
    footholds_3d,
    plan_cost_3d,
    solve_holistic,
    solve_holistic_3d,
    solve_holistic_3d_batch,
    solve_holistic_batch,
    solve_sequential_3d,
    solve_sequential_3d_batch,
)

PARAM_SETS = [
    LipParams3D(),
    LipParams3D(W1=(10.0, 1.0), W2=(10.0, 1.0), W1y=(5.0, 0.5), W2y=(20.0, 1.0)),
    LipParams3D(z_c=0.6, T_sd=0.5, v_d=0.6, T_min=0.3, T_max=1.2, L_max=0.35, w_d=0.15,
                Ly_min=0.05, Ly_max=0.3, W1=(30.0, 2.0), W2=(5.0, 0.5), W1y=(2.0, 8.0),
                W2y=(40.0, 1.0)),
    LipParams3D(z_c=1.2, T_sd=1.0, v_d=-0.4, T_min=0.4, T_max=2.5, L_max=0.7, w_d=0.3,
                Ly_min=-0.05, Ly_max=0.6, W1=(0.2, 8.0), W2=(40.0, 1.0), W1y=(0.1, 0.1),
                W2y=(3.0, 30.0), Qy=(1.0, 5.0)),
    # a lateral speed command: the stances' targets differ
    LipParams3D(W1=(10.0, 1.0), W2=(10.0, 1.0), W1y=(5.0, 0.5), W2y=(20.0, 1.0), v_y=0.15),
    LipParams3D(z_c=0.6, T_sd=0.5, v_d=0.3, T_min=0.3, T_max=1.2, L_max=0.35, w_d=0.15,
                Ly_min=0.02, Ly_max=0.35, W1=(30.0, 2.0), W2=(5.0, 0.5), W1y=(2.0, 8.0),
                W2y=(40.0, 1.0), Qy=(1.0, 5.0), v_y=-0.2),
]


def _random_states(rng, n):
    return np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-2.0, 2.0, n),
                            rng.uniform(-0.2, 0.45, n), rng.uniform(-1.2, 1.2, n)])


def test_the_nominal_gait_is_its_own_plan():
    P = LipParams3D()
    for solve in (solve_holistic_3d, solve_sequential_3d):
        s = solve(-P.x_d[0], P.x_d[1], P.y_R[0], -P.y_R[1], P)
        assert (s.T_s0, s.T_s1, s.p_x, s.p_y) == pytest.approx((0.8, 0.8, P.x_d[0], 0.1),
                                                               abs=1e-6)
        assert s.cost < 1e-12
        assert s.y_end == pytest.approx(P.y_R, abs=1e-9)
        assert s.y_next == pytest.approx((-P.y_R[0], -P.y_R[1]), abs=1e-9)


@pytest.mark.parametrize("k", range(len(PARAM_SETS)))
@pytest.mark.parametrize("with_elapsed", [False, True])
def test_holistic_3d_is_global(k, with_elapsed):
    P = PARAM_SETS[k]
    rng = np.random.default_rng(300 + k)
    for st in _random_states(rng, 8):
        t_el = float(rng.uniform(0, P.T_max)) if with_elapsed else None
        stance = "right" if rng.random() < 0.5 else "left"
        lo0 = 0.0 if t_el is None else max(P.T_min - t_el, 0.0)
        s = solve_holistic_3d(*st, P, t_elapsed=t_el, stance=stance)
        ref = brute_holistic_3d(st, P, lo0, stance=stance)
        assert s.cost <= ref * (1 + 1e-9) + 1e-12, (st, t_el, stance, s, ref)
        # the reported cost is the plan's true cost, and the plan is feasible
        assert s.cost == pytest.approx(cost_3d(st, s.T_s0, s.T_s1, s.p_x, s.p_y, P, stance),
                                       rel=1e-12, abs=1e-14)
        assert lo0 - 1e-12 <= s.T_s0 <= P.T_max + 1e-12
        assert P.T_min - 1e-12 <= s.T_s1 <= P.T_max + 1e-12
        assert abs(s.p_x) <= P.L_max + 1e-15
        sign = 1 if stance == "right" else -1
        assert P.Ly_min - 1e-15 <= sign * s.p_y <= P.Ly_max + 1e-15


@pytest.mark.parametrize("k", [1, 4, 5])
def test_left_stance_is_the_mirror_of_right(k):
    """A left stance is the mirror image of a right one with v_y negated,
    to the bit; with v_y = 0 the same parameters."""
    rng = np.random.default_rng(7)
    P = PARAM_SETS[k]
    M = LipParams3D.from_dict({**P.to_dict(), "v_y": -P.v_y})
    assert (P.mirrored() is P) == (P.v_y == 0)
    for st in _random_states(rng, 20):
        left = solve_holistic_3d(*st, P, stance="left")
        right = solve_holistic_3d(st[0], st[1], -st[2], -st[3], M, stance="right")
        assert (left.T_s0, left.T_s1, left.p_x, left.cost) == \
            (right.T_s0, right.T_s1, right.p_x, right.cost)
        assert left.p_y == -right.p_y and left.y_end == tuple(-v for v in right.y_end)


@pytest.mark.parametrize("k", [0, 4, 5])
def test_the_targets_are_the_periodic_gait_with_its_lateral_speed(k):
    """y_R, y_L against the reference's fixed point of two LIP steps; and the
    nominal gait walked for 10 steps, each planned from where the last one
    ended: every plan is T_sd and zero cost, and the CoM moves sideways at
    v_y on average (the feet 2 v_y T_sd per two steps)."""
    P = PARAM_SETS[k]
    yR, yL = lateral_targets(P)
    assert P.y_R == pytest.approx(tuple(yR), rel=1e-12, abs=1e-15)
    assert P.y_L == pytest.approx(tuple(yL), rel=1e-12, abs=1e-15)
    if P.v_y == 0:
        assert P.y_L == (-P.y_R[0], -P.y_R[1])
    foot_y, stance = 0.0, "right"
    # the start of a right stance: the end of a left one, the right foot
    # w_d - u to its right
    y, yd = P.y_L[0] + P.w_d - P.v_y * P.T_sd, P.y_L[1]
    com0 = foot_y + y
    for _ in range(10):
        plan = solve_holistic_3d(-P.x_d[0], P.x_d[1], y, yd, P, stance=stance)
        assert plan.cost < 1e-12 and plan.T_s0 == pytest.approx(P.T_sd, abs=1e-6)
        y1, yd1 = plan.y_end
        foot_y += y1 + plan.p_y  # the next foot, p_y from the CoM at touchdown
        stance = "left" if stance == "right" else "right"
        y, yd = -plan.p_y, yd1
    com1 = foot_y + y
    assert (com1 - com0) / (10 * P.T_sd) == pytest.approx(P.v_y, abs=1e-6)


def test_without_the_lateral_plane_it_is_the_2d_solve():
    """W1y = W2y -> 0: the lateral plane weighs nothing, and the 3-D plan is
    the 2-D one."""
    rng = np.random.default_rng(8)
    P2 = LipParams(W1=(10.0, 1.0), W2=(10.0, 1.0))
    P3 = LipParams3D(W1=(10.0, 1.0), W2=(10.0, 1.0), W1y=(1e-20, 1e-20), W2y=(1e-20, 1e-20))
    st = _random_states(rng, 300)
    b2 = solve_holistic_batch(st[:, :2], P2)
    b3 = solve_holistic_3d_batch(st, P3)
    assert b3.cost == pytest.approx(b2.cost, rel=1e-9, abs=1e-9)
    same = (np.abs(b3.T_s0 - b2.T_s0) < 1e-6) & (np.abs(b3.T_s1 - b2.T_s1) < 1e-6) & \
        (np.abs(b3.p_x - b2.p) < 1e-6)
    assert same.mean() >= 0.98  # the rest are ties between basins of equal cost
    for i in np.flatnonzero(~same):
        assert b3.cost[i] == pytest.approx(b2.cost[i], rel=1e-9, abs=1e-9)
    one = solve_holistic_3d(*st[0], P3)
    two = solve_holistic(st[0, 0], st[0, 1], P2)
    assert one.x_end == pytest.approx(two.x_end, abs=1e-6)


@pytest.mark.parametrize("k", range(len(PARAM_SETS)))
def test_sequential_3d_stages_are_exact(k):
    P = PARAM_SETS[k]
    Tc = P.T_c
    rng = np.random.default_rng(400 + k)
    yR, yL = lateral_targets(P)
    for st in _random_states(rng, 10):
        s = solve_sequential_3d(*st, P)

        def stage1(T0, st=st):
            C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
            x1, v1 = C0 * st[0] + Tc * S0 * st[1], S0 * st[0] / Tc + C0 * st[1]
            y1, w1 = C0 * st[2] + Tc * S0 * st[3], S0 * st[2] / Tc + C0 * st[3]
            return (P.W1[0] * (x1 - P.x_d[0]) ** 2 + P.W1[1] * (v1 - P.x_d[1]) ** 2
                    + P.W1y[0] * (y1 - yR[0]) ** 2 + P.W1y[1] * (w1 - yR[1]) ** 2)

        best = min(stage1(t) for t in np.linspace(0, P.T_max, 4001))
        best = min(best, minimize_scalar(stage1, bounds=(0, P.T_max), method="bounded").fun)
        assert stage1(s.T_s0) <= best * (1 + 1e-9) + 1e-12
        v1, w1 = s.x_end[1], s.y_end[1]

        def stage2(T1, v1=v1, w1=w1):
            C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
            out = 0.0
            for d1, t, w2, q, lo, hi in ((v1, P.x_d, P.W2, P.Q_eff, -P.L_max, P.L_max),
                                         (w1, yL, P.W2y, P.Qy_eff, P.Ly_min, P.Ly_max)):
                b0, b1 = Tc * S1 * d1 - t[0], C1 * d1 - t[1]
                p = (q[0] * C1 * b0 + q[1] * S1 / Tc * b1) / (q[0] * C1**2 + q[1] * S1**2
                                                               / Tc**2)
                p = min(max(p, lo), hi)
                out += w2[0] * (b0 - C1 * p) ** 2 + w2[1] * (b1 - S1 * p / Tc) ** 2
            return out

        best2 = min(stage2(t) for t in np.linspace(P.T_min, P.T_max, 4001))
        assert stage2(s.T_s1) <= best2 * (1 + 1e-9) + 1e-12
        # cost is the holistic objective of the plan
        assert s.cost == pytest.approx(float(objective_3d(st, s.T_s0, s.T_s1, P, s.p_x,
                                                          s.p_y)[0]), rel=1e-12)


def test_holistic_beats_or_equals_sequential():
    rng = np.random.default_rng(9)
    st = _random_states(rng, 500)
    for P in PARAM_SETS:
        h = solve_holistic_3d_batch(st, P)
        s = solve_sequential_3d_batch(st, P)
        assert np.all(h.cost <= s.cost * (1 + 1e-9) + 1e-12)


@pytest.mark.parametrize("holistic", [True, False])
def test_batch_equals_scalar_on_every_row(holistic):
    rng = np.random.default_rng(10)
    st = _random_states(rng, 60)
    t_el = rng.uniform(0, 1.0, 60)
    stance = np.where(rng.random(60) < 0.5, "right", "left").tolist()
    P = PARAM_SETS[2]
    batch = (solve_holistic_3d_batch if holistic else solve_sequential_3d_batch)(
        st, P, t_el, stance=stance)
    one = solve_holistic_3d if holistic else solve_sequential_3d
    for i in range(60):
        s = one(*st[i], P, t_elapsed=float(t_el[i]), stance=stance[i])
        assert (batch.T_s0[i], batch.T_s1[i], batch.p_x[i], batch.p_y[i], batch.cost[i]) == \
            (s.T_s0, s.T_s1, s.p_x, s.p_y, s.cost), i
        assert plan_cost_3d(*st[i], s.T_s0, s.T_s1, s.p_x, s.p_y, P, stance[i]) == s.cost
    assert len(solve_holistic_3d_batch(np.empty((0, 4)), P)) == 0


@pytest.mark.parametrize("args,kwargs,words", [
    ((float("nan"), 0, 0, 0), {}, "x must be finite"),
    ((0, 0, float("inf"), 0), {}, "y must be finite"),
    ((0, 0, 0, "fast"), {}, "ydot must be a finite number"),
    ((0, 0, 0, 0), {"stance": "both"}, "stance must be 'right' or 'left'"),
    ((0, 0, 0, 0), {"stance": None}, "stance must be"),
    ((0, 0, 0, 0), {"t_elapsed": -0.1}, "t_elapsed must be >= 0"),
    ((0, 0, 0, 0), {"params": LipParams()}, "params must be a LipParams3D"),
])
@pytest.mark.parametrize("solver", [solve_holistic_3d, solve_sequential_3d])
def test_bad_scalar_input(solver, args, kwargs, words):
    with pytest.raises(ValueError, match=words):
        solver(*args, **kwargs)


@pytest.mark.parametrize("states,kwargs,words", [
    (np.zeros((3, 2)), {}, r"shape \(n, 4\)"),
    ([[0, 0, 0, np.nan]], {}, r"non-finite rows: \[0\]"),
    (np.zeros((2, 4)), {"stance": ["right"]}, r"stance must be a string or have shape"),
    (np.zeros((2, 4)), {"stance": ["right", "up"]}, r"bad rows: \[1\]"),
    (np.zeros((2, 4)), {"stance": "up"}, "stance must be 'right' or 'left'"),
    (np.zeros((2, 4)), {"t_elapsed": [0.1, -1]}, r"negative rows: \[1\]"),
])
def test_bad_batch_input(states, kwargs, words):
    with pytest.raises(ValueError, match=words):
        solve_holistic_3d_batch(states, **kwargs)


@pytest.mark.parametrize("search", ["Fast", None, 29])
def test_bad_search_is_refused(search):
    with pytest.raises(ValueError, match="search must be 'fast' or 'dense'"):
        solve_holistic_3d(0.0, 0.0, 0.0, 0.0, search=search)
    with pytest.raises(ValueError, match="search must be 'fast' or 'dense'"):
        solve_holistic_3d_batch(np.zeros((1, 4)), search=search)


def test_the_fast_3d_search_finds_the_dense_ones_optimum_on_random_robots():
    """As tests/test_solvers.py's, in 3-D: 150 random robots x 12 states,
    both stances, half with t_elapsed."""
    rng = np.random.default_rng(2931)
    for _ in range(150):
        lo_y = rng.uniform(-0.1, 0.1)
        P = LipParams3D(z_c=rng.uniform(0.5, 1.2), T_sd=rng.uniform(0.4, 1.0),
                        v_d=rng.uniform(-1, 1.5), T_min=rng.uniform(0.2, 0.6),
                        T_max=rng.uniform(0.8, 2.5), L_max=rng.uniform(0.2, 0.8),
                        W1=tuple(rng.uniform(0.05, 60, 2)), W2=tuple(rng.uniform(0.05, 60, 2)),
                        w_d=rng.uniform(0.0, 0.4), Ly_min=lo_y,
                        Ly_max=lo_y + rng.uniform(0.1, 0.6),
                        W1y=tuple(rng.uniform(0.05, 60, 2)),
                        W2y=tuple(rng.uniform(0.05, 60, 2)))
        st = np.column_stack([rng.uniform(-0.6, 0.6, 12), rng.uniform(-2.5, 2.5, 12),
                              rng.uniform(-0.3, 0.5, 12), rng.uniform(-1.5, 1.5, 12)])
        stance = np.where(rng.random(12) < 0.5, "left", "right")
        te = np.where(rng.random(12) < 0.5, P.T_min, rng.uniform(0, P.T_max, 12))
        fast = solve_holistic_3d_batch(st, P, te, stance)
        dense = solve_holistic_3d_batch(st, P, te, stance, search="dense")
        assert np.all(fast.cost <= dense.cost * (1 + 1e-9) + 1e-12)
        assert np.all(dense.cost <= fast.cost * (1 + 1e-9) + 1e-12)


@pytest.mark.parametrize("kwargs,field", [
    ({"Ly_min": 0.4, "Ly_max": 0.4}, "Ly_min"),
    ({"Ly_min": float("nan")}, "Ly_min"),
    ({"w_d": -0.1}, "w_d"),
    ({"w_d": "wide"}, "w_d"),
    ({"W1y": (0.0, 0.0)}, "W1y"),
    ({"W2y": (1.0, -1.0)}, "W2y"),
    ({"Qy": (1.0,)}, "Qy"),
    ({"T_min": 3.0}, "T_min"),
])
def test_bad_params_3d_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        LipParams3D(**kwargs)
    assert exc.value.field == field


def test_params_3d_round_trip_and_targets():
    P = PARAM_SETS[3]
    assert LipParams3D.from_dict(P.to_dict()) == P
    assert P.sagittal == LipParams.from_dict({k: v for k, v in P.to_dict().items()
                                              if k in LipParams.FIELDS})
    Tc = P.T_c
    assert P.y_R == pytest.approx((P.w_d / 2, P.w_d / (2 * Tc) * np.tanh(P.T_sd / (2 * Tc))))
    with pytest.raises(ParameterError, match="unknown parameter"):
        LipParams3D.from_dict({"w_e": 1.0})


def test_fixed_duration_footholds_are_the_brute_force_optimum():
    """footholds_3d against a dense grid over each foothold of the
    second-step error |x_2 - x_d|^2_W2 (eq. X2), clipped to the bounds."""
    P = LipParams3D(W2=(10.0, 1.0), W2y=(3.0, 2.0), Ly_min=0.05, Ly_max=0.3)
    Tc = P.T_c
    x_d, v_d = P.x_d
    y_L, yd_L = -P.y_R[0], -P.y_R[1]
    rng = np.random.default_rng(5)
    for _ in range(40):
        v1x, v1y = rng.uniform(-1.5, 2.0), rng.uniform(-1.0, 1.0)
        T = rng.uniform(P.T_min, P.T_max)
        C, S = np.cosh(T / Tc), np.sinh(T / Tc)
        px_grid = np.linspace(-P.L_max, P.L_max, 40001)
        py_grid = np.linspace(P.Ly_min, P.Ly_max, 40001)
        ex = P.W2[0] * (-C * px_grid + Tc * S * v1x - x_d) ** 2 + \
            P.W2[1] * (-S / Tc * px_grid + C * v1x - v_d) ** 2
        ey = P.W2y[0] * (-C * py_grid + Tc * S * v1y - y_L) ** 2 + \
            P.W2y[1] * (-S / Tc * py_grid + C * v1y - yd_L) ** 2
        px, py = footholds_3d(v1x, v1y, T, P)
        assert abs(px - px_grid[ex.argmin()]) <= 2 * P.L_max / 40000 + 1e-12
        assert abs(py - py_grid[ey.argmin()]) <= (P.Ly_max - P.Ly_min) / 40000 + 1e-12


@pytest.mark.parametrize("args, words", [((float("nan"), 0.1, 0.4), "xdot_1"),
                                         ((0.2, "left", 0.4), "ydot_1"),
                                         ((0.2, 0.1, 0.0), "T_s1 must be > 0"),
                                         ((0.2, 0.1, float("inf")), "T_s1")])
def test_fixed_duration_footholds_refuse_bad_input(args, words):
    with pytest.raises(InputError, match=words):
        footholds_3d(*args)


def test_the_live_stage_2_is_exact_on_random_robots():
    """Issue 29's false position on the exact derivative, on 300 random
    robots (both stances, with and without t_elapsed, planar and 3-D):
    within 1e-9 relative cost of a 4001-point grid polished by bounded
    Brent, and of the tables' Brent stage 2 (search_T1_stage2_on), which
    the touchdown arrays keep."""
    from lutgen.solvers._kernels import N_SEQ_GRID
    from lutgen.solvers._search import search_T1_stage2_fast, search_T1_stage2_on, stage2_grid

    rng = np.random.default_rng(2929)
    worst = 0.0
    for k in range(300):
        P = LipParams3D(z_c=rng.uniform(0.5, 1.2), T_min=rng.uniform(0.1, 0.4),
                        T_max=rng.uniform(0.5, 1.2), L_max=rng.uniform(0.05, 0.6),
                        v_d=rng.uniform(0.0, 0.8), T_sd=0.4, W1=tuple(rng.uniform(0.1, 5, 2)),
                        W2=tuple(rng.uniform(0.1, 5, 2)), Q=tuple(rng.uniform(0.1, 5, 2)),
                        Ly_min=rng.uniform(0.0, 0.1), Ly_max=rng.uniform(0.12, 0.4),
                        w_d=rng.uniform(0.1, 0.3))
        prm = P.as_array()
        g = stage2_grid(prm, N_SEQ_GRID)
        st = _random_states(rng, 1)[0]
        stance = "left" if k % 2 else "right"
        t_el = rng.uniform(0.0, P.T_min) if k % 4 >= 2 else 0.0
        s = solve_sequential_3d(*st, P, t_elapsed=t_el, stance=stance)
        # the solve's end-of-step velocities, in the right-stance frame
        sign = -1.0 if stance == "left" else 1.0
        v1, w1 = s.x_end[1], sign * s.y_end[1]
        for vel, ref in ((np.array([v1, w1]), stage2_reference(P, v1, w1)),
                         (np.array([v1]), stage2_reference(P, v1, None))):
            best = stage2_optimum(P, ref)
            fast = ref(search_T1_stage2_fast(vel, prm, g))
            table = ref(search_T1_stage2_on(vel, prm, g))
            assert fast <= best * (1 + 1e-9) + 1e-14, (k, fast, best)
            assert fast <= table * (1 + 1e-9) + 1e-14, (k, fast, table)
            worst = max(worst, (fast - best) / max(best, 1e-300))
        # the solve's own T_s1 is the fast search's, from the same velocities
        assert s.T_s1 == search_T1_stage2_fast(np.array([v1, w1]), prm, g)
    assert worst < 1e-9


# Three narrow dips a 57-point value grid misses by 7-27%: two planar, one 3-D
# (found by sweeping 120,000 states of such random robots against a
# 4001-point grid; the weights not listed are the defaults).
NARROW_DIPS = [
    (dict(z_c=0.9686777397362272, T_sd=0.9872098806401113, v_d=1.199270289319707,
          T_min=0.3039625470451697, T_max=1.3478267138924829, L_max=0.0925525231679489,
          W2=(37.06197746625108, 13.16708890006105), Q=(5.611012879263728, 27.67595716048942)),
     [-0.2523938371466965]),
    (dict(z_c=0.700691334984811, T_sd=0.7906318206514414, v_d=1.1482286880189685,
          T_min=0.1982470417886694, T_max=2.370513854246254, L_max=0.058883105854838746,
          W2=(48.576285954988194, 6.693878854504017), Q=(31.180678903321123, 37.90279752942345)),
     [-0.19734053696871978]),
    (dict(z_c=0.886085771605646, T_sd=0.6298354167511133, v_d=-0.21255613796947387,
          T_min=0.23376043243735037, T_max=1.8149329033336314, L_max=0.4907083776779144,
          W2=(2.7213110072533406, 20.268599395448103), Q=(49.95666748819157, 48.614015388200414),
          w_d=0.38961396184696295, Ly_min=-0.009176253599508244, Ly_max=0.4859312613912189,
          W2y=(24.14167411964151, 14.059076338241672), Qy=(13.771752113505347, 28.22559540731684)),
     [-1.5939761132302348, -0.03953633746366769]),
]


@pytest.mark.parametrize("kw, vel", NARROW_DIPS)
def test_the_live_stage_2_finds_a_dip_between_clip_breakpoints(kw, vel):
    """With a foothold weight Q other than W2 the stage-2 cost has kinks where
    a foothold meets its bound, and between two of them a dip narrower than
    the grid can hold the minimum, which the value grid (the touchdown
    tables' search) misses. The live search finds the breakpoints exactly
    and searches piece by piece."""
    from lutgen.solvers._kernels import N_SEQ_GRID
    from lutgen.solvers._search import search_T1_stage2_fast, search_T1_stage2_on, stage2_grid

    P = LipParams3D(**kw)
    prm = P.as_array()
    g = stage2_grid(prm, N_SEQ_GRID)
    v = np.array(vel)
    ref = stage2_reference(P, v[0], v[1] if v.size == 2 else None)
    best = stage2_optimum(P, ref)
    assert ref(search_T1_stage2_on(v, prm, g)) > best * 1.05  # the dip the grid misses
    assert ref(search_T1_stage2_fast(v, prm, g)) <= best * (1 + 1e-9)


def test_the_live_stage_2_is_exact_on_random_robots_with_their_own_q():
    """Wide random robots (small L_max, Q far from W2), 3,000 states: the
    live stage 2 is never worse than the independent 4001-point reference
    polished by bounded Brent by more than 1e-9 relative (issue 29's goal),
    and most states with a clip breakpoint were searched piece by piece."""
    from lutgen.solvers._kernels import N_SEQ_GRID
    from lutgen.solvers._search import _clip_knots, search_T1_stage2_fast, stage2_grid

    rng = np.random.default_rng(164)
    pieces = 0
    for k in range(150):
        P = wide_robot(rng)
        prm = P.as_array()
        g = stage2_grid(prm, N_SEQ_GRID)
        for _ in range(20):
            vel = rng.uniform(-3.0, 3.0, 2)[: 1 + k % 2]
            ref = stage2_reference(P, vel[0], vel[1] if k % 2 else None)
            best = stage2_optimum(P, ref)
            live = ref(search_T1_stage2_fast(vel, prm, g))
            assert live <= best * (1 + 1e-9) + 1e-15, (k, vel, live, best)
            pieces += _clip_knots(vel, prm, np.empty(16)) > 0
    assert pieces >= 300, pieces
