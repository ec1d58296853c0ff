"""`teachbot bench segmentation`: scoring by the contract (zones), baselines, the --quick run."""

from types import SimpleNamespace

import numpy as np
import pytest

from teachbot.bench import segmentation as bench
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.task import Slots, task_from_primitives


def record(zones=None, gripper=None):
    """A 10 s still recording at 10 Hz with three primitives ending at 3 s and 6 s."""
    t = np.round(np.arange(0.0, 10.01, 0.1), 6)
    n = len(t)
    out = {"format": "teachbot-demonstration/1", "rate_hz": 10.0, "robot_start": [0.5, 0, 0.4, 0, 0, 0, 1],
           "objects": [], "events": [],
           "samples": {"t": t.tolist(), "pose": [[0.5, 0, 0.4, 0, 0, 0, 1]] * n,
                       "gripper": gripper if gripper is not None else [0] * n},
           "ground_truth": {"primitives": [{"name": "a", "start": 0.0, "end": 3.0},
                                           {"name": "b", "start": 3.0, "end": 6.0},
                                           {"name": "c", "start": 6.0, "end": 10.0}]}}
    if zones is not None:
        out["ground_truth"]["zones"] = zones
    return out


def test_a_boundary_inside_its_zone_has_no_error_and_outside_its_distance_to_the_zone():
    rec = record(zones=[{"after": 0, "start": 2.0, "end": 4.0}])
    demo = demonstration_from_dict(rec)
    row = bench.score_partition(rec, demo, [3.8, 7.0], True)
    assert row["errors"] == [pytest.approx(0.0), pytest.approx(1.0)]  # the second has no zone: |7 − 6|
    row = bench.score_partition(rec, demo, [1.5, 6.0], True)
    assert row["errors"][0] == pytest.approx(0.5)


def test_samples_in_a_zone_count_right_for_either_neighbour():
    rec = record(zones=[{"after": 0, "start": 2.0, "end": 4.0}])
    demo = demonstration_from_dict(rec)
    # boundary at 4.0 instead of 3.0: samples 3.1 … 4.0 go to "a" — inside the zone, so right
    assert bench.score_partition(rec, demo, [4.0, 6.0], True)["accuracy"] == pytest.approx(1.0)
    # the same partition without zones: those ten samples are wrong
    bare = record()
    assert bench.score_partition(bare, demonstration_from_dict(bare), [4.0, 6.0], True)["accuracy"] == \
        pytest.approx(1.0 - 10 / 101)


def test_success_needs_the_claim_the_hand_actions_and_half_of_every_span():
    grip = [0] * 25 + [1] * 76  # the hand closes at 2.5 s, inside "a"
    rec = record(gripper=grip)
    demo = demonstration_from_dict(rec)
    assert bench.score_partition(rec, demo, [3.0, 6.0], True)["success"]
    assert not bench.score_partition(rec, demo, [3.0, 6.0], False)["success"]
    assert not bench.score_partition(rec, demo, [2.0, 6.0], True)["success"]  # the close falls in "b"
    assert not bench.score_partition(rec, demo, [3.0, 4.0], True)["success"]  # "b" keeps a third of its span


def test_the_naive_and_gripper_baselines_keep_hand_actions_in_their_primitives():
    grip = [0] * 25 + [1] * 50 + [0] * 26  # close at 2.5 s, open at 7.5 s
    rec = record(gripper=grip)
    demo = demonstration_from_dict(rec)
    task = task_from_primitives("t", [("grasp x", Slots("grasp", None, None, "x"), ("close",)),
                                      ("move x", Slots("move", None, None, "x"), ()),
                                      ("place x", Slots("place", None, None, "x"), ("open",))])
    # naive: "grasp x" ends at its close; "move x" and "place x" share 2.5 … 10 s evenly
    assert bench.naive_boundaries(demo, task) == pytest.approx([2.5, 6.25])
    # with candidates at 1 s (strongest), 5 s and 9 s: 1 s would cut the grasp before its close
    chosen = bench.with_gripper(demo, task, [1.0, 5.0, 9.0])
    assert chosen[0] >= 2.5 and chosen[1] < 7.5


def test_quick_run_reports_every_method_for_both_sources():
    out = bench.measure(SimpleNamespace(quick=True))
    keys = {"success_rate", "accuracy", "boundary_error_median_s", "boundary_error_p90_s",
            "learn_seconds_lay_out_table"}
    for method in ("teachbot", "msv_baseline", "ruptures_baseline", "msv_gripper_baseline",
                   "ruptures_gripper_baseline", "naive_baseline"):
        assert keys <= set(out[method]) and keys <= set(out[method]["generated"])
        assert out[method]["success_rate"] == out[method]["generated"]["success_rate"]
        tele = out[method]["teleoperated"]
        assert tele == {"available": False} or keys <= set(tele)
    # the quick run reports the held-out seeds, and says so
    assert out["protocol"]["reported"] == "held_out"
    seeds = out["protocol"]["held_out"]["generated_seeds"]
    assert seeds and all(s >= min(bench.GENERATED_SEED0["held_out"]) for s in seeds)
    assert out["sources"]["generated"]["demonstrations"] == len(bench.datasets(1))
    assert isinstance(out["unparsed_names"], list)  # names the grammar refused, reported as such


def test_a_boundary_anywhere_in_its_zone_keeps_the_subtask_its_own_part():
    """"b" truly spans 3 … 6 s with the zone 4 … 6 s before "c": ending it at 4 s (inside the zone)
    is a right boundary, so "b" still has its own part; ending it at 3.2 s (outside) is not."""
    rec = record(zones=[{"after": 1, "start": 4.0, "end": 6.0}])
    demo = demonstration_from_dict(rec)
    assert bench.score_partition(rec, demo, [3.0, 4.0], True)["success"]
    assert not bench.score_partition(rec, demo, [3.0, 3.2], True)["success"]
    # without the zone the 4 s boundary leaves "b" a third of its span
    bare = record()
    assert not bench.score_partition(bare, demonstration_from_dict(bare), [3.0, 4.0], True)["success"]


def test_development_and_held_out_sets_share_structures_but_no_seed():
    from teachbot.bench.teleoperated_demo import teleoperated_corpus

    dev = bench.generated_set(8, bench.GENERATED_SEED0["development"])
    held = bench.generated_set(8, bench.GENERATED_SEED0["held_out"])
    assert sorted({i[0] for i in dev}) == sorted({i[0] for i in held})
    assert not {i[3]["seed"] for i in dev} & {i[3]["seed"] for i in held}
    # distinct seeds: nine development batches and three held-out ones of every structure
    assert len({i[3]["seed"] for i in held}) == len(held)
    assert len({i[3]["seed"] for i in dev}) == len(dev) == 3 * len(held)
    t_dev = teleoperated_corpus(False, bench.TELEOPERATED_SEED0["development"])
    t_held = teleoperated_corpus(False, bench.TELEOPERATED_SEED0["held_out"])
    assert [(x[1]["name"], x[2]) for x in t_dev] == [(x[1]["name"], x[2]) for x in t_held]
    assert len(t_held) >= 48 and not {x[3] for x in t_dev} & {x[3] for x in t_held}


def test_cached_recordings_are_reused_and_a_damaged_one_is_recorded_again(tmp_path):
    calls = []

    def make():
        calls.append(1)
        return {"format": "teachbot-demonstration/1", "n": len(calls)}

    key = {"structure": {"name": "x"}, "scene": "s", "seed": 7, "source": "abc"}
    first = bench._cached(make, tmp_path, key)
    assert first() == {"format": "teachbot-demonstration/1", "n": 1}
    assert first() == {"format": "teachbot-demonstration/1", "n": 1} and len(calls) == 1  # read back
    other = bench._cached(make, tmp_path, dict(key, source="changed"))  # the recording code changed
    assert other()["n"] == 2
    (path,) = [p for p in tmp_path.iterdir() if p.read_text(encoding="utf-8").endswith('"n": 1}')]
    path.write_bytes(b"\xff not json")
    assert first()["n"] == 3  # recorded again, not a crash
    assert bench._cached(make, None, key) is make  # no cache folder: nothing kept
