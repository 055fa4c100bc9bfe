"""MuJoCo's own warnings reach the suite's one-line divergence report, not the terminal, and
MuJoCo writes no MUJOCO_LOG.TXT into the working folder (mjcf.mujoco_log). Real diverging
runs: a console script as a subprocess in a temporary working folder, a single rollout and a
`mujoco.batch.Batch` on two native threads in this process (MuJoCo's C output read at the
file-descriptor level, capfd)."""

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from designer.parameters import PAPER_CAR
from mjcf import mujoco_log
from mjcf.quarter_car import build_model
from suite.errors import EXIT_VERDICT
from validate.errors import DivergedError
from validate.sim.batch import rollout_mujoco_batch
from validate.sim.roads import Bump, sample
from validate.sim.rollout import rollout_mujoco

BIN = Path(sys.executable).parent
DT_S = 1e-3
CTRL_WARNING = "Nan, Inf or huge value in CTRL at ACTUATOR 0. The simulation is unstable."
# Positive sprung-velocity feedback: 5000 N s/m pumps the body mode (the deflection bound
# finds it first, MuJoCo warns later); 1e14 N s/m gives a command beyond MuJoCo's limit
# within steps (MuJoCo's warning finds it first).
PUMPING = [0.0, 0.0, 5000.0, 0.0]
ABSURD = [0.0, 0.0, 1e14, 0.0]


def _no_mujoco_output(text: str) -> None:
    assert "WARNING" not in text and "Nan, Inf" not in text, text


def test_the_suite_records_mujocos_warnings_and_keeps_a_handler_of_the_users():
    assert mujoco.get_mju_user_warning() == mujoco_log._MESSAGES.append
    assert mujoco_log.install() is True  # idempotent
    mine = []
    previous = mujoco.get_mju_user_warning()
    try:
        mujoco.set_mju_user_warning(mine.append)
        assert mujoco_log.install() is False
        assert mujoco.get_mju_user_warning() == mine.append  # not replaced
    finally:
        mujoco.set_mju_user_warning(previous)


def test_a_diverging_cli_run_names_mujocos_warning_and_writes_no_log(tmp_path):
    gains = tmp_path / "unstable.json"
    gains.write_text(json.dumps({"name": "unstable", "feedback": "state",
                                 "C": np.eye(4).tolist(), "K": [PUMPING, PUMPING],
                                 "vertex_sprung_mass_kg": [384, 256]}))
    done = subprocess.run([str(BIN / "validate"), "bump", "--mass", "320", "--controller",
                           "state", "--gains", str(gains), "--timestep-s", str(DT_S),
                           "--no-recording"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == EXIT_VERDICT, done.stderr
    _no_mujoco_output(done.stderr)
    lines = [line for line in done.stdout.splitlines() if line.startswith("DIVERGED")]
    assert len(lines) == 1, done.stdout
    assert "mujoco rollout of 'unstable' diverged" in lines[0]
    assert f"MuJoCo warned: {CTRL_WARNING}" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["unstable.json"]  # no MUJOCO_LOG.TXT


def test_a_single_rollout_reports_mujocos_words(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    road = sample(Bump(), duration_s=3.0, timestep_s=DT_S)
    with pytest.raises(DivergedError) as err:
        rollout_mujoco(build_model(PAPER_CAR, timestep_s=DT_S), np.array([ABSURD]), road,
                       delay_steps=0, controller="absurd")
    message = str(err.value)
    assert message.startswith("mujoco rollout of 'absurd' diverged by t = ")
    assert f"MuJoCo warned: {CTRL_WARNING} (" in message and "\n" not in message
    assert any(CTRL_WARNING in m for m in mujoco_log._MESSAGES)
    out, errors = capfd.readouterr()
    _no_mujoco_output(out + errors)
    assert list(tmp_path.iterdir()) == []


def test_batch_threads_report_to_the_same_handler_per_simulation(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    qc = build_model(PAPER_CAR, timestep_s=DT_S)
    road = sample(Bump(), duration_s=3.0, timestep_s=DT_S)
    F = np.array([np.zeros(4), ABSURD, np.zeros(4), PUMPING])
    out = rollout_mujoco_batch([qc] * 4, F, [road] * 4, delay_steps=0, nthread=2)
    assert out.diverged[0] is None and out.diverged[2] is None
    assert f"MuJoCo warned: {CTRL_WARNING}" in out.diverged[1]
    assert out.diverged[1].startswith("mujoco rollout diverged by t = ")
    # marked by the deflection bound first; MuJoCo's warning, given later, is appended
    assert "deflection beyond" in out.diverged[3] and "; then MuJoCo warned: " in out.diverged[3]
    printed, errors = capfd.readouterr()
    _no_mujoco_output(printed + errors)
    assert list(tmp_path.iterdir()) == []
