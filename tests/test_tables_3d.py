"""3-D tables (x, xdot, y, ydot): generator, store, flag rule and policy."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import zarr
from _reference import brute_holistic_3d, objective_3d
from scipy.interpolate import RegularGridInterpolator

from lutgen import (
    Flag,
    InputError,
    LipParams3D,
    read_table,
    solve_holistic_3d,
    solve_holistic_3d_batch,
    solve_sequential_3d,
)
from lutgen.table._flags import PROBE_ABS, PROBE_AT, PROBE_REL, REGRET_ABS, REGRET_REL, flag_rule
from lutserve import Policy, PolicyPlan3D

FIELDS = ("T_s0", "T_s1", "p_x", "p_y")


def _load(path):
    t = read_table(path, None)
    names = list(t.attrs["grid"])
    return t, names, [t.arrays[n] for n in names], LipParams3D.from_dict(t.attrs["params"])


# --- generator and store ----------------------------------------------------------

def test_store_layout_of_a_3d_table(table_3d):
    g = zarr.open_group(str(table_3d), mode="r")
    assert g.attrs["schema_version"] == 3
    assert set(g.array_keys()) >= {"x", "xdot", "y", "ydot", *FIELDS, "cost", "flag",
                                   "centre_cost", "done"}
    assert "p" not in g.array_keys()
    assert g["p_y"].metadata.dimension_names == ("x", "xdot", "y", "ydot")
    assert g["flag"].metadata.dimension_names == ("x_cell", "xdot_cell", "y_cell", "ydot_cell")
    assert g["ydot"].attrs["units"] == "m/s" and g["y"].attrs["units"] == "m"
    assert g.attrs["params"]["w_d"] == 0.2 and "Ly_max" in g.attrs["params"]


def test_stored_plans_are_the_3d_holistic_optimum(phase_table_3d):
    t, names, axes, P = _load(phase_table_3d)
    mesh = np.meshgrid(*axes, indexing="ij")
    states = np.column_stack([m.ravel() for m in mesh[:4]])
    te = mesh[4].ravel()
    sol = solve_holistic_3d_batch(states, P, te, search="dense")
    for f in (*FIELDS, "cost"):
        assert t.arrays[f].ravel().tobytes() == getattr(sol, f).tobytes(), f
    # and the optimum is the global one: an independent brute force on a sample
    rng = np.random.default_rng(3)
    for i in rng.choice(states.shape[0], 12, replace=False):
        lo0 = max(P.T_min - te[i], 0.0)
        ref = brute_holistic_3d(states[i], P, lo0=lo0, n=201)
        assert sol.cost[i] <= ref + 1e-9 * (1 + ref), (i, sol.cost[i], ref)




def _corners(a):
    """The 2^N corner views of every cell of a point array."""
    n = a.ndim
    return [a[tuple(slice(o, a.shape[d] - 1 + o) for d, o in enumerate(c))]
            for c in itertools.product((0, 1), repeat=n)]


def test_flag_rule_recomputed_independently(table_3d):
    """Bit 1: the cell straddles x = -T_c xdot; bit 2: a corner differs in
    which bound of p_x or of p_y is active; bit 4: the multilinear plan at the
    centre costs more than the regret rule allows (the objective of
    tests/_reference, not lutgen's). Bits 1 and 2 are then cleared where the
    multilinear plan (scipy's interpolator here) is within the probe
    tolerance at the centre and at both diagonal probes."""
    t, names, axes, P = _load(table_3d)
    flag = read_table(table_3d, ["flag", "centre_cost"]).arrays
    assert t.attrs["flag_rule"] == flag_rule(True, touchdown=True)
    X, V, Y, W = np.meshgrid(*axes, indexing="ij")
    s = np.sign(X + P.T_c * V)
    cs = _corners(s)
    straddle = (np.max(cs, 0) > 0) & (np.min(cs, 0) < 0) | np.any([c == 0 for c in cs], 0)

    def side(a, lo, hi):
        return np.where(a >= hi - 1e-9, 1, np.where(a <= lo + 1e-9, -1, 0))

    changes = np.zeros(straddle.shape, bool)
    for a, lo, hi in ((t.arrays["p_x"], -P.L_max, P.L_max),
                      (t.arrays["p_y"], P.Ly_min, P.Ly_max)):
        c = _corners(side(a, lo, hi))
        changes |= np.min(c, 0) != np.max(c, 0)
    # the regret at the centres, with the reference objective
    plan = [np.mean(_corners(t.arrays[f]), axis=0) for f in FIELDS]
    centre = [0.5 * (a[:-1] + a[1:]) for a in axes]
    C = np.meshgrid(*centre, indexing="ij")
    J, _, _ = objective_3d(C, plan[0], plan[1], P, plan[2], plan[3])
    opt = flag["centre_cost"]
    bad = J > (1 + REGRET_REL) * opt + REGRET_ABS
    got = flag["flag"] & Flag.REGRET != 0
    margin = np.abs(J - ((1 + REGRET_REL) * opt + REGRET_ABS)) > 1e-9
    assert np.array_equal(got[margin], bad[margin])
    # the probes: the centre, and PROBE_AT of the way along every axis
    clear = J <= (1 + PROBE_REL) * opt + PROBE_ABS
    sure = np.abs(J - ((1 + PROBE_REL) * opt + PROBE_ABS)) > 1e-9
    rgi = [RegularGridInterpolator(axes, t.arrays[f]) for f in FIELDS]
    lo = np.meshgrid(*[a[:-1] for a in axes], indexing="ij")
    hi = np.meshgrid(*[a[1:] for a in axes], indexing="ij")
    for f in PROBE_AT:
        q = np.column_stack([(a + f * (b - a)).ravel() for a, b in zip(lo, hi, strict=True)])
        pl = [r(q) for r in rgi]
        Jp, _, _ = objective_3d([q[:, d] for d in range(4)], pl[0], pl[1], P, pl[2], pl[3])
        opt_p = solve_holistic_3d_batch(q, P).cost
        lim = (1 + PROBE_REL) * opt_p + PROBE_ABS
        clear &= (Jp <= lim).reshape(clear.shape)
        sure &= (np.abs(Jp - lim) > 1e-9).reshape(sure.shape)
    cleared = (straddle | changes) & clear
    bit1, bit2 = (flag["flag"] & b != 0 for b in (Flag.CRITICAL_LINE, Flag.FOOTHOLD_BOUND))
    assert np.array_equal(bit1[sure], (straddle & ~cleared)[sure])
    assert np.array_equal(bit2[sure], (changes & ~cleared)[sure])
    assert got.any() and straddle.any() and changes.any()
    # both outcomes of the probe test occur, so each side was compared
    assert (cleared & sure).any() and ((straddle | changes) & ~cleared & sure).any()
    # the lateral critical line y = -T_c ydot alone flags nothing
    cl = _corners(np.sign(Y + P.T_c * W))
    lateral = (np.max(cl, 0) > 0) & (np.min(cl, 0) < 0)
    assert (lateral & (flag["flag"] == 0)).any()


def test_info_names_the_3d_flag_rule(table_3d, capsys):
    from lutgen.cli import main
    assert main(["info", str(table_3d)]) == 0
    line = [s for s in capsys.readouterr().out.splitlines() if "flag rule:" in s]
    assert line == [f"  flag rule: {flag_rule(True)['probe']}"]
    assert "(1 + 0.005) * optimum + 0.0005" in line[0]






# --- the policy ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def pol(table_3d):
    return Policy.open(table_3d)


@pytest.fixture(scope="module")
def phase_pol(phase_table_3d):
    return Policy.open(phase_table_3d, live="holistic")


def _states(n, seed, margin=0.05):
    rng = np.random.default_rng(seed)
    lo = np.array([-0.45, -1.8, -0.2, -1.2]) - margin
    hi = np.array([0.45, 1.8, 0.45, 1.2]) + margin
    return rng.uniform(lo, hi, (n, 4)), rng


def test_query_answers_a_3d_plan(pol):
    q = pol.query(0.05, 0.4, y=0.1, ydot=-0.2)
    assert isinstance(q, PolicyPlan3D) and q.source in ("table", "live")
    assert pol.is_3d and pol.state_dims == 4
    assert pol.describe()["kind"] == "3d" and pol.describe()["fields"] == list(FIELDS)




def test_left_stance_is_the_mirror_of_the_right(pol, phase_pol):
    st, _ = _states(300, 2)
    for p in (pol, phase_pol):
        for x, xd, y, yd in st[:120]:
            r = p.query(x, xd, 0.3, y=-y, ydot=-yd, stance="right")
            left = p.query(x, xd, 0.3, y=y, ydot=yd, stance="left")
            assert left == (r.T_s0, r.T_s1, r.p_x, -r.p_y, r.source, r.reason)
        b_r = p.query_batch(st * [1, 1, -1, -1])
        b_l = p.query_batch(st, stance="left")
        assert np.array_equal(b_l.p_y, -b_r.p_y) and np.array_equal(b_l.T_s1, b_r.T_s1)


def test_table_answers_are_the_4d_multilinear_interpolation(table_3d, pol):
    t, names, axes, P = _load(table_3d)
    st, _ = _states(4000, 3, margin=0.0)
    b = pol.query_batch(st)
    on = b.source == "table"
    assert on.mean() > 0.2
    for f in FIELDS:
        ref = RegularGridInterpolator(axes, t.arrays[f])(st[on])
        np.testing.assert_allclose(getattr(b, f)[on], ref, rtol=0, atol=1e-12)


def test_live_answers_are_the_3d_solvers(table_3d, pol, phase_pol):
    st, rng = _states(300, 4, margin=0.2)
    b = pol.query_batch(st, 0.25, stance="left")
    live = np.flatnonzero(b.source == "live")
    assert "out_of_domain" in set(b.reason) and live.size > 20
    for i in live[:40]:
        s = solve_sequential_3d(*st[i], pol.params, 0.25, "left")
        assert (b.T_s0[i], b.T_s1[i], b.p_x[i], b.p_y[i]) == (s.T_s0, s.T_s1, s.p_x, s.p_y)
    h = phase_pol.query_batch(st, 0.25)
    for i in np.flatnonzero(h.source == "live")[:40]:
        s = solve_holistic_3d(*st[i], phase_pol.params, 0.25)
        assert (h.T_s0[i], h.p_y[i]) == (s.T_s0, s.p_y)


def test_phase_axis_and_its_face(phase_pol):
    """t_elapsed >= T_min and None are answered on the face t = T_min."""
    st, _ = _states(400, 5, margin=0.0)
    a = phase_pol.query_batch(st)
    for t_arg in (0.6, 1.5):
        b = phase_pol.query_batch(st, t_arg)
        assert np.array_equal(a.T_s0, b.T_s0) and np.array_equal(a.reason, b.reason)
    mid = phase_pol.query_batch(st, 0.3)
    on = mid.source == "table"
    assert on.any() and np.all(mid.T_s0[on] >= 0.3 - 1e-9)


def test_v_d_off_the_table_is_live_for_that_v_d(pol):
    q = pol.query(0.0, 0.9, y=0.1, ydot=-0.25, v_d=1.3)
    s = solve_sequential_3d(0.0, 0.9, 0.1, -0.25, pol.params, v_d=1.3)
    assert q == (s.T_s0, s.T_s1, s.p_x, s.p_y, "live", "out_of_domain")
    assert pol.query(0.0, 0.9, y=0.1, ydot=-0.25, v_d=pol.params.v_d).reason != "out_of_domain"


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({}, "3-D table .* give y and ydot"),
        ({"y": 0.1}, "3-D table .*missing: ydot"),
        ({"y": float("nan"), "ydot": 0.0}, "y must be finite"),
        ({"y": 0.1, "ydot": 0.0, "stance": "up"}, "stance must be 'right' or 'left'"),
        ({"y": 0.1, "ydot": 0.0, "t_elapsed": -1.0}, "t_elapsed"),
    ],
)
def test_bad_3d_query(pol, kwargs, words):
    kw = dict(kwargs)
    t_el = kw.pop("t_elapsed", None)
    with pytest.raises(ValueError, match=words):
        pol.query(0.0, 0.5, t_el, **kw)


def test_bad_3d_batch(pol, paper_small_table):
    st, _ = _states(5, 6)
    with pytest.raises(ValueError, match=r"3-D table .* shape \(n, 4\)"):
        pol.query_batch(st[:, :2])
    with pytest.raises(ValueError, match="stance must be a string or have shape"):
        pol.query_batch(st, stance=["left"] * 4)
    with pytest.raises(ValueError, match=r"bad rows: \[1\]"):
        pol.query_batch(st, stance=["left", "middle", "right", "left", "left"])
    bad = st.copy()
    bad[2, 3] = np.inf
    with pytest.raises(ValueError, match="finite"):
        pol.query_batch(bad)
    p2 = Policy.open(paper_small_table)
    with pytest.raises(ValueError, match=r"2-D table .* shape \(n, 2\)"):
        p2.query_batch(st)
    with pytest.raises(ValueError, match="2-D table .* takes no stance"):
        p2.query_batch(st[:, :2], stance="left")
    with pytest.raises(ValueError, match="2-D table .* takes no y"):
        p2.query(0.0, 0.5, y=0.1)
    with pytest.raises(ValueError, match="2-D table .* takes no stance"):
        p2.query(0.0, 0.5, stance="left")


def test_without_a_live_solver_out_of_domain_is_an_error(table_3d):
    p = Policy.open(table_3d, live=None)
    with pytest.raises(ValueError, match="outside the table's domain"):
        p.query(0.0, 0.5, y=0.9, ydot=0.0)
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        p.query_batch([[0.0, 0.5, 0.1, 0.0], [0.0, 0.5, 0.9, 0.0]])


def test_evaluate_scores_a_3d_table(table_3d):
    from lutserve.policy._table import open_table
    from lutserve.sim._evaluate import evaluate

    (hol,) = evaluate(open_table(table_3d), samples=600, modes=("holistic",))
    assert hol.violations == 0 and hol.within > 0.97
    assert 0 < hol.fallback_rate < 1


def test_numpy_strings_are_stances_too(pol):
    """A stance taken from a numpy array (numpy.str_) answers as the str;
    a bad one is refused as a bad str is."""
    side = np.array(["right", "left", "up"])
    for k in (0, 1):
        a = pol.query(0.05, 0.4, y=0.1, ydot=-0.2, stance=side[k])
        b = pol.query(0.05, 0.4, y=0.1, ydot=-0.2, stance=str(side[k]))
        assert a == b
    with pytest.raises(InputError, match="stance must be 'right' or 'left'"):
        pol.query(0.05, 0.4, y=0.1, ydot=-0.2, stance=side[2])
