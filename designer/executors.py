"""Where certificate evaluations run: in this process, a local process pool, or Dask.

A search hands a batch of gains (M, N*n) to an `Evaluator`; it skips gains it has already
evaluated (elites, duplicates), splits the rest into chunks and sends the chunks to an
executor. Each worker process builds the certificate problem once from a small picklable
`ProblemSpec` (a process-pool initializer, or a per-process cache on Dask workers) and then
only receives gains. Results come back in input order, so a search gives the same answer on
every executor as long as one evaluation depends only on its gains.

Dask is optional: it is imported only by `DaskExecutor` (`pip install .[dask]`), which
connects through `suite.cluster`.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from designer.errors import ExecutorError
from designer.parameters import QuarterCar
from suite import cluster

# Chunks per worker and batch: many small chunks balance the very uneven solve times
# (pre-screened gains ~0 ms, certified ~45 ms, LMI-infeasible ~125 ms: two SDPs) across the
# workers before the batch's barrier; a task costs well under 1 ms of overhead in a pool.
CHUNKS_PER_WORKER = 16
# The evaluator's cache (elites, clones) holds at most this many results, ~0.3 kB each: a
# 50-run paper-sized GA (1.2 million evaluations) would otherwise keep ~0.4 GB.
MAX_CACHED_EVALUATIONS = 200_000
@dataclass(frozen=True)
class Evaluations:
    """Certificate results of a batch of M gains: is_feasible (M,) bool, gamma1 (M,)
    (inf where infeasible), beta (M,) (the paper's closeness; < 0 feasible, > 0 not)."""

    is_feasible: np.ndarray
    gamma1: np.ndarray
    beta: np.ndarray

    def take(self, index: Any) -> Evaluations:
        return Evaluations(self.is_feasible[index], self.gamma1[index], self.beta[index])

    @staticmethod
    def from_rows(rows: np.ndarray) -> Evaluations:
        rows = np.asarray(rows, dtype=float).reshape(-1, 3)
        return Evaluations(rows[:, 0] > 0.5, rows[:, 1].copy(), rows[:, 2].copy())


class Problem(Protocol):
    """What a worker evaluates gains on: `evaluate(K)` returns a certificate."""

    def evaluate(self, K: np.ndarray) -> Any: ...


class ProblemFactory(Protocol):
    """Picklable and hashable recipe for the problem a worker evaluates gains on."""

    n_vertices: int
    n_measurements: int

    def build(self) -> Problem: ...


@dataclass(frozen=True)
class ProblemSpec:
    """The certificate problem of designer.lmi for one design case (hashable, picklable).

    C is stored as nested tuples (n x 4); vertex masses in the vertex convention of
    designer.model (heaviest first).
    """

    car: QuarterCar
    vertex_sprung_mass_kg: tuple[float, ...]
    C: tuple[tuple[float, ...], ...]
    delay_bound_s: float
    gamma2: float

    @property
    def n_vertices(self) -> int:
        return len(self.vertex_sprung_mass_kg)

    @property
    def n_measurements(self) -> int:
        return len(self.C)

    def build(self) -> Problem:
        from designer.lmi import CertificateProblem

        return CertificateProblem(self.car, self.vertex_sprung_mass_kg, np.array(self.C),
                                  delay_bound_s=self.delay_bound_s, gamma2=self.gamma2)


def evaluate_rows(problem: Problem, gains: np.ndarray, *, n_vertices: int,
                  n_measurements: int) -> np.ndarray:
    """Evaluate gains (M, N*n) -> rows (M, 3) of [is_feasible, gamma1, beta]."""
    rows = np.empty((gains.shape[0], 3))
    for i, flat in enumerate(gains):
        cert = problem.evaluate(np.asarray(flat, dtype=float).reshape(n_vertices, n_measurements))
        rows[i] = (float(bool(cert.is_feasible)), float(cert.gamma1), float(cert.beta))
    return rows


def certificate_dict(problem: Problem, K: np.ndarray) -> dict[str, Any]:
    """The certificate of gains K (N, n) in its own JSON form (`Certificate.to_json_dict`:
    "certified", "gamma1", "beta", "status", "numpy_margin", ...)."""
    return problem.evaluate(np.asarray(K, dtype=float)).to_json_dict()


# ------------------------------------------------------------ worker-side state

_WORKER_PROBLEMS: dict[Any, Problem] = {}
_POOL_FACTORY: Any = None


def _problem_for(factory: ProblemFactory) -> Problem:
    """The problem of `factory` in this process, built on first use."""
    problem = _WORKER_PROBLEMS.get(factory)
    if problem is None:
        problem = _WORKER_PROBLEMS[factory] = factory.build()
    return problem


def _init_pool_worker(factory: ProblemFactory) -> None:
    """Process-pool initializer: build the problem once. The worker leaves the interrupts
    (Ctrl-C, SIGTERM, SIGHUP) to the parent, which then keeps its best gains instead of every
    worker dying with a traceback, and ends with it (suite.cluster.process_pool)."""
    global _POOL_FACTORY
    _POOL_FACTORY = factory
    _problem_for(factory)


def _evaluate_chunk_in_pool(gains: np.ndarray) -> np.ndarray:
    f = _POOL_FACTORY
    return evaluate_rows(_problem_for(f), gains, n_vertices=f.n_vertices,
                         n_measurements=f.n_measurements)


def _certificate_in_pool(K: np.ndarray) -> dict[str, Any]:
    return certificate_dict(_problem_for(_POOL_FACTORY), K)


def certificate_for(factory: ProblemFactory, K: np.ndarray) -> dict[str, Any]:
    """Task for a cluster: the full certificate of K on this worker's problem."""
    return certificate_dict(_problem_for(factory), K)


def evaluate_chunk(factory: ProblemFactory, gains: np.ndarray) -> np.ndarray:
    """Task for a cluster: evaluate a chunk on this worker's (cached) problem."""
    return evaluate_rows(_problem_for(factory), gains, n_vertices=factory.n_vertices,
                         n_measurements=factory.n_measurements)


# ------------------------------------------------------------ executors


class Executor(Protocol):
    """Maps chunks of gains to result rows, in order."""

    n_workers: int
    description: str

    def map_chunks(self, chunks: Sequence[np.ndarray]) -> list[np.ndarray]: ...

    def certificate(self, K: np.ndarray) -> dict[str, Any]: ...

    def close(self) -> None: ...


class SerialExecutor:
    """Everything in this process (tests, debugging, one-core machines)."""

    def __init__(self, factory: ProblemFactory):
        self.factory = factory
        self.n_workers = 1
        self.description = "serial"

    def map_chunks(self, chunks: Sequence[np.ndarray]) -> list[np.ndarray]:
        return [evaluate_chunk(self.factory, c) for c in chunks]

    def certificate(self, K: np.ndarray) -> dict[str, Any]:
        return certificate_for(self.factory, K)

    def close(self) -> None:
        pass


class LocalPoolExecutor:
    """A local process pool (suite.cluster.process_pool: its workers ignore the interrupts and
    end with this process); each worker builds the problem in its initializer. After an
    interrupted `map_chunks` the pool still serves `certificate` (the best gains so far), and
    `close` then ends the workers at once (the dropped chunks' results are not wanted);
    otherwise it waits for them to finish."""

    def __init__(self, factory: ProblemFactory, *, n_workers: int | None = None):
        self.n_workers = int(n_workers or os.cpu_count() or 1)
        self.description = f"process pool, {self.n_workers} workers"
        self._pool = cluster.process_pool(self.n_workers, initializer=_init_pool_worker,
                                          initargs=(factory,))
        self._abandoned = False  # a map_chunks was interrupted

    def map_chunks(self, chunks: Sequence[np.ndarray]) -> list[np.ndarray]:
        futures = []
        try:  # an interrupt may come while submitting (the first submit starts the workers)
            for c in chunks:
                futures.append(self._pool.submit(_evaluate_chunk_in_pool, c))
            return [f.result() for f in futures]
        except BaseException:  # an interrupt: drop the queued work so the pool is free soon
            for f in futures:
                f.cancel()
            self._abandoned = True
            raise

    def certificate(self, K: np.ndarray) -> dict[str, Any]:
        return self._pool.submit(_certificate_in_pool, K).result()

    def close(self) -> None:
        cluster.close_pool(self._pool, now=self._abandoned)


def check_scheduler_address(address: str) -> str:
    """Refuse a scheduler address that is not tcp://HOST:PORT (or tls://), before any work."""
    try:
        return cluster.check_scheduler_address(address)
    except cluster.ClusterError as exc:
        raise ExecutorError(str(exc)) from None


class DaskExecutor:
    """A Dask distributed cluster given by scheduler address (e.g. tcp://10.0.0.5:8786).

    Workers must have this package installed; each builds the problem once per process.
    """

    def __init__(self, factory: ProblemFactory, *, address: str,
                 connect_timeout_s: float = cluster.DASK_CONNECT_TIMEOUT_S):
        self.factory = factory
        try:
            self._client = cluster.connect(address, timeout_s=connect_timeout_s)
        except cluster.ClusterError as exc:
            raise ExecutorError(str(exc)) from None
        n_threads = sum(self._client.nthreads().values())
        self.n_workers = max(1, n_threads)
        self.description = f"dask {address}, {self.n_workers} worker threads"

    def map_chunks(self, chunks: Sequence[np.ndarray]) -> list[np.ndarray]:
        futures = self._client.map(evaluate_chunk, [self.factory] * len(chunks), list(chunks),
                                   pure=False)
        try:
            return self._client.gather(futures)
        except BaseException:
            self._client.cancel(futures)
            raise

    def certificate(self, K: np.ndarray) -> dict[str, Any]:
        return self._client.submit(certificate_for, self.factory, K, pure=False).result()

    def close(self) -> None:
        self._client.close()


def make_executor(factory: ProblemFactory, *, scheduler: str | None = None,
                  n_workers: int | None = None) -> Executor:
    """Dask if a scheduler address is given, serial for one worker, else a process pool."""
    if scheduler:
        return DaskExecutor(factory, address=scheduler)
    if n_workers == 1:
        return SerialExecutor(factory)
    return LocalPoolExecutor(factory, n_workers=n_workers)


# ------------------------------------------------------------ the evaluator


class Evaluator:
    """Batch evaluation with a cache keyed by the exact gains, and counters.

    `evaluations` counts certificate evaluations actually run (cache misses);
    `requests` counts gains asked for. The cache is emptied when it holds `max_cached`
    results; that costs re-evaluations, never a different answer (an evaluation depends only
    on its gains).
    """

    def __init__(self, executor: Executor, *, max_cached: int = MAX_CACHED_EVALUATIONS):
        self.executor = executor
        self.max_cached = max_cached
        self._cache: dict[bytes, np.ndarray] = {}
        self.evaluations = 0
        self.requests = 0
        self.busy_s = 0.0

    def __call__(self, gains: np.ndarray) -> Evaluations:
        gains = np.ascontiguousarray(np.asarray(gains, dtype=float))
        keys = [g.tobytes() for g in gains]
        self.requests += len(keys)
        missing: dict[bytes, np.ndarray] = {}
        for key, g in zip(keys, gains, strict=True):
            if key not in self._cache and key not in missing:
                missing[key] = g
        if missing:
            start = time.perf_counter()
            todo = np.array(list(missing.values()))
            n_chunks = min(len(todo), self.executor.n_workers * CHUNKS_PER_WORKER)
            chunks = np.array_split(todo, n_chunks)
            rows = np.concatenate(self.executor.map_chunks(chunks))
            if len(self._cache) + len(rows) > self.max_cached:
                self._cache.clear()
            self._cache.update(zip(missing, rows, strict=True))
            self.evaluations += len(todo)
            self.busy_s += time.perf_counter() - start
        return Evaluations.from_rows(np.array([self._cache[k] for k in keys]))


def evaluations_per_second(evaluator: Evaluator) -> float:
    """Certificate evaluations per second of busy time so far (nan before any)."""
    return evaluator.evaluations / evaluator.busy_s if evaluator.busy_s > 0 else math.nan
