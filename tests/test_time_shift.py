"""The time shift: a query with an elapsed-time bound answered from the
table's plan for the state that much later, without a bound.

The identity (docs/policy.md): the objective depends on ``T_s0`` only through
the state at touchdown, ``Phi(T_s0) s = Phi(T_s0 - tau) Phi(tau) s``, so the
problem from ``s`` with ``T_s0 >= tau`` is the problem from ``Phi(tau) s``
with ``T_s0' = T_s0 - tau >= 0``, up to the upper bound ``T_s0' <= T_max -
tau``. It is checked here on the brute-force optimum (independent of the
solvers), on the exact solvers, and then the policy's rule row by row.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _reference import _objective, objective_3d
from scipy.optimize import minimize

from lutgen import (
    InputError,
    LipParams,
    LipParams3D,
    plan_cost,
    plan_cost_3d,
    solve_holistic,
    solve_holistic_3d,
)
from lutserve import Policy
from lutserve.policy._interp import shift_point, shift_rows


def _shift(P, state, te):
    tau = max(P.T_min - te, 0.0)
    return tau, shift_point(tuple(state), tau, P.T_c)


def test_shift_is_the_lip_flow():
    """Two shifts are one (the flow property), and rows equal points."""
    P = LipParams()
    s = (0.1, -0.4, 0.05, 0.3)
    a = shift_point(shift_point(s, 0.2, P.T_c), 0.3, P.T_c)
    np.testing.assert_allclose(a, shift_point(s, 0.5, P.T_c), rtol=1e-13, atol=1e-15)
    assert shift_point(s, 0.0, P.T_c) == s
    rows = shift_rows(np.array([s, s]), np.array([0.2, 0.5]), P.T_c)
    assert tuple(rows[1]) == shift_point(s, 0.5, P.T_c)
    assert tuple(shift_rows(np.array([s]), np.array([0.2]), P.T_c)[0]) == \
        shift_point(s, 0.2, P.T_c)


def _brute(objective, lo, hi, P, n=401):
    """min of ``objective(T0, T1)`` over T0 in [lo, hi], T1 in [T_min, T_max]:
    a dense grid polished by L-BFGS-B (as tests/_reference.py does)."""
    T0 = np.linspace(lo, hi, n)[:, None]
    T1 = np.linspace(P.T_min, P.T_max, n)[None, :]
    J = objective(T0, T1)
    i, j = np.unravel_index(np.argmin(J), J.shape)
    res = minimize(lambda v: float(objective(v[0], v[1])), x0=[T0[i, 0], T1[0, j]],
                   method="L-BFGS-B", bounds=[(lo, hi), (P.T_min, P.T_max)])
    return min(float(J[i, j]), float(res.fun))


@pytest.mark.parametrize("state,te", [((0.05, 0.3), 0.1), ((-0.2, 1.1), 0.35),
                                      ((0.15, -0.5), 0.0), ((0.0, 0.9), 0.5),
                                      ((0.05, 0.6, 0.08, -0.2), 0.25),
                                      ((-0.1, 1.2, -0.05, 0.4), 0.05)])
def test_identity_on_the_brute_force_optimum(state, te):
    """min over T_s0 in [tau, T_max] from s equals min over T_s0' in [0, T_max
    - tau] from the shifted state, by brute force (2-D and 3-D)."""
    if len(state) == 2:
        P = LipParams()

        def obj(st):
            return lambda T0, T1: _objective(st[0], st[1], T0, T1, P)[0]
    else:
        P = LipParams3D()

        def obj(st):
            return lambda T0, T1: objective_3d(st, T0, T1, P)[0]
    tau, s2 = _shift(P, state, te)
    bounded = _brute(obj(state), tau, P.T_max, P)
    shifted = _brute(obj(s2), 0.0, P.T_max - tau, P)
    assert bounded == pytest.approx(shifted, rel=1e-7, abs=1e-10)


def test_identity_on_the_exact_solvers():
    P, P3 = LipParams(), LipParams3D()
    rng = np.random.default_rng(0)
    used = 0
    for _ in range(150):
        s = rng.uniform([-0.4, -1.5, -0.15, -1.0], [0.4, 1.5, 0.4, 1.0])
        te = rng.uniform(0.0, P.T_min)
        tau, s2 = _shift(P3, s, te)
        opt = solve_holistic_3d(*s, P3, te)
        sh = solve_holistic_3d(*s2, P3)
        if sh.T_s0 <= P3.T_max - tau:
            used += 1
            c = plan_cost_3d(*s, tau + sh.T_s0, sh.T_s1, sh.p_x, sh.p_y, P3)
            assert c == pytest.approx(opt.cost, rel=1e-9, abs=1e-12)
        tau, (x2, xd2) = _shift(P, s[:2], te)
        opt2 = solve_holistic(s[0], s[1], P, te)
        sh2 = solve_holistic(x2, xd2, P)
        if sh2.T_s0 <= P.T_max - tau:
            c = plan_cost(s[0], s[1], tau + sh2.T_s0, sh2.T_s1, sh2.p, P)
            assert c == pytest.approx(opt2.cost, rel=1e-9, abs=1e-12)
    assert used > 100


def _check_rule(pol, state, te, v_d=None, stance=None):
    """One query against the rule written out: the shifted state's no-bound
    table answer when the table gives one within T_max, else the answer
    without the shift. Returns which branch applied."""
    P = pol.params
    kw3 = {} if stance is None else {"y": state[2], "ydot": state[3], "stance": stance}
    plan = pol.query(state[0], state[1], te, v_d=v_d, **kw3)
    tau, s2 = _shift(P, state, te)
    direct = Policy(pol.table, live=pol.live, time_shift=False, warm=False)
    if tau > 0.0:
        k2 = {} if stance is None else {"y": s2[2], "ydot": s2[3], "stance": stance}
        ref = pol.query(s2[0], s2[1], None, v_d=v_d, **k2)
        if ref.source == "table" and tau + ref.T_s0 <= P.T_max:
            assert plan == (tau + ref.T_s0, *ref[1:]), (state, te)
            return "shift"
    assert plan == direct.query(state[0], state[1], te, v_d=v_d, **kw3), (state, te)
    return "direct"


@pytest.mark.parametrize("which", ["phase", "speed"])
def test_policy_rule_row_by_row_2d(which, phase_table, speed_table):
    pol = Policy.open(phase_table if which == "phase" else speed_table, live="holistic")
    assert pol.time_shift and pol.describe()["time_shift"] is True
    rng = np.random.default_rng(1)
    seen = []
    for _ in range(300):
        s = rng.uniform([-0.55, -2.2], [0.55, 2.2])
        te = float(rng.uniform(0.0, 0.8))
        v = None if which == "phase" or rng.random() < 0.3 else float(rng.uniform(0.4, 1.6))
        seen.append(_check_rule(pol, s, te, v))
    assert seen.count("shift") > 30 and seen.count("direct") > 30


@pytest.mark.parametrize("which", ["flat", "phase"])
def test_policy_rule_row_by_row_3d(which, table_3d, phase_table_3d):
    pol = Policy.open(table_3d if which == "flat" else phase_table_3d)
    assert pol.time_shift
    rng = np.random.default_rng(2)
    seen = []
    for _ in range(300):
        s = rng.uniform([-0.5, -1.9, -0.25, -1.3], [0.5, 1.9, 0.5, 1.3])
        stance = "left" if rng.random() < 0.5 else "right"
        seen.append(_check_rule(pol, s, float(rng.uniform(0.0, 0.8)), stance=stance))
    assert seen.count("shift") > 20 and seen.count("direct") > 20


def test_shifted_answers_are_near_optimal(phase_table):
    """Against the exact solver with the bound: shifted answers are as good
    as table answers (within 1% + 1e-3 of the optimum)."""
    pol = Policy.open(phase_table, live="holistic")
    P = pol.params
    rng = np.random.default_rng(3)
    n = 3000
    st = rng.uniform([-0.5, -2.0], [0.5, 2.0], (n, 2))
    te = rng.uniform(0.0, P.T_min, n)
    b = pol.query_batch(st, te)
    direct = Policy(pol.table, live="holistic", time_shift=False).query_batch(st, te)
    assert b.source_code.mean() < direct.source_code.mean()  # fewer live solves
    changed = np.flatnonzero((b.source == "table") & (direct.source == "live"))
    assert changed.size > 100
    for i in changed[:300]:
        opt = solve_holistic(st[i, 0], st[i, 1], P, te[i]).cost
        c = plan_cost(st[i, 0], st[i, 1], b.T_s0[i], b.T_s1[i], b.p[i], P)
        assert c <= 1.01 * opt + 1e-3
        assert P.T_min - te[i] - 1e-12 <= b.T_s0[i] <= P.T_max


def test_default_is_off_for_2d_tables_without_a_phase_axis(paper_small_table):
    pol = Policy.open(paper_small_table)
    assert pol.time_shift is False and pol.describe()["time_shift"] is False
    on = Policy(pol.table, time_shift=True)
    st = np.random.default_rng(4).uniform([-0.5, -2.0], [0.5, 2.0], (2000, 2))
    a, b = pol.query_batch(st, 0.1), on.query_batch(st, 0.1)
    assert b.source_code.sum() < a.source_code.sum()
    # no bound (and a bound of 0): the shift changes nothing
    for t_arg in (None, 0.6, 1.0):
        a, b = pol.query_batch(st, t_arg), on.query_batch(st, t_arg)
        assert np.array_equal(a.T_s0, b.T_s0) and np.array_equal(a.reason_code, b.reason_code)


def test_without_a_live_solver_there_is_no_shift(phase_table):
    plain = Policy.open(phase_table, live=None)
    assert plain.time_shift  # the setting, unused: plain interpolation everywhere
    direct = Policy(plain.table, live=None, time_shift=False)
    st = np.random.default_rng(5).uniform([-0.3, -1.0], [0.3, 1.0], (500, 2))
    a, b = plain.query_batch(st, 0.2), direct.query_batch(st, 0.2)
    assert np.array_equal(a.T_s0, b.T_s0) and np.array_equal(a.p, b.p)
    assert plain.query(0.1, 0.5, 0.2) == direct.query(0.1, 0.5, 0.2)


@pytest.mark.parametrize("bad", ["yes", 1, 0, 1.0, "auto"])
def test_bad_time_shift(bad, phase_table, tmp_path):
    pol = Policy.open(phase_table, warm=False)
    with pytest.raises(InputError, match="time_shift must be True, False or None"):
        Policy(pol.table, time_shift=bad)
    # refused before the (missing) table is read
    with pytest.raises(InputError, match="time_shift must be True, False or None"):
        Policy.open(tmp_path / "missing.zarr", time_shift=bad)
    assert math.isfinite(pol.query(0.0, 0.5, 0.3).T_s0)
