"""Fuzz the HTTP API from its own OpenAPI schema (schemathesis) against a
real uvicorn server on loopback: no request may get a server error."""

import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from _server import serving

from lutserve import create_app

# Every schemathesis check but one. Excluded: "positive_data_acceptance"
# (a schema-valid request must be accepted): /v1/query/batch refuses, by
# design and with a 422, a t_elapsed list whose length differs from the
# number of states, and OpenAPI cannot say that two arrays have one length.
CHECKS = ("not_a_server_error", "status_code_conformance", "content_type_conformance",
          "response_schema_conformance")


@pytest.mark.slow
def test_schemathesis_finds_no_server_error(paper_small_table, tmp_path, env):
    exe = shutil.which("schemathesis", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.fail("schemathesis is installed with the dev extras")
    with serving(create_app(paper_small_table)) as url:
        # run in tmp_path: schemathesis writes its cache (.schemathesis/) there
        r = subprocess.run(
            [exe, "run", f"{url}/openapi.json", "--checks", ",".join(CHECKS),
             "--max-examples", "60", "--seed", "1", "--generation-deterministic",
             "--request-timeout", "20"],
            capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
        tail = (r.stdout + r.stderr)[-3000:]
        assert r.returncode == 0, tail
        assert httpx.get(f"{url}/healthz").status_code == 200  # still serving
