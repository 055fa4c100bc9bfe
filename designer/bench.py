"""`designer bench`: how long one certificate evaluation takes.

Measures `CertificateProblem.evaluate` (pre-screen, SDP(s), numpy re-check; compilation
excluded by one warm-up evaluation per problem) for four kinds of gains on the paper's
2-vertex problem at DEFAULT_GAMMA2:

- paper_state / paper_output: the published gains, evaluated `repeats` times;
- random_feasible_looking: the published state gains with each entry perturbed by 10 %
  (seeded), kept only if every vertex loop is stable with delay margin > tau_bar;
- unstable: random gains whose delayed loop is unstable at a vertex (the exact pre-screen
  answers without an SDP);
- stable_not_certified: 2.3-3x the published state gains: stable, but the LMIs are
  infeasible, so both the gamma_1 SDP and the auxiliary beta SDP run;
- baselines on the published state gains, in the same run: `clarabel_reused` (the same
  compiled DPP problem solved by Clarabel instead of designer.ipm) and `rebuilt_each_time` (a
  fresh cvxpy build and compilation of the same LMIs for every evaluation, solved by
  Clarabel, the cost without DPP reuse; _REBUILD_REPEATS evaluations).

Then the throughput of `processes` worker processes (one per core), each with its own
problem, on the published state gains: wall time / evaluations.

The machine is shared: the JSON records the load average before and after, and each category
also the median CPU time of this process per evaluation (`cpu_median_ms`), which other
processes' load inflates much less than wall time.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from typing import Any

import numpy as np

# Entry-wise relative perturbation of the "feasible-looking" random gains.
_RANDOM_PERTURBATION = 0.10
# Evaluations of the rebuild baseline (each ~0.1 s: build and compile dominate).
_REBUILD_REPEATS = 5


def _stats(times_s: list[float], statuses: list[str], cpu_s: list[float]) -> dict[str, Any]:
    ms = np.array(times_s) * 1e3
    counts: dict[str, int] = {}
    for s in statuses:
        counts[s] = counts.get(s, 0) + 1
    if not len(ms):  # no gains of the category were found for this vehicle: nothing timed
        return {"n": 0, **dict.fromkeys(("median_ms", "p10_ms", "p90_ms", "min_ms", "max_ms",
                                         "cpu_median_ms")), "statuses": counts}
    return {"n": len(ms), "median_ms": float(np.median(ms)),
            "p10_ms": float(np.percentile(ms, 10)), "p90_ms": float(np.percentile(ms, 90)),
            "min_ms": float(ms.min()), "max_ms": float(ms.max()),
            "cpu_median_ms": float(np.median(cpu_s) * 1e3), "statuses": counts}


def _time(evaluate, gains: list[np.ndarray]) -> dict[str, Any]:
    """Wall and CPU time of `evaluate(K)` (a certificate evaluation) for each of `gains`."""
    times, statuses, cpu = [], [], []
    for K in gains:
        c0, t0 = time.process_time(), time.perf_counter()
        cert = evaluate(K)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        statuses.append(cert.status)
    return _stats(times, statuses, cpu)


def _vertex_margins(problem, K: np.ndarray) -> list[float]:
    from designer.lmi import vertex_delay_margins_s

    return list(vertex_delay_margins_s(problem.plants, problem.state_gains(K)))


_WORKER: dict[str, Any] = {}


def _worker_init(problem) -> None:
    # `problem` arrives pickled (constructor arguments only) and is rebuilt here; one warm-up
    # evaluation compiles it before any timed work.
    _WORKER["problem"] = problem
    _WORKER["K"] = None


def _worker_eval(K: np.ndarray, n: int) -> tuple[int, float, float]:
    problem = _WORKER["problem"]
    if _WORKER["K"] is None:
        problem.evaluate(K)
        _WORKER["K"] = K
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(n):
        problem.evaluate(K)
    return n, time.perf_counter() - t0, time.process_time() - c0


def _throughput(problem, K: np.ndarray, *, processes: int, evaluations: int) -> dict[str, Any]:
    import multiprocessing as mp

    from suite.cluster import close_pool, process_pool

    chunk = max(1, evaluations // (4 * processes))
    # Workers that ignore the interrupts and end with this process; an interrupted measurement
    # kills them at once instead of running every queued evaluation first.
    pool = process_pool(processes, mp_context=mp.get_context("spawn"),
                        initializer=_worker_init, initargs=(problem,))
    try:
        # Warm up every worker (build + compile) outside the timed window.
        list(pool.map(_worker_eval, [K] * processes * 2, [1] * processes * 2))
        t0 = time.perf_counter()
        done = list(pool.map(_worker_eval, [K] * math.ceil(evaluations / chunk),
                             [chunk] * math.ceil(evaluations / chunk)))
        wall = time.perf_counter() - t0
    except BaseException:
        close_pool(pool, now=True)
        raise
    close_pool(pool)
    n = sum(d[0] for d in done)
    return {"processes": processes, "evaluations": n, "wall_s": wall,
            "ms_per_evaluation": 1e3 * wall / n,
            "worker_median_ms_per_evaluation": 1e3 * statistics.median(d[1] / d[0]
                                                                       for d in done),
            "worker_cpu_ms_per_evaluation": 1e3 * sum(d[2] for d in done) / n}


def run_bench(*, repeats: int = 30, seed: int = 0, processes: int = 2,
              vehicle=None, solver: str = "ipm") -> dict[str, Any]:
    """Measure; returns a JSON-able dict whose "median_ms" is the single-process median for
    the published state-feedback gains (for another vehicle than the paper's: the fast
    design's start gains for it, designer.search.start_gains)."""
    from designer.lmi import DEFAULT_GAMMA2, CertificateProblem
    from designer.search import FEEDBACK_C, DesignCase, start_gains
    from designer.vehicles import PAPER_VEHICLE

    vehicle = vehicle or PAPER_VEHICLE
    rng = np.random.default_rng(seed)
    load_before = os.getloadavg()
    out: dict[str, Any] = {"gamma2": DEFAULT_GAMMA2, "repeats": repeats, "seed": seed,
                           "vehicle": vehicle.record(), "categories": {}}
    problems, starts = {}, {}
    for fb in ("state", "output"):
        case = DesignCase(C=FEEDBACK_C[fb], car=vehicle.car, mass_range=vehicle.mass_range,
                          delay_bound_s=vehicle.delay_bound_s, vehicle_name=vehicle.name)
        starts[fb], _ = start_gains(case)
        problems[fb] = CertificateProblem(vehicle.car, case.vertex_sprung_mass_kg,
                                          np.array(case.C), delay_bound_s=vehicle.delay_bound_s,
                                          gamma2=DEFAULT_GAMMA2, solver=solver)
        problems[fb].evaluate(starts[fb])  # compile
        out["categories"][f"paper_{fb}"] = _time(problems[fb].evaluate, [starts[fb]] * repeats)
    state = problems["state"]
    K0 = starts["state"]
    tau_bar = state.delay_bound_s

    def draw(make, accept) -> list[np.ndarray]:
        found = []
        for _ in range(200 * repeats):
            K = make()
            if accept(min(_vertex_margins(state, K))):
                found.append(K)
                if len(found) == repeats:
                    break
        return found

    out["categories"]["random_feasible_looking"] = _time(state.evaluate, draw(
        lambda: K0 * (1 + _RANDOM_PERTURBATION * rng.standard_normal(K0.shape)),
        lambda m: m > tau_bar))
    out["categories"]["unstable"] = _time(state.evaluate, draw(
        lambda: rng.uniform(-1e4, 1e4, K0.shape), lambda m: m <= tau_bar))
    out["categories"]["stable_not_certified"] = _time(state.evaluate, draw(
        lambda: K0 * rng.uniform(2.3, 3.0), lambda m: m > tau_bar))
    def clarabel_problem() -> CertificateProblem:
        return CertificateProblem(vehicle.car, state.vertex_sprung_mass_kg, state.C,
                                  delay_bound_s=tau_bar, gamma2=DEFAULT_GAMMA2, solver="clarabel")

    reused = clarabel_problem()
    reused.evaluate(K0)  # compile
    out["categories"]["clarabel_reused"] = _time(reused.evaluate, [K0] * repeats)
    # build and compile inside the timed call
    out["categories"]["rebuilt_each_time"] = _time(lambda K: clarabel_problem().evaluate(K),
                                                   [K0] * min(_REBUILD_REPEATS, repeats))
    out["median_ms"] = out["categories"]["paper_state"]["median_ms"]
    out["solver"] = state.solver
    if processes > 0:
        out["throughput_paper_state"] = _throughput(state, K0, processes=processes,
                                                    evaluations=max(4 * processes, repeats))
    out["load_average_before"] = list(load_before)
    out["load_average_after"] = list(os.getloadavg())
    out["cpu_count"] = os.cpu_count()
    return out


def format_bench(result: dict[str, Any]) -> str:
    """The table `designer bench` prints from `run_bench`'s measurements."""
    lines = [f"ms per certificate evaluation (2-vertex problem, gamma2 = {result['gamma2']:g}, "
             f"solver {result.get('solver', '?')}, one process; target median <= 20 ms):",
             f"  {'gains':<26}{'n':>4}{'median':>9}{'p10':>8}{'p90':>8}{'max':>8}{'cpu':>8}"
             f"  statuses"]
    for name, c in result["categories"].items():
        statuses = ", ".join(f"{k} {v}" for k, v in c["statuses"].items())
        if not c["n"]:
            lines.append(f"  {name:<26}{0:>4}  none found for this vehicle (not timed)")
            continue
        lines.append(f"  {name:<26}{c['n']:>4}{c['median_ms']:>9.1f}{c['p10_ms']:>8.1f}"
                     f"{c['p90_ms']:>8.1f}{c['max_ms']:>8.1f}{c['cpu_median_ms']:>8.1f}"
                     f"  {statuses}")
    rebuilt = result["categories"].get("rebuilt_each_time")
    if rebuilt:
        paper = result["categories"]["paper_state"]["median_ms"]
        lines.append(f"published state gains: {paper:.1f} ms median, "
                     f"{rebuilt['median_ms'] / paper:.1f} times faster than building and compiling "
                     f"the cvxpy problem anew for Clarabel ({rebuilt['median_ms']:.0f} ms)")
    tp = result.get("throughput_paper_state")
    if tp:
        lines.append(f"throughput, {tp['processes']} worker processes, published state gains: "
                     f"{tp['ms_per_evaluation']:.1f} ms per evaluation "
                     f"({tp['evaluations']} in {tp['wall_s']:.2f} s; per worker "
                     f"{tp['worker_median_ms_per_evaluation']:.1f} ms wall, "
                     f"{tp['worker_cpu_ms_per_evaluation']:.1f} ms CPU)")
    lines.append(f"load average before/after: {result['load_average_before'][0]:.2f} / "
                 f"{result['load_average_after'][0]:.2f} on {result['cpu_count']} cores")
    return "\n".join(lines)
