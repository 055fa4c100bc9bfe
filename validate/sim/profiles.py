"""Measured road profiles: a plain CSV or an ASAM OpenCRG file as elevation per track.

A `RoadProfile` is elevation [m] on tracks at lateral offsets [m] (positive to the left,
looking along the road, as OpenCRG's v), sampled at distances [m] along the road. Between
samples the surface is bilinear: linear in distance along a track (the suite's road
convention: the road velocity is constant over each step) and linear across tracks (as
OpenCRG evaluates its grid). `read_profile` reads either format; every defect of a file is a
`RoadError` naming the file and what is wrong (exit 2 on the command line).

CSV (`read_csv`): comma-separated, `#` lines before the header are comments. The header
names every column with its unit in brackets, and a cell without a unit is refused:

    distance [m],z [mm]                      one track, at lateral offset 0
    distance [m],z@0.75m [m],z@-0.75m [m]    tracks 0.75 m left and right of the centre line

The first column is the distance along the road (unit m or km), strictly increasing; every
further column is a track `z` or `z@Y m` (Y its lateral offset [m], positive to the left),
elevation in m or mm. An empty cell or `nan` is a missing sample (NaN).

OpenCRG (`_read_crg`, through the optional `pyopencrg`, `pip install .[roads]`): the file is
read with pyopencrg's consistency checks, and OpenCRG's modifiers (the file's
$ROAD_CRG_MODS, or OpenCRG's defaults without one) are applied as OpenCRG does
(`CrgRoad.apply_mods()`): without them a reader differs from OpenCRG's own C library by the
reference line's start position (a constant 2.13 m in elevation on ASAM's belgian_block.crg).
A file that pyopencrg reads only with a warning (a truncated text file still reads: its
header's u range then gives more cross sections than the rows) is refused as damaged.
Elevation is taken on the grid's cross sections u and long sections v, reference line
elevation and banking included; distance is u along the reference line.

Missing samples. OpenCRG's default modifier fills NaN cells with the last valid value of
their cross section; this module keeps them NaN unless a fill is asked for (`FILLS`):
"linear" interpolates each track linearly in distance between its nearest valid samples
(holding the first/last valid value before/after them); "crg" (OpenCRG files only) is
OpenCRG's own NaN modifier. A run refuses a track it uses that still has NaN.

What a file can make this module do: read that one file, nothing else. Before it is parsed
the file must be a regular file (a FIFO or a device would block or never end) of at most
MAX_PROFILE_BYTES; an OpenCRG file that refers to another file ($ROAD_CRG_FILE) is refused
(give the data file itself). After parsing, every number is bounded: at most MAX_SAMPLES
samples along and _MAX_GRID_CELLS cells in all, distances within _MAX_DISTANCE_M, lateral
offsets within _MAX_OFFSET_M, elevations (after OpenCRG's modifiers) within _MAX_ELEVATION_M,
so that a run's work and its arithmetic stay bounded (validate.sim.budget caps the steps).
A CSV may start with a UTF-8 byte order mark and end its lines in CRLF.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from suite import files
from validate.errors import RoadError

#: Fills of missing samples (module docstring).
FILLS = ("linear", "crg")
#: Units of the CSV header, as SI factors.
_DISTANCE_UNITS = {"m": 1.0, "km": 1e3}
_ELEVATION_UNITS = {"m": 1.0, "mm": 1e-3}
#: A sample grid is uniform when every distance lies within this fraction of a step of
#: x_0 + i dx (float rounding of printed distances is ~1e-10 of a step; a gap or a repeated
#: row is a whole step).
_UNIFORM_RTOL = 1e-6
#: A lateral offset within this distance [m] of a track is that track (float rounding).
_LATERAL_ATOL_M = 1e-9
#: The start of a run a profile's numbers leave out [s] (validate.scenarios.road): the car
#: starts at rest as if from a flat road, and that start fades with the slowest closed-loop
#: mode: the passive body mode (damping ratio 0.19 at 1.2 Hz on the paper's car) by e^-1.4 in
#: 1 s, the published active gains' slowest mode far faster (validate.scenarios.random: 1 s
#: leaves 3e-5 of a random road's RMS). Long enough for both, short enough for a short scan.
DEFAULT_LEAD_IN_S = 1.0
#: Caps on a profile file (module docstring). 64 MiB holds a 0.25 m scan of some 500 km as
#: CSV; 2e6 samples a 25 mm scan of 50 km; the magnitudes are far beyond any road on Earth
#: and far inside float range, so differences and squares of them stay finite.
MAX_PROFILE_BYTES = 64 << 20
MAX_SAMPLES = 2_000_000
_MAX_GRID_CELLS = 20_000_000
_MAX_DISTANCE_M = 1e7
_MAX_OFFSET_M = 1e3
_MAX_ELEVATION_M = 1e4

_CELL = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*\[\s*(?P<unit>[^\[\]]*?)\s*\]\s*$")
_TRACK = re.compile(r"^z(?:@(?P<offset>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*m)?$")


@dataclass(frozen=True)
class RoadProfile:
    """Elevation on tracks: distance_m (n,) strictly increasing [m], offsets_m (k,) the
    tracks' lateral offsets [m] (increasing, positive to the left), elevation_m (k, n) [m]
    (NaN: missing). source: the file; units: what its header or format stated."""

    distance_m: np.ndarray
    offsets_m: np.ndarray
    elevation_m: np.ndarray
    source: str
    units: str
    format: str

    @property
    def length_m(self) -> float:
        return float(self.distance_m[-1] - self.distance_m[0])

    @property
    def sample_interval_m(self) -> float | None:
        """The distance between samples [m] when they are uniform (_UNIFORM_RTOL), else None."""
        x = self.distance_m
        dx = (x[-1] - x[0]) / (x.size - 1)
        uniform = np.abs(x - (x[0] + np.arange(x.size) * dx)) <= _UNIFORM_RTOL * dx
        return float(dx) if bool(np.all(uniform)) else None

    def track(self, offset_m: float) -> np.ndarray:
        """Elevation (n,) [m] at lateral offset `offset_m` [m]: a track, or linear between
        the two tracks around it; RoadError outside the tracks' lateral range."""
        v = self.offsets_m
        lo, hi = float(v[0]), float(v[-1])
        if not (math.isfinite(offset_m) and lo - _LATERAL_ATOL_M <= offset_m <= hi + _LATERAL_ATOL_M):
            where = (f"one track at {lo:g} m" if v.size == 1
                     else f"tracks from {lo:g} m to {hi:g} m")
            raise RoadError(f"road {self.source}: no track at lateral offset {offset_m:g} m "
                            f"(the file has {where}; positive is left)")
        near = int(np.argmin(np.abs(v - offset_m)))
        if abs(v[near] - offset_m) <= _LATERAL_ATOL_M:
            return self.elevation_m[near]
        j = int(np.searchsorted(v, offset_m))
        w = (offset_m - v[j - 1]) / (v[j] - v[j - 1])
        return (1.0 - w) * self.elevation_m[j - 1] + w * self.elevation_m[j]

    def filled(self, fill: str) -> RoadProfile:
        """The profile with every track's NaN filled "linear"ly in distance (module doc)."""
        if fill != "linear":
            raise RoadError(f"road {self.source}: fill {fill!r} is not a fill of a profile "
                            f"(linear)")
        z = np.array(self.elevation_m, dtype=float)
        for i, row in enumerate(z):
            bad = np.isnan(row)
            if bad.all():
                raise RoadError(f"road {self.source}: the track at {self.offsets_m[i]:g} m has "
                                f"no valid sample to fill from")
            if bad.any():
                row[bad] = np.interp(self.distance_m[bad], self.distance_m[~bad], row[~bad])
        return replace(self, elevation_m=z)


def describe_nan(profile: RoadProfile, values: np.ndarray, offset_m: float) -> str | None:
    """Why a track's values (n,) cannot run (how many NaN and where the first is), or None."""
    bad = np.isnan(values)
    if not bad.any():
        return None
    first = float(profile.distance_m[np.argmax(bad)])
    return (f"road {profile.source}: {int(bad.sum())} of {bad.size} samples "
            f"({100.0 * bad.mean():.1f} %) at lateral offset {offset_m:g} m are missing (NaN), "
            f"the first at distance {first:g} m; give --fill-nan linear (fill_nan='linear'"
            f"{', or crg' if profile.format == 'crg' else ''}) to fill them")


def _read_bytes(path: str | Path) -> bytes:
    """The file's bytes: a regular file within MAX_PROFILE_BYTES (RoadError naming it)."""
    return files.read_bytes(path, what="road profile", max_bytes=MAX_PROFILE_BYTES,
                            error=RoadError)


def _check_samples(source: str, samples: int, cells: int) -> None:
    if samples > MAX_SAMPLES:
        raise RoadError(f"road {source}: {samples} samples along the road, over the cap of "
                        f"{MAX_SAMPLES}")
    if cells > _MAX_GRID_CELLS:
        raise RoadError(f"road {source}: {cells} elevation cells, over the cap of "
                        f"{_MAX_GRID_CELLS}")


def check_grid(source: str, distance_m: np.ndarray, elevation_m: np.ndarray,
               offsets_m: np.ndarray) -> None:
    """RoadError naming `source` unless the samples are within the caps (module docstring)
    and the distance strictly increases: distance_m (n,), elevation_m (k, n), offsets_m (k,)."""
    if distance_m.size < 2:
        raise RoadError(f"road {source}: {distance_m.size} sample(s); a profile needs at least 2")
    _check_samples(source, distance_m.size, elevation_m.size)
    bad = ~(np.abs(distance_m) <= _MAX_DISTANCE_M)
    if bad.any():
        i = int(np.argmax(bad))
        raise RoadError(f"road {source}: distance of sample {i + 1} is {float(distance_m[i])!r} "
                        f"m, beyond the cap of +/-{_MAX_DISTANCE_M:g} m")
    bad = ~(np.abs(offsets_m) <= _MAX_OFFSET_M)
    if bad.any():
        raise RoadError(f"road {source}: a track's lateral offset is "
                        f"{float(offsets_m[np.argmax(bad)])!r} m, beyond the cap of "
                        f"+/-{_MAX_OFFSET_M:g} m")
    steps = np.diff(distance_m)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise RoadError(f"road {source}: distance is not increasing: {distance_m[i]:g} m then "
                        f"{distance_m[i + 1]:g} m (samples {i + 1} and {i + 2})")
    big = np.abs(elevation_m) > _MAX_ELEVATION_M  # NaN (missing) compares False
    if big.any():
        k, i = (int(a[0]) for a in np.nonzero(big))
        raise RoadError(f"road {source}: elevation {float(elevation_m[k, i])!r} m at distance "
                        f"{float(distance_m[i]):g} m is beyond the cap of +/-"
                        f"{_MAX_ELEVATION_M:g} m")


def _header_cell(source: str, text: str, column: int) -> tuple[str, str]:
    m = _CELL.match(text)
    if m is None or not m.group("unit"):
        raise RoadError(f"road {source}: header column {column} {text.strip()!r} states no unit "
                        f"in brackets (e.g. 'distance [m]', 'z [mm]')")
    return m.group("name"), m.group("unit")


def read_csv(path: str | Path) -> RoadProfile:
    """A CSV profile (module docstring), every cell checked (RoadError naming the file)."""
    source = str(path)
    try:
        text = _read_bytes(path).decode("utf-8-sig")  # a byte order mark is not text
    except UnicodeDecodeError as exc:
        raise RoadError(f"road {source}: not UTF-8 text (byte {exc.start})") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise RoadError(f"road {source}: no header (e.g. 'distance [m],z [mm]')")
    _check_samples(source, len(lines) - 1, 0)  # counted before any cell is parsed
    rows = list(csv.reader([line for _, line in lines]))
    header = rows[0]
    if len(header) < 2:
        raise RoadError(f"road {source}: the header has {len(header)} column; it needs distance "
                        f"and at least one track, comma-separated (e.g. 'distance [m],z [mm]')")
    name, unit = _header_cell(source, header[0], 1)
    if name != "distance" or unit not in _DISTANCE_UNITS:
        raise RoadError(f"road {source}: header column 1 must be 'distance [m]' or "
                        f"'distance [km]', got {header[0].strip()!r}")
    scale_x = _DISTANCE_UNITS[unit]
    offsets, scales, stated = [], [], [f"distance [{unit}]"]
    for c, cell in enumerate(header[1:], 2):
        name, unit = _header_cell(source, cell, c)
        track = _TRACK.match(name.replace(" ", ""))
        if track is None or unit not in _ELEVATION_UNITS:
            raise RoadError(f"road {source}: header column {c} {cell.strip()!r} is not a track: "
                            f"'z [m]', 'z [mm]' or 'z@Y m [m]' (Y the lateral offset [m])")
        offsets.append(float(track.group("offset") or 0.0))
        scales.append(_ELEVATION_UNITS[unit])
        stated.append(cell.strip())
    if len(set(offsets)) != len(offsets):
        raise RoadError(f"road {source}: two tracks at the same lateral offset")
    _check_samples(source, len(rows) - 1, (len(rows) - 1) * (len(header) - 1))
    data = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:]):
        n = lines[r + 1][0]
        if len(row) != len(header):
            raise RoadError(f"road {source}: line {n} has {len(row)} cells, the header "
                            f"{len(header)} (a truncated or damaged file?)")
        for c, cell in enumerate(row):
            cell = cell.strip()
            try:
                data[r, c] = math.nan if cell == "" and c > 0 else float(cell)
            except ValueError:
                raise RoadError(f"road {source}: line {n} column {c + 1}: {cell!r} is not a "
                                f"number") from None
    distance = data[:, 0] * scale_x
    order = np.argsort(offsets)
    elevation = (data[:, 1:] * np.array(scales)).T[order]
    check_grid(source, distance, elevation, np.array(offsets)[order])
    return RoadProfile(distance, np.array(offsets)[order], elevation, source,
                       ", ".join(stated), "csv")


def _read_crg(path: str | Path, *, fill_nan: str | None = None) -> RoadProfile:
    """An OpenCRG file through pyopencrg, checked, with OpenCRG's modifiers applied (module
    docstring); NaN cells stay NaN unless `fill_nan` is "linear" or "crg"."""
    source = str(path)
    try:
        import pyopencrg
    except ImportError:
        raise RoadError(f"road {source}: reading OpenCRG needs the optional package pyopencrg "
                        f"(pip install 'suspension-validation[roads]')") from None
    header = _read_bytes(path).split(b"\n$$$$", 1)[0]  # the data may be binary
    if re.search(rb"^\s*\$ROAD_CRG_FILE\b", header, re.IGNORECASE | re.MULTILINE):
        raise RoadError(f"road {source}: refers to another file ($ROAD_CRG_FILE); a road "
                        f"file is read alone: give the data file itself")
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the checks that matter raise; notes are not errors
            raw = pyopencrg.read(str(path), apply_mods=False, check=True)
    except pyopencrg.CrgCheckError as exc:
        problems = "; ".join(str(e) for e in getattr(exc.report, "errors", ()) or [exc])
        raise RoadError(f"road {source}: damaged OpenCRG file ({problems})") from None
    except Exception as exc:  # noqa: BLE001 - any failure of a foreign reader is a bad file
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise RoadError(f"road {source}: not a readable OpenCRG file ({first})") from None
    # A text file cut at a line boundary still reads; what it read warns (a header u range
    # the rows do not reach, a half row read as NaN, a value read as other than written).
    warned = list(getattr(raw, "read_warnings", ()) or ())
    if warned:
        raise RoadError(f"road {source}: damaged OpenCRG file ({'; '.join(warned)})")
    _check_samples(source, np.shape(raw.z)[0], int(np.size(raw.z)))  # before the grid is evaluated
    missing = np.isnan(np.asarray(raw.z, dtype=float))
    if fill_nan == "linear" and missing.any():
        z = np.array(raw.z, dtype=float)
        u = np.asarray(raw.u, dtype=float)
        for j in range(z.shape[1]):
            bad = missing[:, j]
            if bad.all():
                raise RoadError(f"road {source}: long section {j + 1} has no valid sample")
            z[bad, j] = np.interp(u[bad], u[~bad], z[~bad, j])
        raw = raw.copy()
        raw.z = z
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        road = raw.apply_mods()
    u = np.asarray(road.u, dtype=float)
    v = np.asarray(road.v, dtype=float)
    elevation = np.asarray(road.uv_to_z(u[:, None], v[None, :]), dtype=float).T
    if fill_nan is None:
        elevation[missing.T] = np.nan  # OpenCRG's default NaN modifier is a fill: not asked
    order = np.argsort(v)
    check_grid(source, u, elevation, v)
    return RoadProfile(u, v[order], elevation[order], source,
                       "distance u [m], elevation [m] (OpenCRG, modifiers applied)", "crg")


def read_profile(path: str | Path, *, fill_nan: str | None = None) -> RoadProfile:
    """A profile of either format by its suffix (.crg: OpenCRG, else CSV), NaN cells filled
    as `fill_nan` asks (None: kept; FILLS)."""
    if fill_nan is not None and fill_nan not in FILLS:
        raise RoadError(f"fill_nan must be one of {', '.join(FILLS)} or None, got {fill_nan!r}")
    if Path(path).suffix.lower() == ".crg":
        return _read_crg(path, fill_nan=fill_nan)
    if fill_nan == "crg":
        raise RoadError(f"road {path}: the crg fill is OpenCRG's own modifier, for .crg files "
                        f"(use linear)")
    profile = read_csv(path)
    return profile.filled(fill_nan) if fill_nan else profile
