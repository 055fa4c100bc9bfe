"""Hidden-case review of issues 17 ("Safe with any file") and 18 ("Off the paper's path"): each
test is a case the other test files did not try and that failed before its fix. Real commands
on real files (in-process through main(argv), or a subprocess where the process is at stake),
small sizes: a coarse bump, one road, two frequencies."""

import json
import os
import textwrap
from pathlib import Path

import numpy as np
import pytest
from cli_run import run

import validate
from suite.errors import EXIT_OK, InputError

ROOT = Path(__file__).resolve().parents[1]
PAPER_STATE = json.loads((ROOT / "designer" / "data" / "paper_state_feedback.json").read_text())
# A light-SUV corner: its own range (400-520 kg, which excludes the paper's) and a 40 ms bound.
SUV_TOML = textwrap.dedent("""\
    name = "review-suv"
    source = "written by tests/test_review_session.py"
    [quarter_car]
    sprung_mass_kg = 460.0
    unsprung_mass_kg = 50.0
    suspension_stiffness_n_per_m = 25000.0
    suspension_damping_n_s_per_m = 1500.0
    tyre_stiffness_n_per_m = 220000.0
    tyre_damping_n_s_per_m = 0.0
    max_suspension_deflection_m = 0.09
    [design]
    sprung_mass_range_kg = [400.0, 520.0]
    delay_bound_s = 0.04
    [actuator]
    force_limit_n = 1500.0
    """)
# A bump on a coarse step: the same paths, a fraction of the work.
FAST_BUMP = ["bump", "--mass", "320", "--timestep-s", "0.005", "--controller", "passive"]
SKYHOOK_PY = textwrap.dedent("""\
    class Skyhook:
        name = "skyhook-py"
        C_y = [[0, 0, 1, 0]]
        def reset(self):
            pass
        def step(self, t_s, y):
            return -1500.0 * float(y[0])
    """)


@pytest.fixture
def suv(tmp_path):
    path = tmp_path / "suv.toml"
    path.write_text(SUV_TOML)
    return path


@pytest.fixture
def skyhook_py(tmp_path):
    path = tmp_path / "ctrl.py"
    path.write_text(SKYHOOK_PY)
    return f"{path}:Skyhook"


# -- Safe with any file ---------------------------------------------------------------------

def test_a_python_controller_with_the_default_recording_writes_it(skyhook_py, tmp_path, capsys,
                                                                  monkeypatch):
    """Every test of python controllers ran --no-recording: with the default recording the
    bump raised AttributeError ('PythonController' has no 'target') after the work, exit 1."""
    monkeypatch.chdir(tmp_path)
    code, out, err = run("validate", [*FAST_BUMP, "--python-controller", skyhook_py], capsys)
    assert code == EXIT_OK and "Traceback" not in err, err[-2000:]
    written = [p.name for p in (tmp_path / "recordings").iterdir()]
    assert written == ["bump_320kg_0ms_0.1m_45kmh_passive-skyhook-py.rrd"], written


def test_an_integer_beyond_a_float_in_the_api_is_named_not_shown_as_nan():
    """validate.bump(mass_kg=10**400) said 'got nan': the value is named as given."""
    with pytest.raises(InputError, match=r"mass_kg must be finite and > 0, got 1000000") as e:
        validate.bump(["passive"], mass_kg=10**400)
    assert "nan" not in str(e.value)


# -- Off the paper's path -------------------------------------------------------------------

def test_the_papers_gains_certify_on_another_car_as_they_run_on_it(suv, capsys):
    """designer certify --vehicle SUV --paper state --allow-foreign-gains was refused ('no
    published gains', the flag ignored and not named); with the paper's gains file it
    certified the SUV's car over the paper's 256-384 kg (every exact-grid row a paper mass),
    none of the SUV's 400-520 kg. Now: K(alpha) as run on the SUV (extrapolated to its range's
    ends), certified over the SUV's range."""
    code, _, err = run("designer", ["certify", "--vehicle", str(suv)], capsys)
    assert code == 2 and "--allow-foreign-gains" in err, err
    code, out, err = run("designer", ["certify", "--vehicle", str(suv), "--paper", "state",
                                      "--allow-foreign-gains"], capsys)
    assert code == EXIT_OK, err
    assert "vertices 520/400 kg; tau_bar = 40 ms" in out
    rows = [float(line.split()[0]) for line in out.splitlines()
            if line.strip() and line.split()[0].replace(".", "").isdigit()
            and line.startswith("   ")]
    assert rows and min(rows) == 400.0 and max(rows) == 520.0, out
    assert not {256.0, 320.0, 384.0} & set(rows)


def test_gains_as_run_on_another_range_are_the_same_law():
    from designer.controllers import as_run_on
    from designer.gains import paper_gains
    from designer.vehicles import vehicle_from_toml

    gains = paper_gains("output")
    moved = as_run_on(gains, vehicle_from_toml(SUV_TOML, source="suv"))
    assert moved.vertex_sprung_mass_kg == (520.0, 400.0)
    for m in (256.0, 400.0, 437.5, 520.0):
        np.testing.assert_allclose(moved.gain_at(m), gains.gain_at(m), rtol=1e-12)
    inside = SUV_TOML.replace("[400.0, 520.0]", "[300.0, 350.0]").replace("= 460.0", "= 320.0")
    assert as_run_on(gains, vehicle_from_toml(inside, source="inside")) is gains


# Failures in files this session does not own: strict xfail until their owner fixes them (an
# XPASS fails the run, so the marker must then go).
def test_a_controller_name_cannot_end_the_comment_of_an_exported_fmus_c_source(tmp_path, capsys):
    """designer/fmu.py c_source writes the name into a /* */ comment with '*/' replaced, but a
    backslash before a newline splices the lines before comments are read: '*\\<newline>/'
    ends the comment and what follows is compiled into the FMU (a constructor that calls
    system() ran when the library was loaded). Owner DUP: designer/fmu.py:576."""
    gains = tmp_path / "g.json"
    gains.write_text(json.dumps({**PAPER_STATE, "name": 'x *\\\n/ __attribute__((constructor)) '
                                 'static void pwn(void) { system("touch PWNED"); } /*'}))
    out = tmp_path / "c.fmu"
    code, _, err = run("designer", ["export-fmu", "--gains", str(gains), "--out", str(out)],
                       capsys)
    if code != EXIT_OK:  # refusing such a name is a fix too
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        return
    import zipfile
    with zipfile.ZipFile(out) as z:
        (source,) = [z.read(n).decode() for n in z.namelist() if n.endswith(".c")]
    spliced = source.replace("\\\n", "")  # translation phase 2, before comments are removed
    assert "system(" not in spliced[spliced.index("*/"):], spliced[:400]


def test_a_users_file_where_a_lock_would_go_is_neither_truncated_nor_deleted(tmp_path, capsys):
    """The lock `.NAME.lock` beside an output folder is opened, truncated, written with the pid
    and deleted, whatever it was: a user's `.out.lock` is lost, and one that is a hard link of
    their thesis.tex truncates the thesis to a pid. Owner DUP: suite/files.py:452-471 (take
    only an empty or pid-only file with one link, else refuse naming it)."""
    thesis = tmp_path / "thesis.tex"
    thesis.write_text("my thesis\n")
    os.link(thesis, tmp_path / ".a.lock")
    (tmp_path / ".b.lock").write_text("notes of mine\n")
    for name in "ab":
        code, _, err = run("validate", ["compare", "--controllers", "skyhook", "--masses", "1e9",
                                        "--out", str(tmp_path / name)], capsys)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert thesis.read_text() == "my thesis\n"
    assert (tmp_path / ".b.lock").read_text() == "notes of mine\n"


def test_an_iri_segment_longer_than_any_array_is_no_whole_segment(tmp_path, capsys):
    """--segment-m 1e20 (more samples than numpy can shape) raised ValueError 'Maximum allowed
    dimension exceeded' from reshape(0, m), where 4000 m on a 400 m profile says 'no whole
    segment'. Owner IRI: validate/analysis/iri.py:201 (no reshape when n_seg == 0)."""
    profile = tmp_path / "p.csv"
    profile.write_text("distance [m],z [mm]\n" + "".join(f"{0.25 * k:g},{k % 7 - 3}\n"
                                                         for k in range(400)))
    code, out, err = run("validate", ["iri", str(profile), "--segment-m", "1e20"], capsys)
    assert "Traceback" not in err, err[-1500:]
    assert (code == EXIT_OK and "no whole segment" in out) or code == 2, (code, err)


def test_frf_checks_its_mass_as_every_command_does(tmp_path, capsys):
    """validate frf --mass is a bare float: 1e-300 kg printed numpy's RuntimeWarning and then
    'A and A_d must be finite' (two lines, not naming --mass); 1e300 kg ran MuJoCo until it
    diverged; a mass outside the vehicle's design range ran without
    --allow-mass-outside-range. Owner FRF-WHOLE: validate/cli/frf.py:41,117 (cli.number and
    the quarter car's mass check)."""
    code, _, err = run("validate", ["frf", "--mass", "1e-300", "--frequencies", "1",
                                    "--out", str(tmp_path / "f")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--mass" in err, err


def test_jitter_checks_an_lti_controllers_period_before_the_work(tmp_path, capsys):
    """Every other command refuses an lti control period that is not whole steps before any
    work; validate jitter printed 'jitter amplitude 0 ms: 30 series', simulated, then refused
    (two stderr lines); JitterSweep now checks its controllers as every scenario does."""
    lti = tmp_path / "lti.json"
    lti.write_text(json.dumps({"kind": "lti", "name": "odd-period", "C_y": [[0, 0, 1, 0]],
                               "A": [[0.5]], "B": [[1.0]], "C": [[0.0]], "D": [[-1500.0]],
                               "dt_s": 0.0015}))
    code, out, err = run("validate", ["jitter", "--smoke", "--gains", str(lti),
                                      "--out", str(tmp_path / "j")], capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert "control period 0.0015 s" in err


def test_export_fmu_names_a_control_period_beyond_the_cap(tmp_path, capsys):
    """designer export-fmu --control-period-s 1e300 said 'A must be finite' (the overflowed
    discretisation), not naming the option; controller files cap control_period_s at
    designer.controllers.MAX_CONTROL_PERIOD_S (1 s). Owner DUP: designer/cli/export_fmu.py:50
    (check it against that cap beside cli.positive)."""
    lti = tmp_path / "lti.json"
    lti.write_text(json.dumps({"kind": "lti", "name": "cont", "C_y": [[0, 0, 1, 0]],
                               "A": [[-10.0]], "B": [[1.0]], "C": [[5.0]], "D": [[-1500.0]],
                               "dt_s": None}))
    code, _, err = run("designer", ["export-fmu", "--gains", str(lti), "--out",
                                    str(tmp_path / "c.fmu"), "--control-period-s", "1e300"],
                       capsys)
    assert code == 2 and "--control-period-s" in err, err
    assert not (tmp_path / "c.fmu").exists()


def test_markdown_documents_escape_the_terminals_control_characters(tmp_path):
    """A controller's name from a file (ESC, a bidi override U+202E) went raw into report.md,
    compare.md, envelope.md and jitter.md, where the terminal escapes it: every document of
    validate/present/folders.py is written through one writer that escapes them."""
    import inspect

    from validate.present import folders

    path = folders._write_markdown(tmp_path / "x.md", "# evil\x1b[31m\u202eright\n| a |\ttab\n")
    assert path.read_text() == "# evil\\x1b[31m\\u202eright\n| a |\ttab\n"
    source = inspect.getsource(folders)
    assert source.count('.md", ') == source.count('_write_markdown(out_dir / "') == 4
