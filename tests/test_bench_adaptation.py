"""`teachbot bench adaptation`, reduced to one setup per task: the brief's JSON keys, and
success reported from what the simulator's objects actually did."""

import json
from types import SimpleNamespace

import pytest

from teachbot.bench import adaptation


@pytest.fixture(scope="module")
def result():
    # the three tasks in two processes, as the bench runs them (and CI's two cores are both used)
    return adaptation.measure(SimpleNamespace(quick=True, serial=False, json=True))


def test_the_json_keys_are_the_brief_contract(result):
    json.dumps(result)  # one JSON object
    lay, pour = result["lay_out_table"], result["pour_liquid"]
    for key in ("setups", "successes", "mean_abs_mm", "mean_abs_deg", "per_setup"):
        assert key in lay and key in result["lay_out_table_any_order"]
    for key in ("setups", "successes", "grasp_mm", "grasp_deg", "pour_mm", "pour_deg", "beads_in_cup_fraction",
                "per_setup"):
        assert key in pour
    assert lay["setups"] == pour["setups"] == 1 == len(lay["per_setup"]) == len(pour["per_setup"])
    assert adaptation.report(result).count("reference") >= 3


def test_the_program_lays_the_table_it_was_taught_through_the_dialogue(result):
    for key in ("lay_out_table", "lay_out_table_any_order"):
        run = result[key]["per_setup"][0]
        assert run["success"] and run["on_placemat"], run  # both blocks rest on the placemat
        assert run["violations"] == 0 and run["executed_flips"] == 0 and run["refusals"] == []
        assert all(abs(d[0]) < 20 and abs(d[1]) < 20 for d in run["differences"].values())
        # the program's own planner named the subtasks as they were introduced
        assert run["primitives_announced"][0] == "approach knife"


def test_the_program_pours_what_it_was_taught(result):
    run = result["pour_liquid"]["per_setup"][0]
    assert run["success"] and run["bottle_upright_on_table"], run
    assert run["beads_in_cup"] >= 0.8 * run["beads"]
    assert result["pour_liquid"]["beads_in_cup_fraction"] == run["beads_in_cup"] / run["beads"]


def test_full_speed_is_the_taught_speed_on_the_demonstration_setup(result):
    for key in ("lay_out_table", "pour_liquid"):
        own = result[key]["demonstration_setup"]
        assert own["success"], own
        assert result[key]["demonstration_setup_time_ratio"] <= 1.2


def test_alignment_matches_fig_5_4_on_a_constructed_placement():
    mat = (0.5, -0.3, 0.109, *adaptation.Rotation.from_euler("z", 30, degrees=True).as_quat())
    for side, aim in (("right", (-40.0, 11.5, 1.0)), ("left", (19.5, 26.5, -1.0))):
        block = adaptation._place_from_alignment(mat, aim, side)
        assert adaptation.alignment(block, mat, side) == pytest.approx(aim, abs=1e-6)
    # a symmetric mat seen the other way round is turned back to the reference's orientation
    flipped = adaptation._with_yaw(mat, adaptation._yaw(mat) + adaptation.math.pi)
    assert adaptation._yaw(adaptation.nearest_symmetric(flipped, adaptation._yaw(mat), adaptation.math.pi)) \
        == pytest.approx(adaptation._yaw(mat))
