"""`lutserve serve` as a user starts it: a real process on loopback."""

import subprocess
import sys

import httpx
import pytest
from _server import free_port, wait_ready

from lutserve import Policy
from lutserve.cli import main


@pytest.mark.parametrize("workers", [1, 2])
def test_serve_answers_like_the_policy(paper_small_table, env, workers):
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "lutserve.cli", "serve",
                             str(paper_small_table), "--port", str(port), "--workers",
                             str(workers), "--live", "holistic"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_ready(url, proc)
        assert httpx.get(f"{url}/v1/table").json()["live"] == "holistic"
        got = httpx.post(f"{url}/v1/query", json={"x": 0.03, "xdot": -0.12}).json()
        q = Policy.open(paper_small_table, live="holistic").query(0.03, -0.12)
        assert (got["T_s0"], got["T_s1"], got["p"], got["source"]) == \
            (q.T_s0, q.T_s1, q.p, q.source)
    finally:
        proc.terminate()
        proc.wait(timeout=20)


@pytest.mark.parametrize("argv", [["--port", "70000"], ["--port", "http"], ["--workers", "0"],
                                  ["--live", "fast"], ["--host"]])
def test_serve_bad_options(paper_small_table, argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["serve", str(paper_small_table), *argv])
    assert exc.value.code == 2 and "error" in capsys.readouterr().err


def test_serve_refuses_a_missing_table_before_starting(tmp_path, capsys):
    assert main(["serve", str(tmp_path / "none.zarr")]) == 1
    assert "no such table" in capsys.readouterr().err
