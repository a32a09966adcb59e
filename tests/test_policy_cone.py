"""The policy with the floor's friction ``mu`` (issue 41): the table's plan
where it stays inside the friction cone, a live solve with the cone where it
does not, and the same over HTTP."""

import math

import httpx
import numpy as np
import pytest
from _server import serving

import lutgen
from lutgen import InputError, plan_cone_excess, plan_cone_excess_batch
from lutserve import Policy, create_app


def _queries(pol, n, seed):
    """States over the table's state axes (and a little past them), elapsed
    times, and stances (half left on a 3-D table)."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.array([a[i] for a in pol.table.axes[:pol.state_dims]]) for i in (0, -1))
    mid, half = (lo + hi) / 2, 0.55 * (hi - lo)
    st = rng.uniform(mid - half, mid + half, (n, pol.state_dims))
    te = rng.uniform(0.0, pol.params.T_min, n)
    stance = (np.where(rng.random(n) < 0.5, "right", "left") if pol.is_3d
              else np.full(n, "right"))
    return st, te, stance


def _batch(pol, st, te, stance, **kw):
    return pol.query_batch(st, te, **({"stance": stance} if pol.is_3d else {}), **kw)


def _fields(pol, b, rows):
    return np.array([getattr(b, f)[rows] for f in pol.walker.fields])


def _excess(pol, st, b, mu):
    feet = np.column_stack([b.p_x, b.p_y]) if pol.is_3d else b.p
    return plan_cone_excess_batch(st, b.T_s0, b.T_s1, feet, pol.params, mu=mu)


def _live(pol, st, te, side, mu):
    """The live solve with the cone, as a user would call it."""
    P = pol.params.replace(mu=mu)
    if pol.is_3d:
        s = lutgen.solve_sequential_3d(*st, P, te, side)
        return np.array([s.T_s0, s.T_s1, s.p_x, s.p_y]), s.cone_excess
    s = lutgen.solve_sequential(*st, P, te)
    return np.array([s.T_s0, s.T_s1, s.p]), s.cone_excess


def test_a_wide_cone_keeps_every_answer_bit_for_bit(any_table):
    """mu = 100 binds no plan of these tables: the answers (table and live)
    are those without a cone, bit for bit."""
    pol = Policy.open(any_table)
    st, te, stance = _queries(pol, 400, 0)
    for t in (None, te):
        free = _batch(pol, st, t, stance)
        wide = _batch(pol, st, t, stance, commands={"mu": 100.0})
        assert np.array_equal(_fields(pol, free, slice(None)), _fields(pol, wide, slice(None)))
        assert free.reason.tolist() == wide.reason.tolist()


def test_a_plan_that_leaves_the_cone_is_solved_live_with_it(any_table):
    pol = Policy.open(any_table)
    st, te, stance = _queries(pol, 600, 1)
    free = _batch(pol, st, te, stance)
    # the friction at which half the table's plans leave the cone
    reach = _excess(pol, st, free, 1e-300)  # |c - p| itself
    mu = float(np.median(reach[free.source == "table"])) / pol.params.z_c
    b = _batch(pol, st, te, stance, commands={"mu": mu})
    table = b.source == "table"
    cone = b.reason == "friction_cone"
    assert 20 < cone.sum() and 20 < table.sum()
    # table answers: the plans without a cone, inside it
    assert np.array_equal(_fields(pol, b, table), _fields(pol, free, table))
    assert (_excess(pol, st, b, mu)[table] == 0.0).all()
    # the rows that went live for the cone had a table answer outside it
    assert (free.source[cone] == "table").all()
    assert (_excess(pol, st, free, mu)[cone] > 0.0).all()
    # every live row is the live solve with the cone, bit for bit, and stays
    # inside where the solver does
    ex = _excess(pol, st, b, mu)
    for i in np.flatnonzero(b.source == "live")[::3]:
        plan, excess = _live(pol, st[i], te[i], stance[i], mu)
        assert np.array_equal(_fields(pol, b, i), plan), i
        assert ex[i] == pytest.approx(excess, abs=1e-12)


def test_a_query_is_its_batch_row(any_table):
    pol = Policy.open(any_table)
    st, te, stance = _queries(pol, 120, 2)
    mu = np.random.default_rng(2).uniform(0.15, 0.8, 120)
    b = _batch(pol, st, te, stance, commands={"mu": mu})
    names = pol.walker.state_axes
    for i in range(0, 120, 3):
        kw = dict(zip(names[2:], st[i, 2:], strict=True))
        if pol.is_3d:
            kw["stance"] = stance[i]
        q = pol.query(st[i, 0], st[i, 1], te[i], commands={"mu": mu[i]}, **kw)
        assert tuple(q[:-2]) == tuple(_fields(pol, b, i)), i
        assert (q.source, q.reason) == (b.source[i], b.reason[i])


def test_mu_with_other_commands(speed_table):
    """mu beside a speed command: the table's plan for that speed where it
    stays inside, else the live solve for that speed with the cone."""
    pol = Policy.open(speed_table)
    st, te, _ = _queries(pol, 200, 3)
    v = np.random.default_rng(3).uniform(0.7, 1.3, 200)
    b = pol.query_batch(st, te, commands={"mu": 0.4, "v_d": v})
    free = pol.query_batch(st, te, v_d=v)
    table = b.source == "table"
    assert np.array_equal(b.T_s0[table], free.T_s0[table]) and table.any()
    for i in np.flatnonzero(b.reason == "friction_cone")[:10]:
        s = lutgen.solve_sequential(*st[i], pol.params.replace(mu=0.4), te[i], v_d=v[i])
        assert (b.T_s0[i], b.T_s1[i], b.p[i]) == (s.T_s0, s.T_s1, s.p)


@pytest.mark.parametrize("bad", [0.0, -0.2, math.nan, math.inf, "ice", True, None, [0.1, 0.2]])
def test_bad_mu_is_refused_and_changes_nothing(paper_small_table, bad):
    pol = Policy.open(paper_small_table)
    before = pol.query(0.05, 0.4)
    with pytest.raises(InputError, match="mu"):
        pol.query(0.05, 0.4, commands={"mu": bad})
    with pytest.raises(InputError, match="mu"):
        pol.query_batch(np.zeros((3, 2)), commands={"mu": bad})
    assert pol.query(0.05, 0.4) == before


def test_plain_interpolation_cannot_answer_a_cone(paper_small_table):
    pol = Policy.open(paper_small_table, live=None)
    with pytest.raises(InputError, match="needs a live solver"):
        pol.query(0.05, 0.4, commands={"mu": 0.5})
    with pytest.raises(InputError, match="needs a live solver"):
        pol.query_batch(np.zeros((2, 2)), commands={"mu": 0.5})


def test_the_cone_excess_is_the_largest_reach_past_the_radius():
    """Against the plan sampled densely along both steps, 2-D and 3-D."""
    rng = np.random.default_rng(4)
    for P, dims in ((lutgen.LipParams(mu=0.36), 2), (lutgen.LipParams3D(mu=0.4), 4)):
        st = rng.uniform(-1.0, 1.0, (40, dims)) * np.tile([0.15, 0.8], dims // 2)
        solve = lutgen.solve_holistic_batch if dims == 2 else lutgen.solve_holistic_3d_batch
        plan = solve(st, P.replace(mu=math.inf))  # plans that leave the cone, and some inside
        feet = plan.p if dims == 2 else np.column_stack([plan.p_x, plan.p_y])
        reach = plan_cone_excess_batch(st, plan.T_s0, plan.T_s1, feet, P, mu=1e-300)
        P = P.replace(mu=float(np.median(reach)) / P.z_c)  # half the plans outside
        ex = plan_cone_excess_batch(st, plan.T_s0, plan.T_s1, feet, P)
        f = feet.reshape(40, -1)
        for i in range(40):
            reach = 0.0
            for k in range(dims // 2):
                x0, v0 = st[i, 2 * k], st[i, 2 * k + 1]
                t0 = np.linspace(0.0, plan.T_s0[i], 401) / P.T_c
                x = x0 * np.cosh(t0) + P.T_c * v0 * np.sinh(t0)
                v1 = x0 * np.sinh(t0[-1]) / P.T_c + v0 * np.cosh(t0[-1])
                t1 = np.linspace(0.0, plan.T_s1[i], 401) / P.T_c
                x2 = -f[i, k] * np.cosh(t1) + P.T_c * v1 * np.sinh(t1)
                reach = max(reach, np.abs(x).max(), np.abs(x2).max())
            assert ex[i] == pytest.approx(max(reach - P.cone_radius, 0.0), abs=1e-12)
            assert plan_cone_excess(st[i], plan.T_s0[i], plan.T_s1[i], f[i], P) == ex[i]
            # numbers as a control loop has them: a tuple, a list, nested, one foot bare
            T = (float(plan.T_s0[i]), float(plan.T_s1[i]))
            assert plan_cone_excess(tuple(st[i].tolist()), *T, tuple(f[i].tolist()), P) == ex[i]
            assert plan_cone_excess([st[i].tolist()], *T, [f[i].tolist()], P) == ex[i]
            if dims == 2:
                assert plan_cone_excess(list(st[i]), *T, float(f[i, 0]), P) == ex[i]
        assert 5 < (ex > 0).sum() < 35
        assert (plan_cone_excess_batch(st, plan.T_s0, plan.T_s1, feet, P.replace(
            mu=math.inf)) == 0.0).all()
        # a solver's own report is this
        one = (lutgen.solve_holistic if dims == 2 else lutgen.solve_holistic_3d)(*st[0], P)
        f0 = one.p if dims == 2 else (one.p_x, one.p_y)
        assert plan_cone_excess(st[0], one.T_s0, one.T_s1, f0, P) == one.cone_excess


@pytest.mark.parametrize("args, words", [
    (((0.0, 0.1, 0.2), 0.5, 0.5, 0.1), "state must be"),
    (((0.0, 0.1), 0.5, 0.5, (0.1, 0.2)), "state must be"),
    (((math.nan, 0.1), 0.5, 0.5, 0.1), "finite"),
    (((0.0, 0.1), "long", 0.5, 0.1), "T_s0 must be a finite number"),
    (((0.0, None), 0.5, 0.5, 0.1), "must be numbers"),
    ((("x", 0.1), 0.5, 0.5, 0.1), "must be numbers"),
    (((0.0, 0.1), 0.5, 0.5, [[0.1], 0.2]), "must be numbers"),
    (((0.0, 0.1), 0.5, 0.5, ()), "state must be"),
])
def test_bad_plans_for_the_cone_excess_are_refused(args, words):
    with pytest.raises(InputError, match=words):
        plan_cone_excess(*args, lutgen.LipParams(mu=0.3))
    with pytest.raises(InputError, match="mu must be > 0"):
        plan_cone_excess((0.0, 0.1), 0.5, 0.5, 0.1, mu=-1.0)
    with pytest.raises(InputError, match="mu must be > 0"):
        plan_cone_excess_batch(np.zeros((2, 2)), [0.5, 0.5], [0.5, 0.5], [0.1, 0.1], mu=0.0)
    with pytest.raises(InputError, match=r"T_s1 must have shape \(2,\)"):
        plan_cone_excess_batch(np.zeros((2, 2)), [0.5, 0.5], [0.5], [0.1, 0.1])
    with pytest.raises(InputError, match="feet must have shape"):
        plan_cone_excess_batch(np.zeros((2, 4)), [0.5, 0.5], [0.5, 0.5], [0.1, 0.1])


@pytest.fixture(scope="module")
def served(table_3d):
    with serving(create_app(table_3d)) as url, httpx.Client(base_url=url, timeout=30) as c:
        yield c, Policy.open(table_3d)


def test_mu_over_http_equals_the_policy(served):
    c, pol = served
    st, te, stance = _queries(pol, 60, 5)
    for i in range(0, 60, 4):
        body = dict(zip(("x", "xdot", "y", "ydot"), st[i].tolist(), strict=True))
        r = c.post("/v1/query", json=body | {"t_elapsed": te[i], "stance": stance[i],
                                             "mu": 0.35})
        assert r.status_code == 200, r.text
        q = pol.query(*st[i, :2], te[i], y=st[i, 2], ydot=st[i, 3], stance=stance[i],
                      commands={"mu": 0.35})
        assert r.json() == q._asdict()
    for mu in (0.35, np.linspace(0.2, 0.9, 60).tolist()):
        r = c.post("/v1/query/batch", json={"states": st.tolist(), "stance": stance.tolist(),
                                            "mu": mu})
        assert r.status_code == 200, r.text
        b = pol.query_batch(st, stance=stance, commands={"mu": mu})
        assert r.json()["p_x"] == b.p_x.tolist() and r.json()["reason"] == b.reason.tolist()
    info = c.get("/v1/table").json()
    assert "mu" in [cm["name"] for cm in info["commands"]]


@pytest.mark.parametrize("mu", [0, -0.5, "0.3", True, [0.3]])
def test_bad_mu_over_http_is_422(served, mu):
    c, _ = served
    r = c.post("/v1/query", json={"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0, "mu": mu})
    assert r.status_code == 422, r.text
    r = c.post("/v1/query/batch", json={"states": [[0.0, 0.5, 0.1, 0.0]], "mu": mu})
    assert r.status_code == 422 or mu == [0.3], r.text
    for body in (b'{"x": 0, "xdot": 0.5, "y": 0.1, "ydot": 0, "mu": NaN}',
                 b'{"x": 0, "xdot": 0.5, "y": 0.1, "ydot": 0, "mu": Infinity}'):
        r = c.post("/v1/query", content=body, headers={"content-type": "application/json"})
        assert r.status_code == 422 and "NaN" not in r.text
