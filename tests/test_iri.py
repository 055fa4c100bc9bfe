"""The IRI (validate.analysis.iri) against Sayers' published coefficients, against an
independent public implementation on a public measured profile, and through the suite's own
linear model and MuJoCo quarter car (the golden car as a vehicle preset)."""

import decimal
from pathlib import Path

import numpy as np
import pytest

from designer import vehicles
from designer.model import plant
from designer.parameters import SPRUNG_VELOCITY, UNSPRUNG_VELOCITY
from suite.errors import InputError
from validate.analysis import iri
from validate.sim.batch import zoh_discretise

DATA = Path(__file__).resolve().parent / "data" / "iri"
PROFILE_1 = DATA / "profile_1.txt"

# Sayers' ST and PR at 80 km/h as printed (7 significant digits). dx = 0.25 m: World Bank
# Technical Paper 46 (Sayers, Gillespie, Paterson 1986, p. 36) and M. W. Sayers, "On the
# Calculation of International Roughness Index from Longitudinal Road Profile", TRR 1501
# (1995); the same digits in michalsorel/iri (python/iri.py, method 0's comment "Default for
# dx == 0.25cm") and vsimko/rroad (R/rroad-package.R, IRI_COEF_250; MIT). dx = 0.1 m:
# vsimko/rroad, IRI_COEF_100 (it names no source for the table).
SAYERS_PRINTED = {
    0.25: (np.array([[0.9966071, 1.091514e-2, -2.083274e-3, 3.190145e-4],
                     [-0.5563044, 0.9438768, -0.8324718, 5.064701e-2],
                     [2.153176e-2, 2.126763e-3, 0.7508714, 8.221888e-3],
                     [3.335013, 0.3376467, -39.12762, 0.4347564]]),
           np.array([5.476107e-3, 1.388776, 0.2275968, 35.79262])),
    0.1: (np.array([[0.9994014, 4.442351e-3, 2.188854e-4, 5.72179e-5],
                    [-0.2570548, 0.975036, 7.966216e-3, 2.458427e-2],
                    [3.960378e-3, 3.814527e-4, 0.9548048, 4.055587e-3],
                    [1.687312, 0.1638951, -19.34264, 0.7948701]]),
          np.array([3.793992e-4, 0.2490886, 4.123478e-2, 17.65532])),
}
# 6 digits hold for every entry of ST and for PR(2..4): measured worst 3.8e-7 (ST) and
# 4.3e-7 (PR) relative at 0.25 m, 9.2e-7 and 2.5e-7 at 0.1 m.
SIX_DIGITS = 1e-6
# PR(1) does not: printed 9.9e-8 (1.8e-5 relative) below the exact ZOH at 0.25 m, 2.8e-7
# (7.3e-4) at 0.1 m. The print is what is off. A constant slope is a steady state of the
# golden car (A e = -B with e = [1, 0, 1, 0]: the road enters through the tyre spring only),
# so PR = A^-1 (ST - I) B = e - ST e exactly, PR(1) = 1 - ST(1,1) - ST(1,3): the printed ST
# gives PR(1) to within its own rounding of the exact value, and not the printed PR(1)
# (test_the_printed_pr1_disagrees_with_the_printed_st). PR(1) is that difference of numbers
# near 1, so round-off in the 7th digit of ST is 1e-5 of PR(1): the size of a single-precision
# computation's error (ST by Taylor series and A^-1 in numpy float32: PR(1) off by -3.1e-7 at
# 0.25 m, -1.7e-7 at 0.1 m). Our ST and PR are the exact ZOH to 1e-11 (60-digit Taylor series);
# michalsorel/iri's method 0 computes them in double precision (the printed table only in a
# comment) and gets our PR(1) to 1e-13, while rroad hard-codes the printed digits.
EXACT_ZOH_RTOL = 1e-11

# michalsorel/iri python/iri.py (MIT; Sroubek, Sorel, Zak, IJPRT 2021), run unmodified on
# profile_1.txt (tests/data/iri/README.md): 20 m segments from 478 m, method 2 (their
# semi-analytical solution; their Sayers recursion, method 0, agrees to 5e-9 m/km).
REFERENCE_IRI_20M = (
    3.670788, 3.942930, 4.371404, 2.623837, 1.883662, 2.186241, 2.708944, 1.918950, 2.371941,
    3.024484, 4.679236, 3.015099, 2.122418, 3.228790, 4.730009, 4.096885, 4.268679, 3.264915,
    3.282023, 5.515182, 2.949782, 2.399329, 1.787250, 3.761265, 2.641829, 5.260630, 3.635891)
REFERENCE_IRI_100M = (3.298524, 2.442112, 3.555110, 4.085537, 2.707891)
# The bar: segment IRIs to 1e-3 m/km. Measured worst: 1.8e-4 m/km (their start-up
# slope is over 0.5 s, 11.11 m, ASTM's over 11 m; with theirs the difference is 5e-9).
SEGMENT_IRI_M_PER_KM = 1e-3


@pytest.fixture(scope="module")
def profile_1():
    data = np.loadtxt(PROFILE_1)
    return data[:, 0], data[:, 1]


def _exact_zoh(dx_m: str, digits: int = 60, terms: int = 400):
    """(ST, PR) of the golden car over dx_m / v by Taylor series in `digits`-digit decimals:
    ST = sum (A dt)^k / k!, PR = sum A^k dt^(k+1) / (k+1)! B (the integral, not e - ST e)."""
    ctx = decimal.Context(prec=digits)
    D = ctx.create_decimal
    kt, ks, cs, mu = (D(repr(v)) for v in (iri.TYRE_STIFFNESS_PER_SPRUNG_MASS,
                                           iri.SUSPENSION_STIFFNESS_PER_SPRUNG_MASS,
                                           iri.SUSPENSION_DAMPING_PER_SPRUNG_MASS,
                                           iri.UNSPRUNG_PER_SPRUNG_MASS))
    zero, one = D(0), D(1)
    A = [[zero, one, zero, zero], [-ks, -cs, ks, cs], [zero, zero, zero, one],
         [ctx.divide(ks, mu), ctx.divide(cs, mu), ctx.divide(-(kt + ks), mu),
          ctx.divide(-cs, mu)]]
    dt = ctx.divide(D(dx_m), ctx.divide(D(80), D("3.6")))
    with decimal.localcontext(ctx):
        term = [[one if i == j else zero for j in range(4)] for i in range(4)]
        ST = [row[:] for row in term]
        v = [zero, zero, zero, kt / mu]  # A^k B dt^k / (k+1)!
        PR = [b * dt for b in v]
        for k in range(1, terms):
            term = [[sum(term[i][m] * A[m][j] for m in range(4)) * dt / k for j in range(4)]
                    for i in range(4)]
            ST = [[ST[i][j] + term[i][j] for j in range(4)] for i in range(4)]
            v = [sum(A[i][m] * v[m] for m in range(4)) * dt / (k + 1) for i in range(4)]
            PR = [PR[i] + v[i] * dt for i in range(4)]
    return np.array([[float(x) for x in row] for row in ST]), np.array([float(x) for x in PR])


@pytest.mark.parametrize("dx_m", ["0.25", "0.1"])
def test_sayers_coefficients_are_the_exact_zoh(dx_m):
    ST, PR = iri.sayers_coefficients(float(dx_m))
    ST_exact, PR_exact = _exact_zoh(dx_m)
    assert np.max(np.abs(ST / ST_exact - 1.0)) < EXACT_ZOH_RTOL
    assert np.max(np.abs(PR / PR_exact - 1.0)) < EXACT_ZOH_RTOL
    e = np.array([1.0, 0.0, 1.0, 0.0])  # a constant slope is a steady state: PR = e - ST e
    assert np.max(np.abs(PR - (e - ST_exact @ e))) < 1e-14


@pytest.mark.parametrize("dx_m", sorted(SAYERS_PRINTED))
def test_the_exact_zoh_reproduces_sayers_published_matrices(dx_m):
    ST_printed, PR_printed = SAYERS_PRINTED[dx_m]
    ST, PR = iri.sayers_coefficients(dx_m)
    assert np.max(np.abs(ST / ST_printed - 1.0)) < SIX_DIGITS
    assert np.max(np.abs(PR[1:] / PR_printed[1:] - 1.0)) < SIX_DIGITS


def _half_unit_of_7_digits(value: float) -> float:
    return 0.5 * 10.0 ** (np.floor(np.log10(abs(value))) - 6)


@pytest.mark.parametrize("dx_m", sorted(SAYERS_PRINTED))
def test_the_printed_pr1_disagrees_with_the_printed_st(dx_m):
    """PR(1) = 1 - ST(1,1) - ST(1,3) exactly; from the printed ST, within its rounding, comes
    our PR(1), not the printed one."""
    ST_printed, PR_printed = SAYERS_PRINTED[dx_m]
    implied = 1.0 - ST_printed[0, 0] - ST_printed[0, 2]
    rounding = _half_unit_of_7_digits(ST_printed[0, 0]) + _half_unit_of_7_digits(ST_printed[0, 2])
    ours = iri.sayers_coefficients(dx_m)[1][0]
    assert abs(ours - implied) < rounding
    assert abs(PR_printed[0] - implied) > rounding


def test_the_suites_plant_discretised_is_sayers_recursion():
    """designer's plant of the golden-car preset, discretised by the rollouts' own ZOH, is
    Sayers' ST in his coordinates [z_s, z_s', z_u, z_u'] (the plant's x = T z + E z_r), and
    (Ad - I) B1 gives his PR: the suite's road convention is Sayers' assumption."""
    car = vehicles.load("golden-car-iri").car
    dt = 0.25 / iri.IRI_SPEED_M_PER_S
    Ad, B1d, _ = zoh_discretise(plant(car), dt)
    # x = [z_s - z_u, z_u - z_r, dz_s/dt, dz_u/dt] from Sayers' [z_s, dz_s/dt, z_u, dz_u/dt]
    T = np.array([[1.0, 0, -1, 0], [0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    ST = np.linalg.solve(T, Ad @ T)
    PR = np.linalg.solve(T, (Ad - np.eye(4)) @ plant(car).B1[:, 0])
    ST_exact, PR_exact = iri.sayers_coefficients(0.25)
    assert np.max(np.abs(ST - ST_exact)) < 1e-12
    assert np.max(np.abs(PR - PR_exact)) < 1e-11
    assert np.max(np.abs(ST / SAYERS_PRINTED[0.25][0] - 1.0)) < SIX_DIGITS
    # B1d of the plant is the road velocity's ZOH: the integral of Ad, applied to B1
    assert np.allclose(B1d, np.linalg.solve(plant(car).A, (Ad - np.eye(4)) @ plant(car).B1[:, 0]))


def test_the_golden_car_preset_is_the_standards_car():
    v = vehicles.load("golden-car-iri")
    c = v.car
    assert c.tyre_stiffness_n_per_m / c.sprung_mass_kg == pytest.approx(653.0, rel=1e-15)
    assert c.suspension_stiffness_n_per_m / c.sprung_mass_kg == pytest.approx(63.3, rel=1e-15)
    assert c.suspension_damping_n_s_per_m / c.sprung_mass_kg == pytest.approx(6.0, rel=1e-15)
    assert c.unsprung_mass_kg / c.sprung_mass_kg == pytest.approx(0.15, rel=1e-15)
    assert c.tyre_damping_n_s_per_m == 0.0
    assert "Technical Paper 46" in v.source and "E1926" in v.source
    assert "sprung_mass_kg" in v.unconfirmed  # only the ratios are the standard's


def test_segment_iris_match_the_reference_implementation(profile_1):
    x, y = profile_1
    for segment_m, reference in ((20.0, REFERENCE_IRI_20M), (100.0, REFERENCE_IRI_100M)):
        out = iri.iri_m_per_km(x, y, segment_m=segment_m)
        assert out.segment_start_m.tolist() == [478.0 + segment_m * i
                                                for i in range(len(reference))]
        assert np.max(np.abs(out.segment_m_per_km - np.array(reference))) < SEGMENT_IRI_M_PER_KM
    # the overall IRI is the mean over the whole 544 m (the 4 m after the last 20 m segment too)
    whole = iri.iri_m_per_km(x, y, segment_m=20.0)
    assert whole.overall_m_per_km == pytest.approx(3.33545, abs=1e-5)
    assert iri.iri_m_per_km(x, y).segment_m_per_km.size == 5  # default segments: 100 m


def test_a_straight_ramp_has_zero_iri_and_a_sine_has_the_gain_of_the_golden_car():
    """On a ramp the start-up state is the steady state: nothing accumulates. On a long sine
    the IRI settles to the closed-form |H(j omega)| of the relative velocity."""
    x = np.arange(0.0, 200.0, 0.25)
    ramp = iri.iri_m_per_km(x, 0.03 * x + 1.0)
    assert ramp.overall_m_per_km < 1e-12
    wavelength_m, amplitude_m = 5.0, 0.002
    x = np.arange(0.0, 2000.0 + 1e-9, 0.05)
    out = iri.iri_m_per_km(x, amplitude_m * np.sin(2 * np.pi * x / wavelength_m), segment_m=100.0)
    A, B = iri.golden_car_matrices()
    omega = 2 * np.pi * iri.IRI_SPEED_M_PER_S / wavelength_m
    H = np.linalg.solve(1j * omega * np.eye(4) - A, B)
    rel_velocity_amplitude = abs(H[1] - H[3]) * amplitude_m
    # the mean of |sin| is 2/pi; the 250 mm average of a 5 m wave scales it by sinc(0.25/5)
    smoothing = np.sinc(0.25 / wavelength_m)
    expected = 2 / np.pi * rel_velocity_amplitude * smoothing / iri.IRI_SPEED_M_PER_S * 1000
    assert out.segment_m_per_km[-1] == pytest.approx(expected, rel=2e-4)


@pytest.mark.parametrize("x, y, segment_m, words", [
    (np.arange(0, 20, 0.25), np.full(80, np.nan), None, "NaN"),
    (np.arange(0, 10, 0.25), np.zeros(40), 5.0, "shorter than the 11 m"),
    (np.r_[np.arange(0, 20, 0.25), 20.3], np.zeros(81), 10.0, "not uniformly spaced"),
    (np.arange(0, 20, 0.25)[::-1], np.zeros(80), 10.0, "must increase"),
    (np.arange(0, 20, 0.25), np.zeros(79), 10.0, "one length"),
    (np.arange(0, 20, 0.25), np.zeros(80), 10.1, "whole number of samples"),
    (np.arange(0, 20, 0.3), np.zeros(67), None, "the default; give segment_m"),
    (np.arange(0, 20, 0.25), np.zeros(80), -1.0, "finite number > 0"),
])
def test_a_profile_the_iri_is_not_defined_on_is_refused_naming_why(x, y, segment_m, words):
    with pytest.raises(InputError, match=words):
        iri.iri_m_per_km(x, y, segment_m=segment_m)


def _relative_velocity(trajectory, substeps):
    v = trajectory.state[:, SPRUNG_VELOCITY] - trajectory.state[:, UNSPRUNG_VELOCITY]
    return v[::substeps]


# The suite's linear rollout is the same exact ZOH as Sayers' recursion, in other
# coordinates: round-off only (measured 4e-16 m/km overall, 5e-15 per 20 m segment).
LINEAR_M_PER_KM = 1e-12
# MuJoCo's RK4 at dt = dx / v / 10 = 1.125 ms (wheel hop 67.6 rad/s: 0.076 rad per step):
# measured 2.4e-6 m/km worst segment, 9e-7 overall; at 0.25 ms 5.9e-9 (RK4's dt^4).
MUJOCO_SUBSTEPS = 10
MUJOCO_M_PER_KM = 1e-5


@pytest.fixture(scope="module")
def three_ways(profile_1):
    """The IRI of profile_1 (20 m segments) from Sayers' recursion, the suite's linear
    rollout and the MuJoCo quarter car of the golden-car preset, both from rest on
    iri.rollout_road."""
    from mjcf.quarter_car import build_model
    from validate.sim.rollout import rollout_linear, rollout_mujoco

    x, y = profile_1
    car = vehicles.load("golden-car-iri").car
    recursion = iri.iri_m_per_km(x, y, segment_m=20.0)
    road = iri.rollout_road(x, y)
    linear = rollout_linear(car, np.zeros(4), road, delay_steps=0)
    fine = iri.rollout_road(x, y, substeps=MUJOCO_SUBSTEPS)
    mj = rollout_mujoco(build_model(car, timestep_s=fine.timestep_s), np.zeros(4), fine,
                        delay_steps=0)
    return (recursion,
            iri.iri_of_relative_velocity(x, y, _relative_velocity(linear, 1), segment_m=20.0),
            iri.iri_of_relative_velocity(x, y, _relative_velocity(mj, MUJOCO_SUBSTEPS),
                                         segment_m=20.0))


def test_recursion_linear_model_and_mujoco_give_one_iri(three_ways):
    recursion, linear, mj = three_ways
    assert abs(linear.overall_m_per_km - recursion.overall_m_per_km) < LINEAR_M_PER_KM
    assert np.max(np.abs(linear.segment_m_per_km - recursion.segment_m_per_km)) < LINEAR_M_PER_KM
    assert abs(mj.overall_m_per_km - recursion.overall_m_per_km) < MUJOCO_M_PER_KM
    assert np.max(np.abs(mj.segment_m_per_km - recursion.segment_m_per_km)) < MUJOCO_M_PER_KM
    # and each is the reference implementation's
    assert np.max(np.abs(mj.segment_m_per_km - np.array(REFERENCE_IRI_20M))) < SEGMENT_IRI_M_PER_KM


def test_the_rollout_road_is_the_profile_less_the_start_up_ramp(profile_1):
    x, y = profile_1
    road = iri.rollout_road(x, y, substeps=3)
    s0 = (y[44] - y[0]) / 11.0  # 11 m = 44 samples of 0.25 m
    assert road.timestep_s == pytest.approx(0.25 / iri.IRI_SPEED_M_PER_S / 3, rel=1e-15)
    assert road.displacement_m[0] == 0.0
    assert np.allclose(road.displacement_m[::3], (y - y[0]) - s0 * (x - x[0]), atol=1e-12)
    assert np.all(road.velocity_m_per_s[0:3] == road.velocity_m_per_s[0])  # linear in a sample
    with pytest.raises(InputError, match="substeps"):
        iri.rollout_road(x, y, substeps=0)
    with pytest.raises(InputError, match="2177 samples"):
        iri.iri_of_relative_velocity(x, y, np.zeros(10))


# -- the command ------------------------------------------------------------------------------

def test_validate_iri_prints_and_writes_what_the_reference_gives(tmp_path, capsys):
    import json

    from tests.cli_run import run

    out = tmp_path / "iri.json"
    code, text, err = run("validate", ["iri", str(PROFILE_1), "--segment-m", "20",
                                       "--json", str(out)], capsys)
    assert code == 0, err
    assert "overall 3.335 m/km over 544 m" in text
    assert "478-498       3.671" in text
    assert "w fitted: G_d(n0) = 61.36e-6 m^3, w = 2.485: class B" in text
    assert "w = 2:    G_d(n0) = 55.21e-6 m^3: class B" in text
    doc = json.loads(out.read_text())
    assert np.max(np.abs(np.array(doc["iri"]["segment_m_per_km"]) - REFERENCE_IRI_20M)) \
        < SEGMENT_IRI_M_PER_KM
    assert doc["iso8608"]["waviness_free"]["class"] == "B"
    assert doc["iso8608"]["welch_segment_m"] == 100.0


def _csv(tmp_path, x, z_mm, name="road.csv"):
    path = tmp_path / name
    rows = "\n".join(f"{float(a)!r},{'' if np.isnan(z) else repr(float(z))}"
                     for a, z in zip(x, z_mm, strict=True))
    path.write_text("distance [m],z [mm]\n" + rows + "\n")
    return path


def test_a_csv_profile_in_mm_gives_the_same_iri(profile_1, tmp_path, capsys):
    from tests.cli_run import run

    x, y = profile_1
    path = _csv(tmp_path, x, y * 1e3)
    code, text, err = run("validate", ["iri", str(path), "--segment-m", "100"], capsys)
    assert code == 0, err
    assert "overall 3.335 m/km" in text and "478-578       3.298" in text


@pytest.mark.parametrize("case, needles", [
    ("nan", ("road.csv", "missing (NaN)", "--fill-nan")),
    ("short", ("road.csv", "shorter than the 11 m")),
    ("uneven", ("road.csv", "not uniformly spaced")),
    ("segment", ("road.csv", "--segment-m 10.1 m is not a whole number of samples")),
    ("three columns", ("road.txt", "line 2 has 3 cells")),
    ("json is the input", ("--json", "same file as FILE")),
])
def test_validate_iri_refuses_a_bad_profile_in_one_line(case, needles, tmp_path, capsys):
    from tests.cli_run import refused

    x = np.arange(0.0, 30.0, 0.25)
    z = np.sin(x)
    argv = []
    if case == "nan":
        z[7] = np.nan
    if case == "short":
        x, z = x[:40], z[:40]
    if case == "uneven":
        x = x.copy()
        x[5] += 0.01
    if case == "segment":
        argv = ["--segment-m", "10.1"]
    if case == "three columns":
        path = tmp_path / "road.txt"
        path.write_text("0 1\n0.25 1 2\n")
    else:
        path = _csv(tmp_path, x, z)
    if case == "json is the input":
        argv = ["--json", str(path)]
    refused("validate", ["iri", str(path), *argv], capsys, *needles)
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # nothing written
