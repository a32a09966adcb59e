"""A read-only install compiles its kernels once, not on every start: numba
caches them in the user's cache folder when the package's own folder cannot
be written. Simulated for root too: each package's ``__pycache__`` is a
plain file, so that no cache folder can be made beside the sources."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# slow: deselected by `bash scripts/check --fast`
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = "from lutgen import solve_sequential; print(solve_sequential(0.1, 0.2).T_s0)"


def test_read_only_install_caches_kernels_in_the_user_cache(tmp_path):
    pkg = tmp_path / "site"
    for name in ("lutgen", "lutserve"):
        shutil.copytree(ROOT / name, pkg / name,
                        ignore=shutil.ignore_patterns("__pycache__"))
        for folder in [pkg / name, *(d for d in (pkg / name).rglob("*") if d.is_dir())]:
            if any(folder.glob("*.py")):  # no cache folder can be made in a package
                (folder / "__pycache__").write_text("")
    cache = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(pkg), XDG_CACHE_HOME=str(cache), NUMBA_DEBUG_CACHE="1",
               PYTHONDONTWRITEBYTECODE="1")

    def run():
        r = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                           text=True, cwd=tmp_path, timeout=600)
        assert r.returncode == 0, r.stderr
        return r.stdout

    first = run()
    saved = [line for line in first.splitlines() if "data saved to" in line]
    assert saved and all(str(cache) in line for line in saved)
    second = run()
    assert "data saved to" not in second  # nothing compiled again
    assert "data loaded from" in second
    assert first.splitlines()[-1] == second.splitlines()[-1]  # the same plan
    assert not any(p.is_dir() for p in pkg.rglob("__pycache__"))
