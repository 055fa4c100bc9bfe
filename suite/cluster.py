"""Where independent tasks run: in this process, on a local process pool, or on a Dask
cluster given by its scheduler address; results always come back in task order.

A task is a picklable module-level function applied to one picklable argument. The sweeps
of `validate` (report, envelope, compare) split their work into such tasks (one bump, one
slice of the random roads); the same split runs everywhere, so a run on Dask gives the
numbers of the local run. Dask is optional (`pip install .[dask]`) and imported only when a
scheduler address is given. The searches of `designer` (designer.evaluator) run their
certificate evaluations as such tasks too.

Local worker processes come from `process_pool` (every local pool of the suite): they leave
SIGINT, SIGTERM and SIGHUP to the parent and exit as soon as the parent is gone, however it
ended (`suite.signals.detach_worker`). `close_pool` ends them: after the running tasks, or at
once when the results are no longer wanted (an interrupt: the tasks compute, they write
nothing).
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import os
import re
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from suite import signals
from suite.errors import ClusterError, InputError

# A scheduler that does not answer within this time is reported as unreachable (exit 2)
# rather than leaving the command waiting; a live scheduler on a network answers in
# milliseconds, so a few seconds is generous.
_DASK_CONNECT_TIMEOUT_S = 3.0
# Workers ended at once (`close_pool(..., now=True)`) are waited for this long at most [s].
_WORKER_EXIT_TIMEOUT_S = 5.0
# What `--scheduler` accepts: a Dask comm address with a host and a port.
_SCHEDULER_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


def check_scheduler_address(address: str) -> str:
    """Refuse a scheduler address that is not tcp://HOST:PORT (or tls://), before any work."""
    match = _SCHEDULER_ADDRESS.match(address or "")
    if not match or not 0 < int(match.group(3)) < 65536:
        raise ClusterError(f"--scheduler {address!r} is not a Dask scheduler address of the "
                           f"form tcp://HOST:PORT (port 1-65535)")
    return address


@contextlib.contextmanager
def _quiet_dask_logs() -> Iterator[None]:
    """Dask logs a connection failure with a traceback before raising it; the raised error is
    reported in one line instead."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _connect(address: str, *, timeout_s: float = _DASK_CONNECT_TIMEOUT_S):
    """A `distributed.Client` of the scheduler at `address`, or ClusterError in one line."""
    try:
        from distributed import Client
    except ImportError:
        raise ClusterError("--scheduler needs the optional Dask dependency: "
                           "pip install 'suspension-validation[dask]'") from None
    check_scheduler_address(address)
    try:
        with _quiet_dask_logs():
            return Client(address, set_as_default=False, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"cannot reach the Dask scheduler {address!r}: "
                           f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                           ) from None


def call(task: tuple[Callable[..., Any], dict[str, Any]]) -> Any:
    """A task of keyword arguments: call((function, kwargs)) is function(**kwargs)."""
    function, kwargs = task
    return function(**kwargs)


def run_tasks(runner: TaskRunner | None, function: Callable[..., Any],
              kwargs_list: Sequence[dict[str, Any]], *,
              progress: Callable[[str], None] | None = None, what: str = "tasks") -> list[Any]:
    """[function(**kw) for kw in kwargs_list] on `runner` (None: in this process), in order,
    with a progress line per completed task."""
    tasks = [(function, kw) for kw in kwargs_list]
    if runner is None:
        out = []
        for k, task in enumerate(tasks, 1):
            out.append(call(task))
            if progress and len(tasks) > 1:
                progress(f"{what}: {k} of {len(tasks)} done (in this process)")
        return out
    return runner.map(call, tasks, progress=progress, what=what)


def _start_worker(parent_pid: int, initializer: Callable[..., Any] | None,
                  initargs: tuple[Any, ...]) -> None:
    signals.detach_worker(parent_pid)
    if initializer is not None:
        initializer(*initargs)


def process_pool(n_workers: int, *, initializer: Callable[..., Any] | None = None,
                 initargs: tuple[Any, ...] = (), mp_context: Any = None) -> ProcessPoolExecutor:
    """A ProcessPoolExecutor of `n_workers` whose workers leave the interrupts to this process
    and end with it (`suite.signals.detach_worker`), then run `initializer(*initargs)`."""
    return ProcessPoolExecutor(max_workers=n_workers, mp_context=mp_context,
                               initializer=_start_worker,
                               initargs=(os.getpid(), initializer, tuple(initargs)))


def close_pool(pool: ProcessPoolExecutor, *, now: bool = False) -> None:
    """Shut `pool` down: its queued tasks are dropped; the running ones are waited for, or,
    with `now` (an interrupt: their results are no longer wanted), the workers are killed and
    reaped at once (they ignore SIGTERM, see `process_pool`)."""
    if not now:
        pool.shutdown(wait=True, cancel_futures=True)
        return
    workers = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)  # shutdown forgets it
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers:
        with contextlib.suppress(OSError, ValueError):
            process.kill()
    deadline = time.monotonic() + _WORKER_EXIT_TIMEOUT_S
    for process in workers:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            process.join(max(0.0, deadline - time.monotonic()))
    if manager is not None:
        # The pool's manager thread sees the workers gone and closes its wake-up pipe; until
        # it has, the interpreter's exit hook may write to that pipe as it closes (a traceback
        # at exit, Python 3.11).
        with contextlib.suppress(RuntimeError):  # interrupted before the thread started
            manager.join(max(0.0, deadline - time.monotonic()))


class TaskRunner:
    """Runs `map(function, arguments)` serially (`n_workers` 1), on a local process pool, or
    on Dask (`scheduler`); use as a context manager, or call `close`."""

    def __init__(self, *, scheduler: str | None = None, n_workers: int | None = None):
        self._pool = self._client = None
        self._abandoned = False  # a map was interrupted: its running tasks are not wanted
        if scheduler:
            self._client = _connect(scheduler)
            self.n_workers = max(1, sum(self._client.nthreads().values()))
            self.description = f"dask {scheduler}, {self.n_workers} worker threads"
        else:
            self.n_workers = int(n_workers or os.cpu_count() or 1)
            if self.n_workers < 1:
                raise InputError(f"--workers must be >= 1, got {n_workers}")
            self.description = ("in this process" if self.n_workers == 1
                                else f"process pool, {self.n_workers} workers")

    @property
    def is_serial(self) -> bool:
        return self._client is None and self.n_workers == 1

    def map(self, function: Callable[[Any], Any], arguments: Sequence[Any], *,
            progress: Callable[[str], None] | None = None, what: str = "tasks") -> list[Any]:
        """[function(a) for a in arguments], run where this runner runs, in order; with
        `progress`, one line as each task completes (in this process)."""
        arguments = list(arguments)
        n = len(arguments)

        def done(k: int) -> None:
            if progress and n > 1:
                progress(f"{what}: {k} of {n} done ({self.description})")

        if self._client is None and (self.is_serial or n <= 1):
            out = []
            for k, a in enumerate(arguments, 1):
                out.append(function(a))
                done(k)
            return out
        if self._client is not None:
            futures = self._client.map(function, arguments, pure=False)
            counter = itertools.count(1)
            for f in futures:  # called in Dask's callback thread as each task ends
                f.add_done_callback(lambda _f: done(next(counter)))
            try:
                return self._client.gather(futures)
            except BaseException:
                self._client.cancel(futures)
                raise
        if self._pool is None:
            self._pool = process_pool(self.n_workers)
        futures = []
        try:  # an interrupt may come while submitting (the first submit starts the workers)
            for a in arguments:
                futures.append(self._pool.submit(function, a))
            for k, future in enumerate(as_completed(futures), 1):
                future.result()  # raise a task's error at once
                done(k)
            return [f.result() for f in futures]
        except BaseException:  # an interrupt or a failed task: drop the queued work at once
            for f in futures:
                f.cancel()
            self._abandoned = True
            raise

    def close(self) -> None:
        if self._pool is not None:
            close_pool(self._pool, now=self._abandoned)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> TaskRunner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


