"""Where the expensive units of work run: inline, a local process pool, or a Ray cluster (issue #11).

A unit of work is a :class:`Task`: a module-level function, its plain-data
arguments (scene TOML text, settings dicts, numbers: nothing that holds a GL
context or a Mitsuba object) and a stable key, the same one the cache uses
(a reference pass is ``KEY/pass-0003``, a sweep point ``epsilon=0.2``). The
function *returns* its result; only the driver writes files, atomically and
in a fixed order, as each task completes. So a local and a distributed run
write the same files from the same results, a worker that dies costs only
its task (retried up to ``retries`` times), and a killed driver resumes from
what it wrote.

* :class:`InlineExecutor` — in this process, one task at a time (library
  calls and tests; what every verb did before executors existed).
* :class:`LocalExecutor` — ``--executor local``: a process pool (spawned
  workers: neither EGL nor Dr.Jit survives a fork), ``workers`` defaulting to
  the machine's cores; each worker gets cores / workers threads for Dr.Jit.
* :class:`RayExecutor` — ``--executor ray --address ADDRESS``: tasks on an
  existing Ray cluster (``pip install .[ray]``); ``ADDRESS`` ``local`` starts
  an in-process instance with ``workers`` CPUs. Tasks that declare
  ``gpu=True`` ask Ray for one GPU when the cluster has any (Mitsuba
  ``cuda_ad_rgb``, NVIDIA EGL for the fast path); Ray retries a task whose
  worker died (``max_retries``).

Workers keep per-process caches (a Mitsuba scene, a GL context and its
precomputations) keyed by what they depend on, so the passes of one image set
up once per worker.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Iterator

EXECUTORS = ("local", "ray")


@dataclass(frozen=True)
class Task:
    """One unit of work: ``fn(*args)``, picklable, identified by ``key``."""

    key: str
    fn: Callable
    args: tuple = ()
    gpu: bool = False
    """Whether the task can use a GPU (a Ray worker with one gets it)."""


class InlineExecutor:
    """Runs tasks here, in order."""

    name = "inline"
    workers = 1
    threads = None
    """Threads a task may give Dr.Jit (None: its default, all cores)."""

    def run(self, tasks: list[Task]) -> Iterator[tuple[Task, Any]]:
        for t in tasks:
            yield t, t.fn(*t.args)

    def describe(self) -> dict:
        return {"executor": self.name, "workers": 1}

    def close(self, abort: bool = False) -> None:
        pass


class LocalExecutor:
    """A pool of ``workers`` spawned processes; a task whose worker dies is retried in a fresh pool."""

    name = "local"

    def __init__(self, workers: int | None = None, retries: int = 2):
        cores = os.cpu_count() or 1
        self.workers = max(1, min(workers or cores, 256))
        self.threads = max(1, cores // self.workers)
        """Threads a task may give Dr.Jit: the pool's workers share the machine's cores."""
        self.retries = retries
        self._pool = None

    def _new_pool(self):
        import multiprocessing as mp
        return ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"))

    def run(self, tasks: list[Task]) -> Iterator[tuple[Task, Any]]:
        """Yields (task, result) as tasks complete (not in order)."""
        todo = list(tasks)
        tries = {t.key: 0 for t in tasks}
        while todo:
            self._pool = self._pool or self._new_pool()
            futs = {self._pool.submit(t.fn, *t.args): t for t in todo}
            todo = []
            try:
                for f in as_completed(futs):
                    yield futs[f], f.result()
            except BrokenProcessPool:
                # a worker died (killed, out of memory): the pool is gone; what did not finish is retried
                done = {futs[f].key for f in futs if f.done() and not f.cancelled() and f.exception() is None}
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
                for t in futs.values():
                    if t.key in done:
                        continue
                    tries[t.key] += 1
                    if tries[t.key] > self.retries:
                        raise RuntimeError(f"task {t.key}: its worker died {tries[t.key]} times") from None
                    print(f"task {t.key}: its worker died; retrying", file=sys.stderr)
                    todo.append(t)

    def describe(self) -> dict:
        return {"executor": self.name, "workers": self.workers, "threads_per_worker": self.threads}

    def close(self, abort: bool = False) -> None:
        """Shut the pool down once its tasks are done; ``abort`` (the run was interrupted or failed): cancel
        what has not started and end the workers now, so none goes on computing for a run that is over."""
        if self._pool is None:
            return
        if not abort:
            self._pool.shutdown()  # an interrupt while it waits leaves the pool here for the abort
            self._pool = None
            return
        pool, self._pool = self._pool, None
        workers = list((getattr(pool, "_processes", None) or {}).values())  # no public handle before 3.14
        pool.shutdown(wait=False, cancel_futures=True)
        for w in workers:
            w.terminate()
        for w in workers:
            w.join(5)


class RayExecutor:
    """Tasks on a Ray cluster (``address``: ``auto``, ``ray://HOST:PORT``, or ``local`` for an in-process
    instance with ``workers`` CPUs)."""

    name = "ray"
    threads = 1
    """Threads a task gives Dr.Jit: one per Ray CPU."""

    def __init__(self, address: str = "local", workers: int | None = None, retries: int = 2):
        try:
            import ray
        except ImportError:
            raise RuntimeError("--executor ray needs Ray: pip install '.[ray]' (or pip install ray)") from None
        self.ray = ray
        self.retries = retries
        if not ray.is_initialized():
            if address == "local":
                ray.init(num_cpus=workers or (os.cpu_count() or 1), include_dashboard=False,
                         log_to_driver=False, configure_logging=False)
            else:
                ray.init(address=address, log_to_driver=False)
        res = ray.cluster_resources()
        self.workers = int(res.get("CPU", 1))
        self.gpus = int(res.get("GPU", 0))
        self.address = address
        self._pending: list = []

    def run(self, tasks: list[Task]) -> Iterator[tuple[Task, Any]]:
        ray = self.ray
        refs = {}
        for t in tasks:
            opts = {"max_retries": self.retries, "num_cpus": 1}
            if t.gpu and self.gpus:
                opts["num_gpus"] = 1
            refs[_remote(ray).options(**opts).remote(t.fn, t.args)] = t
        self._pending = list(refs)
        while self._pending:
            ready, self._pending = ray.wait(self._pending, num_returns=1)
            for r in ready:
                yield refs[r], ray.get(r)

    def describe(self) -> dict:
        return {"executor": self.name, "address": self.address, "workers": self.workers, "gpus": self.gpus}

    def close(self, abort: bool = False) -> None:
        """The cluster outlives the run; ``abort``: cancel the run's unfinished tasks (``ray.cancel`` with
        ``force``, which ends a running task's worker), so none goes on computing for a run that is over."""
        pending, self._pending = self._pending, []
        if abort:
            for ref in pending:
                self.ray.cancel(ref, force=True)


_REMOTE = None


def _call(fn, args):
    return fn(*args)


def _remote(ray):
    global _REMOTE
    if _REMOTE is None:
        _REMOTE = ray.remote(_call)
    return _REMOTE


def make_executor(name: str | None, address: str | None = None, workers: int | None = None):
    """The executor of a CLI run: ``None``/'inline', 'local' or 'ray' (``address`` required for ray)."""
    if name in (None, "inline"):
        return InlineExecutor()
    if name == "local":
        return LocalExecutor(workers)
    if name == "ray":
        if not address:
            raise ValueError("--executor ray needs --address ADDRESS (a Ray cluster, e.g. auto or ray://head:10001; "
                             "'local' starts one in this process)")
        return RayExecutor(address, workers)
    raise ValueError(f"--executor {name!r}: must be one of {', '.join(EXECUTORS)}")

