"""The closed loop of the delayed quarter-car (eq. (14)), written once per model and batched:
the linear twin vectorised over simulations, MuJoCo on a `mujoco.batch.Batch` (one MjData
for a batch of one). The single rollouts (validate.sim.rollout) are batches of one.

Both models run the same sampled-data loop on the grid t_k = k dt:
  - at t_k the road joint is written (z_r[k], w[k]; w = 0 at the last sample) and the state
    x_k of eq. (2) is read as deviations from static equilibrium;
  - the controllers command u_k (`ControlLaw`, e.g. u_k = F x_k with F = K(alpha(m_s)) C);
  - the command passes a control history buffer in numpy and acts d = tau/dt steps later,
    u_applied_k = u_{k-d} (zero before t = 0, phi = 0 in eq. (11)), held over the step;
  - MuJoCo: one step; its first forward pass evaluates the model's sensors at t_k and RK4's
    later stages skip them, so the sensors give the sprung acceleration and actuator force at
    t_k (qacc after the step is a later stage's) without a forward pass of their own (20 %
    of the cost of a step, measured); a forward pass at the last sample;
  - linear: the exact ZOH update x_{k+1} = Ad x_k + B1d w_k + B2d u_{k-d} of eq. (3), so the
    two models differ only by MuJoCo's RK4 error (~1e-9 m at dt = 1e-4 s).
Why our own delay line and not MuJoCo's native actuator delay: under RK4 the native buffer
is read at the stage times, so a sixth of each new sample arrives one step early (measured).

Beyond the paper (`extensions`, a `validate.sim.loop.LoopExtensions`, one for all simulations
or one each differing only in the delay profile; off by default): its delay profile replaces
u_{k-d} by the command the profile's buffer serves at k, its mass estimator re-schedules the
controllers on an online estimate, its load events (each changing its own car's mass by the
same amount) change the sprung mass during the run; the step order is validate.sim.loop's,
and the trajectories then carry a `BatchLoopRecord`. A constant profile gives the paper's
loop bit for bit (the delay line is always an applied-index table). For load events every
MuJoCo simulation runs on its own copy of its model, edited at the event (`set_sprung_mass`)
and set again.

Divergence (MuJoCo warning counters, finiteness, the `DIVERGED_DEFLECTION_M` bound, every
`DIVERGENCE_CHECK_EVERY_STEPS` steps and at the end) is per simulation: a diverged one is
reported in `BatchTrajectories.divergences` (a `Divergence`: which simulation, at which check,
on which model, why, as mujoco.batch.SimulationError tells it) and the others carry on (so
does the diverged one: a warning MuJoCo gives later is added to its message at the end, in
MuJoCo's words; the batch's native threads report to the same recording handler,
mjcf.mujoco_log). With `stop_on_divergence` the loop ends at the check that finds every
simulation diverged (what a single rollout, which raises, wants).

The pieces every loop shares, the whole car's too (validate.sim.whole_car, its corners as
the simulations): `as_law` (the law and its size), `DelayLine` (the control history buffer
and the applied commands) and `Watch` (the divergence checks, MuJoCo's warnings, the
`Divergence` of each simulation); a check or a delay line added there reaches both cars.

tests/reference_loop.py is an independent per-step loop; tests/test_sim_reference.py checks
these loops against it. Memory: about 10 float64 series per simulation and sample, so callers
chunk (`DEFAULT_CHUNK_SIMS`).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError
from scipy.linalg import expm

from designer.model import Plant, plant
from designer.parameters import (
    GRAVITY_M_PER_S2,
    N_STATES,
    SPRUNG_VELOCITY,
    SUSPENSION_DEFLECTION,
    TYRE_DEFLECTION,
    UNSPRUNG_VELOCITY,
    QuarterCar,
)
from mjcf import mujoco_log
from mjcf.quarter_car import QuarterCarModel
from validate.errors import DivergedError
from validate.sim.controllers import ControlLaw
from validate.sim.delay import constant_index
from validate.sim.load import equilibrium_jump, equilibrium_qpos_m
from validate.sim.loop import (
    PAPER_LOOP,
    BatchLoopRecord,
    LoopExtensions,
    LoopTrajectory,
    OnlineScheduling,
    applied_indices,
    per_simulation,
    schedules,
)
from validate.sim.roads import SampledRoad
from validate.sim.trajectory import Trajectory

# A suspension or tyre deflection of 1 m (12 z_max) is far outside any quarter-car: the
# loop has gone unstable, whatever the numbers still look like.
DIVERGED_DEFLECTION_M = 1.0
DIVERGENCE_CHECK_EVERY_STEPS = 2000
# The sprung body of the MJCF quarter-car (mjcf/quarter_car.xml), whose mass a load event edits.
SPRUNG_BODY = "chassis"
# The road timestep and a model's may differ only by float rounding.
TIMESTEP_MATCH_S = 1e-15
# Simulations per chunk, a power of two: 2^8 simulations x 6001 samples x 10 series x 8 B =
# 123 MB; the batch's per-step Python overhead (~30 us) is then ~3 % of 2^8 x 4 us of physics.
DEFAULT_CHUNK_SIMS = 2 ** 8
# A batch's threads meet at every step, at a CPU cost that does not shrink with the batch: on
# the loaded 2-core machine 2 simulations cost 112 us of CPU a step on 2 threads, 21 us on one,
# 8 cost 171 against 101, and 18 cost 1.3 times the CPU in the same wall time (no core was
# free to run the second thread). So a thread is given this many simulations of its own, and
# a second thread only a core the load leaves idle: the report's 18-simulation bump keeps its
# 2 threads on an idle machine, a busy one (CI's test workers) runs every batch on one. Any
# thread count gives the same bits.
MIN_SIMS_PER_THREAD = 8


@dataclass(frozen=True)
class BatchTrajectories:
    """nsim rollouts on one time grid t_k = k dt, k = 0..n_steps.

    state (nsim, n+1, 4), sprung_accel_m_per_s2 / actuator_force_n / commanded_force_n /
    road_m (nsim, n+1), as in `Trajectory`; divergences[i] is None or the `Divergence` of
    simulation i (its numbers then mean nothing); loop: the extended loop's record, or None.
    """

    model: str
    time_s: np.ndarray
    state: np.ndarray
    sprung_accel_m_per_s2: np.ndarray
    actuator_force_n: np.ndarray
    commanded_force_n: np.ndarray
    road_m: np.ndarray
    divergences: tuple[Divergence | None, ...]
    loop: BatchLoopRecord | None = field(default=None)

    @property
    def nsim(self) -> int:
        return self.state.shape[0]

    @property
    def diverged(self) -> tuple[str | None, ...]:
        """Per simulation, the message of its divergence (as printed and written), or None."""
        return tuple(None if d is None else d.message for d in self.divergences)

    @property
    def failed(self) -> tuple[int, ...]:
        """The simulations that diverged (mujoco.batch.SimulationError's `ids`)."""
        return tuple(i for i, d in enumerate(self.divergences) if d is not None)

    def trajectory(self, sim: int, *, controller: str = "controller") -> Trajectory:
        """Simulation `sim` as the `Trajectory` a single rollout returns (a LoopTrajectory when
        the batch ran the extended loop)."""
        series = (self.model, controller, self.time_s, self.state[sim],
                  self.sprung_accel_m_per_s2[sim], self.actuator_force_n[sim],
                  self.commanded_force_n[sim], self.road_m[sim])
        if self.loop is not None:
            return LoopTrajectory(*series, self.loop.record(sim))
        return Trajectory(*series)


def zoh_discretise(p: Plant, timestep_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH of x' = A x + B1 w + B2 u: returns Ad (4,4), B1d (4,), B2d (4,)."""
    n = N_STATES
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = p.A
    M[:n, n] = p.B1[:, 0]
    M[:n, n + 1] = p.B2[:, 0]
    E = expm(M * timestep_s)
    return E[:n, :n], E[:n, n], E[:n, n + 1]


def set_sprung_mass(model: mujoco.MjModel, sprung_mass_kg: float,
                    scratch: mujoco.MjData | None = None) -> None:
    """Write the sprung body's mass [kg] into `model` and recompute the constants the dynamics
    use (mujoco.mj_setConst; scratch: an MjData of the model to compute in, made if None).
    Editing body_mass alone leaves MuJoCo's cached mass matrix as it was while gravity already
    uses the new mass. Positions, velocities and every MjData of the model are left alone."""
    model.body_mass[model.body(SPRUNG_BODY).id] = sprung_mass_kg
    mujoco.mj_setConst(model, mujoco.MjData(model) if scratch is None else scratch)


def as_law(control: np.ndarray | ControlLaw, nsim: int) -> ControlLaw:
    """A control law for `nsim` simulations: the law given, or static gains F (nsim, 4)."""
    law = control if isinstance(control, ControlLaw) else ControlLaw.static(control)
    if law.nsim != nsim:
        raise ValueError(f"the control law steps {law.nsim} simulations, the rollout {nsim}")
    law.reset()
    return law


def _as_arrays(control: np.ndarray | ControlLaw, roads: Sequence[SampledRoad],
               delay_steps: int | Sequence[int] | np.ndarray
               ) -> tuple[ControlLaw, np.ndarray, np.ndarray, np.ndarray, float]:
    nsim = len(roads)
    law = as_law(control, nsim)
    dt = roads[0].timestep_s
    n = roads[0].velocity_m_per_s.size
    for r in roads:
        if r.velocity_m_per_s.size != n or abs(r.timestep_s - dt) > TIMESTEP_MATCH_S:
            raise ValueError("all roads of a batch must share one time grid")
    d = np.broadcast_to(np.asarray(delay_steps, dtype=int), (nsim,)).copy()
    if np.any(d < 0):
        raise ValueError(f"delay steps must be >= 0, got {d.min()}")
    z = np.stack([r.displacement_m for r in roads])
    w = np.concatenate([np.stack([r.velocity_m_per_s for r in roads]), np.zeros((nsim, 1))],
                       axis=1)  # w = 0 at the last sample
    return law, d, z, w, dt


@dataclass
class _Extensions:
    """What the loop extensions make of one batch: the delay line as applied indices (index
    (nsim, n+1): the step whose command acts at k, -1 none; `DelayLine` serves them), the true
    mass (nsim, n+1), step -> [(simulation, new mass)] of the load events, the online estimator."""

    each: tuple[LoopExtensions, ...]
    index: np.ndarray
    mass: np.ndarray
    events: dict[int, list[tuple[int, float]]]
    online: OnlineScheduling | None

    @classmethod
    def make(cls, cars: Sequence[QuarterCar], law: ControlLaw, d: np.ndarray, n: int,
             dt: float, extensions: LoopExtensions | Sequence[LoopExtensions]) -> _Extensions:
        each = per_simulation(extensions, d.shape[0])
        common = each[0] if each else PAPER_LOOP
        index = applied_indices([e.delay_profile for e in each], d, n_steps=n, timestep_s=dt)
        scheds = schedules(cars, common.load_events, n_steps=n, timestep_s=dt)
        events: dict[int, list[tuple[int, float]]] = {}
        for i, sch in enumerate(scheds):
            for k, m in zip(sch.steps.tolist(), sch.masses_kg.tolist(), strict=True):
                events.setdefault(k, []).append((i, m))
        online = (OnlineScheduling(common.mass_estimator, law, cars, n_steps=n, timestep_s=dt)
                  if common.mass_estimator is not None else None)
        return cls(each, index, np.stack([sch.per_step(n) for sch in scheds]), events, online)

    def record(self, dt: float) -> BatchLoopRecord | None:
        """The extended loop's record, None for the paper's loop."""
        if all(e.is_paper_loop for e in self.each):
            return None
        on, common = self.online, self.each[0]
        return BatchLoopRecord(
            dt, self.index, self.mass, None if on is None else on.estimate_kg,
            None if on is None else on.scheduling_mass_kg, None if on is None else on.updating,
            tuple(e.delay_profile for e in self.each),
            None if common.mass_estimator is None else common.mass_estimator.name,
            common.load_events)


class DelayLine:
    """The control history buffer and the delay line of nsim simulations (module doc), built
    from the applied index of every step (nsim, n+1): the step whose command acts at k, -1
    before any has arrived. `commanded` (n+1, nsim) is where the loop writes each step's
    commands; `applied(k)` (nsim,) the commands acting at k, to be copied at once. The buffer's
    row 0 is the zero force (index -1), row k+1 the commands of step k, so the line is one
    gather per step, one row when every simulation applies the same step (a constant delay)."""

    def __init__(self, applied_index: np.ndarray) -> None:
        nsim, n1 = applied_index.shape
        self._buffer = np.zeros((n1 + 1, nsim))
        self.commanded = self._buffer[1:]
        row = applied_index[0]
        if (applied_index == row).all():  # a row of the buffer: a view, no gather
            self._row = (row + 1).tolist()
            self.applied = self._shared
        else:  # per step, the flat positions in the buffer of each simulation's command
            self._flat = (np.ascontiguousarray(applied_index.T) + 1) * nsim + np.arange(nsim)
            self._buffer_flat = self._buffer.reshape(-1)
            self.applied = self._each

    @classmethod
    def constant(cls, delay_steps: int, nsim: int, n_steps: int) -> DelayLine:
        """The paper's line: every simulation applies the command of `delay_steps` ago."""
        return cls(np.broadcast_to(constant_index(delay_steps, n_steps), (nsim, n_steps + 1)))

    def _shared(self, k: int) -> np.ndarray:
        return self._buffer[self._row[k]]

    def _each(self, k: int) -> np.ndarray:
        return self._buffer_flat.take(self._flat[k])  # a third of the 2-D gather's time


def _runs(mass: np.ndarray) -> list[tuple[int, int, float]]:
    """(start, stop, mass) of each run of one mass in the per-step true mass (n+1,)."""
    cuts = [0, *(np.flatnonzero(np.diff(mass)) + 1).tolist(), mass.size]
    return [(a, b, float(mass[a])) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def deflection_failures(state_k: np.ndarray) -> np.ndarray:
    """(nsim,) bool: state not finite or a deflection beyond the bound. state_k (nsim, ..., 4)
    (any number of samples and corners per simulation)."""
    flat = state_k.reshape(state_k.shape[0], -1, N_STATES)
    finite = np.isfinite(flat).all(axis=(1, 2))
    # A non-finite row has a nan maximum, which compares False: `finite` reports it.
    with np.errstate(invalid="ignore"):
        runaway = np.maximum(np.abs(flat[..., SUSPENSION_DEFLECTION]).max(axis=1),
                             np.abs(flat[..., TYRE_DEFLECTION]).max(axis=1)) > DIVERGED_DEFLECTION_M
    return ~finite | runaway


def deflection_message(model: str, time_s: float) -> str:
    """Why a simulation of `model` counts as diverged at time_s [s] by its deflections."""
    return (f"{model} rollout diverged by t = {time_s:.3f} s "
            f"(deflection beyond {DIVERGED_DEFLECTION_M} m or not finite)")


def warning_message(warned: str, time_s: float) -> str:
    """Why a MuJoCo simulation counts as diverged at time_s [s]: MuJoCo's words `warned`."""
    return (f"mujoco rollout diverged by t = {time_s:.3f} s ({warned}; MuJoCo resets the "
            f"state on these)")


def named(message: str, controller: str) -> str:
    """A batch's divergence message as a single rollout of `controller` words it."""
    return message.replace(" rollout diverged", f" rollout of {controller!r} diverged", 1)


@dataclass(frozen=True)
class Divergence:
    """Why one simulation of a batch diverged, as mujoco.batch.SimulationError tells it for a
    batch (which simulations, when, on which model, why): simulation `sim` on `model`
    ("linear" | "mujoco"), found at the check of step `step` (t = time_s [s]); cause
    "deflection" (a deflection beyond DIVERGED_DEFLECTION_M or a state not finite), "warning"
    (MuJoCo warned: `detail` in its words) or "error" (MuJoCo raised: `detail` its message, on
    one line); `later`: a warning MuJoCo gave after a divergence it did not report itself."""

    model: str
    sim: int
    step: int
    time_s: float
    cause: str
    detail: str = ""
    later: str = ""

    @property
    def message(self) -> str:
        """The one-line reason, as printed and written to JSON."""
        if self.cause == "deflection":
            text = deflection_message(self.model, self.time_s)
        elif self.cause == "warning":
            text = warning_message(self.detail, self.time_s)
        else:
            text = f"{self.model} rollout diverged by t = {self.time_s:.3f} s ({self.detail})"
        return f"{text}; then {self.later}" if self.later else text

    def named(self, controller: str) -> str:
        """The message as a single rollout of `controller` words it."""
        return named(self.message, controller)


class Watch:
    """The divergence checks of one loop of nsim simulations on `model` (module doc): `found`
    holds each simulation's first Divergence. `batch` (MuJoCo: a Batch or OneData) has its
    warnings read at every check; `stop`: a check that finds every simulation diverged tells
    the loop to end (stop_on_divergence)."""

    def __init__(self, model: str, nsim: int, dt: float, *, batch: Batch | OneData | None = None,
                 stop: bool = False) -> None:
        self.model, self.dt, self.batch, self.stop = model, dt, batch, stop
        self.found: list[Divergence | None] = [None] * nsim

    def mark(self, failed, step: int, cause: str, detail: str = "") -> None:
        """Record the first divergence of each simulation in `failed` (indices or a bool mask)."""
        ids = np.flatnonzero(failed) if np.asarray(failed).dtype == bool else failed
        for i in ids:
            if self.found[int(i)] is None:
                self.found[int(i)] = Divergence(self.model, int(i), step, step * self.dt, cause,
                                                detail)

    def check(self, state: np.ndarray, step: int, *, final: bool = False) -> bool:
        """Mark the simulations MuJoCo warned about (in MuJoCo's words, mjcf.mujoco_log) or whose
        state (nsim, ..., 4) left the bounds; True when the loop is to end here. `final` (the end
        of the run): a simulation marked by the bounds that MuJoCo warned about later (it kept
        stepping) gets MuJoCo's words appended."""
        if self.batch is not None:
            table = self.batch.warning  # (nsim, nwarning, 2): mjWarningStat = (lastinfo, number)
            for i in np.flatnonzero(table[..., 1].sum(axis=1)):
                warned = mujoco_log.describe(table[i])
                if self.found[i] is None:
                    self.mark([i], step, "warning", warned)
                elif final and mujoco_log.WARNED not in self.found[i].message:
                    self.found[i] = replace(self.found[i], later=warned)
        self.mark(deflection_failures(state), step, "deflection")
        return self.stop and all(self.found)

    def call(self, method, step: int) -> None:
        """A batch call; simulations where MuJoCo raised keep their state and are marked."""
        try:
            method()
        except SimulationError as exc:
            reason = " ".join(str(exc).split())  # MuJoCo's message, on one line
            self.mark([int(i) for i in exc.ids], step, "error", reason)

    def raise_first(self, controller: str) -> None:
        """A single rollout's end: DivergedError with the first simulation's divergence."""
        for d in self.found:
            if d is not None:
                raise DivergedError(d.named(controller))


class _LinearPlants:
    """The ZOH discretisation per (car, sprung mass), computed once: (Ad^T, B1d, B2d, C1, D12)
    with C1, D12 the sprung acceleration's output row (designer.model.plant)."""

    def __init__(self, timestep_s: float) -> None:
        self.dt = timestep_s
        self._cache: dict[tuple[QuarterCar, float], tuple[np.ndarray, ...]] = {}

    def at(self, car: QuarterCar, mass_kg: float) -> tuple[np.ndarray, ...]:
        key = (car, mass_kg)
        if key not in self._cache:
            p = plant(car if mass_kg == car.sprung_mass_kg else car.with_sprung_mass(mass_kg))
            Ad, B1d, B2d = zoh_discretise(p, self.dt)
            self._cache[key] = (np.ascontiguousarray(Ad.T), B1d, B2d, p.C1[0], p.D12[0, 0])
        return self._cache[key]


def rollout_linear_batch(cars: Sequence[QuarterCar], control: np.ndarray | ControlLaw,
                         roads: Sequence[SampledRoad], *,
                         delay_steps: int | Sequence[int] | np.ndarray,
                         extensions: LoopExtensions | Sequence[LoopExtensions] = PAPER_LOOP,
                         stop_on_divergence: bool = False) -> BatchTrajectories:
    """The linear loop (module doc) for nsim = len(roads) simulations at once.

    cars (nsim,) the car of each simulation (equal cars share one discretisation);
    control: a ControlLaw of nsim simulations, or static gains F = K(alpha) C (nsim, 4);
    roads (nsim,) on one grid; delay_steps int or (nsim,). extensions: the loop's extensions
    (validate.sim.loop.LoopExtensions), one for all or one per simulation (module docstring).
    stop_on_divergence: end at the check that finds every simulation diverged.
    """
    law, d, z, w, dt = _as_arrays(control, roads, delay_steps)
    nsim, n = z.shape[0], z.shape[1] - 1
    if len(cars) != nsim:
        raise ValueError(f"need one car per simulation ({nsim}), got {len(cars)}")
    ext = _Extensions.make(cars, law, d, n, dt, extensions)
    plants = _LinearPlants(dt)
    AdT, B1d, B2d, C1, D12 = (np.empty((nsim, N_STATES, N_STATES)), np.empty((nsim, N_STATES)),
                              np.empty((nsim, N_STATES)), np.empty((nsim, N_STATES)), np.empty(nsim))
    for i, car in enumerate(cars):
        AdT[i], B1d[i], B2d[i], C1[i], D12[i] = plants.at(car, car.sprung_mass_kg)
    online, events, mass = ext.online, ext.events, ext.mass
    if online is not None:  # the deflection sensor keeps its zero: the sag of a load shows
        m0 = mass[:, 0].copy()
        ks = np.array([c.suspension_stiffness_n_per_m for c in cars])
    x = np.zeros((nsim, n + 1, N_STATES))
    line = DelayLine(ext.index)
    applied = np.zeros((nsim, n + 1))
    watch = Watch("linear", nsim, dt, stop=stop_on_divergence)
    for k in range(n + 1):
        if online is not None and k > 0:
            xp = x[:, k - 1]
            online.step(k, xp[:, SUSPENSION_DEFLECTION] - GRAVITY_M_PER_S2 * (mass[:, k - 1] - m0) / ks,
                        xp[:, SPRUNG_VELOCITY] - xp[:, UNSPRUNG_VELOCITY],
                        np.einsum("ij,ij->i", xp, C1) + D12 * applied[:, k - 1], applied[:, k - 1])
        for i, m_new in events.get(k, ()):
            x[i, k] += equilibrium_jump(cars[i], float(mass[i, k - 1]), m_new)
            AdT[i], B1d[i], B2d[i], C1[i], D12[i] = plants.at(cars[i], m_new)
        line.commanded[k] = law.command(k, k * dt, x[:, k])
        applied[:, k] = line.applied(k)
        if k == n:
            break
        x_next = x[:, k + 1]  # Ad x_k + B1d w_k + B2d u, summed in that order, in place
        np.einsum("ij,ijl->il", x[:, k], AdT, out=x_next)
        x_next += B1d * w[:, k, None]
        x_next += B2d * applied[:, k, None]
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0 and watch.check(x[:, k + 1], k):
            break
    watch.check(x, n)
    if not events:
        accel = np.einsum("ikj,ij->ik", x, C1) + D12[:, None] * applied
    else:  # each run of one mass through its own output row
        C1_k = np.empty((nsim, n + 1, N_STATES))
        D12_k = np.empty((nsim, n + 1))
        for i, car in enumerate(cars):
            for a, b, m in _runs(mass[i]):
                _, _, _, C1_k[i, a:b], D12_k[i, a:b] = plants.at(car, m)
        accel = np.einsum("ikj,ikj->ik", x, C1_k) + D12_k * applied
    return BatchTrajectories("linear", np.arange(n + 1) * dt, x, accel, applied,
                             line.commanded.T, z, tuple(watch.found), ext.record(dt))


class OneData:
    """One simulation on an MjData, with the part of `Batch`'s interface the loop uses, fields
    bound as (1, ...) views: a batch of one steps in place, without a Batch's per-call copies
    of state and outputs (half of a single rollout's time, measured)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)

    def bind(self, name: str) -> np.ndarray:
        return getattr(self.data, name)[None]

    def set_models(self, models: Sequence[mujoco.MjModel]) -> None:
        self.model = models[0]

    def step(self) -> None:
        mujoco.mj_step(self.model, self.data)

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    @property
    def warning(self) -> np.ndarray:
        """(1, nwarning, 2) (lastinfo, number) per warning type, as `Batch.warning`."""
        return np.array([[(w.lastinfo, w.number) for w in self.data.warning]])


def rollout_mujoco_batch(models: Sequence[QuarterCarModel], control: np.ndarray | ControlLaw,
                         roads: Sequence[SampledRoad], *,
                         delay_steps: int | Sequence[int] | np.ndarray,
                         nthread: int = 0,
                         extensions: LoopExtensions | Sequence[LoopExtensions] = PAPER_LOOP,
                         stop_on_divergence: bool = False) -> BatchTrajectories:
    """The MuJoCo loop (module doc) for nsim = len(roads) simulations on a `mujoco.batch.Batch`
    (nsim 1: on one MjData).

    models (nsim,) the compiled model of each simulation (one per mass, shared by reference);
    all must come from `build_model` with the same time step as the roads. nthread 0: as many
    as the batch keeps busy (`batch_threads`).
    extensions, stop_on_divergence: as for `rollout_linear_batch` (load events edit copies of
    the models, never the models given).
    """
    law, d, z, w, dt = _as_arrays(control, roads, delay_steps)
    nsim, n = z.shape[0], z.shape[1] - 1
    if len(models) != nsim:
        raise ValueError(f"need one model per simulation ({nsim}), got {len(models)}")
    for qc in models:
        if abs(qc.model.opt.timestep - dt) > TIMESTEP_MATCH_S:
            raise ValueError(f"roads sampled at {dt} s but a model steps {qc.model.opt.timestep} s")
    cars = [qc.car for qc in models]
    ext = _Extensions.make(cars, law, d, n, dt, extensions)
    online, events = ext.online, ext.events
    qc0 = models[0]
    qs, qu, qr, vr = qc0.sprung_qpos, qc0.unsprung_qpos, qc0.road_qpos, qc0.road_dof
    eq = np.stack([qc.equilibrium_qpos_m for qc in models])
    eq_s, eq_u = eq[:, 0].copy(), eq[:, 1].copy()
    sensor_zero = eq_s - eq_u

    fast: dict[int, mujoco.MjModel] = {}  # one copy per distinct model (one per mass)
    for qc in models:
        if id(qc.model) not in fast:
            fast[id(qc.model)] = _without_idle_stages(qc.model)
    batch = (OneData(fast[id(qc0.model)]) if nsim == 1
             else Batch(fast[id(qc0.model)], nsim, nthread=batch_threads(nsim, nthread)))
    own: list[mujoco.MjModel] = []
    if events:  # each simulation on its own copy, edited at its events
        own = [copy.copy(fast[id(qc.model)]) for qc in models]
        batch.set_models(own)
        scratch = mujoco.MjData(own[0])
    elif len(fast) > 1:
        batch.set_models([fast[id(qc.model)] for qc in models])
    if nsim > 1:
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    sensordata = batch.bind("sensordata")
    qpos[:, qs], qpos[:, qu] = eq_s, eq_u

    vs, vu = qc0.sprung_dof, qc0.unsprung_dof  # x3, x4 of eq. (2)
    force_sensor = qc0.actuator_force_sensor
    x = np.zeros((nsim, n + 1, N_STATES))
    line = DelayLine(ext.index)
    # Every sensor at every t_k, step-major: a step's row is one contiguous copy (a row of
    # (nsim, n+1, nsensordata) strides across the whole record, ~0.07 us a sim-step).
    sensors = np.zeros((n + 1, nsim, sensordata.shape[1]))
    sensor = np.zeros((nsim, n + 1)) if online is not None else None
    watch = Watch("mujoco", nsim, dt, batch=batch, stop=stop_on_divergence)
    for k in range(n + 1):
        if k in events:
            for i, m_new in events[k]:
                set_sprung_mass(own[i], m_new, scratch)
                eq_s[i], eq_u[i] = equilibrium_qpos_m(cars[i], m_new)
            batch.set_models(own)  # the batch reads its models again once they are edited
        xk = x[:, k]
        # The road at t_k, then x_k (nsim, 4) of eq. (2).
        qpos[:, qr] = z[:, k]
        qvel[:, vr] = w[:, k]
        dz_u = qpos[:, qu] - eq_u
        xk[:, SUSPENSION_DEFLECTION] = (qpos[:, qs] - eq_s) - dz_u
        xk[:, TYRE_DEFLECTION] = dz_u - z[:, k]
        xk[:, SPRUNG_VELOCITY] = qvel[:, vs]  # two copies: a third of one fancy-index gather
        xk[:, UNSPRUNG_VELOCITY] = qvel[:, vu]
        if online is not None:
            sensor[:, k] = (qpos[:, qs] - qpos[:, qu]) - sensor_zero
            if k > 0:
                xp = x[:, k - 1]
                online.step(k, sensor[:, k - 1], xp[:, SPRUNG_VELOCITY] - xp[:, UNSPRUNG_VELOCITY],
                            qc0.sprung_accel_from_sensor(sensors[k - 1]),
                            sensors[k - 1, :, force_sensor])
        line.commanded[k] = law.command(k, k * dt, xk)
        ctrl[:, 0] = line.applied(k)
        # One step (a forward pass at the last sample) and the sensors at t_k.
        watch.call(batch.forward if k == n else batch.step, k)
        sensors[k] = sensordata
        if k == n:
            break
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0 and watch.check(x[:, k], k):
            break
    watch.check(x, n, final=True)
    return BatchTrajectories("mujoco", np.arange(n + 1) * dt, x,
                             np.ascontiguousarray(qc0.sprung_accel_from_sensor(sensors).T),
                             np.ascontiguousarray(sensors[..., force_sensor].T),
                             line.commanded.T, z, tuple(watch.found), ext.record(dt))


def batch_threads(nsim: int, nthread: int = 0) -> int:
    """The threads a MuJoCo batch of nsim simulations steps on: `nthread`, or for 0 one per
    MIN_SIMS_PER_THREAD simulations, at least one, at most one per idle CPU (the CPUs less
    the last minute's load average, this process counted as idle)."""
    if nthread:
        return nthread
    cpus = os.cpu_count() or 1
    try:
        idle = cpus - int(os.getloadavg()[0]) + 1
    except (AttributeError, OSError):  # no load average here (Windows): every CPU
        idle = cpus
    return max(1, min(cpus, idle, nsim // MIN_SIMS_PER_THREAD))


def _without_idle_stages(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy with collision and constraint stages switched off when the model can have
    neither (no geom collides, no equality, no joint or tendon limit): they compute nothing
    here, and skipping them saves ~15 % of a step (benchmarks/mujoco_step_cost.py). A model
    with bump stops or any other constraint is returned as it is."""
    can_collide = bool(np.any(model.geom_contype) or np.any(model.geom_conaffinity))
    constrained = bool(model.neq or np.any(model.jnt_limited) or np.any(model.tendon_limited))
    if can_collide or constrained:
        return model
    fast = copy.copy(model)
    fast.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT
                                 | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return fast


