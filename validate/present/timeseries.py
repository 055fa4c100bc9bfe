"""Time-series export (`--csv FILE` of `validate bump` and `validate random`): every series a
run's recording holds, one row per time step, as plain CSV. Pure functions of computed
results (no I/O; the command writes the bytes atomically, suite.files).

Format: the first line names the columns, the unit the last part of each name (SI: m, m/s,
m/s^2 as m_per_s2, rad, rad/s^2 as rad_per_s2, N as n, kg, s); then one row per step t_k =
k dt, numbers written exactly (each float's shortest round-trip form), "nan" where a series
has no value at that step. Read it with `numpy.genfromtxt(path, delimiter=",", names=True,
deletechars="")` (deletechars keeps the dots) or `pandas.read_csv(path)`.

Columns, parts joined by ".":
  time_s                                  t_k from the start of the run [s]
  road_m                                  (quarter car) the road under the wheel z_r [m]
  {corner}.road_m                         (whole car) the road under that wheel [m]
  {controller}.{model}.{series}           (quarter car) model: mujoco | linear
  {controller}.{model}.{corner}.{series}  (whole car, per corner) model: mujoco | linear, and
                                          on a bump quarter_car_mujoco | quarter_car_linear,
                                          the corner's quarter car it is compared with
  {controller}.{model}.body.{series}      (whole car) heave_m, pitch_rad, roll_rad,
                                          heave_accel_m_per_s2, pitch_accel_rad_per_s2,
                                          roll_accel_rad_per_s2, seat_accel_m_per_s2
A corner's or a quarter car's series: the state x of eq. (2) (suspension_deflection_m,
tyre_deflection_m, sprung_velocity_m_per_s, unsprung_velocity_m_per_s, deviations from
static equilibrium), sprung_accel_m_per_s2, commanded_force_n (u_k) and actuator_force_n (the
force acting at t_k); beyond the paper's loop also applied_delay_s (the age of the command
acting, nan before the first), sprung_mass_kg (the true mass) and, with an estimator,
estimated_mass_kg and scheduling_mass_kg (what K(alpha) was scheduled on). The quantity names
are the JSON's, so max |column| of {controller}.{model}.sprung_accel_m_per_s2 is that
controller's and model's peak in the --json of a bump. MuJoCo - linear is the difference of
two columns.

Random roads: the road the recording shows (road 0, the first of --seed's roads), each run
from its start: a passive run has a longer lead-in than an active one, so its columns go on
after the active ones end (nan there); its RMS window starts later (`lead_in_s` in the JSON).
A scenario with several masses or delays names each run {controller}@{mass}kg@{delay}ms. A
name is kept to letters, digits and _ + @ - (anything else becomes _, and the name gets 8 hex
digits of its SHA-256 so that two cleaned names stay distinct). A controller whose run
diverged has no columns (the table and the JSON say why).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable

import numpy as np

from designer.parameters import STATE_NAMES
from validate.scenarios.bump import BumpResult
from validate.scenarios.random import RandomResult
from validate.scenarios.whole_car import WholeCarBumpResult, WholeCarRandomResult
from validate.sim.trajectory import Trajectory
from validate.sim.whole_car import WholeCarTrajectory

_UNSAFE = re.compile(r"[^A-Za-z0-9_+@-]+")
# The models in the order the recording draws them (MuJoCo first).
MODEL_ORDER = ("mujoco", "linear")
Columns = list[tuple[str, np.ndarray]]
_CHUNK_ROWS = 4096


def column_name(name: str) -> str:
    """A name from a file (a controller's) as one part of a column name."""
    clean = _UNSAFE.sub("_", name)
    if clean == name and clean:
        return name
    return f"{clean}_{hashlib.sha256(name.encode('utf-8', 'surrogatepass')).hexdigest()[:8]}"


def csv_bytes(time_s: np.ndarray, columns: Columns) -> bytes:
    """The CSV of `time_s` and the named columns (ASCII); a column shorter than time_s (a run
    that ended earlier) is nan after its end. Built a chunk of rows at a time: a whole car's
    bump at 1e-4 s is ~225 MB of text, and its rows as Python floats would be 3x the table."""
    n = time_s.size
    table = np.full((n, 1 + len(columns)), np.nan)
    table[:, 0] = time_s
    for j, (_, values) in enumerate(columns, start=1):
        values = np.asarray(values, dtype=float)
        table[:values.size, j] = values
    blocks = [(",".join(["time_s", *(name for name, _ in columns)]) + "\n").encode()]
    for start in range(0, n, _CHUNK_ROWS):
        rows = table[start:start + _CHUNK_ROWS].tolist()
        blocks.append("".join(",".join(map(repr, row)) + "\n" for row in rows).encode())
    return b"".join(blocks)


def _quarter_series(t: Trajectory, loop=None) -> Iterable[tuple[str, np.ndarray]]:
    """A quarter-car trajectory's series (and its extended loop's, given its LoopReport)."""
    yield from zip(STATE_NAMES, t.state.T, strict=True)
    yield "sprung_accel_m_per_s2", t.sprung_accel_m_per_s2
    yield "commanded_force_n", t.commanded_force_n
    yield "actuator_force_n", t.actuator_force_n
    if loop is not None:
        record = loop.record
        yield "applied_delay_s", record.applied_delay_s
        yield "sprung_mass_kg", record.sprung_mass_kg
        if record.estimate_kg is not None:
            yield "estimated_mass_kg", record.estimate_kg
            yield "scheduling_mass_kg", record.scheduling_mass_kg


def _longest(trajectories) -> Trajectory | WholeCarTrajectory | None:
    return max((t for t in trajectories if t is not None), key=lambda t: t.time_s.size,
               default=None)


def _quarter_csv(runs: list[tuple[str, str, Trajectory | None, object]]) -> bytes:
    """runs: (run name, model, trajectory or None, LoopReport or None)."""
    longest = _longest(t for _, _, t, _ in runs)
    if longest is None:
        return b"time_s\n"
    columns: Columns = [("road_m", longest.road_m)]
    for name, model, traj, loop in runs:
        if traj is not None:
            columns += [(f"{column_name(name)}.{model}.{q}", v)
                        for q, v in _quarter_series(traj, loop)]
    return csv_bytes(longest.time_s, columns)


def bump_csv(result: BumpResult) -> bytes:
    """The CSV of a quarter-car `validate bump --csv`."""
    runs = []
    for o in result.outcomes:
        if o.diverged:
            continue
        for model in MODEL_ORDER:
            runs.append((o.controller.name, model, getattr(o, model),
                         getattr(o, f"loop_{model}")))
    return _quarter_csv(runs)


def random_csv(result: RandomResult) -> bytes:
    """The CSV of a quarter-car `validate random --csv`: the kept road of every run."""
    s = result.scenario
    several = len(s.sprung_masses_kg) > 1 or len(s.delays_s) > 1
    runs = []
    for c in s.controllers:
        for mass in s.sprung_masses_kg:
            for delay in s.delays_s:
                name = f"{c.name}@{mass:g}kg@{delay * 1e3:g}ms" if several else c.name
                for model in MODEL_ORDER:
                    traj = result.trajectories.get((c.name, mass, delay, model))
                    case = result.case(c.name, sprung_mass_kg=mass, delay_s=delay, model=model)
                    loop = case.loop[s.keep_road] if case.loop else None
                    runs.append((name, model, traj, loop))
    return _quarter_csv(runs)


def _whole_series(traj: WholeCarTrajectory, prefix: str) -> Columns:
    columns: Columns = []
    for corner in traj.corners:
        columns += [(f"{prefix}.{corner}.{q}", v) for q, v in _quarter_series(traj.corner(corner))]
    body = {"heave_m": traj.heave_m, "pitch_rad": traj.pitch_rad, "roll_rad": traj.roll_rad,
            **traj.body_quantities()}
    columns += [(f"{prefix}.body.{q}", body[q]) for q in
                ("heave_m", "pitch_rad", "roll_rad", "heave_accel_m_per_s2",
                 "pitch_accel_rad_per_s2", "roll_accel_rad_per_s2", "seat_accel_m_per_s2")]
    return columns


def _whole_csv(runs: list[tuple[str, str, WholeCarTrajectory | None, dict[str, Trajectory]]]
               ) -> bytes:
    """runs: (controller name, model, trajectory or None, {corner: its quarter car's
    trajectory on this model})."""
    longest = _longest(t for _, _, t, _ in runs)
    if longest is None:
        return b"time_s\n"
    columns: Columns = [(f"{corner}.road_m", longest.road_m[:, i])
                        for i, corner in enumerate(longest.corners)]
    for name, model, traj, quarter in runs:
        if traj is None:
            continue
        columns += _whole_series(traj, f"{column_name(name)}.{model}")
        for corner, qt in quarter.items():
            columns += [(f"{column_name(name)}.quarter_car_{model}.{corner}.{q}", v)
                        for q, v in _quarter_series(qt)]
    return csv_bytes(longest.time_s, columns)


def whole_car_bump_csv(result: WholeCarBumpResult) -> bytes:
    """The CSV of a whole-car `validate bump --csv`."""
    runs = []
    for o in result.outcomes:
        if o.diverged:
            continue
        for model in MODEL_ORDER:
            quarter = {corner: t for (corner, m), t in o.quarter_trajectories.items()
                       if m == model}
            runs.append((o.controller.name, model, getattr(o, model), quarter))
    return _whole_csv(runs)


def whole_car_random_csv(result: WholeCarRandomResult) -> bytes:
    """The CSV of a whole-car `validate random --csv`: the kept road of every run."""
    return _whole_csv([(c.name, model, result.trajectories.get((c.name, model)), {})
                       for c in result.scenario.controllers for model in MODEL_ORDER])
