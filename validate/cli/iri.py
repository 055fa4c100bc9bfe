"""`validate iri FILE`: the International Roughness Index of a measured profile (ASTM E1926,
validate.analysis.iri), overall and per segment, and its ISO 8608 class with the waviness
fitted and fixed at 2 (validate.analysis.iso8608).

Formats: a CSV or OpenCRG file as validate.sim.profiles reads them (the header states the
units; one track is taken, --track-offset-m), or a `.txt` of two whitespace-separated columns
distance [m] and elevation [m] without a header (the format of the public michalsorel/iri
profiles). Every defect is one line naming the file and what is wrong, before any work."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from suite import cli, files
from suite.errors import EXIT_OK, InputError

_TXT_SUFFIX = ".txt"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate iri`."""
    p.add_argument("file", type=Path, metavar="FILE",
                   help="the profile: CSV ('distance [m],z [mm]' header, validate road's "
                        "format), OpenCRG (.crg) or .txt (two columns, distance and elevation "
                        "in m, no header)")
    p.add_argument("--segment-m", type=float, default=None, metavar="M",
                   help="IRI segment length [m], a whole number of samples (default 100; "
                        "10 and 20 are common)")
    p.add_argument("--track-offset-m", type=float, default=0.0, metavar="Y",
                   help="lateral offset of the track [m] in a CSV or CRG with several "
                        "(default 0, positive to the left)")
    p.add_argument("--fill-nan", choices=("linear", "crg"), default=None,
                   help="fill missing samples (NaN cells) as validate.sim.profiles does; "
                        "without it a profile with any is refused")
    p.add_argument("--json", type=Path, default=None, metavar="OUT",
                   help="also write the IRI per segment and the ISO 8608 fits as JSON")


def _read_txt(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(distance (n,) [m], elevation (n,) [m]) of a two-column text profile: blank lines and
    lines starting with # skipped, every other line exactly two numbers (InputError naming
    the file and line)."""
    from validate.sim.profiles import MAX_PROFILE_BYTES

    text = files.read_text(path, what="road profile", max_bytes=MAX_PROFILE_BYTES)
    text = text.removeprefix("\ufeff")  # a byte order mark is not text
    x, y = [], []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = line.split()
        if len(cells) != 2:
            raise InputError(f"road {path}: line {n} has {len(cells)} cells; a .txt profile is "
                             f"two columns, distance [m] and elevation [m]")
        try:
            a, b = float(cells[0]), float(cells[1])
        except ValueError:
            raise InputError(f"road {path}: line {n}: {line.strip()!r} is not two numbers") \
                from None
        x.append(a)
        y.append(b)
    return np.array(x), np.array(y)


def _read_track(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray, str]:
    """(distance [m], elevation [m], what the file states) of the profile's one track."""
    path = args.file
    if path.suffix.lower() == _TXT_SUFFIX:
        if args.fill_nan is not None:
            raise InputError(f"--fill-nan is for CSV and CRG profiles, not {path}")
        if args.track_offset_m != 0.0:
            raise InputError(f"--track-offset-m: road {path} has one track")
        from validate.sim.profiles import check_grid

        x, y = _read_txt(path)
        check_grid(str(path), x, y[None, :], np.zeros(1))  # the caps of validate road's files
        return x, y, "distance [m], elevation [m] (two columns)"
    from validate.sim.profiles import describe_nan, read_profile

    profile = read_profile(path, fill_nan=args.fill_nan)
    try:
        y = profile.track(args.track_offset_m)
    except InputError as exc:
        raise InputError(f"--track-offset-m: {exc}") from None
    why = describe_nan(profile, y, args.track_offset_m)
    if why is not None:
        raise InputError(why)
    return profile.distance_m, y, profile.units


def run(args: argparse.Namespace) -> int:
    """Check the profile and the output, compute the IRI and the ISO 8608 fits, print them,
    write --json."""
    from validate.analysis import iri, iso8608

    if args.segment_m is not None and not (math.isfinite(args.segment_m) and args.segment_m > 0):
        raise InputError(f"--segment-m must be a finite number > 0, got {args.segment_m!r}")
    if not math.isfinite(args.track_offset_m):
        raise InputError(f"--track-offset-m must be finite, got {args.track_offset_m!r}")
    if args.json is not None:
        files.check_output_file("--json", args.json)
        files.check_distinct({"--json": args.json}, {"FILE": [args.file]})
    x, y, units = _read_track(args)
    try:
        dx = iri.check_profile(x, y, segment_m=args.segment_m, segment_name="--segment-m")
    except InputError as exc:
        raise InputError(f"road {args.file}: {exc}") from None
    result = iri.iri_m_per_km(x, y, segment_m=args.segment_m)
    segment_m = iri.DEFAULT_SEGMENT_M if args.segment_m is None else args.segment_m
    try:
        iso = iso8608.classify(x, y)
        iso_note = None
    except InputError as exc:  # a short profile has an IRI but no PSD to fit
        iso, iso_note = None, str(exc)
    length_m = float(x[-1] - x[0])
    lines = [f"road {args.file}: {length_m:g} m at {dx:g} m ({units}), "
             f"track {args.track_offset_m:g} m",
             f"IRI (ASTM E1926: golden car at 80 km/h, {iri.MOVING_AVERAGE_M * 1e3:g} mm moving "
             f"average, slope over the first {iri.STARTUP_M:g} m as start-up)",
             f"  overall {result.overall_m_per_km:.3f} m/km over {length_m:g} m"]
    if result.segment_m_per_km.size:
        lines.append(f"  {'segment [m]':>17}  IRI [m/km]")
        lines += [f"  {f'{s:g}-{s + segment_m:g}':>17}  {v:10.3f}"
                  for s, v in zip(result.segment_start_m, result.segment_m_per_km, strict=True)]
    else:
        lines.append(f"  no whole segment of {segment_m:g} m")
    if iso is None:
        lines.append(f"ISO 8608: not classified: {iso_note}")
    else:
        lines += [f"ISO 8608 (n0 = {iso8608.REFERENCE_SPATIAL_FREQ_CYCLE_PER_M:g} cycle/m; "
                  f"{iso.settings()})",
                  f"  w fitted: G_d(n0) = {iso.free.g_d_n0_m3 * 1e6:.4g}e-6 m^3, "
                  f"w = {iso.free.waviness:.3f}: class {iso.free.road_class}",
                  f"  w = 2:    G_d(n0) = {iso.fixed.g_d_n0_m3 * 1e6:.4g}e-6 m^3: "
                  f"class {iso.fixed.road_class}"]
    if args.json is not None:
        files.write_json(args.json, {
            "file": str(args.file), "units": units, "track_offset_m": args.track_offset_m,
            "length_m": length_m, "sample_interval_m": dx,
            "iri": {"standard": "ASTM E1926 / World Bank Technical Paper 46",
                    "speed_kmh": 80.0, "moving_average_m": iri.MOVING_AVERAGE_M,
                    "startup_m": iri.STARTUP_M, "overall_m_per_km": result.overall_m_per_km,
                    "segment_m": segment_m,
                    "segment_start_m": result.segment_start_m.tolist(),
                    "segment_m_per_km": result.segment_m_per_km.tolist()},
            "iso8608": iso.to_json_dict() if iso is not None else {"not_classified": iso_note}})
        lines.append(f"written {args.json}")
    cli.echo("\n".join(lines))
    return EXIT_OK


COMMAND = cli.Command(
    "iri", "the International Roughness Index (ASTM E1926) of a measured profile, overall and "
           "per segment, and its ISO 8608 class (w fitted and w = 2)",
    add_arguments, run,
    description="Reads a longitudinal profile (CSV, OpenCRG or a two-column .txt), computes "
                "the IRI of ASTM E1926 / World Bank Technical Paper 46 (the golden car at "
                "80 km/h over the profile smoothed by a 250 mm moving average, the start-up "
                "slope over the first 11 m) overall and per segment, and the ISO 8608 class "
                "from the Welch PSD of elevation, fitted with the waviness free and fixed at "
                "2. Exit 0 done, 2 bad input (the file named and what is wrong), 3 --json "
                "could not be written.")
