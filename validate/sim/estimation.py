"""Online sprung-mass estimation in the closed loop: what the controller schedules K(alpha) on
when the load is not known.

A `MassEstimator` is a frozen description (it sits in a scenario); `start` gives a
`MassTracker` that runs for `nsim` simulations at once, vectorised, the same code on both
models. It sees only what a car can measure:
  - the suspension deflection [m] as a sensor reports it, from a fixed zero (the equilibrium
    at the start of the run: a load event moves the car's static sag, not the sensor's zero),
    and its rate [m/s];
  - the sprung (body) acceleration [m/s^2], what an accelerometer on the body measures (its
    constant gravity reading is removed by the band-pass below, like any offset);
  - the actuator force applied [N] (known: the controller's own command as the actuator
    delivers it);
  - the suspension's known spring rate k_s [N/m] and damping c_s [N s/m].
Never the true mass. It runs at its control period (every simulation step unless
`control_period_s` is given), one sample behind the loop: the estimate that schedules the
command at t_k has seen the samples up to t_{k-1} (the acceleration at t_k depends on the
force applied at t_k, which the command being computed may be).

`RLSMassEstimator`: recursive least squares with exponential forgetting on the sprung-mass
equation of eq. (1), m_s z_s'' = -(k_s x1 + c_s x1') + u:
    y = -(k_s x1 + c_s x1') + u,  phi = z_s'',  theta = m_s,
    K = P phi / (lambda + phi P phi),  theta <- theta + K (y - phi theta),  P <- (P - K phi P) / lambda,
the scalar case of RLS with forgetting as in Vahidi, Stefanopoulou and Peng, "Recursive least
squares with forgetting for online estimation of vehicle mass and road grade: theory and
experiments", Vehicle System Dynamics 43(1):31-55, 2005. Following the filtered-data and
supervisory-data-extraction idea of Fathy, Kang and Stein, "Online vehicle mass estimation using
recursive least squares and supervisory data extraction", Proc. American Control Conference
2008 (there on the longitudinal dynamics), and the vertical-ride setting of Pence, Hays, Fathy,
Sandu and Stein, "Vehicle sprung mass estimation for rough terrain" (a base-excitation model of
the ride dynamics, with RLS among the estimators it benchmarks); here the spring rate and the
damping are known and the actuator force is measured, which fixes the mass's scale:
  - both sides pass the same band-pass (Butterworth, order 2 per edge, `band_hz` default
    0.5-15 Hz, at the estimator's rate): a linear filter keeps the regression exact
    (BP(y) = m_s BP(phi) for a constant m_s) and removes static sag, the sensor's zero, the
    accelerometer's gravity reading, and a load's step in the deflection's static part (two
    zeros at 0 Hz: a constant and a ramp both decay out, but not a step's transient:
    see the restart below);
  - the update runs only while the filtered acceleration carries energy: its mean square over
    `gate_window_s` (an exponential average) above `excitation_threshold_m_per_s2` squared; on a
    smooth road theta and P are frozen, so P cannot wind up;
  - forgetting lambda = exp(-T / memory_s) per update of period T (0.999 at 1 kHz, 0.9999 at
    10 kHz for the default 1 s memory): the mass is piecewise constant, so the memory is long
    against the estimator's period;
  - a restart on a static change (in the spirit of Fathy et al.'s supervisory data extraction:
    use only data the model explains). The deflection sensor's zero stays where it was when the
    load changes, so with the mass constant the static residual r = y - theta z_s'' is a
    constant: 0 from the start, dm g after a load change of dm (the new load's sag). Through
    the band-pass that step becomes a transient which the car's own sag (an acceleration of
    -dm g / m at the instant) correlates with: the estimate was dragged back toward the old
    mass and, once the excitation died, frozen there (300 + 40 kg at 0.4 s into the bump ended
    at 298.5 kg). So r is averaged over `load_detector_window_s` (exponentially, default
    0.02 s), and when it leaves its reference by more than `load_change_threshold_kg` g (default
    3 kg) the band-pass starts again in the steady state of that sample and P goes back to its
    initial value; theta carries on from where it is. After the restart the regression is
    exact for the new mass (the step's constant is the filters' new steady state), so the
    estimate converges as fast as at the start of a run. For `restart_holdoff_s` (default
    0.25 s) after a restart, and at the start of the run, the detector waits, then takes the
    settled average as its reference: a load change inside that window is not detected at once
    (it is later if the estimate then moves by more than the threshold: +40 kg 0.1 s into the
    bump ends within 0.04 %; otherwise the estimate stays biased as before). A change smaller
    than the threshold is not detected (its bias scales with it: about 12 % of the change in
    the worst case measured; 2.5 kg at 0.4 s into the bump ends within 0.01 %). Measured on
    the bump (1e-3 s, state feedback, 300 + 40 kg): a 0.3 s ramp from 0.4 s ends within
    0.02 %, a step at 1.5 s (the car ringing down) within 0.04 %.
    r uses the acceleration as given: the loop gives z_s'' itself; an accelerometer offset b
    (its gravity reading, say) adds -theta b to r, so a later move of theta by more than the
    threshold times g / b restarts the filters too (harmless: the estimate carries on).
Measured (tests/test_mass_estimation.py): state feedback, class C at 72 km/h, 1 kHz: from the
middle of the range to within 2 % of 256 or 384 kg in at most 0.12 s of road (no restart
happens at a constant mass: the figures are those without the detector); a +20 % step
(320 -> 384 kg) is back within 2 % after 0.06 s (before the restart existed: 2.1-2.7 s, the
estimate first moving the wrong way by up to 30 %). On the paper's bump (1e-4 s, both models,
both published gains) a step of +40 kg (300 kg) or -40 kg (340 kg) at 0.4 or 0.6 s is within
2 % after at most 0.11 s and ends within 0.003 % (before: -12.2 %, +17.3 %, +2.0 %, -4.0 %
with state feedback). The scheduling mass is clipped to the design range meanwhile.
What estimation costs against a known mass (published gains, MuJoCo): with the mass constant,
the bump's peaks move by at most +0.0065 % (256-384 kg, 0 and 50 ms, 1e-4 s) and the random
road's RMS and peaks by nothing in the fourth digit (the estimate has converged within the
first 0.09 s); with +64 kg boarding at the start of the bump, the peak sprung acceleration is
0.29 % (state) / 0.57 % (output) above that of gains switched at the instant (a stale 320 kg
schedule: 2.4 % / 4.8 %), and +64 kg one second into the random road's window raises the RMS by
0.003 % / 0.002 % (2 roads; 0.10 % / 0.21 % before the restart on a static change).
The filters start in the steady state of the first sample (as if the sensors had been
reading it for a long time: an offset present from the start causes no transient; at rest,
zero deviations, this is the zero state). The estimate is clipped to [min_mass_kg,
max_mass_kg] (physical bounds, default 1-10,000 kg, so a transient can never schedule a
negative mass); the scheduling mass is then clipped to the design range by the caller
(`validate.sim.loop`).
Measurement noise is not modelled: with noise on phi ordinary RLS is biased low
(errors-in-variables; Pence et al. also benchmark recursive total least squares).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import Protocol, runtime_checkable

import numpy as np

from designer.parameters import GRAVITY_M_PER_S2, PAPER_MASS_RANGE, MassRange
from validate.errors import ScenarioError
from validate.sim.defaults import ESTIMATOR_NAMES

# Butterworth order of the band-pass: 2 gives each edge two poles, so the high-pass has the
# two zeros at 0 Hz that remove a ramp (a load taken on gradually) as well as a step.
BAND_ORDER = 2
# The estimate's physical clip [kg]: wide enough to never bind on a car, and positive, so a
# transient of the regression can never be scheduled as a negative or zero mass.
ESTIMATE_FLOOR_KG = 1.0
ESTIMATE_CEILING_KG = 10_000.0
# The excitation gate's default threshold on the band-passed sprung acceleration, in mm/s^2:
# a tuning value of the estimator (measured on the paper's roads), not a property of the
# vehicle, and not the paper's 50 ms delay bound that a literal 0.05 reads as.
EXCITATION_THRESHOLD_MM_PER_S2 = 50


@runtime_checkable
class MassTracker(Protocol):
    """A running estimate for nsim simulations; `update` takes one sample of each (nsim,)."""

    estimate_kg: np.ndarray
    updating: np.ndarray

    def update(self, deflection_m: np.ndarray, deflection_rate_m_per_s: np.ndarray,
               sprung_accel_m_per_s2: np.ndarray, actuator_force_n: np.ndarray) -> np.ndarray:
        """One sample per simulation (nsim,) each; returns the estimate after it (nsim,) [kg]."""
        ...


@runtime_checkable
class MassEstimator(Protocol):
    """What a scenario holds: a name, the period it runs at [s] (None: every step), the initial
    estimate [kg] (None: the middle of the controller's design range, or of `fallback_range`
    for a controller without one, the passive suspension), and `start`."""

    name: str
    control_period_s: float | None
    initial_mass_kg: float | None
    fallback_range: MassRange

    def start(self, *, nsim: int, period_s: float, suspension_stiffness_n_per_m: np.ndarray,
              suspension_damping_n_s_per_m: np.ndarray, initial_mass_kg: np.ndarray) -> MassTracker:
        """A tracker for nsim simulations sampled every period_s [s]; k_s, c_s and the initial
        estimate (nsim,) each."""
        ...

    def describe(self) -> str:
        """One line for tables."""
        ...

    def to_json_dict(self) -> dict:
        """Its settings, in the JSON convention."""
        ...


def _positive(name: str, value: object) -> float:
    if not (isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
            and value > 0):
        raise ScenarioError(f"mass estimator: {name} must be finite and > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class RLSMassEstimator:
    """RLS with forgetting on the band-passed sprung-mass equation (module docstring).

    band_hz (low, high) [Hz]; memory_s: forgetting time constant [s]; gate_window_s: the
    window of the excitation gate [s]; excitation_threshold_m_per_s2: the RMS of filtered
    acceleration above which it updates; initial_covariance_kg2_s4_per_m2: P at the start
    [kg^2 / (m/s^2)^2] (the prior is worth 1/P (m/s^2)^2 of filtered acceleration squared, one
    sample's worth at the default of 1); initial_mass_kg: the first estimate (None: the middle
    of the controller's design range, or of fallback_range for the passive suspension);
    control_period_s: the period it runs at (None: every step); min_mass_kg / max_mass_kg:
    the estimate's physical clip; load_change_threshold_kg, load_detector_window_s,
    restart_holdoff_s: the restart on a static change (module docstring).
    """

    band_hz: tuple[float, float] = (0.5, 15.0)
    memory_s: float = 1.0
    gate_window_s: float = 0.5
    excitation_threshold_m_per_s2: float = EXCITATION_THRESHOLD_MM_PER_S2 * 1e-3
    initial_covariance_kg2_s4_per_m2: float = 1.0
    initial_mass_kg: float | None = None
    control_period_s: float | None = None
    min_mass_kg: float = ESTIMATE_FLOOR_KG
    max_mass_kg: float = ESTIMATE_CEILING_KG
    fallback_range: MassRange = PAPER_MASS_RANGE
    load_change_threshold_kg: float = 3.0
    load_detector_window_s: float = 0.02
    restart_holdoff_s: float = 0.25
    name: str = "rls"

    def __post_init__(self) -> None:
        lo, hi = (_positive("band_hz", f) for f in self.band_hz) if len(self.band_hz) == 2 else (0, 0)
        if not 0 < lo < hi:
            raise ScenarioError(f"mass estimator: band_hz must be (low, high) with 0 < low < high, "
                                f"got {self.band_hz!r}")
        object.__setattr__(self, "band_hz", (lo, hi))
        for name in ("memory_s", "gate_window_s", "initial_covariance_kg2_s4_per_m2",
                     "min_mass_kg", "max_mass_kg", "load_change_threshold_kg",
                     "load_detector_window_s", "restart_holdoff_s"):
            _positive(name, getattr(self, name))
        if not (isinstance(self.excitation_threshold_m_per_s2, Real)
                and math.isfinite(self.excitation_threshold_m_per_s2)
                and self.excitation_threshold_m_per_s2 >= 0):
            raise ScenarioError(f"mass estimator: excitation_threshold_m_per_s2 must be finite "
                                f"and >= 0, got {self.excitation_threshold_m_per_s2!r}")
        if self.min_mass_kg >= self.max_mass_kg:
            raise ScenarioError(f"mass estimator: min_mass_kg {self.min_mass_kg!r} must be below "
                                f"max_mass_kg {self.max_mass_kg!r}")
        if self.initial_mass_kg is not None:
            m = _positive("initial_mass_kg", self.initial_mass_kg)
            if not self.min_mass_kg <= m <= self.max_mass_kg:
                raise ScenarioError(f"mass estimator: initial_mass_kg {m!r} is outside "
                                    f"[{self.min_mass_kg!r}, {self.max_mass_kg!r}] kg")
        if self.control_period_s is not None:
            _positive("control_period_s", self.control_period_s)

    def forgetting_factor(self, period_s: float) -> float:
        """lambda = exp(-period_s / memory_s) per update."""
        return math.exp(-period_s / self.memory_s)

    def check(self, period_s: float) -> None:
        """Refuse a band whose upper edge is not below the Nyquist rate of the sampling period
        [s] (ScenarioError naming both)."""
        if self.band_hz[1] >= 0.5 / period_s:
            raise ScenarioError(f"mass estimator: band_hz upper edge {self.band_hz[1]!r} Hz is "
                                f"not below the Nyquist rate {0.5 / period_s:g} Hz of its "
                                f"period {period_s!r} s")

    def start(self, *, nsim: int, period_s: float, suspension_stiffness_n_per_m: np.ndarray,
              suspension_damping_n_s_per_m: np.ndarray, initial_mass_kg: np.ndarray
              ) -> RLSTracker:
        """A tracker for nsim simulations sampled every period_s [s] (k_s, c_s, initial (nsim,))."""
        self.check(period_s)
        return RLSTracker(self, nsim=nsim, period_s=period_s,
                          ks=np.broadcast_to(np.asarray(suspension_stiffness_n_per_m, float), (nsim,)),
                          cs=np.broadcast_to(np.asarray(suspension_damping_n_s_per_m, float), (nsim,)),
                          initial_mass_kg=np.broadcast_to(np.asarray(initial_mass_kg, float), (nsim,)))

    def describe(self) -> str:
        """One line for tables."""
        return (f"RLS mass estimator ({self.band_hz[0]:g}-{self.band_hz[1]:g} Hz band-pass, "
                f"{self.memory_s:g} s memory, gate {self.excitation_threshold_m_per_s2:g} m/s^2 "
                f"RMS over {self.gate_window_s:g} s, restarted on a static change above "
                f"{self.load_change_threshold_kg:g} kg)")

    def to_json_dict(self) -> dict:
        """Its settings, in the JSON convention."""
        return {"name": self.name, "method": "recursive least squares with forgetting",
                "band_hz": list(self.band_hz), "memory_s": self.memory_s,
                "gate_window_s": self.gate_window_s,
                "excitation_threshold_m_per_s2": self.excitation_threshold_m_per_s2,
                "initial_covariance_kg2_s4_per_m2": self.initial_covariance_kg2_s4_per_m2,
                "initial_mass_kg": self.initial_mass_kg, "control_period_s": self.control_period_s,
                "min_mass_kg": self.min_mass_kg, "max_mass_kg": self.max_mass_kg,
                "load_change_threshold_kg": self.load_change_threshold_kg,
                "load_detector_window_s": self.load_detector_window_s,
                "restart_holdoff_s": self.restart_holdoff_s,
                "fallback_range_kg": [self.fallback_range.min_kg, self.fallback_range.max_kg]}


class RLSTracker:
    """The running state of `RLSMassEstimator` for nsim simulations: the band-pass of both
    channels (second-order sections, transposed direct form II), the gate's mean square, theta
    and P (nsim,) each. estimate_kg (nsim,) [kg]; updating (nsim,) bool: the last sample
    passed the gate. One simulation runs on Python floats (a single rollout's step costs a few
    microseconds instead of some tens in numpy), with the same operations in the same order,
    so it gives the vectorised path's numbers bit for bit."""

    def __init__(self, spec: RLSMassEstimator, *, nsim: int, period_s: float, ks: np.ndarray,
                 cs: np.ndarray, initial_mass_kg: np.ndarray) -> None:
        from scipy.signal import butter, sosfilt_zi  # here: ~0.75 s of CPU to import

        sos = butter(BAND_ORDER, spec.band_hz, btype="bandpass", fs=1.0 / period_s, output="sos")
        self._sos = [tuple(float(v) for v in row) for row in sos]
        # per section, the state (2,) of the steady state for a unit constant input
        self._zi = [tuple(float(v) for v in row) for row in sosfilt_zi(sos)]
        self._started = False
        self._scalar = nsim == 1
        self._ks, self._cs = np.array(ks, dtype=float), np.array(cs, dtype=float)
        self._lambda = spec.forgetting_factor(period_s)
        self._gate_alpha = min(1.0, period_s / spec.gate_window_s)
        self._threshold_ms = spec.excitation_threshold_m_per_s2 ** 2
        self._lo, self._hi = spec.min_mass_kg, spec.max_mass_kg
        self._P0 = float(spec.initial_covariance_kg2_s4_per_m2)
        self._det_alpha = min(1.0, period_s / spec.load_detector_window_s)
        self._det_threshold_n = GRAVITY_M_PER_S2 * spec.load_change_threshold_kg
        self._holdoff = max(1, math.ceil(spec.restart_holdoff_s / period_s - 1e-9))
        self.restarts = np.zeros(nsim, dtype=np.int64)
        theta = np.clip(np.array(initial_mass_kg, dtype=float), self._lo, self._hi)
        P0 = spec.initial_covariance_kg2_s4_per_m2
        if self._scalar:
            # [section][delay][channel] as floats; then theta, P, the gate's mean square
            self._zs = [[[0.0, 0.0], [0.0, 0.0]] for _ in self._sos]
            self._s = [float(theta[0]), float(P0), 0.0]
            self._k1, self._c1 = float(self._ks[0]), float(self._cs[0])
            # the detector: the static residual's average, its reference, the hold-off left
            self._d = [0.0, 0.0, self._holdoff]
        else:
            self._z = np.zeros((len(self._sos), 2, 2, nsim))  # section, delay, channel, sim
            self._theta, self._P = theta, np.full(nsim, float(P0))
            self._gate_ms = np.zeros(nsim)
            self._buffer = np.empty((2, nsim))
            self._det_mean = np.zeros(nsim)
            self._det_ref = np.zeros(nsim)
            self._det_wait = np.full(nsim, self._holdoff, dtype=np.int64)
        self._estimate = theta
        self._updating = np.zeros(nsim, dtype=bool)

    @property
    def estimate_kg(self) -> np.ndarray:
        """(nsim,) [kg]: the estimate after the last sample."""
        if self._scalar:
            return np.array([self._s[0]])
        return self._theta

    @property
    def updating(self) -> np.ndarray:
        """(nsim,) bool: whether the last sample passed the excitation gate."""
        return self._updating

    def update(self, deflection_m: np.ndarray, deflection_rate_m_per_s: np.ndarray,
               sprung_accel_m_per_s2: np.ndarray, actuator_force_n: np.ndarray) -> np.ndarray:
        """One sample (nsim,) of each measurement; returns the estimate after it (nsim,) [kg]."""
        if self._scalar:
            self._update_one(float(deflection_m[0]), float(deflection_rate_m_per_s[0]),
                             float(sprung_accel_m_per_s2[0]), float(actuator_force_n[0]))
            return self.estimate_kg
        v = self._buffer
        v[0] = -(self._ks * deflection_m + self._cs * deflection_rate_m_per_s) + actuator_force_n
        v[1] = sprung_accel_m_per_s2
        self._det_mean += self._det_alpha * (v[0] - self._theta * v[1] - self._det_mean)
        waiting = self._det_wait > 0
        self._det_wait[waiting] -= 1
        settled = waiting & (self._det_wait == 0)
        self._det_ref[settled] = self._det_mean[settled]
        restart = ~waiting & (np.abs(self._det_mean - self._det_ref) > self._det_threshold_n)
        if not self._started:
            self._started = True
            if v.any():  # steady state of the first sample; zero stays the zero state
                for s, (zi0, zi1) in enumerate(self._zi):
                    self._z[s, 0], self._z[s, 1] = zi0 * v, zi1 * v
        elif restart.any():  # the filters start again in the steady state of this sample
            self._det_wait[restart] = self._holdoff
            self._P = np.where(restart, self._P0, self._P)
            self.restarts += restart
            for s, (zi0, zi1) in enumerate(self._zi):
                self._z[s, 0][:, restart] = zi0 * v[:, restart]
                self._z[s, 1][:, restart] = zi1 * v[:, restart]
        for s, (b0, b1, b2, _a0, a1, a2) in enumerate(self._sos):
            z = self._z[s]
            out = b0 * v + z[0]
            z[0] = b1 * v - a1 * out + z[1]
            z[1] = b2 * v - a2 * out
            v = out
        y_f, phi = v
        self._gate_ms += self._gate_alpha * (phi * phi - self._gate_ms)
        on = self._gate_ms > self._threshold_ms
        self._updating = on
        if on.any():
            lam, P, theta = self._lambda, self._P, self._theta
            gain = P * phi / (lam + phi * P * phi)
            theta_new = np.minimum(np.maximum(theta + gain * (y_f - phi * theta), self._lo),
                                   self._hi)
            P_new = (P - gain * phi * P) / lam
            self._theta = np.where(on, theta_new, theta)
            self._P = np.where(on, P_new, P)
        return self._theta

    def _update_one(self, deflection: float, rate: float, accel: float, force: float) -> None:
        y = -(self._k1 * deflection + self._c1 * rate) + force
        phi = accel
        s, d = self._s, self._d
        d[0] += self._det_alpha * (y - s[0] * phi - d[0])
        restart = False
        if d[2] > 0:
            d[2] -= 1
            if d[2] == 0:
                d[1] = d[0]
        elif abs(d[0] - d[1]) > self._det_threshold_n:
            restart, d[2] = True, self._holdoff
            s[1] = self._P0
            self.restarts[0] += 1
        if not self._started or restart:
            self._started = True
            if y or phi:  # steady state of the first sample; zero stays the zero state
                for (zi0, zi1), z in zip(self._zi, self._zs, strict=True):
                    z[0][0], z[0][1], z[1][0], z[1][1] = zi0 * y, zi0 * phi, zi1 * y, zi1 * phi
        for (b0, b1, b2, _a0, a1, a2), z in zip(self._sos, self._zs, strict=True):
            z0, z1 = z
            out_y, out_p = b0 * y + z0[0], b0 * phi + z0[1]
            z0[0], z0[1] = b1 * y - a1 * out_y + z1[0], b1 * phi - a1 * out_p + z1[1]
            z1[0], z1[1] = b2 * y - a2 * out_y, b2 * phi - a2 * out_p
            y, phi = out_y, out_p
        s[2] += self._gate_alpha * (phi * phi - s[2])
        on = s[2] > self._threshold_ms
        self._updating = np.array([on])
        if on:
            lam, theta, P = self._lambda, s[0], s[1]
            gain = P * phi / (lam + phi * P * phi)
            s[0] = min(max(theta + gain * (y - phi * theta), self._lo), self._hi)
            s[1] = (P - gain * phi * P) / lam


def design_midpoint_kg(mass_range: MassRange) -> float:
    """The middle of a design range [kg] (the paper's 256-384 kg: its nominal 320 kg)."""
    return 0.5 * (mass_range.min_kg + mass_range.max_kg)


@dataclass(frozen=True)
class KnownMass:
    """Not an estimator: the true sprung mass, as the load events make it, handed to the loop
    in an estimator's place, so that K(alpha) is re-scheduled at the instant the mass changes
    (clipped to the design range, as an estimate is). The reference that estimation is
    measured against. Built by `of` for one run's grid; initial_mass_kg is the true mass at the
    start and changes ((time [s], mass from then on [kg]), ...) its steps on the grid. It
    serves simulations that all start at that one mass."""

    initial_mass_kg: float
    changes: tuple[tuple[float, float], ...] = ()
    control_period_s: float | None = None
    fallback_range: MassRange = PAPER_MASS_RANGE
    name: str = "known-mass"

    @classmethod
    def of(cls, load_events, initial_mass_kg: float, *, n_steps: int, timestep_s: float,
           fallback_range: MassRange = PAPER_MASS_RANGE) -> KnownMass:
        """The true mass of a run of n_steps steps of timestep_s [s] starting at
        initial_mass_kg [kg] with `load_events` (validate.sim.load)."""
        from validate.sim.load import mass_schedule

        schedule = mass_schedule(tuple(load_events), initial_mass_kg, n_steps=n_steps,
                                 timestep_s=timestep_s)
        changes = tuple((int(k) * timestep_s, float(m))
                        for k, m in zip(schedule.steps, schedule.masses_kg, strict=True))
        return cls(float(initial_mass_kg), changes, fallback_range=fallback_range)

    def start(self, *, nsim: int, period_s: float, suspension_stiffness_n_per_m: np.ndarray,
              suspension_damping_n_s_per_m: np.ndarray, initial_mass_kg: np.ndarray
              ) -> KnownMassTracker:
        """A tracker that replays the true mass for nsim simulations updated every period_s."""
        return KnownMassTracker(self, nsim=nsim, period_s=period_s)

    def describe(self) -> str:
        """One line for tables."""
        return "the true sprung mass, known (K(alpha) switched at each load change)"

    def to_json_dict(self) -> dict:
        """Its settings, in the JSON convention."""
        return {"name": self.name, "method": "the true mass, known",
                "initial_mass_kg": self.initial_mass_kg,
                "changes": [{"time_s": t, "mass_kg": m} for t, m in self.changes]}


class KnownMassTracker:
    """`KnownMass` running: update i (1, 2, ...) happens before the command of step
    i * period, so it reports the true mass of that step (after a load event due there)."""

    def __init__(self, spec: KnownMass, *, nsim: int, period_s: float) -> None:
        self._spec, self._period_s, self._updates = spec, period_s, 0
        self._next = 0  # the first change not yet reached (changes are in time order)
        self._estimate = np.full(nsim, spec.initial_mass_kg)
        self._updating = np.zeros(nsim, dtype=bool)

    @property
    def estimate_kg(self) -> np.ndarray:
        """(nsim,) [kg]: the true mass at the last update."""
        return self._estimate

    @property
    def updating(self) -> np.ndarray:
        """(nsim,) bool: always False (nothing is estimated)."""
        return self._updating

    def update(self, deflection_m: np.ndarray, deflection_rate_m_per_s: np.ndarray,
               sprung_accel_m_per_s2: np.ndarray, actuator_force_n: np.ndarray) -> np.ndarray:
        """The measurements are ignored; returns the true mass at this update's step (nsim,)."""
        self._updates += 1
        now_s = self._updates * self._period_s
        # changes sit on the grid; a millionth of the period absorbs the rounding of i * T
        tolerance_s = 1e-6 * self._period_s
        changes, reached = self._spec.changes, self._next
        while reached < len(changes) and changes[reached][0] <= now_s + tolerance_s:
            reached += 1
        if reached != self._next:
            self._next = reached
            self._estimate = np.full(self._estimate.shape, changes[reached - 1][1])
        return self._estimate


def named_estimator(name: str, design_range: MassRange) -> MassEstimator:
    """The estimator called `name` with its defaults, its fallback range (the passive
    suspension's first estimate) the vehicle's design range; ScenarioError for another name."""
    if name != "rls":
        raise ScenarioError(f"mass estimator must be one of {', '.join(ESTIMATOR_NAMES)}, got "
                            f"{name!r}")
    return RLSMassEstimator(fallback_range=design_range)
