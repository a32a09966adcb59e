"""Ready means warm: Policy.open calls every kernel it may use, so that the
first query in a fresh process does not wait for numba to load one (issue 15)."""

import json
import subprocess
import sys

import pytest
from conftest import TABLE_KINDS

from lutserve import Policy

SCRIPT = r"""
import json, statistics, sys, time
from lutserve import Policy
p = Policy.open(sys.argv[1], warm=sys.argv[2] == "1")
def timed(fn):
    t = time.perf_counter(); fn(); return time.perf_counter() - t
timed(lambda: None)  # the timer's own first call
calls = {"live": lambda: p.query(0.9, 3.0), "table": lambda: p.query(-0.26, 1.0),
         "batch": lambda: p.query_batch([[-0.26, 1.0], [0.9, 3.0]])}
out = {}
for name, fn in calls.items():
    first = timed(fn)
    out[name] = [first, statistics.median(timed(fn) for _ in range(200))]
print(json.dumps(out))
"""


def _run(table, warm: bool, env) -> dict:
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(table), "1" if warm else "0"],
                       capture_output=True, text=True, env=env, timeout=300, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_the_first_queries_after_open_do_not_load_kernels(paper_small_table, env):
    cold = _run(paper_small_table, False, env)
    # without warming, numba loads the live solver on the first live query
    assert cold["live"][0] > 0.01 and cold["live"][0] > 100 * cold["live"][1], cold
    # warm: no first call loads a kernel. Measured here the first calls are
    # 1.4-2.5x (live), 3.3-4.4x (table, 6-9 us) and about 5x (a small batch,
    # 0.2 ms, within the batch path's own jitter) of the steady state; the
    # bound is what tells a loaded kernel (0.3 s) from one that was not: 1 ms.
    # The machine's timings jitter, so a fresh process gets three tries.
    for _ in range(3):
        got = _run(paper_small_table, True, env)
        slow = {k: v for k, v in got.items() if v[0] > max(3 * v[1], 1e-3)}
        if not slow:
            break
    assert not slow, got


def test_opting_out_of_the_warm_up(paper_small_table):
    from lutserve import Policy

    p = Policy.open(paper_small_table, warm=False)
    assert p.query(-0.26, 1.0).source in ("table", "live")
    with pytest.raises(TypeError):
        Policy.open(paper_small_table, warm=False, warmth=1)  # type: ignore[call-arg]
    for bad in ("no", 0, None):
        with pytest.raises(ValueError, match="warm must be True or False"):
            Policy.open(paper_small_table, warm=bad)


COMPILES = r"""
import json, sys
from numba.core import event
names = []
class Count(event.Listener):
    def on_start(self, e):
        pass
    def on_end(self, e):
        d = e.data.get("dispatcher")
        names.append(getattr(d, "py_func", d).__name__ if d is not None else "?")
event.register("numba:compile", Count())
import lutgen
from lutserve import Policy
if sys.argv[1] == "precompile":
    lutgen.precompile([sys.argv[2]], ["sequential"])
elif sys.argv[1] == "stages":
    w = next(w for w in lutgen.WALKERS if w.name == sys.argv[2])
    w.compile_sequential_stage(1)
    w.compile_sequential_stage(2)
elif sys.argv[1] == "precompile-policy":
    import lutserve
    lutserve.precompile([sys.argv[2]], ["sequential"])
else:
    Policy.open(sys.argv[1])
print(json.dumps(names))
"""


def _compiles(args: list[str], env) -> tuple[list[str], str]:
    r = subprocess.run([sys.executable, "-c", COMPILES, *args], capture_output=True,
                       text=True, env=env, timeout=600, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1]), r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("table, kind", [("paper_small_table", "2d"), ("table_3d", "3d")])
def test_the_sequential_stages_compile_as_the_solvers_call_them(table, kind, request, env,
                                                                tmp_path):
    """A cold open sends stage 1 of the live sequential solver to the other
    process and compiles stage 2 first: each stage compiled alone must be
    the signature the solvers then load, or the split would only add work."""
    env = {**env, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    stages, _ = _compiles(["stages", kind], env)
    assert {"search_T1_stage2_fast", "stage1_T0_3d" if kind == "3d" else "stage1_T0"} <= \
        set(stages)
    opened, _ = _compiles([str(request.getfixturevalue(table))], env)
    assert any(n.startswith("solve_sequential") for n in opened)
    assert not {"search_T1_stage2_fast", "stage1_T0", "stage1_T0_3d"} & set(opened), opened


def test_a_sequential_stage_is_1_or_2():
    import lutgen

    for bad in (0, 3, "1"):
        with pytest.raises(ValueError, match="stage must be 1 or 2"):
            lutgen.PLANAR.compile_sequential_stage(bad)


@pytest.mark.slow
@pytest.mark.parametrize("table", TABLE_KINDS)
def test_a_cold_open_compiles_each_kernel_once(table, request, env, tmp_path):
    """With an empty numba cache, the first open says it compiles (the table's
    kernels in a second process, over a stand-in of the table's structure,
    while this one compiles the live solver's); the cache it leaves serves a
    second open, which compiles nothing: the two processes compiled exactly
    the signatures a policy calls, for every kind."""
    env = {**env, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    path = str(request.getfixturevalue(table))
    first, err = _compiles([path], env)
    assert "compiling the policy's kernels" in err
    assert any(n.startswith("solve_sequential") for n in first)
    # the table's kernels came from the other process's cache entries
    assert not any(n.startswith(("interp_point", "interp_batch")) for n in first), first
    second, err = _compiles([path], env)
    assert second == [] and "compiling" not in err


@pytest.mark.slow
def test_precompiled_kernels_leave_an_open_nothing_to_compile(paper_small_table, env,
                                                              tmp_path):
    """lutgen.precompile compiles the live solver as Policy calls it (an open
    then compiles the interpolation kernels only); lutserve.precompile, which
    scripts/run calls while the rest installs, the table's kernels too,
    through a stand-in table of the kind (an open then compiles nothing)."""
    env = {**env, "NUMBA_CACHE_DIR": str(tmp_path / "solvers")}
    pre, _ = _compiles(["precompile", "2d"], env)
    assert "solve_sequential_kernel" in pre
    opened, _ = _compiles([str(paper_small_table)], env)
    assert opened and not any(n.startswith("solve_") for n in opened), opened
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "policy")
    pre, _ = _compiles(["precompile-policy", "2d"], env)
    assert "solve_sequential_kernel" in pre and "interp_batch2" in pre
    opened, err = _compiles([str(paper_small_table)], env)
    assert opened == [] and "compiling" not in err


def test_precompile_refuses_unknown_kinds_and_approaches():
    import lutgen

    with pytest.raises(ValueError, match="unknown walker kind '4d'"):
        lutgen.precompile(["2d", "4d"])
    with pytest.raises(ValueError, match="approach must be"):
        lutgen.precompile(["2d"], ["greedy"])
    with pytest.raises(ValueError, match="approach must be"):
        lutgen.PLANAR.compile_solvers(("holistic", "greedy"))
    import lutserve

    with pytest.raises(ValueError, match="unknown walker kind"):
        lutserve.precompile(["planar"])
    with pytest.raises(ValueError, match="approach must be"):
        lutserve.precompile(["2d"], ["none"])


def test_a_stand_in_has_the_kernels_argument_types_of_its_table(any_table):
    """The stand-in a cold open's second process compiles over (3 nodes per
    axis) passes every kernel of the policy arguments of the same numba types
    as the stored table does: the same compiled code serves both."""
    import numba

    from lutserve.policy._policy import _Structure

    real = Policy.open(any_table, live=None, warm=False)
    shape = _Structure.of(real.table)
    assert shape.axis_names == real.table.axis_names
    stand = Policy(shape.stand_in(), live=None, warm=False)

    def types(pol):
        grids = {"grid": pol._grid, "face": pol._face, "touchdown": pol._td}
        got = {k: None if g is None else tuple(numba.typeof(a) for a in (
            g.fmeta, g.imeta, g.values, g.flags)) for k, g in grids.items()}
        got["beta"] = numba.typeof(pol._beta) if pol._td is not None else None
        return got

    assert types(stand) == types(real)
    assert (stand._face is None) == (real._face is None) and \
        (stand._td is None) == (real._td is None)
