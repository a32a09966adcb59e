"""Tables with a step-phase axis (t_elapsed) and a speed-command axis (v_d):
config, generation, flags and the policy over them."""

import copy

import numpy as np
import pytest
import zarr
from _reference import brute_holistic, holistic_cost
from scipy.interpolate import RegularGridInterpolator

from lutgen import (
    ConfigError,
    LipParams,
    generate,
    parse_config,
    read_table,
    solve_holistic_batch,
    solve_sequential,
)
from lutserve import Policy

BASE = {
    "grid": {"x": {"min": -0.5, "max": 0.5, "num": 11},
             "xdot": {"min": -2.0, "max": 2.0, "num": 21},
             "t_elapsed": {"min": 0.0, "max": 0.6, "num": 3},
             "v_d": {"min": 0.5, "max": 1.5, "num": 3}},
}


def _with(path, value):
    d = copy.deepcopy(BASE)
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    if value is KeyError:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


# --- config ------------------------------------------------------------------

def test_axes_in_store_order_whatever_the_toml_order():
    d = copy.deepcopy(BASE)
    d["grid"] = dict(reversed(list(d["grid"].items())))
    cfg = parse_config(d)
    assert cfg.axis_names == ("x", "xdot", "t_elapsed", "v_d")
    assert cfg.chunks == (64, 64, 3, 3)  # the short axes whole by default
    assert parse_config(_with("grid.v_d", KeyError)).axis_names == ("x", "xdot", "t_elapsed")
    assert parse_config(cfg.to_dict()) == cfg


@pytest.mark.parametrize("path,value,key", [
    ("grid.phase", {"min": 0, "max": 1, "num": 3}, "grid.phase"),
    ("grid.t_elapsed.min", -0.1, "grid.t_elapsed.min"),
    ("grid.t_elapsed.max", 0.7, "grid.t_elapsed.max"),
    ("grid.t_elapsed.max", 0.0, "grid.t_elapsed.min"),
    ("grid.t_elapsed.num", 1, "grid.t_elapsed.num"),
    ("grid.t_elapsed.num", 2.5, "grid.t_elapsed.num"),
    ("grid.t_elapsed", KeyError, None),
    ("grid.v_d.max", 0.5, "grid.v_d.min"),
    ("grid.v_d.min", 1.1, "params.v_d"),
    ("grid.v_d.min", float("nan"), "grid.v_d.min"),
    ("grid.v_d.extra", 1, "grid.v_d.extra"),
    ("store.chunks", [8, 8], "store.chunks"),
    ("store.chunks", [8, 8, 3, 0], "store.chunks"),
    ("params.T_min", 0.5, "grid.t_elapsed.max"),
])
def test_bad_axes_name_the_key(path, value, key, tmp_path):
    if key is None:  # a valid variant
        parse_config(_with(path, value))
        return
    with pytest.raises(ConfigError) as exc:
        parse_config(_with(path, value))
    assert str(exc.value).startswith(key), str(exc.value)
    assert not any(tmp_path.iterdir())


def test_too_many_points_is_refused():
    d = _with("grid.x.num", 100_000)
    d["grid"]["xdot"]["num"] = 200
    with pytest.raises(ConfigError, match=r"^grid: 180000000 points; at most 50000000"):
        parse_config(d)


# --- generation ----------------------------------------------------------------

def test_each_node_is_solved_with_its_own_t_elapsed_and_v_d(speed_table):
    t = read_table(speed_table, ("x", "xdot", "t_elapsed", "v_d", "T_s0", "T_s1", "p",
                                 "cost", "flag"))
    a = t.arrays
    assert t.attrs["schema_version"] == 2
    assert a["T_s0"].shape == (21, 41, 4, 3) and a["flag"].shape == (20, 40, 3, 2)
    g = zarr.open_group(str(speed_table), mode="r")
    assert g["T_s0"].metadata.dimension_names == ("x", "xdot", "t_elapsed", "v_d")
    assert g["flag"].metadata.dimension_names == ("x_cell", "xdot_cell", "t_elapsed_cell",
                                                  "v_d_cell")
    assert g["t_elapsed"].attrs["units"] == "s" and g["v_d"].attrs["units"] == "m/s"
    P = LipParams.from_dict(t.attrs["params"])
    X, V, TE, VD = np.meshgrid(a["x"], a["xdot"], a["t_elapsed"], a["v_d"], indexing="ij")
    sol = solve_holistic_batch(np.column_stack([X.ravel(), V.ravel()]), P, TE.ravel(),
                               v_d=VD.ravel(), search="dense")
    assert np.array_equal(a["T_s0"].ravel(), sol.T_s0)
    assert np.array_equal(a["cost"].ravel(), sol.cost)
    # the bound max(T_min - t_elapsed, 0) holds at every node
    assert np.all(a["T_s0"] >= np.maximum(P.T_min - TE, 0) - 1e-12)
    # and the stored plans are optimal against the independent brute force
    rng = np.random.default_rng(5)
    for _ in range(6):
        i, j, k, m = (int(rng.integers(0, n)) for n in a["T_s0"].shape)
        Pm = LipParams(v_d=float(a["v_d"][m]))
        lo0 = max(P.T_min - a["t_elapsed"][k], 0.0)
        ref = brute_holistic(a["x"][i], a["xdot"][j], Pm, lo0, n=301)
        assert a["cost"][i, j, k, m] <= ref * (1 + 1e-9) + 1e-12
        assert a["cost"][i, j, k, m] == pytest.approx(holistic_cost(
            a["x"][i], a["xdot"][j], a["T_s0"][i, j, k, m], a["T_s1"][i, j, k, m],
            a["p"][i, j, k, m], Pm), rel=1e-12)
    # every cell whose corners straddle the critical line is flagged, on
    # every phase and speed slice
    side = np.sign(X + P.T_c * V)
    crossed = (side[:-1, :-1] != side[1:, 1:]) | (side[1:, :-1] != side[:-1, 1:])
    assert np.all(a["flag"][crossed[..., :-1, :-1]] & 1)


def test_the_t_min_face_is_the_2d_table(phase_table, tmp_path):
    """At t_elapsed = T_min the bound is 0: the face of a phase table is the
    (x, xdot) table of the same grid, plans and flags bit for bit."""
    import tomllib

    from conftest import phase_speed_toml

    text = phase_speed_toml(False)
    cut = text[:text.index("[grid.t_elapsed]")] + "[store]\nchunks = [8, 16]\n"
    generate(parse_config(tomllib.loads(cut)), tmp_path / "2d.zarr", workers=1, progress=False)
    flat = read_table(tmp_path / "2d.zarr", ("T_s0", "T_s1", "p", "flag", "centre_cost"))
    face = read_table(phase_table, ("T_s0", "T_s1", "p", "face_flag", "face_centre_cost"))
    for k in ("T_s0", "T_s1", "p"):
        assert face.arrays[k][:, :, -1].tobytes() == flat.arrays[k].tobytes(), k
    assert face.arrays["face_flag"].tobytes() == flat.arrays["flag"].tobytes()
    assert face.arrays["face_centre_cost"].tobytes() == flat.arrays["centre_cost"].tobytes()
    # and the policy answers a query without t_elapsed as the 2-D table does
    a, b = Policy.open(phase_table), Policy.open(tmp_path / "2d.zarr")
    rng = np.random.default_rng(9)
    st = np.column_stack([rng.uniform(-0.6, 0.6, 400), rng.uniform(-2.2, 2.2, 400)])
    for t_arg in (None, 0.6, 2.0):
        pa, pb = a.query_batch(st, t_arg), b.query_batch(st, t_arg)
        assert np.array_equal(pa.T_s0, pb.T_s0) and np.array_equal(pa.reason, pb.reason)
    assert a.query(0.1, 0.3) == b.query(0.1, 0.3)




# --- the policy ----------------------------------------------------------------

@pytest.fixture(scope="module")
def speed_policy(speed_table):
    return Policy.open(speed_table)


@pytest.fixture(scope="module")
def phase_policy(phase_table):
    return Policy.open(phase_table)


def _rgi(policy):
    return RegularGridInterpolator(tuple(policy.table.axes), policy.table.values)


def test_table_answers_are_the_4d_interpolation(speed_policy):
    # the interpolation along t_elapsed itself: without the time shift,
    # which answers most of these queries from the face (test_time_shift.py)
    direct = Policy(speed_policy.table, time_shift=False)
    rgi = _rgi(speed_policy)
    rng = np.random.default_rng(0)
    n_table = 0
    for _ in range(600):
        x, xd = rng.uniform(-0.5, 0.5), rng.uniform(-2, 2)
        te, v = rng.uniform(0, 0.6), rng.uniform(0.6, 1.4)
        plan = direct.query(x, xd, t_elapsed=te, v_d=v)
        if plan.source == "table":
            n_table += 1
            assert plan[:3] == pytest.approx(rgi([x, xd, te, v])[0], abs=1e-12)
            assert plan.T_s0 >= speed_policy.params.T_min - te - 1e-12
    assert n_table > 30


def test_late_and_missing_t_elapsed_are_answered_at_T_min(phase_policy):
    P = phase_policy.params
    rgi = _rgi(phase_policy)
    rng = np.random.default_rng(1)
    for x, xd in np.column_stack([rng.uniform(-0.5, 0.5, 200), rng.uniform(-2, 2, 200)]):
        none = phase_policy.query(x, xd)
        late = phase_policy.query(x, xd, t_elapsed=P.T_min + 0.7)
        assert none.reason != "out_of_domain" and late.reason != "out_of_domain"
        if none.source == "table":
            assert none[:3] == pytest.approx(rgi([x, xd, P.T_min])[0], abs=1e-12)
            assert late[:3] == none[:3]


def test_v_d_off_the_axis_or_the_table_is_live_for_that_v_d(speed_policy, phase_policy):
    x, xd = 0.05, 0.6
    for pol, v in ((speed_policy, 1.6), (speed_policy, 0.3), (phase_policy, 0.8)):
        plan = pol.query(x, xd, t_elapsed=0.1, v_d=v)
        assert (plan.source, plan.reason) == ("live", "out_of_domain")
        s = solve_sequential(x, xd, pol.params, t_elapsed=0.1, v_d=v)
        assert plan[:3] == (s.T_s0, s.T_s1, s.p)
    # v_d = None and v_d = the table's own give the same answer
    for pol in (speed_policy, phase_policy):
        assert pol.query(x, xd, 0.1) == pol.query(x, xd, 0.1, v_d=pol.params.v_d)
    with pytest.raises(ValueError, match="outside the table's domain"):
        Policy(phase_policy.table, live=None).query(x, xd, v_d=0.8)




@pytest.mark.parametrize("kwargs,words", [
    ({"v_d": float("nan")}, "v_d must be finite"),
    ({"v_d": "fast"}, "v_d must be a finite number"),
    ({"v_d": True}, "v_d must be a finite number"),
])
def test_bad_v_d(speed_policy, kwargs, words):
    with pytest.raises(ValueError, match=words):
        speed_policy.query(0.0, 0.0, **kwargs)


def test_bad_batch_v_d(speed_policy):
    with pytest.raises(ValueError, match=r"non-finite rows: \[1\]"):
        speed_policy.query_batch([[0, 0], [0, 0]], v_d=[1.0, np.inf])
    with pytest.raises(ValueError, match="v_d must be a scalar or have shape"):
        speed_policy.query_batch([[0, 0], [0, 0]], v_d=[1.0, 1.0, 1.0])

