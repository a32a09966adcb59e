"""`lutserve serve` as a user starts it: a real process on loopback."""

import subprocess
import sys

import httpx
import pytest
from _cli import error_lines
from _server import free_port, wait_ready
from conftest import shifted_state

from lutserve import Policy
from lutserve.cli import main

# slow: deselected by `bash scripts/check --fast`
pytestmark = pytest.mark.slow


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
    from lutserve.cli import build_parser
    from lutserve.policy._policy import TIME_SHIFT_CHOICES

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in ("serve", "evaluate"):
        opt = next(a for a in sub.choices[name]._actions if a.dest == "time_shift")
        assert list(opt.choices) == list(TIME_SHIFT_CHOICES)


def _serve_exits(table, env, *extra):
    r = subprocess.run([sys.executable, "-m", "lutserve.cli", "serve", str(table), *extra],
                       env=env, capture_output=True, text=True, timeout=120)
    return r.returncode, r.stdout, r.stderr


def test_a_port_in_use_is_one_line_and_exit_1(paper_small_table, env):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        code, out, err = _serve_exits(paper_small_table, env, "--port", str(port))
    assert code == 1, (out, err)
    assert "serving" not in out  # it never said it serves
    lines = error_lines(err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert f"cannot serve on 127.0.0.1:{port}" in lines[0] and "another --port" in lines[0]


@pytest.mark.parametrize("host, words", [("192.0.2.1", "give an address of this machine"),
                                         ("no-such-host.invalid", "give an address")])
def test_an_address_it_cannot_bind_is_one_line_and_exit_1(paper_small_table, env, host,
                                                          words):
    # 192.0.2.1 (TEST-NET-1) is no address of this machine: bind fails, nothing is sent
    code, out, err = _serve_exits(paper_small_table, env, "--host", host, "--insecure",
                                  "--port", str(free_port()))
    assert code == 1 and "serving" not in out, (out, err)
    assert len(error_lines(err)) == 1 and words in err, err


def test_port_0_serves_on_the_port_it_was_given(paper_small_table, env):
    proc = subprocess.Popen([sys.executable, "-m", "lutserve.cli", "serve",
                             str(paper_small_table), "--port", "0"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        port = int(line.split("http://127.0.0.1:")[1].split()[0])
        assert port > 0
        wait_ready(f"http://127.0.0.1:{port}", proc)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
