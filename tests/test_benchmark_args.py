"""The benchmarks' command lines: a bad count is argparse's one-line error,
exit 2, before anything is compiled or timed; a missing table one line too."""

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.parametrize("script, args, words", [
    ("bench_holistic.py", ["--states", "0"], "--states must be >= 1"),
    ("bench_cone.py", ["--states", "0"], "--states >= 1"),
    ("bench_cone.py", ["--robots", "-1"], "--robots must be >= 0"),
    ("bench_cone.py", ["--robots", "few"], "invalid int value"),
    ("bench_cone.py", ["--table", "none.zarr"], "--table none.zarr: no such table"),
    ("cone_map.py", ["--num", "5"], "--num must be in [11, 1001]"),
    ("cone_map.py", ["--out", "map.pdf"], "--out writes a PNG"),
    ("cone_map.py", ["--out", "nowhere/map.png"], "no such folder"),
    ("bench_holistic.py", ["--scored", "-1"], "--scored >= 0"),
    ("bench_holistic.py", ["--states", "many"], "invalid int value"),
    ("validate_stage2.py", ["--robots", "0"], "--robots and --states must be >= 1"),
    ("validate_stage2.py", ["--states", "-5"], "--robots and --states must be >= 1"),
    ("validate_stage2.py", ["--seed", "1.5"], "invalid int value"),
    ("first_run.py", ["--runs", "0"], "--runs must be >= 1"),
    ("bench_solvers.py", ["--states", "0"], "--states must be at least 1"),
    ("bench_solvers.py", ["--scored", "-3"], "--scored must be at least 1"),
    ("bench_solvers.py", ["--kind", "4d"], "invalid choice: '4d'"),
    ("bench_policy.py", ["--batch", "0"], "--batch must be at least 1"),
    ("bench_policy.py", ["--scored", "0"], "--scored must be at least 1"),
    ("robot_push.py", ["--seeds", "0"], "--seeds: must be an integer in [1, 20]"),
    ("robot_push.py", ["--seeds", "two"], "--seeds: must be an integer in [1, 20]"),
    ("robot_push.py", ["--workers", "0"], "--workers must be at least 1"),
    ("robot_push.py", ["--first-seed", "-1"], "--first-seed must be >= 0"),
    ("robot_push.py", ["--push-model", "0"], "--push-model must be in (0, 1] s"),
    ("robot_push.py", ["--push-model", "inf"], "--push-model must be in (0, 1] s"),
    ("robot_push.py", ["--push-model", "later"], "invalid float value"),
    ("robot_walk.py", ["--seeds", "0"], "--seeds must be at least 1"),
    ("robot_walk.py", ["--seconds", "nan"], "--seconds must be in (0, 600]"),
    ("robot_random_push.py", ["--pushes", "0"], "--pushes must be at least 1"),
    ("robot_random_push.py", ["--workers", "0"], "--workers must be at least 1"),
    ("robot_random_push.py", ["--dv", "0.8,0.2"], "needs 0 < LO <= HI <= 5 m/s"),
    ("robot_random_push.py", ["--dv", "nan,1"], "needs 0 < LO <= HI <= 5 m/s"),
    ("robot_random_push.py", ["--dv", "fast"], "takes LO,HI [m/s]"),
    ("robot_random_push.py", ["--floor-friction", "0"], "--floor-friction must be > 0"),
    ("robot_random_push.py", ["--floor-friction", "inf"], "--floor-friction must be > 0"),
    ("robot_random_push.py", ["--floor-friction", "nan"], "--floor-friction must be > 0"),
    ("robot_random_push.py", ["--floor-friction", "ice"], "invalid float value"),
    ("robot_random_push.py", ["--push-model", "0"], "--push-model must be in (0, 1] s"),
    ("robot_random_push.py", ["--push-model", "nan"], "--push-model must be in (0, 1] s"),
    ("robot_random_push.py", ["--push-model", "2"], "--push-model must be in (0, 1] s"),
    ("push_estimate.py", ["--pushes", "0"], "--pushes must be at least 1"),
    ("push_estimate.py", ["--walks", "-1"], "--walks must be at least 0"),
    ("push_estimate.py", ["--prior", "0"], "--prior must be in (0, 1] s"),
    ("push_estimate.py", ["--prior", "soon"], "invalid float value"),
    ("robot_steer.py", ["--seeds", "0"], "--seeds must be at least 1"),
    ("robot_steer.py", ["--pushes", "0"], "--pushes must be at least 1"),
    ("robot_steer.py", ["--part", "walk"], "takes a comma list of tracking, random, pushes"),
    ("robot_steer.py", ["--dv", "0,1"], "needs 0 < LO <= HI <= 5 m/s"),
    ("robot_steer.py", ["--accel", "0"], "--accel must be a finite number > 0"),
    ("robot_steer.py", ["--accel", "nan"], "--accel must be a finite number > 0"),
    ("steer_accuracy.py", ["--accel", "-1"], "--accel must be a finite number > 0"),
    ("steer_accuracy.py", ["--walks", "0"], "--walks must be at least 1"),
    ("robot_ice.py", ["--mu", "0.1,0"], "--mu takes a comma list of frictions > 0"),
    ("robot_ice.py", ["--mu", "ice"], "--mu takes a comma list of frictions > 0"),
    ("robot_ice.py", ["--patch", "3,1,0.1"], "X0 must be below X1"),
    ("robot_ice.py", ["--seeds", "0"], "--seeds must be at least 1"),
    ("robot_ice.py", ["--seconds", "0"], "--seconds must be in [1, 600]"),
    ("robot_ice.py", ["--workers", "0"], "--workers must be at least 1"),
    ("robot_ice.py", ["--controllers", "policy,greedy"], "--controllers takes a comma list"),
    ("steer_accuracy.py", ["--samples", "0"], "--samples must be at least 1"),
    ("steer_accuracy.py", ["--first-seed", "-2"], "--first-seed must be >= 0"),
    ("load_abuse.py", ["--stalled", "0"], "--stalled must be at least 1"),
    ("load_abuse.py", ["--flood-clients", "300"], "--flood-clients must be at most 250"),
    ("load_abuse.py", ["--duration", "-1"], "--duration must be at least 1"),
    ("load_abuse.py", ["--request-timeout", "nan"], "--request-timeout must be in (0, 3600]"),
    ("load_abuse.py", ["--connections", "x"], "invalid int value"),
])
def test_bad_counts_are_refused(script, args, words, env):
    r = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 2, r.stderr
    assert words in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("script, flag", [("bench_policy.py", None), ("web_page.py", None),
                                          ("robot_walk.py", "--table"), ("load_abuse.py", None),
                                          ("robot_random_push.py", "--table"),
                                          ("push_estimate.py", "--table"),
                                          ("robot_steer.py", "--table"),
                                          ("steer_accuracy.py", "--table")])
def test_a_missing_table_is_one_line(script, flag, env, tmp_path):
    missing = str(tmp_path / "none.zarr")
    r = subprocess.run([sys.executable, str(BENCH / script), *([flag] if flag else []), missing],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "no such table" in lines[0], r.stderr
