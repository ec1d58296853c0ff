"""The dialogue: stage machine, introduction policies, resume after a kill, fuzzing whole sessions."""

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teachbot import intents as I
from teachbot.app import build_manager, open_knowledge_base
from teachbot.bench.dialogue import count_responses
from teachbot.stages.machine import resolve

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "teachbot" / "data" / "tasks"


def _start_introduction(manager):
    for line in ("hi robot", "i would like to teach you a task", "it is ready", "no"):
        reply = manager.handle_text(line)
    assert manager.current == "introduction"
    return reply


def test_stage_table_navigation():
    assert resolve("background", "next") == "introduction"
    assert resolve("introduction", "previous") == "background"
    assert resolve("background", "previous") is None
    assert resolve("exploration", "practice") == "practice"
    assert resolve("practice", "next") == "finished"


def test_every_stage_declares_examples_it_accepts():
    manager = build_manager(open_knowledge_base(":memory:"))
    for name, stage in manager.stages.items():
        for example in stage.examples:
            intent = manager.grammar.parse(example)
            assert not isinstance(intent, I.Unparsed), (name, example)
            assert intent.family in stage.accepts or intent.family in I.ALWAYS_ACCEPTED, (name, example)


def test_the_greeting_answers_what_tasks_and_objects_the_robot_knows(tmp_path):
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    kb.create_task("stack cups")  # an unfinished teaching, named
    manager = build_manager(kb)
    manager.handle_text("hi robot")
    tasks = " ".join(manager.handle_text("what tasks do you know").utterances).lower()
    assert "stack cups" in tasks and "can't do that" not in tasks
    objects = " ".join(manager.handle_text("what objects do you know").utterances).lower()
    assert "placemat" in objects and "can't do that" not in objects  # the seeded base knows the placemat
    assert manager.stage.name == "greeting"


def _count_nodes(structure):
    kids = structure.get("children")
    if kids is None:
        return 0, 1
    counts = [_count_nodes(k) for k in kids]
    return 1 + sum(c[0] for c in counts), sum(c[1] for c in counts)


def test_introduction_builds_the_file_structure_with_both_policies():
    for task in ("lay_out_table", "pour_liquid"):
        structure = json.loads((TASKS / f"{task}.json").read_text())
        non_primitive, primitive = _count_nodes(structure)
        always = count_responses(structure, "always")
        adaptive = count_responses(structure, "adaptive")
        assert always["structure_matches"] and adaptive["structure_matches"]
        assert always["reference_minimum"] == 4 * non_primitive + 6 * primitive
        # the scripted teacher confirms every answer in "always": two turns per question, one fewer per primitive
        assert always["responses"] == 4 * non_primitive + 4 * primitive
        assert adaptive["responses"] < always["responses"]


def test_adaptive_policy_reads_back_after_two_confirmations_and_no_undoes():
    manager = build_manager(open_knowledge_base(":memory:"))
    _start_introduction(manager)
    assert manager.handle_text("the task name is lay out table").utterances[-1].endswith("Is this right?")
    manager.handle_text("yes")
    assert manager.handle_text("it has two steps").utterances[-1].endswith("Is this right?")
    manager.handle_text("yes")
    reply = manager.handle_text("the subtask name is lay out knife")
    assert reply.utterances[0] == "The subtask name is lay out knife."
    assert reply.utterances[-1] == "How many steps does this subtask include?"
    reply = manager.handle_text("no that is wrong")
    assert reply.utterances[-1] == "Please tell me the name of this subtask."
    task = manager.kb.task(manager.ctx.task_id)
    assert task.root.children[0].name is None
    # after a correction the robot asks again
    assert manager.handle_text("the subtask name is lay out fork").utterances[-1].endswith("Is this right?")


def test_always_policy_never_commits_without_yes():
    manager = build_manager(open_knowledge_base(":memory:"), {"confirm": "always"})
    _start_introduction(manager)
    for _ in range(4):
        manager.handle_text("the task name is lay out table")
        manager.handle_text("yes")
    assert manager.kb.task(manager.ctx.task_id).root.name == "lay out table"
    manager.handle_text("it has two steps")
    assert manager.kb.task(manager.ctx.task_id).root.child_count is None
    manager.handle_text("no")
    assert manager.kb.task(manager.ctx.task_id).root.child_count is None


def test_learned_word_survives_a_new_manager(tmp_path):
    db = tmp_path / "kb.sqlite"
    manager = build_manager(open_knowledge_base(db))
    _start_introduction(manager)
    assert "do not know the word burnish" in manager.handle_text("the task name is burnish spoon").utterances[0]
    manager.handle_text("burnish is an action")
    manager.kb.close()
    again = build_manager(open_knowledge_base(db))
    assert again.grammar.parse_name("burnish fork").action == "burnish"


def test_background_answers_and_changes_object_knowledge():
    manager = build_manager(open_knowledge_base(":memory:"))
    for line in ("hi robot", "i would like to teach you a task", "it is ready", "yes"):
        manager.handle_text(line)
    said = manager.handle_text("tell me your knowledge about knife").utterances[0]
    assert "knife" in said and "cut food" in said
    assert manager.handle_text("tell me its color").utterances == ["Its main color is pink."]
    changed = manager.handle_text("its main color should be blue").utterances[0]
    assert "from pink to blue" in changed
    assert manager.kb.get_object("knife").color == "blue"


def test_teaching_an_object_name_by_pointing_in_the_workcell(tmp_path):
    """Stage 1 with the real simulator: point the gripper at the unnamed spatula, ask, teach, recognise it later."""
    from teachbot.hardware.trajectories import block_grasp_pose, offset

    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"), {"scene": "workcell", "vision_noise": "off"})
    for line in ("hi robot", "i would like to teach you a task"):
        manager.handle_text(line)
    said = " ".join(manager.handle_text("it is ready").utterances)
    assert "I cannot name yet" in said
    report = manager.ctx.memory.exploration
    cell = manager.robot.sim.workcell  # the simulator's ground truth, to know which detection is which

    def nearest(objects, model):
        truth = cell.object_pose(cell.body(model))
        return min(objects, key=lambda o: math.dist(o.pose[:2], truth[:2]))

    spatula = nearest(report.objects, "spatula")
    manager.handle_text("yes")
    arm = manager.robot.sim.arm  # the teacher's hand, here commanded directly instead of teleoperated
    assert arm.acquire("teacher")
    assert arm.move_to("teacher", offset(block_grasp_pose(spatula.pose, tilt_deg=80), dz=0.10))
    arm.release("teacher")
    assert "cannot recognise this object" in manager.handle_text("tell me the name of this object").utterances[0]
    assert "recognise this object as spatula" in manager.handle_text("its name is spatula").utterances[0]
    stored = manager.kb.get_object("spatula")
    assert stored.identifiable and stored.features and "extent" in stored.features[0]
    again = manager.robot.explore(manager.ctx.known_features())
    assert nearest(again.objects, "spatula").name == "spatula" and nearest(again.objects, "spoon").name is None
    manager.close()


def _teachbot(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "teachbot.cli", *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, **kw)


def test_resume_after_the_process_is_killed(tmp_path):
    db = tmp_path / "kb.sqlite"
    proc = _teachbot("--db", str(db), "--confirm", "always")
    lines = ["hi robot", "i would like to teach you a task", "it is ready", "no",
             "the task name is lay out table", "yes", "it has two steps", "yes", "it is lay out knife", "yes"]
    for line in lines:
        proc.stdin.write(line + "\n")
    proc.stdin.flush()
    out = []
    while "name of this subtask" not in "".join(out) or "lay out knife. Is this right" not in "".join(out):
        line = proc.stdout.readline()
        assert line, "teachbot ended early: " + proc.stderr.read()
        out.append(line)
    # wait for the reply to the final "yes" (the next question) and kill without any goodbye
    while "How many steps does this subtask include" not in "".join(out[-3:]):
        line = proc.stdout.readline()
        assert line
        out.append(line)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    again = _teachbot("--db", str(db), "--confirm", "always")
    stdout, stderr = again.communicate("hi robot\ni would like to teach you a task\nyes\n", timeout=120)
    assert "Traceback" not in stderr
    assert "lay out table, has not been completely taught" in stdout
    assert stdout.rstrip().endswith("How many steps does this subtask include?")


def test_repl_shows_no_traceback_for_a_broken_database(tmp_path):
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"garbage" * 100)
    proc = _teachbot("--db", str(bad))
    stdout, stderr = proc.communicate("hi robot\n", timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in stderr and "left untouched" in stderr


FAMILIES = ["hi robot", "i would like to teach you a task", "it is ready", "yes", "no", "no that is wrong",
            "switch to tasks", "switch to objects", "what objects do you know about", "tell me its color",
            "tell me your knowledge about knife", "its color is red", "the task name is lay out table",
            "it has two steps", "it is a primitive subtask", "the hand action is close gripper",
            "there is no hand action", "go to its parent subtask", "go to its next subtask",
            "go to the next teaching and learning stage", "go to the previous teaching and learning stage",
            "go to the introduce overall task stage", "it is an object", "the subtask name is wibble knife",
            "show me the task structure", "what can i say", "stop", "next step", "move more left",
            "please perform the task pour juice for me", "the subtask name is pick up knife", "@restart"]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(st.sampled_from(FAMILIES), st.text(max_size=30)), min_size=1, max_size=25))
def test_any_sequence_of_utterances_gets_an_answer_and_never_an_error(tmp_path_factory, turns):
    db = tmp_path_factory.mktemp("fuzz") / "kb.sqlite"
    manager = build_manager(open_knowledge_base(db))
    for text in turns:
        if text == "@restart":
            manager.kb.close()
            manager = build_manager(open_knowledge_base(db))
            continue
        reply = manager.handle_text(text)
        assert reply.utterances or reply.displays or not text.strip() or isinstance(reply.intent, I.Unparsed)
        assert not any("something went wrong" in u for u in reply.utterances), (text, reply.utterances)
    manager.kb.close()
