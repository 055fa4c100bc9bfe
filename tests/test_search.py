"""The search machinery: GA operators, CMA-ES, lockstep runs, seeds and where evaluations run.

Most tests run against a cheap stand-in problem (a scaled quadratic with a feasible ball), so
they check the search itself; the real certificate is used where the brief demands it (local
process pool vs Dask, and a short design that must certify).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np
import pytest
from support_ga import encode

from designer import ga
from designer.evaluator import Evaluations, Evaluator
from designer.gains import paper_gains
from designer.search import (
    FEEDBACK_C,
    CMAESRun,
    DesignCase,
    FastSettings,
    Progress,
    design,
    start_gains,
)
from suite.cluster import TaskRunner
from suite.errors import ClusterError

# Binomial tolerance: 5 standard deviations keeps the statistical tests from flaking
# (two-sided p ~ 6e-7) while still catching an operator that is off by a few percent.
SIGMAS = 5.0
QUIET = Progress(enabled=False)


# ---------------------------------------------------------------- stand-in problem


@dataclass(frozen=True)
class _StandInCertificate:
    is_feasible: bool
    gamma1: float
    beta: float
    gamma2: float = 1.0
    status: str = "stand-in"
    numpy_margin: float = 0.0
    solve_time_s: float = 0.0

    def to_json_dict(self) -> dict:
        return {"certified": self.is_feasible, "gamma1": self.gamma1 if self.is_feasible
                else "inf", "beta": self.beta, "status": self.status}


class _QuadraticProblem:
    """gamma1 = floor + |(K - K*) / s|^2, feasible within `radius`; beta = distance - radius."""

    def __init__(self, optimum: np.ndarray, scale: float, radius: float):
        self.optimum, self.scale, self.radius = optimum, scale, radius

    def evaluate(self, K: np.ndarray) -> _StandInCertificate:
        distance = float(np.linalg.norm((np.asarray(K) - self.optimum) / self.scale))
        beta = distance - self.radius
        if beta < 0:
            return _StandInCertificate(True, 11.0 + distance ** 2, beta)
        return _StandInCertificate(False, math.inf, beta)


@dataclass(frozen=True)
class QuadraticFactory:
    """Picklable, hashable recipe of the stand-in (what a worker builds once)."""

    optimum: tuple[tuple[float, ...], ...]
    scale: float = 1000.0
    radius: float = 3.0

    @property
    def n_vertices(self) -> int:
        return len(self.optimum)

    @property
    def n_measurements(self) -> int:
        return len(self.optimum[0])

    def build(self) -> _QuadraticProblem:
        return _QuadraticProblem(np.array(self.optimum), self.scale, self.radius)


def _factory_near(feedback: str, *, shift: float = 300.0) -> QuadraticFactory:
    """Optimum a little away from the published gains, so the fast search must move."""
    K = paper_gains(feedback).K + shift
    return QuadraticFactory(optimum=tuple(map(tuple, K)))


# ---------------------------------------------------------------- encoding


def test_decode_encode_round_trip_on_the_grid():
    rng = np.random.default_rng(1)
    bits = 12
    chromosomes = rng.integers(0, 2, size=(50, 3 * bits), dtype=np.uint8)
    coding = dict(gain_min=-1e4, gain_max=1e4, bits_per_gain=bits)
    gains = ga.decode(chromosomes, n_genes=3, **coding)
    np.testing.assert_array_equal(encode(gains, **coding), chromosomes)


def test_encode_is_nearest_grid_point_and_ends_map_to_bounds():
    coding = dict(gain_min=-1e4, gain_max=1e4, bits_per_gain=ga.BITS_PER_GAIN)
    step = 2e4 / (2 ** ga.BITS_PER_GAIN - 1)
    K = paper_gains("state").K.reshape(1, -1)
    back = ga.decode(encode(K, **coding), n_genes=K.size, **coding)
    assert np.max(np.abs(back - K)) <= step / 2 + 1e-9
    ends = np.array([[0] * ga.BITS_PER_GAIN + [1] * ga.BITS_PER_GAIN], dtype=np.uint8)
    np.testing.assert_allclose(ga.decode(ends, n_genes=2, **coding), [[-1e4, 1e4]])


# ---------------------------------------------------------------- operators


def _within(observed: float, p: float, n: int) -> bool:
    return abs(observed - p) <= SIGMAS * math.sqrt(p * (1 - p) / n)


def test_uniform_crossover_rate_and_bit_swap_rate():
    rng = np.random.default_rng(2)
    n_pairs, n_bits = 20_000, 40
    parents = np.zeros((2 * n_pairs, n_bits), dtype=np.uint8)
    parents[1::2] = 1  # each pair: all zeros with all ones, so any swap is visible
    children = ga.uniform_crossover(parents, probability=0.8, rng=rng)
    first = children[0::2]
    crossed = first.any(axis=1)  # a crossed pair of 40 bits has no swap with p = 2^-40
    assert _within(crossed.mean(), 0.8, n_pairs)
    swapped = first[crossed].mean()
    assert _within(swapped, 0.5, int(crossed.sum()) * n_bits)
    # Crossover only swaps: every column still has one 0 and one 1 per pair.
    np.testing.assert_array_equal(children[0::2] + children[1::2], 1)


def test_bit_mutation_rate():
    rng = np.random.default_rng(3)
    chromosomes = rng.integers(0, 2, size=(2000, 80), dtype=np.uint8)
    mutated = ga.bit_mutation(chromosomes, probability=0.02, rng=rng)
    assert _within(float(np.mean(mutated != chromosomes)), 0.02, chromosomes.size)
    assert set(np.unique(mutated)) <= {0, 1}


def test_rank_fitness_is_linear_in_rank_best_first():
    objective = np.array([5.0, 1.0, 3.0, 1e6 + 0.1, 1e6 + 0.01])
    fitness = ga.rank_fitness(objective)
    np.testing.assert_allclose(fitness, [1.0, 2.0, 1.5, 0.0, 0.5])


def test_tournament_prefers_the_fitter():
    rng = np.random.default_rng(4)
    fitness = ga.rank_fitness(np.arange(80.0))  # index 0 best
    chosen = ga.tournament_select(fitness, 40_000, tournament_size=2, rng=rng)
    # Binary tournament: rank r of N (0 = best) wins with probability (2(N-r)-1)/N^2.
    assert _within(np.mean(chosen == 0), 159 / 6400, 40_000)
    assert _within(np.mean(chosen == 79), 1 / 6400, 40_000)


def test_objective_ranks_every_feasible_gain_before_infeasible_ones_by_beta():
    ev = Evaluations(is_feasible=np.array([True, False, False, True, False]),
                     gamma1=np.array([40.0, np.inf, np.inf, 12.0, np.inf]),
                     beta=np.array([-1.0, 0.5, 0.01, -2.0, np.nan]))
    objective = ga.objective_value(ev)
    assert list(np.argsort(objective)) == [3, 0, 2, 1, 4]
    assert objective[0] == 40.0 and objective[2] == ga.INFEASIBLE_OBJECTIVE + 0.01


def test_elitist_reinsertion_keeps_the_best_parents():
    parents = np.arange(12, dtype=np.uint8).reshape(6, 2)
    parent_objective = np.array([5.0, 0.5, 9.0, 0.1, 7.0, 3.0])
    offspring = np.full((4, 2), 99, dtype=np.uint8)
    population, objective = ga.elitist_reinsertion(
        parents, parent_objective, offspring, np.full(4, 1.0), n_elite=2)
    np.testing.assert_array_equal(population[:2], parents[[3, 1]])
    np.testing.assert_array_equal(objective, [0.1, 0.5, 1, 1, 1, 1])


def test_ga_run_never_loses_its_best_and_finds_the_feasible_region():
    factory = QuadraticFactory(optimum=((2000.0, -3000.0), (-4000.0, 1000.0)), radius=2.0)
    problem = factory.build()
    settings = ga.GASettings(population=30, generations=40)
    run = ga.GARun(settings, n_genes=4, rng=np.random.default_rng(5))
    best = []
    for _ in range(settings.generations):
        gains = run.ask()
        rows = [problem.evaluate(g.reshape(2, 2)) for g in gains]
        run.tell(ga.objective_value(Evaluations(
            np.array([r.is_feasible for r in rows]), np.array([r.gamma1 for r in rows]),
            np.array([r.beta for r in rows]))))
        best.append(run.objective.min())
    assert all(b1 <= b0 for b0, b1 in zip(best, best[1:], strict=False))  # elitism
    assert best[-1] < 11.0 + 4.0  # feasible (inside the ball of radius 2)


@pytest.mark.parametrize("bad", [dict(population=1), dict(generations=0), dict(runs=0),
                                 dict(population=2.5), dict(crossover_probability=1.5),
                                 dict(mutation_probability=-0.1), dict(gain_min=1.0, gain_max=0.0),
                                 dict(population=True)])
def test_nonsense_ga_settings_are_refused_naming_the_value(bad):
    with pytest.raises(ga.SettingsError, match=repr(next(iter(bad.values())))):
        ga.GASettings(**bad)


# ---------------------------------------------------------------- CMA-ES


def test_cmaes_converges_on_a_quadratic():
    optimum = np.array([1.0, -2.0, 0.5, 3.0])
    run = CMAESRun(np.zeros(4), np.ones(4), settings=FastSettings(), rng=np.random.default_rng(6))
    for _ in range(150):
        x = run.ask()
        run.tell(np.sum((x - optimum) ** 2, axis=1))
    np.testing.assert_allclose(run.start + run.mean * run.scale, optimum, atol=1e-4)


# ---------------------------------------------------------------- design on the stand-in


def _design(feedback: str, *, method: str, seed: int, n_workers: int = 1, settings=None):
    case = DesignCase(C=FEEDBACK_C[feedback])
    with TaskRunner(n_workers=n_workers) as runner:
        return design(case, method=method, settings=settings, seed=seed, runner=runner,
                      factory=_factory_near(feedback), progress=QUIET)


@pytest.mark.parametrize("method,settings", [
    ("ga", ga.GASettings(population=12, generations=6, runs=3)),
    ("fast", FastSettings(iterations=15, runs=2)),
])
def test_same_seed_same_gains_twice_and_other_seed_other_gains(method, settings):
    first = _design("output", method=method, seed=11, settings=settings)
    second = _design("output", method=method, seed=11, settings=settings)
    other = _design("output", method=method, seed=12, settings=settings)
    np.testing.assert_array_equal(first.gains.K, second.gains.K)
    assert first.gains.extra["evaluations"] == second.gains.extra["evaluations"]
    assert not np.array_equal(first.gains.K, other.gains.K)


def test_process_pool_gives_the_serial_result():
    settings = ga.GASettings(population=10, generations=4, runs=2)
    serial = _design("output", method="ga", seed=3, settings=settings)
    pooled = _design("output", method="ga", seed=3, settings=settings, n_workers=2)
    np.testing.assert_array_equal(serial.gains.K, pooled.gains.K)
    assert pooled.gains.extra["executor"] == "process pool, 2 workers"


def test_fast_search_improves_on_its_start_and_records_provenance():
    result = _design("state", method="fast", seed=0, settings=FastSettings(iterations=60))
    start = paper_gains("state").K
    start_gamma1 = _factory_near("state").build().evaluate(start).gamma1
    assert result.is_feasible and result.gamma1 < start_gamma1
    extra = result.gains.extra
    for key in ("gamma1", "gamma2", "delay_bound_s", "seed", "method", "settings",
                "mass_range_kg", "certificate", "versions", "wall_time_s", "evaluations"):
        assert key in extra, key
    assert extra["method"] == "fast" and extra["mass_range_kg"] == [256.0, 384.0]
    assert result.gains.vertex_sprung_mass_kg == (384.0, 256.0)


def test_evaluator_caches_repeated_gains():
    evaluator = Evaluator(_factory_near("output"))
    gains = np.tile(paper_gains("output").K.reshape(1, -1), (5, 1))
    evaluator(gains)
    evaluator(gains[:2])
    assert evaluator.evaluations == 1 and evaluator.requests == 7


def test_a_full_cache_is_emptied_and_answers_stay_the_same():
    evaluator = Evaluator(_factory_near("output"), max_cached=3)
    rng = np.random.default_rng(9)
    gains = paper_gains("output").K.reshape(1, -1) + 100 * rng.standard_normal((4, 4))
    first = evaluator(gains[:2])
    evaluator(gains[2:])  # 2 + 2 > 3: emptied, then holds gains[2:]
    again = evaluator(gains[:2])
    assert evaluator.evaluations == 6
    np.testing.assert_array_equal(first.gamma1, again.gamma1)


def test_start_for_a_user_C_is_the_projection_of_the_state_gains():
    C = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))
    K, source = start_gains(DesignCase(C=C))
    np.testing.assert_allclose(K, paper_gains("state").K[:, :3])
    assert "least squares" in source


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("ci,stream,lines", [
    ("1", _Terminal(), 5),  # CI set: 1, 25, 50, 75, 100
    ("", io.StringIO(), 5),  # not a TTY (a log file)
    ("", _Terminal(), 100),  # a person watching: every iteration
])
def test_progress_is_quiet_in_ci_and_logs(ci, stream, lines, monkeypatch):
    monkeypatch.setenv("CI", ci)
    progress = Progress(stream)
    for i in range(1, 101):
        progress.iteration(i, 100, "x")
    assert len(stream.getvalue().splitlines()) == lines


# ---------------------------------------------------------------- real certificate, Dask


def test_a_certificate_depends_only_on_its_gains_not_on_what_was_evaluated_before():
    """The contract reproducibility across executors rests on: two fresh problems that see
    the same gains in opposite orders return bit-identical results (a solver that keeps the
    first data's equilibration, as Clarabel's update path does with equilibration on, would
    break it in about the 6th digit)."""
    lmi = pytest.importorskip("designer.lmi")
    K0 = paper_gains("state").K
    rng = np.random.default_rng(8)
    Ks = [K0 * (1 + 0.05 * rng.standard_normal(K0.shape)) for _ in range(3)] + [3 * K0, -K0]
    spec = DesignCase().problem_spec()
    first, second = spec.build(), spec.build()
    forward = [first.evaluate(K) for K in Ks]
    backward = [second.evaluate(K) for K in Ks[::-1]][::-1]
    assert {c.status for c in forward} >= {lmi.STATUS_OPTIMAL, lmi.STATUS_INFEASIBLE}
    for a, b in zip(forward, backward, strict=True):
        assert (a.gamma1, a.beta, a.status) == (b.gamma1, b.beta, b.status)


def test_local_dask_cluster_gives_the_local_pool_result():
    """Same seed, same gains: a local process pool and a 2-worker Dask cluster (real
    certificate, paper's output feedback, a small GA so the test is short)."""
    pytest.importorskip("designer.lmi")
    distributed = pytest.importorskip("distributed")
    case = DesignCase(C=FEEDBACK_C["output"])
    settings = ga.GASettings(population=8, generations=3, runs=2)
    local = design(case, method="ga", settings=settings, seed=21, n_workers=2, progress=QUIET)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        on_dask = design(case, method="ga", settings=settings, seed=21,
                         scheduler=cluster.scheduler_address, progress=QUIET)
    np.testing.assert_array_equal(local.gains.K, on_dask.gains.K)
    assert local.gains.extra["evaluations"] == on_dask.gains.extra["evaluations"]
    assert local.gains.extra["best_objective_per_iteration"] == \
        on_dask.gains.extra["best_objective_per_iteration"]
    assert on_dask.gains.extra["executor"].startswith("dask")


def test_unreachable_scheduler_is_a_clear_error():
    pytest.importorskip("distributed")
    with pytest.raises(ClusterError, match="tcp://127.0.0.1:1"):
        design(DesignCase(C=FEEDBACK_C["output"]), scheduler="tcp://127.0.0.1:1",
               factory=_factory_near("output"), progress=QUIET)
