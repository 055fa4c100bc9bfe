"""Nothing lost, nothing written outside the requested path (issue 17, section 2), class by
class, with the real commands on real files:

- output folders are replaced only when they hold exactly what an earlier run of the same
  command wrote (its manifest), never the working folder or one holding an input;
- file names built from names in files (controllers, vehicles, load cases) stay in their
  folder, are capped, and names that clean to the same text give distinct files;
- inputs and outputs are compared by file identity (hard link, symlink, `dir/../`, bind mount);
- two runs on one `--out`: the second refuses in one line (a lock), neither leaves a mix.

Root bypasses permission bits; the bind mounts are made for the test and removed in a finally
(skipped only where mounting is not allowed)."""

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from cli_run import BIN, one_line_error, run

from suite import files
from suite.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_WRITE_FAILED, InputError, WriteError

ROOT = Path(__file__).resolve().parents[1]
PAPER_STATE = json.loads((ROOT / "designer" / "data" / "paper_state_feedback.json").read_text())
QUARTER_TOML = (ROOT / "designer" / "data" / "vehicles" / "paper-table-1.toml").read_text()
HALF_TOML = (ROOT / "designer" / "data" / "vehicles" / "paper-half-car.toml").read_text()
SAFE = re.compile(r"[A-Za-z0-9._+@-]+(~[0-9a-f]{12})?\.rrd")
# A bump on a coarse time step: the same checks and files, a fraction of the work.
FAST_BUMP = ["bump", "--mass", "256", "--timestep-s", "0.005"]
FAST_COMPARE = ["compare", "--controllers", "skyhook", "--masses", "320", "--delays-ms", "0",
                "--tests", "1", "--bump-timestep-s", "1e-3"]


def tree(root: Path) -> dict[str, bytes | None]:
    """Every path under root (hidden ones too) with its bytes (None for a folder)."""
    out = {}
    for path in sorted(root.rglob("*")):
        out[path.relative_to(root).as_posix()] = None if path.is_dir() else path.read_bytes()
    return out


def gains(path: Path, name: str) -> Path:
    path.write_text(json.dumps({**PAPER_STATE, "name": name}))
    return path


def earlier_output(folder: Path, command: str, names=("out.md", "out.json")) -> Path:
    """A folder as an earlier run of `command` leaves it: files and their manifest, written by
    the suite's own writer."""
    with files.staged_folder(folder, command=command) as staging:
        for name in names:
            files.write_text(staging / name, f"earlier {name}")
    return folder


@contextlib.contextmanager
def bind_mount(source: Path, target: Path):
    target.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "--bind", str(source), str(target)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot bind-mount here: {done.stderr.decode().strip()}")
    try:
        yield target
    finally:
        subprocess.run(["umount", str(target)], check=False)


# -- 1. Output folders: replaced only when they hold exactly an earlier run's output -----------

FOLDER_COMMANDS = {
    "report": ["report", "--reduced"],
    "envelope": ["envelope", "--reduced"],
    "compare": FAST_COMPARE,
    "jitter": ["jitter", "--reduced"],
}


@pytest.mark.parametrize("command", list(FOLDER_COMMANDS))
def test_a_folder_that_is_not_exactly_an_earlier_output_is_refused_before_any_work(
        command, tmp_path, capsys, monkeypatch):
    argv = FOLDER_COMMANDS[command]
    name = f"validate {command}"
    other = "validate envelope" if command != "envelope" else "validate report"
    project = tmp_path / "project"
    project.mkdir()
    monkeypatch.chdir(project)
    (project / f"{command}.md").write_text("an earlier marker in the user's project")
    (project / "thesis.tex").write_text("someone's work")
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text(QUARTER_TOML)

    marker_beside = project / "d"
    marker_beside.mkdir()
    (marker_beside / f"{command}.md").write_text("old")
    (marker_beside / "thesis.tex").write_text("someone's work")
    by_other = earlier_output(tmp_path / "other", other)
    with_extra = earlier_output(tmp_path / "extra", name)
    (with_extra / "thesis.tex").write_text("someone's work")
    edited = earlier_output(tmp_path / "edited", name)
    (edited / "out.md").write_text("edited by the user since")
    holding_input = earlier_output(tmp_path / "holding", name)
    os.link(vehicle, holding_input / "v.toml")  # the input by another name: same inode
    forged = tmp_path / "forged"
    forged.mkdir()
    (forged / "manifest.json").write_text(json.dumps({"command": name, "files": {}}))
    (forged / "thesis.tex").write_text("someone's work")
    cases = [
        (["--out", "d"], ["'d' holds", "which no earlier " + name, "no manifest.json"]),
        (["--out", "."], ["'.' is the working folder or holds it"]),
        (["--out", ".."], ["'..' is the working folder or holds it"]),
        (["--out", str(by_other)], [f"was written by {other}, not by {name}"]),
        (["--out", str(with_extra)], ["holds 'thesis.tex', which no earlier " + name]),
        (["--out", str(edited)], [f"holds 'out.md', changed since {name} wrote it"]),
        (["--out", str(holding_input), "--vehicle", str(vehicle)],
         ["holds 'v.toml', which is the input --vehicle"]),
        (["--out", str(forged)], ["holds a manifest.json that this suite did not write"]),
    ]
    before = tree(tmp_path)
    for extra, needles in cases:
        code, out, err = run("validate", [*argv, *extra], capsys)
        one_line_error(code, err, *needles)
        assert out == ""
    assert tree(tmp_path) == before  # nothing deleted, nothing added (no lock left behind)


def test_a_mount_point_or_a_folder_holding_one_is_refused(tmp_path, capsys):
    source = tmp_path / "source"
    source.mkdir()
    (source / "data.csv").write_text("the user's data")
    earlier = earlier_output(tmp_path / "earlier", "validate compare")
    with bind_mount(source, tmp_path / "alias") as alias:
        code, _, err = run("validate", [*FAST_COMPARE, "--out", str(alias)], capsys)
        one_line_error(code, err, "is a mount point")
        with bind_mount(source, earlier / "mounted"):
            code, _, err = run("validate", [*FAST_COMPARE, "--out", str(earlier)], capsys)
            one_line_error(code, err, "holds 'mounted', a mount point")
    assert (source / "data.csv").read_text() == "the user's data"


def test_an_earlier_output_is_replaced_and_the_outputs_nested_in_it_are_kept(tmp_path, capsys):
    out = earlier_output(tmp_path / "compare", "validate compare",
                         names=("compare.md", "compare.json", "compare.png", "gone.png"))
    (out / "gone.png").unlink()  # a listed file the user removed: nothing of theirs is lost
    nested = earlier_output(out / "envelope", "validate envelope", names=("envelope.md",))
    nested_before = tree(nested)
    code, stdout, err = run("validate", [*FAST_COMPARE, "--out", str(out)], capsys)
    assert code == EXIT_OK, err
    assert sorted(p.name for p in out.iterdir()) == [
        "compare.json", "compare.md", "compare.pdf", "compare.png", "envelope", "manifest.json"]
    assert (out / "compare.md").read_text().startswith("# ")  # the new one
    assert tree(nested) == nested_before  # another run's output, carried over whole
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["command"] == "validate compare"
    assert sorted(manifest["files"]) == ["compare.json", "compare.md", "compare.pdf",
                                         "compare.png"]
    assert manifest["files"]["compare.md"]["bytes"] == (out / "compare.md").stat().st_size
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare"]  # no lock, no partial
    # the folder just written is itself replaceable by the same command, and only by it
    files.check_output_folder("--out", out, command="validate compare")
    files.release_output_folders()
    with pytest.raises(InputError, match="was written by validate compare, not by"):
        files.check_output_folder("--out", out, command="validate report")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert files.check_output_folder("--out", empty, command="validate report") == empty
    files.release_output_folders()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare", "empty"]


def test_a_folder_changed_during_the_run_is_not_replaced(tmp_path):
    """The folder is checked again right before the swap: a file of the user's that appeared
    while the command worked is kept, and so is the earlier output (exit 3)."""
    out = earlier_output(tmp_path / "compare", "validate compare",
                         names=("compare.md", "compare.json"))
    before = tree(out)
    proc = subprocess.Popen([str(BIN / "validate"), *FAST_COMPARE, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # the work has started: the folder was checked
    assert first.startswith("  "), first
    (out / "thesis.tex").write_text("written while the command ran")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == EXIT_WRITE_FAILED, err
    last = err.strip().splitlines()[-1]
    assert "changed during the run" in last and "thesis.tex" in last, last
    assert "Traceback" not in err
    assert tree(out) == {**before, "thesis.tex": b"written while the command ran"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare"]


def test_a_staged_folder_rechecks_before_the_swap(tmp_path):
    out = earlier_output(tmp_path / "r", "validate report", names=("report.md",))
    with pytest.raises(WriteError, match="changed during the run and now holds 'notes.txt'"), \
            files.staged_folder(out, command="validate report") as staging:
        files.write_text(staging / "report.md", "new")
        (out / "notes.txt").write_text("mine")
    assert (out / "report.md").read_text() == "earlier report.md"
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


# -- 2. Names from files become safe file names --------------------------------------------------

HOSTILE_NAMES = {
    "escape": "x/../../../ESCAPED",
    "absolute": "/tmp/ABSOLUTE",
    "NUL": "a\x00b",
    "300 characters": "L" * 300,
    "unicode": "Ünïcødé ✓ 名前",
    "control characters": "\x1b[31mred\r\n",
    "dots": "..",
    "an option": "-rf",
}


@pytest.mark.parametrize("name", list(HOSTILE_NAMES), ids=list(HOSTILE_NAMES))
def test_a_controller_name_never_leaves_the_recordings_folder(name, tmp_path, capsys,
                                                              monkeypatch):
    work = tmp_path / "a" / "b" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    path = gains(tmp_path / "g.json", HOSTILE_NAMES[name])
    code, out, err = run("validate", [*FAST_BUMP, "--controller", "state", "--gains", str(path)],
                         capsys)
    assert code == EXIT_OK, err
    assert "Traceback" not in err
    written = list((work / "recordings").iterdir())
    assert len(written) == 1 and SAFE.fullmatch(written[0].name), written
    assert len(written[0].name) <= files.MAX_FILE_NAME
    assert f"recording written to recordings/{written[0].name}" in out
    everything = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
    assert everything == ["a", "a/b", "a/b/work", "a/b/work/recordings",
                          f"a/b/work/recordings/{written[0].name}", "g.json"]
    assert not Path("/tmp/ABSOLUTE.rrd").exists()


def test_a_name_that_is_not_unicode_text_is_exit_2_before_any_work(tmp_path, capsys,
                                                                   monkeypatch):
    """A lone surrogate ("\\ud800" in JSON) cannot be written to a UTF-8 report, a terminal or
    a recording: the file is refused, naming the field."""
    monkeypatch.chdir(tmp_path)
    path = gains(tmp_path / "g.json", "\ud800x")
    code, out, err = run("validate", [*FAST_BUMP, "--controller", "state", "--gains",
                                      str(path)], capsys)
    one_line_error(code, err, "name is not Unicode text: a lone surrogate at character 0")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_names_that_clean_to_the_same_text_get_distinct_files(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    names = ["a/b", "a?b", "a\x00b", "a_b"]
    for k, name in enumerate(names):
        path = gains(tmp_path / f"g{k}.json", name)
        code, _, err = run("validate", [*FAST_BUMP, "--controller", "state", "--gains",
                                        str(path)], capsys)
        assert code == EXIT_OK, err
    written = sorted(p.name for p in (tmp_path / "recordings").iterdir())
    assert len(written) == len(names), written  # none overwrote another
    assert "bump_256kg_0ms_0.1m_45kmh_a_b.rrd" in written  # a clean name is kept


def test_a_whole_car_and_load_case_name_never_leave_the_recordings_folder(tmp_path, capsys,
                                                                        monkeypatch):
    work = tmp_path / "a" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    vehicle = tmp_path / "half.toml"
    vehicle.write_text(HALF_TOML.replace('name = "paper-half-car"',
                                         'name = "x/../../../ESC\\u0000APED"')
                       .replace('name = "driver"', 'name = "../../LC/evil"'))
    code, out, err = run("validate", ["bump", "--vehicle", str(vehicle), "--load-case",
                                      "../../LC/evil", "--timestep-s", "0.005"], capsys)
    assert code == EXIT_OK, err
    written = [p.name for p in (work / "recordings").iterdir()]
    assert len(written) == 1 and SAFE.fullmatch(written[0]), written
    assert "_LC_evil_" in written[0]
    assert sorted(p.name for p in tmp_path.rglob("*")) == sorted(
        ["a", "work", "recordings", written[0], "half.toml"])


@pytest.mark.parametrize("name", ["x/../../../ESCAPED", "V" * 300, "nul\\u0000here"])
def test_a_quarter_car_vehicle_name_gives_no_traceback_and_no_stray_file(name, tmp_path,
                                                                         capsys, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    vehicle = tmp_path / "v.toml"
    vehicle.write_text(QUARTER_TOML.replace('name = "paper-table-1"', f'name = "{name}"'))
    code, _, err = run("validate", [*FAST_BUMP, "--vehicle", str(vehicle)], capsys)
    assert code in (EXIT_OK, EXIT_BAD_INPUT) and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.toml", "work"]
    for path in (work / "recordings").iterdir() if code == EXIT_OK else ():
        assert SAFE.fullmatch(path.name), path


def test_two_hundred_controller_files_run_into_one_capped_recording_name(tmp_path, capsys,
                                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    paths = []
    for k in range(200):
        path = tmp_path / "controllers" / f"c{k:03d}.json"
        path.parent.mkdir(exist_ok=True)
        # Discrete on the bump's own step: no matrix exponential per file (5 of the 7 s of a
        # continuous law's run went to 400 of them); the names are what this test is about.
        path.write_text(json.dumps({"kind": "lti", "name": f"lti{k:03d}", "C_y": [[1, 0, 0, 0]],
                                    "A": [[0.95]], "B": [[1.0]], "C": [[0.0]], "D": [[0.0]],
                                    "dt_s": float(FAST_BUMP[-1])}))
        paths += ["--gains", str(path)]
    code, out, err = run("validate", [*FAST_BUMP, "--controller", "passive", *paths], capsys)
    assert code == EXIT_OK, err[-2000:]
    written = [p.name for p in (tmp_path / "recordings").iterdir()]
    assert len(written) == 1 and SAFE.fullmatch(written[0]) and "~" in written[0], written
    assert len(written[0]) <= files.MAX_FILE_NAME
    assert out.count("lti199") >= 1  # every controller ran and is reported


def test_safe_file_name_rules():
    clean = files.safe_file_name
    assert clean("bump_256kg_0ms_load+64kg@1-3s_paper-state", ".rrd") == \
        "bump_256kg_0ms_load+64kg@1-3s_paper-state.rrd"  # a clean name is unchanged
    for name in [*HOSTILE_NAMES.values(), "", ".", ".hidden", "a" * 1000, "x~y", "a..b",
                 "\ud800x"]:
        out = clean(name, ".rrd")
        assert SAFE.fullmatch(out), (name, out)
        assert len(out) <= files.MAX_FILE_NAME
        assert "/" not in out and ".." not in out and not out.startswith((".", "-"))
        assert files.path_in("recordings", name, ".rrd").parent == Path("recordings")
    # names that clean to the same text stay distinct; the hash marker never comes from a name
    variants = ["a/b", "a?b", "a\x00b", "a b", "a\nb", "a..b", "a_b~" + "0" * 12]
    assert len({clean(v, ".rrd") for v in variants} | {clean("a_b", ".rrd")}) == len(variants) + 1
    assert clean("L" * 300) != clean("L" * 301)


# -- 3. Inputs and outputs compared by file identity ----------------------------------------------

# (program, argv before the output path, the input option's name, the kind of input file)
IDENTITY_CASES = [
    ("validate", [*FAST_BUMP, "--no-recording", "--gains", "{input}", "--json"], "--gains",
     "gains"),
    ("validate", [*FAST_BUMP, "--gains", "{input}", "--recording"], "--gains", "gains"),
    ("validate", [*FAST_BUMP, "--no-recording", "--vehicle", "{input}", "--json"], "--vehicle",
     "vehicle"),
    ("validate", ["random", "--mass", "256", "--tests", "1", "--no-recording", "--gains",
                  "{input}", "--json"], "--gains", "gains"),
    ("designer", ["certify", "--gains", "{input}", "--json"], "--gains", "gains"),
    ("designer", ["certify", "--vehicle", "{input}", "--json"], "--vehicle", "vehicle"),
    ("designer", ["bench", "--repeats", "1", "--processes", "0", "--vehicle", "{input}",
                  "--json"], "--vehicle", "vehicle"),
    ("designer", ["design", "--generations", "1", "--workers", "1", "--C", "{input}", "--out"],
     "--C", "C"),
    ("designer", ["design", "--generations", "1", "--workers", "1", "--vehicle", "{input}",
                  "--out"], "--vehicle", "vehicle"),
]
CONTENT = {"gains": json.dumps(PAPER_STATE), "vehicle": QUARTER_TOML,
           "C": "[[1, 0, 0, 0], [0, 0, 1, 0]]"}


@pytest.mark.parametrize("spelling", ["same path", "hard link", "symlink", "dir/../name",
                                      "bind mount"])
@pytest.mark.parametrize("prog, argv, option, kind", IDENTITY_CASES,
                         ids=[f"{c[0]} {c[1][0]} {c[1][-1]} {c[2]}" for c in IDENTITY_CASES])
def test_an_output_that_is_an_input_by_another_name_is_refused(prog, argv, option, kind,
                                                               spelling, tmp_path, capsys):
    folder = tmp_path / "inputs"
    (folder / "sub").mkdir(parents=True)
    source = folder / f"input.{'toml' if kind == 'vehicle' else 'json'}"
    source.write_text(CONTENT[kind])
    with contextlib.ExitStack() as stack:
        if spelling == "same path":
            output = source
        elif spelling == "hard link":
            output = tmp_path / f"hard{source.suffix}"
            os.link(source, output)
        elif spelling == "symlink":
            output = tmp_path / f"link{source.suffix}"
            output.symlink_to(source)
        elif spelling == "dir/../name":
            output = folder / "sub" / ".." / source.name
        else:
            output = stack.enter_context(bind_mount(folder, tmp_path / "alias")) / source.name
        full = [a.replace("{input}", str(source)) for a in argv] + [str(output)]
        code, out, err = run(prog, full, capsys)
        # --gains is the older spelling of --controller-file: refusals name the option itself
        named = "--controller-file" if option == "--gains" else option
        one_line_error(code, err, f"is the same file as {named}")
    assert source.read_text() == CONTENT[kind]  # the input is untouched


def test_two_outputs_that_are_one_new_file_by_two_names_are_refused(tmp_path, capsys):
    (tmp_path / "sub").mkdir()
    code, _, err = run("validate", [*FAST_BUMP, "--json", str(tmp_path / "sub" / ".." / "r.out"),
                                    "--recording", str(tmp_path / "r.out")], capsys)
    one_line_error(code, err, "is the same file as --json")
    with bind_mount(tmp_path / "sub", tmp_path / "alias"):
        code, _, err = run("validate", [*FAST_BUMP, "--json", str(tmp_path / "sub" / "r.out"),
                                        "--recording", str(tmp_path / "alias" / "r.out")],
                           capsys)
        one_line_error(code, err, "is the same file as --json")
    assert not (tmp_path / "sub" / "r.out").exists()


def test_an_input_reached_through_a_bind_mount_is_not_replaced_with_its_folder(tmp_path, capsys):
    out = earlier_output(tmp_path / "compare", "validate compare")
    gains(out / "g.json", "mine")  # not listed: refused anyway, and named as the input
    with bind_mount(out, tmp_path / "alias") as alias:
        code, _, err = run("validate", [*FAST_COMPARE, "--gains", str(alias / "g.json"),
                                        "--out", str(out)], capsys)
        one_line_error(code, err, "holds 'g.json', which is the input --")
    assert json.loads((out / "g.json").read_text())["name"] == "mine"


# -- 4. Two runs on one --out --------------------------------------------------------------------

def test_a_second_run_on_the_same_folder_refuses_in_one_line_and_neither_leaves_a_mix(
        tmp_path, capsys):
    out = earlier_output(tmp_path / "report", "validate report", names=("report.md",))
    before = tree(out)
    first = subprocess.Popen([str(BIN / "validate"), "report", "--reduced", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = first.stderr.readline()  # the work has started: the folder is claimed
        assert line.startswith("  "), line
        # Held mid-work (it neither finishes first on a loaded machine nor burns CPU meanwhile)
        first.send_signal(signal.SIGSTOP)
        assert (tmp_path / ".report.lock").exists()
        # The second run, in this process: another process than the one holding the lock
        code, stdout, err = run("validate", ["report", "--reduced", "--out", str(out)], capsys)
        assert code == EXIT_BAD_INPUT, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "another run is writing this folder" in lines[0], lines
        assert stdout == ""
    finally:
        first.send_signal(signal.SIGINT)  # pending until it runs again
        first.send_signal(signal.SIGCONT)
        _, err = first.communicate(timeout=300)
    assert first.returncode == 130 and "Traceback" not in err, err
    assert tree(out) == before  # the earlier output as it was: no mix
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]  # no lock, no partial


def test_a_run_that_fails_after_claiming_its_folder_releases_it(tmp_path, capsys):
    """In one process (the API, tests), a command that stops between its check and its swap
    leaves no lock: the next command on that folder runs."""
    out = tmp_path / "compare"
    code, _, err = run("validate", [*FAST_COMPARE, "--masses", "1e9", "--out", str(out)], capsys)
    one_line_error(code, err, "--masses")  # found after the folder was claimed
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    files.check_output_folder("--out", out, command="validate compare")
    with pytest.raises(InputError, match="this run already writes this folder"):
        files.check_output_folder("--out", out, command="validate compare")
    files.release_output_folders()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_lock_left_by_a_killed_run_does_not_block_the_next(tmp_path):
    out = tmp_path / "report"
    proc = subprocess.Popen([sys.executable, "-c",
                             "import sys, time; from suite import files; "
                             "files.check_output_folder('--out', sys.argv[1], command='x'); "
                             "print('held', flush=True); time.sleep(600)", str(out)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    with pytest.raises(InputError, match="another run is writing this folder"):
        files.check_output_folder("--out", out, command="x")
    proc.kill()
    proc.wait()
    assert (tmp_path / ".report.lock").exists()  # SIGKILL: the file stays, the lock does not
    files.check_output_folder("--out", out, command="x")
    files.release_output_folders()
    assert not (tmp_path / ".report.lock").exists()
