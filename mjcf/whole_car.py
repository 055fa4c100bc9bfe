"""Build the MuJoCo half or full car for one whole car, one load case and one time step.

full_car.xml and half_car.xml beside this file hold topology, names and looks; every physical
number and every position is written here from the `designer.vehicles.LoadedCar` (the car
with its load case, about the laden centre of mass), through MjSpec, so a compiled model
always carries the parameters it was built from (tests read them back by name).

Static equilibrium: the car is built at ride height and that is where it rests. Each strut's
spring length is its design length plus the corner's static load over k_s, each tyre's the
static compression (static load + m_u g) / k_t, so every spring carries its share at qpos0
(designer.vehicles.whole_car explains the static split) and the states of eq. (2) are deviations from
qpos0: x1 = (strut top height - its rest height) - wheel slide, x2 = wheel slide - road slide.

Struts ("suspension"): `spatial` (the default) tendons from a site on the body at the height
of the pitch and roll axes to the wheel centre follow the geometry at any amplitude and
linearise exactly to the linear model; `fixed` tendons heave + x pitch + y roll - wheel are
exactly linear in the joint coordinates at any amplitude (so they do not follow the geometry
at large angles). Tyres and anti-roll bars are fixed tendons.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from designer.parameters import GRAVITY_M_PER_S2
from designer.vehicles import EMPTY_LOAD_CASE, LoadCase, LoadedCar, WholeCar
from mjcf.errors import ModelError
from mjcf.quarter_car import (
    BUMP_STOP_DAMPING_RATIO,
    BUMP_STOP_TIMECONST_S,
    ROAD_ARMATURE_KG,
    TYRE_FREE_LENGTH_M,
    Effects,
    check_timestep,
    compile_spec,
)

_FULL_CAR_XML = Path(__file__).with_name("full_car.xml")
_HALF_CAR_XML = Path(__file__).with_name("half_car.xml")
_SUSPENSION_KINDS = ("spatial", "fixed")
HEAVE_JOINT, PITCH_JOINT, ROLL_JOINT = "heave", "pitch", "roll"
CHASSIS = "chassis"
SEAT_SITE, SEAT_ACCEL_SENSOR = "seat", "seat_acc"
# A spatial strut flips its direction if its two sites cross: its design length must exceed
# the travel this many times over (the paper's 0.08 m against a 0.25 m strut: 3.1).
_MIN_STRUT_LENGTH_PER_TRAVEL = 2.0
# Looks only: the body shell overhangs the axles by this much and is this thick [m]; the tyre
# is this wide [m].
_SHELL_OVERHANG_M, _SHELL_HALF_HEIGHT_M, _TYRE_HALF_WIDTH_M = 0.45, 0.12, 0.1


def suspension_name(corner: str) -> str:
    """The strut tendon of `corner` (its motor acts along it)."""
    return f"suspension_{corner}"


def tyre_name(corner: str) -> str:
    """The tyre tendon of `corner`."""
    return f"tyre_{corner}"


def actuator_name(corner: str) -> str:
    """The motor of `corner`."""
    return f"active_force_{corner}"


def wheel_joint(corner: str) -> str:
    """The wheel's slide joint of `corner`."""
    return f"wheel_z_{corner}"


def road_joint(corner: str) -> str:
    """The kinematic road slide joint under `corner`."""
    return f"road_z_{corner}"


def strut_site(corner: str) -> str:
    """The strut top of `corner` on the body (at the CoM height)."""
    return f"strut_top_{corner}"


def anti_roll_bar_name(axle: str) -> str:
    """The anti-roll bar tendon of `axle` (full car)."""
    return f"anti_roll_bar_{axle}"


@dataclass(frozen=True)
class WholeCarModel:
    """A compiled half or full car with the addresses the rollouts need.

    Per-corner arrays (n_corners,) follow `loaded.corners`. *_qpos / *_dof: addresses in
    qpos / qvel; roll_* is None for a half car. strut_*_adr: sensordata addresses of the z
    component of each strut top's position, velocity and acceleration; seat_accel_adr the
    seat's z acceleration. strut_rest_height_m: the strut tops' height at rest [m] (= the
    laden CoM height). strut_design_length_m: the spatial struts' length at rest [m].
    """

    model: mujoco.MjModel
    loaded: LoadedCar
    effects: Effects
    suspension: str
    heave_qpos: int
    pitch_qpos: int
    roll_qpos: int | None
    heave_dof: int
    pitch_dof: int
    roll_dof: int | None
    wheel_qpos: np.ndarray
    wheel_dof: np.ndarray
    road_qpos: np.ndarray
    road_dof: np.ndarray
    strut_pos_adr: np.ndarray
    strut_vel_adr: np.ndarray
    strut_accel_adr: np.ndarray
    seat_accel_adr: int
    strut_rest_height_m: float
    strut_design_length_m: float

    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def corners(self) -> tuple[str, ...]:
        return self.loaded.corners

    @property
    def gravity_m_per_s2(self) -> float:
        """g [m/s^2] as the model has it (what the accelerometer-like sensors read at rest)."""
        return float(-self.model.opt.gravity[2])


def build_model(whole: WholeCar, load_case: LoadCase = EMPTY_LOAD_CASE, *, timestep_s: float,
                effects: Effects = Effects(), suspension: str = "spatial") -> WholeCarModel:
    """The compiled MuJoCo half or full car for `whole` carrying `load_case`, at
    `timestep_s`, with the MuJoCo-only `effects` applied at every corner and struts of kind
    `suspension` ("spatial" or "fixed"), resting in static equilibrium at qpos0 (ModelError
    if it cannot be built)."""
    check_timestep(timestep_s)
    if suspension not in _SUSPENSION_KINDS:
        raise ModelError(f"suspension must be one of {', '.join(_SUSPENSION_KINDS)}, "
                         f"got {suspension!r}")
    loaded = whole.loaded(load_case)
    if effects.one_sided_tyre:
        for axle in (whole.front, whole.rear):
            if axle.tyre_damping_n_s_per_m != 0.0:
                raise ModelError(f"a one-sided tyre needs c_t = 0 (MuJoCo's tendon damping acts "
                                 f"off the ground too), got c_t = {axle.tyre_damping_n_s_per_m!r} "
                                 f"N s/m")
    strut_length = loaded.cg_height_m - whole.wheel_radius_m
    travel = max(whole.front.max_suspension_deflection_m, whole.rear.max_suspension_deflection_m)
    if suspension == "spatial" and strut_length < _MIN_STRUT_LENGTH_PER_TRAVEL * travel:
        raise ModelError(f"the struts ({strut_length:.3f} m from the CoM height to the wheel "
                         f"centres) must be at least {_MIN_STRUT_LENGTH_PER_TRAVEL:g} x the travel "
                         f"{travel:g} m long for spatial tendons (use suspension='fixed')")
    spec = mujoco.MjSpec.from_file(str(_FULL_CAR_XML if whole.is_full else _HALF_CAR_XML))
    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, -GRAVITY_M_PER_S2]
    _write_body(spec, loaded)
    for i, corner in enumerate(loaded.corners):
        _write_corner(spec, loaded, i, corner, strut_length=strut_length, suspension=suspension,
                      effects=effects)
    if whole.is_full:
        for axle, (left, right) in (("front", (0, 1)), ("rear", (2, 3))):
            _write_anti_roll_bar(spec, loaded, axle, left, right)
    model = compile_spec(spec)
    return _addresses(model, loaded, effects, suspension, strut_length)


def _write_anti_roll_bar(spec: mujoco.MjSpec, loaded: LoadedCar, axle: str, left: int,
                         right: int) -> None:
    """The bar as the tendon roll - (z_u,left - z_u,right) / t, body roll minus axle roll
    [rad], of stiffness k_bar [N m/rad] (a wrap's coefficient cannot be edited in MjSpec, so
    the tendon of the XML is replaced by one with the same name and path)."""
    left_c, right_c = loaded.corners[left], loaded.corners[right]
    track = float(loaded.corner_y_m[left] - loaded.corner_y_m[right])
    spec.delete(spec.tendon(anti_roll_bar_name(axle)))
    bar = spec.add_tendon(name=anti_roll_bar_name(axle))
    bar.wrap_joint(ROLL_JOINT, 1.0)
    bar.wrap_joint(wheel_joint(left_c), -1.0 / track)
    bar.wrap_joint(wheel_joint(right_c), 1.0 / track)
    bar.stiffness = [loaded.car.axle(axle).anti_roll_bar_n_m_per_rad, 0.0, 0.0]
    bar.springlength = [0.0, 0.0]


def _write_body(spec: mujoco.MjSpec, loaded: LoadedCar) -> None:
    car = loaded.car
    body = spec.body(CHASSIS)
    body.pos = [0.0, 0.0, loaded.cg_height_m]
    body.mass = loaded.sprung_mass_kg
    I = loaded.inertia_kg_m2
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    x, y = loaded.corner_x_m, loaded.corner_y_m
    half_width = (float(np.max(y) - np.min(y)) / 2 if car.is_full else 0.7)
    spec.geom("body_shell").size = [float(np.max(x) - np.min(x)) / 2 + _SHELL_OVERHANG_M,
                                    half_width, _SHELL_HALF_HEIGHT_M]
    spec.geom("body_shell").pos = [float(np.max(x) + np.min(x)) / 2, float(np.max(y) + np.min(y)) / 2,
                                   0.0]
    spec.site(SEAT_SITE).pos = [float(loaded.seat_m[0]), float(loaded.seat_m[1]), 0.0]


def _write_corner(spec: mujoco.MjSpec, loaded: LoadedCar, i: int, corner: str, *,
                  strut_length: float, suspension: str, effects: Effects) -> None:
    axle = loaded.axle(corner)
    x, y = float(loaded.corner_x_m[i]), float(loaded.corner_y_m[i])
    load_n = float(loaded.corner_static_load_n[i])
    radius = loaded.car.wheel_radius_m
    spec.body(f"road_{corner}").pos = [x, y, 0.0]
    spec.joint(road_joint(corner)).armature = ROAD_ARMATURE_KG
    wheel = spec.body(f"wheel_{corner}")
    wheel.pos = [x, y, radius]
    wheel.mass = axle.unsprung_mass_kg
    spec.geom(f"tyre_{corner}").size = [radius, _TYRE_HALF_WIDTH_M, 0.0]
    spec.site(strut_site(corner)).pos = [x, y, 0.0]

    k_s = axle.suspension_stiffness_n_per_m
    if suspension == "spatial":
        strut = spec.tendon(suspension_name(corner))
        rest = strut_length  # the strut's length at ride height
    else:
        spec.delete(spec.tendon(suspension_name(corner)))
        strut = spec.add_tendon(name=suspension_name(corner))
        strut.wrap_joint(HEAVE_JOINT, 1.0)
        strut.wrap_joint(PITCH_JOINT, x)
        if loaded.is_full:
            strut.wrap_joint(ROLL_JOINT, y)
        strut.wrap_joint(wheel_joint(corner), -1.0)
        rest = 0.0  # heave + x pitch + y roll - wheel is 0 at qpos0
    strut.stiffness = [k_s, 0.0, 0.0]
    strut.damping = [axle.suspension_damping_n_s_per_m, 0.0, 0.0]
    # At rest the strut is compressed by load / k_s below its spring length: it pushes with
    # exactly the corner's static load.
    strut.springlength = [rest + load_n / k_s, rest + load_n / k_s]
    if effects.bump_stops:
        strut.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        z_max = axle.max_suspension_deflection_m
        strut.range = [rest - z_max, rest + z_max]
        strut.solref_limit = [BUMP_STOP_TIMECONST_S, BUMP_STOP_DAMPING_RATIO]

    tyre = spec.tendon(tyre_name(corner))
    k_t = axle.tyre_stiffness_n_per_m
    compression = (load_n + GRAVITY_M_PER_S2 * axle.unsprung_mass_kg) / k_t
    tyre.stiffness = [k_t, 0.0, 0.0]
    tyre.damping = [axle.tyre_damping_n_s_per_m, 0.0, 0.0]
    # z_u - z_r = 0 at rest, compressed by `compression` below the spring length; one-sided,
    # the dead band from there up lets the wheel leave the road.
    tyre.springlength = [compression, TYRE_FREE_LENGTH_M if effects.one_sided_tyre else compression]

    motor = spec.actuator(actuator_name(corner))
    if effects.actuator_force_limit_n is not None:
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        motor.forcerange = [-effects.actuator_force_limit_n, effects.actuator_force_limit_n]
    if effects.actuator_lag_s is not None:
        motor.dyntype = mujoco.mjtDyn.mjDYN_FILTER
        motor.dynprm[0] = effects.actuator_lag_s


def _addresses(model: mujoco.MjModel, loaded: LoadedCar, effects: Effects, suspension: str,
               strut_length: float) -> WholeCarModel:
    joint, sensor = model.joint, model.sensor
    corners = loaded.corners

    def z_adr(name: str) -> int:
        return int(sensor(name).adr[0]) + 2

    roll = joint(ROLL_JOINT) if loaded.is_full else None
    return WholeCarModel(
        model=model, loaded=loaded, effects=effects, suspension=suspension,
        heave_qpos=int(joint(HEAVE_JOINT).qposadr[0]), pitch_qpos=int(joint(PITCH_JOINT).qposadr[0]),
        roll_qpos=None if roll is None else int(roll.qposadr[0]),
        heave_dof=int(joint(HEAVE_JOINT).dofadr[0]), pitch_dof=int(joint(PITCH_JOINT).dofadr[0]),
        roll_dof=None if roll is None else int(roll.dofadr[0]),
        wheel_qpos=np.array([int(joint(wheel_joint(c)).qposadr[0]) for c in corners]),
        wheel_dof=np.array([int(joint(wheel_joint(c)).dofadr[0]) for c in corners]),
        road_qpos=np.array([int(joint(road_joint(c)).qposadr[0]) for c in corners]),
        road_dof=np.array([int(joint(road_joint(c)).dofadr[0]) for c in corners]),
        strut_pos_adr=np.array([z_adr(f"strut_top_pos_{c}") for c in corners]),
        strut_vel_adr=np.array([z_adr(f"strut_top_vel_{c}") for c in corners]),
        strut_accel_adr=np.array([z_adr(f"strut_top_acc_{c}") for c in corners]),
        seat_accel_adr=z_adr(SEAT_ACCEL_SENSOR),
        strut_rest_height_m=float(loaded.cg_height_m),
        strut_design_length_m=float(strut_length),
    )
