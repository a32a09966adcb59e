"""Properties of every table kind (2-D, phase, speed, 3-D, 3-D phase),
each written once: the kind's walker model (lutgen/solvers/_walker.py:
what the table stores, what the policy takes and answers, which solvers it
runs live), batch equals scalar, and the same table whatever the chunking
and the workers."""

import numpy as np
import pytest
import zarr

from lutgen import (
    PLANAR,
    SPATIAL,
    WALKERS,
    LipParams,
    LipParams3D,
    generate,
    load_config,
    parse_config,
    walker_for,
)
from lutserve import Policy


@pytest.fixture
def table(any_table):
    return any_table


def test_each_kind_is_its_walker(table):
    g = zarr.open_group(str(table), mode="r")
    names = tuple(g.attrs["grid"])
    w = walker_for(names)
    assert names[:w.state_dims] == w.state_axes
    assert all(f in dict(g.arrays()) for f in w.fields)
    pol = Policy.open(table, warm=False)
    assert pol.walker is w and pol.state_dims == w.state_dims and isinstance(pol.params, w.params)
    # a batch answers the walker's fields, a row per state, in the walker's width
    lo = [float(a[0]) for a in pol.table.axes[:w.state_dims]]
    hi = [float(a[-1]) for a in pol.table.axes[:w.state_dims]]
    states = np.random.default_rng(0).uniform(lo, hi, (50, w.state_dims))
    plans = pol.query_batch(states)
    assert all(getattr(plans, f).shape == (50,) for f in w.fields)


def test_the_mirror_is_the_walkers(table_3d):
    """A left stance is the right stance of the state with the walker's
    mirrored entries negated, and the mirrored fields negated back."""
    pol = Policy.open(table_3d, warm=False)
    w = pol.walker
    s = np.array([0.01, 0.4, 0.05, -0.1])
    m = s.copy()
    m[list(w.mirrored)] *= -1
    left = pol.query(*s[:2], 0.1, y=s[2], ydot=s[3], stance="left")
    right = pol.query(*m[:2], 0.1, y=m[2], ydot=m[3], stance="right")
    expect = [getattr(right, f) for f in w.fields]
    for i in w.mirrored_fields:
        expect[i] = -expect[i]
    assert [getattr(left, f) for f in w.fields] == expect


def test_a_config_takes_its_walkers_parameters(small_config):
    cfg = load_config(small_config())
    assert cfg.walker is PLANAR and type(cfg.params) is LipParams
    assert SPATIAL.params is LipParams3D and set(PLANAR.param_fields) < set(SPATIAL.param_fields)


def test_walkers_and_their_solvers():
    assert WALKERS == (PLANAR, SPATIAL)
    assert walker_for(("x", "xdot", "t_elapsed")) is PLANAR
    assert walker_for(("x", "xdot", "y", "ydot", "v_d")) is SPATIAL
    one, batch = SPATIAL.solvers("sequential")
    plan = one(0.0, 0.5, 0.05, -0.1, SPATIAL.params())
    rows = batch(np.array([[0.0, 0.5, 0.05, -0.1]]), SPATIAL.params())
    assert (plan.T_s0, plan.p_y) == (rows.T_s0[0], rows.p_y[0])
    with pytest.raises(ValueError, match="approach must be"):
        PLANAR.solvers("greedy")


@pytest.mark.parametrize("live", ["sequential", "holistic"])
def test_batch_equals_scalar_row_by_row(table, live):
    """Every kind and live solver: row i of query_batch is query of row i, to
    the bit, with and without t_elapsed and v_d, both stances, 10% around
    the domain."""
    pol = Policy.open(table, live=live)
    w = pol.walker
    rng = np.random.default_rng(2)
    n = 300
    lo = np.array([float(a[0]) for a in pol.table.axes[:w.state_dims]])
    hi = np.array([float(a[-1]) for a in pol.table.axes[:w.state_dims]])
    states = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (n, w.state_dims))
    te = rng.uniform(0, 1.2 * pol.params.T_min, n)
    stance = rng.choice(["right", "left"], n) if w.is_3d else None
    v = None
    if "v_d" in pol.table.axis_names:
        ax = pol.table.axes[pol.table.axis_names.index("v_d")]
        v = np.where(rng.random(n) < 0.5, pol.params.v_d, rng.uniform(ax[0] - 0.2, ax[-1] + 0.2, n))
    combos = [(te, v), (None, None), (0.3, None), (te, None)]
    if v is not None:
        combos.append((0.3, 1.2))
    for t_arg, v_arg in combos:
        side = {} if stance is None else {"stance": stance}
        b = pol.query_batch(states, t_arg, v_d=v_arg, **side)
        for i in range(n):
            t_i = None if t_arg is None else float(np.broadcast_to(t_arg, n)[i])
            v_i = None if v_arg is None else float(np.broadcast_to(v_arg, n)[i])
            lateral = {} if stance is None else {"y": states[i, 2], "ydot": states[i, 3],
                                                 "stance": str(stance[i])}
            q = pol.query(states[i, 0], states[i, 1], t_i, v_d=v_i, **lateral)
            got = (*(getattr(b, f)[i] for f in w.fields), b.source[i], b.reason[i])
            assert got == tuple(q), (i, t_arg is None, v_arg is None)
        assert set(b.source) == {"table", "live"}  # both paths
    assert len(pol.query_batch(np.empty((0, w.state_dims)))) == 0


def _config_of(table, chunks):
    """The config a stored table was built from, with other ``chunks``."""
    a = dict(zarr.open_group(str(table), mode="r").attrs)
    return {"params": {k: v for k, v in a["params"].items() if v is not None},
            "grid": a["grid"], "store": {"chunks": chunks},
            **({"touchdown": a["touchdown"]} if "touchdown" in a else {})}


def _toml(data):
    """A config as TOML text (what ``lutgen generate`` reads from a file)."""
    def val(v):
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = []
    for section, body in data.items():
        tables = body.items() if section == "grid" else [(None, body)]
        for sub, spec in tables:
            lines.append(f"[{section}.{sub}]" if sub else f"[{section}]")
            lines += [f"{k} = {val(v)}" for k, v in spec.items()]
            lines.append("")
    return "\n".join(lines)


@pytest.mark.slow
def test_the_same_table_whatever_chunking_and_workers(table, tmp_path):
    """The kind's config rebuilt with other chunks on two workers: every
    array but the chunk markers equal byte for byte."""
    g = zarr.open_group(str(table), mode="r")
    a = dict(g.attrs)
    chunks = [max(1, c - 1) for c in a["chunks"]]
    assert chunks != a["chunks"]
    out = tmp_path / "again.zarr"
    generate(parse_config(_config_of(table, chunks)), out, workers=2, progress=False)
    h = zarr.open_group(str(out), mode="r")
    assert h.attrs["table_hash"] == a["table_hash"]
    names = sorted(n for n, _ in g.arrays() if n != "done")
    assert names == sorted(n for n, _ in h.arrays() if n != "done")
    for n in names:
        assert np.asarray(g[n][...]).tobytes() == np.asarray(h[n][...]).tobytes(), n


@pytest.mark.slow
def test_sigkill_then_resume_is_bit_identical(table, tmp_path, env):
    """A real ``lutgen generate`` of the kind's config (in small chunks, so
    that the kill lands mid-run), killed with SIGKILL, then the same command
    again: every array equals an uninterrupted build's."""
    import math

    from _resume import sigkill_then_resume

    g = zarr.open_group(str(table), mode="r")
    grid = g.attrs["grid"]
    # small chunks on the state axes, the short axes whole
    chunks = [max(2, spec["num"] // 6) if name in ("x", "xdot", "y", "ydot") else spec["num"]
              for name, spec in grid.items()]
    total = math.prod(math.ceil(spec["num"] / c) for spec, c in zip(grid.values(), chunks,
                                                                     strict=True))
    assert total >= 12, total
    arrays = tuple(n for n, _ in g.arrays() if n != "done")
    sigkill_then_resume(_toml(_config_of(table, chunks)), tmp_path, env, workers=1,
                        after=total // 3, arrays=arrays)
