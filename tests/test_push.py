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
from scipy.linalg import expm
from scipy.optimize import minimize

from _reference import lateral_targets, plane_from_touchdown
from lutgen import (
    InputError,
    LipParams,
    LipParams3D,
    Push,
    solve_holistic,
    solve_holistic_3d,
    solve_sequential,
    solve_sequential_3d,
)


def _touchdown(p0, v0, a, tau, T0, Tc):
    """One plane's state at ``T0 >= tau``: ``tau`` of the forced pendulum,
    then the free one (matrix exponentials, one per ``T0``)."""
    forced = np.array([[0.0, 1.0, 0.0], [1.0 / Tc**2, 0.0, a], [0.0, 0.0, 0.0]])
    s = expm(forced * tau) @ np.array([p0, v0, 1.0])
    free = np.array([[0.0, 1.0], [1.0 / Tc**2, 0.0]])
    ends = np.array([expm(free * (t - tau)) @ s[:2] for t in np.ravel(T0)])
    return ends[:, 0].reshape(np.shape(T0)), ends[:, 1].reshape(np.shape(T0))


def _objective(st, push, T0, T1, P, stance="right"):
    """The 3-D holistic objective of the pushed problem (state in the
    stance's mirror frame, as the push), footholds exact and clipped."""
    x, xd, y, yd = st
    ex, dx = _touchdown(x, xd, push.a_x, push.duration, T0, P.T_c)
    J = plane_from_touchdown(ex, dx, T1, P.T_c, P.W1, P.W2, P.x_d, P.x_d,
                             *P.foothold_bounds)[0]
    if isinstance(P, LipParams3D):
        yR, yL = lateral_targets(P, stance)
        ey, dy = _touchdown(y, yd, push.a_y, push.duration, T0, P.T_c)
        J = J + plane_from_touchdown(ey, dy, T1, P.T_c, P.W1y, P.W2y, yR, yL, P.Ly_min,
                                     P.Ly_max)[0]
    return J


def _brute(st, push, P, t_elapsed, stance="right", n=161):
    lo = push.duration + (0.0 if t_elapsed is None
                          else max(P.T_min - t_elapsed - push.duration, 0.0))
    hi = push.duration + P.T_max
    T0 = np.linspace(lo, hi, n)[:, None]
    T1 = np.linspace(P.T_min, P.T_max, n)[None, :]
    J = _objective(st, push, T0, T1, P, stance)
    i, j = np.unravel_index(np.argmin(J), J.shape)
    res = minimize(lambda v: float(_objective(st, push, np.array([[v[0]]]), v[1], P,
                                              stance)[0, 0]),
                   x0=[T0[i, 0], T1[0, j]], method="L-BFGS-B", bounds=[(lo, hi),
                                                                        (P.T_min, P.T_max)])
    return min(float(J[i, j]), float(res.fun)), lo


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
    for _ in range(12):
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


def test_2d_holistic_is_the_pushed_optimum():
    P = LipParams()
    rng = np.random.default_rng(3)
    for _ in range(12):
        st = (rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 1.5), 0.0, 0.0)
        push = Push(float(rng.uniform(-5, 5)), 0.0, float(rng.uniform(0, 0.3)))
        t_el = float(rng.uniform(0, 0.6))
        plan = solve_holistic(st[0], st[1], P, t_el, push=push)
        best, lo = _brute(st, push, P, t_el)
        assert plan.T_s0 >= lo - 1e-12
        assert plan.cost <= best * (1 + 1e-6) + 1e-12


def test_no_push_and_an_ended_push_are_the_paper_plan():
    P = LipParams3D()
    st = (0.05, 0.7, 0.08, -0.2)
    for zero in (Push(), Push(3.0, -2.0, 0.0)):
        assert solve_holistic_3d(*st, P, 0.1, "left", push=zero) == \
            solve_holistic_3d(*st, P, 0.1, "left")
        assert solve_sequential_3d(*st, P, 0.1, push=zero) == solve_sequential_3d(*st, P, 0.1)
        flat = Push(zero.a_x, 0.0, zero.duration)
        assert solve_sequential(st[0], st[1], push=flat) == solve_sequential(st[0], st[1])


def test_a_push_without_force_waits_for_its_end():
    """A force of 0 for tau is the paper's plan ``tau`` later: the same
    state propagated by the free LIP, planned with t_elapsed + tau."""
    P = LipParams()
    tau, x, v = 0.2, 0.02, 0.6
    C, S = math.cosh(tau / P.T_c), math.sinh(tau / P.T_c)
    late = solve_holistic(C * x + P.T_c * S * v, S * x / P.T_c + C * v, P, 0.1 + tau)
    now = solve_holistic(x, v, P, 0.1, push=Push(0.0, 0.0, tau))
    assert now.T_s0 == pytest.approx(late.T_s0 + tau, abs=1e-12)
    assert (now.T_s1, now.p, now.cost) == pytest.approx((late.T_s1, late.p, late.cost),
                                                        abs=1e-12)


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
    with pytest.raises(InputError, match="duration must be <= T_max"):
        solve_holistic_3d(0.0, 0.5, 0.1, 0.0, P, push=Push(1.0, 0.0, P.T_max + 0.1))
    with pytest.raises(InputError, match="2-D solve takes Push.a_y = 0"):
        solve_holistic(0.0, 0.5, push=Push(1.0, 1.0, 0.1))
    with pytest.raises(InputError, match="push must be a lutgen.Push"):
        solve_holistic(0.0, 0.5, push=(1.0, 0.0, 0.1))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="t_elapsed must be >= 0"):
        solve_holistic_3d(0.0, 0.5, 0.1, 0.0, P, -1.0, push=Push(1.0, 0.0, 0.1))
    with pytest.raises(InputError, match="x must be"):
        solve_holistic_3d(math.nan, 0.5, 0.1, 0.0, P, push=Push(1.0, 0.0, 0.1))
