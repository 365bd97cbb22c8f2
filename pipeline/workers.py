"""The worker processes of a run end with it.

joblib's loky workers are reused between calls and idle for minutes before
they time out; a run killed with ``kill -9`` cannot stop them, and they went
on computing their batch. Two measures:

- :func:`stop_workers`: the CLI calls it on Ctrl-C and SIGTERM, and stops
  the workers at once, also mid-batch (the finished batches are on disk);
- :func:`watch_owner`: the initializer of simulate's workers (and of
  :func:`parallel_map`'s), a thread that ends the worker when the process
  that started it is gone, so a ``kill -9`` of the run takes its workers
  with it within a second.
"""
from __future__ import annotations

import os
import threading
import time

POLL_S = 0.5  # how often a worker looks for its owner [s]
_watching = set()


def stop_workers():
    """Stop the worker processes of this process's reusable loky executor, if it has one."""
    try:
        import joblib.externals.loky.reusable_executor as reusable
    except ImportError:
        return
    executor = getattr(reusable, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=False, kill_workers=True)


def watch_owner(owner_pid: int):
    """In a worker process started by ``owner_pid``, exit as soon as that process is gone.

    The initializer of the loky workers (their parent is the run's process). A worker whose owner died
    while it was starting (it was reparented before this runs) exits at once. In the owner itself (a
    sequential run) this does nothing.
    """
    if os.getpid() == owner_pid or owner_pid in _watching:
        return
    if os.getppid() != owner_pid:
        os._exit(1)  # the run was killed while this worker started
    _watching.add(owner_pid)

    def watch():
        while os.getppid() == owner_pid:
            time.sleep(POLL_S)
        os._exit(1)  # reparented: the run is gone, and nobody reads this worker's result

    threading.Thread(target=watch, name="isu-owner-watch", daemon=True).start()


def parallel_map(function, items, n_jobs):
    """``[function(item) for item in items]`` in up to ``n_jobs`` loky worker processes, in order.

    The workers end with this process (:func:`watch_owner`); with ``n_jobs`` <= 1 or one item it runs here.
    ``function`` and the items must be picklable (a module-level function).
    """
    items = list(items)
    if n_jobs <= 1 or len(items) <= 1:
        return [function(item) for item in items]
    from joblib import Parallel, delayed

    return Parallel(n_jobs=min(int(n_jobs), len(items)), backend="loky", initializer=watch_owner,
                    initargs=(os.getpid(),))(delayed(function)(item) for item in items)
