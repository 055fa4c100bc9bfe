"""Vehicle descriptions: one `load(name_or_path)` reads a preset or a TOML file once and
returns a quarter car (`Vehicle`) or a half or full car (`WholeCar`).

    from designer import vehicles
    car = vehicles.load("ctms-bus")           # a Vehicle
    whole = vehicles.load("paper-full-car")   # a WholeCar

quarter_car (the quarter-car file and `Vehicle`), whole_car (`WholeCar`, its load cases and
corners), checks (what both files share: the readers, the scale the numerics are built for,
the presets in designer/data/vehicles/), loading (`load` and the one-kind loaders).
"""

from designer.vehicles.checks import (
    KEY_BOUNDS,
    MAX_DELAY_RADIANS,
    PRESET_PACKAGE,
    Actuator,
    ScenarioDefaults,
    check_bounds,
    check_delay_bound,
    check_dynamics,
    is_whole_car,
    max_delay_bound_s,
    preset_names,
    unit_of,
    whole_car_preset_names,
)
from designer.vehicles.loading import load, load_vehicle, load_whole_car, vehicle_help, whole_car_of
from designer.vehicles.quarter_car import PAPER_VEHICLE, PAPER_VEHICLE_NAME, Vehicle, vehicle_from_toml
from designer.vehicles.whole_car import (
    EMPTY_LOAD_CASE,
    FULL_CAR_CORNERS,
    HALF_CAR_CORNERS,
    Axle,
    CornerSchedule,
    Design,
    LoadCase,
    LoadedCar,
    PointMass,
    WholeCar,
    corner_quarter_car,
    whole_car_from_toml,
)

__all__ = [
    "load", "Vehicle", "WholeCar", "LoadCase", "LoadedCar", "PointMass", "Axle", "Design",
    "CornerSchedule", "Actuator", "ScenarioDefaults", "PAPER_VEHICLE", "PAPER_VEHICLE_NAME",
    "EMPTY_LOAD_CASE", "FULL_CAR_CORNERS", "HALF_CAR_CORNERS", "PRESET_PACKAGE",
    "preset_names", "whole_car_preset_names", "is_whole_car", "load_vehicle", "load_whole_car",
    "whole_car_of", "vehicle_help", "vehicle_from_toml", "whole_car_from_toml",
    "corner_quarter_car", "KEY_BOUNDS", "MAX_DELAY_RADIANS",
    "check_bounds", "check_delay_bound", "check_dynamics", "max_delay_bound_s", "unit_of",
]
