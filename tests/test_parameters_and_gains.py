"""The parameter source, the polytope weights of eq. (42) and the gains file format."""

import json

import numpy as np
import pytest

from designer.controllers import load_controller as load_gains
from designer.controllers import save_controller as save_gains
from designer.errors import GainsFileError, ParameterError
from designer.gains import paper_gains
from designer.model import plant, vertex_weights
from designer.parameters import PAPER_CAR, PAPER_MASS_RANGE, QuarterCar

PAPER_VERTEX_SPRUNG_MASS_KG = (PAPER_MASS_RANGE.max_kg, PAPER_MASS_RANGE.min_kg)


def test_vertex_weights_are_affine_in_inverse_mass_and_one_at_each_vertex():
    np.testing.assert_allclose(vertex_weights((384.0, 256.0), 384.0), [1.0, 0.0])
    np.testing.assert_allclose(vertex_weights((384.0, 256.0), 256.0), [0.0, 1.0])
    # eq. (42): alpha_1 = (1/m - 1/m_b) / (1/m_a - 1/m_b) with a the first vertex
    a1 = (1 / 320 - 1 / 256) / (1 / 384 - 1 / 256)
    np.testing.assert_allclose(vertex_weights((384.0, 256.0), 320.0), [a1, 1 - a1])


def test_polytope_is_exact_in_inverse_mass_for_A_B2_C1_D12():
    """A, B2, C1 and D12 are affine in 1/m_s, so the vertex combination is the plant itself."""
    alpha = vertex_weights(PAPER_VERTEX_SPRUNG_MASS_KG, 300.0)
    vertices = [plant(PAPER_CAR.with_sprung_mass(m)) for m in PAPER_VERTEX_SPRUNG_MASS_KG]
    direct = plant(PAPER_CAR.with_sprung_mass(300.0))
    for name in ("A", "B1", "B2", "C1", "D12"):
        combined = sum(a * getattr(v, name) for a, v in zip(alpha, vertices, strict=True))
        np.testing.assert_allclose(combined, getattr(direct, name), rtol=1e-12, atol=1e-12)


def test_paper_gains_follow_the_documented_vertex_convention():
    state = paper_gains("state")
    assert state.vertex_sprung_mass_kg == (384.0, 256.0)
    np.testing.assert_allclose(state.gain_at(384.0), [-2852.9, 2837.2, -2667.6, -43.5])
    np.testing.assert_allclose(state.gain_at(256.0), [-2960.8, 2811.7, -2416.0, -46.9])
    output = paper_gains("output")
    np.testing.assert_allclose(output.state_gain_at(384.0), [-4970.9, 0, -2866.2, 0])


def test_gains_file_round_trip_keeps_extra_keys(tmp_path):
    g = paper_gains("output")
    path = tmp_path / "g.json"
    save_gains(g, path)
    back = load_gains(path)
    np.testing.assert_array_equal(back.K, g.K)
    np.testing.assert_array_equal(back.C, g.C)
    assert back.extra["provenance"] == g.extra["provenance"]


@pytest.mark.parametrize(("content", "message"), [
    ("not json", "is not JSON"),
    ("[1, 2]", "top level must be a JSON object"),
    (json.dumps({"C": [[1, 0, 0, 0]], "K": [[1.0]]}), "missing key(s) vertex_sprung_mass_kg"),
    (json.dumps({"C": [[1, 0, 0]], "K": [[1.0], [2.0]], "vertex_sprung_mass_kg": [384, 256]}),
     "C must be n x 4"),
    (json.dumps({"C": [[1, 0, 0, 0]], "K": [[1.0, 2.0], [2.0, 1.0]],
                 "vertex_sprung_mass_kg": [384, 256]}), "K must have one row of 1 gains"),
    (json.dumps({"C": [[1, 0, 0, 0]], "K": [[1.0], [2.0]], "vertex_sprung_mass_kg": [384, 384]}),
     "two distinct positive masses"),
])
def test_bad_gains_files_name_the_problem(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(GainsFileError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_gains(path)


def test_missing_gains_file(tmp_path):
    with pytest.raises(GainsFileError, match="not found"):
        load_gains(tmp_path / "nope.json")


@pytest.mark.parametrize("bad", [float("nan"), -1.0, 0.0, float("inf")])
def test_car_rejects_non_physical_mass(bad):
    with pytest.raises(ParameterError, match="sprung_mass_kg"):
        QuarterCar(sprung_mass_kg=bad)
