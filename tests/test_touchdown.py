"""Answers at the elapsed-time bound of a 3-D table (lutgen.table._touchdown): the
touchdown table against a brute force, the cells' certificate against the
exact bounded optimum, the policy's answers against the exact optimum, and
the same answers in C."""

import math
import shutil

import numpy as np
import pytest
import zarr
from _reference import cost_3d, objective_3d

from lutgen import (
    TableError,
    export_table,
    load_table,
    solve_holistic_3d_batch,
)
from lutgen.solvers._lip import N_PARAMS_3D
from lutgen.table._flags import PROBE_ABS, PROBE_REL, REGRET_ABS, REGRET_REL
from lutgen.table._store import TOUCHDOWN_ARRAYS
from lutserve import Policy

BOX = np.array([[-0.45, 0.45], [-1.8, 1.8], [-0.2, 0.45], [-1.2, 1.2]])


@pytest.fixture(scope="module")
def table(table_3d):
    return load_table(table_3d)


@pytest.fixture(scope="module")
def pol(table_3d):
    return Policy.open(table_3d)


def _second_step(v1x, v1y, T1, P):
    """The next step's cost from the end-of-step velocities for durations T1
    (an array), both footholds the exact clipped least squares: x_2 from
    (-p_x, v1x), y_2 from (-p_y, v1y), targets x_d and y_L = -y_R. Written
    out here, not lutgen's."""
    Tc = P.T_c
    C, S = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
    total = np.zeros(np.shape(T1))
    for v, (wx, wv), (tx, tv), lo, hi in ((v1x, P.W2, P.x_d, -P.L_max, P.L_max),
                                          (v1y, P.W2y, (-P.y_R[0], -P.y_R[1]), P.Ly_min,
                                           P.Ly_max)):
        # x_2 = -C p + Tc S v, v_2 = -S p / Tc + C v: least squares in p, clipped
        a1, b1 = -C, Tc * S * v - tx
        a2, b2 = -S / Tc, C * v - tv
        p = np.clip(-(wx * a1 * b1 + wv * a2 * b2) / (wx * a1 ** 2 + wv * a2 ** 2), lo, hi)
        total += wx * (a1 * p + b1) ** 2 + wv * (a2 * p + b2) ** 2
    return total


def _second_step_brute(v1x, v1y, P, n=4001):
    """min over T_s1 (a dense grid) of :func:`_second_step`."""
    return float(_second_step(v1x, v1y, np.linspace(P.T_min, P.T_max, n), P).min())


def _first_step(st, T0, P):
    """The first step's error |x_1 - x_d|^2_W1 + |y_1 - y_R|^2_W1y of a
    right stance after T0, and the end-of-step velocities."""
    C, S = math.cosh(T0 / P.T_c), math.sinh(T0 / P.T_c)
    x1, v1x = C * st[0] + P.T_c * S * st[1], S * st[0] / P.T_c + C * st[1]
    y1, v1y = C * st[2] + P.T_c * S * st[3], S * st[2] / P.T_c + C * st[3]
    first = (P.W1[0] * (x1 - P.x_d[0]) ** 2 + P.W1[1] * (v1x - P.x_d[1]) ** 2
             + P.W1y[0] * (y1 - P.y_R[0]) ** 2 + P.W1y[1] * (v1y - P.y_R[1]) ** 2)
    return first, v1x, v1y


def test_touchdown_table_holds_the_second_step_optimum(table):
    """At random nodes of the touchdown table, its cost V is the brute-force
    minimum over T_s1 (4001 points) of the next step's cost with both exact
    clipped footholds, and its plan has that cost."""
    P, td = table.params, table.touchdown
    rng = np.random.default_rng(0)
    for _ in range(40):
        i, j = rng.integers(0, td.axes[0].size), rng.integers(0, td.axes[1].size)
        vx, vy = td.axes[0][i], td.axes[1][j]
        T1, px, py, V = td.values[i, j]
        brute = _second_step_brute(vx, vy, P)
        assert V <= brute + 1e-9 * max(1.0, brute)
        assert V >= brute - 1e-4 * max(1.0, brute)  # the grid's resolution
        # the stored plan's own cost is V: from a state whose first step is 0 s long
        st = np.array([0.0, vx, 0.0, vy])
        first = _first_step(st, 0.0, P)[0]
        assert cost_3d(st, 0.0, T1, px, py, P) - first == pytest.approx(V, rel=1e-9, abs=1e-9)
        assert P.T_min <= T1 <= P.T_max and abs(px) <= P.L_max and P.Ly_min <= py <= P.Ly_max


def test_touchdown_flags_mark_where_the_plan_jumps(table):
    """Some cells are flagged (where T_s1 or a foothold's active bound
    changes), most are clear."""
    f = table.touchdown.flag
    assert f.shape == tuple(a.size - 1 for a in table.touchdown.axes)
    assert 0 < np.mean(f > 0) < 0.1


def _bounded_optimum(st, b, P):
    """The exact holistic optimum with T_s0 >= b (lutgen's solver, itself
    checked against brute force in tests/test_solvers_3d.py)."""
    return float(solve_holistic_3d_batch(st[None, :], P, np.array([P.T_min - b])).cost[0])


def test_elapsed_from_certifies_the_bound_at_the_corners(table):
    """For cells with a finite elapsed_from, at every corner of the cell and
    at bounds b from it up to T_min, T_s0 = b with the best rest of the plan
    (a brute force over T_s1) costs at most the probe tolerance more than the
    exact bounded optimum (plus a grid's worth of slack)."""
    P, beta = table.params, table.elapsed_from
    axes = table.axes
    rng = np.random.default_rng(1)
    cells = np.argwhere(np.isfinite(beta))
    assert 0.5 < cells.shape[0] / beta.size <= 1.0
    checked = 0
    for c in cells[rng.choice(cells.shape[0], 12, replace=False)]:
        b0 = beta[tuple(c)]
        assert 0.0 <= b0 <= P.T_min
        for corner in range(16):
            idx = [c[d] + ((corner >> d) & 1) for d in range(4)]
            st = np.array([axes[d][idx[d]] for d in range(4)])
            for b in {b0, 0.5 * (b0 + P.T_min), P.T_min}:
                first, v1x, v1y = _first_step(st, b, P)
                at_bound = first + _second_step_brute(v1x, v1y, P)
                J = _bounded_optimum(st, b, P)
                assert at_bound <= (1 + 2 * PROBE_REL) * J + 2 * PROBE_ABS, (st, b, at_bound, J)
                checked += 1
    assert checked > 100


def test_the_certificate_refuses_where_the_optimum_leaves_the_bound(table):
    """Cells with an infinite elapsed_from exist where a corner's bounded
    optimum is not at the bound for b = T_min (checked exactly at one)."""
    P, beta = table.params, table.elapsed_from
    bad = np.argwhere(~np.isfinite(beta))
    assert bad.size
    found = False
    for c in bad[:40]:
        for corner in range(16):
            idx = [c[d] + ((corner >> d) & 1) for d in range(4)]
            st = np.array([table.axes[d][idx[d]] for d in range(4)])
            s = solve_holistic_3d_batch(st[None, :], P, np.array([0.0]))
            if s.T_s0[0] > P.T_min + 1e-6:
                found = True
                break
        if found:
            break
    assert found


def _queries(n, seed):
    rng = np.random.default_rng(seed)
    st = BOX[:, 0] + rng.random((n, 4)) * (BOX[:, 1] - BOX[:, 0])
    te = rng.uniform(0.0, 0.6, n)
    stance = np.where(rng.random(n) < 0.5, "right", "left")
    return st, te, stance


def test_bound_answers_are_near_the_exact_optimum(pol):
    """Queries answered at their bound (T_s0 = T_min - t_elapsed from the
    table) cost within the regret rule of the exact bounded optimum of the
    reference objective, on both stances; and there are many of them."""
    st, te, stance = _queries(1500, 2)
    a = pol.query_batch(st, te, stance=stance)
    b = pol.params.T_min - te
    at = (a.source_code == 0) & (a.T_s0 == b)
    assert at.mean() > 0.2
    ex = solve_holistic_3d_batch(st[at], pol.params, te[at], list(stance[at]))
    for k, i in enumerate(np.flatnonzero(at)):
        J = cost_3d(st[i], a.T_s0[i], a.T_s1[i], a.p_x[i], a.p_y[i], pol.params, stance[i])
        assert J <= (1 + REGRET_REL) * ex.cost[k] + REGRET_ABS, i


def test_bound_answers_scalar_equal_batch(pol):
    st, te, stance = _queries(400, 3)
    a = pol.query_batch(st, te, stance=stance)
    for i in range(0, 400, 3):
        q = pol.query(st[i, 0], st[i, 1], te[i], y=st[i, 2], ydot=st[i, 3], stance=stance[i])
        assert (q.T_s0, q.T_s1, q.p_x, q.p_y) == (a.T_s0[i], a.T_s1[i], a.p_x[i], a.p_y[i])
        assert q.source == a.source[i] and q.reason == a.reason[i]


def test_elapsed_bound_live_share_drops(pol, table_3d, tmp_path):
    """Against the same table without its touchdown data (as a table built
    before them reads): the rows that were live for the elapsed bound are
    answered from the table where their cell certifies it; every other row
    is answered bit for bit as before."""
    old = tmp_path / "old.zarr"
    shutil.copytree(table_3d, old)
    g = zarr.open_group(str(old), mode="r+")
    for name in ("elapsed_from", *TOUCHDOWN_ARRAYS, "touchdown_done"):
        del g[name]
    del g.attrs["touchdown"]
    zarr.consolidate_metadata(str(old))
    before = Policy.open(old)
    st, te, stance = _queries(3000, 4)
    a, o = pol.query_batch(st, te, stance=stance), before.query_batch(st, te, stance=stance)
    same = o.reason != "elapsed_bound"
    assert np.array_equal(a.T_s0[same], o.T_s0[same]) and np.array_equal(a.p_y[same], o.p_y[same])
    assert np.array_equal(a.reason_code[same], o.reason_code[same])
    was = np.mean(o.reason == "elapsed_bound")
    now = np.mean(a.reason == "elapsed_bound")
    assert was > 0.2 and now < 0.25 * was


def test_a_damaged_touchdown_table_is_refused(table_3d, tmp_path):
    bad = tmp_path / "bad.zarr"
    shutil.copytree(table_3d, bad)
    g = zarr.open_group(str(bad), mode="r+")
    g["touchdown_T_s1"][0, 0] = np.nan
    with pytest.raises(TableError, match="touchdown"):
        load_table(bad)


def test_c_answers_at_the_bound_equal_policy(pol, table_3d, tmp_path):
    from _clib import CC, CLib
    if CC is None:
        pytest.skip("no C compiler")
    export_table(table_3d, tmp_path / "ex")
    lib = CLib(tmp_path / "ex", tmp_path)
    t = lib.open(tmp_path / "ex" / "table.bin")
    assert t, lib.error()
    st, te, stance = _queries(3000, 5)
    a = pol.query_batch(st, te, stance=stance)
    c = lib.query_many(t, st, te, np.full(3000, np.nan), (stance == "left").astype(int))
    lib.lib.st_close(t)
    at = (a.source_code == 0) & (a.T_s0 == pol.params.T_min - te)
    assert at.sum() > 500
    assert np.array_equal(c["source"], a.source_code) and np.array_equal(c["reason"],
                                                                         a.reason_code)
    for f in ("T_s0", "T_s1", "p_x", "p_y"):
        assert np.array_equal(c[f][at], getattr(a, f)[at]), f
    # with a friction: the bound's answers too leave for the live solve
    # inside the cone where they leave it, as Policy's
    mu = 0.3
    a = pol.query_batch(st, te, stance=stance, commands={"mu": mu})
    t = lib.open(tmp_path / "ex" / "table.bin")
    c = lib.query_many(t, st, te, np.full(3000, np.nan), (stance == "left").astype(int),
                       mu=np.full(3000, mu))
    lib.lib.st_close(t)
    assert np.array_equal(c["source"], a.source_code) and np.array_equal(c["reason"],
                                                                         a.reason_code)
    assert ((a.reason_code == 6) & at).sum() > 0  # bound answers that left the cone
    for f in ("T_s0", "T_s1", "p_x", "p_y"):
        table = a.source_code == 0
        assert np.array_equal(c[f][table], getattr(a, f)[table]), f
        np.testing.assert_allclose(c[f][~table], getattr(a, f)[~table], rtol=0, atol=1e-9)


def test_objective_of_the_reference_agrees(table):
    """The reference objective (tests/_reference) and the formulas above
    describe one problem: a plan's cost is the first step's error plus the
    next step's cost from the end-of-step velocities."""
    P = table.params
    st = np.array([0.1, 0.3, 0.05, -0.2])
    T0, T1 = 0.4, 0.9
    whole = float(objective_3d(st, np.float64(T0), np.float64(T1), P)[0])
    first, v1x, v1y = _first_step(st, T0, P)
    second = float(_second_step(v1x, v1y, np.array([T1]), P)[0])
    assert whole == pytest.approx(first + second, rel=1e-12)


def test_touchdown_sections_are_as_documented(table, table_3d, tmp_path):
    """docs/export.md: the header says the touchdown sizes, and the sections
    after the main grid's flags hold elapsed_from, the two axes, the plan
    and the flags, in that order."""
    import struct

    from lutgen.export._export import HEADER_SIZE

    export_table(table_3d, tmp_path / "ex")
    data = (tmp_path / "ex" / "table.bin").read_bytes()
    has, reserved, nx, ny = struct.unpack_from("<II2Q", data, 168)
    td = table.touchdown
    assert (has, reserved, nx, ny) == (1, 0, td.axes[0].size, td.axes[1].size)
    pts, cells = table.values.shape[:-1], table.flag.shape
    # the parameters, then z_c and mu, then the axes
    off = (HEADER_SIZE + 8 * N_PARAMS_3D + 16 + 8 * sum(a.size for a in table.axes)
           + 8 * 4 * int(np.prod(pts)) + -(-int(np.prod(cells)) // 8) * 8)
    n = int(np.prod(cells))
    assert np.array_equal(np.frombuffer(data, "<f8", n, off), table.elapsed_from.ravel())
    off += 8 * n
    for ax in td.axes:
        assert np.array_equal(np.frombuffer(data, "<f8", ax.size, off), ax)
        off += 8 * ax.size
    vals = np.frombuffer(data, "<f8", nx * ny * 3, off).reshape(nx, ny, 3)
    assert np.array_equal(vals, td.values[..., :3])
    off += 8 * nx * ny * 3
    m = (nx - 1) * (ny - 1)
    assert np.array_equal(np.frombuffer(data, "u1", m, off).reshape(nx - 1, ny - 1), td.flag)
    assert off + -(-m // 8) * 8 == len(data)


def test_describe_names_the_touchdown_table(pol, table_3d):
    assert pol.describe()["touchdown"] == {"num": [101, 101]}
    assert Policy.open(table_3d, warm=False).table.touchdown is not None
