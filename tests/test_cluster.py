"""Sweeps on a cluster: `validate report`, `envelope` and `compare` split their work into
tasks that run in this process, on a local process pool or on a real local Dask cluster
(processes, not threads), and give the same numbers everywhere."""

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from suite import files
from suite.cluster import TaskRunner, call, run_tasks
from validate.cli import main as validate_main

BIN = Path(__file__).resolve().parents[1] / ".venv" / "bin"


def _without_times(x):
    """A JSON document without what measures time (timings, solver times)."""
    if isinstance(x, dict):
        return {k: _without_times(v) for k, v in x.items()
                if not (k.endswith("time_s") or k in ("timings_s", "costs"))}
    return [_without_times(v) for v in x] if isinstance(x, list) else x


def _numbers(path: Path):
    """A JSON file without what measures time."""
    return _without_times(json.loads(path.read_text()))


def _assert_same(a, b, path="") -> None:
    """Equal documents, numbers to round-off: a worker process may take another FFT or BLAS
    path than this one (measured: PSD values differ by 2e-16 relative on Dask workers)."""
    assert type(a) is type(b), path
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _assert_same(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, list) and a and all(isinstance(x, float) for x in a + b):
        # A spectrum or a series: round-off relative to its largest value.
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * max(map(abs, a)),
                                   err_msg=path)
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-300), path
    else:
        assert a == b, path


def test_the_task_runner_keeps_order_and_raises_a_tasks_error():
    tasks = [(math.isclose, {"a": float(i), "b": 2.0}) for i in range(6)]
    with TaskRunner(n_workers=2) as pool:
        assert pool.map(call, tasks) == [i == 2 for i in range(6)]
        with pytest.raises(TypeError):
            pool.map(call, [(math.isclose, {"x": 1.0})] * 3)
    assert run_tasks(None, math.isclose, [{"a": 1.0, "b": 1.0}]) == [True]


# One mass: every kind of compare task (bumps, road slices, certificate, exact grid; static
# gains and an lti controller) with half the bumps; the split and its merge are what is checked.
COMPARE_ARGV = ["compare", "--controllers", "paper-state,hinf", "--masses", "256", "--delays-ms",
                "0,50", "--tests", "1"]


@pytest.fixture(scope="module")
def compared_here(tmp_path_factory):
    """compare.json of COMPARE_ARGV run in this process: the reference of the Dask run and
    of the local pool's (one run for both)."""
    out = tmp_path_factory.mktemp("compare") / "here"
    assert validate_main([*COMPARE_ARGV, "--out", str(out)]) == 0
    return _numbers(out / "compare.json")


def test_a_sweep_on_a_local_pool_gives_the_numbers_of_the_local_run(tmp_path, compared_here):
    assert validate_main([*COMPARE_ARGV, "--out", str(tmp_path / "pool"), "--workers", "2"]) == 0
    _assert_same(compared_here, _numbers(tmp_path / "pool" / "compare.json"))


@pytest.mark.parametrize("command", ["report", "envelope", "compare"])
@pytest.mark.parametrize("argv, message", [
    (["--workers", "0"], "--workers must be in [1, 1024], got 0"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "not both"),
    (["--scheduler", "localhost"], "is not a Dask scheduler address of the form tcp://HOST:PORT"),
])
def test_bad_cluster_options_are_one_line_and_exit_2(tmp_path, capsys, command, argv, message):
    out = tmp_path / "out"
    assert validate_main([command, "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_an_unreachable_scheduler_is_exit_2_within_seconds(tmp_path):
    pytest.importorskip("distributed")
    done = subprocess.run([str(BIN / "validate"), "compare", "--controllers", "skyhook",
                           "--masses", "320", "--delays-ms", "0", "--tests", "1", "--out",
                           str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    assert "cannot reach the Dask scheduler 'tcp://127.0.0.1:1'" in done.stderr
    assert not (tmp_path / "o").exists()


def test_random_roads_split_into_tasks_merge_to_the_whole_run_exactly():
    """Every simulation is independent: the parts of split_random, run one by one and merged,
    give run_random's cases in its order, every RMS and PSD value identical."""
    from designer.gains import paper_gains
    from validate.scenarios.random import RandomScenario, merge_random, run_random, split_random
    from validate.sim.controllers import Controller

    # On a 5 ms step (a fifth of the steps): the split is exact on any grid.
    scenario = RandomScenario(controllers=(Controller("state", paper_gains("state")),),
                              sprung_masses_kg=(256.0, 384.0), delays_s=(0.0, 0.01, 0.02),
                              n_roads=3, psd_delays_s=(0.01,), keep_road=1, timestep_s=5e-3)
    parts = split_random(scenario, sims_per_task=6)  # 2 delays x 3 roads per active part
    assert len(parts) == 2 + 2 * 2 and all(not p.with_passive for p in parts)
    whole = run_random(scenario)
    merged = merge_random(scenario, [run_random(p) for p in parts])
    key = [(c.model, c.controller, c.sprung_mass_kg, c.delay_s) for c in whole.cases]
    assert key == [(c.model, c.controller, c.sprung_mass_kg, c.delay_s) for c in merged.cases]
    for a, b in zip(whole.cases, merged.cases, strict=True):
        for q in a.rms:
            np.testing.assert_array_equal(a.rms[q], b.rms[q])
        if a.psd_accel_m2_per_s4_per_hz is not None:
            np.testing.assert_array_equal(a.psd_accel_m2_per_s4_per_hz,
                                          b.psd_accel_m2_per_s4_per_hz)
    assert whole.trajectories.keys() == merged.trajectories.keys()


# -- on a real local Dask cluster: these tests come last, so the cluster (module-scoped) runs
# only while they do (an idle scheduler and its workers cost CPU for as long as they live).

@pytest.fixture(scope="module")
def dask_scheduler():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_compare_on_dask_gives_the_numbers_of_the_local_run(tmp_path, dask_scheduler,
                                                            compared_here):
    assert validate_main([*COMPARE_ARGV, "--out", str(tmp_path / "dask"),
                          "--scheduler", dask_scheduler]) == 0
    _assert_same(compared_here, _numbers(tmp_path / "dask" / "compare.json"))


# Every sweep splits into tasks of its own; each must give the local run's numbers on Dask.
# The envelope (43 s on the 2-core machine) and the whole report command with the slow tests;
# compare above, the report's tasks without its figures below.
@pytest.mark.slow
@pytest.mark.parametrize("command, argv, document", [
    ("envelope", ["--reduced"], "envelope.json"),
    ("report", ["--reduced"], "report.json"),
])
def test_a_sweep_on_dask_gives_the_numbers_of_the_local_run(tmp_path, dask_scheduler, command,
                                                          argv, document):
    local, on_dask = tmp_path / "local", tmp_path / "dask"
    assert validate_main([command, *argv, "--out", str(local)]) in (0, 1)
    assert validate_main([command, *argv, "--out", str(on_dask),
                          "--scheduler", dask_scheduler]) in (0, 1)
    _assert_same(_numbers(local / document), _numbers(on_dask / document))


def test_the_reports_tasks_on_dask_give_the_numbers_of_the_local_run(dask_scheduler):
    """Every task of `validate report` (bumps, random-road slices, certificates, robustness
    maps) on the Dask cluster, against this process: its report.json document, without the
    figures the command draws from it (passive and state feedback at the smoke size: the
    same kinds of task, less work in each; the smoke size solves no LMI, so the certificate
    task is run on its own)."""
    from validate.present.json_doc import report_json
    from validate.scenarios.report import ReportConfig, build_report, certificate_summary
    from validate.sim.controllers import select_controllers

    def document(result):  # as report.json holds it
        return _without_times(json.loads(files.json_text(report_json(result))))

    passive_and_state = select_controllers("all")[:2]  # each kind of task, a third less work
    config = ReportConfig(chosen=passive_and_state, smoke=True, random_timestep_s=5e-3)
    local = document(build_report(config))
    vehicle = config.vehicle
    task = [dict(gains=passive_and_state[1].gains, car=vehicle.car,
                 delay_bound_s=vehicle.delay_bound_s)]
    local_certificate = run_tasks(None, certificate_summary, task)
    with TaskRunner(scheduler=dask_scheduler) as runner:
        on_dask = document(build_report(config, runner=runner))
        certificate_on_dask = run_tasks(runner, certificate_summary, task)
    _assert_same(local, on_dask)
    _assert_same(_without_times(json.loads(files.json_text(local_certificate))),
                 _without_times(json.loads(files.json_text(certificate_on_dask))))
    assert local_certificate[0]["available"]
