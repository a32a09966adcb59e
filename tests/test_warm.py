"""Ready means warm: Policy.open calls every kernel it may use, so that the
first query in a fresh process does not wait for numba to load one (issue 15)."""

import json
import subprocess
import sys

import pytest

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
