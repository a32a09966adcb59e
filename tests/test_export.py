"""`lutgen export`: the C99 library over a table, built with the system
compiler and checked against Policy(live="sequential"), under sanitizers,
and against damaged files."""

import ctypes
import math
import re
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
import zarr
from _clib import CC, CLib, Plan, compile_c

import lutgen
from lutgen import TableError, export_table
from lutgen.export._export import FORMAT_VERSION, HEADER_SIZE, MAGIC
from lutgen.solvers._lip import CONE, N_PARAMS_2D
from lutserve import Policy

# slow: deselected by `bash scripts/check --fast`
pytestmark = [pytest.mark.slow, pytest.mark.skipif(CC is None, reason="no C compiler")]
TESTS_C = Path(__file__).parent / "c"
TABLES = ["paper_small_table", "phase_table", "speed_table", "table_3d", "phase_table_3d"]
N_STATES = 100_000
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", "-O1"]


@pytest.fixture(scope="module")
def exports(request, tmp_path_factory):
    """Each test table exported once: name -> (table path, export folder)."""
    cache: dict[str, tuple[Path, Path]] = {}

    def get(name: str) -> tuple[Path, Path]:
        if name not in cache:
            table = request.getfixturevalue(name)
            out = tmp_path_factory.mktemp("export") / name
            export_table(table, out)
            cache[name] = (table, out)
        return cache[name]

    return get


@pytest.fixture(scope="module")
def clib(exports, tmp_path_factory):
    _, folder = exports("paper_small_table")
    return CLib(folder, tmp_path_factory.mktemp("build"))


@pytest.fixture(scope="module")
def st_check(exports, tmp_path_factory):
    """The test driver with the library, under address and UB sanitizers."""
    _, folder = exports("paper_small_table")
    exe = tmp_path_factory.mktemp("asan") / "st_check"
    compile_c([TESTS_C / "st_check.c", folder / "steptiming.c"], exe, f"-I{folder}", *SANITIZE)
    return exe


def _queries(policy: Policy, n: int, seed: int):
    """``n`` states in and 10% around the domain, in four groups: with and
    without t_elapsed (over and past the step's T_min), with and without a
    v_d (on and off the table's speeds); stances mixed on 3-D tables."""
    rng = np.random.default_rng(seed)
    dims = policy.state_dims
    dom = policy.domain
    names = list(dom)[:dims]
    lo = np.array([dom[k][0] for k in names])
    span = np.array([dom[k][1] for k in names]) - lo
    states = lo - 0.1 * span + rng.random((n, dims)) * 1.2 * span
    stance = rng.integers(0, 2, n) if dims == 4 else np.zeros(n, dtype=np.int64)
    T_min, v_own = policy.params.T_min, policy.params.v_d
    groups = []
    for k, (with_t, with_v) in enumerate([(False, False), (True, False), (False, True),
                                          (True, True)]):
        sl = slice(k * n // 4, (k + 1) * n // 4)
        m = sl.stop - sl.start
        te = rng.uniform(0.0, 1.3 * T_min, m) if with_t else None
        if not with_v:
            vd = None
        elif "v_d" in dom:
            a, b = dom["v_d"]
            vd = rng.uniform(a - 0.1, b + 0.1, m)
        else:  # the table's own speed (from the table) or another (live)
            vd = np.where(rng.random(m) < 0.5, v_own, v_own + 0.2)
        groups.append((sl, te, vd))
    return states, stance, groups


def _policy_answers(policy: Policy, states, stance, groups, mu=None):
    """Policy's answers to the queries of :func:`_queries`, a batch per
    group (and per friction: ``mu`` per row, NaN none, as
    ``commands={"mu": ...}``), with t_elapsed and v_d as the C library
    takes them (-1 and NaN for none)."""
    n = states.shape[0]
    ref = {k: np.empty(n) for k in ("T_s0", "T_s1", "p_x", "p_y")}
    ref["source"] = np.empty(n, dtype=np.int64)
    ref["reason"] = np.empty(n, dtype=np.int64)
    te_c, vd_c = np.full(n, -1.0), np.full(n, np.nan)
    mu = np.full(n, np.nan) if mu is None else mu
    for sl, te, vd in groups:
        for m in np.unique(mu[sl]):  # NaN last, once
            rows = np.flatnonzero(np.isnan(mu[sl]) if np.isnan(m) else mu[sl] == m)
            if not rows.size:
                continue
            r_ = rows + sl.start
            kw = {"stance": np.where(stance[r_] == 1, "left", "right")} if policy.is_3d else {}
            r = policy.query_batch(states[r_], None if te is None else te[rows],
                                   v_d=None if vd is None else vd[rows],
                                   commands=None if np.isnan(m) else {"mu": float(m)}, **kw)
            ref["T_s0"][r_], ref["T_s1"][r_] = r.T_s0, r.T_s1
            ref["p_x"][r_] = r.p_x if policy.is_3d else r.p
            ref["p_y"][r_] = r.p_y if policy.is_3d else 0.0
            ref["source"][r_], ref["reason"][r_] = r.source_code, r.reason_code
        if te is not None:
            te_c[sl] = te
        if vd is not None:
            vd_c[sl] = vd
    return ref, te_c, vd_c


def _compare(c, ref, label: str) -> None:
    assert np.array_equal(c["source"], ref["source"]), label
    assert np.array_equal(c["reason"], ref["reason"]), label
    table = ref["source"] == 0
    fields = ("T_s0", "T_s1", "p_x", "p_y")
    for f in fields:
        # the table path is arithmetic only: the same operations in the same
        # order give the same bits (the issue asks for 1e-12)
        assert np.array_equal(c[f][table], ref[f][table]), (label, f)
        np.testing.assert_allclose(c[f][~table], ref[f][~table], rtol=0, atol=1e-9,
                                   err_msg=f"{label} {f} live")


# --- the answers -------------------------------------------------------------

def test_compiles_cleanly_as_c99_and_c11(exports, tmp_path):
    _, folder = exports("paper_small_table")
    for std in ("-std=c99", "-std=c11"):
        # -Werror in CFLAGS: any warning fails; the std flag given last wins
        err = compile_c([folder / "steptiming.c"], tmp_path / "st.o", "-c", std, "-Wshadow",
                        "-Wconversion", "-Wno-sign-conversion")
        assert err == ""


@pytest.mark.parametrize("name", TABLES)
def test_c_answers_equal_policy(name, exports, clib):
    table, folder = exports(name)
    policy = Policy.open(table)
    t = clib.open(folder / "table.bin")
    assert t, clib.error()
    try:
        assert clib.lib.st_state_dims(t) == policy.state_dims
        assert clib.lib.st_table_hash(t).decode() == policy.table.attrs["table_hash"]
        states, stance, groups = _queries(policy, N_STATES, seed=TABLES.index(name))
        ref, te, vd = _policy_answers(policy, states, stance, groups)
        c = clib.query_many(t, states, te, vd, stance)
    finally:
        clib.lib.st_close(t)
    _compare(c, ref, name)
    # every reason occurs, so that each rule was compared
    seen = set(np.unique(ref["reason"]).tolist())
    assert {0, 1, 2}.issubset(seen), seen


MUS = (0.12, 0.2, 0.3, 0.5, 1.0)


def _answers_with_mu(exports, clib, name, n, seed, mu):
    """Policy's and C's answers to ``n`` of :func:`_queries` on the table
    ``name``, each with its friction: ``mu`` per row (NaN none), or a
    function of the policy and ``n`` giving it. Returns ``(policy,
    states, mu, Policy's, C's)``."""
    table, folder = exports(name)
    policy = Policy.open(table)
    t = clib.open(folder / "table.bin")
    assert t, clib.error()
    try:
        states, stance, groups = _queries(policy, n, seed=seed)
        mu = mu(policy, n) if callable(mu) else mu
        ref, te, vd = _policy_answers(policy, states, stance, groups, mu)
        c = clib.query_many(t, states, te, vd, stance, mu=mu)
    finally:
        clib.lib.st_close(t)
    return policy, states, mu, ref, c


@pytest.mark.parametrize("name", TABLES)
def test_c_answers_with_a_friction_cone_equal_policy(name, exports, clib):
    """A query's ``mu`` (st_query_mu) against ``Policy``'s ``commands={"mu":
    ...}`` on the same states: the table's plan where it stays inside the
    cone, else the live sequential solve inside it (friction_cone), and the
    least-violating plan where none is inside; rows without a mu as before."""
    n = N_STATES // 10
    policy, states, mu, ref, c = _answers_with_mu(
        exports, clib, name, n, 50 + TABLES.index(name),
        np.random.default_rng(7).choice([*MUS, math.nan], n))
    _compare(c, ref, name + " (mu)")
    # the table's plan left the cone on some (friction_cone) ...
    assert (ref["reason"] == 6).sum() > 0.05 * n, name
    # ... and some states have no plan inside: the least-violating plan
    feet = np.column_stack([c["p_x"], c["p_y"]]) if policy.is_3d else c["p_x"]
    ex = lutgen.plan_cone_excess_batch(states, c["T_s0"], c["T_s1"], feet, policy.params,
                                       mu=np.where(np.isnan(mu), 1e300, mu))
    assert (ex > 1e-6).sum() > 0, name


# tables with a cone of their own (issue 41): over a mu axis, the G1's
# g1-mu.toml's kind, or with one mu
CONE_TABLES = ["mu_table", "mu_table_3d", "mu_speed_table", "one_mu_table_3d"]


def _table_mus(policy: Policy, n: int, seed: int = 8) -> np.ndarray:
    """Per row: a mu on the table's axis (or its one mu), its own, one off
    the axis (or another), or NaN (the table's own, unsaid)."""
    rng = np.random.default_rng(seed)
    own = policy.params.mu
    if "mu" in policy.domain:
        a, b = policy.domain["mu"]
        on = rng.uniform(a, b, n)
        off = np.where(rng.random(n) < 0.5, 0.5 * a, b + 0.2)
    else:
        on = np.full(n, own)
        off = np.full(n, own + 0.2)
    pick = rng.integers(0, 4, n)
    return np.select([pick == 0, pick == 1, pick == 2], [on, np.full(n, own), off], np.nan)


@pytest.mark.parametrize("name", CONE_TABLES)
def test_c_answers_of_a_table_with_a_cone_equal_policy(name, exports, clib):
    """A table with a friction cone of its own: mu interpolated on its axis,
    solved live off it (out_of_domain) and in the cells on the cone's edge
    (friction_cone), every table answer kept within CONE_ABS of the query's
    cone; a query without a mu answered at the table's own: as Policy."""
    policy, states, mu, ref, c = _answers_with_mu(exports, clib, name, N_STATES // 5,
                                                  70 + CONE_TABLES.index(name), _table_mus)
    _compare(c, ref, name + " (a table with a cone)")
    seen = set(np.unique(ref["reason"]).tolist())
    assert {0, 1, 6}.issubset(seen), seen  # table, off the axis, the cone
    # the cone flags most cells of these small tables: 2-6% (hundreds of
    # answers) from the table
    assert (ref["source"] == 0).sum() > 200
    # the live plans keep the query's cone (or the table's) wherever a plan
    # can: half of them (the others, fast states off the domain, have none)
    live = ref["source"] == 1
    feet = np.column_stack([c["p_x"], c["p_y"]]) if policy.is_3d else c["p_x"]
    ex = lutgen.plan_cone_excess_batch(states[live], c["T_s0"][live], c["T_s1"][live],
                                       feet[live], policy.params,
                                       mu=np.where(np.isnan(mu), policy.params.mu, mu)[live])
    assert np.mean(ex == 0.0) > 0.4, name


@pytest.mark.parametrize("name", ["speed_table", "phase_table_3d", "mu_speed_table",
                                  "mu_table_3d"])
def test_c_answers_with_a_friction_cone_under_sanitizers(name, exports, st_check, tmp_path):
    """A query's mu on tables without a cone (:data:`MUS` or none), and on
    tables with one (:func:`_table_mus`), from the sanitizer build."""
    table, folder = exports(name)
    policy = Policy.open(table)
    cone = name in CONE_TABLES
    states, stance, groups = _queries(policy, 4_000, seed=11 if cone else 9)
    n = states.shape[0]
    mu = (_table_mus(policy, n, 12) if cone
          else np.random.default_rng(9).choice([*MUS, math.nan], n))
    ref, te, vd = _policy_answers(policy, states, stance, groups, mu)
    c = _as_answers(_sanitized_answers(st_check, folder, tmp_path, states, te, vd, stance, mu))
    _compare(c, ref, name + " (mu, sanitizers)")


@pytest.mark.parametrize("name", ["table_3d", "phase_table_3d"])
def test_portable_c_answers_equal_policy(name, exports, tmp_path):
    """steptiming.c sums a 3-D cell's corners in GCC's and Clang's vector
    registers; -DST_PORTABLE (what other compilers get) does it in plain C.
    Both give Policy's bits."""
    table, folder = exports(name)
    policy = Policy.open(table)
    lib = CLib(folder, tmp_path, "-DST_PORTABLE")
    t = lib.open(folder / "table.bin")
    assert t, lib.error()
    try:
        states, stance, groups = _queries(policy, 20_000, seed=3)
        ref, te, vd = _policy_answers(policy, states, stance, groups)
        c = lib.query_many(t, states, te, vd, stance)
    finally:
        lib.lib.st_close(t)
    _compare(c, ref, name + " (portable)")
    assert np.mean(ref["source"] == 0) > 0.1


@pytest.mark.parametrize("name", TABLES)
def test_c_answers_on_grid_nodes_equal_policy(name, exports, clib):
    """States on the grid's nodes and one ulp beside them. A node is in two
    cells, and the cell decides the flags: C must pick Python's (its cell
    guess is a multiplication, with Python's division near a node on 2-D
    tables; on 4 axes with 4 fields both guess by the multiplication)."""
    table, folder = exports(name)
    policy = Policy.open(table)
    rng = np.random.default_rng(11)
    n, dims = 20_000, policy.state_dims
    axes = policy.table.axes
    idx = np.column_stack([rng.integers(0, len(axes[d]), n) for d in range(dims)])
    states = np.column_stack([axes[d][idx[:, d]] for d in range(dims)])
    # a quarter one ulp up, a quarter one ulp down, on every axis at once
    states[n // 2:3 * n // 4] = np.nextafter(states[n // 2:3 * n // 4], np.inf)
    states[3 * n // 4:] = np.nextafter(states[3 * n // 4:], -np.inf)
    stance = rng.integers(0, 2, n) if dims == 4 else np.zeros(n, dtype=np.int64)
    groups = [(slice(0, n), None, None)]
    if "t_elapsed" in policy.table.axis_names:  # and on the phase axis's nodes
        t_ax = axes[policy.table.axis_names.index("t_elapsed")]
        groups = [(slice(0, n // 2), None, None),
                  (slice(n // 2, n), t_ax[rng.integers(0, len(t_ax), n - n // 2)], None)]
    ref, te, vd = _policy_answers(policy, states, stance, groups)
    t = clib.open(folder / "table.bin")
    assert t, clib.error()
    try:
        c = clib.query_many(t, states, te, vd, stance)
    finally:
        clib.lib.st_close(t)
    _compare(c, ref, name + " (nodes)")
    assert np.mean(ref["source"] == 0) > 0.1  # and many of them table answers


def _as_answers(out: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`_sanitized_answers`' rows as :meth:`CLib.query_many`'s columns."""
    c = {f: out[:, i] for i, f in enumerate(("T_s0", "T_s1", "p_x", "p_y"))}
    c["source"], c["reason"] = out[:, 4].astype(np.int64), out[:, 5].astype(np.int64)
    return c


def _sanitized_answers(st_check, folder, tmp_path, states, te, vd, stance,
                       mu=None) -> np.ndarray:
    """The C answers of ``states`` from the sanitizer build: rows of
    ``T_s0, T_s1, p_x, p_y, source, reason`` (``mu`` NaN or None: none)."""
    mu = np.full(states.shape[0], np.nan) if mu is None else mu
    rows = np.column_stack([states, te, vd, stance.astype(np.float64), mu])
    (tmp_path / "in.bin").write_bytes(rows.tobytes())
    r = subprocess.run([str(st_check), "query", str(folder / "table.bin"),
                        str(tmp_path / "in.bin"), str(tmp_path / "out.bin")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = np.frombuffer((tmp_path / "out.bin").read_bytes()).reshape(-1, 6)
    assert out.shape[0] == states.shape[0]
    return out


@pytest.mark.parametrize("name", ["speed_table", "phase_table_3d"])
def test_c_answers_under_sanitizers(name, exports, clib, st_check, tmp_path):
    table, folder = exports(name)
    policy = Policy.open(table)
    states, stance, groups = _queries(policy, 20_000, seed=7)
    ref, te, vd = _policy_answers(policy, states, stance, groups)
    c = _as_answers(_sanitized_answers(st_check, folder, tmp_path, states, te, vd, stance))
    _compare(c, ref, name + " (sanitizers)")


@pytest.mark.parametrize("name", ["own_q_table", "own_q_table_3d"])
def test_c_live_answers_with_their_own_q_equal_policy_to_the_bit(name, exports, st_check,
                                                                   tmp_path):
    """A table whose Q is not its W2: a tenth to a third of its live solves
    meet clip breakpoints in stage 2 and search it piece by piece
    (lutgen._search._search_pieces); C does the same operations, under the
    sanitizers, to the bit."""
    table, folder = exports(name)
    policy = Policy.open(table)
    states, stance, groups = _queries(policy, 20_000, seed=11)
    ref, te, vd = _policy_answers(policy, states, stance, groups)
    out = _sanitized_answers(st_check, folder, tmp_path, states, te, vd, stance)
    live = ref["source"] == 1
    assert live.sum() > 2000
    assert np.array_equal(out[:, 4].astype(np.int64), ref["source"])
    for i, f in enumerate(("T_s0", "T_s1", "p_x", "p_y")):
        assert np.array_equal(out[:, i], ref[f]), f


@pytest.mark.parametrize("name", ["paper_small_table", "table_3d"])
def test_extreme_states_neither_crash_nor_differ(name, exports, st_check, tmp_path):
    """Finite states so far out that the LIP overflows (inf - inf in the
    end-of-step velocity, every stage-2 value NaN) once read an empty
    candidate list in the live solve: a crash in C and in numba alike."""
    table, folder = exports(name)
    policy = Policy.open(table)
    dims = policy.state_dims
    vals = [0.0, 1e308, -1e308, 5e-324, 1e15, -3.0]
    grid = np.array(np.meshgrid(*[vals] * dims, indexing="ij")).reshape(dims, -1).T
    n = grid.shape[0]
    stance = np.arange(n) % 2 if dims == 4 else np.zeros(n, dtype=np.int64)
    groups = [(slice(0, n // 2), None, None), (slice(n // 2, n), np.zeros(n - n // 2), None)]
    ref, te, vd = _policy_answers(policy, grid, stance, groups)
    out = _sanitized_answers(st_check, folder, tmp_path, grid, te, vd, stance)
    assert np.array_equal(out[:, 4], ref["source"]) and np.array_equal(out[:, 5], ref["reason"])
    P = policy.params
    for T_s1 in (out[:, 1], ref["T_s1"]):
        assert ((T_s1 >= P.T_min) & (T_s1 <= P.T_max)).all()
    # where the cost overflows every plan is as good as another (C's stable
    # order and numba's argsort may pick different ones): the same plan
    # where the LIP stays finite
    sane = (np.abs(grid) <= 1e15).all(axis=1)
    for i, f in enumerate(("T_s0", "T_s1", "p_x", "p_y")):
        np.testing.assert_allclose(out[sane, i], ref[f][sane], rtol=0, atol=1e-9, err_msg=f)


# --- bad input -----------------------------------------------------------------

def _query(clib, t, state, te=-1.0, vd=math.nan, stance=0, out=True):
    plan = Plan(T_s0=7.0, T_s1=7.0, p_x=7.0, p_y=7.0, source=7, reason=7)
    arr = (ctypes.c_double * len(state))(*state) if state is not None else None
    rc = clib.lib.st_query(t, arr, te, vd, stance, ctypes.byref(plan) if out else None)
    return rc, plan


@pytest.mark.parametrize("kind", ["paper_small_table", "table_3d"])
def test_bad_query_input_is_refused_and_out_untouched(kind, exports, clib):
    _, folder = exports(kind)
    t = clib.open(folder / "table.bin")
    dims = clib.lib.st_state_dims(t)
    good = [0.02, 0.3, 0.05, -0.1][:dims]
    try:
        rc, plan = _query(clib, t, good)
        assert rc == 0 and plan.source in (0, 1)
        cases = [
            (dict(state=[math.nan] + good[1:]), "state\\[0\\] is not finite"),
            (dict(state=good[:-1] + [math.inf]), f"state\\[{dims - 1}\\] is not finite"),
            (dict(state=good, te=math.nan), "t_elapsed must be finite"),
            (dict(state=good, te=math.inf), "t_elapsed must be finite"),
            (dict(state=good, vd=math.inf), "v_d must be finite"),
            (dict(state=good, vd=-math.inf), "v_d must be finite"),
            (dict(state=good, stance=2), "stance must be 0"),
            (dict(state=good, stance=-1), "stance must be 0"),
            (dict(state=None), "state is NULL"),
            (dict(state=good, out=False), "out is NULL"),
        ]
        if dims == 2:
            cases.append((dict(state=good, stance=1), "2-D table takes stance 0 only"))
        for kw, msg in cases:
            rc, plan = _query(clib, t, **kw)
            assert rc != 0, kw
            assert re.search(msg, clib.error()), (kw, clib.error())
            assert (plan.T_s0, plan.T_s1, plan.p_x, plan.p_y, plan.source,
                    plan.reason) == (7.0, 7.0, 7.0, 7.0, 7, 7), kw
        rc, _ = _query(clib, None, good)
        assert rc != 0 and "table is NULL" in clib.error()
        # st_query_cmd: a v_y that is not finite (NaN is the table's own), or
        # any v_y on a 2-D table
        arr = (ctypes.c_double * dims)(*good)
        bad_vy = ((math.inf, -math.inf) if dims == 4 else (math.inf, 0.1))
        msg = "v_y must be finite" if dims == 4 else "2-D table takes no v_y"
        for vy in bad_vy:
            plan = Plan(T_s0=7.0, T_s1=7.0, p_x=7.0, p_y=7.0, source=7, reason=7)
            rc = clib.lib.st_query_cmd(t, arr, -1.0, math.nan, vy, 0, ctypes.byref(plan))
            assert rc != 0 and msg in clib.error(), (vy, clib.error())
            assert (plan.T_s0, plan.source) == (7.0, 7)
        plan = Plan()
        assert clib.lib.st_query_cmd(t, arr, -1.0, math.nan, math.nan, 0, ctypes.byref(plan)) == 0
        # st_query_mu: a mu that is not a positive finite number (NaN: no cone)
        for bad in (0.0, -0.3, math.inf, -math.inf):
            plan = Plan(T_s0=7.0, T_s1=7.0, p_x=7.0, p_y=7.0, source=7, reason=7)
            rc = clib.lib.st_query_mu(t, arr, -1.0, math.nan, math.nan, bad, 0,
                                      ctypes.byref(plan))
            assert rc != 0 and "mu must be > 0 and finite" in clib.error(), (bad, clib.error())
            assert (plan.T_s0, plan.source) == (7.0, 7)
        for fine in (math.nan, 0.4):
            assert clib.lib.st_query_mu(t, arr, -1.0, math.nan, math.nan, fine, 0,
                                        ctypes.byref(plan)) == 0
    finally:
        clib.lib.st_close(t)
    clib.lib.st_close(None)  # allowed


def test_open_reports_missing_and_unreadable_files(clib, tmp_path):
    assert not clib.open(tmp_path / "none.bin")
    assert "cannot open" in clib.error()
    assert not clib.open(tmp_path)  # a folder
    assert clib.error()
    (tmp_path / "empty.bin").write_bytes(b"")
    assert not clib.open(tmp_path / "empty.bin")
    assert "truncated" in clib.error()
    assert not clib.lib.st_open(None)
    assert "NULL" in clib.error()


# --- the file format and damaged files -----------------------------------------

def _header(data: bytes) -> dict:
    dims, has_t, has_v, has_face, nf, npar = struct.unpack_from("<6I", data, 24)
    return {"version": struct.unpack_from("<I", data, 8)[0],
            "crc": struct.unpack_from("<I", data, 12)[0],
            "size": struct.unpack_from("<Q", data, 16)[0], "dims": dims, "has_t": has_t,
            "has_v": has_v, "has_face": has_face, "fields": nf, "params": npar,
            "sizes": struct.unpack_from("<6Q", data, 48),
            "tol": struct.unpack_from("<d", data, 96)[0],
            "vy_size": struct.unpack_from("<I", data, 172)[0],
            "mu_size": struct.unpack_from("<Q", data, 192)[0]}


def test_format_is_as_documented(exports):
    table, folder = exports("speed_table")
    data = (folder / "table.bin").read_bytes()
    assert data[:8] == MAGIC
    h = _header(data)
    assert h["version"] == FORMAT_VERSION
    header = (folder / "steptiming.h").read_text()
    assert f"#define ST_FORMAT_VERSION {FORMAT_VERSION}" in header
    assert h["crc"] == zlib.crc32(data[16:]) and h["size"] == len(data)
    policy = Policy.open(table, warm=False)
    assert (h["dims"], h["has_t"], h["has_v"], h["has_face"], h["fields"],
            h["params"]) == (2, 1, 1, 1, 3, N_PARAMS_2D)
    assert h["sizes"] == (*(a.size for a in policy.table.axes), 0, 0)
    assert (h["vy_size"], h["mu_size"]) == (0, 0)
    assert h["tol"] == 1e-9
    off = HEADER_SIZE
    prm = np.frombuffer(data, "<f8", N_PARAMS_2D, off)
    assert np.array_equal(prm, policy.params.as_array())
    off += N_PARAMS_2D * 8
    assert struct.unpack_from("<2d", data, off) == (policy.params.z_c, math.inf)  # no cone
    off += 16
    for ax in policy.table.axes:
        assert np.array_equal(np.frombuffer(data, "<f8", ax.size, off), ax)
        off += ax.size * 8
    n_pts = int(np.prod(h["sizes"][:4]))
    vals = np.frombuffer(data, "<f8", n_pts * 3, off).reshape(policy.table.values.shape)
    assert np.array_equal(vals, policy.table.values)


def test_format_of_a_table_with_a_mu_axis(exports):
    """The mu axis' size in its own slot, the table's own mu after z_c, the
    axis' coordinates last."""
    table, folder = exports("mu_table_3d")
    data = (folder / "table.bin").read_bytes()
    h = _header(data)
    policy = Policy.open(table, warm=False)
    axes = policy.table.axes
    assert h["sizes"] == (*(a.size for a in axes[:4]), 0, 0)
    assert (h["vy_size"], h["mu_size"]) == (0, axes[-1].size)
    off = HEADER_SIZE + 8 * h["params"]
    assert struct.unpack_from("<2d", data, off) == (policy.params.z_c, 0.6)
    assert np.frombuffer(data, "<f8", h["params"], HEADER_SIZE)[CONE] == (
        policy.params.cone_radius)
    off += 16 + 8 * sum(a.size for a in axes[:4])
    assert np.array_equal(np.frombuffer(data, "<f8", axes[-1].size, off), axes[-1])


def _fix_crc(b: bytearray) -> bytes:
    struct.pack_into("<I", b, 12, zlib.crc32(bytes(b[16:])))
    return bytes(b)


def _damaged(data: bytes, rng: np.random.Generator) -> list[tuple[str, bytes]]:
    """Files a crash, a disk or a careless edit makes of a good table.bin:
    truncations, flipped bits, random bytes, and header fields changed
    with the checksum made to match (so that the structural checks, not
    the checksum, must catch them)."""
    out: list[tuple[str, bytes]] = []
    n = len(data)
    for cut in sorted({0, 1, 7, 8, 15, 16, 100, HEADER_SIZE - 1, HEADER_SIZE, n // 2, n - 8,
                       n - 1, *rng.integers(1, n, 20).tolist()}):
        out.append((f"truncated at {cut}", data[:cut]))
    out.append(("extended", data + b"\0" * 8))
    for pos in rng.integers(0, n, 40).tolist():
        b = bytearray(data)
        b[pos] ^= 1 << int(rng.integers(0, 8))
        out.append((f"bit flip at {pos}", bytes(b)))
    for k in range(10):
        out.append((f"random {k}", rng.bytes(int(rng.integers(1, 4 * HEADER_SIZE)))))
    out.append(("random with magic", MAGIC + rng.bytes(n - 8)))
    for off, fmt, values in [
        (8, "<I", [0, 2, 0xFFFFFFFF]),                # version
        (16, "<Q", [0, n - 1, n + 1, 2**63]),          # file size
        (24, "<I", [0, 1, 3, 4, 6, 0xFFFFFFFF]),       # state dims
        (28, "<I", [2, 0xFFFFFFFF]), (32, "<I", [2]), (36, "<I", [2]),
        (40, "<I", [0, 4, 1000]), (44, "<I", [0, 12, 23, 0xFFFFFFFF]),
        *[(48 + 8 * d, "<Q", [0, 1, 3, 2**24 + 1, 2**40, 2**63]) for d in range(6)],
        (96, "<d", [-1.0, math.nan, math.inf, 1.0]),  # elapsed tolerance
        (104, "<B", [ord("G"), 0xFF]),                  # table hash
        (168, "<I", [0, 1, 2, 0xFFFFFFFF]), (172, "<I", [1]),  # touchdown, v_y's size
        *[(176 + 8 * d, "<Q", [0, 1, 3, 2**24 + 1, 2**63]) for d in range(2)],
        (192, "<Q", [0, 1, 3, 2**24 + 1, 2**63]),      # mu's size
        (HEADER_SIZE, "<d", [0.0, -1.0, math.nan]),     # T_c
        (HEADER_SIZE + 4 * 8, "<d", [-1.0]),            # T_max < T_min
    ]:
        for v in values:
            b = bytearray(data)
            struct.pack_into(fmt, b, off, v)
            if bytes(b) != data:
                out.append((f"header {off} = {v}", _fix_crc(b)))
    # contents: an axis out of order, a non-uniform axis, a NaN value
    h = _header(data)
    zc = HEADER_SIZE + 8 * h["params"]
    mu = zc + 8
    ax0 = mu + 8
    own = struct.unpack_from("<d", data, mu)[0]
    for label, pos, v in [("z_c 0", zc, 0.0), ("z_c negative", zc, -0.5),
                          ("z_c NaN", zc, math.nan), ("z_c inf", zc, math.inf),
                          ("mu 0", mu, 0.0), ("mu negative", mu, -0.5), ("mu NaN", mu, math.nan),
                          # unlike the cone radius in the parameters (mu z_c)
                          ("mu changed", mu, 0.5 if own == math.inf else own * (1 + 1e-15)),
                          ("cone radius changed", HEADER_SIZE + 8 * CONE,
                           0.5 if own == math.inf else math.inf),
                          ("axis not increasing", ax0 + 8, -10.0),
                          ("axis not uniform", ax0 + 16, struct.unpack_from("<d", data,
                                                                            ax0 + 16)[0] + 1e-4),
                          ("non-finite axis", ax0, math.inf),
                          ("NaN value", ax0 + 8 * sum(h["sizes"]) + 8, math.nan),
                          *_touchdown_damage(data, h, ax0)]:
        b = bytearray(data)
        struct.pack_into("<d", b, pos, v)
        out.append((label, _fix_crc(b)))
    if h["mu_size"]:
        # with a mu axis: the table's own mu off it (its cone radius with it)
        # or inf (no cone of its own), the axis from 0 (uniform still,
        # holding the table's own mu)
        a0 = ax0 + 8 * (sum(h["sizes"]) + h["vy_size"])
        a = np.frombuffer(data, "<f8", h["mu_size"], a0)
        z = struct.unpack_from("<d", data, zc)[0]
        assert a[0] <= own - a[0] <= a[-1] - a[0]
        for label, m in [("mu below the axis", 0.5 * a[0]), ("mu above the axis", 2.0 * a[-1]),
                         ("mu inf with an axis", math.inf)]:
            b = bytearray(data)
            struct.pack_into("<d", b, mu, m)
            struct.pack_into("<d", b, HEADER_SIZE + 8 * CONE, m * z)
            out.append((label, _fix_crc(b)))
        b = bytearray(data)
        b[a0:a0 + 8 * a.size] = (a - a[0]).astype("<f8").tobytes()
        out.append(("mu axis from 0", _fix_crc(b)))
    return out


def _touchdown_damage(data: bytes, h: dict, ax0: int) -> list[tuple[str, int, float]]:
    """With a touchdown table: a NaN elapsed_from, a non-uniform touchdown
    axis, a NaN touchdown value (none without one)."""
    if struct.unpack_from("<I", data, 168)[0] == 0:
        return []
    naxes = sum(1 for s in h["sizes"] if s)
    pts = int(np.prod([s for s in h["sizes"] if s]))
    cells = int(np.prod([s - 1 for s in h["sizes"] if s]))
    assert naxes == 4 and not h["has_face"]
    beta = ax0 + 8 * sum(h["sizes"]) + 8 * pts * h["fields"] + -(-cells // 8) * 8
    tx = beta + 8 * cells
    nx, ny = struct.unpack_from("<2Q", data, 176)
    tv = tx + 8 * (nx + ny)
    return [("NaN elapsed_from", beta + 8, math.nan), ("negative elapsed_from", beta, -1.0),
            ("touchdown axis not uniform", tx + 16,
             struct.unpack_from("<d", data, tx + 16)[0] + 1e-3),
            ("NaN touchdown value", tv + 8, math.nan)]


@pytest.mark.parametrize("name", ["phase_table", "table_3d", "mu_speed_table"])
def test_damaged_files_are_refused_never_crash(name, exports, st_check, tmp_path):
    _, folder = exports(name)
    data = (folder / "table.bin").read_bytes()
    cases = _damaged(data, np.random.default_rng(3))
    paths = [folder / "table.bin"]
    for k, (_, blob) in enumerate(cases):
        p = tmp_path / f"case{k}.bin"
        p.write_bytes(blob)
        paths.append(p)
    r = subprocess.run([str(st_check), "open", *map(str, paths)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr  # a sanitizer report exits non-zero
    lines = r.stdout.splitlines()
    assert len(lines) == len(paths)
    assert lines[0].startswith("OK ")
    for (label, _), line in zip(cases, lines[1:], strict=True):
        assert line.startswith("NULL "), (label, line)
        assert len(line) > len("NULL ") + 10, (label, line)  # says why


# --- the command -----------------------------------------------------------------

def test_export_command(paper_small_table, tmp_path, env):
    out = tmp_path / "st"
    r = subprocess.run([sys.executable, "-m", "lutgen.cli", "export", str(paper_small_table),
                        "--out", str(out)], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert "table.bin" in r.stdout and "crc32" in r.stdout
    assert sorted(p.name for p in out.iterdir()) == ["steptiming.c", "steptiming.h",
                                                     "table.bin"]
    h = subprocess.run([sys.executable, "-m", "lutgen.cli", "export", "--help"],
                       capture_output=True, text=True, env=env)
    assert h.returncode == 0 and "st_open" in h.stdout and "docs/export.md" in h.stdout


def test_export_refuses_incomplete_missing_and_bad_out(paper_small_table, tmp_path, env):
    inc = tmp_path / "inc.zarr"
    shutil.copytree(paper_small_table, inc)
    zarr.open_group(str(inc), mode="r+").attrs["complete"] = False
    zarr.consolidate_metadata(str(inc))
    out = tmp_path / "out"
    with pytest.raises(TableError, match="incomplete"):
        export_table(inc, out)
    assert not out.exists()  # nothing written
    with pytest.raises(TableError, match="no such table"):
        export_table(tmp_path / "none.zarr", out)
    assert not out.exists()
    (tmp_path / "file").write_text("x")
    r = subprocess.run([sys.executable, "-m", "lutgen.cli", "export", str(paper_small_table),
                        "--out", str(tmp_path / "file")], capture_output=True, text=True,
                       env=env)
    assert r.returncode != 0 and "is not a folder" in r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "lutgen.cli", "export", str(inc), "--out",
                        str(out)], capture_output=True, text=True, env=env)
    assert r.returncode != 0 and "incomplete" in r.stderr and not out.exists()
    r = subprocess.run([sys.executable, "-m", "lutgen.cli", "export", str(paper_small_table)],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "--out" in r.stderr


def test_reexport_replaces_files_whole(paper_small_table, phase_table, tmp_path):
    out = tmp_path / "st"
    export_table(paper_small_table, out)
    export_table(phase_table, out)
    data = (out / "table.bin").read_bytes()
    assert _header(data)["has_t"] == 1
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporaries left


def test_docs_example_compiles_and_answers_as_policy(exports, tmp_path):
    text = (Path(__file__).parents[1] / "docs/export.md").read_text()
    blocks = re.findall(r"```c\n(.*?)```", text, flags=re.S)
    example = next(b for b in blocks if "int main" in b)
    (tmp_path / "example.c").write_text(example)
    for name in ("paper_small_table", "table_3d"):
        table, folder = exports(name)
        exe = tmp_path / f"example_{name}"
        assert compile_c([tmp_path / "example.c", folder / "steptiming.c"], exe,
                         f"-I{folder}") == ""
        r = subprocess.run([str(exe), str(folder / "table.bin")], capture_output=True,
                           text=True)
        assert r.returncode == 0, r.stderr
        words = r.stdout.split()
        got = {words[i]: words[i + 1] for i in range(0, 10, 2)}
        policy = Policy.open(table)
        if policy.is_3d:
            plan = policy.query(0.04, -0.12, 0.1, y=0.05, ydot=-0.1)
            p_x, p_y = plan.p_x, plan.p_y
        else:
            plan = policy.query(0.04, -0.12, 0.1)
            p_x, p_y = plan.p, 0.0
        for k, v in (("T_s0", plan.T_s0), ("T_s1", plan.T_s1), ("p_x", p_x), ("p_y", p_y)):
            assert float(got[k]) == pytest.approx(v, abs=1e-6), k
        assert got["source"] == plan.source
        assert r.stdout.split()[-1] == plan.reason or (plan.reason == ""
                                                       and words[-1] == plan.source)
        r = subprocess.run([str(exe), str(tmp_path / "none.bin")], capture_output=True,
                           text=True)
        assert r.returncode == 1 and "cannot open" in r.stderr
