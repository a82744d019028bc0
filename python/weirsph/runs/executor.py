"""Running many tasks: one after another in this process, or on Dask (a LocalCluster shaped to
the machine, or a running cluster), with their progress on stderr.

Complete runs are read, not run again; a failed run is a row with its error, never an
exception.  Dask is an optional dependency (``pip install weirsph[sweep]``).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from typing import Callable

from ..scene import SceneError
from .progress import SweepProgress
from .task import Task, is_finished, run_task

__all__ = ["execute", "cluster_shape", "TOPIC"]

#: Dask event topic of the per-run progress messages
TOPIC = "weirsph-progress"


def cluster_shape(n_runs: int, workers: int | None = None, cores: int | None = None) -> tuple[int, int]:
    """(workers, cores per worker) of the LocalCluster for ``n_runs`` runs.

    One single-threaded worker per core, but no more workers than runs; the cores left over
    per worker (``cores // workers``) are the OpenMP threads a large run may use.
    """
    if cores is None:
        try:
            from dask.system import CPU_COUNT as cores  # cgroups and CPU affinity respected
        except ImportError:
            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    cores = max(1, int(cores))
    if workers is None:
        workers = max(1, min(cores, n_runs))
    return workers, max(1, cores // workers)


def _worker_reporter() -> Callable | None:
    """A function sending progress messages to the Dask client, when running in a Dask worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    return lambda msg: worker.log_event(TOPIC, msg)


def run_on_worker(task: Task) -> dict:
    """:func:`weirsph.runs.task.run_task` on a Dask worker, its progress sent to the client."""
    return run_task(task, report=_worker_reporter())


def execute(tasks: list[Task], scheduler: str | None = None, workers: int | None = None, serial: bool = False,
            client=None, progress: bool | None = None, stream=None) -> list[dict]:
    """Run the tasks, skipping complete ones, and return their rows in task order.

    ``serial``: one after another in this process.  ``client``: a ``distributed.Client`` to
    use as it is.  ``scheduler``: the address of a running Dask scheduler.  Otherwise a
    ``LocalCluster`` shaped by :func:`cluster_shape`, closed at the end.  ``progress``:
    True/False forces the live progress line on or off (default: on a terminal).
    """
    stream = stream or sys.stderr
    show = SweepProgress(tasks, stream=stream, live=progress if progress is not None else None)
    if progress is False:
        show.enabled = False
    rows: dict[str, dict] = {}
    todo = []
    for t in tasks:  # complete runs need no worker: read them here (the worker would do the same)
        if is_finished(t.out, t.validated()):
            rows[t.name] = run_task(t)
            show.finished(rows[t.name])
        else:
            todo.append(t)
    if todo and serial:
        cores = cluster_shape(1)[1]  # one run at a time: a large one may use every core
        for t in todo:
            t = dataclasses.replace(t, omp=cores)
            rows[t.name] = run_task(t, report=lambda msg: (show.event(msg), show.tick()))
            show.finished(rows[t.name])
    elif todo:
        rows.update(_execute_dask(todo, show, scheduler, workers, client))
    show.close()
    return [rows[t.name] for t in tasks]


def _execute_dask(todo: list[Task], show: SweepProgress, scheduler, workers, client) -> dict:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise SceneError("sweeps on Dask need the 'distributed' package: pip install 'weirsph[sweep]' "
                         "(or run one after another with --serial)") from None
    own_client, cluster = client is None, None
    if client is None:
        if scheduler:
            client = Client(scheduler)
            omp = 1
        else:
            import logging

            n, omp = cluster_shape(len(todo), workers)
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
    else:
        omp = 1
    rows = {}
    futures = {}
    try:
        try:
            client.subscribe_topic(TOPIC, show.dask_handler)
        except (AttributeError, NotImplementedError):  # an old distributed: finish lines only
            pass
        for t in todo:
            t = dataclasses.replace(t, omp=omp)
            fut = client.submit(run_on_worker, t, key=f"weirsph-run-{t.name}-{time.time_ns()}", pure=False)
            futures[fut] = t
        pending = set(futures)
        while pending:
            for fut in [f for f in pending if f.done()]:
                pending.discard(fut)
                t = futures[fut]
                try:
                    row = fut.result()
                except Exception as e:  # noqa: BLE001 - a worker that died, a lost connection
                    row = {"run": t.name, **t.values, "status": "failed", "resumed": False,
                           "error": f"{type(e).__name__}: {e}"}
                rows[t.name] = row
                show.finished(row)
            show.tick()
            if pending:
                time.sleep(0.2)
    finally:
        try:
            client.unsubscribe_topic(TOPIC)
        except Exception:  # noqa: BLE001
            pass
        if own_client:
            for fut in futures:
                if not fut.done():
                    fut.cancel()
            client.close()
            if cluster is not None:
                cluster.close()
    return rows
