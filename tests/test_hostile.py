"""Hostile input and a misbehaving machine, class by class. Every case runs the real command
(in-process through main(argv), or as a subprocess where a signal, a pipe or a mount is
involved) and checks how it ends: the exit code, one line on stderr naming the value, and
what is (not) left on disk.

Root bypasses permission bits, so "read-only" is a read-only tmpfs mount made for the test
(skipped where mounting is not allowed) and "not writable" otherwise a path whose parent is a
regular file; device nodes are never targeted (a FIFO stands for "not a regular file")."""

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from cli_run import BIN, one_line_error, run

from suite import files
from suite.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_VERDICT,
    EXIT_WRITE_FAILED,
    InputError,
    WriteError,
)

PAPER_STATE = json.loads((Path(__file__).resolve().parents[1] / "designer" / "data"
                          / "paper_state_feedback.json").read_text())


def _mount(target: Path, options: str) -> bool:
    target.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(target)],
                          capture_output=True)
    return done.returncode == 0


def _tmpfs(target: Path, options: str):
    if not _mount(target, options):
        pytest.skip(f"cannot mount a tmpfs ({options}) here")
    yield target
    subprocess.run(["umount", str(target)], check=False)


@pytest.fixture
def read_only_dir(tmp_path):
    yield from _tmpfs(tmp_path / "ro", "ro,size=64k")


@pytest.fixture
def full_disk_dir(tmp_path):
    """A 64 KiB tmpfs: a JSON fits, a recording does not."""
    yield from _tmpfs(tmp_path / "full", "size=64k")


@pytest.fixture
def gains_file(tmp_path):
    def write(content, name="g.json"):
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content if isinstance(content, str) else json.dumps(content))
        return path
    return write


# -- 1. Outputs are checked before any work -----------------------------------------------------

FILE_OUTPUTS = [
    ("validate", ["bump", "--mass", "256", "--controller", "passive", "--no-recording", "--json"]),
    ("validate", ["bump", "--mass", "256", "--controller", "passive", "--recording"]),
    ("validate", ["random", "--mass", "256", "--controller", "passive", "--tests", "1",
                  "--no-recording", "--json"]),
    ("validate", ["random", "--mass", "256", "--controller", "passive", "--tests", "1",
                  "--recording"]),
    ("designer", ["certify", "--json"]),
    ("designer", ["bench", "--repeats", "1", "--processes", "0", "--json"]),
    ("designer", ["design", "--generations", "1", "--workers", "1", "--out"]),
]
IDS = [" ".join(a[:1] + a[-1:]) for _, a in FILE_OUTPUTS]


def _bad_output(kind, tmp_path):
    if kind == "missing folder":
        return tmp_path / "missing" / "x.out", "does not exist"
    if kind == "parent is a file":
        (tmp_path / "plain").write_text("x")
        return tmp_path / "plain" / "x.out", "is not a folder"
    if kind == "a folder":
        (tmp_path / "adir").mkdir()
        return tmp_path / "adir", "is a folder"
    if kind == "a FIFO":
        os.mkfifo(tmp_path / "fifo")
        return tmp_path / "fifo", "not a regular file"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["missing folder", "parent is a file", "a folder", "a FIFO"])
@pytest.mark.parametrize("prog, argv", FILE_OUTPUTS, ids=IDS)
def test_a_bad_output_file_is_refused_before_any_work(prog, argv, kind, tmp_path, capsys):
    path, reason = _bad_output(kind, tmp_path)
    code, out, err = run(prog, [*argv, str(path)], capsys)
    one_line_error(code, err, argv[-1], reason)
    assert out == ""


@pytest.mark.parametrize("prog, argv", FILE_OUTPUTS, ids=IDS)
def test_an_output_on_a_read_only_mount_is_refused_before_any_work(prog, argv, read_only_dir,
                                                                    capsys):
    code, out, err = run(prog, [*argv, str(read_only_dir / "x.out")], capsys)
    one_line_error(code, err, argv[-1], "not writable", "Read-only")
    assert out == ""


def test_the_default_recordings_folder_is_checked_before_any_work(tmp_path, capsys,
                                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "recordings").write_text("a file where the folder should be")
    code, out, err = run("validate", ["bump", "--mass", "256", "--controller", "passive"], capsys)
    one_line_error(code, err, "recordings", "not a folder")


@pytest.mark.parametrize("command", ["report", "envelope"])
def test_a_bad_output_folder_is_refused_before_any_work(command, tmp_path, capsys,
                                                         gains_file):
    (tmp_path / "plain").write_text("x")
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "thesis.tex").write_text("someone's work")
    os.mkfifo(tmp_path / "fifo")
    marker = "report.md" if command == "report" else "envelope.md"
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / marker).write_text("old")
    inside = gains_file(PAPER_STATE, name="g.json")
    shutil.move(inside, earlier / "g.json")
    cases = [
        (["--out", str(tmp_path / "plain")], "is not a folder"),
        (["--out", str(tmp_path / "fifo")], "is not a folder"),
        (["--out", str(tmp_path / "plain" / "sub")], "is not a folder"),
        (["--out", str(busy)], "holds 'thesis.tex', which no earlier validate"),
        (["--out", str(earlier), "--gains", str(earlier / "g.json")], "lies inside"),
    ]
    for argv, reason in cases:
        code, out, err = run("validate", [command, "--reduced", *argv], capsys)
        one_line_error(code, err, reason)
    assert (busy / "thesis.tex").read_text() == "someone's work"


def test_an_output_folder_on_a_read_only_mount_is_refused(read_only_dir, capsys):
    code, _, err = run("validate", ["envelope", "--reduced", "--out", str(read_only_dir / "e")],
                       capsys)
    one_line_error(code, err, "not writable")


def test_an_output_that_is_an_input_or_another_output_is_refused(tmp_path, capsys, gains_file):
    g = gains_file(PAPER_STATE)
    link = tmp_path / "link.json"
    link.symlink_to(g)
    same = tmp_path / "same.out"
    cases = [
        ("validate", ["bump", "--mass", "256", "--json", str(same), "--recording", str(same)],
         "is the same file as --json"),
        ("validate", ["bump", "--mass", "256", "--gains", str(g), "--json", str(g)],
         "is the same file as --controller-file"),
        ("validate", ["bump", "--mass", "256", "--gains", str(g), "--json", str(link)],
         "is the same file as --controller-file"),
        ("validate", ["random", "--mass", "256", "--gains", str(g), "--recording", str(g)],
         "is the same file as --controller-file"),
        ("designer", ["certify", "--gains", str(g), "--json", str(g)], "same file as --controller-file"),
    ]
    (tmp_path / "C.json").write_text("[[1, 0, 0, 0], [0, 0, 1, 0]]")
    cases.append(("designer", ["design", "--C", str(tmp_path / "C.json"), "--out",
                               str(tmp_path / "C.json")], "same file as --C"))
    for prog, argv, reason in cases:
        code, out, err = run(prog, argv, capsys)
        one_line_error(code, err, reason)
    assert json.loads(g.read_text()) == PAPER_STATE  # the input is untouched


def test_a_symlinked_output_is_written_through_and_stays_a_link(tmp_path, capsys):
    target_dir = tmp_path / "elsewhere"
    target_dir.mkdir()
    target = target_dir / "results.json"
    target.write_text("{}")
    link = tmp_path / "results.json"
    link.symlink_to(target)
    code, _, _ = run("validate", ["bump", "--mass", "256", "--controller", "passive",
                                  "--timestep-s", "1e-3", "--no-recording", "--json", str(link)],
                     capsys)
    assert code == EXIT_OK
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text())["mass_kg"] == 256.0
    assert sorted(p.name for p in target_dir.iterdir()) == ["results.json"]  # no temporary


# -- 2. A failure after the work is never mistaken for a verdict ------------------------------


def test_a_full_disk_after_the_work_is_exit_3_with_no_partial_file(full_disk_dir, capsys):
    # (at 1 ms steps the passive bump's recording is still over 1 MB)
    code, out, err = run("validate", ["bump", "--mass", "256", "--controller", "passive",
                                      "--timestep-s", "1e-3", "--json",
                                      str(full_disk_dir / "r.json"), "--recording",
                                      str(full_disk_dir / "r.rrd")], capsys)
    assert code == EXIT_WRITE_FAILED and code != EXIT_VERDICT
    last = err.strip().splitlines()[-1]
    assert "the work was done but could not write" in last and "r.rrd" in last
    assert "No space left on device" in last and "Traceback" not in err
    # The JSON (written first) is whole; the recording left nothing, not even a temporary.
    assert sorted(p.name for p in full_disk_dir.iterdir()) == ["r.json"]
    assert json.loads((full_disk_dir / "r.json").read_text())["mass_kg"] == 256.0


def test_a_folder_removed_during_the_work_is_exit_3(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    # a coarse passive bump, held (SIGSTOP) while the folder is removed mid-run: however fast
    # the run, the folder is gone before it writes
    proc = subprocess.Popen([str(BIN / "validate"), "bump", "--mass", "256", "--controller",
                             "passive", "--timestep-s", "1e-3", "--no-recording", "--json",
                             str(out / "r.json")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # the first progress line: the simulation has started
    proc.send_signal(signal.SIGSTOP)
    try:
        assert "passive" in first, first
        shutil.rmtree(out)
    finally:
        proc.send_signal(signal.SIGCONT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_WRITE_FAILED, err
    assert "could not write" in err and "Traceback" not in err
    assert not out.exists()


def test_a_broken_or_closed_stdout_loses_no_file_and_prints_no_traceback(tmp_path):
    result = tmp_path / "r.json"
    # a coarse passive bump: the output, not the numbers, is under test
    command = (f"{BIN / 'validate'} bump --mass 256 --controller passive --timestep-s 1e-3 "
               f"--no-recording --json {result} | head -1; exit ${{PIPESTATUS[0]}}")
    done = subprocess.run(["bash", "-c", command], capture_output=True, text=True, timeout=120)
    assert done.returncode == EXIT_OK, done.stderr
    assert done.stdout.startswith("Vehicle paper-table-1") and len(done.stdout.splitlines()) == 1
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr
    assert json.loads(result.read_text())["mass_kg"] == 256.0
    result.unlink()
    done = subprocess.run(["bash", "-c", f"{BIN / 'validate'} bump --mass 256 --controller "
                                         f"passive --timestep-s 1e-3 --no-recording "
                                         f"--json {result} >&-"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == EXIT_OK and "Traceback" not in done.stderr, done.stderr
    assert json.loads(result.read_text())["mass_kg"] == 256.0


# -- 3. Work is bounded; NaN and Infinity never reach a file or exit 0 -------------------------

BOUNDED = [
    (["bump", "--mass", "256", "--timestep-s", "1e-9"], "over the cap of 1e+06"),
    (["bump", "--mass", "256", "--speed-kmh", "0.001"], "over the cap of 1e+06"),
    (["bump", "--mass", "256", "--bump-length-m", "1e4"], "over the cap of 1e+06"),
    (["bump", "--mass", "256", "--bump-length-m", "0.001", "--speed-kmh", "100"],
     "needs at least 20"),
    (["random", "--mass", "256", "--tests", "1000000000"], "--tests must be in [1, 100000]"),
    (["random", "--mass", "256", "--tests", "100000"], "over the cap of 3e+08"),
    (["random", "--mass", "256", "--speed-kmh", "0.001"], "over the cap of 1e+06"),
    # (a window under 20 steps needs a speed beyond the scale bounds, which refuse it first)
    (["random", "--mass", "256", "--speed-kmh", "1e9"], "--speed-kmh 1e+09 km/h is outside"),
    (["random", "--mass", "256", "--timestep-s", "1e-8"], "over the cap of 1e+06"),
    (["report", "--random-timestep-s", "1e-8"], "over the cap of 1e+06"),
]


@pytest.mark.parametrize("argv, reason", BOUNDED, ids=[" ".join(a[2:]) for a, _ in BOUNDED])
def test_unbounded_work_is_refused_up_front_with_the_cap_named(argv, reason, tmp_path, capsys):
    code, out, err = run("validate", [*argv, "--no-recording"] if argv[0] != "report" else
                         [*argv, "--out", str(tmp_path / "r")], capsys)
    one_line_error(code, err, reason)


@pytest.mark.parametrize("argv, reason", [
    (["design", "--population", "100000000"], "over the cap of 5e+06"),
    (["design", "--method", "ga", "--runs", "1000000000"], "over the cap of 5e+06"),
    (["design", "--workers", "100000"], "workers must be in [1, 256]"),
    (["bench", "--repeats", "1000000000"], "--repeats must be in [1, 10000]"),
    (["bench", "--processes", "100000"], "--processes must be in [0, 256]"),
])
def test_unbounded_design_work_is_refused_up_front(argv, reason, tmp_path, capsys):
    extra = ["--out", str(tmp_path / "g.json")] if argv[0] == "design" else []
    code, out, err = run("designer", [*argv, *extra], capsys)
    one_line_error(code, err, reason)


@pytest.mark.parametrize("prog, argv, named", [
    ("validate", ["bump", "--mass", "nan"], "--mass must be finite and > 0, got nan"),
    ("validate", ["bump", "--mass", "inf"], "--mass must be finite and > 0, got inf"),
    ("validate", ["bump", "--mass", "256", "--delay-ms", "nan"], "--delay-ms"),
    ("validate", ["bump", "--mass", "256", "--speed-kmh", "inf"], "--speed-kmh"),
    ("validate", ["bump", "--mass", "256", "--tyre-damping-n-s-per-m", "nan"], "nan"),
    ("validate", ["random", "--mass", "256", "--speed-kmh", "-inf"], "--speed-kmh"),
    ("validate", ["envelope", "--gamma2", "inf"], "--gamma2"),
    ("designer", ["certify", "--delay-bound-ms", "nan"], "--delay-bound-ms"),
    ("designer", ["certify", "--gamma2", "inf"], "--gamma2"),
    ("designer", ["design", "--mass-min-kg", "nan", "--out", "x.json"], "--mass-min-kg"),
    ("designer", ["design", "--seed", "-1", "--out", "x.json"], "--seed"),
])
def test_non_finite_and_nonsense_numbers_are_exit_2(prog, argv, named, capsys, tmp_path,
                                                   monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(prog, argv, capsys)
    one_line_error(code, err, named)


def _strict(text: str):
    def refuse(name):
        raise AssertionError(f"{name} in a JSON file")
    return json.loads(text, parse_constant=refuse)


def test_a_diverged_run_writes_no_nan_and_exits_1(tmp_path, capsys, unstable_state_gains_path):
    out = tmp_path / "r.json"
    code, _, _ = run("validate", ["random", "--mass", "320", "--controller", "state", "--tests",
                                  "1", "--gains", str(unstable_state_gains_path), "--json",
                                  str(out), "--no-recording"], capsys)
    assert code == EXIT_VERDICT
    doc = _strict(out.read_text())
    state = next(r for r in doc["results"] if r["controller"] == "unstable")
    assert state["diverged"] and state["rms"]["sprung_accel_m_per_s2"] is None
    cert = tmp_path / "c.json"
    code, _, _ = run("designer", ["certify", "--gains", str(unstable_state_gains_path),
                                  "--json", str(cert)], capsys)
    assert code == EXIT_VERDICT
    doc = _strict(cert.read_text())
    assert doc["certified"] is False and doc["gamma1"] == "inf"


def test_the_json_convention_refuses_nan_and_marks_unbounded():
    assert files.json_value([float("inf"), float("-inf"), float("nan"), np.float32(2.5)]) == [
        "inf", "-inf", None, 2.5]
    assert files.number_or_unbounded("inf") == float("inf")
    with pytest.raises(InputError, match="NaN is not a JSON number"):
        files.parse_json('{"a": NaN}', source="x")


# -- 4. Input files are read defensively ------------------------------------------------------

def _gains(**changes):
    data = json.loads(json.dumps(PAPER_STATE))
    data.update(changes)
    return data


def _literal(text: str) -> str:
    """The paper's gains with the first vertex mass written as `text` in the JSON source."""
    return json.dumps(_gains(vertex_sprung_mass_kg=["@@", 256.0])).replace('"@@"', text)


BAD_FILES = [
    ("over the size cap", lambda: json.dumps(_gains(pad="x" * (2 << 20))), "over the cap"),
    ("not UTF-8", lambda: b'{"name": "\xff\xfe"}', "not UTF-8"),
    ("a number as a string", lambda: _gains(K=[["-2852.9", 2837.2, -2667.6, -43.5],
                                               [-2960.8, 2811.7, -2416.0, -46.9]]),
     "K[0][0] must be a number, got '-2852.9'"),
    ("a boolean", lambda: _gains(vertex_sprung_mass_kg=[True, 256]),
     "vertex_sprung_mass_kg[0] must be a number, got True"),
    ("NaN", lambda: _literal("NaN"), "NaN is not a JSON number"),
    ("Infinity", lambda: _literal("Infinity"), "Infinity is not a JSON number"),
    ("a huge number", lambda: _literal("1e999"), "must be finite"),
    ("a negative mass", lambda: _gains(vertex_sprung_mass_kg=[-384, 256]), "must be > 0"),
    ("duplicated masses", lambda: _gains(vertex_sprung_mass_kg=[384, 384]), "distinct"),
    ("masses that do not span the range", lambda: _gains(vertex_sprung_mass_kg=[300, 301]),
     "[300, 301] does not span the design range 256-384 kg"),
    ("an all-zero C", lambda: _gains(C=[[0, 0, 0, 0]] * 4), "C must measure something"),
    ("a duplicate key", lambda: json.dumps(_gains())[:-1] + ', "K": [[1, 2, 3, 4]]}',
     "duplicate key 'K'"),
    ("a JSON array", lambda: [1, 2, 3], "top level must be a JSON object"),
    ("a ragged matrix", lambda: _gains(K=[[1, 2, 3, 4], [1, 2]]), "rectangular"),
    ("a string gamma2", lambda: _gains(gamma2="20"), "gamma2 must be a number"),
]


@pytest.mark.parametrize("prog, argv", [
    ("validate", ["bump", "--mass", "256", "--no-recording", "--gains"]),
    ("designer", ["certify", "--gains"]),
], ids=["validate bump", "designer certify"])
@pytest.mark.parametrize("what, content, reason", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_a_bad_input_file_is_exit_2_naming_the_file_and_field(prog, argv, what, content,
                                                             reason, gains_file, capsys):
    path = gains_file(content())
    code, out, err = run(prog, [*argv, str(path)], capsys)
    one_line_error(code, err, reason)
    assert out == ""
    if what != "over the size cap":
        assert str(path) in err


def test_gains_not_spanning_the_range_are_refused_by_every_command(gains_file, tmp_path, capsys):
    path = gains_file(_gains(vertex_sprung_mass_kg=[300, 301]))
    for command in (["report", "--reduced", "--out", str(tmp_path / "r")],
                    ["envelope", "--reduced", "--out", str(tmp_path / "e")],
                    ["random", "--mass", "320", "--no-recording"]):
        code, _, err = run("validate", [*command, "--gains", str(path)], capsys)
        one_line_error(code, err, "does not span the design range 256-384 kg")


def test_an_input_that_is_a_folder_or_a_fifo_is_refused_without_hanging(tmp_path, capsys):
    os.mkfifo(tmp_path / "fifo")  # opening it for reading would block forever
    for path in (tmp_path, tmp_path / "fifo"):
        code, _, err = run("validate", ["bump", "--mass", "256", "--no-recording", "--gains",
                                        str(path)], capsys)
        one_line_error(code, err, "not a regular file")
        code, _, err = run("designer", ["design", "--C", str(path), "--out",
                                        str(tmp_path / "o.json")], capsys)
        one_line_error(code, err, "not a regular file")


@pytest.mark.parametrize("C, reason", [
    ('[["1", 0, 0, 0]]', "--C[0][0] must be a number, got '1'"),
    ("[[0, 0, 0, 0]]", "C must measure something"),
    ("[[1, 0, 0, NaN]]", "NaN is not a JSON number"),
    ("[[true, 0, 0, 0]]", "must be a number, got True"),
])
def test_a_bad_measurement_matrix_is_exit_2(C, reason, tmp_path, capsys):
    code, _, err = run("designer", ["design", "--C", C, "--out", str(tmp_path / "g.json")], capsys)
    one_line_error(code, err, reason)


def test_a_model_mujoco_refuses_is_exit_2_in_one_line(capsys):
    code, _, err = run("validate", ["bump", "--mass", "1e-300", "--allow-mass-outside-range",
                                    "--no-recording"], capsys)
    # refused before MuJoCo sees it: the mass is outside the scale of designer/vehicle.py
    # (which keeps every mass far above MuJoCo's mjMINVAL); MuJoCo's own refusal is the net
    one_line_error(code, err, "--mass 1e-300 kg", "outside [0.001, 1e+06] kg")


# -- 5. Signals ---------------------------------------------------------------------------------

@pytest.mark.parametrize("workers", ["1", "2"])
def test_any_number_of_ctrl_c_during_design_writes_the_best_gains_once(workers, tmp_path):
    out = tmp_path / "g.json"
    # population 4: the smallest that gives each of 2 workers work (4 LMI solves a generation)
    proc = subprocess.Popen([str(BIN / "designer"), "design", "--method", "ga", "--population",
                             "4", "--generations", "100000", "--workers", workers, "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    assert line.startswith("[   1/"), line  # the first generation is done
    for _ in range(6):
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_INTERRUPTED, stderr
    assert "Traceback" not in stderr, stderr
    doc = json.loads(out.read_text())
    assert doc["interrupted"] is True and doc["stopped_by"] == "interrupted"
    assert len(doc["K"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]  # once, no temporary
    assert "interrupted; best so far: wrote" in stdout


def test_an_interrupted_envelope_leaves_the_earlier_folder_as_it_was(tmp_path):
    out = tmp_path / "env"
    with files.staged_folder(out, command="validate envelope") as folder:  # an earlier run's
        (folder / "envelope.md").write_text("earlier")
    # --smoke: its first task is the smallest, and more than one are left after it
    proc = subprocess.Popen([str(BIN / "validate"), "envelope", "--smoke", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    assert "envelope" in line, line
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_INTERRUPTED and "Traceback" not in stderr, stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["env"]  # no staging folder left
    assert sorted(p.name for p in out.iterdir()) == ["envelope.md", "manifest.json"]
    assert (out / "envelope.md").read_text() == "earlier"


def test_a_staged_folder_swaps_in_only_when_complete(tmp_path):
    out = tmp_path / "report"
    with files.staged_folder(out, command="validate report") as folder:
        files.write_text(folder / "report.md", "earlier")
    with pytest.raises(KeyboardInterrupt), files.staged_folder(out, command="validate report") \
            as folder:
        files.write_text(folder / "report.md", "new")
        files.write_text(folder / "half.png", "half")
        raise KeyboardInterrupt  # Ctrl-C in the middle of writing the figures
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "report.md"]
    assert (out / "report.md").read_text() == "earlier"
    with files.staged_folder(out, command="validate report") as folder:
        files.write_text(folder / "report.md", "new")
    assert (out / "report.md").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_failed_write_raises_write_error_and_leaves_no_temporary(full_disk_dir):
    with pytest.raises(WriteError, match="No space left on device"):
        files.write_bytes(full_disk_dir / "big.bin", b"x" * (1 << 20))
    assert list(full_disk_dir.iterdir()) == []


@pytest.mark.parametrize("address, reason", [
    ("foo", "is not a Dask scheduler address of the form tcp://HOST:PORT"),
    ("tcp://host", "is not a Dask scheduler address"),
    ("tcp://127.0.0.1:99999", "port 1-65535"),
    ("tcp://127.0.0.1:1", "cannot reach the Dask scheduler"),
])
def test_a_malformed_or_unreachable_scheduler_is_one_line_within_seconds(address, reason,
                                                                        tmp_path):
    start = time.perf_counter()
    done = subprocess.run([str(BIN / "designer"), "design", "--scheduler", address, "--out",
                           str(tmp_path / "g.json")], capture_output=True, text=True, timeout=60)
    elapsed = time.perf_counter() - start
    assert done.returncode == EXIT_BAD_INPUT, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and reason in lines[0], done.stderr
    assert elapsed < 15.0  # connect timeout 3 s plus start-up; never the default 30 s+
    assert not (tmp_path / "g.json").exists()
