"""`teachbot bench adaptation`, reduced to one setup per task: the brief's JSON keys, and
success reported from what the simulator's objects actually did."""

import json
from types import SimpleNamespace

import pytest

from teachbot.bench import adaptation


@pytest.fixture(scope="module")
def result():
    return adaptation.measure(SimpleNamespace(quick=True, serial=True, json=True))


def test_the_json_keys_are_the_brief_contract(result):
    json.dumps(result)  # one JSON object
    lay, pour = result["lay_out_table"], result["pour_liquid"]
    for key in ("setups", "successes", "mean_abs_mm", "mean_abs_deg", "per_setup"):
        assert key in lay
    for key in ("setups", "successes", "grasp_mm", "grasp_deg", "pour_mm", "pour_deg", "beads_in_cup_fraction",
                "per_setup"):
        assert key in pour
    assert lay["setups"] == pour["setups"] == 1 == len(lay["per_setup"]) == len(pour["per_setup"])
    assert adaptation.report(result).count("reference") >= 3


def test_success_is_what_the_objects_did(result):
    lay = result["lay_out_table"]["per_setup"][0]
    # the verdict follows from the measured outcome, not from the run merely finishing
    assert lay["success"] == (lay["finished"] and lay["on_placemat"] and all(
        abs(d[0]) < 20 and abs(d[1]) < 20 and abs(d[2]) < 5 for d in lay["differences"].values()))
    assert result["lay_out_table"]["successes"] == int(lay["success"])
    assert lay["violations"] == 0
    pour = result["pour_liquid"]["per_setup"][0]
    assert pour["success"] == (pour["finished"] and pour["beads_in_cup"] >= 0.8 * pour["beads"]
                               and pour["bottle_upright_on_table"])
    assert 0.0 <= result["pour_liquid"]["beads_in_cup_fraction"] <= 1.0
    assert result["pour_liquid"]["beads_in_cup_fraction"] == pour["beads_in_cup"] / pour["beads"]


def test_alignment_matches_fig_5_4_on_a_constructed_placement():
    mat = (0.5, -0.3, 0.109, *adaptation.Rotation.from_euler("z", 30, degrees=True).as_quat())
    for side, aim in (("right", (-40.0, 11.5, 1.0)), ("left", (19.5, 26.5, -1.0))):
        block = adaptation._place_from_alignment(mat, aim, side)
        assert adaptation.alignment(block, mat, side) == pytest.approx(aim, abs=1e-6)
    # a symmetric mat seen the other way round is turned back to the reference's orientation
    flipped = adaptation._with_yaw(mat, adaptation._yaw(mat) + adaptation.math.pi)
    assert adaptation._yaw(adaptation.nearest_symmetric(flipped, adaptation._yaw(mat), adaptation.math.pi)) \
        == pytest.approx(adaptation._yaw(mat))
