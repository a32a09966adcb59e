"""3-D tables with the speed commands as axes (v_d, v_y): each node is the
holistic optimum of its own commands (checked against the brute force
with its own lateral targets), a left stance is read at -v_y, and bad
commands are refused."""

import numpy as np
import pytest
from _reference import brute_holistic_3d, cost_3d
from conftest import STEER_TOML, _build

from lutgen import ConfigError, InputError, LipParams3D, parse_config, solve_holistic_3d
from lutserve import Policy


@pytest.fixture(scope="module")
def steer_policy(steer_table):
    return Policy.open(steer_table)


def _nodes(pol, rng, n):
    """``n`` random nodes of the table: (state, v_d, v_y)."""
    ax = dict(zip(pol.table.axis_names, pol.table.axes, strict=True))
    pick = {k: rng.choice(a, n) for k, a in ax.items()}
    st = np.column_stack([pick["x"], pick["xdot"], pick["y"], pick["ydot"]])
    return st, pick["v_d"], pick["v_y"]


def test_a_node_is_the_global_optimum_of_its_own_commands(steer_policy):
    """A table answer at a node is the live solve of the node's commands, and
    that plan is no worse than the brute force with the lateral targets of
    its v_y (a left stance: the mirrored node at -v_y)."""
    pol = steer_policy
    rng = np.random.default_rng(40)
    st, vd, vy = _nodes(pol, rng, 120)
    checked = 0
    for s, a, b, stance in zip(st, vd, vy, rng.choice(["right", "left"], len(st)),
                               strict=True):
        sg = 1.0 if stance == "right" else -1.0
        q = pol.query(s[0], s[1], y=sg * s[2], ydot=sg * s[3], stance=stance,
                      commands={"v_d": a, "v_y": sg * b})
        P = pol.params.replace(v_d=float(a), v_y=float(sg * b))
        live = solve_holistic_3d(s[0], s[1], sg * s[2], sg * s[3], P, stance=stance,
                                 search="dense")
        ref = brute_holistic_3d((s[0], s[1], sg * s[2], sg * s[3]), P, stance=stance)
        assert live.cost <= ref * (1 + 1e-9) + 1e-12
        if q.source == "table":
            checked += 1
            assert (q.T_s0, q.T_s1, q.p_x, q.p_y) == pytest.approx(
                (live.T_s0, live.T_s1, live.p_x, live.p_y), abs=1e-9)
            J = cost_3d((s[0], s[1], sg * s[2], sg * s[3]), q.T_s0, q.T_s1, q.p_x, q.p_y, P,
                        stance)
            assert J == pytest.approx(live.cost, rel=1e-9, abs=1e-12)
    assert checked >= 20, checked


def test_a_left_stance_is_the_right_one_mirrored_with_v_y_negated(steer_policy):
    """Off the nodes too, in one query and in a batch: the same plan to the
    bit, p_y negated, and the same source."""
    pol = steer_policy
    rng = np.random.default_rng(41)
    lo = [-0.4, -0.6, -0.15, -1.0, 0.0, -0.2]
    hi = [0.4, 1.6, 0.4, 1.0, 1.0, 0.2]
    pts = rng.uniform(lo, hi, (200, 6))
    right = pol.query_batch(pts[:, :4], stance="right",
                            commands={"v_d": pts[:, 4], "v_y": pts[:, 5]})
    mirror = pts[:, :4] * [1, 1, -1, -1]
    left = pol.query_batch(mirror, stance="left", commands={"v_d": pts[:, 4], "v_y": -pts[:, 5]})
    for f in ("T_s0", "T_s1", "p_x", "source_code"):
        assert np.array_equal(getattr(right, f), getattr(left, f))
    assert np.array_equal(right.p_y, -left.p_y)
    assert (right.source_code == 0).sum() >= 15  # the table answered some of them
    for i in range(0, 200, 25):  # a query is its batch row
        q = pol.query(*mirror[i, :2], y=mirror[i, 2], ydot=mirror[i, 3], stance="left",
                      commands={"v_d": pts[i, 4], "v_y": -pts[i, 5]})
        assert (q.T_s0, q.T_s1, q.p_x, q.p_y) == (left.T_s0[i], left.T_s1[i], left.p_x[i],
                                                  left.p_y[i])
    # mixed stances in one batch: each row as its own stance
    both = pol.query_batch(np.vstack([pts[:5, :4], mirror[:5]]),
                           stance=["right"] * 5 + ["left"] * 5,
                           commands={"v_d": np.tile(pts[:5, 4], 2),
                                     "v_y": np.concatenate([pts[:5, 5], -pts[:5, 5]])})
    assert np.array_equal(both.T_s0[:5], both.T_s0[5:])
    assert np.array_equal(both.p_y[:5], -both.p_y[5:])


def test_a_v_y_off_the_axis_is_solved_live_for_it(steer_policy):
    """The policy's live solve (sequential) of that stance with that v_y."""
    from lutgen import solve_sequential_3d

    pol = steer_policy
    for stance in ("right", "left"):
        q = pol.query(0.0, 0.4, y=0.1, ydot=-0.2, stance=stance, commands={"v_y": 0.35})
        assert q.source == "live" and q.reason == "out_of_domain"
        s = solve_sequential_3d(0.0, 0.4, 0.1, -0.2, pol.params.replace(v_y=0.35),
                                stance=stance)
        assert (q.T_s0, q.T_s1, q.p_x, q.p_y) == (s.T_s0, s.T_s1, s.p_x, s.p_y)


def test_a_table_with_its_own_v_y_reads_left_stances_live(tmp_path_factory):
    """Without a v_y axis a table holds right stances at its own v_y; a left
    stance needs -v_y, which it does not hold: solved live, for -v_y in its
    mirror frame, the same plan as the live solver of that stance."""
    toml = STEER_TOML.format(own="v_y = 0.1").replace(
        "[grid.v_y]\nmin = -0.2\nmax = 0.2\nnum = 3\n", "").replace(
        "chunks = [7, 9, 7, 7, 3, 3]", "chunks = [7, 9, 7, 7, 3]")
    pol = Policy.open(_build(tmp_path_factory, toml, "own_vy.zarr"))
    assert pol.params.v_y == 0.1
    rng = np.random.default_rng(42)
    pts = rng.uniform([-0.4, -0.6, -0.15, -1.0], [0.4, 1.6, 0.4, 1.0], (200, 4))
    right = pol.query_batch(pts, stance="right")
    left = pol.query_batch(pts * [1, 1, -1, -1], stance="left")
    assert (right.source_code == 0).sum() >= 15
    assert (left.source_code == 1).all() and (left.reason_code == 1).all()  # out of domain
    from lutgen import solve_sequential_3d_batch

    s = solve_sequential_3d_batch(pts * [1, 1, -1, -1], pol.params, stance="left")
    for f in ("T_s0", "T_s1", "p_x", "p_y"):
        assert np.array_equal(getattr(left, f), getattr(s, f))


@pytest.mark.parametrize("commands, words", [
    ({"v_y": float("nan")}, "v_y"),
    ({"v_y": "left"}, "v_y"),
    ({"v_y": [0.1, 0.2]}, "v_y"),
    ({"v_z": 0.1}, "unknown command 'v_z'"),
])
def test_bad_v_y_is_refused(steer_policy, commands, words):
    with pytest.raises(InputError, match=words):
        steer_policy.query(0.0, 0.4, y=0.1, ydot=-0.2, stance="left", commands=commands)


def test_v_y_is_for_3d_tables_and_finite():
    with pytest.raises(ConfigError, match="grid.v_y: a lateral parameter's axis"):
        parse_config({"grid": {"x": {"min": -0.5, "max": 0.5, "num": 5},
                               "xdot": {"min": -1.0, "max": 1.0, "num": 5},
                               "v_y": {"min": -0.2, "max": 0.2, "num": 3}}})
    with pytest.raises(ConfigError, match="params.v_y"):
        parse_config({"params": {"w_d": 0.2, "v_y": 0.3},
                      "grid": {"x": {"min": -0.5, "max": 0.5, "num": 5},
                               "xdot": {"min": -1.0, "max": 1.0, "num": 5},
                               "y": {"min": -0.1, "max": 0.3, "num": 5},
                               "ydot": {"min": -1.0, "max": 1.0, "num": 5},
                               "v_y": {"min": -0.2, "max": 0.2, "num": 3}}})
    from lutgen import ParameterError

    for bad in (float("inf"), "fast", True):
        with pytest.raises(ParameterError, match="v_y"):
            LipParams3D(v_y=bad)


def test_v_y_over_http_equals_the_policy(steer_policy):
    """A real server over loopback: the table lists v_y as a command axis,
    a query or a batch with v_y (either stance) is the policy's answer, and
    a bad v_y is a 422 that names it."""
    import httpx
    from _server import serving

    from lutserve.server import create_app

    pol = steer_policy
    rng = np.random.default_rng(44)
    pts = rng.uniform([-0.4, -0.6, -0.15, -1.0, 0.0, -0.2], [0.4, 1.6, 0.4, 1.0, 1.0, 0.2],
                      (60, 6))
    stances = rng.choice(["right", "left"], 60).tolist()
    with serving(create_app(pol.table.path)) as url, httpx.Client(base_url=url) as c:
        info = c.get("/v1/table").json()
        assert [a["name"] for a in info["axes"]][-2:] == ["v_d", "v_y"]
        assert info["axes"][-1]["role"] == "command" and info["axes"][-1]["min"] == -0.2
        for i in range(0, 60, 6):
            got = c.post("/v1/query", json={"x": pts[i, 0], "xdot": pts[i, 1], "y": pts[i, 2],
                                            "ydot": pts[i, 3], "stance": stances[i],
                                            "v_d": pts[i, 4], "v_y": pts[i, 5]}).json()
            q = pol.query(*pts[i, :2], y=pts[i, 2], ydot=pts[i, 3], stance=stances[i],
                          commands={"v_d": pts[i, 4], "v_y": pts[i, 5]})
            assert (got["T_s0"], got["T_s1"], got["p_x"], got["p_y"], got["source"]) == \
                (q.T_s0, q.T_s1, q.p_x, q.p_y, q.source)
        got = c.post("/v1/query/batch", json={"states": pts[:, :4].tolist(), "stance": stances,
                                              "v_d": pts[:, 4].tolist(),
                                              "v_y": pts[:, 5].tolist()}).json()
        q = pol.query_batch(pts[:, :4], stance=stances,
                            commands={"v_d": pts[:, 4], "v_y": pts[:, 5]})
        assert got["T_s0"] == q.T_s0.tolist() and got["p_y"] == q.p_y.tolist()
        for bad in ("fast", [0.1], None):
            body = {"x": 0.0, "xdot": 0.3, "y": 0.1, "ydot": 0.0, "v_y": bad}
            r = c.post("/v1/query", json=body)
            if bad is None:  # null: the table's own
                assert r.status_code == 200
            else:
                assert r.status_code == 422 and "v_y" in r.text, r.text
        r = c.post("/v1/query", content=b'{"x": 0, "xdot": 0.3, "y": 0.1, "ydot": 0, '
                   b'"v_y": NaN}', headers={"content-type": "application/json"})
        assert r.status_code == 422


# --- the touchdown table of a table with command axes ---------------------------

@pytest.fixture(scope="module")
def steer_td(tmp_path_factory):
    """The steered table with a touchdown table per command node (61 x 61)."""
    text = STEER_TOML.format(own="") + "\n[touchdown]\nnum = [61, 61]\n"
    return Policy.open(_build(tmp_path_factory, text, "steer_td.zarr"))


def _bound_queries(pol, n, seed):
    rng = np.random.default_rng(seed)
    st = rng.uniform([-0.4, -0.6, -0.15, -1.0], [0.4, 1.6, 0.4, 1.0], (n, 4))
    te = rng.uniform(0.0, pol.params.T_min, n)
    cmd = {"v_d": rng.uniform(0.0, 1.0, n), "v_y": rng.uniform(-0.2, 0.2, n)}
    stance = np.where(rng.random(n) < 0.5, "right", "left")
    return st, te, cmd, stance


def test_each_command_node_has_its_own_touchdown_table(steer_td):
    """At random nodes, the stored second step is the one of that node's
    commands (the lutgen solver, itself checked against brute force in
    tests/test_touchdown.py), and the flags span the command cells."""
    from lutgen.table._touchdown import touchdown_table

    td = steer_td.table.touchdown
    assert td.values.shape == (61, 61, 3, 3, 4) and td.flag.shape == (60, 60, 2, 2)
    P = steer_td.params
    for i, j in ((0, 2), (2, 0), (1, 1)):
        vd, vy = steer_td.table.axes[4][i], steer_td.table.axes[5][j]
        one = touchdown_table(P.replace(v_d=float(vd), v_y=float(vy)), td.axes)
        assert np.array_equal(one.values, td.values[:, :, i, j])
    assert 0 < np.mean(td.flag > 0) < 0.5


def test_bound_answers_of_a_steered_table_are_near_the_exact_optimum(steer_td):
    """Queries with commands answered at their bound cost within the regret
    rule of the exact bounded optimum of their commands (the brute force's
    objective with its own lateral targets), on both stances, but for 1 in
    100: the probes of a cell lie on its diagonal, and a cell of this table
    spans 0.5 m/s of v_d and 0.2 of v_y (1 of 152 here, 1.9% over)."""
    from lutgen import solve_holistic_3d_batch
    from lutgen.table._flags import REGRET_ABS, REGRET_REL

    pol = steer_td
    st, te, cmd, stance = _bound_queries(pol, 1200, 5)
    a = pol.query_batch(st, te, stance=stance, commands=cmd)
    b = pol.params.T_min - te
    at = np.flatnonzero((a.source_code == 0) & (a.T_s0 == b))
    assert at.size > 100, at.size
    over = []
    for i in at:
        P = pol.params.replace(v_d=float(cmd["v_d"][i]), v_y=float(cmd["v_y"][i]))
        ex = solve_holistic_3d_batch(st[i:i + 1], P, te[i:i + 1], [stance[i]]).cost[0]
        J = cost_3d(st[i], a.T_s0[i], a.T_s1[i], a.p_x[i], a.p_y[i], P, stance[i])
        assert J >= ex * (1 - 1e-9) - 1e-12  # the reference's optimum is the least
        if J > (1 + REGRET_REL) * ex + REGRET_ABS:
            over.append(J / ex - 1)
    assert len(over) <= 0.01 * at.size and max(over, default=0.0) < 0.05, over
    # a query is its batch row, and the table without the touchdown tables
    # sends those rows live
    for i in at[:20]:
        q = pol.query(st[i, 0], st[i, 1], te[i], y=st[i, 2], ydot=st[i, 3], stance=stance[i],
                      commands={"v_d": cmd["v_d"][i], "v_y": cmd["v_y"][i]})
        assert (q.T_s0, q.T_s1, q.p_x, q.p_y, q.source) == \
            (a.T_s0[i], a.T_s1[i], a.p_x[i], a.p_y[i], "table")


def test_the_touchdown_of_a_steered_table_is_asked_for_and_not_exported(steer_td, tmp_path):
    from lutgen import TableError, export_table

    plain = parse_config({"params": {"w_d": 0.2}, "grid": {
        "x": {"min": -0.4, "max": 0.4, "num": 5}, "xdot": {"min": -1.0, "max": 1.0, "num": 5},
        "y": {"min": -0.1, "max": 0.3, "num": 5}, "ydot": {"min": -1.0, "max": 1.0, "num": 5},
        "v_d": {"min": 0.5, "max": 1.5, "num": 3}}})
    assert plain.touchdown is None  # not by default: a table per node costs as much more
    with pytest.raises(ConfigError, match="without a t_elapsed axis"):
        parse_config({"params": {"w_d": 0.2}, "grid": {
            "x": {"min": -0.4, "max": 0.4, "num": 5},
            "xdot": {"min": -1.0, "max": 1.0, "num": 5},
            "y": {"min": -0.1, "max": 0.3, "num": 5},
            "ydot": {"min": -1.0, "max": 1.0, "num": 5},
            "t_elapsed": {"min": 0.0, "max": 0.6, "num": 3}}, "touchdown": {"num": [51, 51]}})
    with pytest.raises(TableError, match="touchdown table per command node"):
        export_table(steer_td.table.path, tmp_path / "c")
    assert not (tmp_path / "c").exists()


def test_a_speed_table_with_touchdown_tables_is_not_exported(tmp_path_factory, tmp_path):
    """The C library reads one touchdown table: a table with one per v_d node
    is refused in one line, and nothing is written."""
    from lutgen import TableError, export_table

    toml = STEER_TOML.format(own="").replace(
        "[grid.v_y]\nmin = -0.2\nmax = 0.2\nnum = 3\n", "").replace(
        "chunks = [7, 9, 7, 7, 3, 3]", "chunks = [7, 9, 7, 7, 3]") + "[touchdown]\nnum = [21, 21]\n"
    path = _build(tmp_path_factory, toml, "speed_td.zarr")
    with pytest.raises(TableError, match="touchdown table per command node"):
        export_table(path, tmp_path / "c")
    assert not (tmp_path / "c").exists()


# --- the C library ---------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("own", ["", "v_y = 0.1"])
def test_c_answers_with_v_y_equal_policy(steer_table, tmp_path_factory, tmp_path, own):
    """st_query_cmd against Policy on a steered table (and on one whose own
    v_y is 0.1, without the axis): states in and around the domain, with
    and without t_elapsed, v_d and v_y on, off and NaN (the table's own),
    both stances; table answers to the bit, live ones within 1e-9; and
    st_query is st_query_cmd with v_y NaN."""
    from _clib import CLib

    from lutgen import export_table

    if own:
        toml = STEER_TOML.format(own=own).replace(
            "[grid.v_y]\nmin = -0.2\nmax = 0.2\nnum = 3\n", "").replace(
            "chunks = [7, 9, 7, 7, 3, 3]", "chunks = [7, 9, 7, 7, 3]")
        table = _build(tmp_path_factory, toml, "own_vy_c.zarr")
    else:
        table = steer_table
    pol = Policy.open(table)
    out = tmp_path / "c"
    export_table(table, out)
    lib = CLib(out, tmp_path)
    rng = np.random.default_rng(45)
    n = 6000
    lo = np.array([-0.4, -0.6, -0.15, -1.0])
    span = np.array([0.8, 2.2, 0.55, 2.0])
    states = lo - 0.1 * span + rng.random((n, 4)) * 1.2 * span
    stance = rng.integers(0, 2, n)
    te = np.where(rng.random(n) < 0.5, -1.0, rng.uniform(0.0, 0.8, n))
    vd = np.where(rng.random(n) < 0.3, np.nan, rng.uniform(-0.1, 1.1, n))
    vy = np.where(rng.random(n) < 0.3, np.nan, rng.uniform(-0.3, 0.3, n))
    ref = {k: np.empty(n) for k in ("T_s0", "T_s1", "p_x", "p_y")}
    ref["source"], ref["reason"] = np.empty(n, np.int64), np.empty(n, np.int64)
    for i in range(n):
        cmd = {k: float(v) for k, v in (("v_d", vd[i]), ("v_y", vy[i])) if not np.isnan(v)}
        q = pol.query(states[i, 0], states[i, 1], None if te[i] < 0 else te[i], y=states[i, 2],
                      ydot=states[i, 3], stance="left" if stance[i] else "right",
                      commands=cmd or None)
        ref["T_s0"][i], ref["T_s1"][i], ref["p_x"][i], ref["p_y"][i] = q[:4]
        ref["source"][i] = 0 if q.source == "table" else 1
        from lutgen import REASON_CODES

        ref["reason"][i] = REASON_CODES.index(q.reason)
    t = lib.open(out / "table.bin")
    assert t, lib.error()
    try:
        c = lib.query_many(t, states, te, vd, stance, vy)
        plain = lib.query_many(t, states, te, vd, stance)
        nan_vy = lib.query_many(t, states, te, vd, stance, np.full(n, np.nan))
    finally:
        lib.lib.st_close(t)
    from test_export import _compare

    _compare(c, ref, f"steer {own}")
    for k in plain:
        assert np.array_equal(plain[k], nan_vy[k], equal_nan=True), k
    assert (ref["source"] == 0).sum() > 50 and (ref["source"] == 1).sum() > 300
