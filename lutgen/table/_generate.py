"""The batch job: run the holistic solver over the grid, chunk by chunk.

Local processes (``workers``) or an existing Dask cluster (``scheduler``).
Each chunk is computed, written whole, then marked done, so that a killed
run resumes where it stopped and ends bit-identical to an uninterrupted one.
"""

from __future__ import annotations

import errno
import gc
import os
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ClusterError, InputError, MissingDependencyError, StoreError
from ..solvers._params import LipParams3D
from ._axes import axis
from ._schema import TableConfig
from ._store import (
    create_or_resume,
    done_chunks,
    mark_complete,
    touchdown_written,
    write_tile,
    write_touchdown,
)
from ._tile import chunk_grid, compute_tile
from ._touchdown import touchdown_axes, touchdown_table

__all__ = ["GenerateSummary", "generate"]


@dataclass(frozen=True)
class GenerateSummary:
    """What a run did.

    Attributes
    ----------
    states : int
        Grid points in the table.
    chunks : int
        Chunks in the table.
    computed, resumed : int
        Chunks computed in this run, and chunks found done and skipped.
    seconds : float
        Wall time of this run.
    """

    states: int
    chunks: int
    computed: int
    resumed: int
    seconds: float

    def line(self) -> str:
        rate = self.states * self.computed / max(self.chunks, 1) / max(self.seconds, 1e-9)
        return (f"{self.states} states in {self.chunks} chunks: {self.computed} computed, "
                f"{self.resumed} resumed, {self.seconds:.1f} s, {rate:,.0f} states/s")


def _work(cfg: TableConfig, path: str, index: tuple[int, ...]) -> tuple[int, ...]:
    """One unit of work, run in a worker process or on a Dask worker (the
    config travels pickled, already validated)."""
    write_tile(path, compute_tile(cfg, index))
    return index


def _progress(total: int, initial: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="chunk", desc="generate",
                dynamic_ncols=True, file=sys.stderr)


def _run_local(todo: list[tuple[int, ...]], cfg: TableConfig, path: str,
               workers: int) -> Iterator[tuple[int, ...]]:
    if workers == 1:
        for idx in todo:
            yield _work(cfg, path, idx)
        return
    # spawn: workers start clean (no inherited threads or locks)
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                             initializer=_end_with, initargs=(os.getpid(),)) as pool:
        futures = [pool.submit(_work, cfg, path, idx) for idx in todo]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            # a worker's error (a full disk) ends the run: the chunks not yet
            # started are not computed only to fail
            for fut in futures:
                fut.cancel()


def _end_with(parent: int) -> None:
    """A worker's initializer: exit once ``parent`` (the generating process)
    is gone. Killed by a signal it cannot catch, the parent cannot stop its
    pool, whose workers would go on writing chunks into a store that may be
    deleted and made again from another config meanwhile."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)  # mid-chunk or not: a chunk is marked done only once whole

    threading.Thread(target=watch, daemon=True, name="lutgen-parent-watch").start()


def _connect(scheduler: str) -> Any:
    try:
        from distributed import Client
    except ImportError:
        raise MissingDependencyError(
            "--scheduler needs dask.distributed: pip install 'steptiming-lut[distributed]'"
        ) from None
    try:
        return Client(scheduler, timeout="5s")
    except (OSError, ValueError, TypeError) as exc:
        # the half-made client is cyclic garbage whose __del__ closes its
        # loop runner: collected later, inside another Client's start (which
        # holds the runner's lock), it deadlocks that start. Collect it now.
        gc.collect()
        raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None


def _run_dask(todo: list[tuple[int, ...]], cfg: TableConfig, path: str,
              client: Any) -> Iterator[tuple[int, ...]]:
    from distributed import as_completed as dask_completed

    with client:
        futures = [client.submit(_work, cfg, path, idx, pure=False) for idx in todo]
        for fut in dask_completed(futures):
            yield fut.result()


def generate(
    cfg: TableConfig,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    overwrite: bool = False,
    progress: bool | None = None,
    version: str = "0",
) -> GenerateSummary:
    """Build (or finish) the table of ``cfg`` at ``out``.

    Parameters
    ----------
    workers : int, optional
        Local worker processes; default: the machine's cores. Ignored with
        ``scheduler``.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:PORT``); the store
        path must be visible to its workers.
    overwrite : bool
        Replace an existing store made from another config.
    progress : bool, optional
        Show a progress bar; default: when stderr is a terminal.
    version : str
        The lutgen version recorded in the store.

    Raises
    ------
    InputError
        Bad ``workers``.
    StoreError
        ``out`` holds another config's table (without ``overwrite``) or
        something that is not a lutgen table; or the store cannot be
        written (a full disk, a missing, unwritable or read-only folder):
        the chunks written are kept, and the same call finishes the table
        once the cause is fixed.
    ClusterError, MissingDependencyError
        The scheduler cannot be reached, or dask.distributed is missing.
    """
    if not isinstance(cfg, TableConfig):
        raise InputError(f"cfg must be a TableConfig (see lutgen.load_config), got "
                         f"{type(cfg).__name__}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    t0 = time.perf_counter()
    path = str(Path(out))
    # reach the cluster before touching the store, so a bad address changes nothing
    client = _connect(scheduler) if scheduler else None
    try:
        return _generate(cfg, path, client, workers, overwrite, progress, version, t0)
    except OSError as exc:
        # a full disk, a missing or read-only parent, a worker that hit one:
        # the chunks written so far are marked done and the rest are not, so
        # the same command finishes the table once the cause is fixed
        raise StoreError(_os_message(path, exc)) from None
    finally:
        if client is not None:
            client.close()


def _os_message(path: str, exc: OSError) -> str:
    where = f" ({exc.filename})" if exc.filename and str(exc.filename) != path else ""
    cause = exc.strerror or str(exc) or type(exc).__name__
    if exc.errno == errno.ENOSPC:
        todo = "free space on its file system (or choose another --out)"
    elif exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        todo = "make the folder writable (or choose another --out)"
    else:
        todo = "choose an --out in a folder this machine can write"
    return (f"{path}: cannot write the table: {cause}{where}; {todo}, then run the same "
            "command again to finish it")


def _generate(cfg: TableConfig, path: str, client: Any, workers: int | None, overwrite: bool,
              progress: bool | None, version: str, t0: float) -> GenerateSummary:
    group, _ = create_or_resume(path, cfg, overwrite=overwrite, version=version)
    if cfg.touchdown is not None and not touchdown_written(group):
        # once, here, before the chunks: a few seconds on one core
        assert isinstance(cfg.params, LipParams3D)
        box = [(a.min, a.max) for a in cfg.axes]
        commands = {a.name: a.points() for a in cfg.axes if axis(a.name).role == "command"}
        write_touchdown(group, touchdown_table(cfg.params, touchdown_axes(
            cfg.params, box, cfg.touchdown), commands or None))
    all_chunks = chunk_grid(cfg)
    done = done_chunks(group)
    todo = [idx for idx in all_chunks if not done[idx]]
    resumed = len(all_chunks) - len(todo)
    computed = len(todo)
    if progress is None:
        progress = sys.stderr.isatty()
    bar = _progress(len(all_chunks), resumed, progress)
    n_workers = workers or os.cpu_count() or 1
    if todo:
        from ..solvers._compile import announce_compile, live_kernels

        announce_compile("the solver kernels", live_kernels(cfg.is_3d, "holistic")[-1:])
    if todo and n_workers > 1 and client is None and len(todo) > 1:
        # the first chunk here, before the workers start: it compiles every
        # kernel a chunk uses into numba's on-disk cache once, which the
        # spawned workers then load instead of each compiling its own
        _work(cfg, path, todo[0])
        todo = todo[1:]
        if bar is not None:
            bar.update(1)
    runner = (_run_dask(todo, cfg, path, client) if client is not None
              else _run_local(todo, cfg, path, min(n_workers, max(len(todo), 1))))
    try:
        for _ in runner:
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    if not done_chunks(group).all():
        raise StoreError(f"{path}: some chunks were not written; run the same command again")
    mark_complete(group, path)
    return GenerateSummary(states=int(np.prod(cfg.shape)), chunks=len(all_chunks),
                           computed=computed, resumed=resumed, seconds=time.perf_counter() - t0)
