"""Full learning on generated demonstrations of both reference tasks; failure; name inference."""

import json
from pathlib import Path

import numpy as np
import pytest

from teachbot.bench.synthetic_demo import generate
from teachbot.hardware.scene import load_scene
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.learner import Learner
from teachbot.learning.task import Slots, task_from_dict

TASKS = Path(__file__).resolve().parent.parent / "teachbot" / "data" / "tasks"

#: slots as the grammar gives them, written out so these tests need only the learner
SLOTS = {
    "approach knife": Slots("approach", None, None, "knife"),
    "grasp knife": Slots("grasp", None, None, "knife"),
    "move up knife": Slots("move", "up", None, "knife"),
    "move knife down to placemat": Slots("move", "down to", None, "knife", None, "placemat"),
    "place knife onto placemat": Slots("place", "onto", None, "knife", None, "placemat"),
    "pick up fork": Slots("pick up", None, None, "fork"),
    "place fork onto placemat": Slots("place", "onto", None, "fork", None, "placemat"),
    "pick up bottle": Slots("pick up", None, None, "bottle"),
    "move this bottle to cup": Slots("move", "to", "this", "bottle", None, "cup"),
    "place this bottle onto table": Slots("place", "onto", "this", "bottle", None, "table"),
    "pick up spoon": Slots("pick up", None, None, "spoon"),
    "place spoon onto placemat": Slots("place", "onto", None, "spoon", None, "placemat"),
}


def task(name):
    return task_from_dict(json.loads((TASKS / f"{name}.json").read_text()), SLOTS.get)


def labels(truth, times):
    ends = np.array([p["end"] for p in truth])
    return np.clip(np.searchsorted(ends, times, side="left"), 0, len(truth) - 1)


def accuracy(result, record):
    t = np.asarray(record["samples"]["t"])
    return float(np.mean(labels(record["ground_truth"]["primitives"], t) == result.primitive_at(t)))


@pytest.mark.parametrize("name, scene, seed", [
    ("lay_out_table", "lay_out_table_demo", 3), ("lay_out_table", "lay_out_table_setup_3", 11),
    ("pour_liquid", "pour_liquid_demo", 2), ("pour_liquid", "pour_liquid_setup_5", 7),
])
def test_full_learning_on_generated_demonstrations(name, scene, seed):
    tk = task(name)
    record = generate(tk, load_scene(scene), seed)
    result = Learner().learn(demonstration_from_dict(record), tk)
    assert result.success and result.score >= -50
    assert accuracy(result, record) > 0.85
    out = result.to_json()
    assert set(out) >= {"success", "score", "segmentation_points", "removed_points", "episodes", "assignment",
                        "objects", "primitive_skills", "seconds"}
    spans = out["assignment"]
    assert [s["primitive"] for s in spans] == [p.name for p in tk.primitives]
    assert spans[0]["start"] == record["samples"]["t"][0] and spans[-1]["end"] == record["samples"]["t"][-1]
    assert all(a["end"] == b["start"] for a, b in zip(spans, spans[1:]))
    # every hand action lies in the primitive it was introduced for
    for skill in result.skills:
        if skill.skill in ("close hand", "open hand"):
            prim = next(p for p in tk.primitives if p.name == skill.primitive)
            assert ("close" if skill.skill == "close hand" else "open") in prim.hand_actions
    kinds = [s["skill"] for s in out["primitive_skills"]]
    if name == "pour_liquid":
        assert kinds == ["close hand", "pour", "open hand"]
        assert [o["name"] for o in out["objects"]] == ["bottle", "cup", "table"]
        pour = next(s for s in result.skills if s.skill == "pour")
        assert pour.primitive == "move this bottle to cup"
    else:
        assert kinds == ["close hand", "open hand"] * 2
        assert [o["name"] for o in out["objects"]] == ["knife", "placemat", "fork", "placemat"]
    assert result.generalization is not None and result.structure is not None


def test_failure_is_detected_and_retried_with_lower_threshold():
    """A subtask expects a hand action that never happened: J < −κ2/2 at every δ_T."""
    tk = task("pour_liquid")
    record = generate(tk, load_scene("pour_liquid_demo"), 4)
    demo = demonstration_from_dict(record)
    demo.gripper[:] = 0  # the hand never closed or opened
    result = Learner().learn(demo, tk)
    assert not result.success and result.score < -50
    assert [a.threshold_factor for a in result.attempts] == [0.6, 0.3, 0.15]
    assert result.generalization is None
    spans = result.to_json()["assignment"]
    assert len(spans) == 3 and spans[-1]["end"] == record["samples"]["t"][-1]


def test_too_many_primitives_for_the_episodes_fails():
    tk = task_from_dict({"format": "teachbot-task/1", "name": "many", "children": [
        {"name": f"pick up knife {i}", "hand_actions": ["close"]} for i in range(30)]},
        lambda n: Slots("pick up", None, None, "knife"))
    record = generate(task("pour_liquid"), load_scene("pour_liquid_demo"), 5)
    result = Learner().learn(demonstration_from_dict(record), tk)
    assert not result.success


def test_name_of_an_unnamed_object_is_inferred_from_the_assignment():
    # the workcell's spoon has no name; teach "pick up spoon" / "place spoon onto placemat"
    tk = task_from_dict({"format": "teachbot-task/1", "name": "lay out spoon", "children": [
        {"name": "pick up spoon", "hand_actions": ["close"]},
        {"name": "place spoon onto placemat", "hand_actions": ["open"]}]}, SLOTS.get)
    scene = load_scene("workcell")
    assert scene.find("spoon").name is None
    record = generate(tk, scene, 1)
    result = Learner().learn(demonstration_from_dict(record), tk)
    assert result.success
    first = result.to_json()["objects"][0]
    assert first == {"name": "spoon", "engaged_at": pytest.approx(first["engaged_at"]), "name_inferred": True}
    assert result.to_json()["objects"][1]["name"] == "placemat"
    assert result.to_json()["objects"][1]["name_inferred"] is False


def test_optimizers_agree_on_a_generated_demonstration():
    tk = task("lay_out_table")
    demo = demonstration_from_dict(generate(tk, load_scene("lay_out_table_demo"), 8))
    dp = Learner(optimizer="dp", generalize=False).learn(demo, tk)
    c2f = Learner(optimizer="coarse-to-fine", generalize=False).learn(demo, tk)
    assert dp.score == pytest.approx(c2f.score)
    assert dp.assignment == c2f.assignment


def test_signals_are_plug_ins():
    """Dropping the vocal-cue signal is a different list of classes, nothing else."""
    from teachbot.learning.signals import GripperChanges, MsvMinima

    tk = task("lay_out_table")
    demo = demonstration_from_dict(generate(tk, load_scene("lay_out_table_demo"), 6, cue_rate=1.0))
    full = Learner(generalize=False).learn(demo, tk)
    bare = Learner(signals=[MsvMinima(), GripperChanges()], generalize=False).learn(demo, tk)
    assert [s.kind for s in bare.votes.signals] == ["msv", "gripper"]
    assert [s.kind for s in full.votes.signals] == ["msv", "gripper", "cue", "pour"]
    assert bare.success


def test_stepwise_results_are_one_more_coarse_hypothesis():
    tk = task("lay_out_table")
    record = generate(tk, load_scene("lay_out_table_demo"), 9)
    truth = record["ground_truth"]["primitives"]
    ends = [(p["name"], p["end"]) for p in truth if p["name"] in ("move up knife", "place knife onto placemat")]
    demo = demonstration_from_dict(record)
    hinted = Learner(optimizer="coarse-to-fine", generalize=False).learn(demo, tk, stepwise_ends=ends)
    exact = Learner(generalize=False).learn(demo, tk)
    assert hinted.final.result.hypotheses >= 2
    assert hinted.score == pytest.approx(exact.score)


def test_learning_imports_neither_simulator_nor_database_nor_grammar():
    import subprocess
    import sys

    code = ("import sys, teachbot.learning.learner, teachbot.learning.generalization;"
            "bad = [m for m in ('pybullet', 'peewee', 'lark', 'matplotlib', 'teachbot.grammar', 'teachbot.hardware',"
            " 'teachbot.knowledge', 'teachbot.stages') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_partition_the_teacher_confirmed_is_learned_as_given_and_generalized(learned_lay_out_table):
    from teachbot.learning.learner import Learner

    result = learned_lay_out_table
    spans = [[s.primitive, s.start, s.end] for s in result.spans]
    # the teacher moves the boundary between the second and third primitive 0.4 s later
    moved = spans[1][2] + 0.4
    spans[1][2] = spans[2][1] = moved
    out = Learner().learn_partition(result, spans)
    assert out.success and out.generalization is not None and out.structure is not None
    assert [s.primitive for s in out.spans] == [s[0] for s in spans]
    dt = float(np.median(np.diff(result.demo.t)))
    for got, want in zip(out.spans, spans):
        assert got.start == pytest.approx(want[1], abs=dt) and got.end == pytest.approx(want[2], abs=dt)
    assert out.final.result.method == "teacher"
    assert [s.skill for s in out.skills] == [s.skill for s in result.skills]
    assert len(out.generalization.indices) == len(result.generalization.indices)
    with pytest.raises(ValueError):
        Learner().learn_partition(result, spans[::-1])
