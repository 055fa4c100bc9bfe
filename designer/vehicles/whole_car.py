"""Whole cars: a half car (heave, pitch, a front and a rear wheel station) or a full car
(heave, pitch, roll, four wheel stations), the load cases it is validated with, and the
quarter car each corner is, read from a TOML file in SI units.

    name = "paper-full-car"
    source = "where the numbers come from"
    [whole_car]
    kind = "full"                       # "half" (no roll, one station per axle) or "full"
    sprung_mass_kg = 1280.0
    pitch_inertia_kg_m2 = 2000.0        # about the sprung centre of mass (CoM)
    roll_inertia_kg_m2 = 720.0          # full car only
    yaw_inertia_kg_m2 = 2000.0          # optional (default: the pitch inertia), see below
    cg_to_front_axle_m = 1.25           # a
    cg_to_rear_axle_m = 1.25            # b
    cg_height_m = 0.55                  # sprung CoM above the ground at ride height
    front_track_m = 1.5                 # full car only
    rear_track_m = 1.5                  # full car only
    wheel_radius_m = 0.3
    seat_x_m = 0.1                      # the seat, forward of the CoM
    seat_y_m = 0.37                     # full car only: left of the CoM
    [whole_car.front]                   # EACH wheel station of the front axle
    unsprung_mass_kg = 40.0
    suspension_stiffness_n_per_m = 18000.0
    suspension_damping_n_s_per_m = 1000.0
    tyre_stiffness_n_per_m = 200000.0
    tyre_damping_n_s_per_m = 0.0
    max_suspension_deflection_m = 0.08
    anti_roll_bar_n_m_per_rad = 0.0     # optional, full car only: the axle's bar
    [whole_car.rear]                    # the same keys
    [design]                            # what the corner controllers are scheduled on
    front_sprung_mass_range_kg = [256.0, 384.0]
    rear_sprung_mass_range_kg = [256.0, 384.0]
    delay_bound_s = 0.05
    [[load_cases]]                      # any number; "empty" (nothing added) always exists
    name = "driver"
    [[load_cases.masses]]               # point masses, positions from the unladen CoM
    mass_kg = 75.0
    x_m = 0.1                           # forward
    y_m = 0.37                          # left (full car only)
    z_m = 0.05                          # up
    [actuator], [effects], [scenario], [provenance]   # optional, as for a quarter car

Conventions. x points forward, y to the left, z up, from the sprung CoM; pitch theta > 0
lifts the front (a body point at x rises by x theta), roll phi > 0 lifts the left side (a
point at y rises by y phi). A half car's axle is one wheel station: its [whole_car.front] is
the front quarter car (for the paper-derived half car, the paper's Table 1 corner).

Load cases. Each added mass is a point. It moves the CoM (mass-weighted mean) and changes the
inertia about the new CoM by the parallel-axis theorem, products of inertia included:
I_new = I_body + sum_j m_j (|r_j|^2 1 - r_j r_j^T) - M (|d|^2 1 - d d^T), r_j the point from
the unladen CoM, d the CoM shift, M the laden sprung mass. The unladen body's principal axes
are the car's (no product of inertia) and its CoM lies on the centre line.

Static corner loads (an assumption, stated): four supports under a rigid body are statically
indeterminate (three equilibrium equations, four loads), so the split is the standard one:
each axle carries M g b'/(a'+b') (front) and M g a'/(a'+b') (rear), with a', b' measured from
the laden CoM, and each axle's load is shared between its wheels by the lateral CoM offset
d_y: left (1/2 + d_y/t), right (1/2 - d_y/t). These loads satisfy all three equilibrium
equations; the fourth (warp) is fixed by assuming it away, as if the spring seats were set
for the load (the dynamics about equilibrium, linear in both models, do not depend on it; the
one-sided tyre and the bump stops do, through each corner's static load). A corner's sprung
mass is its static load over g, and `corner_quarter_car` is the quarter car of that mass on
that axle's suspension and tyre (the anti-roll bar is not part of it).

The yaw inertia enters neither model to first order (there is no yaw degree of freedom); MuJoCo
needs it for the body's inertia, and through its pitch-roll hinge chain the pitch inertia seen
is I_y cos^2(phi) + I_z sin^2(phi), so the default I_z = I_y keeps that chain exact.

Every key is checked as a quarter-car file is (designer.vehicles.quarter_car): an unknown
key (with the closest known one), a missing key, a string or boolean where a number belongs,
a non-finite or non-positive value, a number outside its scale
(designer.vehicles.checks.KEY_BOUNDS) is an InputError naming the file, the table and the
key; and each corner's quarter car (its axle's wheel station over its design range and at
its static mass in every load case) passes the quarter car's time-scale and delay-bound
checks (designer.vehicles.checks), and the unladen body's pitch and roll modes lie within
the same 0.1-1000 rad/s (estimated as sqrt(sum k x_i^2 / I): on the suspension springs
against the upper bound, on the springs in series with the tyres against the lower one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from designer.errors import ParameterError
from designer.parameters import GRAVITY_M_PER_S2, MassRange, QuarterCar
from designer.vehicles.checks import (
    FREQUENCY_BOUNDS_RAD_PER_S,
    QUARTER_CAR_TABLE,
    SCALE_MODULE,
    WHOLE_CAR_TABLE,
    VehicleExtras,
    check_bounds,
    check_delay_bound,
    check_dynamics,
    missing_keys,
    parse,
    read_extras,
    read_header,
    read_mass_range,
    read_table,
    unknown_keys,
)
from designer.vehicles.quarter_car import Vehicle
from suite import files
from suite.errors import InputError

_KINDS = ("half", "full")
FULL_CAR_CORNERS = ("front_left", "front_right", "rear_left", "rear_right")
HALF_CAR_CORNERS = ("front", "rear")
_AXLES = ("front", "rear")
_EMPTY_LOAD_CASE_NAME = "empty"
# The triangle inequality of principal moments is checked with this relative slack: the
# eigenvalues of a tensor of ~1e3 kg m^2 carry rounding of ~1e-13 of it.
_INERTIA_TRIANGLE_SLACK = 1e-12


@dataclass(frozen=True)
class Axle:
    """One wheel station of an axle (each of its two wheels on a full car, the whole axle on a
    half car), SI units; `anti_roll_bar_n_m_per_rad` couples the axle's two wheels (full car):
    a moment k (x1_left - x1_right) / t on the body against the axle's relative roll."""

    unsprung_mass_kg: float
    suspension_stiffness_n_per_m: float
    suspension_damping_n_s_per_m: float
    tyre_stiffness_n_per_m: float
    tyre_damping_n_s_per_m: float
    max_suspension_deflection_m: float
    anti_roll_bar_n_m_per_rad: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            zero_ok = f.name in ("tyre_damping_n_s_per_m", "anti_roll_bar_n_m_per_rad")
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value)) or value < 0 or (value == 0 and not zero_ok):
                raise ParameterError(f"{f.name} must be finite and {'>= 0' if zero_ok else '> 0'}, "
                                     f"got {value!r}")

    def quarter_car(self, sprung_mass_kg: float) -> QuarterCar:
        """The quarter car of this wheel station carrying `sprung_mass_kg`."""
        return QuarterCar(sprung_mass_kg=float(sprung_mass_kg),
                          unsprung_mass_kg=self.unsprung_mass_kg,
                          suspension_stiffness_n_per_m=self.suspension_stiffness_n_per_m,
                          suspension_damping_n_s_per_m=self.suspension_damping_n_s_per_m,
                          tyre_stiffness_n_per_m=self.tyre_stiffness_n_per_m,
                          tyre_damping_n_s_per_m=self.tyre_damping_n_s_per_m,
                          max_suspension_deflection_m=self.max_suspension_deflection_m)


@dataclass(frozen=True)
class Design:
    """What the corner controllers are designed for: each axle's corner sprung-mass range
    (K(alpha) is scheduled on the corner's mass within it) and the delay bound [s]."""

    front_mass_range: MassRange
    rear_mass_range: MassRange
    delay_bound_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.delay_bound_s) and self.delay_bound_s > 0):
            raise ParameterError(f"delay_bound_s must be finite and > 0, got {self.delay_bound_s!r}")

    def mass_range(self, axle: str) -> MassRange:
        """The design range of the corners of `axle` ("front" or "rear")."""
        return self.front_mass_range if axle == "front" else self.rear_mass_range


@dataclass(frozen=True)
class PointMass:
    """An added mass [kg] at (x, y, z) [m] from the unladen sprung CoM (forward, left, up)."""

    mass_kg: float
    x_m: float
    y_m: float = 0.0
    z_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ParameterError(f"mass_kg must be finite and > 0, got {self.mass_kg!r}")
        for name in ("x_m", "y_m", "z_m"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(f"{name} must be finite, got {getattr(self, name)!r}")

    @property
    def position_m(self) -> np.ndarray:
        """(3,) [m]: x, y, z from the unladen CoM."""
        return np.array([self.x_m, self.y_m, self.z_m])


@dataclass(frozen=True)
class LoadCase:
    """A named set of point masses added to the sprung body (occupants, luggage)."""

    name: str
    masses: tuple[PointMass, ...] = ()

    @classmethod
    def point(cls, name: str, mass_kg: float, x_m: float, y_m: float = 0.0,
              z_m: float = 0.0) -> LoadCase:
        """A load case of one point mass [kg] at (x, y, z) [m] from the unladen CoM."""
        return cls(name, (PointMass(mass_kg, x_m, y_m, z_m),))

    @property
    def added_mass_kg(self) -> float:
        """The total added mass [kg]."""
        return float(sum(p.mass_kg for p in self.masses))

    @property
    def position_m(self) -> np.ndarray:
        """(3,) [m]: the CoM of the added masses from the unladen CoM (zeros when empty)."""
        if not self.masses:
            return np.zeros(3)
        return sum(p.mass_kg * p.position_m for p in self.masses) / self.added_mass_kg

    def to_json_dict(self) -> dict[str, Any]:
        return {"name": self.name, "added_mass_kg": self.added_mass_kg,
                "position_m": self.position_m.tolist(),
                "masses": [{"mass_kg": p.mass_kg, "x_m": p.x_m, "y_m": p.y_m, "z_m": p.z_m}
                           for p in self.masses]}


EMPTY_LOAD_CASE = LoadCase(_EMPTY_LOAD_CASE_NAME)


@dataclass(frozen=True)
class LoadedCar:
    """A whole car with one load case: everything the models are built from, about the laden
    sprung CoM. Corner arrays follow `corners` (front_left, front_right, rear_left,
    rear_right, or front, rear for a half car).

    sprung_mass_kg M; cg_shift_m (3,) the CoM shift from the unladen CoM; cg_height_m;
    inertia_kg_m2 (3, 3) the sprung body's inertia tensor about the laden CoM (x, y, z axes);
    corner_x_m / corner_y_m (n_corners,) each wheel station from the laden CoM;
    corner_sprung_mass_kg (n_corners,) the static split (module doc), whose weights are the
    static suspension loads; seat_m (2,) the seat (x, y) from the laden CoM.
    """

    car: WholeCar
    load_case: LoadCase
    sprung_mass_kg: float
    cg_shift_m: np.ndarray
    cg_height_m: float
    inertia_kg_m2: np.ndarray
    corner_x_m: np.ndarray
    corner_y_m: np.ndarray
    corner_sprung_mass_kg: np.ndarray
    seat_m: np.ndarray

    @property
    def corners(self) -> tuple[str, ...]:
        return self.car.corners

    @property
    def is_full(self) -> bool:
        return self.car.is_full

    @property
    def pitch_inertia_kg_m2(self) -> float:
        """I_yy about the laden CoM [kg m^2]."""
        return float(self.inertia_kg_m2[1, 1])

    @property
    def roll_inertia_kg_m2(self) -> float:
        """I_xx about the laden CoM [kg m^2]."""
        return float(self.inertia_kg_m2[0, 0])

    @property
    def pitch_roll_product_kg_m2(self) -> float:
        """sum m x y of the laden body [kg m^2] (minus the tensor's I_xy): the off-diagonal
        of the body's mass matrix in (pitch, roll) with this module's sign conventions."""
        return float(-self.inertia_kg_m2[0, 1])

    @property
    def corner_static_load_n(self) -> np.ndarray:
        """(n_corners,) the static suspension load of each corner, 9.8 m_s,i [N]."""
        return GRAVITY_M_PER_S2 * self.corner_sprung_mass_kg

    def axle(self, corner: str) -> Axle:
        """The axle's wheel-station parameters of `corner`."""
        return self.car.axle(corner)

    def corner_index(self, corner: str) -> int:
        """The position of `corner` in `corners` (InputError naming the valid ones)."""
        if corner not in self.corners:
            raise InputError(f"corner {corner!r} is not one of {', '.join(self.corners)}")
        return self.corners.index(corner)

    def corner_quarter_car(self, corner: str) -> QuarterCar:
        """The quarter car `corner` is: its static sprung mass on its axle's wheel station."""
        i = self.corner_index(corner)
        return self.axle(corner).quarter_car(float(self.corner_sprung_mass_kg[i]))


@dataclass(frozen=True)
class CornerSchedule:
    """The mass a corner's controller is scheduled on: the corner's static sprung mass,
    clipped to its axle's design range unless extrapolation was asked for (`clipped` says
    whether that moved it)."""

    corner: str
    corner_mass_kg: float
    scheduled_mass_kg: float
    mass_range: MassRange
    clipped: bool

    @property
    def outside_range(self) -> bool:
        return not self.mass_range.contains(self.corner_mass_kg)

    def warning(self) -> str | None:
        """One line saying what happened to a corner outside its design range, or None."""
        if not self.outside_range:
            return None
        where = f"{self.mass_range.min_kg:g}-{self.mass_range.max_kg:g} kg"
        what = (f"scheduled at {self.scheduled_mass_kg:g} kg (clipped)" if self.clipped else
                "K(alpha) extrapolated there (no guarantee holds)")
        return (f"corner {self.corner}: sprung mass {self.corner_mass_kg:.1f} kg is outside the "
                f"design range {where}: {what}")

    def to_json_dict(self) -> dict[str, Any]:
        return {"corner": self.corner, "corner_mass_kg": self.corner_mass_kg,
                "scheduled_mass_kg": self.scheduled_mass_kg,
                "design_range_kg": [self.mass_range.min_kg, self.mass_range.max_kg],
                "clipped": self.clipped, "outside_range": self.outside_range}


@dataclass(frozen=True)
class WholeCar(VehicleExtras):
    """A half or full car (module doc for the conventions), its design block, its load cases
    and its extras (VehicleExtras: actuator, MuJoCo-only effects, scenario defaults,
    provenance).

    Half car: `roll_inertia_kg_m2`, the tracks and `seat_y_m` are None/0 and unused.
    """

    name: str
    source: str
    kind: str
    sprung_mass_kg: float
    pitch_inertia_kg_m2: float
    cg_to_front_axle_m: float
    cg_to_rear_axle_m: float
    cg_height_m: float
    wheel_radius_m: float
    seat_x_m: float
    front: Axle
    rear: Axle
    design: Design
    roll_inertia_kg_m2: float | None = None
    yaw_inertia_kg_m2: float | None = None
    front_track_m: float | None = None
    rear_track_m: float | None = None
    seat_y_m: float = 0.0
    load_cases: tuple[LoadCase, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ParameterError(f"kind must be one of {', '.join(_KINDS)}, got {self.kind!r}")
        positive = ["sprung_mass_kg", "pitch_inertia_kg_m2", "cg_to_front_axle_m",
                    "cg_to_rear_axle_m", "cg_height_m", "wheel_radius_m"]
        if self.is_full:
            positive += ["roll_inertia_kg_m2", "front_track_m", "rear_track_m"]
        else:
            for name in ("roll_inertia_kg_m2", "front_track_m", "rear_track_m"):
                if getattr(self, name) is not None:
                    raise ParameterError(f"a half car has no roll: {name} must not be given")
            if self.seat_y_m != 0.0 or any(p.y_m != 0.0 for lc in self.load_cases
                                           for p in lc.masses):
                raise ParameterError("a half car has no lateral positions: seat_y_m and every "
                                     "load mass's y_m must be 0")
            if self.front.anti_roll_bar_n_m_per_rad or self.rear.anti_roll_bar_n_m_per_rad:
                raise ParameterError("a half car has no roll: anti_roll_bar_n_m_per_rad must be 0")
        if self.yaw_inertia_kg_m2 is not None:
            positive.append("yaw_inertia_kg_m2")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} must be finite and > 0, got {value!r}")
        for name in ("seat_x_m", "seat_y_m"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(f"{name} must be finite, got {getattr(self, name)!r}")
        if self.cg_height_m <= self.wheel_radius_m:
            raise ParameterError(f"cg_height_m {self.cg_height_m:g} m must be above the wheel "
                                 f"centres (wheel_radius_m {self.wheel_radius_m:g} m)")
        names = [lc.name for lc in self.load_cases]
        if _EMPTY_LOAD_CASE_NAME in names:
            raise ParameterError(f"load case name {_EMPTY_LOAD_CASE_NAME!r} is reserved (nothing "
                                 f"added; it always exists)")
        if len(set(names)) != len(names):
            raise ParameterError(f"load case names must differ, got {names}")
        self._check_extras(f"vehicle {self.name!r}")
        _check_inertia(self.body_inertia_kg_m2, what="the unladen body")
        for lc in (EMPTY_LOAD_CASE, *self.load_cases):
            self.loaded(lc)  # raises if the load case tips the CoM outside the wheels

    @property
    def is_full(self) -> bool:
        return self.kind == "full"

    @property
    def corners(self) -> tuple[str, ...]:
        """The corners in the order of every corner array of the suite."""
        return FULL_CAR_CORNERS if self.is_full else HALF_CAR_CORNERS

    @property
    def wheelbase_m(self) -> float:
        """a + b [m]."""
        return self.cg_to_front_axle_m + self.cg_to_rear_axle_m

    @property
    def body_inertia_kg_m2(self) -> np.ndarray:
        """(3, 3) the unladen body's inertia about its CoM: diag(I_x, I_y, I_z); a half car's
        I_x (unused) is taken equal to I_y."""
        i_y = self.pitch_inertia_kg_m2
        i_x = self.roll_inertia_kg_m2 if self.is_full else i_y
        i_z = self.yaw_inertia_kg_m2 if self.yaw_inertia_kg_m2 is not None else i_y
        return np.diag([i_x, i_y, i_z])

    def axle(self, corner: str) -> Axle:
        """The wheel-station parameters of `corner`'s axle."""
        return self.front if corner.startswith("front") else self.rear

    @property
    def load_case_names(self) -> tuple[str, ...]:
        """"empty" and every load case of the file, in file order."""
        return (_EMPTY_LOAD_CASE_NAME, *(lc.name for lc in self.load_cases))

    def load_case(self, name: str | None) -> LoadCase:
        """The load case called `name` ("empty" or None: nothing added); InputError naming the
        valid ones otherwise."""
        if name is None or name == _EMPTY_LOAD_CASE_NAME:
            return EMPTY_LOAD_CASE
        for lc in self.load_cases:
            if lc.name == name:
                return lc
        raise InputError(f"load case {name!r} is not one of vehicle {self.name!r}'s: "
                         f"{', '.join(self.load_case_names)}")

    @property
    def heaviest_load_case(self) -> LoadCase:
        """The load case with the most added mass (empty when there is none)."""
        return max((EMPTY_LOAD_CASE, *self.load_cases), key=lambda lc: lc.added_mass_kg)

    def loaded(self, load_case: LoadCase = EMPTY_LOAD_CASE) -> LoadedCar:
        """The car with `load_case`: CoM, inertia about it, corner positions and static split
        (module doc). ParameterError if the laden CoM is not strictly inside the wheels."""
        return _loaded(self, load_case)

    def corner_quarter_car(self, corner: str, load_case: LoadCase = EMPTY_LOAD_CASE) -> QuarterCar:
        """The quarter car `corner` is under `load_case` (its static sprung mass)."""
        return self.loaded(load_case).corner_quarter_car(corner)

    def schedule(self, load_case: LoadCase = EMPTY_LOAD_CASE, *,
                 extrapolate: bool = False) -> tuple[CornerSchedule, ...]:
        """Per corner, the mass its controller is scheduled on (see `CornerSchedule`)."""
        loaded = self.loaded(load_case)
        out = []
        for corner, m in zip(self.corners, loaded.corner_sprung_mass_kg, strict=True):
            r = self.design.mass_range(corner.split("_")[0])
            scheduled = float(m) if extrapolate else min(max(float(m), r.min_kg), r.max_kg)
            out.append(CornerSchedule(corner, float(m), scheduled, r,
                                      clipped=scheduled != float(m)))
        return tuple(out)

    def corner_vehicle(self, corner: str) -> Vehicle:
        """The quarter-car `Vehicle` that `corner`'s controller is designed for: its axle's
        wheel station at the unladen corner mass (clipped into the design range), that range
        and the delay bound. Its digest is what a gains file designed for the corner records;
        for the paper-derived cars it is the paper's vehicle (`Vehicle.is_paper`)."""
        if corner not in self.corners:
            raise InputError(f"corner {corner!r} is not one of {', '.join(self.corners)}")
        schedule = self.schedule(EMPTY_LOAD_CASE)[self.corners.index(corner)]
        qc = self.axle(corner).quarter_car(schedule.scheduled_mass_kg)
        return Vehicle(name=f"{self.name} {corner}", source=self.source, car=qc,
                       mass_range=schedule.mass_range, delay_bound_s=self.design.delay_bound_s)

    @property
    def corners_are_paper(self) -> bool:
        """Every corner is the paper's Table 1 quarter car with its design range and delay
        bound: the published gains are designed for every corner."""
        return all(self.corner_vehicle(c).is_paper for c in self.corners)

    @property
    def corner_vehicles(self) -> tuple[Vehicle, ...]:
        """The distinct quarter-car vehicles of the corners (`corner_vehicle`), in corner order."""
        out: dict[str, Vehicle] = {}
        for corner in self.corners:
            v = self.corner_vehicle(corner)
            out.setdefault(v.digest, v)
        return tuple(out.values())

    @property
    def published_gains_note(self) -> str | None:
        """The note every table carries for the paper's published gains on this car: None when
        they are designed for every corner (`corners_are_paper`), else that they are foreign."""
        if self.corners_are_paper:
            return None
        return (f"FOREIGN GAINS: the paper's published gains are designed for its Table 1 "
                f"quarter car, not for the corners of {self.name!r}")


def _check_inertia(inertia: np.ndarray, *, what: str) -> None:
    """A rigid body's inertia: symmetric positive definite with principal moments obeying
    the triangle inequality (MuJoCo refuses anything else)."""
    principal = np.linalg.eigvalsh(inertia)
    if principal[0] <= 0:
        raise ParameterError(f"{what}: the inertia tensor is not positive definite "
                             f"(principal moments {principal.tolist()} kg m^2)")
    if principal[2] > (principal[0] + principal[1]) * (1 + _INERTIA_TRIANGLE_SLACK):
        raise ParameterError(f"{what}: principal moments {', '.join(f'{p:.6g}' for p in principal)} "
                             f"kg m^2 violate the triangle inequality I_1 + I_2 >= I_3 of a "
                             f"rigid body (a yaw inertia of the whole vehicle rather than of the "
                             f"sprung body?)")


def _loaded(car: WholeCar, load_case: LoadCase) -> LoadedCar:
    m0 = car.sprung_mass_kg
    added = load_case.added_mass_kg
    total = m0 + added
    r = np.array([p.position_m for p in load_case.masses]).reshape(-1, 3)
    w = np.array([p.mass_kg for p in load_case.masses])
    shift = (w @ r) / total if added else np.zeros(3)
    inertia = car.body_inertia_kg_m2.copy()
    for m_j, r_j in zip(w, r, strict=True):
        inertia += m_j * (r_j @ r_j * np.eye(3) - np.outer(r_j, r_j))
    inertia -= total * (shift @ shift * np.eye(3) - np.outer(shift, shift))
    where = f"vehicle {car.name!r}, load case {load_case.name!r}"
    _check_inertia(inertia, what=where)
    a = car.cg_to_front_axle_m - shift[0]
    b = car.cg_to_rear_axle_m + shift[0]
    if not (a > 0 and b > 0):
        raise ParameterError(f"{where}: the laden CoM ({shift[0]:+.3f} m) is not between the axles")
    front_share, rear_share = b / (a + b), a / (a + b)
    if car.is_full:
        dy = shift[1]
        tracks = (car.front_track_m, car.front_track_m, car.rear_track_m, car.rear_track_m)
        if not all(abs(dy) < t / 2 for t in tracks):
            raise ParameterError(f"{where}: the laden CoM ({dy:+.3f} m to the left) is not "
                                 f"between the wheels")
        x = np.array([a, a, -b, -b])
        y = np.array([tracks[0] / 2 - dy, -tracks[1] / 2 - dy, tracks[2] / 2 - dy,
                      -tracks[3] / 2 - dy])
        side = np.array([0.5 + dy / tracks[0], 0.5 - dy / tracks[1], 0.5 + dy / tracks[2],
                         0.5 - dy / tracks[3]])
        masses = total * np.array([front_share, front_share, rear_share, rear_share]) * side
    else:
        x = np.array([a, -b])
        y = np.zeros(2)
        masses = total * np.array([front_share, rear_share])
    seat = np.array([car.seat_x_m - shift[0], car.seat_y_m - shift[1]])
    return LoadedCar(car=car, load_case=load_case, sprung_mass_kg=float(total), cg_shift_m=shift,
                     cg_height_m=float(car.cg_height_m + shift[2]), inertia_kg_m2=inertia,
                     corner_x_m=x, corner_y_m=y, corner_sprung_mass_kg=masses, seat_m=seat)


def corner_quarter_car(whole: WholeCar, corner: str,
                       load_case: LoadCase | str | None = None) -> QuarterCar:
    """The quarter car `corner` of `whole` is under `load_case` (a LoadCase, its name, or
    None for the empty car): the corner's static sprung mass (module doc) on its axle's
    suspension and tyre."""
    lc = load_case if isinstance(load_case, LoadCase) else whole.load_case(load_case)
    return whole.corner_quarter_car(corner, lc)


# -- reading ------------------------------------------------------------------------------------

_TOP = {"name", "source", "whole_car", "design", "load_cases", "actuator", "effects", "scenario",
        "provenance"}
_BODY_REQUIRED = {"kind", "sprung_mass_kg", "pitch_inertia_kg_m2", "cg_to_front_axle_m",
                  "cg_to_rear_axle_m", "cg_height_m", "wheel_radius_m", "seat_x_m"}
_BODY_FULL_ONLY = {"roll_inertia_kg_m2", "front_track_m", "rear_track_m", "seat_y_m"}
_BODY_OPTIONAL = {"yaw_inertia_kg_m2"}
_AXLE_REQUIRED = {f.name for f in fields(Axle)} - {"anti_roll_bar_n_m_per_rad"}
_DESIGN = {"front_sprung_mass_range_kg", "rear_sprung_mass_range_kg", "delay_bound_s"}
_LOAD_CASE = {"name", "masses"}
_MASS_REQUIRED = {"mass_kg", "x_m", "z_m"}
_SIGNED = {"seat_x_m", "seat_y_m", "x_m", "y_m", "z_m"}
_ZERO_OK = {"tyre_damping_n_s_per_m", "anti_roll_bar_n_m_per_rad"}
_AXLES_SET = set(_AXLES)


def _unknown(where: str, keys: set[str], known: set[str], *,
             full_only: set[str] | None = None) -> None:
    for key in sorted(keys - known):
        if full_only and key in full_only:
            raise InputError(f"{where}: {key!r} belongs to a full car (kind = \"full\"); a half "
                             f"car has no roll and no lateral positions")
    unknown_keys(where, keys, known)


def _numbers(table: dict, keys: set[str], where: str) -> dict[str, float]:
    """The numbers of `keys` present in `table`: positions signed, the damping of the tyre and
    the anti-roll bar >= 0, everything else > 0."""
    out = {}
    for k in sorted(keys & set(table)):
        zero_ok = k in _ZERO_OK
        out[k] = check_bounds(f"{where} {k}", k, files.number(
            table[k], f"{where} {k}", positive=k not in _SIGNED and not zero_ok,
            nonnegative=zero_ok))
    return out


def _axle(body: dict, axle: str, source: str, *, full: bool) -> Axle:
    where = f"{source} [whole_car.{axle}]"
    table = read_table(body, axle, f"{source} [whole_car]", required=True)
    known = _AXLE_REQUIRED | ({"anti_roll_bar_n_m_per_rad"} if full else set())
    _unknown(where, set(table), known,
             full_only=set() if full else {"anti_roll_bar_n_m_per_rad"})
    missing_keys(where, set(table), _AXLE_REQUIRED)
    try:
        return Axle(**_numbers(table, known, where))
    except ParameterError as exc:
        raise InputError(f"{where}: {exc}") from None


def _load_cases(data: dict, source: str, *, full: bool) -> tuple[LoadCase, ...]:
    raw = data.get("load_cases", [])
    if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
        raise InputError(f"{source}: load_cases must be an array of tables [[load_cases]], "
                         f"got {raw!r}")
    out = []
    for i, entry in enumerate(raw):
        where = f"{source} [[load_cases]] #{i + 1}"
        _unknown(where, set(entry), _LOAD_CASE)
        missing_keys(where, set(entry), _LOAD_CASE)
        name = files.string(entry["name"], f"{where} name")
        if not name.strip():
            raise InputError(f"{where} name must not be empty")
        where = f"{source} [[load_cases]] {name!r}"
        masses = entry["masses"]
        if not isinstance(masses, list) or not masses or not all(isinstance(m, dict) for m in masses):
            raise InputError(f"{where}: masses must be a non-empty array of tables "
                             f"[[load_cases.masses]], got {masses!r}")
        points = []
        for j, m in enumerate(masses):
            at = f"{where} mass #{j + 1}"
            known = _MASS_REQUIRED | ({"y_m"} if full else set())
            _unknown(at, set(m), known, full_only=set() if full else {"y_m"})
            missing_keys(at, set(m), _MASS_REQUIRED | ({"y_m"} if full else set()))
            try:
                points.append(PointMass(**_numbers(m, known, at)))
            except ParameterError as exc:
                raise InputError(f"{at}: {exc}") from None
        out.append(LoadCase(name, tuple(points)))
    return tuple(out)


def whole_car_from_toml(text: str, *, source: str) -> WholeCar:
    """A `WholeCar` from the text of a whole-car file; InputError naming `source`, the table
    and the key for anything wrong."""
    return whole_car_from_tables(parse(text, source), source=source)


def whole_car_from_tables(data: dict, *, source: str) -> WholeCar:
    """A `WholeCar` from the parsed tables of a whole-car file (`whole_car_from_toml`)."""
    name = read_header(data, source, _TOP, foreign_table=QUARTER_CAR_TABLE, foreign=(
        f"{source}: a [{QUARTER_CAR_TABLE}] file, not a whole car (read it with "
        f"designer.vehicles.load)"))
    where = f"{source} [{WHOLE_CAR_TABLE}]"
    body = read_table(data, WHOLE_CAR_TABLE, source, required=True)
    kind = files.string(body.get("kind"), f"{where} kind") if "kind" in body else None
    if kind is None:
        raise InputError(f"{where}: missing key 'kind' (\"half\" or \"full\")")
    if kind not in _KINDS:
        raise InputError(f"{where} kind must be \"half\" or \"full\", got {kind!r}")
    full = kind == "full"
    known = _BODY_REQUIRED | _BODY_OPTIONAL | _AXLES_SET | (_BODY_FULL_ONLY if full else set())
    _unknown(where, set(body), known, full_only=set() if full else _BODY_FULL_ONLY)
    required = _BODY_REQUIRED | (_BODY_FULL_ONLY if full else set())
    missing_keys(where, set(body) - _AXLES_SET, required)
    numbers = _numbers(body, (required | _BODY_OPTIONAL) - {"kind"}, where)
    front, rear = (_axle(body, axle, source, full=full) for axle in _AXLES)

    where = f"{source} [design]"
    design = read_table(data, "design", source, required=True)
    _unknown(where, set(design), _DESIGN)
    missing_keys(where, set(design), _DESIGN)
    ranges = []
    for key in ("front_sprung_mass_range_kg", "rear_sprung_mass_range_kg"):
        ranges.append(read_mass_range(design, key, where))
    delay = files.number(design["delay_bound_s"], f"{where} delay_bound_s", positive=True)

    load_cases = _load_cases(data, source, full=full)
    extras = read_extras(data, source)
    try:
        car = WholeCar(name=name, source=files.string(data["source"], f"{source}: source"),
                       kind=kind, front=front, rear=rear,
                       design=Design(ranges[0], ranges[1], delay), load_cases=load_cases,
                       **numbers, **extras)
    except ParameterError as exc:
        raise InputError(f"{source}: {exc}") from None
    _check_corner_scale(car, where=source)
    return car


def _check_corner_scale(car: WholeCar, *, where: str) -> None:
    """Each axle's quarter car at the ends of its design range and at every corner's static
    mass in every load case passes designer.vehicles.checks' time-scale checks, and the delay bound
    its cap for every one of them; InputError naming `where` and the axle otherwise."""
    for axle in _AXLES:
        r = car.design.mass_range(axle)
        masses = [r.min_kg, r.max_kg]
        for lc in (EMPTY_LOAD_CASE, *car.load_cases):
            loaded = car.loaded(lc)
            masses += [float(m) for c, m in zip(car.corners, loaded.corner_sprung_mass_kg,
                                                 strict=True) if c.startswith(axle)]
        qc = car.axle(axle).quarter_car(r.min_kg)
        at = f"{where} [whole_car.{axle}]"
        check_dynamics(qc, masses, where=at, names={"sprung_mass_kg": "corner sprung mass"})
        check_delay_bound(f"{where} [design] delay_bound_s", car.design.delay_bound_s, qc,
                          MassRange(min(masses), max(masses)))
    _check_body_modes(car, where=where)


def _check_body_modes(car: WholeCar, *, where: str) -> None:
    """The unladen body's pitch (and roll) frequency within designer.vehicles.checks'
    FREQUENCY_BOUNDS_RAD_PER_S: sqrt(sum k x_i^2 / I) on the suspension springs (tyres rigid,
    an upper bound of the coupled mode, held to the upper bound) and on the springs in series
    with the tyres (a lower bound, held to the lower bound); InputError naming the inertia."""
    lo, hi = FREQUENCY_BOUNDS_RAD_PER_S
    loaded = car.loaded(EMPTY_LOAD_CASE)
    axles = [car.axle(c) for c in car.corners]
    springs = np.array([a.suspension_stiffness_n_per_m for a in axles])
    tyres = np.array([a.tyre_stiffness_n_per_m for a in axles])
    series = springs * tyres / (springs + tyres)
    modes = [("pitch_inertia_kg_m2", car.pitch_inertia_kg_m2, loaded.corner_x_m, 0.0)]
    if car.is_full:
        bars = sum(car.axle(a).anti_roll_bar_n_m_per_rad for a in _AXLES)
        modes.append(("roll_inertia_kg_m2", car.roll_inertia_kg_m2, loaded.corner_y_m, bars))
    for key, inertia, arm, bar in modes:
        fast = math.sqrt((float(springs @ arm ** 2) + bar) / inertia)
        slow = math.sqrt(float(series @ arm ** 2) / inertia)
        if not (fast <= hi and slow >= lo):
            raise InputError(f"{where} [whole_car] {key} {inertia:g} kg m^2 puts the body's "
                             f"{key.split('_')[0]} mode near {fast if fast > hi else slow:.3g} "
                             f"rad/s, outside [{lo:g}, {hi:g}] rad/s (the time scales the "
                             f"integrators are built for; {SCALE_MODULE})")
