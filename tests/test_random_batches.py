"""The random roads' batches run side by side (one per core, each on one MuJoCo thread:
validate.scenarios.random) give every number of one batch at a time, bit for bit, and keep
the kept road's series in case order."""

from dataclasses import replace

import numpy as np
import pytest

from designer.gains import paper_gains
from validate.scenarios.random import RandomScenario, run_random
from validate.sim.controllers import Controller


@pytest.fixture(scope="module")
def runs():
    # 24 passive and 48 active simulations: two batches per lead-in side by side. At 100 m/s
    # the road period (the RMS window) is 1 s, so the runs stay short.
    scenario = RandomScenario(controllers=(Controller("state", paper_gains("state")),),
                              sprung_masses_kg=(320.0,), delays_s=(0.0, 0.02), n_roads=24,
                              speed_m_per_s=100.0, psd_delays_s=(0.02,), keep_road=3)
    said: dict[int, list[str]] = {2: [], 1: []}
    return {threads: run_random(replace(scenario, batch_threads=threads),
                                progress=said[threads].append)
            for threads in (2, 1)}, said


def test_side_by_side_batches_ran(runs):
    _, said = runs
    assert said[2] == ["roads: simulations 1-12 of 24 (6 s, 6000 steps each)",
                       "roads: simulations 13-24 of 24 (6 s, 6000 steps each)",
                       "roads: simulations 1-24 of 48 (2 s, 2000 steps each)",
                       "roads: simulations 25-48 of 48 (2 s, 2000 steps each)"]
    assert len(said[1]) == 2  # one batch per lead-in


def test_side_by_side_gives_every_number_of_one_batch(runs):
    side, one = runs[0][2], runs[0][1]
    assert [(c.model, c.controller, c.delay_s) for c in side.cases] == \
        [(c.model, c.controller, c.delay_s) for c in one.cases]
    for a, b in zip(side.cases, one.cases, strict=True):
        for q in a.rms:
            np.testing.assert_array_equal(a.rms[q], b.rms[q])
        np.testing.assert_array_equal(a.peak_suspension_limit_ratio, b.peak_suspension_limit_ratio)
        np.testing.assert_array_equal(a.peak_tyre_load_ratio, b.peak_tyre_load_ratio)
        assert a.diverged == b.diverged and a.events == b.events
        assert (a.psd_accel_m2_per_s4_per_hz is None) == (b.psd_accel_m2_per_s4_per_hz is None)
        if a.psd_accel_m2_per_s4_per_hz is not None:
            np.testing.assert_array_equal(a.psd_accel_m2_per_s4_per_hz,
                                          b.psd_accel_m2_per_s4_per_hz)
    np.testing.assert_array_equal(side.road_rms_m, one.road_rms_m)
    assert list(side.trajectories) == list(one.trajectories) == [
        (name, 320.0, d, model) for model in ("mujoco", "linear")
        for name, d in (("passive", 0.0), ("state", 0.0), ("state", 0.02))]
    for key, t in side.trajectories.items():
        np.testing.assert_array_equal(t.state, one.trajectories[key].state)
        np.testing.assert_array_equal(t.sprung_accel_m_per_s2,
                                      one.trajectories[key].sprung_accel_m_per_s2)
