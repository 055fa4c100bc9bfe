"""The time-varying certificate where the suite simulates jitter (validate.scenarios.jitter,
validate.scenarios.loop_report): a point is inside when the largest age of an applied command
over its hold is within the certified fast-varying bound of the design at that mass; every
inside point stays stable and its measured L2 gain (road velocity -> sprung acceleration, each
run from rest) is below the gamma1 certified at that age. A small sweep: the published state
gains at the light end of the range, a fast sinusoid and random jitter and the constant delay
beside them, amplitudes on both sides of the bound, one road."""

import math

import numpy as np
import pytest

from designer import varying_delay as vd
from designer.gains import paper_gains
from designer.parameters import PAPER_CAR
from validate.scenarios import loop_report as lr
from validate.scenarios.jitter import JitterSweep, published_designs, run_jitter
from validate.sim.delay import DelayProfile
from validate.sim.loop import LoopRecord

MASS_KG = 256.0
AMPLITUDES_S = (0.0, 0.06, 0.11, 0.13, 0.17)


@pytest.fixture(scope="module")
def result():
    state = next(c for c in published_designs() if c.name == "state")
    sweep = JitterSweep(controllers=(state,), sprung_masses_kg=(MASS_KG,),
                        kinds=("sinusoidal", "random"), rates_hz=(10.0,),
                        amplitudes_s=AMPLITUDES_S, n_roads=1, settle_s=2.0)
    return run_jitter(sweep)


def test_the_bound_is_the_frozen_mass_certificate(result):
    bound = result.certified_bounds_s[("state", MASS_KG)]
    assert bound == vd.largest_certified_delay_s(paper_gains("state"), sprung_mass_kg=MASS_KG)
    assert round(bound * 1e3) == 120  # below the exact constant-delay margin 140 ms
    doc = result.to_json_dict()["time_varying_certificate"]
    assert doc["bound_is"] == "per frozen mass" and doc["variation"] == "fast"


def test_inside_points_are_stable_and_below_gamma1(result):
    inside = result.inside_points
    outside = [p for p in result.points if p not in inside]
    assert inside and outside  # the sweep crosses the bound: both verdicts are exercised
    for p in result.points:
        c = p.certificate
        age = max(v.max_applied_delay_s for v in p.models.values()) + result.sweep.timestep_s
        assert c.largest_age_s == pytest.approx(age)
        assert c.inside == (age <= c.certified_bound_s)
    for p in inside:
        c = p.certificate
        assert math.isfinite(c.gamma1) and c.text.startswith("inside the time-varying")
        for model, v in p.models.items():
            assert v.stable, (p.kind, p.amplitude_s, model)
            assert 0 < v.l2_gain <= c.gamma1, (p.kind, p.amplitude_s, model, v.l2_gain, c.gamma1)
    for p in outside:
        c = p.certificate
        assert (f"(largest age {1e3 * c.largest_age_s:.1f} ms > certified "
                f"{1e3 * c.certified_bound_s:.1f} ms") in c.text
    doc = result.to_json_dict()["time_varying_certificate"]
    assert doc["inside_points"] == len(inside) and doc["inside_all_stable"]
    assert 0 < doc["max_l2_gain_over_gamma1_inside"] <= 1
    assert result.outside_certificate.startswith(
        f"time-varying delays: {len(outside)} of {len(result.points)} points outside")


def test_gamma1_grows_with_the_age(result):
    # A longer delay interval is a larger class of tau(t): gamma1 cannot decrease.
    inside = sorted(result.inside_points, key=lambda p: p.certificate.largest_age_s)
    gammas = [p.certificate.gamma1 for p in inside]
    assert all(b >= a * (1 - 1e-6) for a, b in zip(gammas, gammas[1:], strict=False))


def test_l2_gain_is_the_energy_ratio():
    from validate.scenarios.jitter import _l2_gain
    from validate.sim.roads import SampledRoad

    dt = 1e-3
    w = np.array([1.0, -2.0, 0.5])
    road = SampledRoad(np.arange(4) * dt, np.concatenate([[0], np.cumsum(w) * dt]), w, dt)
    z = np.array([3.0, 1.0, -1.0, 99.0])  # the last sample ends the run: not integrated
    assert _l2_gain(z, road) == pytest.approx(math.sqrt(11.0 / 5.25))


def _record(profile: DelayProfile, n_steps: int, dt: float, mass_kg: float) -> LoopRecord:
    index = profile.applied_index(n_steps, dt)
    return LoopRecord(dt, index, np.full(index.shape, mass_kg), delay_profile=profile)


def test_a_delay_profile_run_carries_the_certificate():
    """What bump and random runs with --delay-profile report (the frozen-time check of the
    constant-mass pair carries the certificate; its JSON has the line)."""
    state = next(c for c in published_designs() if c.name == "state")
    dt = 1e-3
    saw = _record(DelayProfile.sawtooth(0.0, 0.1, rate_hz=2.0), 2000, dt, MASS_KG)
    (check,) = lr.frozen_time_checks_at(state, PAPER_CAR, scheduling_mass_kg=MASS_KG,
                                        records=[saw])
    c = check.certificate
    assert c.inside and c.largest_age_s == pytest.approx(saw.max_applied_delay_s + dt)
    assert check.to_json_dict()["certificate"]["text"] == c.text
    slow = _record(DelayProfile.random(0.0, 0.15, control_period_s=0.5), 4000, dt, MASS_KG)
    (check,) = lr.frozen_time_checks_at(state, PAPER_CAR, scheduling_mass_kg=MASS_KG,
                                        records=[slow])
    assert not check.certificate.inside and check.certificate.text.startswith("outside")
    # A mis-scheduled run (gains on 300 kg, the car at 256 kg) is not covered: no certificate.
    (check,) = lr.frozen_time_checks_at(state, PAPER_CAR, scheduling_mass_kg=300.0,
                                        records=[saw])
    assert check.certificate is None


def test_the_figure_marks_the_points_inside_the_certificate(result):
    """issue 21: the jitter figure draws a dot at every point inside the time-varying
    certificate, on each panel, and at no point outside it."""
    from validate.present import figures as F

    fig = F.jitter_figure(result)
    inside = sorted(1e3 * p.amplitude_s for p in result.inside_points)
    assert 0 < len(inside) < len(result.points)
    for ax in fig.axes:  # the RMS ratio and the bump peak, each on the one mass
        dots = [line for line in ax.get_lines() if line.get_marker() == "o"]
        assert sorted(x for line in dots for x in line.get_xdata()) == pytest.approx(inside)
    assert "a dot: inside the time-varying certificate" in fig._suptitle.get_text()
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "inside the time-varying certificate" in labels
