"""Saying so when numba is about to compile: on a machine whose on-disk
cache lacks a kernel, its first call compiles it (tens of seconds for the
solvers), which a user should not take for a hang."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["announce_compile", "compile_elsewhere", "live_kernels", "precompile", "uncached"]

_said: set[str] = set()


def uncached(kernels: Iterable[Any]) -> list[str]:
    """The names of the numba kernels whose on-disk cache has no index yet
    (their first call compiles them); [] where numba's cache cannot be read."""
    out = []
    for k in kernels:
        try:
            index = Path(k._cache._cache_file._index_path)
        except AttributeError:  # another numba's layout: say nothing
            continue
        if not index.exists():
            out.append(k.py_func.__name__)
    return out


def announce_compile(what: str, kernels: Iterable[Any]) -> None:
    """One line on stderr, once per process and ``what``, if any of
    ``kernels`` will be compiled on its first call."""
    if what in _said or not uncached(kernels):
        return
    _said.add(what)
    print(f"compiling {what} for this machine (once: numba keeps them in its cache; "
          "up to a minute or two) ...", file=sys.stderr, flush=True)


def live_kernels(three_d: bool, approach: str = "sequential") -> list[Any]:
    """The compiled solvers (scalar, then batch) of a live ``approach``
    (``"sequential"`` or ``"holistic"``), for :func:`announce_compile`."""
    from . import _kernels

    if approach not in ("sequential", "holistic"):
        raise ValueError(f"approach must be 'sequential' or 'holistic', got {approach!r}")
    if three_d:
        return ([_kernels.solve_holistic_3d_one_kernel, _kernels.solve_holistic_3d_batch_kernel]
                if approach == "holistic" else
                [_kernels.solve_sequential_3d_one_kernel,
                 _kernels.solve_sequential_3d_batch_kernel])
    return ([_kernels.solve_holistic_kernel, _kernels.solve_holistic_batch_kernel]
            if approach == "holistic" else
            [_kernels.solve_sequential_kernel, _kernels.solve_sequential_batch_kernel])


def precompile(kinds: Sequence[str] = ("2d", "3d"),
               approaches: Sequence[str] = ("holistic", "sequential")) -> None:
    """Compile the solvers of the walker ``kinds`` (``"2d"``, ``"3d"``) for
    ``approaches`` into numba's on-disk cache, or load them from it: after
    it, a table build and a ``Policy`` of those kinds compile only the
    interpolation kernels (a few seconds). Needs only numpy and numba, so
    that it can run while the rest of the project installs (scripts/run).

    Raises
    ------
    ValueError
        An unknown kind or approach (before anything is compiled).
    """
    from ._walker import WALKERS

    by_name = {w.name: w for w in WALKERS}
    bad = [k for k in kinds if k not in by_name]
    if bad:
        raise ValueError(f"unknown walker kind {bad[0]!r}: one of {sorted(by_name)}")
    # compile_solvers refuses a bad approach before it compiles anything
    for k in kinds:
        by_name[k].compile_solvers(tuple(approaches))


def compile_elsewhere(statement: str) -> subprocess.Popen[bytes] | None:
    """Run the Python ``statement`` in another process, quietly, to compile
    kernels there while this one compiles others: numba compiles on one
    core, and what the other process compiles lands in the on-disk cache,
    from which this process then loads it. None on a single core, or if
    the process cannot start (this one then compiles everything itself)."""
    if (os.cpu_count() or 1) < 2:
        return None
    try:
        return subprocess.Popen([sys.executable, "-c", statement], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None
