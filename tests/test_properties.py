"""Property tests (Hypothesis): the interpolation grid against scipy's
RegularGridInterpolator on random grids and flags, and the round trips of
parameters and configs."""

import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from lutgen import Flag, LipParams, TableConfig, parse_config
from lutserve.policy._interp import (
    CRITICAL_LINE,
    ELAPSED_BOUND,
    FLAGGED_CELL,
    FOOTHOLD_BOUND,
    FRICTION_CONE,
    OK,
    OUT_OF_DOMAIN,
    Grid,
)

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


@st.composite
def grids(draw):
    """Axes (uniform, 2-6 points each, 1-3 of them), values and cell flags."""
    ndim = draw(st.integers(1, 3))
    axes = []
    for _ in range(ndim):
        lo = draw(st.floats(-10, 10))
        width = draw(st.floats(1e-3, 20))
        axes.append(np.linspace(lo, lo + width, draw(st.integers(2, 6))))
    shape = tuple(a.size for a in axes)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    values = rng.uniform(-5, 5, (*shape, 3))
    # 16 and 32: bits no rule sets, which count as flagged
    flag_bits = np.array([0, 0, 0, int(Flag.CRITICAL_LINE), int(Flag.FOOTHOLD_BOUND),
                          int(Flag.REGRET), int(Flag.CONE_EDGE), 3, 6, 12, 9, 16, 40],
                         dtype=np.uint8)
    flags = rng.choice(flag_bits, size=tuple(n - 1 for n in shape))
    return axes, values, flags


def _expected_code(f: int) -> int:
    if f & Flag.CRITICAL_LINE:
        return CRITICAL_LINE
    if f & Flag.FOOTHOLD_BOUND:
        return FOOTHOLD_BOUND
    if f == Flag.CONE_EDGE:  # the cone's edge alone
        return FRICTION_CONE
    return FLAGGED_CELL if f else OK


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid=grids(), fractions=st.lists(st.floats(-0.2, 1.2), min_size=3, max_size=3),
       lo0=st.one_of(st.just(-1.0), st.floats(-5, 5)))
def test_grid_matches_regular_grid_interpolator(grid, fractions, lo0):
    axes, values, flags = grid
    g = Grid(axes, values, flags)
    q = tuple(a[0] + f * (a[-1] - a[0]) for a, f in zip(axes, fractions, strict=False))
    T0, T1, p, _, code = g.query_one(q, lo0)
    batch, codes = g.query(np.array([q]), np.array([lo0]))[:2]
    assert codes[0] == code
    inside = all(a[0] <= v <= a[-1] for a, v in zip(axes, q, strict=False))
    if not inside:
        assert code == OUT_OF_DOMAIN and np.isnan([T0, T1, p]).all()
        return
    ref = RegularGridInterpolator(tuple(axes), values)(np.array([q]))[0]
    assert [T0, T1, p] == pytest.approx(ref, rel=1e-12, abs=1e-12)
    assert np.array_equal(batch[:, 0], [T0, T1, p], equal_nan=True)
    if any(np.isin(v, a) for a, v in zip(axes, q, strict=False)):
        return  # on a cell boundary either neighbour's flag may apply
    cell = tuple(min(int(np.searchsorted(a, v, side="right")) - 1, a.size - 2)
                 for a, v in zip(axes, q, strict=False))
    expected = _expected_code(int(flags[cell]))
    if expected == OK and lo0 >= 0 and T0 < lo0:
        expected = ELAPSED_BOUND
    assert code == expected


@given(st.lists(st.floats(0.01, 1.0), min_size=3, max_size=8))
def test_grid_refuses_non_uniform_axes(gaps):
    axis = np.concatenate([[0.0], np.cumsum(gaps)])
    uniform = np.allclose(np.diff(axis), axis[-1] / (axis.size - 1), rtol=1e-7, atol=0)
    values = np.zeros((axis.size, 3))
    flags = np.zeros(axis.size - 1, dtype=np.uint8)
    if uniform:
        Grid([axis], values, flags)
    else:
        with pytest.raises(ValueError, match="not uniformly spaced"):
            Grid([axis], values, flags)


@st.composite
def params(draw):
    pos = st.floats(0.05, 5.0)
    T_min = draw(st.floats(0.1, 1.0))
    weight = st.tuples(st.floats(0, 100), st.floats(0.01, 100))
    return LipParams(z_c=draw(pos), g=draw(st.floats(1.0, 20.0)), T_sd=draw(pos),
                     v_d=draw(st.floats(-2, 2)), T_min=T_min,
                     T_max=T_min + draw(st.floats(0, 2)), L_max=draw(pos), W1=draw(weight),
                     W2=draw(weight), Q=draw(st.one_of(st.none(), weight)))


@given(params())
def test_params_round_trip(P):
    assert LipParams.from_dict(P.to_dict()) == P
    assert pickle.loads(pickle.dumps(P)) == P
    assert pickle.loads(pickle.dumps(P)).x_d == P.x_d


@st.composite
def configs(draw):
    P = draw(params())
    grid = {}
    for name in ("x", "xdot"):
        lo = draw(st.floats(-3, 3))
        grid[name] = {"min": lo, "max": lo + draw(st.floats(1e-3, 5)),
                      "num": draw(st.integers(2, 500))}
    chunks = [draw(st.integers(1, 128)), draw(st.integers(1, 128))]
    return {"params": {k: v for k, v in P.to_dict().items() if v is not None},
            "grid": grid, "store": {"chunks": chunks}}


@given(configs())
def test_config_round_trip(data):
    cfg = parse_config(data)
    assert isinstance(cfg, TableConfig)
    again = parse_config(cfg.to_dict())
    assert again == cfg and again.config_hash() == cfg.config_hash()
    # what the workers receive
    assert pickle.loads(pickle.dumps(cfg)) == cfg
    assert cfg.chunk_counts == tuple(-(-n // c) for n, c in zip(cfg.shape, cfg.chunks,
                                                                 strict=True))


@pytest.mark.parametrize("tol", [-1e-9, 1e-3, float("nan"), "1e-9"])
def test_grid_refuses_a_bad_elapsed_tolerance(tol):
    axis = np.linspace(0.0, 1.0, 3)
    with pytest.raises(ValueError, match="elapsed_tol must be in"):
        Grid([axis], np.zeros((3, 3)), np.zeros(2, dtype=np.uint8), elapsed_tol=tol)
