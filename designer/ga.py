"""The paper's genetic algorithm (Section 3, Fig. 2), independent of what it optimises.

All vertices' gains are one binary chromosome: each gain is `bits_per_gain` bits of plain
binary code on a uniform grid over [gain_min, gain_max] (Section 4: [-1e4, 1e4]). One
generation ranks the population by objective (rank-based fitness), picks parents by
tournament, recombines them by uniform crossover with probability p_c per pair, flips each
bit with probability p_m, and reinserts elitistically: the best `n_elite` parents survive
unchanged and the offspring fill the rest.

The objective of a candidate is its certified gamma_1 if the LMIs are feasible, otherwise a
large value plus the paper's auxiliary closeness beta (`objective_value`), so that among
infeasible gains the ones closer to feasibility rank higher.

A run is an ask/tell object (`GARun`) that draws random numbers only from its own generator;
designer.search advances several independent runs in lockstep and evaluates the offspring of
all of them in one batch, so the result is the same whatever executor evaluates the batches.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from designer.errors import SettingsError
from designer.evaluator import Evaluations

# Section 4: "The controller parameter search space is defined as [-1e4 1e4]".
_PAPER_GAIN_BOUND = 1.0e4
# The paper does not give the code length; 20 bits put the grid at 2e4/(2^20-1) = 0.019,
# finer than the 5 significant digits of the published gains (e.g. -43.5).
BITS_PER_GAIN = 20
# Section 4: N_p = 80, p_c = 0.8, p_m = 0.02, N_g = 300; "independently run 50 times".
PAPER_POPULATION = 80
PAPER_GENERATIONS = 300
_PAPER_CROSSOVER_PROBABILITY = 0.8
_PAPER_MUTATION_PROBABILITY = 0.02
# Not given in the paper: binary tournaments and linear ranking with selective pressure 2
# are the defaults of the GA toolboxes of its time (Sheffield GA toolbox `ranking`).
_TOURNAMENT_SIZE = 2
_SELECTIVE_PRESSURE = 2.0
# Elitist reinsertion keeps this many best parents; 2 of 80 is a generation gap of 0.975.
_N_ELITE = 2
# Infeasible gains rank behind every feasible gamma_1 (physical floor ~11, feasible values
# are O(10-100)); their beta is added so closer-to-feasible gains rank first (Section 3).
INFEASIBLE_OBJECTIVE = 1.0e6
# A candidate whose certificate returned no finite beta (failed solve) ranks last of all.
_UNRANKABLE_OBJECTIVE = 1.0e12


@dataclass(frozen=True)
class GASettings:
    """Settings of `run_ga`; defaults are the paper's (Section 4) except `runs`."""

    population: int = PAPER_POPULATION
    generations: int = PAPER_GENERATIONS
    runs: int = 1
    crossover_probability: float = _PAPER_CROSSOVER_PROBABILITY
    mutation_probability: float = _PAPER_MUTATION_PROBABILITY
    gain_min: float = -_PAPER_GAIN_BOUND
    gain_max: float = _PAPER_GAIN_BOUND
    bits_per_gain: int = BITS_PER_GAIN
    tournament_size: int = _TOURNAMENT_SIZE
    n_elite: int = _N_ELITE

    def __post_init__(self) -> None:
        check_count("population", self.population, minimum=max(2, self.n_elite + 1))
        check_count("generations", self.generations, minimum=1)
        check_count("runs", self.runs, minimum=1)
        check_count("bits_per_gain", self.bits_per_gain, minimum=1, maximum=52)
        check_count("tournament_size", self.tournament_size, minimum=1)
        check_count("n_elite", self.n_elite, minimum=0)
        for name in ("crossover_probability", "mutation_probability"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
                raise SettingsError(f"{name} must be in [0, 1], got {value!r}")
        if not (math.isfinite(self.gain_min) and math.isfinite(self.gain_max)
                and self.gain_min < self.gain_max):
            raise SettingsError(f"gain bounds must be finite with min < max, "
                                f"got [{self.gain_min!r}, {self.gain_max!r}]")

    def to_json_dict(self) -> dict:
        return asdict(self)


def check_count(name: str, value: object, *, minimum: int, maximum: int | None = None) -> None:
    """Refuse a count that is not an integer in [minimum, maximum] (SettingsError naming it)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise SettingsError(f"{name} must be an integer, got {value!r}")
    if value < minimum or (maximum is not None and value > maximum):
        bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise SettingsError(f"{name} must be {bound}, got {value!r}")


# ---------------------------------------------------------------- encoding


def _levels(bits_per_gain: int) -> int:
    return (1 << bits_per_gain) - 1


def decode(chromosomes: np.ndarray, *, n_genes: int, gain_min: float, gain_max: float,
           bits_per_gain: int) -> np.ndarray:
    """Binary chromosomes (M, n_genes*bits) of 0/1 -> gains (M, n_genes), most significant
    bit first, on the grid gain_min + k (gain_max - gain_min)/(2^bits - 1)."""
    bits = np.asarray(chromosomes, dtype=np.int64).reshape(-1, n_genes, bits_per_gain)
    weights = np.left_shift(np.int64(1), np.arange(bits_per_gain - 1, -1, -1, dtype=np.int64))
    integers = bits @ weights
    return gain_min + integers * ((gain_max - gain_min) / _levels(bits_per_gain))


# ---------------------------------------------------------------- operators


def objective_value(evaluations: Evaluations) -> np.ndarray:
    """The value minimised (Section 3): gamma_1 if feasible, else INFEASIBLE_OBJECTIVE + beta."""
    beta = np.asarray(evaluations.beta, dtype=float)
    infeasible = np.where(np.isfinite(beta), INFEASIBLE_OBJECTIVE + np.maximum(beta, 0.0),
                          _UNRANKABLE_OBJECTIVE)
    return np.where(evaluations.is_feasible, evaluations.gamma1, infeasible)


def rank_fitness(objective: np.ndarray, *, selective_pressure: float = _SELECTIVE_PRESSURE
                 ) -> np.ndarray:
    """Linear rank-based fitness: the best (lowest objective) gets `selective_pressure`, the
    worst 2 - selective_pressure. Ties are broken by position (stable sort)."""
    objective = np.asarray(objective, dtype=float)
    n = objective.size
    order = np.argsort(-objective, kind="stable")  # worst first
    fitness = np.empty(n)
    if n == 1:
        fitness[:] = selective_pressure
        return fitness
    fitness[order] = (2.0 - selective_pressure
                      + 2.0 * (selective_pressure - 1.0) * np.arange(n) / (n - 1))
    return fitness


def tournament_select(fitness: np.ndarray, n_select: int, *, tournament_size: int,
                      rng: np.random.Generator) -> np.ndarray:
    """Indices of `n_select` winners, each the fittest of `tournament_size` random entrants."""
    entrants = rng.integers(0, fitness.size, size=(n_select, tournament_size))
    return entrants[np.arange(n_select), np.argmax(fitness[entrants], axis=1)]


def uniform_crossover(parents: np.ndarray, *, probability: float,
                      rng: np.random.Generator) -> np.ndarray:
    """Pairs rows (0,1), (2,3), ...; with `probability` a pair swaps each bit with
    probability 1/2, otherwise it passes unchanged. An odd last row passes unchanged."""
    children = parents.copy()
    n_pairs = parents.shape[0] // 2
    first, second = children[0:2 * n_pairs:2], children[1:2 * n_pairs:2]
    crosses = rng.random(n_pairs) < probability
    swap = (rng.random(first.shape) < 0.5) & crosses[:, None]
    first_copy = first.copy()
    first[swap] = second[swap]
    second[swap] = first_copy[swap]
    return children


def bit_mutation(chromosomes: np.ndarray, *, probability: float,
                 rng: np.random.Generator) -> np.ndarray:
    """Flips each bit independently with `probability`."""
    flips = rng.random(chromosomes.shape) < probability
    return np.where(flips, 1 - chromosomes, chromosomes).astype(chromosomes.dtype)


def elitist_reinsertion(parents: np.ndarray, parent_objective: np.ndarray,
                        offspring: np.ndarray, offspring_objective: np.ndarray, *,
                        n_elite: int) -> tuple[np.ndarray, np.ndarray]:
    """The `n_elite` best parents plus all offspring (len(parents) - n_elite of them)."""
    elite = np.argsort(parent_objective, kind="stable")[:n_elite]
    return (np.concatenate([parents[elite], offspring]),
            np.concatenate([parent_objective[elite], offspring_objective]))


def _breed(population: np.ndarray, objective: np.ndarray, settings: GASettings,
           rng: np.random.Generator) -> np.ndarray:
    """Selection, crossover and mutation: the offspring (population - n_elite rows)."""
    n_offspring = population.shape[0] - settings.n_elite
    fitness = rank_fitness(objective)
    chosen = tournament_select(fitness, n_offspring, tournament_size=settings.tournament_size,
                               rng=rng)
    children = uniform_crossover(population[chosen],
                                 probability=settings.crossover_probability, rng=rng)
    return bit_mutation(children, probability=settings.mutation_probability, rng=rng)


# ---------------------------------------------------------------- one run


class GARun:
    """One independent run of the paper's GA as ask/tell: `ask` returns the gains to
    evaluate (the initial population, then each generation's offspring), `tell` takes their
    objective values and reinserts. Its random numbers come only from `rng`."""

    def __init__(self, settings: GASettings, *, n_genes: int, rng: np.random.Generator):
        self.settings = settings
        self.n_genes = n_genes
        self.rng = rng
        self._coding = dict(n_genes=n_genes, gain_min=settings.gain_min,
                            gain_max=settings.gain_max, bits_per_gain=settings.bits_per_gain)
        self.population: np.ndarray | None = None  # (N_p, n_genes*bits) uint8
        self.objective: np.ndarray | None = None  # (N_p,)
        self._asked: np.ndarray | None = None

    def ask(self) -> np.ndarray:
        """Gains (M, n_genes) to evaluate next."""
        if self.population is None:
            n_bits = self.n_genes * self.settings.bits_per_gain
            self._asked = self.rng.integers(0, 2, size=(self.settings.population, n_bits),
                                            dtype=np.uint8)
        else:
            self._asked = _breed(self.population, self.objective, self.settings, self.rng)
        return decode(self._asked, **self._coding)

    def tell(self, objective: np.ndarray) -> None:
        """Objective values (M,) of the gains of the last `ask`, same order."""
        if self.population is None:
            self.population, self.objective = self._asked, np.asarray(objective, dtype=float)
        else:
            self.population, self.objective = elitist_reinsertion(
                self.population, self.objective, self._asked, np.asarray(objective, dtype=float),
                n_elite=self.settings.n_elite)
        self._asked = None
