"""The exported C library (`lutgen export`) against Policy.query and the
numba sequential kernel, side by side in one run.

Run: python benchmarks/bench_export.py [TABLE ...] [--n N] [--worst M]

For each table (default: tables/paper.zarr and, when built,
tables/walk3d.zarr): exports it, builds benchmarks/c/bench_export.c with the
library (``cc -std=c99 -O2 -ffp-contract=off``) and times ``st_query`` in a
C loop on

- the table path: ``--n`` states the policy answers from the table, in
  random order (every query a cache miss on a large table) and 100 of them
  cycled (hot: a control loop stays in a few cells from tick to tick), the
  hot loop again with the library built ``-DST_PORTABLE`` (plain C for the
  3-D cell sums, what compilers other than GCC and Clang get);
- the live path: ``--n / 10`` states it solves live (sequential), beside
  the numba sequential kernel on the same states called from a compiled
  loop (no Python per state);
- the friction cone (``st_query_mu``): the table-path states at mu = 1
  (each answer checked against the cone), and ``--n / 10`` states it
  solves live inside the cone of mu = 0.2, beside the numba kernel of the
  cone's sequential solve;
- a walk (3-D tables): the 8,000 queries of a 1 kHz control loop over an
  8 s walk with the forward push of the paper (simulated with the policy,
  each tick's state, t_elapsed and stance, in order), replayed; and those
  of its states the table answers without t_elapsed, in order (the table
  path with the cells a control loop keeps in cache);
- the rules: ``--n / 5`` mixed queries (tests/test_export.py's, with a
  friction each) answered in C and by ``Policy``, row by row;
- the worst case: ``--worst`` states uniform over the domain and 10% around
  it, with t_elapsed ~ U(0, T_min) (the table and live paths mixed), each
  query timed alone; and each query's own cost, the best of it and four
  more runs of it in a row (a preemption by the OS lands in one of them).

``Policy.query`` is timed on the same table-path states. Scored against
independent references: the C table answers against scipy's
RegularGridInterpolator on the same arrays, the C live answers against the
numba kernel's plans.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import describe
from scipy.interpolate import RegularGridInterpolator

from lutgen import export_table
from lutgen.solvers._kernels import (
    solve_sequential_3d_batch_kernel,
    solve_sequential_batch_kernel,
    solve_sequential_cone_batch_kernel,
)
from lutgen.solvers._lip import CONE
from lutserve import Policy

ROOT = Path(__file__).resolve().parents[1]
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off"]


def _out(states: np.ndarray, prm: np.ndarray) -> np.ndarray:
    """The output block of :func:`_numba` for ``states`` and ``prm``: 4 or 5
    columns, and the cone's excess and reason where its radius is finite
    (the kernels write what they are given room for: numba checks no
    bounds)."""
    cols = 4 if states.shape[1] == 2 else 5
    return np.empty((states.shape[0], cols + 2 * bool(np.isfinite(prm[CONE]))))


def _numba(states: np.ndarray, lo0: float, prm: np.ndarray, out: np.ndarray) -> None:
    """The numba sequential solves of the rows of ``states`` in one compiled
    loop: the batch kernel Policy runs for live rows (its stage-2 grid
    computed once per batch, as the C library does at st_open); inside the
    cone of ``prm``'s radius where it is finite. ``out``: :func:`_out`'s."""
    n = states.shape[0]
    assert out.shape == _out(states, prm).shape, "the kernel would write past out"
    prms = np.ascontiguousarray(prm[None, :])
    if np.isfinite(prm[CONE]):
        solve_sequential_cone_batch_kernel(states, np.full(n, lo0), prms, out)
    elif states.shape[1] == 2:
        solve_sequential_batch_kernel(states, np.full(n, lo0), prms, out)
    else:
        solve_sequential_3d_batch_kernel(states, np.full(n, lo0), prms, out)


def _uniform(pol: Policy, n: int, rng: np.random.Generator, margin: float) -> np.ndarray:
    dom = list(pol.domain.values())[:pol.state_dims]
    lo = np.array([a for a, _ in dom])
    span = np.array([b for _, b in dom]) - lo
    return lo - margin * span + rng.random((n, pol.state_dims)) * (1 + 2 * margin) * span


def _rows(states: np.ndarray, te: float | np.ndarray = -1.0,
          stance: float | np.ndarray = 0.0, mu: float = np.nan) -> np.ndarray:
    n = states.shape[0]
    return np.column_stack([states, np.broadcast_to(te, (n,)), np.full(n, np.nan),
                            np.broadcast_to(stance, (n,)), np.full(n, mu)])


def _walk_queries(pol: Policy) -> np.ndarray:
    """The queries of a 1 kHz control loop over an 8 s 3-D walk with the
    paper's forward push (2.5 m/s^2 at 3.3 s for 0.3 s), the policy in the
    loop: rows of (x, xdot, y, ydot, t_elapsed, stance 0/1), in order."""
    from lutserve.sim._simulate3d import Push3D, make_controller_3d, simulate_3d

    ctl = make_controller_3d("policy", pol.params, pol)  # type: ignore[arg-type]
    rows: list[tuple[float, ...]] = []

    def recording(x: float, v: float, y: float, w: float, te: float, stance: str,
                  v_d: float | None) -> tuple[float, float, float, float, str, str]:
        rows.append((x, v, y, w, te, 1.0 if stance == "left" else 0.0))
        return ctl(x, v, y, w, te, stance, v_d)

    simulate_3d(pol.params, recording, push=Push3D(3.3, 0.3, 2.5, 0.0),  # type: ignore[arg-type]
                tick=1e-3)
    return np.array(rows)


class CBench:
    def __init__(self, folder: Path, build: Path, *extra: str) -> None:
        self.exe = build / ("bench_export" + "".join(extra).replace("-", "_"))
        cc = shutil.which("cc") or "cc"
        subprocess.run([cc, *CFLAGS, *extra, f"-I{folder}",
                        str(ROOT / "benchmarks/c/bench_export.c"), str(folder / "steptiming.c"),
                        "-o", str(self.exe), "-lm"], check=True)
        self.table = folder / "table.bin"
        self.build = build

    def run(self, rows: np.ndarray, repeats: int, runs: int = 3) -> tuple[dict[str, float],
                                                                         np.ndarray]:
        """The best of ``runs`` runs (each ``repeats`` passes), and the plans of the last."""
        src, dst = self.build / "states.bin", self.build / "plans.bin"
        src.write_bytes(np.ascontiguousarray(rows, dtype=np.float64).tobytes())
        results = []
        for _ in range(runs):
            out = subprocess.run([str(self.exe), str(self.table), str(src), str(repeats),
                                  str(dst)], check=True, capture_output=True, text=True).stdout
            words = out.split()
            results.append({words[i]: float(words[i + 1]) for i in range(0, len(words) - 1, 2)})
        # the fastest run's figures, and the largest single query of any run
        best = min(results, key=lambda r: r["mean_ns"])
        best["max_ns"] = max(r["max_ns"] for r in results)
        best["own_max_ns"] = max(r["own_max_ns"] for r in results)
        return best, np.frombuffer(dst.read_bytes()).reshape(-1, 6)


def bench(path: str, n: int, worst: int, rng: np.random.Generator) -> None:
    pol = Policy.open(path)
    dims = pol.state_dims
    own_mu = pol.params.mu
    cone = (f"; a cone of its own, mu = {own_mu:g} for a query without one: each table "
            "answer checked against it, each live solve inside it"
            if np.isfinite(own_mu) else "")
    print(f"\n== {path}: {dims // 2 + 1}-D, axes {', '.join(pol.table.axis_names)}{cone}")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        export_table(path, Path(tmp) / "export")
        print(f"export {time.perf_counter() - t0:.1f} s, table.bin "
              f"{(Path(tmp) / 'export/table.bin').stat().st_size / 1e6:.1f} MB")
        cb = CBench(Path(tmp) / "export", Path(tmp))

        # the table path: states the policy interpolates (no t_elapsed, own v_d)
        cand = _uniform(pol, 4 * n, rng, 0.0)
        ans = pol.query_batch(cand)
        table_states = cand[ans.source_code == 0][:n]
        c_tab, plans = cb.run(_rows(table_states), repeats=20)
        assert np.all(plans[:, 4] == 0), "a table-path state went live in C"
        # a control loop queries nearby states tick after tick: its cells stay in cache
        hot_rows = _rows(np.tile(table_states[:100], (1000, 1)))
        c_hot, _ = cb.run(hot_rows, repeats=20)
        # what a compiler without GCC's vector extension gets (3-D cells)
        c_plain, _ = CBench(Path(tmp) / "export", Path(tmp), "-DST_PORTABLE").run(hot_rows, 20)
        axes = pol.table.axes
        # the query's own commands (and mu, on a table with a cone), t_elapsed none
        fixed = [pol.params.T_min if a == "t_elapsed" else getattr(pol.params, a)
                 for a in pol.table.axis_names[dims:]]
        rgi = RegularGridInterpolator(tuple(axes), pol.table.values)
        q = np.hstack([table_states, np.broadcast_to(fixed, (len(table_states), len(fixed)))])
        err = float(np.max(np.abs(rgi(q)[:, :pol.table.values.shape[-1]]
                                  - plans[:, :pol.table.values.shape[-1]])))

        m = min(20_000, len(table_states))
        best_py = np.inf
        query = pol.query
        for _ in range(3):
            t0 = time.perf_counter()
            if dims == 2:
                for x, v in table_states[:m].tolist():
                    query(x, v)
            else:
                for x, v, y, w in table_states[:m].tolist():
                    query(x, v, y=y, ydot=w)
            best_py = min(best_py, (time.perf_counter() - t0) / m)
        py_ns = best_py * 1e9
        print(f"st_open (read, checksum, validate): {c_tab['open_ms']:.0f} ms")
        print(f"table path ({len(table_states)} random states; hot: 100 of them cycled):")
        print(f"  C st_query, hot   {c_hot['mean_ns']:8.1f} ns/query  (goal <= 50 ns)")
        print(f"  the same, plain C {c_plain['mean_ns']:8.1f} ns/query  (-DST_PORTABLE: no "
              "vector extension)")
        print(f"  C st_query, random{c_tab['mean_ns']:8.1f} ns/query  (cache misses over "
              f"{cb.table.stat().st_size / 1e6:.0f} MB)")
        print(f"  Policy.query      {py_ns:8.1f} ns/query  -> C is {py_ns / c_hot['mean_ns']:.0f}x"
              f" (hot) / {py_ns / c_tab['mean_ns']:.0f}x (random) faster (goal >= 30x)")
        print(f"  C vs scipy RGI on the same arrays: largest difference {err:.2e}")

        # the live path: states the policy solves live
        cand = _uniform(pol, 8 * max(n // 10, 1), rng, 0.1)
        ans = pol.query_batch(cand)
        live_states = np.ascontiguousarray(cand[ans.source_code == 1][:max(n // 10, 1)])
        c_live, plans = cb.run(_rows(live_states), repeats=3)
        assert np.all(plans[:, 4] == 1)
        prm = pol.params.as_array()
        out = _out(live_states, prm)
        _numba(live_states[:2], 0.0, prm, out[:2])  # compile / load
        best_nb = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            _numba(live_states, 0.0, prm, out)
            best_nb = min(best_nb, (time.perf_counter() - t0) / len(live_states))
        nb_ns = best_nb * 1e9
        cols = [0, 1, 2] + ([3] if dims == 4 else [])
        lerr = float(np.max(np.abs(out[:, cols] - plans[:, cols])))
        print(f"live path, {len(live_states)} states (sequential solve):")
        print(f"  C st_query        {c_live['mean_ns'] / 1e3:8.2f} us/query")
        print(f"  numba kernel      {nb_ns / 1e3:8.2f} us/solve  -> C/numba = "
              f"{c_live['mean_ns'] / nb_ns:.2f} (goal <= 1.5)")
        print(f"  C vs numba plans: largest difference {lerr:.2e}")

        # the friction cone (st_query_mu): the table path's check, and the
        # live solves inside the cone of a slippery floor
        c_mu1, plans = cb.run(_rows(table_states, mu=1.0), repeats=20)
        inside = float(np.mean(plans[:, 4] == 0))
        mu = 0.2
        ans = pol.query_batch(cand, commands={"mu": mu})
        cone_states = np.ascontiguousarray(cand[ans.source_code == 1][:max(n // 10, 1)])
        c_cone, plans = cb.run(_rows(cone_states, mu=mu), repeats=3)
        assert np.all(plans[:, 4] == 1)
        prm_c = pol.params.replace(mu=mu).as_array()
        out = _out(cone_states, prm_c)
        _numba(cone_states[:2], 0.0, prm_c, out[:2])
        best_nb = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            _numba(cone_states, 0.0, prm_c, out)
            best_nb = min(best_nb, (time.perf_counter() - t0) / len(cone_states))
        cerr = float(np.max(np.abs(out[:, cols] - plans[:, cols])))
        print("friction cone (st_query_mu):")
        print(f"  the table path at mu = 1 {c_mu1['mean_ns']:8.1f} ns/query, random order "
              f"({100 * inside:.0f}% from the table; the check of each answer against the cone)")
        print(f"  live inside the cone of mu = {mu}, {len(cone_states)} states: C "
              f"{c_cone['mean_ns'] / 1e3:.2f} us/query, numba kernel {best_nb * 1e6:.2f} us/solve"
              f" -> C/numba = {c_cone['mean_ns'] / (best_nb * 1e9):.2f}; largest difference "
              f"{cerr:.2e}")

        if dims == 4:
            walk = _walk_queries(pol)
            c_walk, wplans = cb.run(_rows(walk[:, :4], walk[:, 4], walk[:, 5]), repeats=20)
            # the walk's states the table answers without t_elapsed, in order
            side = np.where(walk[:, 5] == 1.0, "left", "right")
            tab = pol.query_batch(walk[:, :4], stance=side).source_code == 0
            c_wtab, _ = cb.run(_rows(walk[tab, :4], -1.0, walk[tab, 5]), repeats=20)
            print(f"a walk: {len(walk)} queries of a 1 kHz loop over 8 s with the paper's "
                  f"forward push ({100 * np.mean(wplans[:, 4] == 1):.1f}% live):")
            print(f"  C st_query, the walk's queries  {c_walk['mean_ns']:8.1f} ns/query mean, "
                  f"median {c_walk['median_ns']:.1f} ns (t_elapsed and stance: time shift, "
                  "answers at the bound, live solves)")
            print(f"  C st_query, its {int(tab.sum())} states the table answers without t_elapsed, "
                  f"in order {c_wtab['mean_ns']:8.1f} ns/query (the table path with the cells "
                  "a control loop keeps in cache; goal <= 50 ns)")

        _against_policy(pol, cb, max(n // 5, 1))

        # the worst case over a mixed stream
        mixed = _uniform(pol, worst, rng, 0.1)
        te = rng.uniform(0.0, pol.params.T_min, worst)
        c_mix, plans = cb.run(_rows(mixed, te), repeats=1, runs=1)
        live_share = float(np.mean(plans[:, 4] == 1))
        print(f"worst case over {worst} queries (uniform +-10%, t_elapsed ~ U(0, T_min), "
              f"{100 * live_share:.1f}% live):")
        print(f"  mean {c_mix['mean_ns'] / 1e3:.2f} us, median {c_mix['median_ns'] / 1e3:.2f} "
              f"us, p99 {c_mix['p99_ns'] / 1e3:.2f} us, p99.9 {c_mix['p999_ns'] / 1e3:.2f} us, max "
              f"{c_mix['max_ns'] / 1e3:.1f} us (each timed alone; the clock costs "
              f"{c_mix['clock_ns']:.0f} ns; the largest includes the OS preempting the "
              "process; the 1 kHz loop's budget is 1000 us)")
        print(f"  each query's own cost (the best of 5 runs of it in a row): p99.9 "
              f"{c_mix['own_p999_ns'] / 1e3:.2f} us, largest {c_mix['own_max_ns'] / 1e3:.1f} us")


def _against_policy(pol: Policy, cb: CBench, n: int) -> None:
    """The C answers of ``n`` mixed queries against ``Policy``'s, row by row:
    tests/test_export.py's queries (in and 10% around the domain; with and
    without t_elapsed and v_d; stances mixed), each with a friction: on a
    table with a cone, on its mu axis, its own, off it or none; else 0.2,
    0.5, 1 or none."""
    sys.path.insert(0, str(ROOT / "tests"))
    from test_export import _policy_answers, _queries, _table_mus

    states, stance, groups = _queries(pol, n, 5)
    if np.isfinite(pol.params.mu):
        mu = _table_mus(pol, n, 6)
    else:
        mu = np.random.default_rng(6).choice([0.2, 0.5, 1.0, np.nan], n)
    ref, te, vd = _policy_answers(pol, states, stance, groups, mu)
    rows = np.column_stack([states, te, vd, stance.astype(np.float64), mu])
    _, plans = cb.run(rows, repeats=1, runs=1)
    same = bool(np.array_equal(plans[:, 4], ref["source"])
                and np.array_equal(plans[:, 5], ref["reason"]))
    table = ref["source"] == 0
    fields = ("T_s0", "T_s1", "p_x", "p_y")
    bits = all(np.array_equal(plans[table, i], ref[f][table]) for i, f in enumerate(fields))
    live = max((float(np.max(np.abs(plans[~table, i] - ref[f][~table]))) for i, f in
                enumerate(fields)), default=0.0)
    print(f"against Policy, {n} mixed queries (mu, t_elapsed, v_d; {100 * np.mean(table):.0f}% "
          f"from the table): sources and reasons {'equal' if same else 'DIFFER'}; table "
          f"answers {'the same bits' if bits else 'DIFFER'}; live, largest difference "
          f"{live:.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tables", nargs="*", help="tables to export (default: tables/paper.zarr "
                    "and tables/walk3d.zarr where built)")
    ap.add_argument("--n", type=int, default=100_000, help="table-path states (default 100k)")
    ap.add_argument("--worst", type=int, default=1_000_000,
                    help="queries of the worst-case pass (default 1M)")
    args = ap.parse_args()
    tables = args.tables or [str(p) for p in (ROOT / "tables/paper.zarr",
                                              ROOT / "tables/walk3d.zarr") if p.exists()]
    if not tables:
        sys.exit("no table: build one with 'lutgen generate tables/paper.toml --out "
                 "tables/paper.zarr'")
    print(describe())
    cc = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout
    print(f"C compiler: {cc.splitlines()[0]}; flags {' '.join(CFLAGS)}")
    rng = np.random.default_rng(0)
    for t in tables:
        bench(t, args.n, args.worst, rng)


if __name__ == "__main__":
    main()
