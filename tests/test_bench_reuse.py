"""`teachbot bench reuse --quick`: lay out table taught with lay out knife reused (the robot doing it
itself inside the demonstration) and taught from nothing, both performed on one setup."""

import json
from types import SimpleNamespace

import pytest

from teachbot.bench import reuse


@pytest.fixture(scope="module")
def result():
    return reuse.measure(SimpleNamespace(quick=True, json=True))


def test_the_json_has_both_ways_and_the_targets(result):
    json.dumps(result)
    for way in ("reused", "fresh"):
        for key in ("responses", "demonstration_s", "recording_s", "setups", "successes", "mean_abs_mm",
                    "mean_abs_deg", "per_setup"):
            assert key in result[way]
    assert set(result["met"]) == {"responses", "demonstration", "successes", "alignment"}
    assert "target" in reuse.report(result)


def test_the_reused_teaching_asks_less_and_the_robot_does_its_part_in_the_recording(result):
    reused, fresh = result["reused"], result["fresh"]
    assert reused["responses"] < fresh["responses"]
    starts = [e for e in reused["performed_events"] if e["action"] == "start"]
    ends = [e for e in reused["performed_events"] if e["action"] == "end"]
    assert [e["text"] for e in starts] == ["lay out knife"] and len(ends) == 1 and ends[0]["t"] > starts[0]["t"]
    assert reused["robot_cues"] == 2  # pick up knife and place knife onto placemat, cued where they began
    assert reused["demonstration_s"] < reused["recording_s"]
    assert any("i reused lay out knife" in u.lower() and "myself" in u.lower() for u in reused["learning_said"])


def test_both_learned_tasks_lay_the_table(result):
    for way in ("reused", "fresh"):
        run = result[way]["per_setup"][0]
        assert run["success"] and run["on_placemat"], (way, run)
        assert run["violations"] == 0 and run["executed_flips"] == 0


def test_the_fork_is_a_start_reanchored_from_the_knife_and_its_prior_is_measured(result):
    effect = result["reused"]["prior_effect"]
    assert effect["anchored"] == [{"name": "lay out fork", "from": "lay out knife", "object": "knife"}]
    assert [p["on"][0] for p in effect["priors"]] == ["pick up knife", "pick up fork"]
    with_prior, without = effect["with_prior"], effect["without_prior"]
    assert with_prior["success"] and len(with_prior["boundary_errors_s"]) == len(effect["plan_boundaries_s"]) == 2
    assert with_prior["max_error_s"] <= without["max_error_s"]


def test_the_reused_ways_priors_partition_a_demonstration_of_everything(result):
    """Approach 2: the fresh way's recording (the teacher's hand did everything), its cues taken away,
    learned with the priors of lay out knife (reused) and lay out fork (re-anchored): each boundary
    within half a second of where the scripted hand began the step."""
    effect = result["fresh"]["whole_prior_effect"]
    assert len(effect["plan_boundaries_s"]) == 3 and len(effect["priors"]) == 2
    with_prior, without = effect["with_prior"], effect["without_prior"]
    assert with_prior["success"] and with_prior["max_error_s"] <= 0.5
    assert with_prior["max_error_s"] <= without["max_error_s"]
