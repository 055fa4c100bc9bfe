"""Where the report's random roads spend their CPU: every thread's, the main thread's, wall.

Usage: python benchmarks/random_roads_cpu.py [--roads 4]
Runs the full report's random-road scenario (3 masses x 11 delays x 2 designs + passive) with
--roads roads in this process, as `validate report` does without --workers, and prints the
process CPU (user + sys, every thread), the main thread's CPU and the wall time, each also per
simulated step on each model and against the CPU of a bare mj_step loop measured in the same
process (on a shared machine compare CPU and these ratios, not wall). On two quiet cores the
wall time is at least the CPU of the busiest thread: the main thread's when one batch runs at
a time on every core, about half the process CPU when the batches run side by side.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from dataclasses import replace


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _bare_step_cpu_s(qc, n_steps: int = 20_000) -> float:
    """CPU seconds per step of a bare mj_step loop (CPU, not wall: the machine may be shared)."""
    import mujoco

    data = mujoco.MjData(qc.model)
    start = time.thread_time()
    for _ in range(n_steps):
        mujoco.mj_step(qc.model, data)
    return (time.thread_time() - start) / n_steps


def main() -> None:
    from mjcf.quarter_car import build_model
    from validate.scenarios.random import run_random
    from validate.scenarios.report import ReportConfig

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--roads", type=int, default=4)
    args = p.parse_args()
    config = ReportConfig()
    scenario = replace(config.random_scenario(config.controllers()), n_roads=args.roads)
    qc = build_model(config.vehicle.car, timestep_s=config.random_timestep_s)
    bare = _bare_step_cpu_s(qc)
    cpu, main_cpu, wall = _cpu_s(), time.thread_time(), time.perf_counter()
    result = run_random(scenario)
    cpu, main_cpu, wall = (_cpu_s() - cpu, time.thread_time() - main_cpu,
                           time.perf_counter() - wall)
    bare = (bare + _bare_step_cpu_s(qc)) / 2
    steps = result.costs["steps_per_model"]
    print(f"{args.roads} roads, {steps / 1e6:.2f} M steps on each model; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; bare mj_step {bare * 1e6:.2f} us "
          f"of CPU")
    for what, s in (("process CPU", cpu), ("main thread CPU", main_cpu), ("wall", wall)):
        print(f"  {what:16s}{s:7.1f} s = {s / steps * 1e6:6.2f} us a step = "
              f"{s / steps / bare:5.2f} bare mj_steps")


if __name__ == "__main__":
    main()
