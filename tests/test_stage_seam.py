"""The stages through their robot seam alone: a dialogue-only teaching with an in-memory robot."""

import json

from fake_robot import FakeRobot

from teachbot.app import build_manager, open_knowledge_base
from teachbot.bench.synthetic_demo import generate
from teachbot.hardware.scene import load_scene
from teachbot.tasks import load_task

TASKS = __import__("pathlib").Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"


def test_a_demonstration_is_kept_and_learned_through_the_seam(tmp_path):
    record = generate(load_task("lay_out_table"), load_scene("lay_out_table_demo"), 11)
    robot = FakeRobot(objects=[(o["name"], o["pose"]) for o in record["objects"] if o["name"]], record=record)
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    task = kb.import_structure(json.loads((TASKS / "lay_out_table.json").read_text()), slots=None)
    kb.start_session(task.id, stage="demonstration")
    manager = build_manager(kb, robot=robot)
    said = []
    for line in ("I would like to teach you a task", "yes", "it is ready", "teleoperation system follow me",
                 "first step", "next step", "teleoperation system stop following me"):
        said += manager.handle_text(line).utterances
    text = " | ".join(said)
    assert "demonstrate task in whole stage" in text and "I am following you now" in text
    assert "cue first step" in robot.calls and robot.calls.count("explore") == 1
    assert "Are you satisfied with the demonstration" in text
    said = " | ".join(manager.handle_text("yes I am").utterances)
    assert "kept this demonstration" in said and "I have learned the task" in said, said
    assert kb.demonstrations(task.id)[-1]["samples"] == record["samples"]
    assert "ground_truth" not in kb.demonstrations(task.id)[-1]  # the teacher's record has none
    manager.close()
