"""Build the MuJoCo quarter-car for one car (Table 1 values, one sprung mass) and time step.

quarter_car.xml beside this file holds topology, names and looks; every physical number is
written here from the `QuarterCar`, through MjSpec, so a compiled model always carries the
parameters it was built from (tests read them back by name).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from designer.parameters import GRAVITY_M_PER_S2, QuarterCar
from mjcf import mujoco_log  # noqa: F401  (MuJoCo's warnings recorded, not printed or logged)
from mjcf.errors import ModelError
from suite import checks

_QUARTER_CAR_XML = Path(__file__).with_name("quarter_car.xml")

# The road joint is kinematic: the rollout writes its position and velocity each step. With
# this armature a tyre force of 1e4 N moves it by ~1e-20 m within a 1e-4 s step.
ROAD_ARMATURE_KG = 1.0e12
MAX_TIMESTEP_S = 0.01

SPRUNG_JOINT, UNSPRUNG_JOINT, ROAD_JOINT = "sprung_z", "unsprung_z", "road_z"
ACTUATOR = "active_force"

# One-sided tyre: a spring dead band from the unloaded length 0 up to this length, so the
# tyre pushes when compressed and exerts nothing once the wheel has left the road.
TYRE_FREE_LENGTH_M = 1.0e3
# Bump stops as tendon limits: MuJoCo's soft constraint with this time constant is ~40x
# stiffer than the tyre's (sqrt(m_u/k_t) = 14 ms) yet resolved by RK4 at dt <= 1e-3 s.
BUMP_STOP_TIMECONST_S = 0.004
BUMP_STOP_DAMPING_RATIO = 1.0


@dataclass(frozen=True)
class Effects:
    """Physics the linear model of eq. (11) cannot see, each off by default.

    one_sided_tyre: the tyre pushes but cannot pull; the wheel lifts off when the dynamic
        tyre load exceeds the static load (eq. (8)). Needs c_t = 0: MuJoCo's tendon damping
        has no dead band, so a tyre damper would pull the wheel back while in the air.
    bump_stops: stiff one-sided stops at x1 = +/- z_max (eq. (5)).
    actuator_force_limit_n: |u| saturates at this force [N].
    actuator_lag_s: a first-order lag of this time constant between the (delayed) command
        and the force, on top of the delay.
    """

    one_sided_tyre: bool = False
    bump_stops: bool = False
    actuator_force_limit_n: float | None = None
    actuator_lag_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("one_sided_tyre", "bump_stops"):
            checks.boolean(name, getattr(self, name), error=ModelError)
        for name in ("actuator_force_limit_n", "actuator_lag_s"):
            value = getattr(self, name)
            if value is not None:
                checks.number(name, value, positive=True, error=ModelError)

    @property
    def any(self) -> bool:
        return self != Effects()

    @classmethod
    def of_vehicle(cls, vehicle) -> Effects:
        """The effects a vehicle's [effects] table turns on (designer.vehicles.Vehicle)."""
        a = vehicle.actuator
        return cls(one_sided_tyre=vehicle.one_sided_tyre, bump_stops=vehicle.bump_stops,
                   actuator_force_limit_n=a.force_limit_n if vehicle.actuator_force_limit else None,
                   actuator_lag_s=a.lag_s if vehicle.actuator_lag else None)

    def to_json_dict(self) -> dict[str, bool | float | None]:
        return {"one_sided_tyre": self.one_sided_tyre, "bump_stops": self.bump_stops,
                "actuator_force_limit_n": self.actuator_force_limit_n,
                "actuator_lag_s": self.actuator_lag_s}

    def describe(self) -> str:
        parts = [name for name, on in (("one-sided tyre", self.one_sided_tyre),
                                       ("bump stops", self.bump_stops)) if on]
        if self.actuator_force_limit_n is not None:
            parts.append(f"force limit {self.actuator_force_limit_n:g} N")
        if self.actuator_lag_s is not None:
            parts.append(f"actuator lag {self.actuator_lag_s * 1e3:g} ms")
        return ", ".join(parts) or "none (the linear model's physics)"


@dataclass(frozen=True)
class QuarterCarModel:
    """A compiled model with the addresses the rollout needs.

    equilibrium_qpos_m (3,): static equilibrium of (sprung, unsprung, road) under gravity;
    the states of eq. (2) are deviations from it.
    """

    model: mujoco.MjModel
    car: QuarterCar
    effects: Effects
    equilibrium_qpos_m: np.ndarray
    sprung_qpos: int
    unsprung_qpos: int
    road_qpos: int
    sprung_dof: int
    unsprung_dof: int
    road_dof: int
    sprung_accel_sensor: int = 0  # sensordata index of the vertical framelinacc
    actuator_force_sensor: int = 0

    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    def sprung_accel_from_sensor(self, sensordata: np.ndarray) -> np.ndarray:
        """d^2 z_s/dt^2 [m/s^2] from sensordata (..., nsensordata): the accelerometer reading
        plus g_z (round-off ~2e-15 m/s^2 against qacc)."""
        return sensordata[..., self.sprung_accel_sensor] + self.model.opt.gravity[2]


def check_timestep(timestep_s: float) -> None:
    """Refuse a time step outside (0, MAX_TIMESTEP_S] (ModelError naming it)."""
    if not (isinstance(timestep_s, (int, float)) and math.isfinite(timestep_s)
            and 0 < timestep_s <= MAX_TIMESTEP_S):
        raise ModelError(f"timestep must be in (0, {MAX_TIMESTEP_S}] s, got {timestep_s!r}")


def build_model(car: QuarterCar, *, timestep_s: float, effects: Effects = Effects()) -> QuarterCarModel:
    """The compiled MuJoCo quarter-car for `car` (its sprung mass included) at `timestep_s`,
    with the MuJoCo-only `effects`, and its static equilibrium (ModelError if it cannot be built)."""
    check_timestep(timestep_s)
    if effects.one_sided_tyre and car.tyre_damping_n_s_per_m != 0.0:
        raise ModelError(f"a one-sided tyre needs c_t = 0 (MuJoCo's tendon damping acts off the "
                         f"ground too), got c_t = {car.tyre_damping_n_s_per_m!r} N s/m")
    spec = mujoco.MjSpec.from_file(str(_QUARTER_CAR_XML))
    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, -GRAVITY_M_PER_S2]
    spec.body("chassis").mass = car.sprung_mass_kg
    spec.body("wheel").mass = car.unsprung_mass_kg
    spec.joint(ROAD_JOINT).armature = ROAD_ARMATURE_KG
    suspension, tyre = spec.tendon("suspension"), spec.tendon("tyre")
    suspension.stiffness = [car.suspension_stiffness_n_per_m, 0.0, 0.0]
    suspension.damping = [car.suspension_damping_n_s_per_m, 0.0, 0.0]
    tyre.stiffness = [car.tyre_stiffness_n_per_m, 0.0, 0.0]
    tyre.damping = [car.tyre_damping_n_s_per_m, 0.0, 0.0]

    # Static equilibrium of the linear springs: the tyre carries both masses, the suspension
    # the sprung one (MuJoCo's static deflections match m g / k exactly: qacc ~ 1e-14 at rest).
    unsprung_m = -GRAVITY_M_PER_S2 * (car.sprung_mass_kg + car.unsprung_mass_kg) / car.tyre_stiffness_n_per_m
    sprung_m = unsprung_m - GRAVITY_M_PER_S2 * car.sprung_mass_kg / car.suspension_stiffness_n_per_m
    _apply_effects(spec, car, effects, suspension_length_at_rest_m=sprung_m - unsprung_m)
    model = compile_spec(spec)
    joint = model.joint
    return QuarterCarModel(
        model=model, car=car, effects=effects,
        equilibrium_qpos_m=np.array([sprung_m, unsprung_m, 0.0]),
        sprung_qpos=int(joint(SPRUNG_JOINT).qposadr[0]),
        unsprung_qpos=int(joint(UNSPRUNG_JOINT).qposadr[0]),
        road_qpos=int(joint(ROAD_JOINT).qposadr[0]),
        sprung_dof=int(joint(SPRUNG_JOINT).dofadr[0]),
        unsprung_dof=int(joint(UNSPRUNG_JOINT).dofadr[0]),
        road_dof=int(joint(ROAD_JOINT).dofadr[0]),
        sprung_accel_sensor=int(model.sensor("sprung_accel").adr[0]) + 2,  # its z component
        actuator_force_sensor=int(model.sensor("active_force").adr[0]),
    )


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile, turning MuJoCo's refusal into a one-line ModelError."""
    try:
        return spec.compile()
    except ValueError as exc:
        reason = " ".join(str(exc).split())
        raise ModelError(f"MuJoCo refuses to compile the model: {reason}") from None


def _apply_effects(spec: mujoco.MjSpec, car: QuarterCar, effects: Effects, *,
                   suspension_length_at_rest_m: float) -> None:
    if effects.one_sided_tyre:
        spec.tendon("tyre").springlength = [0.0, TYRE_FREE_LENGTH_M]
    if effects.bump_stops:
        suspension = spec.tendon("suspension")
        suspension.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        z_max = car.max_suspension_deflection_m
        suspension.range = [suspension_length_at_rest_m - z_max, suspension_length_at_rest_m + z_max]
        suspension.solref_limit = [BUMP_STOP_TIMECONST_S, BUMP_STOP_DAMPING_RATIO]
    actuator = spec.actuator(ACTUATOR)
    if effects.actuator_force_limit_n is not None:
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-effects.actuator_force_limit_n, effects.actuator_force_limit_n]
    if effects.actuator_lag_s is not None:
        actuator.dyntype = mujoco.mjtDyn.mjDYN_FILTER
        actuator.dynprm[0] = effects.actuator_lag_s
