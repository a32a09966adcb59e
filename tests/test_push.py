"""A push the plan knows (lutgen.Push): the solvers against a brute force
that integrates the forced LIP itself (docs/solvers.md, "A push that still
acts").

The reference propagates the current step with scipy's matrix exponential
of the forced pendulum (the state augmented by a constant 1), the push for
its duration and the free LIP after it, and then searches ``(T_s0, T_s1)``
on a dense grid with the exact clipped footholds of tests/_reference.py: it
shares neither the state shift nor the reduction to the paper's problem
with lutgen.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _reference import lateral_targets
from scipy.linalg import expm
from scipy.optimize import minimize

from lutgen import (
    InputError,
    LipParams,
    LipParams3D,
    Push,
    solve_during_push,
    solve_holistic,
    solve_holistic_3d,
)


def _forced(a, t, Tc):
    """The matrix exponential of the forced pendulum over ``t`` [s], on the
    state augmented by a constant 1."""
    return expm(np.array([[0.0, 1.0, 0.0], [1.0 / Tc**2, 0.0, a], [0.0, 0.0, 0.0]]) * t)


def _free(x, v, t, Tc):
    C, S = np.cosh(t / Tc), np.sinh(t / Tc)
    return C * x + Tc * S * v, S * x / Tc + C * v


def _plane(p0, v0, a, tau, T0, T1, Tc, w1, w2, t1, t2, lo, hi):
    """One plane's cost over the grid ``T0`` (n, 1) x ``T1`` (1, m): the
    current step pushed until ``min(T0, tau)``, then free; the next pushed
    for what is left of the push, then free; the foothold exact and clipped
    (the next step's end is affine in it)."""
    T0v = np.ravel(T0)
    e = np.empty((T0v.size, 2))
    F = np.empty((T0v.size, 3, 3))  # the next step's pushed part, per T0
    for i, t in enumerate(T0v):
        s = _forced(a, min(t, tau), Tc) @ np.array([p0, v0, 1.0])
        e[i] = _free(s[0], s[1], max(t - tau, 0.0), Tc)
        F[i] = _forced(a, max(tau - t, 0.0), Tc)
    x1, v1 = e[:, :1], e[:, 1:]
    r = np.maximum(tau - T0, 0.0)
    # after the pushed part: (x_r, v_r) = F (-p, v1, 1), affine in p
    gx = F[:, 0, 1:2] * v1 + F[:, 0, 2:3]
    gv = F[:, 1, 1:2] * v1 + F[:, 1, 2:3]
    hx, hv = -F[:, 0, 0:1], -F[:, 1, 0:1]
    g2 = _free(gx, gv, T1 - r, Tc)
    h2 = _free(hx, hv, T1 - r, Tc)
    num = w2[0] * h2[0] * (g2[0] - t2[0]) + w2[1] * h2[1] * (g2[1] - t2[1])
    p = np.clip(-num / (w2[0] * h2[0] ** 2 + w2[1] * h2[1] ** 2), lo, hi)
    x2, v2 = g2[0] + h2[0] * p, g2[1] + h2[1] * p
    return (w1[0] * (x1 - t1[0]) ** 2 + w1[1] * (v1 - t1[1]) ** 2
            + w2[0] * (x2 - t2[0]) ** 2 + w2[1] * (v2 - t2[1]) ** 2)


def _objective(st, push, T0, T1, P, stance="right"):
    """The 3-D holistic objective of the pushed problem (state in the
    stance's mirror frame, as the push), footholds exact and clipped."""
    x, xd, y, yd = st
    tau = push.duration
    J = _plane(x, xd, push.a_x, tau, T0, T1, P.T_c, P.W1, P.W2, P.x_d, P.x_d,
               *P.foothold_bounds)
    if isinstance(P, LipParams3D):
        yR, yL = lateral_targets(P, stance)
        J = J + _plane(y, yd, push.a_y, tau, T0, T1, P.T_c, P.W1y, P.W2y, yR, yL, P.Ly_min,
                       P.Ly_max)
    return J


def _brute(st, push, P, t_elapsed, stance="right", n=161):
    """The least cost over both kinds of plan: landing during the push
    (``T_s0`` in ``[lo, tau]``) and after it (``T_s0 - tau`` in the paper's
    bounds counted from the push's end), each on a dense grid polished by
    L-BFGS-B."""
    tau = push.duration
    lo = 0.0 if t_elapsed is None else max(P.T_min - t_elapsed, 0.0)
    best = math.inf
    for a, b in ((lo, min(tau, P.T_max)), (max(lo, tau), tau + P.T_max)):
        if b < a:
            continue
        T0 = np.linspace(a, b, n)[:, None]
        T1 = np.linspace(P.T_min, P.T_max, n)[None, :]
        J = _objective(st, push, T0, T1, P, stance)
        i, j = np.unravel_index(np.argmin(J), J.shape)
        best = min(best, float(J[i, j]))
        if b > a:
            res = minimize(lambda v: float(_objective(st, push, np.array([[v[0]]]), v[1], P,
                                                      stance)[0, 0]),
                           x0=[T0[i, 0], T1[0, j]], method="L-BFGS-B",
                           bounds=[(a, b), (P.T_min, P.T_max)])
            best = min(best, float(res.fun))
    return best, lo


def _random_push(rng, P):
    return Push(float(rng.uniform(-8, 8)), float(rng.uniform(-8, 8)),
                float(rng.uniform(0.0, 0.15)))


@pytest.mark.parametrize("stance", ["right", "left"])
def test_3d_holistic_is_the_pushed_optimum(stance):
    """Global against the brute force of the forced LIP, and its cost is
    the reference's cost of its own plan (so the reported cost is the
    pushed problem's)."""
    P = LipParams3D(z_c=0.65, T_sd=0.4, v_d=0.3, T_min=0.3, T_max=0.8, L_max=0.3, w_d=0.22,
                    Ly_min=0.06, Ly_max=0.3)
    rng = np.random.default_rng(7 if stance == "right" else 8)
    during = 0
    for _ in range(16):
        st = (rng.uniform(-0.15, 0.15), rng.uniform(-0.5, 0.9), rng.uniform(-0.05, 0.15),
              rng.uniform(-0.6, 0.6))
        push = _random_push(rng, P)
        t_el = None if rng.uniform() < 0.3 else float(rng.uniform(0, 0.4))
        plan = solve_holistic_3d(*st, P, t_el, stance, push=push)
        s = 1.0 if stance == "right" else -1.0
        mirror = (st[0], st[1], s * st[2], s * st[3])
        mpush = Push(push.a_x, s * push.a_y, push.duration)
        best, lo = _brute(mirror, mpush, P, t_el, stance)
        assert plan.T_s0 >= lo - 1e-12
        assert plan.cost <= best * (1 + 1e-6) + 1e-12
        # the plan's footholds are the exact ones, so the reference's cost
        # of its (T_s0, T_s1) is its cost
        own = float(_objective(mirror, mpush, np.array([[plan.T_s0]]), plan.T_s1, P,
                               stance)[0, 0])
        assert own == pytest.approx(plan.cost, rel=1e-9, abs=1e-12)
        during += plan.T_s0 < push.duration - 1e-9
    assert 0 < during < 16  # both kinds of plan were the optimum


def test_2d_holistic_is_the_pushed_optimum():
    P = LipParams()
    rng = np.random.default_rng(3)
    for _ in range(12):
        st = (rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 1.5), 0.0, 0.0)
        push = Push(float(rng.uniform(-5, 5)), 0.0, float(rng.uniform(0, 0.3)))
        t_el = float(rng.uniform(0.3, 0.8))
        plan = solve_holistic(st[0], st[1], P, t_el, push=push)
        best, lo = _brute(st, push, P, t_el)
        assert plan.T_s0 >= lo - 1e-12
        assert plan.cost <= best * (1 + 1e-6) + 1e-12


def test_an_ended_push_is_the_paper_plan():
    P = LipParams3D()
    st = (0.05, 0.7, 0.08, -0.2)
    for t_el in (None, 0.1, 0.7):
        assert solve_holistic_3d(*st, P, t_el, "left", push=Push(3.0, -2.0, 0.0)) == \
            solve_holistic_3d(*st, P, t_el, "left")
        assert solve_holistic(st[0], st[1], None, t_el, push=Push(3.0, 0.0, 0.0)) == \
            solve_holistic(st[0], st[1], None, t_el)


def test_a_push_without_force_is_the_paper_plan_now_or_after_it():
    """A force of 0 for tau: the plans that land during it are the paper's
    with T_s0 <= tau, those after it the paper's tau later (the state
    propagated by the free LIP, t_elapsed + tau); the better of the two."""
    P = LipParams()
    tau, x, v = 0.2, 0.02, 0.6
    C, S = math.cosh(tau / P.T_c), math.sinh(tau / P.T_c)
    for t_el in (0.5, 0.7):
        late = solve_holistic(C * x + P.T_c * S * v, S * x / P.T_c + C * v, P, t_el + tau)
        now = solve_holistic(x, v, P, t_el)
        plan = solve_holistic(x, v, P, t_el, push=Push(0.0, 0.0, tau))
        assert plan.cost == pytest.approx(min(now.cost, late.cost), rel=1e-9, abs=1e-15)
        during = solve_during_push(x, xdot=v, push=Push(0.0, 0.0, tau), params=P,
                                   t_elapsed=t_el)
        if t_el + tau < P.T_min:  # no touchdown may come during it
            assert during is None
        else:
            assert during is not None and during.T_s0 <= tau


@pytest.mark.parametrize("bad, match", [
    (dict(a_x=math.nan), "a_x must be finite"),
    (dict(a_y=math.inf), "a_y must be finite"),
    (dict(duration=-0.01), "duration must be >= 0"),
    (dict(a_x="1"), "a_x must be a finite number"),
    (dict(duration=True), "duration must be a finite number"),
])
def test_bad_push_is_refused(bad, match):
    with pytest.raises(InputError, match=match):
        Push(**bad)


def test_a_push_the_model_cannot_plan_is_refused():
    P = LipParams3D()
    with pytest.raises(InputError, match="duration must be <= T_min"):
        solve_holistic_3d(0.0, 0.5, 0.1, 0.0, P, push=Push(1.0, 0.0, P.T_min + 0.1))
    with pytest.raises(InputError, match="friction cone"):
        solve_holistic_3d(0.0, 0.5, 0.1, 0.0, P.replace(mu=0.5), push=Push(1.0, 0.0, 0.1))
    with pytest.raises(InputError, match="2-D solve takes Push.a_y = 0"):
        solve_holistic(0.0, 0.5, push=Push(1.0, 1.0, 0.1))
    with pytest.raises(InputError, match="push must be a lutgen.Push"):
        solve_holistic(0.0, 0.5, push=(1.0, 0.0, 0.1))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="t_elapsed must be >= 0"):
        solve_holistic_3d(0.0, 0.5, 0.1, 0.0, P, -1.0, push=Push(1.0, 0.0, 0.1))
    with pytest.raises(InputError, match="x must be"):
        solve_holistic_3d(math.nan, 0.5, 0.1, 0.0, P, push=Push(1.0, 0.0, 0.1))


# --- the policy: the same reduction over the table ------------------------------

def test_the_policy_answers_a_push_from_the_table_or_live(table_3d):
    """Policy.query(push=): the table's plan from the push's end (the query
    of the state it leaves, t_elapsed advanced by it, T_s0 counted from
    now, to the bit), or the live plan that lands during the push where
    that costs less."""
    from lutgen import plan_cost_3d, solve_during_push_3d
    from lutserve import Policy

    pol = Policy.open(table_3d, live="holistic")
    P = pol.params
    rng = np.random.default_rng(5)
    kinds = {"table": 0, "push": 0}
    for _ in range(40):
        stance = "right" if rng.uniform() < 0.5 else "left"
        t_el = [None, 0.3, P.T_min][int(rng.integers(3))]
        st = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(0.0, 0.8)),
              float(rng.uniform(0.0, 0.15)), float(rng.uniform(-0.4, 0.4)))
        push = Push(float(rng.uniform(-6, 6)), float(rng.uniform(-6, 6)),
                    float(rng.uniform(0.02, 0.3)))
        got = pol.query(st[0], st[1], t_el, y=st[2], ydot=st[3], stance=stance, push=push)
        x, v, y, w = push.start(st, P.T_c)
        after = pol.query(x, v, None if t_el is None else t_el + push.duration, y=y, ydot=w,
                          stance=stance)
        cost_after = plan_cost_3d(x, v, y, w, after.T_s0, after.T_s1, after.p_x, after.p_y,
                                  P, stance)
        during = solve_during_push_3d(*st, push, P, t_el, stance)
        if got.reason == "push":
            kinds["push"] += 1
            assert during is not None and during.cost < cost_after
            assert got == (during.T_s0, during.T_s1, during.p_x, during.p_y, "live", "push")
        else:
            kinds["table"] += after.source == "table"
            assert during is None or not during.cost < cost_after
            assert got == after._replace(T_s0=after.T_s0 + push.duration)
            assert got.T_s0 >= push.duration
    assert kinds["push"] > 0 and kinds["table"] > 0, kinds


def test_the_policy_refuses_a_bad_push(table_3d, paper_small_table):
    from lutserve import Policy

    pol = Policy.open(table_3d, live="holistic")
    with pytest.raises(InputError, match="push must be a lutgen.Push"):
        pol.query(0.0, 0.5, y=0.05, ydot=0.0, push={"a_x": 1.0})
    with pytest.raises(InputError, match="duration must be <= T_min"):
        pol.query(0.0, 0.5, y=0.05, ydot=0.0, push=Push(0.0, 1.0, 5.0))
    with pytest.raises(InputError, match="needs a live solver"):
        Policy.open(table_3d, live=None).query(0.0, 0.5, y=0.05, ydot=0.0,
                                                push=Push(0.0, 1.0, 0.1))
    with pytest.raises(InputError, match="give y and ydot"):
        pol.query(0.0, 0.5, push=Push(0.0, 1.0, 0.1))
    with pytest.raises(InputError, match="t_elapsed must be >= 0"):
        pol.query(0.0, 0.5, -0.1, y=0.05, ydot=0.0, push=Push(0.0, 1.0, 0.1))
    flat = Policy.open(paper_small_table, live="holistic")
    with pytest.raises(InputError, match="2-D solve takes Push.a_y = 0"):
        flat.query(0.0, 0.5, push=Push(0.0, 1.0, 0.1))


# --- the robot's estimate of the push (no physics: velocities made up) ----------

def _estimate():
    pytest.importorskip("mujoco")
    from lutserve.sim.robot._push import PUSH_THRESHOLD, PushEstimate

    return PushEstimate, PUSH_THRESHOLD


def _walk(est, floor, push, ticks, n_sub=2, mass=30.0):
    """Feed ``est`` a made-up walk: the floor's force ``floor(k)`` [N] and a
    push ``push(k)`` [N] over tick ``k``; returns each tick's onset."""
    v, seen = np.zeros(2), []
    for k in range(ticks):
        est.update(k * est.dt, v)
        seen.append(est.onset)
        for _ in range(n_sub):
            est.felt(floor(k))
        v = v + est.dt * (floor(k) + push(k)) / mass
    return seen


def test_the_estimate_is_the_force_the_floor_does_not_explain():
    PushEstimate, _ = _estimate()
    dt, f = 0.004, np.array([90.0, -120.0])
    est = PushEstimate(dt, 0.1, mass=30.0)
    # the floor's force varies; only the push is left unexplained
    seen = _walk(est, lambda k: np.array([40.0 * math.sin(k), -25.0 * math.cos(k)]),
                 lambda k: f if 10 <= k < 30 else np.zeros(2), 40)
    # seen at the first tick after its first, its onset the tick it began;
    # gone one tick after it ends
    assert seen[10] is None and seen[11] == pytest.approx(10 * dt)
    assert all(s == pytest.approx(10 * dt) for s in seen[11:31])
    assert seen[31] is None
    est2 = PushEstimate(dt, 0.1, mass=30.0)
    _walk(est2, lambda k: np.array([5.0, 5.0]), lambda k: f, 15)
    assert np.allclose(est2.a, f / 30.0)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # heading 90 deg
    p = est2.push(15 * dt, R)
    assert (p.a_x, p.a_y) == pytest.approx((f[1] / 30.0, -f[0] / 30.0))
    assert p.duration == pytest.approx(0.1 - (15 * dt - est2.onset))
    assert est2.push(est2.onset + 0.5, R).duration == 0.0


def test_a_force_below_the_threshold_is_no_push():
    PushEstimate, THRESHOLD = _estimate()
    est = PushEstimate(0.004, 0.1, mass=30.0)
    weak = np.array([0.9 * THRESHOLD * 30.0, 0.0])
    seen = _walk(est, lambda k: np.zeros(2), lambda k: weak, 20)
    assert all(s is None for s in seen) and est.push(0.0, np.eye(3)) is None


@pytest.mark.parametrize("bad", [0.0, -0.1, math.nan, math.inf, 1.5, "0.1", None])
def test_a_bad_prior_is_refused(bad):
    PushEstimate, _ = _estimate()
    with pytest.raises(InputError, match="duration must be in"):
        PushEstimate(0.004, bad)


def test_the_during_push_solvers_refuse_bad_input(paper_small_table):
    from lutgen import solve_during_push_3d
    from lutserve import Policy

    P = LipParams3D()
    with pytest.raises(InputError, match="push must be a lutgen.Push"):
        solve_during_push_3d(0.0, 0.5, 0.1, 0.0, None)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="ydot must be"):
        solve_during_push_3d(0.0, 0.5, 0.1, math.inf, Push(1.0, 0.0, 0.1), P)
    with pytest.raises(InputError, match="unknown stance|stance"):
        solve_during_push_3d(0.0, 0.5, 0.1, 0.0, Push(1.0, 0.0, 0.1), P, stance="up")
    with pytest.raises(InputError, match="t_elapsed must be >= 0"):
        solve_during_push(0.0, 0.5, Push(1.0, 0.0, 0.1), t_elapsed=-0.5)
    with pytest.raises(InputError, match="duration must be <= T_min"):
        solve_during_push(0.0, 0.5, Push(1.0, 0.0, 0.7))
    flat = Policy.open(paper_small_table, live="holistic")
    with pytest.raises(InputError, match="takes no y"):
        flat.query(0.0, 0.5, y=0.1, ydot=0.0, push=Push(1.0, 0.0, 0.1))
