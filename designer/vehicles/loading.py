"""Loading a vehicle by preset name or file path: `load` reads and parses a file once and
returns what it describes, a quarter car (`Vehicle`) or a half or full car (`WholeCar`); the
other loaders are for callers that take one kind only and refuse the other in one line."""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

from designer.vehicles.checks import (
    is_whole_car,
    parse,
    preset_names,
    preset_tables,
    whole_car_preset_names,
)
from designer.vehicles.quarter_car import PAPER_VEHICLE, PAPER_VEHICLE_NAME, Vehicle, vehicle_from_tables
from designer.vehicles.whole_car import WholeCar, whole_car_from_tables
from suite import files
from suite.errors import InputError


@functools.cache
def _preset(name: str) -> Vehicle | WholeCar:
    """The preset `name` (one of `preset_tables`), built once per process (both kinds are
    frozen)."""
    if name == PAPER_VEHICLE_NAME:
        return PAPER_VEHICLE
    return _from_tables(preset_tables()[name], f"vehicle preset {name!r}")


def _from_tables(data: dict, source: str) -> Vehicle | WholeCar:
    """What the parsed tables of a vehicle file describe: a whole car or a quarter car."""
    return whole_car_from_tables(data, source=source) if is_whole_car(data) \
        else vehicle_from_tables(data, source=source)


def _file_tables(name_or_path: str | os.PathLike, *, presets: str) -> tuple[dict, str]:
    """The parsed tables of a vehicle file and the source its messages name; InputError when
    the name is neither one of `presets` (the kind the caller takes) nor a file."""
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        raise InputError(f"--vehicle {str(name_or_path)!r} is neither {presets} nor a vehicle file")
    source = f"vehicle file {str(path)!r}"
    return parse(files.read_text(path, what="vehicle file"), source), source


def load(name_or_path: str | os.PathLike | None = None) -> Vehicle | WholeCar:
    """A preset by name (a str) or a vehicle file by path, parsed once: a `WholeCar` for a
    file with a [whole_car] table, else a quarter-car `Vehicle`; None is the paper's vehicle.
    InputError naming the file, the table and the key for anything wrong."""
    if name_or_path is None:
        return PAPER_VEHICLE
    if isinstance(name_or_path, str) and name_or_path in preset_tables():
        return _preset(name_or_path)
    return _from_tables(*_file_tables(name_or_path,
                                      presets=f"a preset ({', '.join(preset_tables())})"))


def load_vehicle(name_or_path: str | None) -> Vehicle:
    """A quarter-car preset by name, or a quarter-car file by path; None is the paper's
    vehicle. A whole car is refused in one line (this command takes a quarter car)."""
    if name_or_path is None or name_or_path == PAPER_VEHICLE_NAME:
        return PAPER_VEHICLE
    if name_or_path in preset_names():
        return _preset(name_or_path)
    if name_or_path in whole_car_preset_names():
        raise InputError(f"vehicle {name_or_path!r} is a whole car: this command takes a quarter "
                         f"car (validate bump, random and road and designer certify take a whole car)")
    data, source = _file_tables(name_or_path, presets=f"a preset ({', '.join(preset_names())})")
    return vehicle_from_tables(data, source=source)


def load_whole_car(name_or_path: str | os.PathLike) -> WholeCar:
    """A whole-car preset by name, or a whole-car file by path (InputError otherwise)."""
    name = str(name_or_path)
    if name in whole_car_preset_names():
        return _preset(name)
    data, source = _file_tables(
        name_or_path, presets=f"a whole-car preset ({', '.join(whole_car_preset_names())})")
    return whole_car_from_tables(data, source=source)


def whole_car_of(value: Any) -> WholeCar | None:
    """The vehicle `value` names as a `WholeCar` when it is one (a WholeCar, a whole-car
    preset name, or the path of a TOML file with a [whole_car] table), else None (a quarter
    car, or something its reader will refuse). InputError for a whole-car file that is wrong."""
    if isinstance(value, WholeCar):
        return value
    if not isinstance(value, str | os.PathLike):
        return None
    name = os.fspath(value)
    if isinstance(name, str) and name in whole_car_preset_names():
        return _preset(name)
    path = Path(name)
    if path.suffix != ".toml" or not path.is_file():
        return None
    source = f"vehicle file {str(path)!r}"
    text = files.read_text(path, what="vehicle file")
    try:
        data = parse(text, source)
    except InputError:
        return None  # not TOML: the quarter-car reader reports it
    return whole_car_from_tables(data, source=source) if is_whole_car(data) else None


def vehicle_help() -> str:
    """What --vehicle accepts on the commands that take a whole car too, for their help."""
    return (f"a quarter-car preset ({', '.join(preset_names())}), a whole car for bump and "
            f"random ({', '.join(whole_car_preset_names())}), or a vehicle TOML file")
