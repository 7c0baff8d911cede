"""Running a sweep's tasks on Dask: an embedded LocalCluster, or any existing cluster by its scheduler address.

The workers only compute: each task returns its rows (a pyarrow table, a few kB per hundred
runs) and the calling process writes the part files, so the workers need neither the output
directory nor a shared file system -- only fishocp installed.  Tasks are submitted at once;
the scheduler hands them to free workers, and results are written in the order they finish.

The embedded cluster (:func:`local_cluster`) runs without Dask's diagnostics for the dashboard
(:data:`QUIET`): with their default periods, the worker's statistical profiler (every 10 ms),
the event-loop health tick (every 20 ms), the system monitor (every 0.5 s) and the memory
monitor (every 0.1 s) cost its event loop about 6 % of one core while a task runs, which a sweep
of batches does not need.
"""
from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from typing import Any

from fishocp.core.errors import ConfigError
from fishocp.core.parallel import available_cores

from .tasks import Job, Task, run_task

__all__ = ["cluster_client", "local_cluster", "run_all", "default_workers", "probe_scheduler", "SCHEDULER_TIMEOUT",
           "QUIET"]

SCHEDULER_TIMEOUT = 5.0
"""Seconds to wait for an existing scheduler before giving up (an unreachable one is an error)."""

QUIET: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of the embedded cluster: no statistical profiler, slower diagnostics (memory
limits still apply, checked every second)."""


def probe_scheduler(address: str, timeout: float = SCHEDULER_TIMEOUT) -> None:
    """Refuse an address nothing listens on, at once (a refused TCP connection), or within ``timeout`` s.

    Raises
    ------
    ConfigError
        Not a ``tcp://HOST:PORT`` address, or no connection within ``timeout`` s.
    """
    import socket
    from urllib.parse import urlsplit

    if not isinstance(address, str) or "://" not in address:
        raise ConfigError(f"--scheduler must be an address such as tcp://HOST:PORT (got {address!r})")
    parts = urlsplit(address)
    if parts.scheme not in ("tcp", "tls"):
        return  # other transports (inproc, ucx): left to Dask
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if not host or port is None:
        raise ConfigError(f"--scheduler must be an address such as tcp://HOST:PORT (got {address!r})")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {address!r} ({type(exc).__name__}: {exc}); start one "
                          "with `dask scheduler` or drop --scheduler to use a local cluster") from None


def default_workers() -> int:
    """Cores this process may use."""
    return available_cores()


@contextmanager
def cluster_client(workers: int | None = None, scheduler: str | None = None, client: Any = None):
    """A :class:`distributed.Client` for the sweep; closed afterwards if made here.

    Parameters
    ----------
    workers
        Workers of the embedded LocalCluster (default: the cores this process may use); one
        worker runs as a thread of this process, more as separate processes of one thread each.
    scheduler
        Address of an existing scheduler (``tcp://HOST:PORT``); ``workers`` is then ignored.
    client
        An existing client to use as it is.

    Raises
    ------
    ConfigError
        The scheduler cannot be reached within :data:`SCHEDULER_TIMEOUT` seconds, or ``workers < 1``.
    """
    if client is not None:
        yield client
        return
    from dask.distributed import Client

    if scheduler is not None:
        probe_scheduler(scheduler)
        try:
            c = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r} within {SCHEDULER_TIMEOUT:g} s "
                              f"({type(exc).__name__}: {exc})") from None
        try:
            yield c
        finally:
            c.close()
        return
    cluster = local_cluster(workers)
    c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


def local_cluster(workers: int | None = None) -> Any:
    """The embedded :class:`distributed.LocalCluster` of a sweep, with the settings :data:`QUIET`.

    Parameters
    ----------
    workers
        Workers (default: the cores this process may use); one worker runs as a thread of this
        process, more as separate processes of one thread each.

    Raises
    ------
    ConfigError
        ``workers < 1``.
    """
    import dask
    from dask.distributed import LocalCluster

    n = default_workers() if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"`workers` must be an integer >= 1 (got {workers!r})")
    with dask.config.set(QUIET):  # read when the scheduler and workers start (passed on to worker processes)
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=n > 1, dashboard_address=":0",
                            silence_logs=logging.ERROR)


def run_all(client: Any, job: Job, tasks: Sequence[Task], on_done: Callable[[Task, Any], None],
            on_error: Callable[[Task, BaseException], None]) -> None:
    """Run ``tasks`` on ``client``; ``on_done(task, table)`` as each finishes, ``on_error(task, exc)`` if one could not run."""
    if not tasks:
        return
    from dask.distributed import as_completed

    # hash=False: a key of its own, so that the release of an earlier sweep's copy of the same
    # job (same content, same hashed key) cannot cancel this sweep's tasks
    shared = client.scatter(job, broadcast=True, hash=False)
    # one graph for all tasks (``map``): one message to the scheduler instead of one per task
    futures = dict(zip(client.map(run_task, [shared] * len(tasks), list(tasks), pure=False), tasks))
    for future in as_completed(futures):
        task = futures[future]
        try:
            table = future.result()
        except Exception as exc:  # the task could not run (worker lost, unpicklable problem, ...)
            on_error(task, exc)
            continue
        finally:
            future.release()
        on_done(task, table)
