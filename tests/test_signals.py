"""SIGTERM and SIGHUP interrupt like Ctrl-C, and no worker process outlives its command.

Real signals (`os.kill`) to real processes: the policies of suite.signals in this process, the
pools of suite.cluster in a child interpreter, and the console scripts as subprocesses
(`designer design --workers 2`, `validate envelope/compare/report`). Worker processes are
found and checked through /proc (a child's parent pid; a zombie counts as ended)."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from suite import cli, cluster, files, signals
from suite.errors import EXIT_INTERRUPTED

BIN = Path(sys.executable).parent
TIMEOUT_S = 120


def children(pid: int) -> list[int]:
    """The pids whose parent is `pid` (from /proc/*/stat)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry))
    return out


def running(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_gone(pids, timeout_s: float = 5.0) -> list[int]:
    """The pids still running after up to `timeout_s`."""
    deadline = time.monotonic() + timeout_s
    while (alive := [p for p in pids if running(p)]) and time.monotonic() < deadline:
        time.sleep(0.05)
    return alive


def kill_all(pids) -> None:
    for p in pids:
        try:
            os.kill(p, signal.SIGKILL)
        except OSError:
            pass


def send(pid: int, sig: signal.Signals, *, group: bool) -> None:
    """`sig` to the process, or to its whole process group (as systemd or `timeout` do)."""
    if group:
        os.killpg(pid, sig)
    else:
        os.kill(pid, sig)


def start(argv, cwd: Path) -> subprocess.Popen:
    """A console script in its own session (its own process group)."""
    return subprocess.Popen([str(BIN / argv[0]), *argv[1:]], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def read_until(proc: subprocess.Popen, needle: str) -> list[str]:
    """stderr lines up to the first that holds `needle` (AssertionError at EOF)."""
    lines = []
    while True:
        line = proc.stderr.readline()
        lines.append(line)
        assert line, f"ended before {needle!r}: {lines}"
        if needle in line:
            return lines


# -- the policies, in this process ----------------------------------------------------------

def _self(sig: signal.Signals) -> None:
    os.kill(os.getpid(), sig)
    time.sleep(0.5)  # the handler runs at the next bytecode; never reached when it raises


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_each_interrupt_raises_once_then_is_only_counted(sig):
    before = {s: signal.getsignal(s) for s in signals.INTERRUPTS}
    with signals.interrupt_once() as state:
        with pytest.raises(KeyboardInterrupt):
            _self(sig)
        for later in signals.INTERRUPTS:  # a second and third of any kind: counted only
            os.kill(os.getpid(), later)
        time.sleep(0.05)
    assert state.count == 4
    assert signals.last_interrupt() == signal.SIGHUP.name
    assert {s: signal.getsignal(s) for s in signals.INTERRUPTS} == before  # restored


def test_deferred_counts_every_interrupt_and_raises_none():
    with signals.deferred_sigint() as state:
        for sig in signals.INTERRUPTS:
            os.kill(os.getpid(), sig)
        time.sleep(0.05)
    assert state.count == len(signals.INTERRUPTS) == 3


def test_a_signal_started_ignored_stays_ignored():
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    try:
        with signals.interrupts_raise() as state:
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(0.05)
            assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
        assert state.count == 0
        assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, previous)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_a_command_interrupted_by_sigterm_or_sighup_exits_130_naming_it(sig, capsys):
    ran = threading.Event()

    def run(args):
        ran.set()
        time.sleep(10)  # interrupted long before
        return 0

    command = cli.Command("wait", "waits", lambda p: None, run)
    threading.Timer(0.3, os.kill, (os.getpid(), sig)).start()
    start_s = time.monotonic()
    code = cli.run("prog", "test", [command], ["wait"])
    assert ran.is_set() and time.monotonic() - start_s < 5
    assert code == EXIT_INTERRUPTED == 130
    assert capsys.readouterr().err.strip() == f"prog wait: interrupted by {sig.name}"
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # main(argv) restores


# -- worker pools ---------------------------------------------------------------------------

def _disposition(_):
    return os.getpid(), [signal.getsignal(s) == signal.SIG_IGN for s in signals.INTERRUPTS]


def test_pool_workers_ignore_the_interrupts_and_are_ended_at_once_on_request():
    # Children of this process from earlier tests (a forkserver, a resource tracker) are not
    # the pool's: only the new ones count.
    before = set(children(os.getpid()))
    pool = cluster.process_pool(2)
    try:
        results = list(pool.map(_disposition, range(8)))
        assert all(all(ignored) for _, ignored in results)
        pids = sorted({pid for pid, _ in results} | (set(children(os.getpid())) - before))
        assert pids and all(running(p) for p in pids)
        slow = pool.submit(time.sleep, 30)  # a task still running when the pool is closed
        time.sleep(0.2)
        start_s = time.monotonic()
        cluster.close_pool(pool, now=True)
        assert time.monotonic() - start_s < 5  # the 30 s task is not waited for
        assert wait_gone(pids, 5.0) == []
        assert slow.done() and (slow.cancelled() or slow.exception() is not None)
    finally:
        kill_all(set(children(os.getpid())) - before)


@pytest.mark.parametrize("context", ["fork", "spawn", "forkserver"])
def test_pool_workers_end_when_their_parent_is_killed_by_sigkill(context, tmp_path):
    """With every start method (a fork server is the workers' parent there, Python 3.14's
    default on Linux): the pool works, and its workers exit once the command is gone."""
    script = tmp_path / "pool.py"
    script.write_text(
        "import multiprocessing, os, signal\n"
        "from suite import cluster\n"
        "if __name__ == '__main__':\n"
        f"    pool = cluster.process_pool(2, mp_context=multiprocessing.get_context({context!r}))\n"
        "    assert list(pool.map(abs, range(-4, 0))) == [4, 3, 2, 1]\n"
        "    print(' '.join(str(p) for p in pool._processes), flush=True)\n"
        "    os.kill(os.getpid(), signal.SIGKILL)\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=TIMEOUT_S, cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == -signal.SIGKILL, done.stderr
    pids = [int(p) for p in done.stdout.split()]
    assert len(pids) == 2
    try:
        assert wait_gone(pids, 3.0) == []  # reparented, they notice within 0.2 s and exit
    finally:
        kill_all(pids)


# -- the commands ---------------------------------------------------------------------------

@pytest.mark.parametrize("sig, group", [(signal.SIGTERM, False), (signal.SIGHUP, True)],
                         ids=["sigterm-to-the-command", "sighup-to-its-process-group"])
def test_an_interrupted_design_writes_the_best_gains_once_and_its_workers_end(sig, group,
                                                                             tmp_path):
    out = tmp_path / "g.json"
    # population 4: two LMI solves per worker before the first generation's line
    proc = start(["designer", "design", "--method", "ga", "--population", "4", "--generations",
                  "100000", "--workers", "2", "--out", str(out)], tmp_path)
    workers = []
    try:
        line = proc.stderr.readline()
        assert line.startswith("[   1/"), line  # the first generation is done
        workers = children(proc.pid)
        assert len(workers) == 2, workers
        send(proc.pid, sig, group=group)
        stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
        assert proc.returncode == EXIT_INTERRUPTED, stderr
        assert "Traceback" not in stderr, stderr
        assert stdout.count("wrote") == 1 and "interrupted; best so far: wrote" in stdout
        doc = json.loads(out.read_text())
        assert doc["interrupted"] is True and doc["stopped_by"] == "interrupted"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]  # no temporary
        assert wait_gone(workers) == []
    finally:
        proc.kill()
        kill_all(workers)


def test_sigterm_before_any_gains_were_evaluated_writes_nothing_and_ends_at_once(tmp_path):
    out = tmp_path / "g.json"
    proc = start(["designer", "design", "--method", "ga", "--population", "8", "--generations",
                  "100000", "--workers", "2", "--out", str(out)], tmp_path)
    workers = []
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while len(workers := children(proc.pid)) < 2:  # still building their problems
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGTERM)
        start_s = time.monotonic()
        stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
        assert proc.returncode == EXIT_INTERRUPTED, stderr
        assert time.monotonic() - start_s < 5  # the workers' first chunks are not waited for
        assert wait_gone(workers) == []
        if "[   1/" not in stderr:  # the signal came before the first generation (as a rule)
            assert "interrupted before any gains were evaluated; nothing written" in stderr
            assert list(tmp_path.iterdir()) == []
        else:
            assert json.loads(out.read_text())["interrupted"] is True
    finally:
        proc.kill()
        kill_all(workers)


# --smoke: the smallest run that still has many pool tasks left after the first
SWEEPS = {"envelope": ["--smoke"], "report": ["--smoke"],
          "compare": ["--controllers", "paper-state,skyhook", "--masses", "256,384", "--tests", "2",
                      "--bump-timestep-s", "1e-3"]}


@pytest.mark.parametrize("command", list(SWEEPS))
def test_sigterm_ends_the_workers_of_a_validate_pool_at_once(command, tmp_path):
    proc = start(["validate", command, *SWEEPS[command], "--workers", "2", "--out",
                  str(tmp_path / "out")], tmp_path)
    workers = []
    try:
        read_until(proc, " done (process pool, 2 workers)")  # the first task; others run
        workers = children(proc.pid)
        assert len(workers) == 2, workers
        os.kill(proc.pid, signal.SIGTERM)
        start_s = time.monotonic()
        _, stderr = proc.communicate(timeout=TIMEOUT_S)
        assert time.monotonic() - start_s < 15  # the running bumps are not waited for
        assert proc.returncode == EXIT_INTERRUPTED, stderr
        assert stderr.strip().splitlines()[-1] == f"validate {command}: interrupted by SIGTERM"
        assert "Traceback" not in stderr, stderr
        assert wait_gone(workers) == []
        assert list(tmp_path.iterdir()) == []  # no folder, no staging folder, no lock
    finally:
        proc.kill()
        kill_all(workers)


def test_sigterm_during_the_bench_throughput_ends_its_spawned_workers(tmp_path):
    # one repeat: the serial phase is not under test (the throughput phase runs 8 all the same)
    proc = start(["designer", "bench", "--repeats", "1", "--processes", "2"], tmp_path)
    workers = []
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while len(workers := children(proc.pid)) < 2:  # the pool of the throughput phase
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        time.sleep(1.0)
        workers = children(proc.pid)
        os.kill(proc.pid, signal.SIGTERM)
        _, stderr = proc.communicate(timeout=TIMEOUT_S)
        assert proc.returncode == EXIT_INTERRUPTED, stderr
        assert stderr.strip() == "designer bench: interrupted by SIGTERM"  # no traceback at exit
        assert wait_gone(workers) == []
    finally:
        proc.kill()
        kill_all(workers)


def _earlier(out: Path, command: str, marker: str) -> dict[str, bytes]:
    """A folder as an earlier run of `command` left it (its manifest included)."""
    with files.staged_folder(out, command=command) as folder:
        files.write_text(folder / marker, "earlier")
    return {p.name: p.read_bytes() for p in out.iterdir()}


def _interrupt_while_writing(argv, out: Path, sig: signal.Signals) -> tuple[subprocess.Popen,
                                                                             str]:
    """Start the command, send `sig` as soon as its staging folder appears beside `out`."""
    proc = start(argv, out.parent)
    deadline = time.monotonic() + 4 * TIMEOUT_S
    while not any(p.name.startswith(f".{out.name}.partial-") for p in out.parent.iterdir()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.005)
    time.sleep(0.01)  # inside the writing of the figures
    os.kill(proc.pid, sig)
    _, stderr = proc.communicate(timeout=TIMEOUT_S)
    return proc, stderr


def test_sigterm_while_compare_writes_leaves_the_earlier_folder_and_no_partial(tmp_path):
    out = tmp_path / "cmp"
    before = _earlier(out, "validate compare", "compare.md")
    proc, stderr = _interrupt_while_writing(
        ["validate", "compare", "--controllers", "paper-state", "--masses", "320",
         "--delays-ms", "0", "--tests", "1", "--bump-timestep-s", "1e-3", "--out", str(out)],
        out, signal.SIGTERM)
    assert proc.returncode == EXIT_INTERRUPTED, stderr
    assert "Traceback" not in stderr and stderr.strip().endswith("interrupted by SIGTERM")
    assert [p.name for p in tmp_path.iterdir()] == ["cmp"]  # no .cmp.partial-*, no lock
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.slow
def test_sigterm_while_report_writes_leaves_the_earlier_report_and_no_partial(tmp_path):
    out = tmp_path / "rep"
    before = _earlier(out, "validate report", "report.md")
    proc, stderr = _interrupt_while_writing(
        ["validate", "report", "--reduced", "--random-timestep-s", "0.005", "--workers", "2",
         "--out", str(out)], out, signal.SIGTERM)
    assert proc.returncode == EXIT_INTERRUPTED, stderr
    assert "Traceback" not in stderr and stderr.strip().endswith("interrupted by SIGTERM")
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
