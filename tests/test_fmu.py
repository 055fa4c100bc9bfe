"""Controllers as FMUs (issue 20 section 4): export, validation, bit-exact forces, trust.

Real FMUs: each is exported by designer export-fmu's code (designer.fmu) and compiled by gcc
once per module; real MuJoCo and linear rollouts through validate's API and command line.
The modelica Reference-FMUs are not in this repository (their sources would have to be, to be
built here), so the exporter's own linear map (an lti controller without states, u = D y, the
shape of Reference-FMUs' LinearTransform) stands in for a third-party linear FMU: it is
driven only through its modelDescription's variable names, like any other FMU."""

import json
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

import validate
from designer.cli import main as designer_main
from designer.controllers import LTIController, StateSpace, load_controller, save_controller
from designer.errors import GainsFileError
from designer.fmu import c_source, compile_binary, discrete_law, export_fmu, fmu_bytes
from designer.fmu import model_description as fmu_model_description
from designer.gains import paper_gains
from suite.errors import EXIT_BAD_INPUT, EXIT_CONTROLLER_FAILED, EXIT_OK
from validate.cli import main as validate_main

MASS_KG = 320.0  # between the vertices: K(alpha) is interpolated, not a vertex gain
DELAY_S = 0.02   # a delay through the history buffer: forces arrive 20 steps late
# Every run of the FMUs on the bump: a tenth of the default step's steps (CPU); what is
# compared (bit for bit, or to rounding) does not depend on the step.
COARSE_STEP_S = 1e-3
LTI_PERIOD_S = 5e-3  # 5 simulation steps of COARSE_STEP_S


def _lti() -> LTIController:
    """A skyhook on the sprung velocity through a first-order filter (50 rad/s), with a
    direct spring term on the deflection: u = -1500 * 50/(s+50) v_s - 2000 x1."""
    return LTIController("filtered-skyhook", np.array([[0, 0, 1, 0], [1, 0, 0, 0]], float),
                         (StateSpace(np.array([[-50.0]]), np.array([[50.0, 0.0]]),
                                     np.array([[-1500.0]]), np.array([[0.0, -2000.0]])),),
                         control_period_s=LTI_PERIOD_S)


def _linear_map() -> LTIController:
    """A stateless linear map u = D y (Reference-FMUs' LinearTransform has this shape)."""
    return LTIController("linear-map", np.array([[0, 0, 1, 0], [1, 0, 0, 0]], float),
                         (StateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)),
                                     np.array([[-1500.0, -2000.0]])),))


def _patched(spec, folder: Path, name: str, old: str, new: str) -> Path:
    """An exported FMU whose C source is changed (a fault injected) and rebuilt; its mapping
    beside it as NAME.json."""
    law = discrete_law(spec)
    ident = name
    guid = "{00000000-0000-4000-8000-000000000000}"
    source = c_source(law, ident, guid)
    assert old in source
    source = source.replace(old, new)
    xml = fmu_model_description(law, ident, guid, description="fault injected")
    path = folder / f"{name}.fmu"
    path.write_bytes(fmu_bytes(xml, ident, source, binary=compile_binary(source, ident)))
    mapping = {"kind": "fmu", "name": name, "fmu": path.name, "C_y": law.C_y.tolist(),
               "inputs": [f"y{i + 1}" for i in range(law.inputs)], "output": "u",
               "scheduling_parameter": "sprung_mass_kg"}
    (folder / f"{name}.json").write_text(json.dumps(mapping))
    return path


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """Every FMU of the module, compiled once: the published state gains, the lti and the
    linear map (with their mappings), one without a binary, two with injected faults."""
    d = tmp_path_factory.mktemp("fmus")
    out = {"dir": d}
    out["state"] = export_fmu(paper_gains("state"), d / "state.fmu", binary=True,
                              mapping_path=d / "state.json")
    out["state3"] = export_fmu(paper_gains("state"), d / "state3.fmu", binary=True,
                               mapping_path=d / "state3.json", fmi_version=3)
    _rename(d / "state3.json", "paper-state-feedback-fmi3")
    out["lti"] = export_fmu(_lti(), d / "lti.fmu", binary=True, mapping_path=d / "lti.json")
    out["map"] = export_fmu(_linear_map(), d / "map.fmu", binary=True,
                            mapping_path=d / "map.json")
    out["source_only"] = export_fmu(paper_gains("output"), d / "output_source.fmu")
    state = paper_gains("state")
    out["do_error"] = _patched(
        state, d, "do_error", "    (void)noSetPrior;\n",
        '    (void)noSetPrior;\n    if (t >= 0.05) { log_error((Instance *)c, "injected actuator '
        'fault"); return fmi2Error; }\n')
    out["nan"] = _patched(
        state, d, "nan_output", "static double output(const Instance *s) {\n",
        "static double output(const Instance *s) {\n    if (s->time >= 0.03) return NAN;\n")
    return out


def _rename(mapping: Path, name: str) -> None:
    data = json.loads(mapping.read_text())
    mapping.write_text(json.dumps({**data, "name": name}))


def _controller(fmus, key):
    mapping = fmus["dir"] / f"{key}.json"
    return load_controller(mapping, fmus=[fmus[key].path])


# -- export and validation -----------------------------------------------------------------


@pytest.mark.parametrize("key", ["state", "state3", "lti", "map", "source_only"])
def test_exported_fmus_pass_fmpys_validation_with_no_problems(fmus, key):
    path = fmus[key].path
    assert validate_fmu(str(path)) == []
    names = zipfile.ZipFile(path).namelist()
    ident = fmus[key].model_identifier
    assert "modelDescription.xml" in names and f"sources/{ident}.c" in names
    platform = "linux64" if fmus[key].fmi_version == 2 else "x86_64-linux"
    assert (f"binaries/{platform}/{ident}.so" in names) == (key != "source_only")


def test_export_fmu_command_writes_only_the_files_named(tmp_path, capsys):
    gains = tmp_path / "gains.json"
    shutil.copy(Path(__file__).parents[1] / "designer/data/paper_state_feedback.json", gains)
    before = set(os.listdir(tmp_path))
    code = designer_main(["export-fmu", "--gains", str(gains), "--out", str(tmp_path / "k.fmu"),
                          "--mapping", str(tmp_path / "k.json")])
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    assert "validate_fmu: no problems" in out
    assert set(os.listdir(tmp_path)) - before == {"k.fmu", "k.json"}  # no temporary left
    assert json.loads((tmp_path / "k.json").read_text())["fmu"] == "k.fmu"
    assert validate_fmu(str(tmp_path / "k.fmu")) == []


@pytest.mark.parametrize("argv, needle", [
    (["--out", "k.fmu", "--mapping", "GAINS"], "is the same file as --controller-file"),
    (["--out", "k.zip"], "ends in .fmu"),
    (["--out", "k.fmu", "--mass-kg", "300"], "give no mass"),
    (["--out", "k.fmu", "--control-period-s", "0"], "--control-period-s must be finite and > 0"),
])
def test_export_fmu_refuses_bad_input_in_one_line_writing_nothing(tmp_path, argv, needle, capsys):
    gains = tmp_path / "gains.json"
    save_controller(paper_gains("state"), gains)
    argv = [str(gains) if a == "GAINS" else (str(tmp_path / a) if a.startswith("k.") else a)
            for a in argv]
    before = {p: p.read_bytes() for p in tmp_path.iterdir()}
    code = designer_main(["export-fmu", "--gains", str(gains), *argv])
    out, err = capsys.readouterr()
    assert code == EXIT_BAD_INPUT and needle in err and len(err.strip().splitlines()) == 1, err
    assert {p: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_a_continuous_lti_controller_needs_its_control_period(tmp_path):
    spec = LTIController("c", np.eye(4)[2:3], (StateSpace([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),))
    with pytest.raises(Exception, match="give the control period"):
        export_fmu(spec, tmp_path / "c.fmu")
    assert not (tmp_path / "c.fmu").exists()


# -- the FMU in the loop -------------------------------------------------------------------


@pytest.fixture(scope="module")
def state_runs(fmus):
    """The published state gains on the bump, the static path and their exported FMU, each
    alone (the static path runs as it always does), on both models."""
    run = dict(mass_kg=MASS_KG, delay_s=DELAY_S, timestep_s=COARSE_STEP_S)
    static = validate.bump(["state"], **run)
    fmu = validate.bump([_controller(fmus, "state"), _controller(fmus, "state3")], **run)
    return static.outcomes[0], *fmu.outcomes


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", ["linear", "mujoco"])
def test_the_state_feedback_fmu_applies_the_static_paths_forces_bit_for_bit(state_runs, model,
                                                                           fmi):
    static, fmu = getattr(state_runs[0], model), getattr(state_runs[fmi - 1], model)
    assert fmu is not None and static is not None
    assert np.array_equal(fmu.commanded_force_n, static.commanded_force_n)
    assert np.array_equal(fmu.actuator_force_n, static.actuator_force_n)
    assert np.array_equal(fmu.sprung_accel_m_per_s2, static.sprung_accel_m_per_s2)
    peaks = [getattr(state_runs[i].comparison, model).peaks for i in (0, fmi - 1)]
    assert peaks[0] == peaks[1]  # the bump's peaks, bit for bit
    # the delay is there: the first non-zero force acts DELAY_S after the first command
    first_cmd = np.flatnonzero(static.commanded_force_n)[0]
    assert np.flatnonzero(static.actuator_force_n)[0] == first_cmd + round(DELAY_S / COARSE_STEP_S)


def test_an_lti_fmu_is_stepped_at_its_control_period_and_matches_the_suites_lti(fmus):
    run = dict(mass_kg=MASS_KG, delay_s=DELAY_S, timestep_s=COARSE_STEP_S)
    suite_lti = validate.bump([_lti()], **run).outcomes[0]
    fmu = validate.bump([_controller(fmus, "lti")], **run).outcomes[0]
    for model in ("linear", "mujoco"):
        a, b = getattr(fmu, model).commanded_force_n, getattr(suite_lti, model).commanded_force_n
        scale = np.max(np.abs(b))
        assert scale > 100.0  # the controller acts
        assert np.max(np.abs(a - b)) <= 1e-9 * scale  # y = C_y x fed in, not folded: rounding
        held = a[: len(a) // 5 * 5].reshape(-1, 5)  # held over each period of 5 steps
        assert np.all(held == held[:, :1])


def test_a_linear_map_fmu_runs_by_its_variable_names_on_both_models(fmus, tmp_path):
    """The LinearTransform stand-in, mapped with its inputs in the other order (rows of C_y
    swapped to match): the same forces, so the names, not the positions, carry the mapping."""
    mapping = json.loads((fmus["dir"] / "map.json").read_text())
    mapping.update(inputs=["y2", "y1"], C_y=mapping["C_y"][::-1], name="swapped",
                   fmu=str(fmus["map"].path))
    (tmp_path / "swapped.json").write_text(json.dumps(mapping))
    swapped = load_controller(tmp_path / "swapped.json", fmus=[fmus["map"].path])
    result = validate.bump([_controller(fmus, "map"), swapped,
                            validate.controller(_linear_map(), name="suite")],
                           mass_kg=MASS_KG, timestep_s=COARSE_STEP_S)
    forces = [o.mujoco.commanded_force_n for o in result.outcomes]
    assert np.array_equal(forces[0], forces[1])
    assert np.max(np.abs(forces[0] - forces[2])) <= 1e-9 * np.max(np.abs(forces[2]))
    assert all(o.diverged is None for o in result.outcomes)


# -- trust: an FMU runs only where the user names it ---------------------------------------


def _bump(argv, capsys):
    code = validate_main(["bump", "--mass", "256", "--controller", "passive", "--no-recording",
                          *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_mapping_file_alone_never_runs_its_fmu(fmus, tmp_path, capsys):
    code, out, err = _bump(["--gains", str(fmus["dir"] / "state.json")], capsys)
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1, err
    assert "--fmu-controller" in err and "data file never runs code" in err and out == ""
    # a mapping of an FMU that is not there: refused for the opt-in, never even looked for
    (tmp_path / "ghost.json").write_text(json.dumps(
        {"kind": "fmu", "fmu": "/nonexistent/evil.fmu", "C_y": [[1, 0, 0, 0]],
         "inputs": ["y1"], "output": "u"}))
    with pytest.raises(GainsFileError, match="--fmu-controller /nonexistent/evil.fmu"):
        load_controller(tmp_path / "ghost.json")


def test_the_opt_in_names_the_very_file_the_mapping_maps(fmus, tmp_path, capsys):
    copy = tmp_path / "copy.fmu"
    shutil.copy(fmus["state"].path, copy)  # same bytes, another file: not what was named
    code, _, err = _bump(["--gains", str(fmus["dir"] / "state.json"), "--fmu-controller",
                          str(copy)], capsys)
    assert code == EXIT_BAD_INPUT and "--fmu-controller" in err, err
    link = tmp_path / "link.fmu"
    os.link(fmus["state"].path, link)  # a hard link is the same file
    spec = load_controller(fmus["dir"] / "state.json", fmus=[link])
    assert spec.kind == "fmu"
    code, _, err = _bump(["--fmu-controller", str(fmus["state"].path)], capsys)
    assert code == EXIT_BAD_INPUT and "no --controller-file of kind fmu maps it" in err, err


def test_wrong_variable_names_are_exit_2_before_any_work(fmus, tmp_path, capsys):
    mapping = json.loads((fmus["dir"] / "state.json").read_text())
    mapping.update(inputs=["y1", "y2", "y3", "wheel_speed"], fmu=str(fmus["state"].path))
    (tmp_path / "bad.json").write_text(json.dumps(mapping))
    code, out, err = _bump(["--gains", str(tmp_path / "bad.json"), "--fmu-controller",
                            str(fmus["state"].path)], capsys)
    lines = err.strip().splitlines()
    assert code == EXIT_BAD_INPUT and len(lines) == 1 and out == "", err
    assert "no input variable 'wheel_speed'" in lines[0] and "'y4'" in lines[0]


def test_an_fmu_without_a_binary_for_this_platform_is_exit_2_before_any_work(fmus, tmp_path,
                                                                             capsys):
    mapping = json.loads((fmus["dir"] / "state.json").read_text())
    source_only = fmus["source_only"].path
    mapping.update(fmu=str(source_only), C_y=[[1, 0, 0, 0], [0, 0, 1, 0]], inputs=["y1", "y2"])
    (tmp_path / "src.json").write_text(json.dumps(mapping))
    code, out, err = _bump(["--gains", str(tmp_path / "src.json"), "--fmu-controller",
                            str(source_only)], capsys)
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and out == "", err
    assert "has no binary for this platform (binaries/linux64/" in err


@pytest.mark.parametrize("key, needle", [
    ("do_error", "fmi2DoStep returned Error; the FMU logged: injected actuator fault"),
    ("nan", "step() returned nan"),
])
def test_a_misbehaving_fmu_is_exit_4_naming_the_controller_and_step(fmus, key, needle, capsys):
    path = fmus[key]
    code, _, err = _bump(["--gains", str(path.with_suffix(".json")), "--fmu-controller",
                          str(path)], capsys)
    last = err.strip().splitlines()[-1]
    assert code == EXIT_CONTROLLER_FAILED, err
    assert f"fmu controller {path.stem!r} at step " in last and needle in last, err
    assert "Traceback" not in err


def test_every_command_that_takes_fmu_controller_uses_it(fmus, capsys):
    """--fmu-controller is passed on by the whole car and compare too: one no mapping uses is
    refused there as on the quarter car's bump (it was accepted and silently ignored)."""
    fmu = str(fmus["state"].path)
    for argv in (["bump", "--vehicle", "paper-half-car", "--fmu-controller", fmu],
                 ["random", "--vehicle", "paper-full-car", "--fmu-controller", fmu],
                 ["compare", "--fmu-controller", fmu]):
        code = validate_main([*argv, "--no-recording"] if argv[0] != "compare" else argv)
        err = capsys.readouterr().err
        assert code == EXIT_BAD_INPUT and "no --controller-file of kind fmu maps it" in err, (argv, err)


def test_the_state_fmu_drives_every_corner_of_a_half_car_as_the_static_gains_do(fmus, tmp_path,
                                                                                  capsys):
    out = tmp_path / "half.json"
    code = validate_main(["bump", "--vehicle", "paper-half-car", "--controller", "state",
                          "--gains", str(fmus["dir"] / "state.json"), "--fmu-controller",
                          str(fmus["state"].path), "--timestep-s", str(COARSE_STEP_S),
                          "--no-recording", "--json", str(out)])
    assert code == EXIT_OK, capsys.readouterr().err
    results = json.loads(out.read_text())["results"]
    peaks = {}
    for r in results:
        peaks.setdefault(r["controller"], {})[r["model"], r["corner"]] = r["peaks"]
    assert set(peaks) == {"state", "paper-state-feedback"}, set(peaks)
    assert len(peaks["state"]) == 4  # two corners on two models
    assert peaks["state"] == peaks["paper-state-feedback"]  # bit for bit, every corner


def test_a_zip_bomb_is_refused_from_its_directory_before_anything_is_inflated(tmp_path, capsys):
    """A few hundred kB that inflate to 300 MB of modelDescription.xml: one line, exit 2 (it
    reached about 220 MB of memory before lxml refused it)."""
    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(bomb, "w", compression=zipfile.ZIP_DEFLATED) as z:
        with z.open("modelDescription.xml", "w", force_zip64=True) as member:
            chunk = b" " * (1 << 20)
            for _ in range(300):
                member.write(chunk)
    assert bomb.stat().st_size < 1 << 20
    mapping = tmp_path / "bomb.json"
    mapping.write_text(json.dumps({"kind": "fmu", "name": "bomb", "fmu": str(bomb),
                                   "C_y": [[1, 0, 0, 0]], "inputs": ["y1"], "output": "u"}))
    code, out, err = _bump(["--gains", str(mapping), "--fmu-controller", str(bomb)], capsys)
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1, err
    assert "unpacks to 314572800 bytes" in err and out == "", err


def _reset_run(fmu, three: bool, inputs: int, mass_kg: float | None, period_s: float,
               steps: int = 6) -> list[float]:
    """The forces of `steps` doSteps from initialisation (at `mass_kg` if scheduled), then
    fmiReset and the mass the instance reports (before it is initialised again)."""
    get, set_ = (fmu.getFloat64, fmu.setFloat64) if three else (fmu.getReal, fmu.setReal)
    if three:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
    if mass_kg is not None:
        set_([1000], [mass_kg])
    if not three:
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    if three:
        fmu.enterStepMode()
    forces = []
    for k in range(steps):
        set_(list(range(1, inputs + 1)), [0.01 * (k + 1) * (-1) ** i for i in range(inputs)])
        forces.append(get([0])[0])
        fmu.doStep(k * period_s, period_s)
    fmu.reset()
    return forces + [get([1000])[0]]


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("spec", ["state", "lti"])
def test_fmi_reset_returns_an_instance_to_how_it_was_instantiated(spec, fmi, tmp_path):
    """fmi2Reset / fmi3Reset (one C function for both APIs): after a run (at another mass),
    the instance reports the default mass and a second run repeats the first force for force
    (the lti's filter state starts at rest again)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    controller = paper_gains("state") if spec == "state" else _lti()
    out = export_fmu(controller, tmp_path / "r.fmu", binary=True, fmi_version=fmi)
    md = read_model_description(str(out.path))
    fmu = (FMU3Slave if fmi == 3 else FMU2Slave)(
        guid=md.guid if fmi == 2 else md.instantiationToken, modelIdentifier=out.model_identifier,
        unzipDirectory=extract(str(out.path), unzipdir=str(tmp_path / "unzipped")),
        instanceName="reset")
    fmu.instantiate()
    mass = 300.0 if spec == "state" else None
    period = out.law.period_s or 1e-3
    try:
        first = _reset_run(fmu, fmi == 3, out.law.inputs, mass, period)
        second = _reset_run(fmu, fmi == 3, out.law.inputs, mass, period)
    finally:
        fmu.terminate()
        fmu.freeInstance()
    assert first[-1] == second[-1] == out.law.default_mass_kg != mass
    assert first[:-1] == second[:-1] and len(set(first[:-1])) > 1
