"""Closed-loop rollouts of the delayed quarter-car (eq. (14)) on both models.

Both models run the same sampled-data loop on the grid t_k = k dt:
  - the controller reads x_k (eq. (2)) and commands u_k = F x_k, with F = K(alpha(m_s)) C;
  - the command passes through a control history buffer and acts d = tau/dt steps later,
    u_applied_k = u_{k-d} (zero history before t = 0, phi = 0 in eq. (11));
  - u_applied and the road velocity w_k are held over the step (zero-order hold).
The linear rollout is the exact ZOH discretisation of eq. (3), so the two models differ
only by MuJoCo's RK4 integration error (~1e-9 m at dt = 1e-4 s).

Why our own delay line and not MuJoCo's native actuator delay: under RK4 the native buffer
is read at the stage times, so a sixth of each new sample arrives one step early (measured);
the Python buffer is exact under RK4.

Beyond the paper (keyword arguments, all off by default, and then the loop above runs
unchanged): `delay_profile` (validate.sim.delay) replaces u_{k-d} by the command the profile's
buffer serves at k, `mass_estimator` (validate.sim.estimation) re-schedules the controllers on
an online estimate, `load_events` (validate.sim.load) change the sprung mass during the run.
The extended loop is described in validate.sim.loop; it returns a `LoopTrajectory` (a
`Trajectory` with its `LoopRecord`). With a constant profile and nothing else it gives the
original loop's numbers bit for bit.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence

import mujoco
import numpy as np
from scipy.linalg import expm

from designer.model import Plant, plant
from designer.parameters import (
    N_STATES,
    SPRUNG_VELOCITY,
    SUSPENSION_DEFLECTION,
    TYRE_DEFLECTION,
    UNSPRUNG_VELOCITY,
    QuarterCar,
)
from mjcf import mujoco_log
from mjcf.quarter_car import QuarterCarModel
from validate.errors import DivergedError, ScenarioError
from validate.sim import budget
from validate.sim.controllers import ControlLaw
from validate.sim.delay import DelayProfile
from validate.sim.estimation import MassEstimator
from validate.sim.load import LoadEvent, equilibrium_jump, equilibrium_qpos_m
from validate.sim.loop import (
    LoopRecord,
    LoopTrajectory,
    OnlineScheduling,
    applied_indices,
    is_extended,
    schedules,
    sensor_offset_m,
)
from validate.sim.roads import SampledRoad
from validate.sim.trajectory import Trajectory

# A suspension or tyre deflection of 1 m (12 z_max) is far outside any quarter-car: the
# loop has gone unstable, whatever the numbers still look like.
DIVERGED_DEFLECTION_M = 1.0
DIVERGENCE_CHECK_EVERY_STEPS = 2000
# Delay in whole steps: tau/dt may differ from an integer only by float rounding.
WHOLE_STEP_TOLERANCE = 1e-9
# The sprung body of the MJCF quarter-car (mjcf/quarter_car.xml), whose mass a load event edits.
SPRUNG_BODY = "chassis"


def delay_steps(delay_s: float, timestep_s: float) -> int:
    """tau / dt as an int; raises ScenarioError when tau is not a whole number of steps."""
    if not (math.isfinite(delay_s) and delay_s >= 0):
        raise ScenarioError(f"delay must be finite and >= 0, got {delay_s!r} s")
    budget.check_delay("delay", delay_s)
    steps = round(delay_s / timestep_s)
    if abs(steps * timestep_s - delay_s) > WHOLE_STEP_TOLERANCE * max(delay_s, timestep_s):
        raise ScenarioError(f"delay {delay_s!r} s is not a whole number of time steps of "
                            f"{timestep_s!r} s")
    return steps


def set_sprung_mass(model: mujoco.MjModel, sprung_mass_kg: float,
                    scratch: mujoco.MjData | None = None) -> None:
    """Write the sprung body's mass [kg] into `model` and recompute the constants the dynamics
    use (mujoco.mj_setConst; scratch: an MjData of the model to compute in, made if None).
    Editing body_mass alone leaves MuJoCo's cached mass matrix as it was while gravity already
    uses the new mass. Positions, velocities and every MjData of the model are left alone."""
    model.body_mass[model.body(SPRUNG_BODY).id] = sprung_mass_kg
    mujoco.mj_setConst(model, mujoco.MjData(model) if scratch is None else scratch)


def _check_diverged(state: np.ndarray, *, model: str, controller: str, time_s: float) -> None:
    deflections = state[..., (SUSPENSION_DEFLECTION, TYRE_DEFLECTION)]
    if not np.all(np.isfinite(state)) or np.max(np.abs(deflections)) > DIVERGED_DEFLECTION_M:
        raise DivergedError(f"{model} rollout of {controller!r} diverged by t = {time_s:.3f} s "
                            f"(deflection beyond {DIVERGED_DEFLECTION_M} m or not finite)")


def zoh_discretise(p: Plant, timestep_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH of x' = A x + B1 w + B2 u: returns Ad (4,4), B1d (4,), B2d (4,)."""
    n = N_STATES
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = p.A
    M[:n, n] = p.B1[:, 0]
    M[:n, n + 1] = p.B2[:, 0]
    E = expm(M * timestep_s)
    return E[:n, :n], E[:n, n], E[:n, n + 1]


def as_law(control: np.ndarray | ControlLaw, nsim: int) -> ControlLaw:
    """A control law for `nsim` simulations: the law given, or static gains F (nsim, 4)."""
    law = control if isinstance(control, ControlLaw) else ControlLaw.static(control)
    if law.nsim != nsim:
        raise ValueError(f"the control law steps {law.nsim} simulations, the rollout {nsim}")
    law.reset()
    return law


def rollout_linear(car: QuarterCar, control: np.ndarray | ControlLaw, road: SampledRoad, *,
                   delay_steps: int, controller: str = "controller",
                   delay_profile: DelayProfile | None = None,
                   mass_estimator: MassEstimator | None = None,
                   load_events: Sequence[LoadEvent] = ()) -> Trajectory:
    """Exact discrete-time rollout of eq. (14) with the loop described in the module doc.

    control: a ControlLaw for one simulation (any controller), or a static state gain F (4,)
    with u = F x [N] (zeros for the passive suspension). delay_profile (replaces delay_steps
    when given), mass_estimator (needs a ControlLaw) and load_events: the extended loop of
    validate.sim.loop, returning a LoopTrajectory.
    """
    if is_extended(delay_profile, mass_estimator, load_events):
        return _rollout_linear_loop(car, as_law(control, 1), road, delay_steps=delay_steps,
                                    controller=controller, delay_profile=delay_profile,
                                    mass_estimator=mass_estimator, load_events=load_events)
    p = plant(car)
    Ad, B1d, B2d = zoh_discretise(p, road.timestep_s)
    law = as_law(control, 1)
    n_steps = road.velocity_m_per_s.size
    x = np.zeros((n_steps + 1, N_STATES))
    commanded = np.zeros(n_steps + 1)
    applied = np.zeros(n_steps + 1)
    t = road.time_s
    for k in range(n_steps + 1):
        commanded[k] = law.command(k, t[k], x[k:k + 1])[0]
        applied[k] = commanded[k - delay_steps] if k >= delay_steps else 0.0
        if k == n_steps:
            break
        x[k + 1] = Ad @ x[k] + B1d * road.velocity_m_per_s[k] + B2d * applied[k]
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0:
            _check_diverged(x[k + 1], model="linear", controller=controller, time_s=road.time_s[k])
    _check_diverged(x, model="linear", controller=controller, time_s=road.time_s[-1])
    accel = x @ p.C1[0] + p.D12[0, 0] * applied
    return Trajectory("linear", controller, road.time_s, x, accel, applied, commanded,
                      road.displacement_m)


def rollout_mujoco(qc: QuarterCarModel, control: np.ndarray | ControlLaw, road: SampledRoad, *,
                   delay_steps: int, controller: str = "controller",
                   delay_profile: DelayProfile | None = None,
                   mass_estimator: MassEstimator | None = None,
                   load_events: Sequence[LoadEvent] = ()) -> Trajectory:
    """Closed-loop MuJoCo rollout: reads the MuJoCo state each step, commands F x through
    the delay line, writes the road joint. Raises DivergedError on a MuJoCo warning (MuJoCo
    would otherwise reset the state silently), a non-finite state or a runaway deflection.
    delay_profile, mass_estimator, load_events: as for `rollout_linear` (load events edit a
    copy of qc.model, never qc.model itself)."""
    if is_extended(delay_profile, mass_estimator, load_events):
        return _rollout_mujoco_loop(qc, as_law(control, 1), road, delay_steps=delay_steps,
                                    controller=controller, delay_profile=delay_profile,
                                    mass_estimator=mass_estimator, load_events=load_events)
    model = qc.model
    if abs(model.opt.timestep - road.timestep_s) > 1e-15:
        raise ValueError(f"road sampled at {road.timestep_s} s but model steps {model.opt.timestep} s")
    data = mujoco.MjData(model)
    eq_s, eq_u = qc.equilibrium_qpos_m[0], qc.equilibrium_qpos_m[1]
    qs, qu, qr = qc.sprung_qpos, qc.unsprung_qpos, qc.road_qpos
    data.qpos[qs], data.qpos[qu] = eq_s, eq_u
    law = as_law(control, 1)
    n_steps = road.velocity_m_per_s.size
    vs, vu, vr = qc.sprung_dof, qc.unsprung_dof, qc.road_dof
    qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
    z_r, w = road.displacement_m, road.velocity_m_per_s

    x = np.zeros((n_steps + 1, N_STATES))
    accel = np.zeros(n_steps + 1)
    commanded = np.zeros(n_steps + 1)
    force = np.zeros(n_steps + 1)
    for k in range(n_steps + 1):
        qpos[qr] = z_r[k]
        qvel[vr] = w[k] if k < n_steps else 0.0
        xk = x[k]
        xk[SUSPENSION_DEFLECTION] = (qpos[qs] - eq_s) - (qpos[qu] - eq_u)
        xk[TYRE_DEFLECTION] = (qpos[qu] - eq_u) - z_r[k]
        xk[SPRUNG_VELOCITY] = qvel[vs]
        xk[UNSPRUNG_VELOCITY] = qvel[vu]
        commanded[k] = law.command(k, road.time_s[k], x[k:k + 1])[0]
        # The control history buffer: the actuator receives the command of d steps ago.
        ctrl[0] = commanded[k - delay_steps] if k >= delay_steps else 0.0
        if k == n_steps:
            mujoco.mj_forward(model, data)  # the sensors at the last t_k (no step follows)
        else:
            mujoco.mj_step(model, data)  # its first forward pass evaluates the sensors at t_k
        accel[k] = qc.sprung_accel_from_sensor(data.sensordata)
        force[k] = data.sensordata[qc.actuator_force_sensor]
        if k == n_steps:
            break
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0:
            _check_mujoco(data, x[k], controller=controller, time_s=road.time_s[k])
    _check_mujoco(data, x, controller=controller, time_s=road.time_s[-1])
    return Trajectory("mujoco", controller, road.time_s, x, accel, force, commanded, z_r.copy())


def _check_mujoco(data: mujoco.MjData, state: np.ndarray, *, controller: str, time_s: float) -> None:
    warned = mujoco_log.describe(data.warning)
    if warned:
        raise DivergedError(f"mujoco rollout of {controller!r} diverged by t = {time_s:.3f} s "
                            f"({warned}; MuJoCo resets the state on these)")
    _check_diverged(state, model="mujoco", controller=controller, time_s=time_s)


# -- the extended loop (validate.sim.loop) ------------------------------------------------------


def _segments(mass: np.ndarray) -> list[tuple[int, int, float]]:
    """(start, stop, mass) of each run of one mass in the per-step true mass (n+1,)."""
    cuts = [0, *(np.flatnonzero(np.diff(mass)) + 1).tolist(), mass.size]
    return [(a, b, float(mass[a])) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def _rollout_linear_loop(car: QuarterCar, law: ControlLaw, road: SampledRoad, *, delay_steps: int,
                         controller: str, delay_profile: DelayProfile | None,
                         mass_estimator: MassEstimator | None,
                         load_events: Sequence[LoadEvent]) -> LoopTrajectory:
    dt = road.timestep_s
    n_steps = road.velocity_m_per_s.size
    index, profiles = applied_indices(delay_profile, np.array([delay_steps]), n_steps=n_steps,
                                      timestep_s=dt)
    index = index[0]
    sched = schedules([car], load_events, n_steps=n_steps, timestep_s=dt)[0]
    mass = sched.per_step(n_steps)
    events = dict(zip(sched.steps.tolist(), sched.masses_kg.tolist(), strict=True))
    discretised: dict[float, tuple] = {}

    def at(m: float) -> tuple:
        if m not in discretised:
            p = plant(car if m == car.sprung_mass_kg else car.with_sprung_mass(m))
            discretised[m] = (*zoh_discretise(p, dt), p.C1[0], p.D12[0, 0])
        return discretised[m]

    Ad, B1d, B2d, C1, D12 = at(car.sprung_mass_kg)
    online = (OnlineScheduling(mass_estimator, law, [car], n_steps=n_steps, timestep_s=dt)
              if mass_estimator is not None else None)
    m0, m_now = car.sprung_mass_kg, car.sprung_mass_kg
    x = np.zeros((n_steps + 1, N_STATES))
    commanded = np.zeros(n_steps + 1)
    applied = np.zeros(n_steps + 1)
    t, w = road.time_s, road.velocity_m_per_s
    for k in range(n_steps + 1):
        if online is not None and k > 0:
            xp, mp = x[k - 1], float(mass[k - 1])
            _, _, _, C1p, D12p = at(mp)
            online.step(k, np.array([xp[SUSPENSION_DEFLECTION] + sensor_offset_m(car, mp, m0)]),
                        np.array([xp[SPRUNG_VELOCITY] - xp[UNSPRUNG_VELOCITY]]),
                        np.array([C1p @ xp + D12p * applied[k - 1]]), applied[k - 1:k])
        if k in events:
            x[k] += equilibrium_jump(car, m_now, events[k])
            m_now = events[k]
            Ad, B1d, B2d, C1, D12 = at(m_now)
        commanded[k] = law.command(k, t[k], x[k:k + 1])[0]
        j = index[k]
        applied[k] = commanded[j] if j >= 0 else 0.0
        if k == n_steps:
            break
        x[k + 1] = Ad @ x[k] + B1d * w[k] + B2d * applied[k]
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0:
            _check_diverged(x[k + 1], model="linear", controller=controller, time_s=t[k])
    _check_diverged(x, model="linear", controller=controller, time_s=t[-1])
    segments = _segments(mass)
    if len(segments) == 1:
        _, _, _, C1, D12 = at(car.sprung_mass_kg)
        accel = x @ C1 + D12 * applied
    else:
        accel = np.empty(n_steps + 1)
        for a, b, m in segments:
            _, _, _, C1, D12 = at(m)
            accel[a:b] = x[a:b] @ C1 + D12 * applied[a:b]
    record = _record(dt, index, mass, online, profiles[0], mass_estimator, load_events)
    return LoopTrajectory("linear", controller, road.time_s, x, accel, applied, commanded,
                          road.displacement_m, record)


def _record(dt: float, index: np.ndarray, mass: np.ndarray, online: OnlineScheduling | None,
            profile: DelayProfile | None, estimator: MassEstimator | None,
            load_events: Sequence[LoadEvent]) -> LoopRecord:
    return LoopRecord(
        dt, index, mass,
        estimate_kg=None if online is None else online.estimate_kg[0],
        scheduling_mass_kg=None if online is None else online.scheduling_mass_kg[0],
        estimator_updating=None if online is None else online.updating[0],
        delay_profile=profile, estimator_name=None if estimator is None else estimator.name,
        load_events=tuple(load_events))


def _rollout_mujoco_loop(qc: QuarterCarModel, law: ControlLaw, road: SampledRoad, *,
                         delay_steps: int, controller: str, delay_profile: DelayProfile | None,
                         mass_estimator: MassEstimator | None,
                         load_events: Sequence[LoadEvent]) -> LoopTrajectory:
    dt = road.timestep_s
    if abs(qc.model.opt.timestep - dt) > 1e-15:
        raise ValueError(f"road sampled at {dt} s but model steps {qc.model.opt.timestep} s")
    n_steps = road.velocity_m_per_s.size
    index, profiles = applied_indices(delay_profile, np.array([delay_steps]), n_steps=n_steps,
                                      timestep_s=dt)
    index = index[0]
    car = qc.car
    sched = schedules([car], load_events, n_steps=n_steps, timestep_s=dt)[0]
    mass = sched.per_step(n_steps)
    events = dict(zip(sched.steps.tolist(), sched.masses_kg.tolist(), strict=True))
    # A load event edits the model: a copy, so that qc.model stays the car it was built as.
    model = copy.copy(qc.model) if events else qc.model
    data = mujoco.MjData(model)
    scratch = mujoco.MjData(model) if events else None
    eq_s, eq_u = qc.equilibrium_qpos_m[0], qc.equilibrium_qpos_m[1]
    sensor_zero = eq_s - eq_u
    qs, qu, qr = qc.sprung_qpos, qc.unsprung_qpos, qc.road_qpos
    data.qpos[qs], data.qpos[qu] = eq_s, eq_u
    online = (OnlineScheduling(mass_estimator, law, [car], n_steps=n_steps, timestep_s=dt)
              if mass_estimator is not None else None)
    vs, vu, vr = qc.sprung_dof, qc.unsprung_dof, qc.road_dof
    qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
    z_r, w = road.displacement_m, road.velocity_m_per_s

    x = np.zeros((n_steps + 1, N_STATES))
    accel = np.zeros(n_steps + 1)
    commanded = np.zeros(n_steps + 1)
    force = np.zeros(n_steps + 1)
    sensor = np.zeros(n_steps + 1)
    for k in range(n_steps + 1):
        if k in events:
            set_sprung_mass(model, events[k], scratch)
            eq_s, eq_u = equilibrium_qpos_m(car, events[k])
        qpos[qr] = z_r[k]
        qvel[vr] = w[k] if k < n_steps else 0.0
        xk = x[k]
        xk[SUSPENSION_DEFLECTION] = (qpos[qs] - eq_s) - (qpos[qu] - eq_u)
        xk[TYRE_DEFLECTION] = (qpos[qu] - eq_u) - z_r[k]
        xk[SPRUNG_VELOCITY] = qvel[vs]
        xk[UNSPRUNG_VELOCITY] = qvel[vu]
        sensor[k] = (qpos[qs] - qpos[qu]) - sensor_zero
        if online is not None and k > 0:
            xp = x[k - 1]
            online.step(k, sensor[k - 1:k], np.array([xp[SPRUNG_VELOCITY] - xp[UNSPRUNG_VELOCITY]]),
                        accel[k - 1:k], force[k - 1:k])
        commanded[k] = law.command(k, road.time_s[k], x[k:k + 1])[0]
        # The control history buffer: the command the delay profile serves at k.
        j = index[k]
        ctrl[0] = commanded[j] if j >= 0 else 0.0
        if k == n_steps:
            mujoco.mj_forward(model, data)  # the sensors at the last t_k (no step follows)
        else:
            mujoco.mj_step(model, data)  # its first forward pass evaluates the sensors at t_k
        accel[k] = qc.sprung_accel_from_sensor(data.sensordata)
        force[k] = data.sensordata[qc.actuator_force_sensor]
        if k == n_steps:
            break
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0:
            _check_mujoco(data, x[k], controller=controller, time_s=road.time_s[k])
    _check_mujoco(data, x, controller=controller, time_s=road.time_s[-1])
    record = _record(dt, index, mass, online, profiles[0], mass_estimator, load_events)
    return LoopTrajectory("mujoco", controller, road.time_s, x, accel, force, commanded, z_r.copy(),
                          record)


def bare_step_cost_s(qc: QuarterCarModel, n_steps: int = 20_000) -> float:
    """Wall seconds per step of a bare Python loop of `mujoco.mj_step` on this model from its
    static equilibrium: the yardstick a closed-loop rollout's MuJoCo time is set against."""
    data = mujoco.MjData(qc.model)
    data.qpos[qc.sprung_qpos], data.qpos[qc.unsprung_qpos] = qc.equilibrium_qpos_m[:2]
    model, step = qc.model, mujoco.mj_step
    start = time.perf_counter()
    for _ in range(n_steps):
        step(model, data)
    return (time.perf_counter() - start) / n_steps
