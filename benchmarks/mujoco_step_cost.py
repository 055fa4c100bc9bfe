"""MuJoCo cost per simulated step: bare `mj_step` loop, single closed-loop rollout, batched.

Usage: python benchmarks/mujoco_step_cost.py [--nsim 256] [--steps 3000] [--nthread 0]
Prints microseconds per simulated step (wall time / (simulations x steps)) for
  1. a bare Python loop of mujoco.mj_step on the quarter-car (RK4, dt = 1e-3 s);
  2. validate.sim.rollout.rollout_mujoco and rollout_linear: a batch of one through the
     loops of validate.sim.batch (MuJoCo on one MjData), the per-step cost of one simulation;
  3. mujoco.batch.Batch: step only, and forward + step (with and without the idle collision
     and constraint stages), and step with them off, which is what the rollouts step;
  4. validate.sim.batch.rollout_mujoco_batch (the whole closed loop), on --nthread threads, and
     as one batch per thread side by side (what the report's random roads run);
  5. validate.sim.batch.rollout_linear_batch, for scale.
The machine's load average is printed too: on 2 cores another busy process halves the batch.
"""

from __future__ import annotations

import argparse
import os
import threading
import time

import mujoco
import numpy as np
from mujoco.batch import Batch

from designer.gains import paper_gains
from designer.parameters import PAPER_CAR
from mjcf.quarter_car import build_model
from validate.sim.batch import _without_idle_stages, rollout_linear_batch, rollout_mujoco_batch
from validate.sim.roads import RandomRoad, SampledRoad, sample
from validate.sim.rollout import rollout_linear, rollout_mujoco

DT_S = 1e-3


def _per_step_us(seconds: float, sims: int, steps: int) -> float:
    return seconds / (sims * steps) * 1e6


def _show(label: str, start: float, sims: int, steps: int, note: str = "") -> None:
    us = _per_step_us(time.perf_counter() - start, sims, steps)
    print(f"{label:32s}{us:6.2f} us/{'step' if sims == 1 else 'sim-step'} {note}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nsim", type=int, default=256)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--nthread", type=int, default=0, help="batch threads (0: all CPUs)")
    args = parser.parse_args()
    nsim, steps = args.nsim, args.steps
    qc = build_model(PAPER_CAR, timestep_s=DT_S)
    model, data = qc.model, mujoco.MjData(qc.model)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; RK4, dt = {DT_S:g} s, "
          f"nsim = {nsim}, {steps} steps")

    start = time.perf_counter()
    for _ in range(steps * 4):
        mujoco.mj_step(model, data)
    _show("bare mj_step loop:", start, 1, steps * 4)

    road = sample(RandomRoad.iso_class("C", speed_m_per_s=20.0, seed=0),
                  duration_s=steps * DT_S, timestep_s=DT_S)
    road = SampledRoad(road.time_s, road.displacement_m - road.displacement_m[0],
                       road.velocity_m_per_s, DT_S)
    F = paper_gains("state").state_gain_at(PAPER_CAR.sprung_mass_kg)
    start = time.perf_counter()
    rollout_mujoco(qc, F, road, delay_steps=10)
    _show("rollout_mujoco (closed loop):", start, 1, steps)
    start = time.perf_counter()
    rollout_linear(PAPER_CAR, F, road, delay_steps=10)
    _show("rollout_linear (closed loop):", start, 1, steps)

    batch = Batch(model, nsim, nthread=args.nthread)
    batch.reset()
    start = time.perf_counter()
    for _ in range(steps):
        batch.step()
    _show("Batch.step:", start, nsim, steps, f"({batch.nthread} threads)")
    start = time.perf_counter()
    for _ in range(steps):
        batch.forward()
        batch.step()
    _show("Batch.forward + Batch.step:", start, nsim, steps)

    batch = Batch(_without_idle_stages(model), nsim, nthread=args.nthread)
    batch.reset()
    start = time.perf_counter()
    for _ in range(steps):
        batch.forward()
        batch.step()
    _show("  same, idle stages off:", start, nsim, steps, "(the rollouts before they read sensors)")
    start = time.perf_counter()
    for _ in range(steps):
        batch.step()
    _show("Batch.step, idle stages off:", start, nsim, steps, "(what rollout_mujoco_batch steps)")

    Fs = np.tile(F, (nsim, 1))
    start = time.perf_counter()
    rollout_mujoco_batch([qc] * nsim, Fs, [road] * nsim, delay_steps=10, nthread=args.nthread)
    _show("rollout_mujoco_batch:", start, nsim, steps, "(closed loop, delay line, checks)")
    side = args.nthread or os.cpu_count() or 1
    if side > 1 and nsim >= side:
        start = time.perf_counter()
        _side_by_side(qc, Fs, road, side)
        _show(f"  {side} batches side by side:", start, nsim, steps,
              "(one thread each, as validate.scenarios.random runs them)")
    start = time.perf_counter()
    rollout_linear_batch([PAPER_CAR] * nsim, Fs, [road] * nsim, delay_steps=10)
    _show("rollout_linear_batch:", start, nsim, steps)
    return 0


def _side_by_side(qc, Fs: np.ndarray, road: SampledRoad, threads: int) -> None:
    """The rollouts of Fs's simulations as `threads` batches at once, one MuJoCo thread each."""
    parts = np.array_split(np.arange(Fs.shape[0]), threads)
    workers = [threading.Thread(target=rollout_mujoco_batch, args=([qc] * p.size, Fs[p],
                                                                  [road] * p.size),
                                kwargs=dict(delay_steps=10, nthread=1)) for p in parts]
    for w in workers:
        w.start()
    for w in workers:
        w.join()


if __name__ == "__main__":
    raise SystemExit(main())
