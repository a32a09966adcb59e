"""Kill a real ``lutgen generate`` run with SIGKILL, resume it, and compare
the result with an uninterrupted run, byte for byte."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import zarr

from lutgen import generate, parse_config


def sigkill_then_resume(text: str, tmp_path: Path, env: dict[str, str], *, workers: int,
                        after: int, arrays: tuple[str, ...]) -> None:
    """Build the config ``text`` once whole; then start the CLI on it, kill
    its process group once ``after`` chunks are done, check the store says
    incomplete, run the same command again and compare ``arrays``."""
    cfg_path = tmp_path / "c.toml"
    cfg_path.write_text(text)
    ref = tmp_path / "ref.zarr"
    generate(parse_config(tomllib.loads(text)), ref, workers=workers, progress=False)
    out = tmp_path / "t.zarr"
    cmd = [sys.executable, "-m", "lutgen.cli", "generate", str(cfg_path), "--out", str(out),
           "--workers", str(workers)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)

    def done() -> int:
        try:
            return int((np.asarray(zarr.open_group(str(out), mode="r")["done"][...]) == 1).sum())
        except Exception:
            return 0

    deadline = time.time() + 90
    while done() < after and proc.poll() is None and time.time() < deadline:
        time.sleep(0.005)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert zarr.open_group(str(out), mode="r").attrs["complete"] is False
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    ga, gb = zarr.open_group(str(ref), mode="r"), zarr.open_group(str(out), mode="r")
    for k in arrays:
        assert np.asarray(ga[k][...]).tobytes() == np.asarray(gb[k][...]).tobytes(), k
