"""Frequency response on both models, as a four-post rig measures it: a sine in road velocity
w(t) = W sin(2 pi f t) (velocity input: road spectra are nearly flat in velocity), the steady-
state gain from w to each performance output per frequency, on MuJoCo and on the linear
model, beside the exact analysis of the delayed loop (designer.exact.frequency_response_matrix
of designer.controllers.delayed_loop), and the worst case replayed: a sine at the exact H-inf
peak frequency.

Outputs: z1 = sprung acceleration [(m/s^2)/(m/s)] (the paper's H-inf output) and the two
quantities of z2 (eq. (9)) in physical units, suspension deflection x1 and tyre deflection x2
[m/(m/s)] (z2 divides them by constants: the same relative accuracy).

Steady state, honestly:
  - the road is z_r(t) = W/omega (1 - cos omega t): zero height and velocity at t = 0, a car
    at rest on it; the loop starts from rest (zero history);
  - the transient decays as exp(sigma t), sigma the spectral abscissa of the delayed loop at
    the delay (designer.exact.spectral_abscissa): the first ln(1/_SETTLE_FRACTION)/|sigma|
    seconds, rounded up to whole periods, are discarded (transients below 1e-7 of their start);
  - the gain is the ratio of the output's and the input's Fourier coefficients at f over the
    next whole periods (at least _MEASURE_S of them): a period must be whole steps, so each
    frequency asked for is moved to the nearest f = 1/(N dt) (the frequencies reported are
    those run; at 30 Hz and dt = 1e-4 s, 30.03 Hz);
  - the simulated loop is sampled-data (x_k read, u held over a step), which departs from the
    continuous delayed loop by O(dt): measured 4.5 dt relative at 0.5 Hz (4.5e-4 at dt = 1e-4
    s). Each frequency therefore runs at dt and at dt/2, and the gain reported beside the exact
    one is the continuous-time limit by Richardson extrapolation, 2 G(dt/2) - G(dt) (measured:
    within 5e-5 of the exact gain on the linear model at dt = 1e-4 s); the gain at dt is kept
    as `raw`.

The whole car (half or full, `WholeCarFrfSweep`): a four-post rig under a load case of the
car. Every wheel's post moves with the same sine in road velocity, signed by the pattern
`post` (POSTS): heave (all in phase, the default), pitch (front against rear), roll (left
against right) and warp (the diagonals against each other), full car only for the last two.
Each corner's controller is scheduled on that corner's mass (designer.vehicles.WholeCar.
schedule) as in every whole-car run; both models run validate.sim.whole_car's loop, one
frequency per rollout, at dt and dt/2 as above. Outputs per corner: the strut-top vertical
acceleration z1 and the corner's x1 and x2, beside designer.whole_car_exact.
corner_frequency_response of the same loop (static corner gains: the whole car's exact
analysis is of those) and beside each corner's own quarter car (its mass, its wheel's input,
its schedule; designer.exact): on a car that decouples (paper-full-car) they are equal. The
transient is discarded from the spectral abscissa of the whole loop without the warp root
(designer.whole_car_exact.homogeneous: the warp height is the road's, no transient).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from designer.parameters import QuarterCar
from designer.vehicles import LoadCase, WholeCar
from validate.errors import ScenarioError
from validate.sim import budget
from validate.sim.controllers import ControlLaw, Controller
from validate.sim.roads import SampledRoad
from validate.sim.timegrid import delay_steps

_MODELS = ("mujoco", "linear")
OUTPUTS = ("sprung_accel_m_per_s2", "suspension_deflection_m", "tyre_deflection_m")
OUTPUT_UNITS = {"sprung_accel_m_per_s2": "(m/s^2)/(m/s)", "suspension_deflection_m": "m/(m/s)",
                "tyre_deflection_m": "m/(m/s)"}
# Default frequencies: log-spaced over the ride band of a four-post rig [Hz].
DEFAULT_LOW_HZ, DEFAULT_HIGH_HZ, DEFAULT_N_FREQUENCIES = 0.5, 30.0, 16
# Road-velocity amplitude [m/s]: small (3 mm of road at 0.5 Hz, 0.05 mm at 30 Hz), so the
# suspension stays far from every limit.
DEFAULT_AMPLITUDE_M_PER_S = 0.01
# Amplitudes accepted [m/s]: below 1e-6 the measured gain is round-off of the states' scale
# (and a figure's log axis overflows); above 1 m/s (0.3 m of road at 0.5 Hz) the suspension
# leaves every linear regime.
_AMPLITUDE_RANGE_M_PER_S = (1e-6, 1.0)
# Frequencies per sweep: a cap on the work one command line can ask for (each is 4 rollouts
# per controller of seconds of simulated time at 0.1 ms).
MAX_FREQUENCIES = 200
DEFAULT_TIMESTEP_S = 1e-4
# Discarded transient: until exp(sigma t) is below this fraction.
_SETTLE_FRACTION = 1e-7
# The steady-state window: whole periods, at least this long [s] (at least one period).
_MEASURE_S = 1.0
# The exact curve of the figure: this many log-spaced frequencies.
_DENSE_POINTS = 200


def default_frequencies_hz(n: int = DEFAULT_N_FREQUENCIES) -> tuple[float, ...]:
    """n log-spaced frequencies from DEFAULT_LOW_HZ to DEFAULT_HIGH_HZ [Hz]."""
    return tuple(float(f) for f in np.geomspace(DEFAULT_LOW_HZ, DEFAULT_HIGH_HZ, n))


def check_amplitude(name: str, amplitude_m_per_s: float) -> float:
    """The road-velocity amplitude [m/s] within _AMPLITUDE_RANGE_M_PER_S (ScenarioError naming
    `name` otherwise)."""
    lo, hi = _AMPLITUDE_RANGE_M_PER_S
    if not (math.isfinite(amplitude_m_per_s) and lo <= amplitude_m_per_s <= hi):
        raise ScenarioError(f"{name} must be in [{lo:g}, {hi:g}] m/s, got {amplitude_m_per_s!r}")
    return amplitude_m_per_s


def check_frequencies(name: str, frequencies_hz: Sequence[float]) -> tuple[float, ...]:
    """1 to MAX_FREQUENCIES distinct frequencies, finite and > 0 [Hz] (ScenarioError naming
    `name` otherwise)."""
    freqs = tuple(float(f) for f in frequencies_hz)
    if not freqs or not all(math.isfinite(f) and f > 0 for f in freqs):
        raise ScenarioError(f"{name} must be finite and > 0 Hz, got {list(freqs)[:8]}")
    if len(freqs) > MAX_FREQUENCIES:
        raise ScenarioError(f"{name}: {len(freqs)} frequencies, more than the cap of "
                            f"{MAX_FREQUENCIES} per sweep")
    if len(set(freqs)) != len(freqs):
        raise ScenarioError(f"{name}: a frequency is repeated in {list(freqs)}")
    return freqs


def _check_sweep(sweep) -> None:
    """What both sweeps check before any run (ScenarioError): the time step, the frequencies
    (stored as a tuple) below an eighth of the Nyquist rate, the amplitude, at least one
    controller, the delay in whole steps of dt and dt/2, and each controller's rollouts within
    the budget (its settle time from a stable loop)."""
    from mjcf.quarter_car import check_timestep

    check_timestep(sweep.timestep_s)
    freqs = check_frequencies("frequencies_hz", sweep.frequencies_hz)
    nyquist = 0.5 / sweep.timestep_s
    if max(freqs) * 8 > nyquist:
        raise ScenarioError(f"frequency {max(freqs):g} Hz is above an eighth of the Nyquist "
                            f"rate {nyquist:g} Hz of time steps of {sweep.timestep_s:g} s")
    object.__setattr__(sweep, "frequencies_hz", freqs)
    check_amplitude("amplitude_m_per_s", sweep.amplitude_m_per_s)
    if not sweep.controllers:
        raise ScenarioError("an FRF needs at least one controller")
    for dt in (sweep.timestep_s, sweep.timestep_s / 2):
        try:
            delay_steps(sweep.delay_s, dt)
        except ScenarioError:
            raise ScenarioError(f"delay {1e3 * sweep.delay_s:g} ms must be within the cap and "
                                f"whole steps of {sweep.timestep_s:g} s and of its half "
                                f"{dt:g} s") from None
    for c in sweep.controllers:
        settle = sweep.settle_s(c)
        budget.check_steps(f"the FRF of {c.name}", settle + 2 * max(_MEASURE_S, 1 / min(freqs)),
                           sweep.timestep_s / 2)


def _settle_from_abscissa(sigma: float, what: str, delay_s: float) -> float:
    """ln(1/_SETTLE_FRACTION)/|sigma| [s] for a loop of spectral abscissa sigma [1/s];
    ScenarioError naming `what` if the loop is not stable (no steady state)."""
    if not sigma < 0:
        raise ScenarioError(f"{what} is not stable at the delay {1e3 * delay_s:g} ms (spectral "
                            f"abscissa {sigma:.3g} 1/s): no steady state")
    return math.log(1.0 / _SETTLE_FRACTION) / -sigma


def _windows(period: int, dt: float, settle_s: float) -> tuple[int, int]:
    """(first step, steps) of the steady-state window of a period of `period` steps of dt:
    after settle_s rounded up to whole periods, whole periods of at least _MEASURE_S."""
    return (math.ceil(settle_s / (period * dt)) * period,
            max(1, math.ceil(_MEASURE_S / (period * dt))) * period)


def _gain(series: np.ndarray, fourier: np.ndarray, window: slice, w: complex) -> float:
    """|the Fourier coefficient of `series` over `window` / that of the input, w|."""
    return abs(np.sum(series[window] * fourier) / w)


def _period_steps(frequency_hz: float, timestep_s: float) -> int:
    """The whole number of steps of one period nearest 1/(f dt) (at least 4)."""
    return max(4, int(round(1.0 / (frequency_hz * timestep_s))))


@dataclass(frozen=True)
class FrfSweep:
    """What to run: the controllers (each with a continuous-time loop for the exact analysis;
    a Python or discrete controller gets no exact column), the car at sprung_mass_kg, the
    constant delay [s], the frequencies asked for [Hz], the road-velocity amplitude [m/s] and
    the time step [s] (and its half: module docstring)."""

    controllers: tuple[Controller, ...]
    car: QuarterCar
    sprung_mass_kg: float
    delay_s: float
    frequencies_hz: tuple[float, ...] = default_frequencies_hz()
    amplitude_m_per_s: float = DEFAULT_AMPLITUDE_M_PER_S
    timestep_s: float = DEFAULT_TIMESTEP_S

    def __post_init__(self) -> None:
        _check_sweep(self)

    def loop(self, controller: Controller):
        """The delayed loop (designer.controllers.DelayedLoop) at the mass, or None."""
        from designer.controllers import delayed_loop

        return delayed_loop(controller.spec, self.car.with_sprung_mass(self.sprung_mass_kg),
                            self.sprung_mass_kg)

    def settle_s(self, controller: Controller) -> float:
        """The transient discarded [s] before whole periods (module docstring): from the
        spectral abscissa of the loop at the delay; ScenarioError if it is not stable."""
        from designer.exact import spectral_abscissa

        loop = self.loop(controller)
        if loop is None:
            raise ScenarioError(f"controller {controller.name!r} has no continuous-time loop: "
                                f"its settling time cannot be bounded")
        return _settle_from_abscissa(spectral_abscissa(loop.A, loop.A_d, self.delay_s),
                                     f"{controller.name} at {self.sprung_mass_kg:g} kg",
                                     self.delay_s)

    def to_json_dict(self) -> dict:
        return {"controllers": [c.name for c in self.controllers],
                "sprung_mass_kg": self.sprung_mass_kg, "delay_s": self.delay_s,
                "frequencies_asked_hz": list(self.frequencies_hz),
                "amplitude_m_per_s": self.amplitude_m_per_s, "timestep_s": self.timestep_s,
                "settle_fraction": _SETTLE_FRACTION, "measure_s": _MEASURE_S,
                "outputs": {o: OUTPUT_UNITS[o] for o in OUTPUTS}}


def _exact_gains(loop, delay_s: float, frequencies_hz: Sequence[float]) -> dict[str, np.ndarray]:
    """|G(j omega)| of the delayed loop from w to each output of OUTPUTS (designer.exact)."""
    from designer.exact import frequency_response_matrix

    n = loop.A.shape[0]
    rows = np.zeros((3, n))
    rows[0], rows[1, 0], rows[2, 1] = loop.C[0], 1.0, 1.0
    rows_d = np.zeros((3, n))
    rows_d[0] = loop.C_d[0]
    D = np.zeros((3, 1))
    D[0] = np.asarray(loop.D).reshape(-1)[:1] if np.size(loop.D) else 0.0
    G = frequency_response_matrix(loop.A, loop.B, rows, loop.A_d, rows_d, delay_s,
                                  2 * np.pi * np.asarray(frequencies_hz), D=D)
    return {o: np.abs(G[:, i, 0]) for i, o in enumerate(OUTPUTS)}


@dataclass(frozen=True)
class Measured:
    """Per output (OUTPUTS) the gain at each frequency on one model, (k,) for the quarter car
    and (n_c, k) per corner for a whole car: `raw` at dt, `gain` the continuous-time limit
    2 G(dt/2) - G(dt) (module docstring)."""

    raw: dict[str, np.ndarray]
    gain: dict[str, np.ndarray]


def _sine_roads(frequencies_hz: Sequence[float], amplitude: float, timestep_s: float,
                starts: Sequence[int], windows: Sequence[int]) -> list[SampledRoad]:
    n = max(a + b for a, b in zip(starts, windows, strict=True))
    t = np.arange(n + 1) * timestep_s
    roads = []
    for f in frequencies_hz:
        omega = 2 * np.pi * f
        z = amplitude / omega * (1.0 - np.cos(omega * t))
        roads.append(SampledRoad(t, z, np.diff(z) / timestep_s, timestep_s))
    return roads


def _measure(controller: Controller, car: QuarterCar, *, sprung_mass_kg: float, delay_s: float,
             frequencies_hz: Sequence[float], amplitude_m_per_s: float, timestep_s: float,
             settle_s: float) -> tuple[tuple[float, ...], dict[str, Measured]]:
    """(the frequencies run [Hz], {model: Measured}): each frequency moved to whole steps per
    period at timestep_s, run at timestep_s and timestep_s / 2 on both models, every frequency
    of one step in one batch."""
    from mjcf.quarter_car import build_model
    from validate.sim.batch import rollout_linear_batch, rollout_mujoco_batch

    car = car.with_sprung_mass(sprung_mass_kg)
    periods = [_period_steps(f, timestep_s) for f in frequencies_hz]
    run_hz = tuple(1.0 / (p * timestep_s) for p in periods)
    raw: dict[float, dict[str, dict[str, np.ndarray]]] = {}
    for scale in (1, 2):
        dt = timestep_s / scale
        per = [p * scale for p in periods]
        starts, windows = zip(*(_windows(p, dt, settle_s) for p in per), strict=True)
        roads = _sine_roads(run_hz, amplitude_m_per_s, dt, starts, windows)
        nsim, d = len(roads), delay_steps(delay_s, dt)
        law = ControlLaw([controller] * nsim, [sprung_mass_kg] * nsim, timestep_s=dt)
        runs = {"linear": rollout_linear_batch([car] * nsim, law, roads, delay_steps=d),
                "mujoco": rollout_mujoco_batch([build_model(car, timestep_s=dt)] * nsim,
                                               ControlLaw([controller] * nsim,
                                                          [sprung_mass_kg] * nsim, timestep_s=dt),
                                               roads, delay_steps=d, nthread=1)}
        raw[scale] = {}
        for model, r in runs.items():
            if any(r.diverged):
                raise ScenarioError(f"the FRF of {controller.name} diverged on {model}: "
                                    f"{next(x for x in r.diverged if x)}")
            out = {o: np.empty(nsim) for o in OUTPUTS}
            for i, (f, a, b) in enumerate(zip(run_hz, starts, windows, strict=True)):
                window = slice(a, a + b)
                e = np.exp(-2j * np.pi * f * r.time_s[window])
                w = np.sum(roads[i].velocity_m_per_s[window] * e)
                series = {"sprung_accel_m_per_s2": r.sprung_accel_m_per_s2[i],
                          "suspension_deflection_m": r.state[i, :, 0],
                          "tyre_deflection_m": r.state[i, :, 1]}
                for o in OUTPUTS:
                    out[o][i] = _gain(series[o], e, window, w)
            raw[scale][model] = out
    measured = {m: Measured(raw[1][m], {o: 2 * raw[2][m][o] - raw[1][m][o] for o in OUTPUTS})
                for m in _MODELS}
    return run_hz, measured


@dataclass(frozen=True)
class ControllerFrf:
    """One controller: the frequencies run [Hz], the settle time [s], the measured gains per
    model and the exact ones (None without a continuous-time loop), and the exact curve on
    _DENSE_POINTS log-spaced frequencies (dense_hz) for the figure."""

    controller: str
    frequencies_hz: tuple[float, ...]
    settle_s: float
    measured: dict[str, Measured]
    exact: dict[str, np.ndarray] | None
    dense_hz: tuple[float, ...] = ()
    exact_dense: dict[str, np.ndarray] | None = None

    def worst_relative_difference(self, model: str, *, raw: bool = False) -> float | None:
        """max over outputs and frequencies of |measured / exact - 1| (None without exact)."""
        if self.exact is None:
            return None
        m = self.measured[model]
        g = m.raw if raw else m.gain
        return float(max(np.max(np.abs(g[o] / self.exact[o] - 1)) for o in OUTPUTS))

    def to_json_dict(self) -> dict:
        out = {"controller": self.controller, "frequencies_hz": list(self.frequencies_hz),
               "settle_s": self.settle_s,
               "measured": {m: {"gain": {o: v.tolist() for o, v in x.gain.items()},
                                "raw_at_timestep": {o: v.tolist() for o, v in x.raw.items()}}
                            for m, x in self.measured.items()},
               "exact": None if self.exact is None else {o: v.tolist()
                                                         for o, v in self.exact.items()}}
        out["worst_relative_difference"] = {
            m: {"gain": self.worst_relative_difference(m),
                "raw_at_timestep": self.worst_relative_difference(m, raw=True)} for m in _MODELS}
        return out


@dataclass(frozen=True)
class HinfReplay:
    """The exact H-inf norm of w -> z1 and its peak frequency, and the sine there replayed:
    the frequency run [Hz] (whole steps per period) and the measured gain per model
    (continuous-time limit), the exact gain at the frequency run."""

    controller: str
    hinf: float
    peak_hz: float
    run_hz: float
    exact_at_run: float
    measured: dict[str, float]

    def to_json_dict(self) -> dict:
        return dict(vars(self))


@dataclass(frozen=True)
class FrfResult:
    """What `run_frf` (or `run_whole_car_frf`) measured: the sweep, one ControllerFrf (or
    WholeCarControllerFrf) per controller and the H-inf replays (one per controller with a
    continuous-time loop and a finite peak; none on a whole car)."""

    sweep: FrfSweep | WholeCarFrfSweep
    controllers: tuple[ControllerFrf, ...]
    replays: tuple[HinfReplay, ...]

    def to_json_dict(self) -> dict:
        """The sweep, the controllers and the replays in the JSON convention."""
        return {"sweep": self.sweep.to_json_dict(),
                "controllers": [c.to_json_dict() for c in self.controllers],
                "hinf_replays": [r.to_json_dict() for r in self.replays]}


def _hinf_replay(sweep: FrfSweep, controller: Controller) -> HinfReplay | None:
    """The sine at the exact H-inf peak of w -> z1, replayed on both models; None without a
    continuous-time loop."""
    from designer.exact import hinf_norm

    loop = sweep.loop(controller)
    if loop is None:
        return None
    D = np.asarray(loop.D).reshape(1, 1) if np.size(loop.D) else None
    h = hinf_norm(loop.A, loop.B, loop.C, loop.A_d, loop.C_d, sweep.delay_s, D=D)
    if not (math.isfinite(h.norm) and math.isfinite(h.peak_rad_per_s)):
        return None  # unstable, or the peak is at omega -> inf: no sine to replay
    peak_hz = h.peak_rad_per_s / (2 * np.pi)
    run_hz, measured = _measure(controller, sweep.car, sprung_mass_kg=sweep.sprung_mass_kg,
                                delay_s=sweep.delay_s, frequencies_hz=(peak_hz,),
                                amplitude_m_per_s=sweep.amplitude_m_per_s,
                                timestep_s=sweep.timestep_s, settle_s=sweep.settle_s(controller))
    exact = _exact_gains(loop, sweep.delay_s, run_hz)["sprung_accel_m_per_s2"][0]
    return HinfReplay(controller.name, float(h.norm), float(peak_hz), run_hz[0], float(exact),
                      {m: float(x.gain["sprung_accel_m_per_s2"][0]) for m, x in measured.items()})


def run_frf(sweep: FrfSweep, *, replay: bool = True) -> FrfResult:
    """Every controller's FRF (module docstring) and, with `replay`, its H-inf peak replayed."""
    out, replays = [], []
    for c in sweep.controllers:
        settle = sweep.settle_s(c)
        run_hz, measured = _measure(c, sweep.car, sprung_mass_kg=sweep.sprung_mass_kg,
                                    delay_s=sweep.delay_s, frequencies_hz=sweep.frequencies_hz,
                                    amplitude_m_per_s=sweep.amplitude_m_per_s,
                                    timestep_s=sweep.timestep_s, settle_s=settle)
        loop = sweep.loop(c)
        exact = None if loop is None else _exact_gains(loop, sweep.delay_s, run_hz)
        dense = tuple(float(f) for f in np.geomspace(min(run_hz), max(run_hz), _DENSE_POINTS))
        out.append(ControllerFrf(c.name, run_hz, settle, measured, exact, dense,
                                 None if loop is None else _exact_gains(loop, sweep.delay_s, dense)))
        if replay:
            r = _hinf_replay(sweep, c)
            if r is not None:
                replays.append(r)
    return FrfResult(sweep, tuple(out), tuple(replays))


# -- the whole car ----------------------------------------------------------------------------

# Four-post patterns: each wheel's sign of the one road velocity, by the wheel's axle and side
# (a half car's wheels are on the left). Roll and warp need a full car.
POSTS = ("heave", "pitch", "roll", "warp")
_FULL_CAR_POSTS = ("roll", "warp")


def post_weights(corners: Sequence[str], post: str) -> np.ndarray:
    """Each wheel's sign (+1, -1) of the road velocity for `post` (POSTS): heave all in phase,
    pitch front against rear, roll left against right, warp front-left and rear-right against
    the other diagonal; ScenarioError for an unknown post or roll/warp on a half car."""
    from validate.sim.two_track import wheel_side

    if post not in POSTS:
        raise ScenarioError(f"post must be one of {', '.join(POSTS)}, got {post!r}")
    if post in _FULL_CAR_POSTS and len(corners) != 4:
        raise ScenarioError(f"post {post!r} needs a full car (left and right wheels), the car has "
                            f"{', '.join(corners)}")
    front = np.array([1.0 if c.startswith("front") else -1.0 for c in corners])
    left = np.array([1.0 if wheel_side(c) == "left" else -1.0 for c in corners])
    return {"heave": np.ones(len(corners)), "pitch": front, "roll": left,
            "warp": front * left}[post]


@dataclass(frozen=True)
class WholeCarFrfSweep:
    """What to run on a whole car (module docstring): the controllers (static corner gains),
    the car (designer.vehicles.WholeCar) carrying `load_case`, the four-post pattern `post`,
    the constant delay [s], the frequencies asked for [Hz], the road-velocity amplitude [m/s]
    of every post and the time step [s] (and its half)."""

    controllers: tuple[Controller, ...]
    car: WholeCar
    load_case: LoadCase
    delay_s: float
    post: str = "heave"
    frequencies_hz: tuple[float, ...] = default_frequencies_hz()
    amplitude_m_per_s: float = DEFAULT_AMPLITUDE_M_PER_S
    timestep_s: float = DEFAULT_TIMESTEP_S

    def __post_init__(self) -> None:
        from designer.gains import Gains

        post_weights(self.car.corners, self.post)
        for c in self.controllers:
            if not isinstance(c.spec, Gains):
                raise ScenarioError(f"controller {c.name!r}: a whole car's FRF takes static corner "
                                    f"gains (designer.whole_car_exact analyses those)")
        _check_sweep(self)

    @property
    def corners(self) -> tuple[str, ...]:
        return self.car.corners

    @property
    def weights(self) -> np.ndarray:
        return post_weights(self.car.corners, self.post)

    @property
    def schedule(self):
        """Each corner's CornerSchedule (designer.vehicles.WholeCar.schedule)."""
        return self.car.schedule(self.load_case)

    def vertex(self, controller: Controller):
        """The whole car's delayed loop (designer.whole_car_lmi.Vertex) as it is simulated."""
        from designer.whole_car_lmi import load_case_vertex

        return load_case_vertex(self.car, controller.spec, self.load_case)

    def quarter_loops(self, controller: Controller) -> list:
        """Each corner's quarter car loop: its static mass, scheduled as the corner is."""
        from designer.controllers import delayed_loop

        return [delayed_loop(controller.spec, self.car.corner_quarter_car(s.corner, self.load_case),
                             s.scheduled_mass_kg) for s in self.schedule]

    def settle_s(self, controller: Controller) -> float:
        """The transient discarded [s] (module docstring); ScenarioError if not stable."""
        from designer.exact import spectral_abscissa
        from designer.whole_car_exact import homogeneous

        A, A_d = homogeneous(self.vertex(controller))
        return _settle_from_abscissa(spectral_abscissa(A, A_d, self.delay_s),
                                     f"{controller.name} on {self.car.name} "
                                     f"({self.load_case.name})", self.delay_s)

    def to_json_dict(self) -> dict:
        return {"controllers": [c.name for c in self.controllers], "vehicle": self.car.name,
                "load_case": self.load_case.name, "post": self.post,
                "post_weights": dict(zip(self.corners, self.weights.tolist(), strict=True)),
                "schedule": [s.to_json_dict() for s in self.schedule],
                "delay_s": self.delay_s, "frequencies_asked_hz": list(self.frequencies_hz),
                "amplitude_m_per_s": self.amplitude_m_per_s, "timestep_s": self.timestep_s,
                "settle_fraction": _SETTLE_FRACTION, "measure_s": _MEASURE_S,
                "outputs": {o: OUTPUT_UNITS[o] for o in OUTPUTS}}


def whole_car_exact_gains(vertex, weights: np.ndarray, delay_s: float,
                          frequencies_hz: Sequence[float]) -> dict[str, np.ndarray]:
    """|G(j omega)| (n_c, k) from the post's road velocity to each corner's OUTPUTS
    (designer.whole_car_exact.corner_frequency_response)."""
    from designer.whole_car_exact import corner_frequency_response

    G = corner_frequency_response(vertex, delay_s, 2 * np.pi * np.asarray(frequencies_hz),
                                  weights)
    return {o: np.abs(G[:, :, i]).T for i, o in enumerate(OUTPUTS)}


def quarter_car_exact_gains(loops: Sequence, delay_s: float,
                            frequencies_hz: Sequence[float]) -> dict[str, np.ndarray]:
    """|G(j omega)| (n_c, k) of each corner's quarter car loop (`_exact_gains`): its own wheel
    driven by the road velocity (a post's sign does not change a gain)."""
    per = [_exact_gains(loop, delay_s, frequencies_hz) for loop in loops]
    return {o: np.array([g[o] for g in per]) for o in OUTPUTS}


def _measure_whole_car(sweep: WholeCarFrfSweep, controller: Controller, settle_s: float
                       ) -> tuple[tuple[float, ...], dict[str, Measured]]:
    """(the frequencies run [Hz], {model: Measured} of (n_c, k) gains): each frequency moved
    to whole steps per period, one rollout per frequency, model and step (dt, dt/2)."""
    from mjcf.whole_car import build_model
    from validate.errors import DivergedError
    from validate.sim.two_track import SampledTwoTrack
    from validate.sim.whole_car import corner_law, linear_model, rollout_linear, rollout_mujoco

    car, load_case, weights, schedule = sweep.car, sweep.load_case, sweep.weights, sweep.schedule
    n_c = len(sweep.corners)
    periods = [_period_steps(f, sweep.timestep_s) for f in sweep.frequencies_hz]
    run_hz = tuple(1.0 / (p * sweep.timestep_s) for p in periods)
    twin = linear_model(car.loaded(load_case))
    raw: dict[int, dict[str, dict[str, np.ndarray]]] = {}
    for scale in (1, 2):
        dt = sweep.timestep_s / scale
        d = delay_steps(sweep.delay_s, dt)
        models = {"linear": twin, "mujoco": build_model(car, load_case, timestep_s=dt)}
        law = corner_law(controller, schedule, timestep_s=dt)  # each rollout resets it
        raw[scale] = {m: {o: np.empty((n_c, len(run_hz))) for o in OUTPUTS} for m in _MODELS}
        for i, (f, p) in enumerate(zip(run_hz, periods, strict=True)):
            start, steps = _windows(p * scale, dt, settle_s)
            (road,) = _sine_roads((f,), sweep.amplitude_m_per_s, dt, [start], [steps])
            posts = SampledTwoTrack(sweep.corners, road.time_s,
                                    np.outer(weights, road.displacement_m),
                                    np.outer(weights, road.velocity_m_per_s),
                                    np.zeros((n_c, road.time_s.size)), dt,
                                    name=f"four-post {sweep.post} {f:g} Hz")
            window = slice(start, start + steps)
            e = np.exp(-2j * np.pi * f * road.time_s[window])
            w = np.sum(road.velocity_m_per_s[window] * e)
            for m in _MODELS:
                rollout = rollout_linear if m == "linear" else rollout_mujoco
                try:
                    t = rollout(models[m], law, posts, delay_steps=d, controller=controller.name)
                except DivergedError as exc:
                    raise ScenarioError(f"the FRF of {controller.name} diverged on {m} at "
                                        f"{f:g} Hz: {str(exc).splitlines()[0]}") from None
                series = {"sprung_accel_m_per_s2": t.corner_sprung_accel_m_per_s2,
                          "suspension_deflection_m": t.corner_state[:, :, 0],
                          "tyre_deflection_m": t.corner_state[:, :, 1]}
                for o in OUTPUTS:
                    for c in range(n_c):
                        raw[scale][m][o][c, i] = _gain(series[o][:, c], e, window, w)
    measured = {m: Measured(raw[1][m], {o: 2 * raw[2][m][o] - raw[1][m][o] for o in OUTPUTS})
                for m in _MODELS}
    return run_hz, measured


@dataclass(frozen=True)
class WholeCarControllerFrf(ControllerFrf):
    """One controller on a whole car: ControllerFrf's fields with (n_c, k) arrays per output
    (rows in `corners` order), and each corner's quarter car's exact gains (`quarter`, and on
    dense_hz `quarter_dense`)."""

    corners: tuple[str, ...] = ()
    quarter: dict[str, np.ndarray] | None = None
    quarter_dense: dict[str, np.ndarray] | None = None

    def whole_to_quarter(self, which: str = "exact") -> np.ndarray:
        """whole / quarter car gain per output, corner and frequency (3, n_c, k) of the exact
        analysis ("exact") or of a model's measured gain ("linear", "mujoco")."""
        whole = self.exact if which == "exact" else self.measured[which].gain
        return np.array([whole[o] / self.quarter[o] for o in OUTPUTS])

    def to_json_dict(self) -> dict:
        out = super().to_json_dict()
        ratio = self.whole_to_quarter()
        out.update({"corners": list(self.corners),
                    "quarter_car_exact": {o: v.tolist() for o, v in self.quarter.items()},
                    "whole_to_quarter_car_exact": {
                        "min": float(ratio.min()), "max": float(ratio.max()),
                        "worst_relative_difference": float(np.max(np.abs(ratio - 1)))}})
        return out


def run_whole_car_frf(sweep: WholeCarFrfSweep) -> FrfResult:
    """Every controller's FRF on the whole car (module docstring); no H-inf replay (the
    whole car's peak is in a direction of the four road inputs, not a post pattern)."""
    out = []
    for c in sweep.controllers:
        settle = sweep.settle_s(c)
        run_hz, measured = _measure_whole_car(sweep, c, settle)
        vertex, quarters = sweep.vertex(c), sweep.quarter_loops(c)
        dense = tuple(float(f) for f in np.geomspace(min(run_hz), max(run_hz), _DENSE_POINTS))
        out.append(WholeCarControllerFrf(
            c.name, run_hz, settle, measured,
            whole_car_exact_gains(vertex, sweep.weights, sweep.delay_s, run_hz), dense,
            whole_car_exact_gains(vertex, sweep.weights, sweep.delay_s, dense),
            corners=sweep.corners, quarter=quarter_car_exact_gains(quarters, sweep.delay_s, run_hz),
            quarter_dense=quarter_car_exact_gains(quarters, sweep.delay_s, dense)))
    return FrfResult(sweep, tuple(out), ())
