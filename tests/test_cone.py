"""The friction cone of the solvers, 2-D and 3-D (docs/solvers.md, "The
friction cone"), against the brute force of tests/_reference.py, which
shares no code with lutgen's kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _reference import (
    brute_holistic_3d_cone,
    brute_holistic_cone,
    brute_least_radius,
    brute_stage1_cone,
    brute_stage2_cone,
    cone_reach,
    cone_reach_3d,
    holistic_cost,
    stage1_cost,
    stage2_cost_cone,
)

import lutgen
from lutgen import LipParams, LipParams3D, ParameterError
from lutgen.solvers import _cone, _lip
from lutgen.solvers._solve import CONE_REASONS


def _robot(rng) -> LipParams:
    """A random planar robot on a floor of friction in [0.1, 1]."""
    return LipParams(z_c=rng.uniform(0.5, 1.2), T_min=rng.uniform(0.2, 0.6),
                     T_max=rng.uniform(0.8, 2.0), L_max=rng.uniform(0.2, 0.6),
                     v_d=rng.uniform(-0.3, 1.0), T_sd=rng.uniform(0.4, 0.9),
                     W1=tuple(rng.uniform(0.1, 10, 2)), W2=tuple(rng.uniform(0.1, 10, 2)),
                     Q=tuple(rng.uniform(0.1, 10, 2)), mu=rng.uniform(0.1, 1.0))


def _cases(seed: int, n: int):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        P = _robot(rng)
        m = P.cone_radius
        # states inside the cone, near its edge, and a few outside
        x = rng.uniform(-1.2, 1.2) * m
        xd = rng.uniform(-1.5, 1.5) * (m / P.T_c)
        out.append((P, x, xd))
    return out


# --- the parameter ------------------------------------------------------------

def test_mu_defaults_to_no_cone_and_keeps_the_metadata():
    P = LipParams()
    assert P.mu == math.inf and P.cone_radius == math.inf
    assert P.as_array()[_lip.CONE] == math.inf
    assert "mu" not in P.to_dict() and "mu" not in LipParams3D().to_dict()
    Q = LipParams(mu=0.4, z_c=0.7)
    assert Q.cone_radius == pytest.approx(0.28)
    assert Q.as_array()[_lip.CONE] == Q.cone_radius
    assert LipParams.from_dict(Q.to_dict()) == Q
    assert LipParams3D(mu=0.4).sagittal.mu == 0.4


@pytest.mark.parametrize("bad", [0, -0.1, math.nan, -math.inf, "0.3", True, None, [0.3]])
def test_bad_mu_is_refused_by_name(bad):
    with pytest.raises(ParameterError, match="mu must be") as e:
        LipParams(mu=bad)
    assert e.value.field == "mu"
    with pytest.raises(ParameterError, match="mu must be"):
        LipParams().replace(mu=bad)


# --- the holistic plan against the brute force --------------------------------

@pytest.mark.parametrize("seed", range(4))
def test_holistic_plans_are_the_brute_force_optimum_inside_the_cone(seed):
    worse = []
    for P, x, xd in _cases(seed, 12):
        plan = lutgen.solve_holistic(x, xd, P)
        assert all(math.isfinite(v) for v in (plan.T_s0, plan.T_s1, plan.p, plan.cost))
        r = P.cone_radius + plan.cone_excess
        # the plan keeps the CoM within r all along both steps, not only at their ends
        assert cone_reach(x, xd, plan.T_s0, plan.T_s1, plan.p, P) <= r + 1e-9
        assert plan.cost == pytest.approx(holistic_cost(x, xd, plan.T_s0, plan.T_s1, plan.p, P),
                                          rel=1e-12, abs=1e-15)
        if plan.cone_reason == CONE_REASONS[2]:
            continue
        assert plan.cone_excess == (0.0 if abs(x) <= P.cone_radius else
                                    pytest.approx(abs(x) - P.cone_radius, abs=1e-12))
        ref = brute_holistic_cone(x, xd, P)
        if plan.cost > ref * (1 + 1e-6) + 1e-12:
            worse.append((P, x, xd, plan.cost, ref))
    assert not worse


def test_a_wide_cone_changes_no_plan():
    """mu = 100 never binds on these states: the cone's solves find the
    optimum of the solver without one."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        P = _robot(rng).replace(mu=100.0)
        x, xd = rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.5)
        free = lutgen.solve_holistic(x, xd, P.replace(mu=math.inf), search="dense")
        cone = lutgen.solve_holistic(x, xd, P)
        assert cone.cone_excess == 0.0 and cone.cone_reason == ""
        assert cone.cost == pytest.approx(free.cost, rel=1e-7, abs=1e-13)
        # inside, each solve's plan is the one without a cone, bit for bit
        same = lutgen.solve_holistic(x, xd, P.replace(mu=math.inf))
        assert (cone.T_s0, cone.T_s1, cone.p, cone.cost) == (
            same.T_s0, same.T_s1, same.p, same.cost)
        seq = lutgen.solve_sequential(x, xd, P)
        ref = lutgen.solve_sequential(x, xd, P.replace(mu=math.inf))
        assert (seq.T_s0, seq.T_s1, seq.p, seq.cost, seq.cone_excess) == (
            ref.T_s0, ref.T_s1, ref.p, ref.cost, 0.0)


def test_the_cone_binds_and_the_plan_takes_short_steps():
    """On ice (mu 0.1) the plan of the paper's Table I state stays inside
    the cone, where the one without it leaves it, and costs more."""
    P = LipParams(mu=0.1)
    free = lutgen.solve_holistic(0.04, -0.12, LipParams())
    plan = lutgen.solve_holistic(0.04, -0.12, P)
    assert cone_reach(0.04, -0.12, free.T_s0, free.T_s1, free.p, P) > 0.1 + 1e-3
    assert plan.cone_excess == 0.0
    assert cone_reach(0.04, -0.12, plan.T_s0, plan.T_s1, plan.p, P) <= 0.1 + 1e-9
    assert abs(plan.p) <= 0.1 + 1e-12 and plan.cost > free.cost


# --- no plan inside: the least-violating one ------------------------------------

@pytest.mark.parametrize("solve", [lutgen.solve_holistic, lutgen.solve_sequential])
def test_a_state_with_no_plan_inside_gets_the_least_violating_one(solve):
    rng = np.random.default_rng(11)
    seen = 0
    for _ in range(40):
        P = _robot(rng)
        m = P.cone_radius
        x, xd = rng.uniform(0.5, 2.0) * m, rng.uniform(0.5, 3.0) * m / P.T_c
        plan = solve(x, xd, P)
        if plan.cone_reason != CONE_REASONS[2]:
            continue
        seen += 1
        assert plan.cone_excess > 0 and math.isfinite(plan.cost)
        reach = cone_reach(x, xd, plan.T_s0, plan.T_s1, plan.p, P)
        # its reach is the excess it reports, and no plan on a dense grid reaches less
        assert reach == pytest.approx(m + plan.cone_excess, rel=1e-9)
        assert reach <= brute_least_radius(x, xd, P) + 1e-9
    assert seen >= 10


def test_a_state_outside_with_a_plan_back_inside_says_so():
    P = LipParams(mu=0.2)
    plan = lutgen.solve_holistic(0.25, -0.9, P)  # outside, falling back towards the foot
    assert plan.cone_reason == CONE_REASONS[1]
    assert plan.cone_excess == pytest.approx(0.05, abs=1e-12)
    assert cone_reach(0.25, -0.9, plan.T_s0, plan.T_s1, plan.p, P) == pytest.approx(0.25)


# --- the sequential plan ------------------------------------------------------

@pytest.mark.parametrize("seed", range(3))
def test_sequential_stage_1_is_the_brute_force_one_inside_the_cone(seed):
    for P, x, xd in _cases(100 + seed, 15):
        plan = lutgen.solve_sequential(x, xd, P)
        r = P.cone_radius + (plan.cone_excess if plan.cone_reason == CONE_REASONS[2] else 0.0)
        assert cone_reach(x, xd, plan.T_s0, plan.T_s1, plan.p, P) <= max(r, abs(x)) + 1e-9
        if plan.cone_reason == CONE_REASONS[2]:
            continue
        f, _ = brute_stage1_cone(x, xd, P, r)
        mine = stage1_cost(x, xd, plan.T_s0, P)
        assert mine <= f * (1 + 1e-6) + 1e-12


@pytest.mark.parametrize("seed", range(3))
def test_sequential_stage_2_is_the_brute_force_one_inside_the_cone(seed):
    """From the end velocity of the plan's T_s0, its T_s1 is the least
    stage-2 cost over every next step that some foothold keeps inside the
    cone (the least radius with a plan where none is inside)."""
    bound = 0
    for P, x, xd in _cases(200 + seed, 60):
        plan = lutgen.solve_sequential(x, xd, P)
        r = P.cone_radius + (plan.cone_excess if plan.cone_reason == CONE_REASONS[2] else 0.0)
        Tc = P.T_c
        v1 = x / Tc * math.sinh(plan.T_s0 / Tc) + xd * math.cosh(plan.T_s0 / Tc)
        mine = float(stage2_cost_cone(v1, plan.T_s1, P, r * (1 + 1e-12)))
        f = brute_stage2_cone(v1, P, r)
        if f == math.inf:
            continue  # no next step inside: the least-violating plan's T_min
        assert mine <= f * (1 + 1e-6) + 1e-12, (P, x, xd, mine, f)
        # the cone bound the next step: the brute force without it is better
        free = brute_stage2_cone(v1, P, math.inf, n=2001)
        bound += free < f * (1 - 1e-6) - 1e-12
    assert bound >= 3, bound  # the cone bound stage 2 on some of them


# --- batches ------------------------------------------------------------------

@pytest.mark.parametrize("approach", ["holistic", "sequential"])
def test_a_batch_inside_the_cone_is_the_scalar_solve_bit_for_bit(approach):
    rng = np.random.default_rng(5)
    P = LipParams(mu=0.25)
    st = rng.uniform([-0.4, -1.5], [0.4, 1.5], (40, 2))
    batch = getattr(lutgen, f"solve_{approach}_batch")(st, P, t_elapsed=0.1, v_d=0.6)
    one = getattr(lutgen, f"solve_{approach}")
    for i, (x, xd) in enumerate(st):
        plan = one(x, xd, P, 0.1, v_d=0.6)
        assert (batch.T_s0[i], batch.T_s1[i], batch.p[i], batch.cost[i],
                batch.cone_excess[i]) == (plan.T_s0, plan.T_s1, plan.p, plan.cost,
                                          plan.cone_excess)
        assert CONE_REASONS[batch.cone_reason[i]] == plan.cone_reason
    assert (batch.cone_reason == 2).any() and (batch.cone_reason == 0).any()


def test_a_batch_without_a_cone_reports_none():
    b = lutgen.solve_holistic_batch(np.array([[0.04, -0.12], [0.3, 1.0]]), LipParams())
    assert (b.cone_excess == 0).all() and (b.cone_reason == 0).all()
    assert b.cone_reason.dtype == np.int8


# --- 3-D: the pyramid |x|, |y| <= mu z_c ----------------------------------------

def _robot_3d(rng) -> LipParams3D:
    P = _robot(rng)
    return LipParams3D(**P.to_dict(), w_d=rng.uniform(0.0, 0.3), Ly_min=rng.uniform(-0.1, 0.05),
                       Ly_max=rng.uniform(0.15, 0.5), W1y=tuple(rng.uniform(0.1, 10, 2)),
                       W2y=tuple(rng.uniform(0.1, 10, 2)), Qy=tuple(rng.uniform(0.1, 10, 2)),
                       v_y=rng.uniform(-0.2, 0.2))


def _cases_3d(seed: int, n: int):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        P = _robot_3d(rng)
        m, w = P.cone_radius, P.cone_radius / P.T_c
        st = np.array([rng.uniform(-1.2, 1.2) * m, rng.uniform(-1.5, 1.5) * w,
                       rng.uniform(-1.0, 1.0) * m, rng.uniform(-1.0, 1.0) * w])
        out.append((P, st))
    return out


@pytest.mark.parametrize("seed", range(3))
def test_3d_holistic_plans_are_the_brute_force_optimum_inside_the_pyramid(seed):
    worse, inside = [], 0
    for P, st in _cases_3d(200 + seed, 8):
        plan = lutgen.solve_holistic_3d(*st, P)
        assert all(math.isfinite(v) for v in (plan.T_s0, plan.T_s1, plan.p_x, plan.p_y))
        r = max(P.cone_radius + plan.cone_excess, abs(st[0]), abs(st[2]))
        assert cone_reach_3d(st, plan.T_s0, plan.T_s1, plan.p_x, plan.p_y, P) <= r + 1e-9
        if plan.cone_reason == CONE_REASONS[2]:
            continue
        inside += 1
        ref = brute_holistic_3d_cone(st, P)
        if plan.cost > ref * (1 + 1e-6) + 1e-12:
            worse.append((P, st, plan.cost, ref))
    assert not worse
    assert inside >= 3


@pytest.mark.parametrize("stance", ["right", "left"])
def test_3d_batches_and_stances_inside_the_pyramid(stance):
    """A batch is the scalar solve bit for bit, and a left stance is the
    mirror image of the right one with v_y negated."""
    rng = np.random.default_rng(9)
    P = LipParams3D(mu=0.3, v_y=0.1)
    st = rng.uniform([-0.3, -1.0, -0.25, -0.8], [0.3, 1.0, 0.25, 0.8], (20, 4))
    for approach in ("holistic", "sequential"):
        batch = getattr(lutgen, f"solve_{approach}_3d_batch")(st, P, 0.05, stance)
        one = getattr(lutgen, f"solve_{approach}_3d")
        for i in range(len(st)):
            plan = one(*st[i], P, 0.05, stance)
            assert (batch.T_s0[i], batch.T_s1[i], batch.p_x[i], batch.p_y[i], batch.cost[i],
                    batch.cone_excess[i]) == (plan.T_s0, plan.T_s1, plan.p_x, plan.p_y,
                                              plan.cost, plan.cone_excess)
            mirror = one(st[i, 0], st[i, 1], -st[i, 2], -st[i, 3], P.replace(v_y=-P.v_y), 0.05,
                         "left" if stance == "right" else "right")
            assert (mirror.T_s0, mirror.T_s1, mirror.p_x, mirror.cone_excess) == (
                plan.T_s0, plan.T_s1, plan.p_x, plan.cone_excess)
            assert mirror.p_y == -plan.p_y
        assert (batch.cone_reason == 0).any()


def test_3d_sequential_plans_stay_inside_the_pyramid():
    for P, st in _cases_3d(300, 20):
        plan = lutgen.solve_sequential_3d(*st, P)
        r = max(P.cone_radius + plan.cone_excess, abs(st[0]), abs(st[2]))
        assert cone_reach_3d(st, plan.T_s0, plan.T_s1, plan.p_x, plan.p_y, P) <= r + 1e-9
        assert math.isfinite(plan.cost)


def test_a_wide_pyramid_changes_no_3d_plan():
    for P, st in _cases_3d(400, 10):
        P = P.replace(mu=100.0)
        st = st * 0.3 / max(abs(st[0]), 1e-9) if abs(st[0]) > 0.3 else st
        for solve in (lutgen.solve_holistic_3d, lutgen.solve_sequential_3d):
            free = solve(*st, P.replace(mu=math.inf))
            cone = solve(*st, P)
            assert (cone.T_s0, cone.T_s1, cone.p_x, cone.p_y, cone.cost) == (
                free.T_s0, free.T_s1, free.p_x, free.p_y, free.cost)


@pytest.mark.parametrize("stance", ["right", "left"])
def test_3d_footholds_for_fixed_durations_keep_the_pyramid(stance):
    """footholds_3d with a cone (what the robot's touchdown lead places):
    at the holistic plan's durations, that plan's footholds; and the
    footholds without one where those stay inside."""
    for P, st in _cases_3d(500, 20):
        plan = lutgen.solve_holistic_3d(*st, P, stance=stance)
        if plan.cone_reason:
            continue
        v1x, v1y = plan.x_end[1], plan.y_end[1]
        got = lutgen.footholds_3d(v1x, v1y, plan.T_s1, P, stance)
        assert got == pytest.approx((plan.p_x, plan.p_y), abs=1e-12)
        free = lutgen.footholds_3d(v1x, v1y, plan.T_s1, P.replace(mu=math.inf), stance)
        reach = lutgen.plan_cone_excess(
            [*plan.x_end, *plan.y_end], 0.0, plan.T_s1, free, P, mu=1e-300)
        if reach <= P.cone_radius:
            assert got == free


# --- the searches' edges ----------------------------------------------------
# lutgen's three bisections (the least radius, the longest next step, the
# stage-2 span) skip the tests a closed-form estimate answers: here they
# are held to the plain bisection of the same test over the whole span, and
# each estimate to the edge it estimates.

def _bisect_edge(test, lo, hi, up):
    """The plain bisection: the least z that passes (``up``) or the largest."""
    while True:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            return hi if up else lo
        if test(mid) == up:
            hi = mid
        else:
            lo = mid


def _edge_cases(seed, n, three_d):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        P = _robot_3d(rng) if three_d else _robot(rng)
        m, w = P.cone_radius, P.cone_radius / P.T_c
        st = [rng.uniform(-1.3, 1.3) * m, rng.uniform(-2.0, 2.0) * w]
        if three_d:
            st += [rng.uniform(-1.1, 1.1) * m, rng.uniform(-1.2, 1.2) * w]
        lo0 = float(rng.choice([0.0, rng.uniform(0.0, P.T_min)]))
        ab = _cone._ab(np.array(st), P.T_c)
        yield P, np.array(st), lo0, ab, math.exp(lo0 / P.T_c), math.exp(P.T_max / P.T_c)


@pytest.mark.parametrize("three_d", [False, True])
def test_the_least_radius_is_the_bisections_and_its_estimate_the_edge(three_d):
    found = 0
    for P, st, lo0, ab, ulo, uhi in _edge_cases(11, 150, three_d):
        prm = P.as_array()
        m = P.cone_radius

        def test(r, ab=ab, ulo=ulo, uhi=uhi, prm=prm, P=P):
            return _cone._any_plan(ab, r, P.T_min, ulo, uhi, prm)

        if test(m):
            assert _cone.least_radius(st, lo0, prm) == m
            continue
        found += 1
        hi = 2.0 * m
        while not test(hi):
            hi *= 2.0
        edge = _bisect_edge(test, m, hi, True)
        assert _cone.least_radius(st, lo0, prm) == pytest.approx(edge, rel=1e-12, abs=0)
        assert _cone._radius_estimate(ab, ulo, uhi, prm) == pytest.approx(edge, rel=1e-12, abs=0)
    assert found > 30


@pytest.mark.parametrize("three_d", [False, True])
def test_the_longest_next_step_is_the_bisections_and_its_estimate_the_edge(three_d):
    found = exact = 0
    for P, st, lo0, ab, ulo, uhi in _edge_cases(12, 150, three_d):
        prm = P.as_array()
        prm[_lip.CONE] = m = _cone.least_radius(st, lo0, prm)

        def test(T, ab=ab, ulo=ulo, uhi=uhi, prm=prm, m=m):
            return _cone._any_plan(ab, m, T, ulo, uhi, prm)

        if test(P.T_max):
            assert _cone.cone_T_hi(st, lo0, prm) == P.T_max
            continue
        found += 1
        edge = _bisect_edge(test, P.T_min, P.T_max, False)
        # near the edge the test itself is noisy at the rounding of a double
        # root (about 1e-10 in T): both are edges of it
        assert _cone.cone_T_hi(st, lo0, prm) == pytest.approx(edge, rel=1e-9, abs=0)
        est = _cone._span_estimate(ab, m, ulo, uhi, prm)
        # exact with one plane; with two a lower bound where their windows cross
        assert est <= edge * (1.0 + 1e-9)
        exact += est == pytest.approx(edge, rel=1e-12, abs=0)
    assert found > 30
    assert exact == found if not three_d else exact > 0.8 * found


@pytest.mark.parametrize("three_d", [False, True])
def test_the_stage_2_span_is_the_bisections_and_its_estimate_the_edge(three_d):
    found = 0
    for P, st, _, _, _, _ in _edge_cases(13, 150, three_d):
        prm = P.as_array()
        m = P.cone_radius
        v1 = st[1::2].copy()  # end velocities anywhere near the windows

        def test(T, v1=v1, m=m, prm=prm):
            return _cone._holds(v1, T, m, prm)

        if test(P.T_max) or not test(P.T_min):
            continue
        found += 1
        edge = _bisect_edge(test, P.T_min, P.T_max, False)
        assert _cone.cone_window_top(v1, m, prm) == pytest.approx(edge, rel=1e-12, abs=0)
        est = min(_cone._tau_plane(P.T_c * v, m, prm, k) for k, v in enumerate(v1))
        assert est == pytest.approx(edge, rel=1e-12, abs=0)
    assert found > 20
