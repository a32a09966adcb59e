"""lutserve.Policy: table answers where safe, live solves where not."""

import shutil
import threading

import numpy as np
import pytest
import zarr
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from lutgen import LipParams, solve_holistic, solve_sequential
from lutserve import Policy, TableError
from lutserve.policy._interp import Grid


@pytest.fixture(scope="module")
def policy(paper_small_table):
    return Policy.open(paper_small_table)


@pytest.fixture(scope="module")
def tables(paper_small_table):
    g = zarr.open_group(str(paper_small_table), mode="r")
    return {k: np.asarray(g[k][...]) for k in ("x", "xdot", "T_s0", "T_s1", "p", "flag")}


def _cell(tables, x, xd):
    i = min(np.searchsorted(tables["x"], x, side="right") - 1, tables["x"].size - 2)
    j = min(np.searchsorted(tables["xdot"], xd, side="right") - 1, tables["xdot"].size - 2)
    return i, j


def test_table_answers_equal_bilinear_interpolation(policy, tables):
    rgi = {k: RegularGridInterpolator((tables["x"], tables["xdot"]), tables[k])
           for k in ("T_s0", "T_s1", "p")}
    rng = np.random.default_rng(0)
    n_table = 0
    for x, xd in np.column_stack([rng.uniform(-0.5, 0.5, 400), rng.uniform(-2, 2, 400)]):
        plan = policy.query(x, xd)
        i, j = _cell(tables, x, xd)
        if tables["flag"][i, j] == 0:
            n_table += 1
            assert plan.source == "table" and plan.reason == ""
            for k in ("T_s0", "T_s1", "p"):
                assert getattr(plan, k) == pytest.approx(float(rgi[k]([x, xd])[0]), abs=1e-12)
        else:
            assert plan.source == "live"
    assert n_table > 250


def test_grid_points_return_the_stored_plan(policy, tables):
    for i, j in [(3, 5), (20, 40), (40, 80), (0, 0)]:
        x, xd = tables["x"][i], tables["xdot"][j]
        plan = Policy(policy.table, live=None).query(x, xd)
        assert plan.T_s0 == pytest.approx(tables["T_s0"][i, j], abs=1e-15)


def test_critical_line_goes_live_with_the_tables_parameters(policy, tables):
    P = policy.params
    xd = -0.8
    x = -P.T_c * xd + 1e-4  # just beside the critical line
    plan = policy.query(x, xd)
    assert plan.source == "live" and plan.reason == "critical_line"
    s = solve_sequential(x, xd, P)
    assert (plan.T_s0, plan.T_s1, plan.p) == (s.T_s0, s.T_s1, s.p)
    h = Policy(policy.table, live="holistic").query(x, xd)
    s = solve_holistic(x, xd, P)
    assert (h.T_s0, h.T_s1, h.p, h.reason) == (s.T_s0, s.T_s1, s.p, "critical_line")


def test_each_reason_is_reported(policy, tables):
    rng = np.random.default_rng(1)
    states = np.column_stack([rng.uniform(-0.6, 0.6, 5000), rng.uniform(-2.2, 2.2, 5000)])
    plans = policy.query_batch(states, t_elapsed=rng.uniform(0, 0.6, 5000))
    seen = set(plans.reason.tolist())
    assert {"", "out_of_domain", "critical_line", "foothold_bound", "flagged_cell",
            "elapsed_bound"} <= seen
    assert set(plans.source[plans.reason == ""].tolist()) == {"table"}
    assert set(plans.source[plans.reason != ""].tolist()) == {"live"}


def test_elapsed_bound(policy, tables):
    # a safe cell whose table T_s0 is short: a late t_elapsed forbids it
    ok = np.argwhere(tables["flag"] == 0)
    P = policy.params
    for i, j in ok:
        x = 0.5 * (tables["x"][i] + tables["x"][i + 1])
        xd = 0.5 * (tables["xdot"][j] + tables["xdot"][j + 1])
        plan = policy.query(x, xd)
        if plan.source == "table" and 0.05 < plan.T_s0 < 0.4:
            break
    else:
        pytest.fail("no safe cell with a short T_s0")
    t_el = P.T_min - plan.T_s0 - 0.02  # bound = T_s0 + 0.02 > the table's T_s0
    late = policy.query(x, xd, t_elapsed=t_el)
    assert late.source == "live" and late.reason == "elapsed_bound"
    assert late.T_s0 >= P.T_min - t_el - 1e-12
    early = policy.query(x, xd, t_elapsed=P.T_min)  # bound 0: the table's answer stands
    assert early.source == "table" and early.T_s0 == plan.T_s0
    plain = Policy(policy.table, live=None).query(x, xd, t_elapsed=t_el)
    assert plain.source == "table" and plain.T_s0 == plan.T_s0  # the baseline ignores it


def test_out_of_domain(policy):
    plan = policy.query(0.9, 0.0)
    assert plan.source == "live" and plan.reason == "out_of_domain"
    plain = Policy(policy.table, live=None)
    with pytest.raises(ValueError, match="outside the table's domain"):
        plain.query(0.9, 0.0)
    with pytest.raises(ValueError, match=r"rows \[1\] are outside"):
        plain.query_batch([[0.0, 0.0], [0.0, 3.0]])


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(x=st.floats(-0.7, 0.7), xd=st.floats(-2.5, 2.5),
       t_el=st.one_of(st.none(), st.floats(0, 3.0)),
       live=st.sampled_from(["sequential", "holistic"]))
def test_every_plan_respects_the_bounds(paper_small_table, x, xd, t_el, live):
    pol = _POLICIES.setdefault(live, Policy.open(paper_small_table, live=live))
    P: LipParams = pol.params
    plan = pol.query(x, xd, t_elapsed=t_el)
    lo0 = 0.0 if t_el is None else max(P.T_min - t_el, 0.0)
    assert lo0 - 1e-12 <= plan.T_s0 <= P.T_max + 1e-12
    assert P.T_min - 1e-12 <= plan.T_s1 <= P.T_max + 1e-12
    assert abs(plan.p) <= P.L_max + 1e-12
    batch = pol.query_batch([[x, xd]], t_elapsed=t_el)
    assert (batch.T_s0[0], batch.T_s1[0], batch.p[0]) == (plan.T_s0, plan.T_s1, plan.p)
    assert (batch.source[0], batch.reason[0]) == (plan.source, plan.reason)


_POLICIES: dict = {}




def test_shared_between_threads(policy):
    rng = np.random.default_rng(3)
    states = np.column_stack([rng.uniform(-0.5, 0.5, 400), rng.uniform(-2, 2, 400)])
    expected = [policy.query(x, xd) for x, xd in states]
    errors = []

    def worker():
        for _k in range(3):
            for (x, xd), e in zip(states, expected, strict=True):
                if policy.query(x, xd) != e:
                    errors.append((x, xd))

    threads = [threading.Thread(target=worker) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors


@pytest.mark.parametrize(
    "args, kwargs, words",
    [((float("nan"), 0.0), {}, "x must be finite"), ((0.0, float("-inf")), {}, "xdot must be"),
     (("1", None), {}, "xdot must be a finite number"), ((0.0, 0.0), {"t_elapsed": -1.0},
                                                         "t_elapsed must be >= 0"),
     ((0.0, 0.0), {"t_elapsed": float("nan")}, "t_elapsed must be finite"),
     ((True, 0.0), {}, "x must be a finite number")],
)
def test_bad_query_input(policy, args, kwargs, words):
    with pytest.raises(ValueError, match=words):
        policy.query(*args, **kwargs)


@pytest.mark.parametrize(
    "states, t_el, words",
    [([[0.0, np.nan]], None, "non-finite rows"), ([[0.0, 0.0, 1.0]], None, "shape"),
     ([[0.0, 0.0]] * 2, [0.1], r"shape \(2,\)"), ([[0.0, 0.0]], -0.5, "negative rows")],
)
def test_bad_batch_input(policy, states, t_el, words):
    with pytest.raises(ValueError, match=words):
        policy.query_batch(states, t_el)


def test_bad_live_mode(paper_small_table):
    with pytest.raises(ValueError, match="live must be"):
        Policy.open(paper_small_table, live="fast")  # type: ignore[arg-type]


def test_open_refuses_missing_incomplete_and_unknown_schema(paper_small_table, tmp_path):
    with pytest.raises(TableError, match="no such table"):
        Policy.open(tmp_path / "none.zarr")
    (tmp_path / "junk").mkdir()
    with pytest.raises(TableError, match="not a zarr group"):
        Policy.open(tmp_path / "junk")
    inc = tmp_path / "inc.zarr"
    shutil.copytree(paper_small_table, inc)
    zarr.open_group(str(inc), mode="r+").attrs["complete"] = False
    zarr.consolidate_metadata(str(inc))
    with pytest.raises(TableError, match="incomplete"):
        Policy.open(inc)
    new = tmp_path / "new.zarr"
    shutil.copytree(paper_small_table, new)
    zarr.open_group(str(new), mode="r+").attrs["schema_version"] = 99
    zarr.consolidate_metadata(str(new))
    with pytest.raises(TableError, match="schema 99"):
        Policy.open(new)


# --- The N-D interpolation kernel --------------------------------------------

def test_grid_is_exact_on_multilinear_functions_in_3d():
    axes = [np.linspace(0, 1, 5), np.linspace(-1, 1, 7), np.linspace(2, 3, 4)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    vals = np.stack([1 + X + 2 * Y - Z, X * Y, X * Y * Z], axis=-1)
    flags = np.zeros((4, 6, 3), dtype=np.uint8)
    g = Grid(axes, vals, flags)
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 1, 200), rng.uniform(-1, 1, 200),
                           rng.uniform(2, 3, 200)])
    out, reason = g.query(pts, np.full(200, -1.0))[:2]
    x, y, z = pts.T
    assert np.all(reason == 0)
    np.testing.assert_allclose(out, np.vstack([1 + x + 2 * y - z, x * y, x * y * z]),
                               atol=1e-12)
    a, b, c, _, code = g.query_one(tuple(pts[0]), -1.0)
    assert (a, b, c) == tuple(out[:, 0]) and code == 0


def test_grid_reports_flagged_cells_and_domain():
    axes = [np.linspace(0, 1, 3), np.linspace(0, 1, 3)]
    vals = np.zeros((3, 3, 3))
    flags = np.array([[0, 1], [2, 4]], dtype=np.uint8)
    g = Grid(axes, vals, flags)
    pts = np.array([[0.2, 0.2], [0.2, 0.7], [0.7, 0.2], [0.7, 0.7], [1.2, 0.5], [1.0, 1.0]])
    ans = g.query(pts, np.full(6, -1.0))
    assert ans.reason.tolist() == [0, 2, 3, 4, 1, 4]
    assert ans.source.tolist() == [0, 1, 1, 1, 1, 1]
    assert (ans.live, ans.out_of_domain, ans.non_finite) == (5, 1, 0)
    plain = g.query(pts, np.full(6, -1.0), plain=True)
    assert plain.reason.tolist() == plain.source.tolist() == [0] * 6
    assert (plain.live, plain.out_of_domain) == (5, 1)
    nan = g.query(np.array([[0.2, np.nan], [np.inf, 0.2], [0.2, 0.2]]), np.full(1, -1.0))
    assert nan.non_finite == 2 and nan.reason.tolist() == [1, 1, 0]


def test_grid_rejects_inconsistent_shapes():
    axes = [np.linspace(0, 1, 3), np.linspace(0, 1, 4)]
    with pytest.raises(ValueError, match="values shape"):
        Grid(axes, np.zeros((3, 3, 3)), np.zeros((2, 3), np.uint8))
    with pytest.raises(ValueError, match="cell flags shape"):
        Grid(axes, np.zeros((3, 4, 3)), np.zeros((3, 3), np.uint8))
    with pytest.raises(ValueError, match="increasing"):
        Grid([np.array([0.0, 0.0, 1.0]), axes[1]], np.zeros((3, 4, 3)),
             np.zeros((2, 3), np.uint8))
    with pytest.raises(ValueError, match="3 fields .* or 4"):
        Grid(axes, np.zeros((3, 4, 2)), np.zeros((2, 3), np.uint8))


def test_evaluate_rejects_too_few_samples(policy):
    from lutserve.sim._evaluate import evaluate

    with pytest.raises(ValueError, match="samples must be >= 2"):
        evaluate(policy.table, samples=1)
    with pytest.raises(ValueError, match="time_shift must be True, False or None"):
        evaluate(policy.table, samples=100, time_shift="on")


def test_batch_reasons_are_small_integer_codes(paper_small_table):
    from lutserve import REASON_CODES, SOURCE_CODES

    pol = Policy.open(paper_small_table)
    rng = np.random.default_rng(11)
    st = np.column_stack([rng.uniform(-0.6, 0.6, 3000), rng.uniform(-2.2, 2.2, 3000)])
    b = pol.query_batch(st, rng.uniform(0, 0.8, 3000))
    assert b.source_code.dtype == np.uint8 and b.reason_code.dtype == np.uint8
    assert SOURCE_CODES == ("table", "live")
    assert REASON_CODES == ("", "out_of_domain", "critical_line", "foothold_bound",
                            "flagged_cell", "elapsed_bound", "friction_cone", "push")
    assert b.source.tolist() == [SOURCE_CODES[c] for c in b.source_code]
    assert b.reason.tolist() == [REASON_CODES[c] for c in b.reason_code]
    assert set(b.reason_code.tolist()) >= {0, 1, 2, 5}
    assert np.array_equal(b.source_code == 1, b.reason_code != 0)
    assert b.source is b.source  # built once


@pytest.mark.parametrize("table", ["paper_small_table", "table_3d"])
def test_answers_do_not_depend_on_the_thread_count(table, request):
    path = request.getfixturevalue(table)
    one = Policy.open(path, threads=1)
    dims = one.state_dims
    lo = np.array([-0.6, -2.2, -0.3, -1.3][:dims])
    rng = np.random.default_rng(12)
    n = 40_000  # several threads' worth of rows, with live solves among them
    st = rng.uniform(lo, -lo, (n, dims))
    te = rng.uniform(0, 0.8, n)
    ref = one.query_batch(st, te)
    fields = ("T_s0", "T_s1", "p_x", "p_y") if dims == 4 else ("T_s0", "T_s1", "p")
    for threads in (2, 3, 7):
        got = Policy(one.table, threads=threads).query_batch(st, te)
        for f in fields:
            assert getattr(got, f).tobytes() == getattr(ref, f).tobytes(), (threads, f)
        assert np.array_equal(got.reason_code, ref.reason_code)
    assert (ref.source_code == 1).sum() > 100


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_bad_thread_counts(paper_small_table, threads):
    with pytest.raises(ValueError, match="threads must be an integer >= 1"):
        Policy.open(paper_small_table, threads=threads)


@pytest.mark.parametrize("table", ["paper_small_table", "table_3d"])
def test_the_unrolled_kernels_agree_with_the_general_one(table, request):
    """The planar (2 axes) and 3-D (4 axes) kernels: point and batch answer
    the same bits, both stances, on nodes, edges, corners and outside. The
    planar one is the general N-axis kernel to the bit; the 3-D one sums its
    16 corners in another order (as the C export does, to its bits), so it
    agrees to rounding, and on a node it may take the cell on the node's
    other side (the same values; the flags are that cell's), so its codes
    are the general one's off the nodes."""
    from lutserve.policy._interp import _interp, interp_batch_n, kernels_for

    g = Policy.open(request.getfixturevalue(table))._grid
    point, batch = kernels_for(g.ndim, g.nfields)
    assert batch is not interp_batch_n
    rng = np.random.default_rng(13)
    n = 3000
    lo = np.array([a[0] for a in g.axes])
    span = np.array([a[-1] for a in g.axes]) - lo
    pts = lo - 0.1 * span + rng.random((n, g.ndim)) * 1.2 * span
    # nodes, edges and the domain's corners, where weights are 0 or 1
    for d, a in enumerate(g.axes):
        pts[100 * d:100 * d + 200, d] = rng.choice(a, 200)
    pts[-4:] = [[a[0] if (k >> d) & 1 else a[-1] for d, a in enumerate(g.axes)]
                for k in range(4)]
    lo0 = np.where(rng.random(n) < 0.5, -1.0, rng.uniform(0, 0.6, n))
    sign = np.where(rng.random(n) < 0.5, 1.0, -1.0) if g.nfields == 4 else np.ones(n)
    out = np.empty((g.nfields, n))
    reason = np.empty(n, dtype=np.uint8)
    source = np.empty(n, dtype=np.uint8)
    batch(pts, lo0, sign, g.fmeta, g.imeta, g.values, g.flags, out, reason, source, False)
    out = out.T
    wk = np.empty(1 << g.ndim)
    exact = g.ndim == 2
    for k in range(n):
        q = pts[k].copy()
        if g.nfields == 4:
            q[2:4] *= sign[k]
        one = np.array(point(tuple(q), lo0[k], g.fmeta, g.imeta, g.values, g.flags))
        if g.nfields == 4:
            one[3] *= sign[k]
        assert out[k].tobytes() == one[:g.nfields].tobytes() and reason[k] == one[4]
        ref = np.array(_interp(q, lo0[k], g.fmeta, g.imeta, g.values, g.flags, wk))
        if g.nfields == 4:
            ref[3] *= sign[k]
        if exact:
            assert ref.tobytes() == one.tobytes()
        else:
            np.testing.assert_allclose(one[:4], ref[:4], rtol=1e-12, atol=1e-15)
            on_node = k < 100 * g.ndim + 100 or k >= n - 4
            assert on_node or ref[4] == one[4]


@pytest.mark.parametrize("table", ["paper_small_table", "table_3d"])
def test_query_one_without_numbas_dispatch_is_the_kernel(table, request):
    """Grid.query_one calls its point kernel's compiled function directly
    (compiled_for): the same answers as through numba's dispatcher, numbers
    converted to floats, a point of another length refused."""
    g = Policy.open(request.getfixturevalue(table))._grid
    rng = np.random.default_rng(5)
    lo = np.array([a[0] for a in g.axes])
    span = np.array([a[-1] for a in g.axes]) - lo
    pts = lo - 0.1 * span + rng.random((2000, g.ndim)) * 1.2 * span
    for k in range(len(pts)):
        q = tuple(float(c) for c in pts[k])
        lo0 = -1.0 if k % 2 else 0.3
        got = g.query_one(q, lo0)
        ref = g.point_kernel(q, lo0, g.fmeta, g.imeta, g.values, g.flags)
        assert np.array(got).tobytes() == np.array(ref).tobytes()  # NaN out of the domain
    assert g._one is not g.point_kernel  # the compiled function, not the dispatcher
    ints = (0,) * g.ndim
    assert g.query_one(ints, -1) == g.query_one((0.0,) * g.ndim, -1.0)
    with pytest.raises(ValueError, match="size mismatch"):
        g.query_one((0.0,) * (g.ndim + 1), -1.0)


@pytest.mark.parametrize("table", ["paper_small_table", "phase_table", "table_3d",
                                   "phase_table_3d"])
def test_batch_names_non_finite_and_out_of_domain_rows_on_every_kernel_path(table, request):
    # the compiled pass checks finiteness and the domain as it reads the rows;
    # the messages must name the rows as the Python checks did
    pol = Policy.open(request.getfixturevalue(table))
    dims = pol.state_dims
    st = np.zeros((40, dims))
    st[:, 1] = 0.3
    for t_elapsed in (None, np.full(40, 0.2)):
        for bad in (np.nan, np.inf, -np.inf):
            s = st.copy()
            s[7, dims - 1] = bad
            s[31, 0] = bad
            with pytest.raises(ValueError, match=r"non-finite rows: \[7, 31\]"):
                pol.query_batch(s, t_elapsed, stance="left" if dims == 4 else "right")
        far = st.copy()
        far[[3, 17], 0] = 50.0
        with pytest.raises(ValueError, match=r"rows \[3, 17\] are outside"):
            Policy(pol.table, live=None).query_batch(far, t_elapsed)
        got = pol.query_batch(far, t_elapsed)
        assert np.flatnonzero(got.reason_code == 1).tolist() == [3, 17]
        assert got.source_code[[3, 17]].tolist() == [1, 1]


def test_batch_with_another_speed_than_the_table_names_those_rows(paper_small_table):
    pol = Policy.open(paper_small_table)
    rng = np.random.default_rng(14)
    cand = np.column_stack([rng.uniform(-0.3, 0.3, 200), rng.uniform(-1, 1, 200)])
    x0, v0 = cand[pol.query_batch(cand).source_code == 0][0]  # a state the table answers
    st = np.tile([x0, v0], (20, 1))
    st[11, 0] = 50.0  # out of the grid as well
    v = np.full(20, pol.params.v_d)
    v[[2, 5]] = pol.params.v_d + 0.1
    with pytest.raises(ValueError, match=r"rows \[2, 5, 11\] are outside"):
        Policy(pol.table, live=None).query_batch(st, v_d=v)
    got = pol.query_batch(st, v_d=v)
    assert np.flatnonzero(got.reason_code == 1).tolist() == [2, 5, 11]
    assert np.flatnonzero(got.source_code).tolist() == [2, 5, 11]
    ref = pol.query(x0, v0, v_d=float(v[2]))
    assert (got.T_s0[2], got.T_s1[2], got.p[2]) == (ref.T_s0, ref.T_s1, ref.p)
    # the table's own speed, given explicitly, is answered from the table
    same = Policy(pol.table, live=None).query_batch(st[:5], v_d=pol.params.v_d)
    assert np.all(same.source_code == 0)
