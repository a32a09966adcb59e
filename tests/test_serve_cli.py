"""`lutserve serve` as a user starts it: a real process on loopback."""

import subprocess
import sys

import httpx
import pytest
from _server import free_port, wait_ready
from conftest import shifted_state

from lutserve import Policy
from lutserve.cli import main


@pytest.mark.parametrize("workers,shift", [(1, "default"), (2, "on"), (1, "on")])
def test_serve_answers_like_the_policy(paper_small_table, env, workers, shift):
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "lutserve.cli", "serve",
                             str(paper_small_table), "--port", str(port), "--workers",
                             str(workers), "--live", "holistic", "--time-shift", shift], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_ready(url, proc)
        table = httpx.get(f"{url}/v1/table").json()
        assert table["live"] == "holistic" and table["time_shift"] is (shift == "on")
        pol = Policy.open(paper_small_table, live="holistic",
                          time_shift=True if shift == "on" else None)
        # with a t_elapsed the shift answers (xs, vs) from the table, without
        # the shift it is solved live
        xs, vs = shifted_state(paper_small_table)
        for x, xdot, te in ((0.03, -0.12, None), (xs, vs, 0.3)):
            got = httpx.post(f"{url}/v1/query", json={"x": x, "xdot": xdot,
                                                      "t_elapsed": te}).json()
            q = pol.query(x, xdot, te)
            assert (got["T_s0"], got["T_s1"], got["p"], got["source"]) == \
                (q.T_s0, q.T_s1, q.p, q.source)
        assert pol.query(xs, vs, 0.3).source == ("table" if shift == "on" else "live")
    finally:
        proc.terminate()
        proc.wait(timeout=20)


@pytest.mark.parametrize("argv", [["--port", "70000"], ["--port", "http"], ["--workers", "0"],
                                  ["--live", "fast"], ["--host"], ["--time-shift", "yes"],
                                  ["--time-shift"]])
def test_serve_bad_options(paper_small_table, argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["serve", str(paper_small_table), *argv])
    assert exc.value.code == 2 and "error" in capsys.readouterr().err


def test_serve_refuses_a_missing_table_before_starting(tmp_path, capsys):
    assert main(["serve", str(tmp_path / "none.zarr")]) == 1
    assert "no such table" in capsys.readouterr().err


def test_time_shift_words_are_the_policys():
    from lutserve._policy import TIME_SHIFT_CHOICES
    from lutserve.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in ("serve", "evaluate"):
        opt = next(a for a in sub.choices[name]._actions if a.dest == "time_shift")
        assert list(opt.choices) == list(TIME_SHIFT_CHOICES)
