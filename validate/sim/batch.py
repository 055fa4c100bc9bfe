"""Many closed-loop rollouts at once: MuJoCo through `mujoco.batch.Batch`, the linear model
vectorised over simulations.

The loop is the one of `validate.sim.rollout` (read its docstring), step for step:
  - at t_k the road joint is written (z_r[k], w[k]; w = 0 at the last sample), the state x_k
    of eq. (2) is read as deviations from static equilibrium, u_k = F x_k is commanded and
    the actuator receives u_{k-d} (zero before t = 0) from a control history buffer in numpy;
  - MuJoCo: one step; its first forward pass evaluates the model's sensors at t_k and RK4's
    later stages skip them, so the sensors give the sprung acceleration and actuator force at
    t_k (qacc after the step is a later stage's) without a forward pass of their own (20 %
    of the cost of a step, measured);
  - linear: the exact ZOH update x_{k+1} = Ad x_k + B1d w_k + B2d u_{k-d}.
Divergence checks are those of the single rollouts (MuJoCo warning counters, finiteness, the
`DIVERGED_DEFLECTION_M` bound, every `DIVERGENCE_CHECK_EVERY_STEPS` steps and at the end),
but per simulation: a diverged simulation is reported in `BatchTrajectories.diverged` with
the message the single rollout would raise, and the others carry on (so does the diverged
one: a warning MuJoCo gives later is appended to its message at the end, in MuJoCo's words;
the batch's native threads report to the same recording handler, mjcf.mujoco_log).

`tests/test_random_validation.py` checks batch == `rollout_mujoco` / `rollout_linear` to 1e-9.
Each simulation has its own model (a QuarterCarModel per sprung mass, shared where equal),
gain, road and delay. Memory: 8 float64 series per simulation and sample, so callers chunk
(`DEFAULT_CHUNK_SIMS`).

Beyond the paper (keyword arguments, off by default, and then the loop above runs unchanged):
`delay_profile` (one for all, or one or None per simulation), `mass_estimator` and
`load_events` (the same events for every simulation, each changing its own car's mass by the
same amount) run the extended loop of validate.sim.loop, step for step as the single rollouts
do; `BatchTrajectories.loop` then holds a `BatchLoopRecord`. For load events every simulation
runs on its own copy of its model (`Batch.set_models`), edited at the event and set again.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

from designer.model import plant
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
from validate.sim.controllers import ControlLaw
from validate.sim.delay import DelayProfile
from validate.sim.estimation import MassEstimator
from validate.sim.load import LoadEvent, equilibrium_jump, equilibrium_qpos_m
from validate.sim.loop import (
    BatchLoopRecord,
    LoopTrajectory,
    OnlineScheduling,
    applied_indices,
    is_extended,
    schedules,
)
from validate.sim.roads import SampledRoad
from validate.sim.rollout import (
    DIVERGED_DEFLECTION_M,
    DIVERGENCE_CHECK_EVERY_STEPS,
    as_law,
    set_sprung_mass,
    zoh_discretise,
)
from validate.sim.trajectory import Trajectory

# 256 simulations x 6001 samples x 8 series x 8 B = 98 MB per chunk; the batch's per-step
# Python overhead (~30 us) is then ~3 % of the 256 x 4 us of physics.
DEFAULT_CHUNK_SIMS = 256


@dataclass(frozen=True)
class BatchTrajectories:
    """nsim rollouts on one time grid t_k = k dt, k = 0..n_steps.

    state (nsim, n+1, 4), sprung_accel_m_per_s2 / actuator_force_n / commanded_force_n /
    road_m (nsim, n+1), as in `Trajectory`; diverged[i] is None or the reason simulation i
    diverged (its numbers then mean nothing); loop: the extended loop's record, or None.
    """

    model: str
    time_s: np.ndarray
    state: np.ndarray
    sprung_accel_m_per_s2: np.ndarray
    actuator_force_n: np.ndarray
    commanded_force_n: np.ndarray
    road_m: np.ndarray
    diverged: tuple[str | None, ...]
    loop: BatchLoopRecord | None = field(default=None)

    @property
    def nsim(self) -> int:
        return self.state.shape[0]

    def trajectory(self, sim: int, *, controller: str = "controller") -> Trajectory:
        """Simulation `sim` as the `Trajectory` a single rollout returns (a LoopTrajectory when
        the batch ran the extended loop)."""
        if self.loop is not None:
            return LoopTrajectory(self.model, controller, self.time_s, self.state[sim],
                                  self.sprung_accel_m_per_s2[sim], self.actuator_force_n[sim],
                                  self.commanded_force_n[sim], self.road_m[sim],
                                  self.loop.record(sim))
        return Trajectory(self.model, controller, self.time_s, self.state[sim],
                          self.sprung_accel_m_per_s2[sim], self.actuator_force_n[sim],
                          self.commanded_force_n[sim], self.road_m[sim])


def _as_arrays(control: np.ndarray | ControlLaw, roads: Sequence[SampledRoad],
               delay_steps: int | Sequence[int] | np.ndarray
               ) -> tuple[ControlLaw, np.ndarray, np.ndarray, np.ndarray, float]:
    nsim = len(roads)
    F = as_law(control, nsim)
    dt = roads[0].timestep_s
    n = roads[0].velocity_m_per_s.size
    for r in roads:
        if r.velocity_m_per_s.size != n or abs(r.timestep_s - dt) > 1e-15:
            raise ValueError("all roads of a batch must share one time grid")
    d = np.broadcast_to(np.asarray(delay_steps, dtype=int), (nsim,)).copy()
    if np.any(d < 0):
        raise ValueError(f"delay steps must be >= 0, got {d.min()}")
    z = np.stack([r.displacement_m for r in roads])
    w = np.concatenate([np.stack([r.velocity_m_per_s for r in roads]), np.zeros((nsim, 1))],
                       axis=1)  # w = 0 at the last sample, as in the single rollouts
    return F, d, z, w, dt


def _delayed(commanded: np.ndarray, k: int, d: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """u_{k-d} per simulation, zero before t = 0. commanded (nsim, n+1)."""
    idx = k - d
    return np.where(idx >= 0, commanded[rows, np.maximum(idx, 0)], 0.0)


def _deflection_failures(state_k: np.ndarray) -> np.ndarray:
    """(nsim,) bool: state not finite or a deflection beyond the bound. state_k (nsim, ..., 4)."""
    flat = state_k.reshape(state_k.shape[0], -1, N_STATES)
    finite = np.isfinite(flat).all(axis=(1, 2))
    # A non-finite row has a nan maximum, which compares False: `finite` reports it.
    with np.errstate(invalid="ignore"):
        runaway = np.maximum(np.abs(flat[..., SUSPENSION_DEFLECTION]).max(axis=1),
                             np.abs(flat[..., TYRE_DEFLECTION]).max(axis=1)) > DIVERGED_DEFLECTION_M
    return ~finite | runaway


def _deflection_message(model: str, time_s: float) -> str:
    # The text of validate.sim.rollout._check_diverged, without the controller name (the caller
    # knows which simulation is which controller).
    return (f"{model} rollout diverged by t = {time_s:.3f} s "
            f"(deflection beyond {DIVERGED_DEFLECTION_M} m or not finite)")


def rollout_linear_batch(cars: Sequence[QuarterCar], control: np.ndarray | ControlLaw,
                         roads: Sequence[SampledRoad], *,
                         delay_steps: int | Sequence[int] | np.ndarray,
                         delay_profile: DelayProfile | Sequence[DelayProfile | None] | None = None,
                         mass_estimator: MassEstimator | None = None,
                         load_events: Sequence[LoadEvent] = ()) -> BatchTrajectories:
    """`rollout_linear` for nsim = len(roads) simulations at once.

    cars (nsim,) the car of each simulation (equal cars share one discretisation);
    control: a ControlLaw of nsim simulations, or static gains F = K(alpha) C (nsim, 4);
    roads (nsim,) on one grid; delay_steps int or (nsim,). delay_profile (one, or (nsim,) of
    profiles or None), mass_estimator, load_events: the extended loop (module docstring).
    """
    law, d, z, w, dt = _as_arrays(control, roads, delay_steps)
    nsim, n = z.shape[0], z.shape[1] - 1
    if len(cars) != nsim:
        raise ValueError(f"need one car per simulation ({nsim}), got {len(cars)}")
    if is_extended(delay_profile, mass_estimator, load_events):
        return _linear_loop(cars, law, d, z, w, dt, delay_profile, mass_estimator, load_events)
    cache: dict[QuarterCar, tuple[np.ndarray, ...]] = {}
    Ad, B1d, B2d, C1, D12 = (np.empty((nsim, N_STATES, N_STATES)), np.empty((nsim, N_STATES)),
                             np.empty((nsim, N_STATES)), np.empty((nsim, N_STATES)), np.empty(nsim))
    for i, car in enumerate(cars):
        if car not in cache:
            p = plant(car)
            cache[car] = (*zoh_discretise(p, dt), p.C1[0], p.D12[0, 0])
        Ad[i], B1d[i], B2d[i], C1[i], D12[i] = cache[car]
    AdT = np.ascontiguousarray(np.transpose(Ad, (0, 2, 1)))
    rows = np.arange(nsim)
    x = np.zeros((nsim, n + 1, N_STATES))
    commanded = np.zeros((nsim, n + 1))
    applied = np.zeros((nsim, n + 1))
    diverged: list[str | None] = [None] * nsim
    for k in range(n + 1):
        xk = x[:, k]
        commanded[:, k] = law.command(k, k * dt, xk)
        applied[:, k] = _delayed(commanded, k, d, rows)
        if k == n:
            break
        _linear_advance(x, k, AdT, B1d, B2d, w[:, k], applied[:, k], diverged, dt)
    _mark(diverged, _deflection_failures(x), _deflection_message("linear", n * dt))
    accel = np.einsum("ikj,ij->ik", x, C1) + D12[:, None] * applied
    return BatchTrajectories("linear", np.arange(n + 1) * dt, x, accel, applied, commanded, z,
                             tuple(diverged))


def _mark(diverged: list[str | None], failed: np.ndarray, message: str) -> None:
    for i in np.flatnonzero(failed):
        if diverged[i] is None:
            diverged[i] = message


def rollout_mujoco_batch(models: Sequence[QuarterCarModel], control: np.ndarray | ControlLaw,
                         roads: Sequence[SampledRoad], *,
                         delay_steps: int | Sequence[int] | np.ndarray,
                         nthread: int = 0,
                         delay_profile: DelayProfile | Sequence[DelayProfile | None] | None = None,
                         mass_estimator: MassEstimator | None = None,
                         load_events: Sequence[LoadEvent] = ()) -> BatchTrajectories:
    """`rollout_mujoco` for nsim = len(roads) simulations on a `mujoco.batch.Batch`.

    models (nsim,) the compiled model of each simulation (one per mass, shared by reference);
    all must come from `build_model` with the same time step as the roads. nthread 0: all CPUs.
    delay_profile, mass_estimator, load_events: as for `rollout_linear_batch` (load events edit
    copies of the models, never the models given).
    """
    law, d, z, w, dt = _as_arrays(control, roads, delay_steps)
    nsim, n = z.shape[0], z.shape[1] - 1
    if len(models) != nsim:
        raise ValueError(f"need one model per simulation ({nsim}), got {len(models)}")
    for qc in models:
        if abs(qc.model.opt.timestep - dt) > 1e-15:
            raise ValueError(f"roads sampled at {dt} s but a model steps {qc.model.opt.timestep} s")
    if is_extended(delay_profile, mass_estimator, load_events):
        return _mujoco_loop(models, law, d, z, w, dt, nthread, delay_profile, mass_estimator,
                            load_events)
    qc0 = models[0]
    qs, qu = qc0.sprung_qpos, qc0.unsprung_qpos
    eq = np.stack([qc.equilibrium_qpos_m for qc in models])
    eq_s, eq_u = eq[:, 0], eq[:, 1]

    fast = {id(qc.model): _without_idle_stages(qc.model) for qc in models}
    batch = Batch(fast[id(qc0.model)], nsim, nthread=nthread)
    if len(fast) > 1:
        batch.set_models([fast[id(qc.model)] for qc in models])
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    sensordata = batch.bind("sensordata")
    qpos[:, qs], qpos[:, qu] = eq_s, eq_u

    rows = np.arange(nsim)
    x = np.zeros((nsim, n + 1, N_STATES))
    accel = np.zeros((nsim, n + 1))
    commanded = np.zeros((nsim, n + 1))
    force = np.zeros((nsim, n + 1))
    diverged: list[str | None] = [None] * nsim
    for k in range(n + 1):
        xk = x[:, k]
        _road_and_state(qc0, qpos, qvel, z[:, k], w[:, k], eq_s, eq_u, xk)
        commanded[:, k] = law.command(k, k * dt, xk)
        ctrl[:, 0] = _delayed(commanded, k, d, rows)  # the control history buffer
        if not _advance(batch, qc0, sensordata, k, n, dt, diverged, x, accel, force):
            break
    _check_batch(batch, x, diverged, n * dt, final=True)
    return BatchTrajectories("mujoco", np.arange(n + 1) * dt, x, accel, force, commanded, z,
                             tuple(diverged))


def _road_and_state(qc: QuarterCarModel, qpos: np.ndarray, qvel: np.ndarray, z_k: np.ndarray,
                    w_k: np.ndarray, eq_s: np.ndarray, eq_u: np.ndarray, xk: np.ndarray) -> None:
    """Write the road at t_k into every simulation and read x_k (nsim, 4) of eq. (2)."""
    qpos[:, qc.road_qpos] = z_k
    qvel[:, qc.road_dof] = w_k
    dz_u = qpos[:, qc.unsprung_qpos] - eq_u
    xk[:, SUSPENSION_DEFLECTION] = (qpos[:, qc.sprung_qpos] - eq_s) - dz_u
    xk[:, TYRE_DEFLECTION] = dz_u - z_k
    xk[:, SPRUNG_VELOCITY] = qvel[:, qc.sprung_dof]
    xk[:, UNSPRUNG_VELOCITY] = qvel[:, qc.unsprung_dof]


def _advance(batch: Batch, qc: QuarterCarModel, sensordata: np.ndarray, k: int, n: int,
             dt: float, diverged: list[str | None], x: np.ndarray, accel: np.ndarray,
             force: np.ndarray) -> bool:
    """Step every simulation from t_k (a forward pass at the last sample) and record the
    sensors at t_k: a step's first forward pass evaluates them and RK4's later stages skip
    them. False after the last sample."""
    _call(batch.forward if k == n else batch.step, diverged, k * dt)
    accel[:, k] = qc.sprung_accel_from_sensor(sensordata)
    force[:, k] = sensordata[:, qc.actuator_force_sensor]
    if k == n:
        return False
    if k % DIVERGENCE_CHECK_EVERY_STEPS == 0:
        _check_batch(batch, x[:, k], diverged, k * dt)
    return True


def _linear_advance(x: np.ndarray, k: int, AdT: np.ndarray, B1d: np.ndarray, B2d: np.ndarray,
                    w_k: np.ndarray, applied_k: np.ndarray, diverged: list[str | None],
                    dt: float) -> None:
    """x_{k+1} = Ad x_k + B1d w_k + B2d u_{k-d} for every simulation (AdT: Ad transposed per
    simulation), and the periodic divergence check."""
    x[:, k + 1] = np.einsum("ij,ijl->il", x[:, k], AdT) + B1d * w_k[:, None] + B2d * applied_k[:, None]
    if k % DIVERGENCE_CHECK_EVERY_STEPS == 0:
        _mark(diverged, _deflection_failures(x[:, k + 1]), _deflection_message("linear", k * dt))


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


def _call(method, diverged: list[str | None], time_s: float) -> None:
    """A batch call; simulations where MuJoCo raised keep their state and are marked."""
    try:
        method()
    except SimulationError as exc:
        reason = " ".join(str(exc).split())  # MuJoCo's message, on one line
        for i in exc.ids:
            if diverged[int(i)] is None:
                diverged[int(i)] = f"mujoco rollout diverged by t = {time_s:.3f} s ({reason})"


def _check_batch(batch: Batch, state: np.ndarray, diverged: list[str | None],
                 time_s: float, *, final: bool = False) -> None:
    """Mark the simulations MuJoCo warned about (in MuJoCo's words, mjcf.mujoco_log) or whose
    state left the bounds. `final` (the end of the run): a simulation marked by the bounds
    that MuJoCo warned about later (it kept stepping) gets MuJoCo's words appended."""
    table = batch.warning  # (nsim, nwarning, 2): mjWarningStat = (lastinfo, number)
    for i in np.flatnonzero(table[..., 1].sum(axis=1)):
        warned = mujoco_log.describe(table[i])
        if diverged[i] is None:
            diverged[i] = (f"mujoco rollout diverged by t = {time_s:.3f} s ({warned}; MuJoCo "
                           f"resets the state on these)")
        elif final and mujoco_log.WARNED not in diverged[i]:
            diverged[i] += f"; then {warned}"
    _mark(diverged, _deflection_failures(state), _deflection_message("mujoco", time_s))


# -- the extended loop (validate.sim.loop) ------------------------------------------------------


def _event_table(scheds, n: int) -> dict[int, list[tuple[int, float]]]:
    """step -> [(simulation, new mass)] of every load event."""
    table: dict[int, list[tuple[int, float]]] = {}
    for i, sch in enumerate(scheds):
        for k, m in zip(sch.steps.tolist(), sch.masses_kg.tolist(), strict=True):
            table.setdefault(k, []).append((i, m))
    return table


def _loop_record(dt: float, index: np.ndarray, mass: np.ndarray, online: OnlineScheduling | None,
                 profiles, estimator: MassEstimator | None, load_events) -> BatchLoopRecord:
    return BatchLoopRecord(
        dt, index, mass,
        None if online is None else online.estimate_kg,
        None if online is None else online.scheduling_mass_kg,
        None if online is None else online.updating,
        tuple(profiles), None if estimator is None else estimator.name, tuple(load_events))


def _linear_loop(cars, law: ControlLaw, d: np.ndarray, z: np.ndarray, w: np.ndarray, dt: float,
                 delay_profile, mass_estimator, load_events) -> BatchTrajectories:
    nsim, n = z.shape[0], z.shape[1] - 1
    index, profiles = applied_indices(delay_profile, d, n_steps=n, timestep_s=dt)
    index_by_step = np.ascontiguousarray(index.T)
    scheds = schedules(cars, load_events, n_steps=n, timestep_s=dt)
    mass = np.stack([sch.per_step(n) for sch in scheds])
    events = _event_table(scheds, n)
    cache: dict[tuple[QuarterCar, float], tuple[np.ndarray, ...]] = {}

    def at(car: QuarterCar, m: float) -> tuple[np.ndarray, ...]:
        key = (car, m)
        if key not in cache:
            p = plant(car if m == car.sprung_mass_kg else car.with_sprung_mass(m))
            Ad_, B1d_, B2d_ = zoh_discretise(p, dt)
            cache[key] = (np.ascontiguousarray(Ad_.T), B1d_, B2d_, p.C1[0], p.D12[0, 0])
        return cache[key]

    AdT, B1d, B2d, C1, D12 = (np.empty((nsim, N_STATES, N_STATES)), np.empty((nsim, N_STATES)),
                              np.empty((nsim, N_STATES)), np.empty((nsim, N_STATES)), np.empty(nsim))
    for i, car in enumerate(cars):
        AdT[i], B1d[i], B2d[i], C1[i], D12[i] = at(car, car.sprung_mass_kg)
    online = (OnlineScheduling(mass_estimator, law, cars, n_steps=n, timestep_s=dt)
              if mass_estimator is not None else None)
    m0 = mass[:, 0].copy()
    ks = np.array([c.suspension_stiffness_n_per_m for c in cars])
    rows = np.arange(nsim)
    x = np.zeros((nsim, n + 1, N_STATES))
    commanded = np.zeros((nsim, n + 1))
    applied = np.zeros((nsim, n + 1))
    diverged: list[str | None] = [None] * nsim
    for k in range(n + 1):
        if online is not None and k > 0:
            xp = x[:, k - 1]
            online.step(k, xp[:, SUSPENSION_DEFLECTION] - GRAVITY_M_PER_S2 * (mass[:, k - 1] - m0) / ks,
                        xp[:, SPRUNG_VELOCITY] - xp[:, UNSPRUNG_VELOCITY],
                        np.einsum("ij,ij->i", xp, C1) + D12 * applied[:, k - 1], applied[:, k - 1])
        for i, m_new in events.get(k, ()):
            x[i, k] += equilibrium_jump(cars[i], float(mass[i, k - 1]), m_new)
            AdT[i], B1d[i], B2d[i], C1[i], D12[i] = at(cars[i], m_new)
        xk = x[:, k]
        commanded[:, k] = law.command(k, k * dt, xk)
        ik = index_by_step[k]
        applied[:, k] = np.where(ik >= 0, commanded[rows, np.maximum(ik, 0)], 0.0)
        if k == n:
            break
        _linear_advance(x, k, AdT, B1d, B2d, w[:, k], applied[:, k], diverged, dt)
    _mark(diverged, _deflection_failures(x), _deflection_message("linear", n * dt))
    if not events:
        accel = np.einsum("ikj,ij->ik", x, C1) + D12[:, None] * applied
    else:
        C1_k = np.empty((nsim, n + 1, N_STATES))
        D12_k = np.empty((nsim, n + 1))
        for i, car in enumerate(cars):
            for a, b, m in _runs(mass[i]):
                _, _, _, C1_k[i, a:b], D12_k[i, a:b] = at(car, m)
        accel = np.einsum("ikj,ikj->ik", x, C1_k) + D12_k * applied
    return BatchTrajectories("linear", np.arange(n + 1) * dt, x, accel, applied, commanded, z,
                             tuple(diverged),
                             _loop_record(dt, index, mass, online, profiles, mass_estimator,
                                          load_events))


def _runs(mass: np.ndarray) -> list[tuple[int, int, float]]:
    cuts = [0, *(np.flatnonzero(np.diff(mass)) + 1).tolist(), mass.size]
    return [(a, b, float(mass[a])) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def _mujoco_loop(models, law: ControlLaw, d: np.ndarray, z: np.ndarray, w: np.ndarray, dt: float,
                 nthread: int, delay_profile, mass_estimator, load_events) -> BatchTrajectories:
    nsim, n = z.shape[0], z.shape[1] - 1
    index, profiles = applied_indices(delay_profile, d, n_steps=n, timestep_s=dt)
    index_by_step = np.ascontiguousarray(index.T)
    cars = [qc.car for qc in models]
    scheds = schedules(cars, load_events, n_steps=n, timestep_s=dt)
    mass = np.stack([sch.per_step(n) for sch in scheds])
    events = _event_table(scheds, n)
    qc0 = models[0]
    qs, qu = qc0.sprung_qpos, qc0.unsprung_qpos
    eq = np.stack([qc.equilibrium_qpos_m for qc in models])
    eq_s, eq_u = eq[:, 0].copy(), eq[:, 1].copy()
    sensor_zero = eq_s - eq_u

    fast = {id(qc.model): _without_idle_stages(qc.model) for qc in models}
    batch = Batch(fast[id(qc0.model)], nsim, nthread=nthread)
    own: list[mujoco.MjModel] = []
    if events:  # each simulation on its own copy, edited at its events
        own = [copy.copy(fast[id(qc.model)]) for qc in models]
        batch.set_models(own)
        scratch = mujoco.MjData(own[0])
    elif len(fast) > 1:
        batch.set_models([fast[id(qc.model)] for qc in models])
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    sensordata = batch.bind("sensordata")
    qpos[:, qs], qpos[:, qu] = eq_s, eq_u
    online = (OnlineScheduling(mass_estimator, law, cars, n_steps=n, timestep_s=dt)
              if mass_estimator is not None else None)

    rows = np.arange(nsim)
    x = np.zeros((nsim, n + 1, N_STATES))
    accel = np.zeros((nsim, n + 1))
    commanded = np.zeros((nsim, n + 1))
    force = np.zeros((nsim, n + 1))
    sensor = np.zeros((nsim, n + 1))
    diverged: list[str | None] = [None] * nsim
    for k in range(n + 1):
        if k in events:
            for i, m_new in events[k]:
                set_sprung_mass(own[i], m_new, scratch)
                eq_s[i], eq_u[i] = equilibrium_qpos_m(cars[i], m_new)
            batch.set_models(own)  # the batch reads its models again once they are edited
        xk = x[:, k]
        _road_and_state(qc0, qpos, qvel, z[:, k], w[:, k], eq_s, eq_u, xk)
        sensor[:, k] = (qpos[:, qs] - qpos[:, qu]) - sensor_zero
        if online is not None and k > 0:
            xp = x[:, k - 1]
            online.step(k, sensor[:, k - 1], xp[:, SPRUNG_VELOCITY] - xp[:, UNSPRUNG_VELOCITY],
                        accel[:, k - 1], force[:, k - 1])
        commanded[:, k] = law.command(k, k * dt, xk)
        ik = index_by_step[k]
        ctrl[:, 0] = np.where(ik >= 0, commanded[rows, np.maximum(ik, 0)], 0.0)
        if not _advance(batch, qc0, sensordata, k, n, dt, diverged, x, accel, force):
            break
    _check_batch(batch, x, diverged, n * dt, final=True)
    return BatchTrajectories("mujoco", np.arange(n + 1) * dt, x, accel, force, commanded, z,
                             tuple(diverged),
                             _loop_record(dt, index, mass, online, profiles, mass_estimator,
                                          load_events))
