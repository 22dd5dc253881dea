"""Where a sweep's captures run: in this process, in a pool of worker processes started
once (by multiprocessing's start method, whichever it is: fork, forkserver or spawn; the
largest captures first, each worker ending with the sweep), or on a Dask distributed
cluster. Only the parent writes output."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager, nullcontext

from encspeed_cli.errors import InputError, Param


def run(todo: list, task, plan, jobs: int, scheduler, finish) -> None:
    """Every capture of ``todo`` through ``task(path, plan)`` (which returns ``(path, rows,
    error)``): here, in ``jobs`` processes or on a Dask cluster; ``finish(path, rows,
    error)`` in this process as each ends."""
    if scheduler:
        run_on_dask(scheduler, todo, task, plan, finish)
    elif jobs <= 1 or len(todo) <= 1:
        for path in todo:
            finish(*task(path, plan))
    else:
        with _forking(todo), ProcessPoolExecutor(
                max_workers=jobs, initializer=start_worker) as pool:  # the largest first
            futures = {pool.submit(task, p, plan): p for p in _largest_first(todo)}
            for future in as_completed(futures):
                finish(*_outcome(future, futures[future]))


def _forking(todo: list):
    """While workers start: under the fork start method, :func:`_preloaded` (what they
    inherit, ready); under any other, nothing (each worker imports what its work needs)."""
    return _preloaded(todo) if multiprocessing.get_start_method() == "fork" else nullcontext()


@contextmanager
def _preloaded(todo: list):
    """While workers are forked from this process: what every capture's work needs is
    imported here first (the readers of ``todo``'s formats and the analysis), so they start
    with it, and the heap is frozen (``gc.freeze``), so that their collections leave what
    they inherit alone and copy no page of it; unfrozen after."""
    import gc

    # the per-capture work (40 ms)
    from encspeed_cli.analysis import pipeline as analysis  # noqa: F401
    from encspeed_cli.io import preload

    preload(todo)
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def start_worker() -> None:
    """A pool worker's start: it ends with the sweep, and ends at once, silently, at Ctrl-C
    (SIGINT to the process group): the parent, interrupted too, says what was kept. Without
    that, an interrupt landing between two tasks (while a result is sent back) printed
    multiprocessing's traceback. A sweep started with Ctrl-C ignored has workers that
    ignore it too."""
    import signal

    die_with_sweep()
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:  # else the sweep was started
        signal.signal(signal.SIGINT, lambda signum, frame: os._exit(130))  # ignoring Ctrl-C


def die_with_sweep() -> None:
    """In a worker: end when the sweep that started it is gone, even killed with SIGKILL
    (which lets it clean up nothing). A thread waits on the sentinel multiprocessing gives
    every child of its parent (``parent_process().sentinel``), which is ready once the
    sweep has ended under every start method: the sweep itself is the parent under fork
    and spawn, and under forkserver the sentinel is the sweep's end of the connection that
    asked for the worker, not the server's."""
    import threading

    parent = multiprocessing.parent_process()
    if parent is None:  # not started by multiprocessing
        return

    def watch():
        parent.join()
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _largest_first(paths: list) -> list:
    """Paths by decreasing file size (the work grows with it), so that no worker is left
    with a long capture while the others idle."""
    def size(path):
        try:
            return os.path.getsize(path)
        except OSError:
            return 0  # its reader says what is wrong
    return sorted(paths, key=lambda p: -size(p))


def _outcome(future, path: str):
    """A finished task's ``(path, rows, error)``; a worker that died is that capture's
    failure, and the sweep goes on."""
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - a crashed worker is one capture's failure
        return path, None, f"{path}: the worker failed ({type(exc).__name__}: {exc})"


def run_on_dask(scheduler: str, todo: list, task, plan, finish) -> None:
    """The captures ``todo`` on a Dask distributed cluster, each through ``task`` as with
    ``jobs``, ``finish(path, rows, error)`` called here, in the parent, as each
    ends. ``scheduler`` is a scheduler's address, or ``local:N`` to start a local cluster of
    N single-threaded worker processes for the sweep.

    Raises
    ------
    InputError
        dask.distributed is not installed, ``local:N`` is malformed, or the scheduler cannot
        be reached.
    """
    import logging

    try:
        from distributed import Client, LocalCluster, as_completed as completed
    except ImportError:
        raise InputError(Param("scheduler"),
                         " needs dask.distributed: pip install 'encspeed[dask]'") \
            from None
    if not todo:
        return
    cluster = None
    try:
        if scheduler.startswith("local:"):
            workers = scheduler.split(":", 1)[1]
            if not workers.isdigit() or int(workers) < 1:
                raise InputError(f"scheduler={scheduler!r}: give local:N with N workers")
            import dask
            with _forking(todo), dask.config.set(
                    {"distributed.worker.multiprocessing-method":
                         multiprocessing.get_start_method(),
                     "distributed.worker.profile.enabled": False}):
                cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1,
                                       processes=True, dashboard_address=None,
                                       silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=30)
    except OSError as exc:
        raise InputError(f"scheduler={scheduler!r}: cannot reach it ({exc})") from None
    try:
        todo = _largest_first(todo)
        futures = client.map(task, todo, plan=plan, pure=False)
        paths = {f.key: p for f, p in zip(futures, todo)}
        for future in completed(futures):
            finish(*_outcome(future, paths[future.key]))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
