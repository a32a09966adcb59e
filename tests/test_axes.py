"""The axis registry (lutgen/table/_axes.py) and the foothold box
(LipParams.foothold_bounds): each declared once, and the rest of the
project follows them. The recipes of docs/architecture.md are checked here:
a new command axis is one line of the registry, a constraint that moves a
foothold bound is LipParams alone."""

import math
import subprocess
import sys
import textwrap
from dataclasses import dataclass

import numpy as np
import pytest
from _reference import brute_holistic, brute_stage2, holistic_cost, stage2_cost

import lutgen
from lutgen import (
    AXES,
    COMMAND_AXES,
    PLANAR,
    SPATIAL,
    InputError,
    LipParams,
    LipParams3D,
    axis,
    split_commands,
)
from lutserve import Policy


def test_the_registry_names_every_axis_once_by_role():
    names = [a.name for a in AXES]
    assert len(set(names)) == len(names)
    assert [a.name for a in AXES if a.role == "state"] == list(SPATIAL.state_axes)
    assert [a.name for a in AXES if a.role == "phase"] == ["t_elapsed"]
    # state axes first, then the phase, then the commands: the array order
    order = {"state": 0, "phase": 1, "command": 2}
    assert [order[a.role] for a in AXES] == sorted(order[a.role] for a in AXES)
    for a in AXES:
        assert a.units and a.meaning and axis(a.name) is a
        if a.role == "command":  # a scalar parameter, which the solvers take per node
            assert isinstance(getattr(LipParams3D(), a.name), float)
    P = LipParams(T_min=0.5, v_d=0.7)
    assert axis("t_elapsed").absent(P) == 0.5 and axis("v_d").absent(P) == 0.7
    with pytest.raises(ValueError, match="no absent value"):
        axis("x").absent(P)
    with pytest.raises(KeyError):
        axis("z")


def test_a_config_breaks_an_axis_rule_by_its_role():
    P = LipParams(T_min=0.6, v_d=1.0)
    assert axis("t_elapsed").config_error(-0.1, 0.6, P)[0] == "grid.t_elapsed.min"
    assert axis("t_elapsed").config_error(0.0, 0.7, P)[0] == "grid.t_elapsed.max"
    assert axis("t_elapsed").config_error(0.0, 0.6, P) is None
    key, msg = axis("v_d").config_error(1.1, 1.4, P)
    assert key == "params.v_d" and "must lie on the v_d axis [1.1, 1.4]" in msg
    assert axis("v_d").config_error(0.4, 1.4, P) is None
    assert axis("x").config_error(-9.0, 9.0, P) is None


def test_commands_by_mapping_equal_v_d_to_the_bit(speed_table):
    pol = Policy.open(speed_table)
    rng = np.random.default_rng(4)
    st = np.column_stack([rng.uniform(-0.6, 0.6, 300), rng.uniform(-2.2, 2.2, 300)])
    v = rng.uniform(0.3, 1.7, 300)  # past the axis too: live
    for te in (None, 0.2):
        a = pol.query_batch(st, te, v_d=v)
        b = pol.query_batch(st, te, commands={"v_d": v})
        for f in ("T_s0", "T_s1", "p", "source_code", "reason_code"):
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
        for i in range(0, 300, 30):
            assert pol.query(*st[i], te, v_d=v[i]) == \
                pol.query(*st[i], te, commands={"v_d": float(v[i])})
    assert set(a.reason[a.source == "live"]) >= {"out_of_domain"}


@pytest.mark.parametrize("commands, words", [
    ({"vd": 1.0}, "unknown command 'vd'; the command axes are v_d"),
    ({"v_d": float("nan")}, "v_d must be finite"),
    ({"v_d": "fast"}, "v_d must be"),
    ([("v_d", 1.0)], "commands must be a mapping"),
])
def test_bad_commands_are_refused(paper_small_table, commands, words):
    pol = Policy.open(paper_small_table)
    with pytest.raises(InputError, match=words):
        pol.query(0.0, 0.5, commands=commands)
    with pytest.raises(InputError, match=words):
        pol.query_batch(np.zeros((3, 2)), commands=commands)
    with pytest.raises(InputError, match="v_d is given twice"):
        pol.query(0.0, 0.5, v_d=1.0, commands={"v_d": 1.0})
    with pytest.raises(InputError, match=r"v_d must be a scalar or have shape \(3,\)"):
        pol.query_batch(np.zeros((3, 2)), commands={"v_d": [1.0, 1.1]})


def test_split_commands_groups_rows_by_their_other_commands():
    P = LipParams()
    v = np.array([0.5, 0.6, 0.7, 0.8])
    [(rows, Q, vd)] = split_commands(P, {"v_d": v})
    assert rows is None and Q is P and vd is v
    groups = split_commands(P, {"v_d": v, "T_sd": np.array([0.9, 0.7, 0.9, 0.7])})
    assert [(r.tolist(), g.T_sd, d.tolist()) for r, g, d in groups] == \
        [([1, 3], 0.7, [0.6, 0.8]), ([0, 2], 0.9, [0.5, 0.7])]
    # one command for all rows: one group of every row
    [(rows, Q, vd)] = split_commands(P, {"v_d": v, "T_sd": np.full(4, 0.7)})
    assert rows is None and Q == P.replace(T_sd=0.7) and vd is v
    with pytest.raises(lutgen.ParameterError, match="T_sd"):
        split_commands(P, {"T_sd": np.array([-1.0])})
    # a table's nodes: v_d grouped too, one number a group
    nodes = split_commands(P, {"v_d": np.array([0.6, 0.5, 0.6])}, v_d_per_row=False)
    assert [(r.tolist(), g is P, d) for r, g, d in nodes] == [([1], True, 0.5),
                                                              ([0, 2], True, 0.6)]
    # one row (a query's): the group of the same commands for many rows
    for cmd, per_row in (({"T_sd": 0.7, "mu": 0.4}, True), ({"v_d": 0.6}, True),
                         ({"v_d": 0.6, "T_sd": 0.7}, False)):
        [(rows, Q, vd)] = split_commands(P, {k: np.array([x]) for k, x in cmd.items()},
                                         v_d_per_row=per_row)
        [(_, Q2, vd2)] = split_commands(P, {k: np.full(3, x) for k, x in cmd.items()},
                                        v_d_per_row=per_row)
        assert rows is None and Q == Q2 and (vd == vd2 if not per_row or vd is None
                                             else vd.tolist() == [0.6])
    with pytest.raises(lutgen.ParameterError, match="T_sd"):
        split_commands(P, {"T_sd": np.array([-1.0, -1.0])})


def test_the_foothold_box_is_what_the_kernels_read():
    for P in (LipParams(L_max=0.4), SPATIAL.params(L_max=0.3)):
        prm = P.as_array()
        from lutgen.solvers import _lip

        assert (prm[_lip.PLO], prm[_lip.LMAX]) == P.foothold_bounds == (-P.L_max, P.L_max)
        assert prm.size == (_lip.N_PARAMS_3D if P.__class__ is not LipParams
                            else _lip.N_PARAMS_2D)
    assert PLANAR.params().foothold_bounds == (-0.5, 0.5)


@dataclass(frozen=True)
class _ShortBack(LipParams):
    """A toy foothold constraint: a backward reach L_back of its own."""

    L_back: float = 0.12

    @property
    def foothold_bounds(self) -> tuple[float, float]:
        return (-self.L_back, self.L_max)


def test_a_moved_foothold_bound_is_solved_exactly():
    """The constraint lives in foothold_bounds alone: both solvers honour it
    and the holistic one stays global against the brute force (which reads
    the same bounds)."""
    P = _ShortBack()
    rng = np.random.default_rng(8)
    st = np.column_stack([rng.uniform(-0.5, 0.5, 40), rng.uniform(-2.0, 0.5, 40)])
    hol = lutgen.solve_holistic_batch(st, P)
    seq = lutgen.solve_sequential_batch(st, P)
    for plans in (hol, seq):
        assert (plans.p >= -P.L_back - 1e-15).all() and (plans.p <= P.L_max + 1e-15).all()
    at_back = np.flatnonzero(np.isclose(hol.p, -P.L_back))
    assert at_back.size >= 5  # the new bound is active somewhere
    scored = [*at_back[:8], *range(4)]
    for i in scored:
        x, xd = st[i]
        ref = brute_holistic(x, xd, P, 0.0, n=401)
        assert holistic_cost(x, xd, hol.T_s0[i], hol.T_s1[i], hol.p[i], P) <= \
            ref * (1 + 1e-9) + 1e-12, i
        v1 = np.sinh(seq.T_s0[i] / P.T_c) * x / P.T_c + np.cosh(seq.T_s0[i] / P.T_c) * xd
        assert stage2_cost(v1, seq.T_s1[i], P)[0] <= brute_stage2(v1, P) * (1 + 1e-9) + 1e-12
    # the symmetric box is the paper's problem: the same plans to the bit
    same = _ShortBack(L_back=0.5)
    a, b = lutgen.solve_holistic_batch(st, same), lutgen.solve_holistic_batch(st, LipParams())
    assert np.array_equal(a.p, b.p) and np.array_equal(a.T_s1, b.T_s1)


_TOY_AXIS = """
import importlib.util
import pathlib
import sys

import lutgen.table

# the recipe: one line in the registry, here added to its source as it is
# loaded (before any other module reads it)
spec = importlib.util.find_spec("lutgen.table._axes")
src = pathlib.Path(spec.origin).read_text()
v_d = '    Axis("v_d", "m/s", "desired end-of-step velocity (speed command)", "command"),\\n'
assert src.count(v_d) == 1
src = src.replace(v_d, v_d + '    Axis("T_sd", "s", "desired step duration", "command"),\\n'
                  '    Axis("w_d", "m", "step width", "command"),\\n')
mod = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = mod
exec(compile(src, spec.origin, "exec"), mod.__dict__)

import numpy as np
from starlette.testclient import TestClient
import lutgen
from lutgen import LipParams, solve_holistic, solve_sequential
from lutserve import Policy, create_app

out = sys.argv[1]
cfg = lutgen.parse_config({"grid": {"x": {"min": -0.5, "max": 0.5, "num": 11},
                                    "xdot": {"min": -2.0, "max": 2.0, "num": 21},
                                    "T_sd": {"min": 0.7, "max": 0.9, "num": 3}}})
lutgen.generate(cfg, out, workers=1, progress=False)
pol = Policy.open(out)
t = pol.table
assert t.axis_names == ("x", "xdot", "T_sd")
x, v, T = t.axes[0][3], t.axes[1][15], t.axes[2][2]
s = solve_holistic(x, v, LipParams(T_sd=T), search="dense")
assert tuple(t.values[3, 15, 2]) == (s.T_s0, s.T_s1, s.p), "a node is its own T_sd's optimum"
q = pol.query(0.05, 0.4, commands={"T_sd": 1.0})  # off the axis: live, with that T_sd
assert q.reason == "out_of_domain"
s = solve_sequential(0.05, 0.4, LipParams(T_sd=1.0))
assert q[:3] == (s.T_s0, s.T_s1, s.p)
b = pol.query_batch(np.array([[0.05, 0.4], [0.1, 0.2]]), commands={"T_sd": [1.0, 0.8]})
assert (b.T_s0[0], b.source[0]) == (q.T_s0, "live")
with TestClient(create_app(out)) as c:
    r = c.post("/v1/query", json={"x": 0.05, "xdot": 0.4, "T_sd": 1.0}).json()
    assert (r["T_s0"], r["reason"]) == (q.T_s0, "out_of_domain"), r
    assert c.post("/v1/query", json={"x": 0.05, "xdot": 0.4, "T_sd": -1}).status_code == 422
    assert "T_sd" in {a["name"] for a in c.get("/v1/table").json()["commands"]}
# a lateral parameter's axis is for 3-D tables, in a config and in a query
try:
    lutgen.parse_config({"grid": {"x": {"min": -1, "max": 1, "num": 3},
                                  "xdot": {"min": -1, "max": 1, "num": 3},
                                  "w_d": {"min": 0.1, "max": 0.3, "num": 3}}})
except lutgen.ConfigError as exc:
    assert "grid.w_d: a lateral parameter's axis, only for a 3-D table" in str(exc), exc
else:
    raise AssertionError("a 2-D table took a w_d axis")
try:
    pol.query(0.0, 0.5, commands={"w_d": 0.2})
except lutgen.InputError as exc:
    assert "it takes no command w_d" in str(exc), exc
else:
    raise AssertionError("a 2-D policy took a w_d command")
try:
    lutgen.export_table(out, out + "-c")
except lutgen.TableError as exc:
    assert "teach steptiming.c" in str(exc), exc
else:
    raise AssertionError("export took an axis the C library does not know")
print("ok")
"""


def test_a_new_command_axis_is_one_line_of_the_registry(tmp_path, env):
    """The recipe of docs/architecture.md, run: a toy command axis (the step
    duration) added to the registry alone is generated, interpolated, solved
    live off its axis, served over HTTP, and refused in one line by the C
    export."""
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(_TOY_AXIS),
                        str(tmp_path / "toy.zarr")], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr[-3000:]


@pytest.mark.parametrize("name", ["paper_small_table", "table_3d"])
def test_the_commands_a_table_lists_are_the_ones_it_takes(name, request):
    """``describe()["commands"]`` (what the web page offers an input for) is
    every command a query of that kind takes: each listed one answers, and
    the one a 2-D query refuses (v_y) is not listed."""
    pol = Policy.open(request.getfixturevalue(name))
    listed = [c["name"] for c in pol.describe()["commands"]]
    assert ("v_y" in listed) == pol.is_3d and "v_d" in listed and "mu" in listed
    kw = {"y": 0.05, "ydot": 0.0} if pol.is_3d else {}
    for n in listed:
        own = getattr(pol.params, n)
        value = 0.5 if not math.isfinite(own) else own + 0.01
        assert math.isfinite(pol.query(0.0, 0.4, commands={n: value}, **kw).T_s0), n
    for n in set(COMMAND_AXES) - set(listed):
        with pytest.raises(InputError, match="takes no command"):
            pol.query(0.0, 0.4, commands={n: 0.1}, **kw)
