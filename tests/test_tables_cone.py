"""Tables with a friction cone (issue 41): a ``mu`` axis, the cone's edge in
the flag rule, and the policy, the evaluation and HTTP over such a table
(the C export's: tests/test_export.py)."""

import math

import httpx
import numpy as np
import pytest
from _server import serving
from conftest import TABLE_3D_TOML, _build, paper_toml
from scipy.interpolate import RegularGridInterpolator

import lutgen
from lutgen import CONE_ABS, Flag, plan_cone_excess_batch
from lutgen.table._flags import CONE_TOL, flag_rule
from lutserve import Policy, create_app


def _nodes(t):
    """Every node's state and mu, and the stored plans, flat."""
    mesh = np.meshgrid(*t.axes, indexing="ij")
    cols = np.column_stack([m.ravel() for m in mesh])
    vals = t.values.reshape(-1, t.values.shape[-1])
    return cols[:, :-1], cols[:, -1], vals


def _reach(P, states, vals):
    feet = vals[:, 2:4] if states.shape[1] == 4 else vals[:, 2]
    return plan_cone_excess_batch(states, vals[:, 0], vals[:, 1], feet, P, mu=1e-300)


def test_each_node_holds_the_optimum_with_its_own_cone(mu_table, mu_table_3d):
    for path in (mu_table, mu_table_3d):
        t = lutgen.load_table(path)
        states, mu, vals = _nodes(t)
        pick = np.random.default_rng(0).choice(len(mu), 300, replace=False)
        for m in np.unique(mu[pick]):
            rows = pick[mu[pick] == m]
            P = t.params.replace(mu=float(m))
            if t.walker.is_3d:
                s = lutgen.solve_holistic_3d_batch(states[rows], P, search="dense")
                ref = np.column_stack([s.T_s0, s.T_s1, s.p_x, s.p_y])
            else:
                s = lutgen.solve_holistic_batch(states[rows], P, search="dense")
                ref = np.column_stack([s.T_s0, s.T_s1, s.p])
            assert np.array_equal(vals[rows], ref)
        # the cone binds on some nodes, and some states have no plan inside
        side = _reach(t.params, states, vals) - mu * t.params.z_c
        assert (np.abs(side) <= CONE_TOL).mean() > 0.02 and (side > CONE_TOL).any()


def test_the_cone_edge_bit_is_where_the_corners_differ_or_the_centre_leaves(mu_table):
    """The 2-D rule recomputed from the stored plans alone: corners on
    different sides of their cones (inside, on, outside), or the average of
    the corners outside the centre's cone by more than CONE_ABS."""
    t = lutgen.load_table(mu_table)
    states, mu, vals = _nodes(t)
    z = t.params.z_c
    gap = _reach(t.params, states, vals) - mu * z
    side = np.where(gap > CONE_TOL, 1, np.where(gap < -CONE_TOL, -1, 0)).reshape(
        t.values.shape[:-1])
    corners = [side[i:side.shape[0] - 1 + i, j:side.shape[1] - 1 + j, k:3 + k]
               for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    differ = np.max(corners, axis=0) != np.min(corners, axis=0)
    v = vals.reshape(*side.shape, -1)
    centre_plan = np.mean([v[i:v.shape[0] - 1 + i, j:v.shape[1] - 1 + j, k:3 + k]
                           for i in (0, 1) for j in (0, 1) for k in (0, 1)], axis=0)
    centres = np.meshgrid(*[(a[1:] + a[:-1]) / 2 for a in t.axes], indexing="ij")
    cst = np.column_stack([centres[0].ravel(), centres[1].ravel()])
    cv = centre_plan.reshape(-1, 3)
    out = (plan_cone_excess_batch(cst, cv[:, 0], cv[:, 1], cv[:, 2], t.params, mu=1e-300)
           - centres[2].ravel() * z > CONE_ABS).reshape(differ.shape)
    bit = (t.flag & Flag.CONE_EDGE) != 0
    assert np.array_equal(bit, differ | out)
    assert 0.05 < bit.mean() < 0.95


def test_the_rule_in_the_attributes_names_the_cone_only_with_one(mu_table, mu_table_3d,
                                                                 paper_small_table):
    rule = lutgen.load_table(mu_table).attrs["flag_rule"]
    assert rule == flag_rule(cone=True) and rule["bits"]["cone_edge"] == 8
    assert lutgen.load_table(mu_table_3d).attrs["flag_rule"] == flag_rule(True, cone=True)
    plain = lutgen.load_table(paper_small_table).attrs["flag_rule"]
    assert "cone_edge" not in plain["bits"] and "cone_edge" not in plain


def _queries(pol, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.array([a[0] for a in pol.table.axes[:pol.state_dims]])
    hi = np.array([a[-1] for a in pol.table.axes[:pol.state_dims]])
    st = rng.uniform(lo, hi, (n, pol.state_dims))
    mu = rng.uniform(0.2, 0.8, n)
    stance = np.where(rng.random(n) < 0.5, "right", "left") if pol.is_3d else None
    return st, mu, stance


def test_table_answers_are_interpolated_over_mu_and_stay_near_the_cone(mu_table, mu_table_3d):
    for path in (mu_table, mu_table_3d):
        pol = Policy.open(path)
        st, mu, stance = _queries(pol, 800, 1)
        kw = {} if stance is None else {"stance": stance}
        b = pol.query_batch(st, commands={"mu": mu}, **kw)
        table = b.source == "table"
        assert 0.03 < table.mean() < 0.95
        t = pol.table
        # the multilinear interpolation of the stored plans, by scipy, in the
        # table's frame (left stances mirrored)
        sign = np.where(stance == "left", -1.0, 1.0) if pol.is_3d else np.ones(800)
        pt = st.copy()
        pt[:, 2:] *= sign[:, None]
        ref = RegularGridInterpolator(t.axes, t.values, bounds_error=False)(
            np.column_stack([pt, mu]))
        got = np.column_stack([getattr(b, f) for f in pol.walker.fields])
        if pol.is_3d:
            got[:, 3] *= sign
        np.testing.assert_allclose(got[table], ref[table], rtol=0, atol=1e-12)
        feet = np.column_stack([b.p_x, b.p_y]) if pol.is_3d else b.p
        ex = plan_cone_excess_batch(st, b.T_s0, b.T_s1, feet, pol.params, mu=mu)
        assert (ex[table] <= CONE_ABS).all() and (ex[table] == 0).any()
        # every live answer is a reason's, the cone's among them
        assert set(b.reason[~table]) <= {"friction_cone", "critical_line", "foothold_bound",
                                         "flagged_cell", "out_of_domain"}
        assert (b.reason == "friction_cone").any()


def test_a_query_without_mu_is_answered_at_the_tables_own(mu_table):
    pol = Policy.open(mu_table)
    st, _, _ = _queries(pol, 200, 2)
    own = pol.query_batch(st)
    at = pol.query_batch(st, commands={"mu": 0.6})
    assert np.array_equal(own.T_s0, at.T_s0) and own.reason.tolist() == at.reason.tolist()
    q = pol.query(float(st[0, 0]), float(st[0, 1]))
    assert (q.T_s0, q.reason) == (own.T_s0[0], own.reason[0])


def test_a_mu_off_the_axis_is_solved_live_with_it(mu_table):
    pol = Policy.open(mu_table)
    for mu in (0.1, 1.5):
        q = pol.query(0.05, 0.4, commands={"mu": mu})
        s = lutgen.solve_sequential(0.05, 0.4, pol.params.replace(mu=mu))
        assert (q.source, q.reason) == ("live", "out_of_domain")
        assert (q.T_s0, q.T_s1, q.p) == (s.T_s0, s.T_s1, s.p)


def test_a_table_with_one_mu_solves_another_live(tmp_path_factory):
    """params.mu without an axis: a query's other mu is off the table."""
    path = _build(tmp_path_factory, "[params]\nmu = 0.5\n" + paper_toml(11, 21), "mu1.zarr")
    pol = Policy.open(path)
    q = pol.query(0.05, 0.4, commands={"mu": 0.7})
    assert (q.source, q.reason) == ("live", "out_of_domain")
    assert pol.query(0.05, 0.4, commands={"mu": 0.5}) == pol.query(0.05, 0.4)


def test_plain_interpolation_of_a_mu_table_answers_every_mu(mu_table):
    pol = Policy.open(mu_table, live=None)
    st, mu, _ = _queries(pol, 100, 3)
    b = pol.query_batch(st, commands={"mu": mu})
    assert (b.source == "table").all() and np.isfinite(b.T_s0).all()


def test_evaluate_scores_the_cone(mu_table):
    from lutserve.policy._table import open_table
    from lutserve.sim._evaluate import evaluate

    hol, plain = evaluate(open_table(mu_table), samples=2000, modes=("holistic", None))
    assert hol.cone_violations == 0 and hol.within > 0.99 and hol.violations == 0
    assert len(hol.fallback_by_mu) == 3 and not plain.fallback_by_mu == []
    assert plain.cone_violations >= 0


def test_http_takes_mu_on_a_mu_table(mu_table):
    pol = Policy.open(mu_table)
    with serving(create_app(mu_table)) as base:
        r = httpx.post(f"{base}/v1/query", json={"x": 0.05, "xdot": 0.4, "mu": 0.35})
        assert r.status_code == 200, r.text
        q = pol.query(0.05, 0.4, commands={"mu": 0.35})
        assert (r.json()["T_s0"], r.json()["reason"]) == (q.T_s0, q.reason)
        for bad in (0, -0.3, "ice"):
            r = httpx.post(f"{base}/v1/query", json={"x": 0.05, "xdot": 0.4, "mu": bad})
            assert r.status_code == 422 and "mu" in r.text


def test_g1_mu_config_is_the_g1_table_with_a_mu_axis():
    g1 = lutgen.load_config("tables/g1.toml")
    mu = lutgen.load_config("tables/g1-mu.toml")
    assert mu.axis_names == (*g1.axis_names, "mu")
    assert mu.axis("mu").min == 0.1 and mu.axis("mu").max == 1.0 and mu.touchdown is None
    assert mu.params.replace(mu=math.inf) == g1.params
    assert [mu.axis(n) for n in g1.axis_names] == list(g1.axes)


def test_a_table_with_a_cone_has_no_touchdown_table():
    import tomllib

    from lutgen import ConfigError, parse_config

    text = TABLE_3D_TOML.format(phase="", phase_chunk="",
                                touchdown="\n[touchdown]\nnum = [101, 101]\n")
    text = text.replace("w_d = 0.2\n", "w_d = 0.2\nmu = 0.5\n")
    with pytest.raises(ConfigError, match=r"touchdown: a table with a friction cone"):
        parse_config(tomllib.loads(text))
    cfg = parse_config(tomllib.loads(text.replace("\n[touchdown]\nnum = [101, 101]\n", "")))
    assert cfg.touchdown is None and cfg.cone
    assert not parse_config(tomllib.loads(paper_toml(11, 21))).cone


def test_a_query_is_its_batch_row_on_a_mu_table(mu_table, mu_table_3d):
    for path in (mu_table, mu_table_3d):
        pol = Policy.open(path)
        st, mu, stance = _queries(pol, 90, 6)
        te = np.random.default_rng(6).uniform(0.0, pol.params.T_min, 90)
        kw = {} if stance is None else {"stance": stance}
        b = pol.query_batch(st, te, commands={"mu": mu}, **kw)
        assert len(set(b.reason)) > 2
        for i in range(0, 90, 2):
            extra = dict(zip(("y", "ydot"), st[i, 2:].tolist(), strict=False))
            if stance is not None:
                extra["stance"] = stance[i]
            q = pol.query(st[i, 0], st[i, 1], te[i], commands={"mu": mu[i]}, **extra)
            assert tuple(q[:-2]) == tuple(getattr(b, f)[i] for f in pol.walker.fields), i
            assert (q.source, q.reason) == (b.source[i], b.reason[i]), i
