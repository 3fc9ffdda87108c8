"""Where the trials of a study run: in this process, in local worker processes, or on a Dask
cluster.  Each runner yields ``(index, row)`` as trials complete and never raises for a
trial (a dead worker becomes an error row)."""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from typing import Any

from .inputs import Trial
from .trials import StudyOptions, failure, run_trial

__all__ = ["Dask", "Pool", "Serial", "available_cpus"]


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))  # type: ignore[attr-defined,unused-ignore]
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _init_worker() -> None:
    """Process-pool workers ignore Ctrl-C: the main process stops the batch and writes."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool_context() -> Any:
    """forkserver where the OS has it (workers fork from a clean server that has imported
    dualkin once: cheap starts, no threads inherited), spawn elsewhere."""
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["dualkin.study.trials", "dualkin.biomech.trial",
                                    "dualkin.io"])
        return ctx
    return mp.get_context("spawn")


class Serial:
    """Trials one after the other in this process."""

    def __init__(self, todo: list[tuple[int, Trial]], opts: StudyOptions) -> None:
        self.todo, self.opts = todo, opts

    def results(self) -> Iterator[tuple[int, dict[str, Any]]]:
        for i, trial in self.todo:
            yield i, run_trial(trial, self.opts)

    def close(self, interrupted: bool) -> None:
        pass


class Pool:
    """Trials in local worker processes (concurrent.futures.ProcessPoolExecutor)."""

    def __init__(self, todo: list[tuple[int, Trial]], opts: StudyOptions, workers: int) -> None:
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(),
                                        initializer=_init_worker)
        self.futures = {self.pool.submit(run_trial, t, opts): i for i, t in todo}

    def results(self) -> Iterator[tuple[int, dict[str, Any]]]:
        from concurrent.futures import as_completed

        for fut in as_completed(self.futures):
            try:
                rec = fut.result()
            except Exception as exc:  # the worker process died (BrokenProcessPool …)
                rec = failure(exc, "worker process")
                if type(exc).__name__ == "BrokenProcessPool":
                    rec["error"] += (" (killed, out of memory, or started from a script "
                                     "without 'if __name__ == \"__main__\":')")
            yield self.futures[fut], rec

    def close(self, interrupted: bool) -> None:
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=not interrupted, cancel_futures=True)
        if interrupted:  # Ctrl-C: the workers ignore SIGINT; stop the trials they are running
            # (the executor has no public way to; the table of what was done is written)
            for proc in procs:
                if proc.is_alive():
                    proc.terminate()


class Dask:
    """Trials on a dask.distributed cluster, through the caller's Client."""

    def __init__(self, todo: list[tuple[int, Trial]], opts: StudyOptions, client: Any) -> None:
        self.client = client
        tag = uuid.uuid4().hex[:12]
        self.futures = {}
        for i, t in todo:
            fut = client.submit(run_trial, t, opts, key=f"dualkin-batch-{tag}-{i}", pure=False)
            self.futures[fut.key] = (i, fut)

    def results(self) -> Iterator[tuple[int, dict[str, Any]]]:
        from distributed import as_completed

        for fut in as_completed([f for _, f in self.futures.values()]):
            i = self.futures[fut.key][0]
            try:
                rec = fut.result()
            except Exception as exc:  # KilledWorker, a worker without dualkin …
                rec = failure(exc, "dask worker")
            yield i, rec

    def close(self, interrupted: bool) -> None:
        if interrupted:
            self.client.cancel([f for _, f in self.futures.values()])
