"""Closed-loop rollouts of a whole car (half or full) on the linear twin and on MuJoCo.

The linear twin is designer.whole_car_model's small-angle model of the same car
(designer.vehicles.LoadedCar), the one designer.whole_car_lmi certifies: q = [z, theta, (phi),
z_u,1 .. z_u,n], X = [q, q', z_r] with the road heights as states, stepped by its exact
zero-order hold (a road piecewise linear between samples and a held force are exact, as in
validate/sim/batch.py).

Both models run the quarter car's sampled-data loop (validate.sim.batch) on t_k = k dt, its
corners as the batch's simulations: at t_k every corner's state x_i of eq. (2) (x1 strut
deflection, x2 tyre deflection, x3 the body's vertical velocity at the strut top, x4 the
wheel's) goes to that corner's controller, whose command u_i,k passes the quarter car's
`DelayLine` and acts d = tau/dt steps later; its `Watch` checks the car (one simulation, all
corners) for divergence and MuJoCo's warnings, and the first divergence raises DivergedError
as a single quarter-car rollout does. Only the stepping is the whole car's own: the linear
twin's coupled state X, and MuJoCo reading x from its sensors (strut-top height and velocity,
exact geometry) and joints and recording its own accelerations with a forward pass before
each step. What differs between the two models is then RK4's integration error plus the
geometry the linear model leaves out (second order in the angles: the difference grows as
the cube of the input, see the scenario's comparison).

Corner controllers: one `ControlLaw` of n_corners simulations, the same controller at every
corner scheduled on that corner's own mass (designer.vehicles.WholeCar.schedule).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from designer.parameters import (
    N_STATES,
    SPRUNG_VELOCITY,
    SUSPENSION_DEFLECTION,
    TYRE_DEFLECTION,
    UNSPRUNG_VELOCITY,
)
from designer.vehicles import CornerSchedule
from designer.whole_car_model import HEAVE, PITCH, ROLL, LinearWholeCar
from designer.whole_car_model import linear_model as linear_model  # re-exported for validate
from mjcf.whole_car import WholeCarModel
from validate.sim.batch import (
    DIVERGENCE_CHECK_EVERY_STEPS,
    TIMESTEP_MATCH_S,
    DelayLine,
    OneData,
    Watch,
    as_law,
)
from validate.sim.controllers import ControlLaw, Controller
from validate.sim.trajectory import Trajectory
from validate.sim.two_track import SampledTwoTrack

BODY_QUANTITIES = ("heave_accel_m_per_s2", "pitch_accel_rad_per_s2", "roll_accel_rad_per_s2",
                   "seat_accel_m_per_s2")


@dataclass(frozen=True)
class WholeCarTrajectory:
    """Samples on t_k = k dt, k = 0..n_steps (every array has n_steps+1 rows), deviations
    from static equilibrium.

    corner_state (n, n_c, 4): x of eq. (2) per corner; corner_sprung_accel_m_per_s2 (n, n_c):
    the body's vertical acceleration at each strut top; commanded_force_n / actuator_force_n
    (n, n_c): each corner's command u_k and the force acting at t_k (the command tau
    earlier; for MuJoCo as MuJoCo reports it); road_m (n, n_c) each wheel's z_r; body_m (n, 3)
    heave [m], pitch [rad], roll [rad] (roll 0 for a half car) and body_accel (n, 3) their
    second derivatives [m/s^2, rad/s^2, rad/s^2]; seat_accel_m_per_s2 (n,) the vertical
    acceleration at the seat (heave + x_s pitch'' + y_s roll'' on the linear model).
    """

    model: str
    controller: str
    corners: tuple[str, ...]
    time_s: np.ndarray
    corner_state: np.ndarray
    corner_sprung_accel_m_per_s2: np.ndarray
    commanded_force_n: np.ndarray
    actuator_force_n: np.ndarray
    road_m: np.ndarray
    body_m: np.ndarray
    body_accel: np.ndarray
    seat_accel_m_per_s2: np.ndarray

    def corner(self, corner: str) -> Trajectory:
        """`corner` as a quarter-car `Trajectory` (what validate.analysis reads)."""
        i = self.corners.index(corner)
        return Trajectory(self.model, self.controller, self.time_s, self.corner_state[:, i],
                          self.corner_sprung_accel_m_per_s2[:, i], self.actuator_force_n[:, i],
                          self.commanded_force_n[:, i], self.road_m[:, i])

    def body_quantities(self) -> dict[str, np.ndarray]:
        """The body's series by BODY_QUANTITIES name."""
        return {"heave_accel_m_per_s2": self.body_accel[:, HEAVE],
                "pitch_accel_rad_per_s2": self.body_accel[:, PITCH],
                "roll_accel_rad_per_s2": self.body_accel[:, ROLL],
                "seat_accel_m_per_s2": self.seat_accel_m_per_s2}

    @property
    def heave_m(self) -> np.ndarray:
        return self.body_m[:, HEAVE]

    @property
    def pitch_rad(self) -> np.ndarray:
        return self.body_m[:, PITCH]

    @property
    def roll_rad(self) -> np.ndarray:
        return self.body_m[:, ROLL]


def corner_law(controller: Controller, schedule: Sequence[CornerSchedule], *,
               timestep_s: float, copies: int = 1) -> ControlLaw:
    """The control law of every corner: `controller` at each corner, scheduled on that
    corner's mass (`schedule`, one per corner), for `copies` cars (simulation index
    car * n_c + corner)."""
    masses = [s.scheduled_mass_kg for s in schedule] * copies
    return ControlLaw([controller] * len(masses), masses, timestep_s=timestep_s)


def _loop(law: ControlLaw, road: SampledTwoTrack, delay_steps: int, model: str,
          one: OneData | None = None
          ) -> tuple[ControlLaw, DelayLine, Watch, float, int, np.ndarray]:
    """What both models' loops share with the quarter car's (validate.sim.batch), the corners
    as its simulations: the law (reset, one simulation per corner), the delay line, the
    divergence checks (the car as one simulation, ending at the first; MuJoCo's warnings read
    from `one`), dt, n_steps and the road velocities w (n+1, n_c), 0 at the last sample."""
    n_c, n = len(road.corners), road.n_steps
    w = np.concatenate([road.velocity_m_per_s, np.zeros((n_c, 1))], axis=1).T
    return (as_law(law, n_c), DelayLine.constant(delay_steps, n_c, n),
            Watch(model, 1, road.timestep_s, batch=one, stop=True), road.timestep_s, n, w)


def rollout_linear(twin: LinearWholeCar, law: ControlLaw, road: SampledTwoTrack, *,
                   delay_steps: int, controller: str = "controller") -> WholeCarTrajectory:
    """The exact discrete-time rollout of the linear twin over `road` (its corners in the
    car's order), corner i commanding law's simulation i, applied `delay_steps` later."""
    n_c = twin.n_corners
    if road.corners != twin.loaded.corners:
        raise ValueError(f"road sampled for corners {road.corners}, the car has "
                         f"{twin.loaded.corners}")
    law, line, watch, dt, n, w = _loop(law, road, delay_steps, "linear")
    Ad, Bwd, Bud = twin.discretise(dt)
    X = np.zeros((n + 1, twin.A.shape[0]))
    x = np.zeros((n + 1, n_c, N_STATES))
    applied = np.zeros((n + 1, n_c))
    C_flat = twin.C_x.reshape(n_c * N_STATES, -1)
    road_term = w @ Bwd.T  # (n+1, n_x): the road's share of every step, known in advance
    for k in range(n + 1):
        x[k] = (C_flat @ X[k]).reshape(n_c, N_STATES)
        line.commanded[k] = law.command(k, k * dt, x[k])
        applied[k] = line.applied(k)
        if k == n:
            break
        X[k + 1] = Ad @ X[k] + road_term[k] + Bud @ applied[k]
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0 and watch.check(x[k][None], k):
            break
    watch.check(x[None], n)
    watch.raise_first(controller)
    qdd = twin.accelerations(X, w, applied)
    n_b = twin.n_body
    body = np.zeros((n + 1, 3))
    body_accel = np.zeros((n + 1, 3))
    body[:, :n_b], body_accel[:, :n_b] = X[:, :n_b], qdd[:, :n_b]
    return WholeCarTrajectory(
        "linear", controller, road.corners, road.time_s, x, qdd[:, :n_b] @ twin.E.T,
        line.commanded, applied, road.displacement_m.T.copy(), body, body_accel,
        qdd[:, :n_b] @ twin.seat)


def rollout_mujoco(wcm: WholeCarModel, law: ControlLaw, road: SampledTwoTrack, *,
                   delay_steps: int, controller: str = "controller") -> WholeCarTrajectory:
    """The closed-loop MuJoCo rollout over `road`: writes each road joint, reads each corner's
    x from the sensors and joints, commands through the delay line, records MuJoCo's own
    accelerations and actuator forces. Raises DivergedError on a MuJoCo warning (MuJoCo would
    otherwise reset the state silently), a non-finite state or a runaway deflection."""
    model = wcm.model
    n_c = len(wcm.corners)
    if road.corners != wcm.corners:
        raise ValueError(f"road sampled for corners {road.corners}, the model has {wcm.corners}")
    if abs(model.opt.timestep - road.timestep_s) > TIMESTEP_MATCH_S:
        raise ValueError(f"road sampled at {road.timestep_s} s but model steps {model.opt.timestep} s")
    one = OneData(model)
    law, line, watch, dt, n, w = _loop(law, road, delay_steps, "mujoco", one)
    data = one.data
    qpos, qvel, qacc, ctrl = data.qpos, data.qvel, data.qacc, data.ctrl
    sensordata, actuator_force = data.sensordata, data.actuator_force
    z_r = road.displacement_m.T  # (n+1, n_c)
    rq, rd, wq, wd = wcm.road_qpos, wcm.road_dof, wcm.wheel_qpos, wcm.wheel_dof
    pos_adr, vel_adr, acc_adr = wcm.strut_pos_adr, wcm.strut_vel_adr, wcm.strut_accel_adr
    rest, g = wcm.strut_rest_height_m, wcm.gravity_m_per_s2
    body_q = [wcm.heave_qpos, wcm.pitch_qpos] + ([wcm.roll_qpos] if wcm.roll_qpos is not None else [])
    body_v = [wcm.heave_dof, wcm.pitch_dof] + ([wcm.roll_dof] if wcm.roll_dof is not None else [])
    n_b = len(body_q)

    x = np.zeros((n + 1, n_c, N_STATES))
    corner_accel = np.zeros((n + 1, n_c))
    force = np.zeros((n + 1, n_c))
    body = np.zeros((n + 1, 3))
    body_accel = np.zeros((n + 1, 3))
    seat = np.zeros(n + 1)
    for k in range(n + 1):
        qpos[rq] = z_r[k]
        qvel[rd] = w[k]
        # Positions and velocities (and their sensors) at t_k, before the command exists.
        mujoco.mj_fwdPosition(model, data)
        mujoco.mj_sensorPos(model, data)
        mujoco.mj_fwdVelocity(model, data)
        mujoco.mj_sensorVel(model, data)
        xk = x[k]
        z_u = qpos[wq]
        xk[:, SUSPENSION_DEFLECTION] = (sensordata[pos_adr] - rest) - z_u
        xk[:, TYRE_DEFLECTION] = z_u - z_r[k]
        xk[:, SPRUNG_VELOCITY] = sensordata[vel_adr]
        xk[:, UNSPRUNG_VELOCITY] = qvel[wd]
        line.commanded[k] = law.command(k, k * dt, xk)
        ctrl[:] = line.applied(k)
        # The rest of the forward pass: accelerations, actuator forces, acceleration sensors.
        mujoco.mj_forwardSkip(model, data, mujoco.mjtStage.mjSTAGE_VEL, 0)
        corner_accel[k] = sensordata[acc_adr] - g
        seat[k] = sensordata[wcm.seat_accel_adr] - g
        force[k] = actuator_force
        body[k, :n_b] = qpos[body_q]
        body_accel[k, :n_b] = qacc[body_v]
        if k == n:
            break
        mujoco.mj_step(model, data)
        if k % DIVERGENCE_CHECK_EVERY_STEPS == 0 and watch.check(x[k][None], k):
            break
    watch.check(x[None], n, final=True)
    watch.raise_first(controller)
    return WholeCarTrajectory("mujoco", controller, road.corners, road.time_s, x, corner_accel,
                              line.commanded, force, z_r.copy(), body, body_accel, seat)
