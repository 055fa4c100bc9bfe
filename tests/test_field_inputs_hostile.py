"""Issue 17's classes on the field inputs of issue 20: `validate road FILE`, `validate iri FILE`
and an FMU controller, tried as a hostile script would. Every case runs the real command
in-process (validate.cli.main / designer.cli.main) on real files in tmp_path and checks how it
ends: one line on stderr, exit 2, naming the file or option and what is wrong, before any
work, and nothing written (test_hostile.py and test_safe_outputs.py try the older commands).

Refusals only, apart from one short run that writes a default recording: the file is fast."""

import os
import re
from pathlib import Path

import pytest
from cli_run import one_line_error, run

from validate.sim import profiles

DATA = Path(__file__).resolve().parent / "data" / "roads"
CRG = (DATA / "handmade_straight.crg").read_text(encoding="latin-1")

#: A passive quarter car over a 20 m profile at 36 km/h: 0.1 m samples are 10 steps apart.
ROAD = ["road", "--speed-kmh", "36", "--mass", "256", "--controller", "passive"]
QUIET = [*ROAD, "--no-recording"]


def _rows(n=201, dx=0.1, cell=lambda i: f"{(i % 7) * 0.5:g}"):
    return "".join(f"{i * dx:.6g},{cell(i)}\n" for i in range(n))


GOOD = "distance [m],z [mm]\n" + _rows()


@pytest.fixture
def write(tmp_path):
    def make(content, name="road.csv"):
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8", newline="")
        return path
    return make


def _refused(prog, argv, capsys, *needles):
    code, out, err = run(prog, argv, capsys)
    line = one_line_error(code, err, *needles)
    assert "Traceback" not in err and out == ""
    return line


# -- every input file and number checked before the work --------------------------------------

BAD_CSV = {
    "empty": ("", "no header"),
    "binary garbage": (bytes(range(256)) * 16, "not UTF-8"),
    "NUL in a cell": ("distance [m],z [mm]\n0,\x00\n0.1,0\n", "line 2 column 2"),
    "tab-separated": (GOOD.replace(",", "\t"), "comma-separated"),
    "distance in feet": ("distance [ft],z [mm]\n" + _rows(), "distance [ft]"),
    "elevation in feet": ("distance [m],z [ft]\n" + _rows(), "z [ft]"),
    "elevation in inches": ("distance [m],z [in]\n" + _rows(), "z [in]"),
    "no unit": ("distance [m],z\n" + _rows(), "states no unit"),
    "two tracks at one offset": ("distance [m],z [mm],z [mm]\n" + _rows(cell=lambda i: "1,2"),
                                 "same lateral offset"),
    "distance twice": ("distance [m],distance [m]\n" + _rows(), "is not a track"),
    "header only": ("distance [m],z [m]\n", "at least 2"),
    "a 400-digit elevation": ("distance [m],z [mm]\n" + _rows(cell=lambda i: "9" * 400),
                              "beyond the cap"),
    "elevation 1e308": ("distance [m],z [m]\n" + _rows(cell=lambda i: "1e308" if i == 5 else "0"),
                        "elevation 1e+308 m at distance 0.5 m is beyond the cap"),
    "elevation inf": ("distance [m],z [m]\n" + _rows(cell=lambda i: "inf" if i == 5 else "0"),
                      "beyond the cap"),
    "elevation 1e5 mm (100 m) passes, 1e8 mm does not":
        ("distance [m],z [mm]\n" + _rows(cell=lambda i: "1e8" if i == 9 else "1e5"),
         "elevation 100000.0 m at distance 0.9 m"),
    "distance NaN": ("distance [m],z [m]\n" + "".join(
        f"{'nan' if i == 5 else i * 0.1},0\n" for i in range(201)), "sample 6 is nan"),
    "distance 1e308": ("distance [m],z [m]\n0,0\n1e308,0\n", "beyond the cap"),
    "spacing 1e300 m": ("distance [m],z [m]\n" + _rows(n=5, dx=1e300, cell=lambda i: "0"),
                        "beyond the cap"),
    "distance in km beyond the cap": ("distance [km],z [m]\n0,0\n1e5,0\n", "beyond the cap"),
    "decreasing distance": ("distance [m],z [m]\n" + _rows(dx=-0.1, cell=lambda i: "0"),
                            "not increasing"),
    "a repeated row": ("distance [m],z [m]\n0,0\n0.1,0\n0.1,0\n0.2,0\n", "not increasing"),
    "lateral offset 1e400": ("distance [m],z@1e400m [m]\n" + _rows(), "lateral offset is inf"),
    "lateral offset NaN": ("distance [m],z@nanm [m]\n" + _rows(), "is not a track"),
    "a truncated last line": (GOOD + "20.1", "has 1 cells"),
    "hex floats": ("distance [m],z [m]\n" + _rows(cell=lambda i: "0x10"), "not a number"),
}


@pytest.mark.parametrize("prog", ["road", "iri"])
@pytest.mark.parametrize("case", list(BAD_CSV), ids=list(BAD_CSV))
def test_a_bad_profile_file_is_one_line_naming_it(case, prog, write, capsys):
    content, reason = BAD_CSV[case]
    path = write(content)
    argv = [*QUIET, str(path)] if prog == "road" else ["iri", str(path)]
    line = _refused("validate", argv, capsys, str(path), reason)
    assert line.startswith(f"validate {prog}: error: ")


def _not_a_file(kind, tmp_path):
    if kind == "a FIFO":  # would block in open() until a writer came
        os.mkfifo(tmp_path / "fifo.csv")
        return tmp_path / "fifo.csv", "not a regular file"
    if kind == "a device":  # /dev/zero never ends; it is only read, never written
        return Path("/dev/zero"), "not a regular file"
    if kind == "a folder":
        (tmp_path / "dir.csv").mkdir()
        return tmp_path / "dir.csv", "not a regular file"
    if kind == "missing":
        return tmp_path / "missing.csv", "No such file"
    if kind == "over the size cap":  # sparse: costs nothing to make, refused by its size
        path = tmp_path / "huge.csv"
        with open(path, "wb") as fh:
            fh.truncate(profiles.MAX_PROFILE_BYTES + 1)
        return path, f"over the cap of {profiles.MAX_PROFILE_BYTES} bytes"
    raise AssertionError(kind)


@pytest.mark.parametrize("suffix", [".csv", ".crg", ".txt"])
@pytest.mark.parametrize("kind", ["a FIFO", "a device", "a folder", "missing",
                                  "over the size cap"])
def test_a_profile_that_is_not_a_regular_file_is_refused_without_reading_it(
        kind, suffix, tmp_path, capsys):
    path, reason = _not_a_file(kind, tmp_path)
    if path.suffix != suffix:
        if kind == "a device":
            pytest.skip("one device name")
        new = path.with_suffix(suffix)
        if path.exists() or path.is_symlink():
            path.rename(new)
        path = new
    for argv in ([*QUIET, str(path)], ["iri", str(path)]):
        if suffix == ".txt" and argv[0] == "road":
            continue  # .txt is validate iri's format only
        _refused("validate", argv, capsys, str(path), reason)  # every reader: suite.files


def test_more_samples_than_the_cap_are_refused_before_they_are_parsed(write, capsys):
    n = profiles.MAX_SAMPLES + 1
    path = write("distance [m],z [m]\n" + "0,0\n" * n)  # refused by its count, not its values
    _refused("validate", ["iri", str(path)], capsys, f"{n} samples along the road, over the cap")


def test_a_byte_order_mark_and_crlf_lines_read_as_the_plain_file(write, capsys):
    plain = write(GOOD, "plain.csv")
    code, expected, err = run("validate", ["iri", str(plain)], capsys)
    assert code == 0, err
    for name, text in [("bom.csv", "\ufeff" + GOOD), ("crlf.csv", GOOD.replace("\n", "\r\n")),
                       ("both.csv", "\ufeff" + GOOD.replace("\n", "\r\n"))]:
        code, out, err = run("validate", ["iri", str(write(text, name))], capsys)
        assert code == 0, err
        assert out.replace(name, "plain.csv") == expected


# -- OpenCRG: the header is data, never a pointer elsewhere ----------------------------------


def _crg(write, name, old, new):
    assert old in CRG, old
    return write(CRG.replace(old, new, 1), name)


BAD_CRG = {
    "a reference to another file": (
        "$ROAD_CRG ", "$ROAD_CRG_FILE\nREFERENCE = /etc/passwd\n$\n$ROAD_CRG ",
        "refers to another file ($ROAD_CRG_FILE)"),
    "a lower-case reference": (
        "$ROAD_CRG ", "$road_crg_file\nREFERENCE = ../../x.crg\n$\n$ROAD_CRG ",
        "refers to another file"),
    "a modifier lifting the road by 1e308 m": (
        "$ROAD_CRG ", "$ROAD_CRG_MODS\nREFLINE_OFFSET_Z = 1e308\n$\n$ROAD_CRG ",
        "beyond the cap"),
    "an elevation of 1e99 m": (
        " 0.0000000 0.0000000 0.0111111 0.0111111 0.0111111",
        " 0.0000000 0.0000000 9.999E+99 0.0111111 0.0111111", "beyond the cap"),
    "a header u range of 1e15 cross sections": (
        "REFERENCE_LINE_END_U     = 22.0", "REFERENCE_LINE_END_U     = 1e15", "damaged"),
    "a 400-digit end of the reference line": (
        "REFERENCE_LINE_END_U     = 22.0", "REFERENCE_LINE_END_U     = " + "9" * 400,
        "not a readable OpenCRG file"),
    "a lateral increment of 1e-12 m (a huge grid)": (
        "LONG_SECTION_V_INCREMENT = 0.50", "LONG_SECTION_V_INCREMENT = 1e-12", "damaged"),
    "a NaN lateral bound": (
        "LONG_SECTION_V_RIGHT     =-1.50", "LONG_SECTION_V_RIGHT     =nan", "damaged"),
}


@pytest.mark.parametrize("case", list(BAD_CRG), ids=list(BAD_CRG))
def test_a_hostile_crg_header_is_one_line_naming_the_file(case, write, capsys):
    pytest.importorskip("pyopencrg")
    old, new, reason = BAD_CRG[case]
    path = _crg(write, "road.crg", old, new)
    for argv in ([*QUIET, "--speed-kmh", "3.6", str(path)], ["iri", str(path)]):
        _refused("validate", argv, capsys, str(path), reason)


# -- every option number checked before the work ----------------------------------------------

ROAD_OPTIONS = [
    (["--speed-kmh", "1e-300"], "--speed-kmh"), (["--speed-kmh", "1e300"], "--speed-kmh"),
    (["--speed-kmh", "nan"], "--speed-kmh"), (["--speed-kmh", "inf"], "--speed-kmh"),
    (["--speed-kmh", "-36"], "--speed-kmh"), (["--speed-kmh", "0"], "--speed-kmh"),
    (["--speed-kmh", "9" * 400], "--speed-kmh"), (["--speed-kmh", "35"], "--speed-kmh"),
    (["--lead-in-s", "1e9"], "--lead-in-s"), (["--lead-in-s", "nan"], "--lead-in-s"),
    (["--lead-in-s", "-1"], "--lead-in-s"), (["--lead-in-s", "0.0005"], "--lead-in-s"),
    (["--lead-in-s", "9" * 400], "--lead-in-s"),
    (["--track-offset-m", "nan"], "--track-offset-m"),
    (["--track-offset-m", "inf"], "--track-offset-m"),
    (["--track-offset-m", "1e308"], "--track-offset-m"),
    (["--track-offset-m", "0.5"], "--track-offset-m"),
    (["--timestep-s", "1e-300"], "time step of 1e-300 s"),
    (["--fill-nan", "crg"], "crg"),
    (["--delay-ms", "nan"], "--delay-ms"),
]


@pytest.mark.parametrize("extra, needle", ROAD_OPTIONS,
                         ids=[" ".join(e)[:40] for e, _ in ROAD_OPTIONS])
def test_a_bad_road_option_is_one_line_naming_it(extra, needle, write, capsys):
    path = write(GOOD)
    _refused("validate", [*QUIET, *extra, str(path)], capsys, needle)


IRI_OPTIONS = [
    (["--segment-m", "0"], "--segment-m"), (["--segment-m", "-10"], "--segment-m"),
    (["--segment-m", "nan"], "--segment-m"), (["--segment-m", "inf"], "--segment-m"),
    (["--segment-m", "9" * 400], "--segment-m"), (["--segment-m", "1e308"], "--segment-m"),
    (["--segment-m", "0.15"], "--segment-m"), (["--segment-m", "1e-300"], "--segment-m"),
    (["--track-offset-m", "nan"], "--track-offset-m"),
    (["--track-offset-m", "inf"], "--track-offset-m"),
    (["--track-offset-m", "1"], "--track-offset-m"),
]


@pytest.mark.parametrize("extra, needle", IRI_OPTIONS,
                         ids=[" ".join(e)[:40] for e, _ in IRI_OPTIONS])
def test_a_bad_iri_option_is_one_line_naming_it(extra, needle, write, capsys):
    path = write(GOOD)
    _refused("validate", ["iri", *extra, str(path)], capsys, needle)


# -- nothing lost, nothing written outside what was asked -------------------------------------


def _spelling(kind, source, tmp_path):
    if kind == "hard link":
        os.link(source, tmp_path / f"hard{source.suffix}")
        return tmp_path / f"hard{source.suffix}"
    if kind == "symlink":
        (tmp_path / f"link{source.suffix}").symlink_to(source)
        return tmp_path / f"link{source.suffix}"
    if kind == "dir/../name":
        (tmp_path / "sub").mkdir()
        return tmp_path / "sub" / ".." / source.name
    return source


SPELLINGS = ["same path", "hard link", "symlink", "dir/../name"]


@pytest.mark.parametrize("kind", SPELLINGS)
@pytest.mark.parametrize("option", ["--json", "--csv", "--recording"])
def test_a_road_output_onto_the_road_file_by_another_name_is_refused(option, kind, write,
                                                                     tmp_path, capsys):
    path = write(GOOD)
    output = _spelling(kind, path, tmp_path)
    argv = [*ROAD, *([] if option == "--recording" else ["--no-recording"]), option,
            str(output), str(path)]
    _refused("validate", argv, capsys, option)
    assert path.read_text() == GOOD


@pytest.mark.parametrize("kind", SPELLINGS)
def test_the_iri_json_onto_the_profile_by_another_name_is_refused(kind, write, tmp_path, capsys):
    path = write(GOOD)
    output = _spelling(kind, path, tmp_path)
    _refused("validate", ["iri", "--json", str(output), str(path)], capsys, "--json")
    assert path.read_text() == GOOD


@pytest.mark.parametrize("option", ["--json", "--recording"])
def test_an_output_onto_the_fmu_by_another_name_is_refused(option, tmp_path, capsys):
    fmu = tmp_path / "c.fmu"
    fmu.write_bytes(b"PK\x05\x06" + bytes(18))  # the FMU's bytes must stay as they were
    before = fmu.read_bytes()
    os.link(fmu, tmp_path / "alias.fmu")
    _refused("validate", ["bump", "--mass", "256", "--controller", "passive",
                          "--fmu-controller", str(fmu), option, str(tmp_path / "alias.fmu")],
             capsys)
    assert fmu.read_bytes() == before


def test_an_fmu_mapping_without_the_opt_in_runs_nothing(tmp_path, capsys):
    fmu = tmp_path / "c.fmu"
    fmu.write_bytes(b"PK\x05\x06" + bytes(18))
    mapping = tmp_path / "m.json"
    mapping.write_text('{"kind": "fmu", "name": "x", "fmu": "c.fmu", "C_y": [[1]], '
                       '"inputs": ["y"], "output": "u"}')
    for argv in (["bump", "--mass", "256", "--no-recording", "--gains", str(mapping)],
                 [*QUIET, "--gains", str(mapping), str(tmp_path / "road.csv")]):
        (tmp_path / "road.csv").write_text(GOOD)
        _refused("validate", argv, capsys, str(mapping), "--fmu-controller")


ODD_NAMES = ["..", "x;$(touch PWNED)", "a\nb\x01c", "-rf *", "\u202eevil", "n" * 240]


def test_an_odd_profile_file_name_stays_in_the_recordings_folder(tmp_path, capsys,
                                                                 monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for name in ODD_NAMES:
        folder = tmp_path / "roads" / str(ODD_NAMES.index(name))
        folder.mkdir(parents=True)
        path = folder / f"{name}.csv"
        path.write_text(GOOD)
        code, _, err = run("validate", [*ROAD, str(path)], capsys)
        assert code == 0, err
    written = sorted(p for p in tmp_path.rglob("*") if p.is_file() and p.suffix != ".csv")
    assert len(written) == len(ODD_NAMES)
    assert all(p.parent == work / "recordings" for p in written), written
    assert not (tmp_path / "PWNED").exists() and not (work / "PWNED").exists()


TXT = "".join(f"{i * 0.25:g} {(i % 5) * 1e-3:g}\n" for i in range(401))
BAD_TXT = {
    "elevation 1e308": ("0 1e308\n" + TXT.split("\n", 1)[1], "beyond the cap"),
    "a 400-digit elevation": ("0 " + "9" * 400 + "\n" + TXT.split("\n", 1)[1], "beyond the cap"),
    "distance 1e300 m apart": ("0 0\n1e300 0\n2e300 0\n", "beyond the cap"),
    "three columns": ("0 0 0\n" + TXT, "line 1 has 3 cells"),
    "binary garbage": (bytes(range(256)) * 16, "not UTF-8"),
}


@pytest.mark.parametrize("case", list(BAD_TXT), ids=list(BAD_TXT))
def test_a_bad_two_column_profile_is_one_line_naming_it(case, write, capsys):
    content, reason = BAD_TXT[case]
    path = write(content, "road.txt")
    _refused("validate", ["iri", str(path)], capsys, str(path), reason)


def test_a_two_column_profile_with_a_byte_order_mark_reads_as_without(write, capsys):
    code, expected, err = run("validate", ["iri", str(write(TXT, "plain.txt"))], capsys)
    assert code == 0, err
    code, out, err = run("validate", ["iri", str(write("\ufeff" + TXT, "bom.txt"))], capsys)
    assert code == 0, err
    assert out.replace("bom.txt", "plain.txt") == expected


def test_a_road_profile_built_in_python_is_held_to_the_files_caps():
    import numpy as np

    import validate
    from suite.errors import InputError
    from validate.sim.profiles import RoadProfile

    x = np.arange(201) * 0.1
    bad = {"beyond the cap": np.where(np.arange(201) == 5, 1e308, 0.0)[None, :],
           "elevation_m (k, n)": np.zeros((2, 50))}
    for needle, z in bad.items():
        with pytest.raises(InputError, match=re.escape(needle)):
            validate.road(RoadProfile(x, np.zeros(1), z, "mine", "m", "csv"), ["passive"],
                          speed_kmh=36, mass_kg=256)
    with pytest.raises(InputError, match="must be numbers"):
        validate.road(RoadProfile(["a"], [0.0], [[1.0]], "mine", "m", "csv"), ["passive"],
                      speed_kmh=36, mass_kg=256)
