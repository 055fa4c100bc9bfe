"""`designer design`: bad input exits 2 naming the value, Ctrl-C keeps the best gains, and a
short real design writes a gains file that loads and certifies."""

from __future__ import annotations

import json

import numpy as np
import pytest

from designer import search
from designer.cli import main as cli_main
from designer.controllers import load_controller as load_gains
from designer.gains import paper_gains
from suite.cluster import TaskRunner


def _design_main(argv: list[str]) -> int:
    """`designer design ARGS`, in this process."""
    return cli_main(["design", *argv])


@pytest.mark.parametrize("args,named", [
    (["--mass-min-kg", "384", "--mass-max-kg", "256"], "384"),
    (["--mass-min-kg", "300", "--mass-max-kg", "300"], "300"),
    (["--gamma2", "0"], "0.0"),
    (["--gamma2", "-3"], "-3.0"),
    (["--gamma2", "nan"], "nan"),
    (["--delay-bound-ms", "0"], "0.0"),
    (["--delay-bound-ms", "-50"], "-50.0"),
    (["--C", "[[1, 0, 0], [0, 1, 0]]"], "2 x 3"),
    (["--C", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 1, 1, 1]]"],
     "(5, 4)"),
    (["--C", "not json and not a file"], "not json and not a file"),
    (["--population", "1"], "1"),
    (["--method", "ga", "--population", "0"], "0"),
    (["--generations", "0"], "0"),
    (["--method", "ga", "--generations", "-5"], "-5"),
    (["--runs", "0"], "0"),
    (["--workers", "0"], "0"),
])
def test_bad_input_exits_2_with_one_line_naming_the_value(args, named, tmp_path, capsys):
    out = tmp_path / "gains.json"
    assert _design_main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err, err
    assert not out.exists()


@pytest.mark.parametrize("where", ["missing-dir/gains.json", "."])
def test_unwritable_out_exits_2_before_any_work(where, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _design_main(["--out", where]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and where in err, err


class _InterruptingRunner(TaskRunner):
    """Tasks in this process, with a KeyboardInterrupt (as Ctrl-C gives) on batch `at`."""

    def __init__(self, *, at: int, **_kwargs):
        super().__init__(n_workers=1)
        self.at, self.batches = at, 0

    def map(self, function, arguments, **kwargs):
        self.batches += 1
        if self.batches == self.at:
            raise KeyboardInterrupt
        return super().map(function, arguments, **kwargs)


def test_ctrl_c_writes_the_best_so_far_marked_interrupted(tmp_path, monkeypatch):
    from test_search import _factory_near

    factory = _factory_near("output")
    monkeypatch.setattr(search, "TaskRunner", lambda **kw: _InterruptingRunner(at=6, **kw))
    original_design = search.design
    monkeypatch.setattr(search, "design",
                        lambda case, **kw: original_design(case, factory=factory, **kw))
    out = tmp_path / "gains.json"
    code = _design_main(["--feedback", "output", "--generations", "50", "--out", str(out)])
    assert code == 130
    data = json.loads(out.read_text())
    assert data["interrupted"] is True and data["stopped_by"] == "interrupted"
    assert data["iterations_done"] == 4  # batch 1 is the start, 2..5 iterations, 6 interrupted
    gains = load_gains(out)
    assert gains.K.shape == (2, 2)


def test_short_real_design_loads_and_certifies(tmp_path):
    pytest.importorskip("designer.lmi")
    from designer.lmi import certify

    out = tmp_path / "designed.json"
    code = _design_main(["--feedback", "output", "--generations", "3", "--workers", "1",
                         "--seed", "5", "--out", str(out)])
    assert code == 0
    gains = load_gains(out)
    extra = gains.extra
    assert extra["certified"] is True and extra["method"] == "fast" and extra["seed"] == 5
    assert extra["published_gamma1_same_gamma2"] is not None
    assert extra["gamma1"] <= extra["published_gamma1_same_gamma2"]
    np.testing.assert_array_equal(gains.C, paper_gains("output").C)
    cert = certify(gains, gamma2=extra["gamma2"], delay_bound_s=extra["delay_bound_s"],
                   car=search.PAPER_CAR)
    assert cert.is_feasible
    assert cert.gamma1 == pytest.approx(extra["gamma1"], rel=1e-4)
