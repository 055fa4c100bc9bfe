"""--controller-file names what it takes (a controller file of any kind); --gains, its older
spelling, is the same option: scripts written for it give the same results."""

import json

from cli_run import refused, run

STATE = "designer/data/paper_state_feedback.json"
LTI = {"kind": "lti", "name": "sky-lti", "C_y": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                                 [0, 0, 0, 1]],
       "A": [[-20.0]], "B": [[0, 0, 1, 0]], "C": [[-100.0]], "D": [[0, 0, -1000.0, 0]],
       "dt_s": None}


def _bump(tmp_path, capsys, spelling, name):
    out = tmp_path / f"{name}.json"
    code, _, err = run("validate", ["bump", "--mass", "300", "--timestep-s", "1e-3",
                                    "--controller", "passive", spelling, str(tmp_path / "lti.json"),
                                    "--no-recording", "--json", str(out)], capsys)
    assert code == 0, err
    return json.loads(out.read_text())


def test_both_spellings_run_the_same_controller_and_the_json_names_its_spec(tmp_path, capsys):
    (tmp_path / "lti.json").write_text(json.dumps(LTI))
    new = _bump(tmp_path, capsys, "--controller-file", "new")
    old = _bump(tmp_path, capsys, "--gains", "old")
    assert new["results"] == old["results"]
    row = next(r for r in new["results"] if r["controller"] == "sky-lti")
    assert row["spec_name"] == "sky-lti" and "gains_name" not in row


def test_refusals_name_the_option_as_the_help_spells_it(tmp_path, capsys):
    refused("designer", ["certify", "--controller-file", STATE, "--gains", STATE], capsys,
            "takes one --controller-file FILE, got 2")
    both = tmp_path / "state.json"  # an output that is also an input is refused by its option
    both.write_text(open(STATE).read())
    refused("validate", ["bump", "--mass", "300", "--controller-file", str(both), "--json",
                         str(both)], capsys, "--controller-file")
