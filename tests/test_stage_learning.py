"""Stage 5 in the dialogue: learning a kept demonstration, confirming proposals, correcting segments."""

import json
from pathlib import Path

import pytest

from teachbot.app import build_manager, open_knowledge_base
from teachbot.bench.synthetic_demo import generate
from teachbot.tasks import load_task
from teachbot.grammar import parse_name
from teachbot.hardware.scene import load_scene

TASKS = Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"


def _kb_at_learning(tmp_path, task_file: str, scene: str, demo: dict | None):
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    structure = json.loads((TASKS / task_file).read_text())
    task = kb.import_structure(structure, slots=lambda n: parse_name(n).as_dict())
    kb.start_session(task.id, stage="learning")
    if demo is not None:
        kb.add_demonstration(task.id, demo)
    return kb, task


def _resume(manager):
    manager.handle_text("hi robot")
    manager.handle_text("i would like to teach you a task")
    return manager.handle_text("yes")


@pytest.fixture(scope="module")
def lay_out_demo():
    return generate(load_task(str(TASKS / "lay_out_table_training_video.json")), load_scene("lay_out_table_demo"),
                    seed=3)


def test_learning_stage_learns_and_saves(tmp_path, lay_out_demo):
    kb, task = _kb_at_learning(tmp_path, "lay_out_table_training_video.json", "lay_out_table_demo", lay_out_demo)
    manager = build_manager(kb)
    said = " ".join(_resume(manager).utterances)
    assert "I have learned the task" in said
    assert "close hand" in said and "open hand" in said
    while manager.current == "learning":  # confirm whatever relationship the robot proposes
        said = " ".join(manager.handle_text("yes").utterances)
    assert manager.current == "practice"
    saved = kb.load_record(task.id, "learning_result")
    names = [a["primitive"] for a in saved["assignment"]]
    assert names == [p.name for p in kb.task(task.id).root.primitives()]
    duration = lay_out_demo["samples"]["t"][-1]
    assert saved["assignment"][0]["start"] == pytest.approx(0.0, abs=0.05)
    assert saved["assignment"][-1]["end"] == pytest.approx(duration, abs=0.05)
    assert kb.task(task.id).learned
    gamma = kb.load_array(task.id, "trajectory_world")
    assert gamma.shape[1] == 8 and gamma[0, 0] == pytest.approx(0.0, abs=1e-6)
    assert abs(float((gamma[:, 4:] ** 2).sum(axis=1).mean()) - 1.0) < 1e-6  # unit quaternions
    knowledge = kb.load_record(task.id, "task_knowledge")
    assert [k["name"] for k in knowledge["primitives"]] == names
    # the learned grasp happens inside "pick up knife", as introduced
    truth = {p["name"]: (p["start"], p["end"]) for p in lay_out_demo["ground_truth"]["primitives"]}
    pick = next(a for a in saved["assignment"] if a["primitive"] == "pick up knife")
    middle = (truth["pick up knife"][0] + truth["pick up knife"][1]) / 2
    assert pick["start"] < middle < pick["end"]


def test_learning_without_a_demonstration_says_so(tmp_path):
    kb, task = _kb_at_learning(tmp_path, "pour_liquid.json", "pour_liquid_demo", None)
    manager = build_manager(kb)
    said = " ".join(_resume(manager).utterances)
    assert "no demonstration of this task yet" in said
    assert not kb.task(task.id).learned


def test_teacher_corrects_the_segmentation(tmp_path, lay_out_demo):
    kb, task = _kb_at_learning(tmp_path, "lay_out_table_training_video.json", "lay_out_table_demo", lay_out_demo)
    manager = build_manager(kb)
    _resume(manager)
    stage = manager.stage
    review = manager.ctx.memory.learning
    review.proposals.clear()
    review.position = 1
    before = [list(s) for s in review.spans]
    reply = manager.handle_text("segmentation move forward")
    assert "now starts at" in reply.utterances[0]
    assert review.spans[1][1] == pytest.approx(before[1][1] + 0.5)
    assert review.spans[0][2] == review.spans[1][1]
    # the segments are the learner's episodes: the one after "place knife onto placemat" (shown now)
    # goes to it, and the boundary moves by that one episode
    third_start = review.spans[2][1]
    reply = manager.handle_text("the next segment should belong to " + review.spans[1][0])
    assert "belongs to " + review.spans[1][0] + " now" in reply.utterances[0]
    cut = min(c for c in review.cuts if c > third_start + 1e-6)
    assert review.spans[1][2] == review.spans[2][1] == pytest.approx(cut)
    assert review.spans[2][2] - review.spans[2][1] > 0.2
    # ... and back: its last segment belongs to the subtask after it
    reply = manager.handle_text("the last segment should belong to " + review.spans[2][0])
    assert review.spans[2][1] == pytest.approx(third_start)
    assert review.position == 2  # the subtask that took the segment is shown
    assert "already belongs" in manager.handle_text(
        "the next segment should belong to " + review.spans[3][0]).utterances[0]
    # a segment between two subtasks never goes to a third, and no subtask is ever left empty
    before = [list(s) for s in review.spans]
    reply = manager.handle_text("the next segment should belong to " + review.spans[0][0])
    assert "can belong only to one of them" in reply.utterances[0] and review.spans == before
    for _ in range(60):
        reply = manager.handle_text("the next segment should belong to " + review.spans[review.position][0])
        if "would have no part of the demonstration left" in reply.utterances[0]:
            break
    else:
        pytest.fail("the next subtask was emptied")
    assert all(end - start >= 0.2 for _, start, end in review.spans)
    assert stage.name == "learning"
    reply = manager.handle_text("the last segment should belong to juggle")
    assert "not one of the primitive subtasks" in reply.utterances[0]


def test_step_by_step_recordings_reach_the_learner(tmp_path, lay_out_demo):
    kb, task = _kb_at_learning(tmp_path, "lay_out_table_training_video.json", "lay_out_table_demo", lay_out_demo)
    pick = next(n for n in kb.task(task.id).root.walk() if n.name == "pick up knife")
    start, end = next((p["start"], p["end"]) for p in lay_out_demo["ground_truth"]["primitives"]
                      if p["name"] == "pick up knife")
    t = lay_out_demo["samples"]["t"]
    keep = [i for i, v in enumerate(t) if start <= v <= end]
    step = {**lay_out_demo, "samples": {k: [v[i] for i in keep] for k, v in lay_out_demo["samples"].items()},
            "events": [], "ground_truth": None}
    step["samples"]["t"] = [v - t[keep[0]] for v in step["samples"]["t"]]
    kb.add_demonstration(task.id, step, node_id=pick.id)
    manager = build_manager(kb)
    said = " ".join(_resume(manager).utterances)
    assert "I have learned the task" in said
    result = manager.ctx.memory.learning_result
    assert [s.recording.subtask for s in result.steps] == ["pick up knife"]
    names = [p.name for p in kb.task(task.id).root.primitives()]
    assert names[result.steps[0].first] == "pick up knife"


def _hand_stream_record() -> dict:
    """The transcripts' scripted hand stream as a demonstration record (poses the arm can reach)."""
    import csv

    path = Path(__file__).resolve().parents[1] / "transcripts" / "demos" / "lay_out_table_hand.csv"
    rows = list(csv.DictReader(path.open()))
    return {"format": "teachbot-demonstration/1", "rate_hz": 50.0,
            "robot_start": [float(rows[0][k]) for k in ("x", "y", "z", "qx", "qy", "qz", "qw")], "objects": [],
            "samples": {"t": [float(r["t"]) for r in rows],
                        "pose": [[float(r[k]) for k in ("x", "y", "z", "qx", "qy", "qz", "qw")] for r in rows],
                        "gripper": [int(r["grip"]) for r in rows]},
            "events": []}


def test_failed_learning_replays_each_segment_in_the_simulator_and_asks(tmp_path):
    """A structure that does not fit the demonstration: the robot asks for help, replaying segment by segment."""
    lay_out_demo = _hand_stream_record()
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    wrong = {"format": "teachbot-task/1", "name": "lay out knife", "children": [
        {"name": "pick up knife", "hand_actions": ["close"]},
        {"name": "move knife to placemat", "hand_actions": ["close"]},
        {"name": "place knife onto placemat", "hand_actions": ["close"]}]}
    task = kb.import_structure(wrong, slots=lambda n: parse_name(n).as_dict())
    kb.start_session(task.id, stage="learning")
    kb.add_demonstration(task.id, lay_out_demo)
    manager = build_manager(kb, {"scene": "lay_out_table_demo", "vision_noise": "off"})
    said = " ".join(_resume(manager).utterances)
    assert "Please help me" in said and "Segment 1" in said
    review = manager.ctx.memory.learning
    first_end = review.spans[0][2]
    t = lay_out_demo["samples"]["t"]
    last = max(i for i, v in enumerate(t) if v <= first_end)
    expected = lay_out_demo["samples"]["pose"][last][:3]
    arm_at = manager.robot.sim.arm.pose()[:3]
    assert sum((a - b) ** 2 for a, b in zip(arm_at, expected)) ** 0.5 < 0.03  # the arm replayed segment 1
    said = " ".join(manager.handle_text("yes").utterances)
    assert "Segment 2" in said
    assert not manager.robot.sim.arm.violations
    manager.close()


def test_a_corrected_segmentation_is_learned_and_can_be_practised(tmp_path, lay_out_demo):
    from teachbot.execution.learned import load_learned

    kb, task = _kb_at_learning(tmp_path, "lay_out_table_training_video.json", "lay_out_table_demo", lay_out_demo)
    manager = build_manager(kb)
    _resume(manager)
    review = manager.ctx.memory.learning
    review.proposals.clear()
    review.position = 1
    manager.handle_text("segmentation move forward")
    moved = review.spans[1][1]
    said = []
    for _ in range(len(review.spans) - 1):
        said += manager.handle_text("yes").utterances
    assert any("learned the task from the segmentation you confirmed" in u for u in said)
    assert load_learned(manager.kb, task.id) is not None  # saved whole: the practice can use it
    result = manager.ctx.memory.learning_result
    assert result.final.result.method == "teacher" and result.generalization is not None
    assert result.spans[1].start == pytest.approx(moved, abs=0.05)
    assert manager.stage.name != "learning"
