"""Throughput of the sweeps and of the certificate on a real local Dask cluster with 1 and 2
worker processes (one thread each), and what it predicts for 32 workers.

Usage: python benchmarks/dask_throughput.py [--roads 10] [--evaluations 200]
Measures, per cluster size:
  1. random roads: the report's random-road scenario (3 masses x 11 delays x 2 designs +
     passive) with --roads roads, split into tasks by validate.scenarios.random.split_random
     and run on the cluster; simulated MuJoCo + linear steps per second;
  2. certificates: --evaluations certificate evaluations of perturbed published gains through
     designer.evaluator.Evaluator on suite.cluster.TaskRunner; evaluations per second.
Prints the ratio 2 workers / 1 worker (target >= 1.8) and the expected wall times on 32
workers of the full report's random roads (50 roads) and of the paper's full GA protocol
(50 runs x 80 x 300 evaluations), from the 2-worker throughput per worker. The load average
is printed: another busy process on a 2-core machine makes the 2-worker numbers meaningless.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from dataclasses import replace

import numpy as np

FULL_REPORT_ROADS = 50
GA_PROTOCOL_EVALUATIONS = 50 * 80 * 300  # runs x population x generations (paper, Sec. 3)


def _random_roads(address: str, roads: int) -> tuple[float, int]:
    from suite.cluster import TaskRunner
    from validate.scenarios.random import run_random_split, simulated_steps
    from validate.scenarios.report import ReportConfig

    config = ReportConfig()
    scenario = replace(config.random_scenario(config.controllers()), n_roads=roads)
    steps = simulated_steps(scenario)
    with TaskRunner(scheduler=address) as runner:
        start = time.perf_counter()
        run_random_split(scenario, runner)
        return time.perf_counter() - start, steps


def _certificates(address: str, evaluations: int) -> float:
    from designer.evaluator import Evaluator
    from designer.gains import paper_gains
    from designer.search import FEEDBACK_C, DesignCase
    from suite.cluster import TaskRunner

    case = DesignCase(C=FEEDBACK_C["state"])
    K = paper_gains("state").K.reshape(1, -1)
    rng = np.random.default_rng(0)
    gains = K * (1 + 0.05 * rng.standard_normal((evaluations, K.size)))
    with TaskRunner(scheduler=address) as runner:
        Evaluator(case.problem_spec(), runner)(gains[:4])  # each worker builds its problem once
        start = time.perf_counter()
        Evaluator(case.problem_spec(), runner)(gains)
        return time.perf_counter() - start


def main() -> None:
    import distributed

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--roads", type=int, default=10)
    p.add_argument("--evaluations", type=int, default=200)
    args = p.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})")
    results = {}
    for workers in (1, 2):
        # silence_logs: a worker's last heartbeat can race the scheduler's shutdown and log a
        # harmless traceback over the benchmark's output
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=None,
                                      silence_logs=logging.CRITICAL) as cluster:
            _random_roads(cluster.scheduler_address, 2)  # warm the workers' imports
            seconds, steps = _random_roads(cluster.scheduler_address, args.roads)
            cert_s = _certificates(cluster.scheduler_address, args.evaluations)
        results[workers] = (steps / seconds, args.evaluations / cert_s)
        print(f"{workers} worker(s): random roads {seconds:6.1f} s, {steps / seconds / 1e6:5.2f} "
              f"M simulated steps/s; certificates {args.evaluations / cert_s:6.1f} evaluations/s")
    (r1, c1), (r2, c2) = results[1], results[2]
    print(f"ratio 2 / 1 workers: random roads {r2 / r1:.2f}, certificates {c2 / c1:.2f} "
          f"(target >= 1.8)")
    per_worker_steps, per_worker_evals = r2 / 2, c2 / 2
    tasks = _full_report_task_steps(32)
    makespan = _makespan(tasks, 32) / per_worker_steps
    print(f"expected on 32 workers at the 2-worker throughput per worker: the full report's "
          f"random roads {makespan:.0f} s ({len(tasks)} tasks, the largest "
          f"{max(tasks) / per_worker_steps:.1f} s; "
          f"{sum(tasks) / per_worker_steps / 2:.0f} s on these 2 workers); the paper's 50-run GA "
          f"protocol {GA_PROTOCOL_EVALUATIONS / (32 * per_worker_evals) / 60:.0f} min "
          f"({GA_PROTOCOL_EVALUATIONS:,} evaluations; {GA_PROTOCOL_EVALUATIONS / c2 / 3600:.1f} "
          f"h on 2 workers)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


def _full_report_task_steps(n_workers: int) -> list[int]:
    """Simulated steps of each task of the full report's random roads on n_workers."""
    from validate.scenarios.random import sims_per_task, simulated_steps, split_random
    from validate.scenarios.report import ReportConfig

    config = ReportConfig()
    scenario = config.random_scenario(config.controllers())
    parts = split_random(scenario, sims_per_task=sims_per_task(scenario, n_workers))
    return [simulated_steps(p) for p in parts]


def _makespan(tasks: list[int], workers: int) -> int:
    """Longest-first greedy schedule of the tasks on the workers: the busiest worker's load."""
    loads = [0] * workers
    for t in sorted(tasks, reverse=True):
        loads[loads.index(min(loads))] += t
    return max(loads)


if __name__ == "__main__":
    main()
