"""The International Roughness Index (IRI) of a longitudinal road profile, as ASTM E1926 and
World Bank Technical Paper 46 (Sayers, Gillespie, Paterson 1986) define it.

The "golden car": a quarter car per unit sprung mass, k_t/m_s = 653 s^-2, k_s/m_s = 63.3
s^-2, c_s/m_s = 6.0 s^-1, m_u/m_s = 0.15, driven at 80 km/h over the profile. The profile is
first smoothed by a 250 mm moving average (on a profile sampled at dx < 0.25 m; a base of
k = max(1, round(0.25 / dx)) samples, so nothing is smoothed at dx = 0.25 m). The car
starts as if it had driven up the slope of the first 11 m for ever (Z_s' = Z_u' = that
slope, no deflection), and

    IRI = (1/L) sum over the samples of |dz_s/dx - dz_u/dx| dx      [m/m; reported in m/km]

i.e. the accumulated suspension stroke per distance. Between samples the profile is linear
(its slope constant over each sample, as Sayers' algorithm assumes), which is also the
suite's road convention: the state update over one sample is the exact zero-order hold of
the slope, x_{k+1} = ST x_k + PR s_k with Sayers' matrices ST = e^{A dt},
PR = A^-1 (ST - I) B, dt = dx / v (`sayers_coefficients`; they reproduce the ST printed for
dx = 0.25 m (WTP-46, Sayers 1995) and 0.1 m to 6 digits and PR(2..4) too; the printed PR(1)
is off in its 5th digit, inconsistent with the printed ST: tests/test_iri.py).

Segments are whole segments from the first sample (a last partial segment is not reported;
the overall IRI covers the whole profile). Only positions on a uniform grid are taken; a
profile with NaN cells, a non-uniform spacing or shorter than the 11 m start-up is an
InputError naming what is wrong.

`iri_m_per_km` is the closed-form recursion. The same IRI comes out of the suite's own models
(the golden car as the vehicle preset "golden-car-iri", its linear rollout and its MuJoCo
quarter car) driven over `rollout_road` from rest, and `iri_of_relative_velocity` applied
to their ż_s - ż_u: by linearity the car started on the steady ramp of the start-up slope
equals the car started at rest on the profile minus that ramp (on the ramp itself
ż_s - ż_u = 0), so no lead-in is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from suite.errors import InputError
from validate.sim.roads import SampledRoad

# The golden car per unit sprung mass (ASTM E1926; WTP-46 section 5): k_t/m_s, k_s/m_s
# [1/s^2], c_s/m_s [1/s], m_u/m_s [-].
TYRE_STIFFNESS_PER_SPRUNG_MASS = 653.0
SUSPENSION_STIFFNESS_PER_SPRUNG_MASS = 63.3
SUSPENSION_DAMPING_PER_SPRUNG_MASS = 6.0
UNSPRUNG_PER_SPRUNG_MASS = 0.15
IRI_SPEED_M_PER_S = 80.0 / 3.6
MOVING_AVERAGE_M = 0.25
STARTUP_M = 11.0
DEFAULT_SEGMENT_M = 100.0
# Spacing differences allowed by float rounding of printed distances (relative to dx).
_UNIFORM_SPACING_RTOL = 1e-6
# A segment length within this fraction of a sample from a whole number of samples.
_WHOLE_SAMPLES_RTOL = 1e-9
_M_PER_KM = 1000.0


@dataclass(frozen=True)
class IriResult:
    """IRI [m/km] over the whole profile, and per whole segment: segment_start_m (n_seg,)
    [m] where each starts (the profile's own distance axis), segment_m_per_km (n_seg,)."""

    overall_m_per_km: float
    segment_start_m: np.ndarray
    segment_m_per_km: np.ndarray


def golden_car_matrices() -> tuple[np.ndarray, np.ndarray]:
    """(A (4,4), B (4,)) of the golden car in Sayers' state [z_s, dz_s/dt, z_u, dz_u/dt] with
    the elevation y as input: z'' = A z + B y, per unit sprung mass."""
    kt, ks = TYRE_STIFFNESS_PER_SPRUNG_MASS, SUSPENSION_STIFFNESS_PER_SPRUNG_MASS
    cs, mu = SUSPENSION_DAMPING_PER_SPRUNG_MASS, UNSPRUNG_PER_SPRUNG_MASS
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-ks, -cs, ks, cs],
                  [0.0, 0.0, 0.0, 1.0],
                  [ks / mu, cs / mu, -(kt + ks) / mu, -cs / mu]])
    B = np.array([0.0, 0.0, 0.0, kt / mu])
    return A, B


def sayers_coefficients(sample_interval_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Sayers' (ST (4,4), PR (4,)) for a sample interval dx [m] at 80 km/h: the exact
    zero-order hold of the golden car over dt = dx / v, ST = e^{A dt}, PR = A^-1 (ST - I) B
    (= e - ST e with e = [1, 0, 1, 0]: a constant slope is a steady state)."""
    A, B = golden_car_matrices()
    ST = expm(A * (sample_interval_m / IRI_SPEED_M_PER_S))
    return ST, np.linalg.solve(A, (ST - np.eye(4)) @ B)


@dataclass(frozen=True)
class _Profile:
    """A checked profile: dx [m], the smoothed slopes s (n_steps,), the start-up slope s0 and
    the distance of the first sample [m]."""

    dx_m: float
    slopes: np.ndarray
    startup_slope: float
    start_m: float


def check_profile(distance_m: np.ndarray, elevation_m: np.ndarray, *,
                  segment_m: float | None = None, segment_name: str = "segment_m") -> float:
    """The sample interval dx [m] of a profile fit for the IRI, or InputError saying what is
    wrong (names the argument): shapes, NaN or infinite cells, a non-increasing or
    non-uniform spacing, shorter than the 11 m start-up, a segment that is not a whole
    number of samples (named `segment_name`)."""
    p = _prepare(distance_m, elevation_m)
    _segment_samples(p.dx_m, segment_m, segment_name)
    return p.dx_m


def check_uniform_profile(distance_m: np.ndarray, elevation_m: np.ndarray) -> float:
    """The sample interval dx [m] of a profile on a uniform grid, or InputError: shapes, NaN
    or infinite cells, a non-increasing or non-uniform spacing (what any profile analysis
    needs; the IRI also needs the 11 m start-up, `check_profile`)."""
    x = np.asarray(distance_m, dtype=float)
    y = np.asarray(elevation_m, dtype=float)
    if x.ndim != 1 or y.shape != x.shape:
        raise InputError(f"distance_m and elevation_m must be 1-D arrays of one length, got "
                         f"shapes {x.shape} and {y.shape}")
    if x.size < 2:
        raise InputError(f"a profile needs at least 2 samples, got {x.size}")
    for name, values in (("distance_m", x), ("elevation_m", y)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InputError(f"{name} has {bad.size} NaN or infinite value(s), the first at "
                             f"sample {bad[0]} (a profile with gaps needs a fill first)")
    steps = np.diff(x)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise InputError(f"distance_m must increase, but sample {i + 1} ({x[i + 1]!r} m) does "
                         f"not follow sample {i} ({x[i]!r} m)")
    dx = float((x[-1] - x[0]) / (x.size - 1))
    worst = int(np.argmax(np.abs(steps - dx)))
    if abs(steps[worst] - dx) > _UNIFORM_SPACING_RTOL * dx:
        raise InputError(f"distance_m is not uniformly spaced: the step after {x[worst]!r} m "
                         f"is {steps[worst]!r} m against the mean {dx!r} m (resample first)")
    return dx


def _prepare(distance_m, elevation_m, *, startup_m: float = STARTUP_M) -> _Profile:
    dx = check_uniform_profile(distance_m, elevation_m)
    x = np.asarray(distance_m, dtype=float)
    y = np.asarray(elevation_m, dtype=float)
    length = float(x[-1] - x[0])
    if length < startup_m:
        raise InputError(f"the profile is {length:g} m long, shorter than the {startup_m:g} m "
                         f"the IRI's start-up slope is taken over")
    base = max(1, round(MOVING_AVERAGE_M / dx))
    if x.size <= base:
        raise InputError(f"the profile has {x.size} samples, too few for the "
                         f"{MOVING_AVERAGE_M:g} m moving average ({base} samples)")
    # The moving average of `base` samples, differenced: the slope over `base` samples.
    slopes = (y[base:] - y[:-base]) / (base * dx)
    startup_slope = (float(np.interp(x[0] + startup_m, x, y)) - y[0]) / startup_m
    return _Profile(dx, slopes, startup_slope, float(x[0]))


def _segment_samples(dx_m: float, segment_m: float | None, name: str = "segment_m") -> int:
    """The segment length (default DEFAULT_SEGMENT_M) in samples, or InputError."""
    seg = DEFAULT_SEGMENT_M if segment_m is None else segment_m
    if not (isinstance(seg, (int, float)) and not isinstance(seg, bool) and math.isfinite(seg)
            and seg > 0):
        raise InputError(f"{name} must be a finite number > 0, got {segment_m!r}")
    ratio = seg / dx_m
    n = round(ratio) if math.isfinite(ratio) else 0  # 1e308 m over 0.1 m: not whole
    if n < 1 or abs(n * dx_m - seg) > _WHOLE_SAMPLES_RTOL * seg:
        raise InputError(f"{name} {seg!r} m is not a whole number of samples of {dx_m!r} m"
                         + (f" (the default; give {name})" if segment_m is None else ""))
    return int(n)


def iri_m_per_km(distance_m: np.ndarray, elevation_m: np.ndarray, *,
                 segment_m: float | None = None) -> IriResult:
    """The IRI of a profile (module docstring): distance_m (n,) [m] uniformly spaced,
    elevation_m (n,) [m]; segment_m [m] a whole number of samples (default 100 m).
    InputError for a profile the IRI is not defined on (`check_profile`)."""
    p = _prepare(distance_m, elevation_m)
    m = _segment_samples(p.dx_m, segment_m)
    return _accumulate(_sayers_stroke(p), p, m)


def _sayers_stroke(p: _Profile) -> np.ndarray:
    """|dz_s/dx - dz_u/dx| [m/m] at the end of each sample: Sayers' recursion from the
    start-up state."""
    ST, PR = sayers_coefficients(p.dx_m)
    z = np.array([p.startup_slope, 0.0, p.startup_slope, 0.0])
    stroke = np.empty(p.slopes.size)  # |dz_s/dx - dz_u/dx| at the end of each sample
    for i, s in enumerate(p.slopes.tolist()):
        z = ST @ z + PR * s
        stroke[i] = abs(z[0] - z[2])
    return stroke


def _accumulate(stroke: np.ndarray, p: _Profile, m: int) -> IriResult:
    n_seg = stroke.size // m
    if not n_seg:  # m may be beyond what numpy can shape or count: no whole segment
        return IriResult(float(stroke.mean() * _M_PER_KM), np.empty(0), np.empty(0))
    per_segment = stroke[:n_seg * m].reshape(n_seg, m).mean(axis=1) * _M_PER_KM
    starts = p.start_m + np.arange(n_seg) * m * p.dx_m
    return IriResult(float(stroke.mean() * _M_PER_KM), starts, per_segment)


def rollout_road(distance_m: np.ndarray, elevation_m: np.ndarray, *,
                 substeps: int = 1) -> SampledRoad:
    """The profile as the road a quarter-car rollout starting at rest takes (module
    docstring): the smoothed profile minus the ramp of the start-up slope, from z_r = 0, at
    80 km/h, on a time grid of dt = dx / (v substeps) (linear between the profile's samples,
    so the road velocity is constant over each sample). The rollout's ż_s - ż_u at every
    `substeps`-th step is what `iri_of_relative_velocity` takes."""
    if not (isinstance(substeps, int) and not isinstance(substeps, bool) and substeps >= 1):
        raise InputError(f"substeps must be an integer >= 1, got {substeps!r}")
    p = _prepare(distance_m, elevation_m)
    dt = p.dx_m / IRI_SPEED_M_PER_S / substeps
    w = np.repeat((p.slopes - p.startup_slope) * IRI_SPEED_M_PER_S, substeps)
    z = np.concatenate([[0.0], np.cumsum(w * dt)])
    return SampledRoad(np.arange(z.size) * dt, z, w, dt)


def iri_of_relative_velocity(distance_m: np.ndarray, elevation_m: np.ndarray,
                             relative_velocity_m_per_s: np.ndarray, *,
                             segment_m: float | None = None) -> IriResult:
    """The IRI from a rollout over `rollout_road(distance_m, elevation_m, substeps=N)`:
    relative_velocity_m_per_s the rollout's ż_s - ż_u [m/s] at its every N-th time step
    (n_steps + 1,) from t = 0, the profile's samples (the first, at rest, is not counted)."""
    p = _prepare(distance_m, elevation_m)
    m = _segment_samples(p.dx_m, segment_m)
    v = np.asarray(relative_velocity_m_per_s, dtype=float)
    if v.shape != (p.slopes.size + 1,):
        raise InputError(f"relative_velocity_m_per_s must have {p.slopes.size + 1} samples "
                         f"(one per profile sample the car passes), got shape {v.shape}")
    return _accumulate(np.abs(v[1:]) / IRI_SPEED_M_PER_S, p, m)
