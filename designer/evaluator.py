"""Certificate evaluations for the searches, run wherever a `suite.cluster.TaskRunner` runs
its tasks: in this process, on a local process pool or on a Dask cluster.

A search hands a batch of gains (M, N*n) to an `Evaluator`; it skips gains it has already
evaluated (elites, duplicates), splits the rest into chunks and sends each chunk as a task
with the small picklable `ProblemSpec` of its problem. Each process builds that problem once
(a per-process cache) and then only evaluates. Results come back in task order, so a search
gives the same answer wherever it runs as long as one evaluation depends only on its gains.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from designer.parameters import QuarterCar
from suite.cluster import TaskRunner, call

# Chunks per worker and batch: many small chunks balance the very uneven solve times
# (pre-screened gains ~0 ms, certified ~45 ms, LMI-infeasible ~125 ms: two SDPs) across the
# workers before the batch's barrier; a task costs well under 1 ms of overhead in a pool.
_CHUNKS_PER_WORKER = 16
# The evaluator's cache (elites, clones) holds at most this many results, ~0.3 kB each: a
# 50-run paper-sized GA (1.2 million evaluations) would otherwise keep ~0.4 GB.
_MAX_CACHED_EVALUATIONS = 200_000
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
    """The certificate problem of one design case (hashable, picklable): designer.lmi's for a
    constant delay, designer.varying_delay's for delay_variation "fast" or "rate:MU" (each
    worker builds its own from this recipe; the compiled problems are never pickled).

    C is stored as nested tuples (n x 4); vertex masses in the vertex convention of
    designer.model (heaviest first).
    """

    car: QuarterCar
    vertex_sprung_mass_kg: tuple[float, ...]
    C: tuple[tuple[float, ...], ...]
    delay_bound_s: float
    gamma2: float
    delay_variation: str = "constant"

    @property
    def n_vertices(self) -> int:
        return len(self.vertex_sprung_mass_kg)

    @property
    def n_measurements(self) -> int:
        return len(self.C)

    def build(self) -> Problem:
        from designer.lmi import CertificateProblem

        if self.delay_variation != "constant":
            from designer.varying_delay import VaryingDelayProblem

            return VaryingDelayProblem(self.car, self.vertex_sprung_mass_kg, np.array(self.C),
                                       delay_bound_s=self.delay_bound_s, gamma2=self.gamma2,
                                       variation=self.delay_variation)
        return CertificateProblem(self.car, self.vertex_sprung_mass_kg, np.array(self.C),
                                  delay_bound_s=self.delay_bound_s, gamma2=self.gamma2)


def _evaluate_rows(problem: Problem, gains: np.ndarray, *, n_vertices: int,
                   n_measurements: int) -> np.ndarray:
    """Evaluate gains (M, N*n) -> rows (M, 3) of [is_feasible, gamma1, beta]."""
    rows = np.empty((gains.shape[0], 3))
    for i, flat in enumerate(gains):
        cert = problem.evaluate(np.asarray(flat, dtype=float).reshape(n_vertices, n_measurements))
        rows[i] = (float(bool(cert.is_feasible)), float(cert.gamma1), float(cert.beta))
    return rows


def _certificate_dict(problem: Problem, K: np.ndarray) -> dict[str, Any]:
    """The certificate of gains K (N, n) in its own JSON form (`Certificate.to_json_dict`:
    "certified", "gamma1", "beta", "status", "numpy_margin", ...)."""
    return problem.evaluate(np.asarray(K, dtype=float)).to_json_dict()


# ------------------------------------------------------------ worker-side state

_WORKER_PROBLEMS: dict[Any, Problem] = {}


def _problem_for(factory: ProblemFactory) -> Problem:
    """The problem of `factory` in this process, built on first use."""
    problem = _WORKER_PROBLEMS.get(factory)
    if problem is None:
        problem = _WORKER_PROBLEMS[factory] = factory.build()
    return problem


def _certificate_for(factory: ProblemFactory, K: np.ndarray) -> dict[str, Any]:
    """Task for a cluster: the full certificate of K on this worker's problem."""
    return _certificate_dict(_problem_for(factory), K)


def _evaluate_chunk(factory: ProblemFactory, gains: np.ndarray) -> np.ndarray:
    """Task for a cluster: evaluate a chunk on this worker's (cached) problem."""
    return _evaluate_rows(_problem_for(factory), gains, n_vertices=factory.n_vertices,
                          n_measurements=factory.n_measurements)


# ------------------------------------------------------------ the evaluator


class Evaluator:
    """Batch evaluation of the problem of `factory` on `runner` (default: in this process),
    with a cache keyed by the exact gains, and counters.

    `evaluations` counts certificate evaluations actually run (cache misses);
    `requests` counts gains asked for. The cache is emptied when it holds `max_cached`
    results; that costs re-evaluations, never a different answer (an evaluation depends only
    on its gains). The runner is the caller's to close.
    """

    def __init__(self, factory: ProblemFactory, runner: TaskRunner | None = None, *,
                 max_cached: int = _MAX_CACHED_EVALUATIONS):
        self.factory = factory
        self.runner = runner if runner is not None else TaskRunner(n_workers=1)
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
            n_chunks = min(len(todo), self.runner.n_workers * _CHUNKS_PER_WORKER)
            tasks = [(_evaluate_chunk, {"factory": self.factory, "gains": chunk})
                     for chunk in np.array_split(todo, n_chunks)]
            rows = np.concatenate(self.runner.map(call, tasks))
            if len(self._cache) + len(rows) > self.max_cached:
                self._cache.clear()
            self._cache.update(zip(missing, rows, strict=True))
            self.evaluations += len(todo)
            self.busy_s += time.perf_counter() - start
        return Evaluations.from_rows(np.array([self._cache[k] for k in keys]))

    def certificate(self, K: np.ndarray) -> dict[str, Any]:
        """The full certificate of gains K (N, n), as `_certificate_dict` gives it."""
        return self.runner.map(call, [(_certificate_for, {"factory": self.factory, "K": K})])[0]


def evaluations_per_second(evaluator: Evaluator) -> float:
    """Certificate evaluations per second of busy time so far (nan before any)."""
    return evaluator.evaluations / evaluator.busy_s if evaluator.busy_s > 0 else math.nan
