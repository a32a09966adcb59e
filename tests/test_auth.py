"""Access control: a bearer token on /v1/* and /metrics, the open probes, and
the refusal to serve a non-loopback host without a token."""


import httpx
import pytest
from _server import serving, start_serve

from lutgen import InputError
from lutserve import Policy, create_app
from lutserve.cli import _is_loopback, main
from lutserve.server._app import read_token, token_from_env

TOKEN = "s3cret-token-0123456789abcdef"


@pytest.fixture(scope="module")
def policy(paper_small_table):
    return Policy.open(paper_small_table)


def test_token_guards_v1_and_leaves_probes_open(policy):
    with serving(create_app(policy=policy, token=TOKEN)) as url:
        q = {"x": 0.03, "xdot": -0.12}
        ok = {"Authorization": f"Bearer {TOKEN}"}
        for headers in ({}, {"Authorization": "Bearer wrong-token-0123456789"},
                        {"Authorization": TOKEN}, {"Authorization": f"Basic {TOKEN}"},
                        {"Authorization": f"Bearer {TOKEN}x"}, {"Authorization": "Bearer"}):
            r = httpx.post(f"{url}/v1/query", json=q, headers=headers)
            assert r.status_code == 401, headers
            assert r.headers["www-authenticate"].startswith("Bearer")
            assert TOKEN not in r.text and "Bearer <token>" in r.json()["detail"]
            assert httpx.get(f"{url}/v1/table", headers=headers).status_code == 401
            assert httpx.post(f"{url}/v1/query/batch", json={"states": [[0.0, 0.1]]},
                              headers=headers).status_code == 401
        r = httpx.post(f"{url}/v1/query", json=q, headers=ok)
        assert r.status_code == 200
        assert r.json()["T_s0"] == policy.query(0.03, -0.12).T_s0
        # the scheme is case-insensitive (RFC 7235)
        assert httpx.post(f"{url}/v1/query", json=q,
                          headers={"Authorization": f"bearer {TOKEN}"}).status_code == 200
        assert httpx.get(f"{url}/v1/table", headers=ok).status_code == 200
        assert httpx.get(f"{url}/healthz").status_code == 200
        assert httpx.get(f"{url}/readyz").status_code == 200
        # a body larger than the limit is refused for the missing token, unread
        big = b"0" * (10 * 1024 * 1024)
        r = httpx.post(f"{url}/v1/query/batch", content=big,
                       headers={"content-type": "application/json"})
        assert r.status_code == 401


def test_no_token_means_open(policy):
    with serving(create_app(policy=policy)) as url:
        assert httpx.post(f"{url}/v1/query", json={"x": 0.0, "xdot": 0.1}).status_code == 200


@pytest.mark.parametrize("bad", ["", "short", "has space in it 0123456789", "tab\there0123456789",
                                 12345678901234567890])
def test_bad_tokens_are_refused(policy, bad):
    with pytest.raises(InputError, match="at least 16 printable"):
        create_app(policy=policy, token=bad)  # type: ignore[arg-type]


def test_token_file_and_environment(tmp_path, monkeypatch):
    f = tmp_path / "token"
    f.write_text(f"  {TOKEN}\n")
    assert read_token(f) == TOKEN
    with pytest.raises(InputError, match="cannot read the token file") as exc:
        read_token(tmp_path / "none")
    f.write_text("short\n")
    with pytest.raises(InputError, match="token file") as exc:
        read_token(f)
    assert "short" not in str(exc.value)  # never echoed
    monkeypatch.delenv("LUTSERVE_TOKEN_FILE", raising=False)
    monkeypatch.delenv("LUTSERVE_TOKEN", raising=False)
    assert token_from_env() is None
    monkeypatch.setenv("LUTSERVE_TOKEN", TOKEN)
    assert token_from_env() == TOKEN
    monkeypatch.setenv("LUTSERVE_TOKEN", "tiny")
    with pytest.raises(InputError, match="LUTSERVE_TOKEN"):
        token_from_env()


@pytest.mark.parametrize("host, loop", [("127.0.0.1", True), ("127.0.0.2", True),
                                        ("::1", True), ("localhost", True),
                                        ("0.0.0.0", False), ("::", False),
                                        ("192.168.1.5", False), ("robot.local", False)])
def test_is_loopback(host, loop):
    assert _is_loopback(host) is loop


def test_non_loopback_without_token_is_refused(paper_small_table, tmp_path, capsys,
                                               monkeypatch):
    monkeypatch.delenv("LUTSERVE_TOKEN", raising=False)
    assert main(["serve", str(paper_small_table), "--host", "0.0.0.0"]) == 2
    err = capsys.readouterr().err
    assert "not a loopback address" in err and "--token-file" in err and "--insecure" in err
    assert main(["serve", str(paper_small_table), "--token-file", str(tmp_path / "none")]) == 2
    assert "cannot read the token file" in capsys.readouterr().err


@pytest.mark.parametrize("workers", [1, 2])
def test_served_with_token_file(paper_small_table, tmp_path, env, workers):
    f = tmp_path / "token"
    f.write_text(TOKEN + "\n")
    # a non-loopback bind is allowed with a token; queried over loopback
    proc, url = start_serve(paper_small_table, env, "--host", "0.0.0.0", "--workers",
                            str(workers), "--token-file", str(f), "--log-level", "info")
    try:
        q = {"x": 0.03, "xdot": -0.12}
        for _ in range(4):  # several connections: each worker checks
            with httpx.Client() as c:
                assert c.post(f"{url}/v1/query", json=q).status_code == 401
                assert c.post(f"{url}/v1/query", json=q,
                              headers={"Authorization": f"Bearer {TOKEN}"}).status_code == 200
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=30)
    assert TOKEN not in out.decode() + err.decode()  # never logged
    assert b"bearer token required" in out


def test_insecure_allows_non_loopback(paper_small_table, env):
    e = {k: v for k, v in env.items() if k != "LUTSERVE_TOKEN"}
    proc, url = start_serve(paper_small_table, e, "--host", "0.0.0.0", "--insecure")
    try:
        assert httpx.post(f"{url}/v1/query", json={"x": 0.0, "xdot": 0.1}).status_code == 200
    finally:
        proc.terminate()
        proc.wait(timeout=30)
