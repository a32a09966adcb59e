"""/metrics (Prometheus text format), request ids and the JSON access log,
on real servers: counts match the requests sent, one worker and several."""

import json
import time

import httpx
import numpy as np
import pytest
from _server import serving, start_serve
from prometheus_client.parser import text_string_to_metric_families

from lutserve import Policy, create_app

TOKEN = "metrics-token-0123456789abcdef"


def _samples(text):
    """{(name, frozenset(labels)): value} of a Prometheus text page."""
    out = {}
    for fam in text_string_to_metric_families(text):
        for s in fam.samples:
            key = (s.name, frozenset((k, v) for k, v in s.labels.items() if k != "pid"))
            out[key] = out.get(key, 0.0) + s.value
    return out


def _get(samples, name, **labels):
    return samples.get((name, frozenset(labels.items())), 0.0)


def _states(policy, n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-2.2, 2.2, n)])


def test_counts_match_the_requests(paper_small_table):
    policy = Policy.open(paper_small_table)
    singles = _states(policy, 40, 1)
    batch = _states(policy, 500, 2)
    with serving(create_app(policy=policy, token=TOKEN)) as url:
        auth = {"Authorization": f"Bearer {TOKEN}"}
        with httpx.Client(headers=auth) as c:
            for x, v in singles.tolist():
                assert c.post(f"{url}/v1/query", json={"x": x, "xdot": v}).status_code == 200
            assert c.post(f"{url}/v1/query/batch",
                          json={"states": batch.tolist()}).status_code == 200
            for _ in range(3):
                assert c.post(f"{url}/v1/query", json={"x": "a"}).status_code == 422
        for _ in range(2):
            assert httpx.post(f"{url}/v1/query", json={"x": 0, "xdot": 0}).status_code == 401
        assert httpx.get(f"{url}/nowhere").status_code == 404
        assert httpx.get(f"{url}/metrics").status_code == 401  # behind the token
        r = httpx.get(f"{url}/metrics", headers=auth)
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
        m = _samples(r.text)
    req = "lutserve_requests_total"
    assert _get(m, req, method="POST", path="/v1/query", status="200") == 40
    assert _get(m, req, method="POST", path="/v1/query/batch", status="200") == 1
    assert _get(m, req, method="POST", path="/v1/query", status="422") == 3
    assert _get(m, req, method="POST", path="/v1/query", status="401") == 2
    assert _get(m, req, method="GET", path="other", status="404") == 1
    assert _get(m, "lutserve_request_duration_seconds_count", path="/v1/query") == 45
    # plans by source and reason, against the policy's own codes
    ref = np.concatenate([policy.query_batch(singles).reason_code,
                          policy.query_batch(batch).reason_code])
    from lutserve import REASON_CODES
    for code, reason in enumerate(REASON_CODES):
        source = "table" if code == 0 else "live"
        assert _get(m, "lutserve_plans_total", source=source, reason=reason) == \
            np.sum(ref == code), reason
    assert 0 < np.mean(ref != 0) < 1  # both paths occurred
    h = policy.table.attrs["table_hash"]
    assert _get(m, "lutserve_table_info", table_hash=h) == 1
    assert _get(m, "lutserve_table_load_seconds") >= 0


def test_reload_results_are_counted(paper_small_table, tmp_path):
    link = tmp_path / "served.zarr"
    link.symlink_to(paper_small_table)
    auth = {"Authorization": f"Bearer {TOKEN}"}
    with serving(create_app(link, token=TOKEN)) as url:
        assert httpx.post(f"{url}/v1/admin/reload", headers=auth).status_code == 200
        link.unlink()
        assert httpx.post(f"{url}/v1/admin/reload", headers=auth).status_code == 409
        m = _samples(httpx.get(f"{url}/metrics", headers=auth).text)
    assert _get(m, "lutserve_reloads_total", result="ok") == 1
    assert _get(m, "lutserve_reloads_total", result="failed") == 1


def test_request_ids(paper_small_table):
    with serving(create_app(paper_small_table)) as url:
        r = httpx.get(f"{url}/healthz")
        rid = r.headers["x-request-id"]
        assert len(rid) == 32 and httpx.get(f"{url}/healthz").headers["x-request-id"] != rid
        assert httpx.get(f"{url}/healthz", headers={"X-Request-ID": "abc-123.x"}) \
            .headers["x-request-id"] == "abc-123.x"  # the client's, kept
        for bad in ("has space", "x" * 129, "quote\"", ""):
            got = httpx.get(f"{url}/healthz", headers={"X-Request-ID": bad}) \
                .headers["x-request-id"]
            assert got != bad and len(got) == 32


@pytest.mark.slow
def test_metrics_sum_over_workers(paper_small_table, env):
    e = {k: v for k, v in env.items() if k != "PROMETHEUS_MULTIPROC_DIR"}
    proc, url = start_serve(paper_small_table, e, "--workers", "2")
    try:
        n = 60
        pids = set()
        for k in range(n):  # a new connection each: spread over both workers
            r = httpx.post(f"{url}/v1/query", json={"x": 0.01 * (k % 7), "xdot": 0.2})
            assert r.status_code == 200
        for _ in range(20):
            m = httpx.get(f"{url}/metrics").text
            pids |= {line.split('pid="')[1].split('"')[0] for line in m.splitlines()
                     if line.startswith("lutserve_table_info{")}
            s = _samples(m)
            assert _get(s, "lutserve_requests_total", method="POST", path="/v1/query",
                        status="200") == n  # whichever worker answers
            assert _get(s, "lutserve_plans_total", source="table", reason="") + sum(
                _get(s, "lutserve_plans_total", source="live", reason=r)
                for r in ("out_of_domain", "critical_line", "foothold_bound", "flagged_cell",
                          "elapsed_bound")) == n
        assert len(pids) == 2  # each worker reports its table
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_json_access_log(paper_small_table, env):
    proc, url = start_serve(paper_small_table, env, "--access-log")
    try:
        httpx.post(f"{url}/v1/query", json={"x": 0.0, "xdot": 0.2},
                   headers={"X-Request-ID": "robot-7"})
        httpx.post(f"{url}/v1/query", json={"x": "bad"})
        time.sleep(0.5)
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=30)
    lines = [json.loads(line) for line in out.decode().splitlines() if line.startswith("{")]
    q = [rec for rec in lines if rec["path"] == "/v1/query"]
    assert [rec["status"] for rec in q] == [200, 422]
    assert q[0]["request_id"] == "robot-7" and len(q[1]["request_id"]) == 32
    assert all(rec["method"] == "POST" and rec["duration_ms"] >= 0 for rec in q)
    assert {"ts", "client"} <= set(q[0])


@pytest.mark.parametrize("argv", [["--access-log", "yes"]])
def test_access_log_takes_no_value(paper_small_table, argv, capsys):
    from lutserve.cli import main
    with pytest.raises(SystemExit) as exc:
        main(["serve", str(paper_small_table), *argv])
    assert exc.value.code == 2


def test_metrics_can_be_turned_off(paper_small_table):
    with serving(create_app(paper_small_table, metrics=False)) as url:
        assert httpx.get(f"{url}/metrics").status_code == 404
        assert httpx.post(f"{url}/v1/query", json={"x": 0.0, "xdot": 0.2}).status_code == 200
        assert "x-request-id" in httpx.get(f"{url}/healthz").headers


@pytest.mark.parametrize("kw", [{"metrics": "yes"}, {"metrics": 1}, {"access_log": None},
                                {"access_log": "true"}])
def test_create_app_refuses_flags_that_are_not_bools(paper_small_table, kw):
    from lutgen import InputError

    with pytest.raises(InputError, match="must be True or False"):
        create_app(paper_small_table, **kw)
