"""Hidden-case review of issues 17 ("Safe with any file") and 18 ("Off the paper's path"): each
test is a case the other test files did not try and that failed before its fix. Real commands
on real files (in-process through main(argv), or a subprocess where the process is at stake),
small sizes: a coarse bump, one road, two frequencies."""

import json
import textwrap
from pathlib import Path

import pytest
from cli_run import run

import validate
from suite.errors import EXIT_OK, InputError

ROOT = Path(__file__).resolve().parents[1]
PAPER_STATE = json.loads((ROOT / "designer" / "data" / "paper_state_feedback.json").read_text())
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
