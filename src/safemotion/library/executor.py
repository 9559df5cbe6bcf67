"""One way to run many independent jobs (docs/DESIGN.md decision 10): a local process pool by default, an
existing Dask distributed cluster when given its scheduler address — same job function, same results."""

from __future__ import annotations

import os
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Callable, Iterator

from safemotion.errors import InvalidInput

WATCHDOG_S = 0.5  # s between a worker's checks that its parent is alive


def run_jobs(
    function: Callable[[Any], Any], jobs: list, workers: int | None = None, scheduler: str | None = None
) -> Iterator[tuple[Any, Any]]:
    """Yield (job, function(job)) as jobs complete. `function` must be importable (a module-level function)
    and its jobs and results picklable. `workers`: local processes (default: the machine's cores; 1 runs
    in this process). `scheduler`: address of a Dask scheduler ("tcp://host:8786"), or a
    `dask.distributed.Client`; then `workers` is ignored and the cluster's workers run the jobs."""
    if not jobs:
        return
    if scheduler is not None:
        yield from _dask(function, jobs, scheduler)
        return
    workers = os.cpu_count() or 1 if workers is None else workers
    if not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers must be an integer ≥ 1, got {workers!r}")
    if workers == 1:
        for job in jobs:
            yield job, function(job)
        return
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(jobs)), initializer=watch_parent, initargs=(os.getpid(),)
    )
    finished = False
    try:
        pending = {pool.submit(function, job): job for job in jobs}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield pending.pop(future), future.result()
        finished = True
    finally:  # Ctrl-C, an error, or the caller stopped iterating: no worker outlives this call
        if finished:
            pool.shutdown(wait=True)
        else:
            stop(pool)


def stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and terminate the workers now (their jobs are lost; a build resumes)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # CPython's own record of them
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    for p in processes:
        p.join(timeout=5)


def watch_parent(parent: int, period_s: float = WATCHDOG_S) -> None:
    """A pool worker's initializer: exit as soon as the process that started the pool is gone — a SIGKILL
    runs no cleanup in it, and its workers would otherwise plan on for minutes with nobody to tell."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period_s)
        os._exit(1)

    threading.Thread(target=watch, name="safemotion-parent-watchdog", daemon=True).start()


def _dask(function, jobs, scheduler):
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise InvalidInput(
            "a Dask scheduler needs the 'distributed' package (pip install dask[distributed])"
        ) from exc
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout=10) if own else scheduler
    except OSError as exc:
        raise InvalidInput(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from exc
    try:
        futures = {client.submit(function, job, pure=False): i for i, job in enumerate(jobs)}
        for future in as_completed(list(futures)):
            yield jobs[futures[future]], future.result()
    finally:
        if own:
            client.close()
