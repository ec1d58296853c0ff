"""Stages 3 and 4 against the real simulator, headless: exploration, teleoperation, cues, recording."""

from pathlib import Path

import pytest

from teachbot.app import build_manager, open_knowledge_base
from teachbot.dialogue.transcript import play_teacher_side

ROOT = Path(__file__).resolve().parents[1]
TRANSCRIPT = ROOT / "transcripts" / "demonstration_lay_out_table.transcript"


def play(transcript: Path, db: Path):
    """Play the teacher's side of a transcript; the manager is kept for inspection."""
    kb = open_knowledge_base(db)
    manager = build_manager(kb, {"scene": "lay_out_table_demo"})
    said = play_teacher_side(manager, transcript)
    return kb, manager, said


def test_a_step_by_step_recording_is_kept_for_its_subtask(tmp_path):
    kb, manager, said = play(TRANSCRIPT.parent / "stepwise.transcript", tmp_path / "kb.sqlite")
    entries = kb.demonstration_entries(manager.ctx.task_id)
    assert len(entries) == 1
    node_id, record = entries[0]
    assert kb.task(manager.ctx.task_id).root.find(node_id).name == "pick up knife"
    duration = record["samples"]["t"][-1]
    assert 6.5 < duration < 7.5  # 6 s, then continued for 1 s more in the same recording
    grips = record["samples"]["gripper"]
    assert grips[0] == 0 and 1 in grips  # the knife was grasped in this step
    manager.close()


@pytest.fixture(scope="module")
def taught(tmp_path_factory):
    """The Lay out Table transcript played on a workcell kept for inspection."""
    kb, manager, said = play(TRANSCRIPT, tmp_path_factory.mktemp("demo") / "kb.sqlite")
    cell = manager.robot.sim.workcell
    yield {"kb": kb, "task": manager.ctx.task_id, "said": said, "manager": manager,
           "poses": {n: cell.object_pose(cell.body(n)) for n in ("knife", "fork", "placemat")},
           "violations": list(manager.robot.sim.arm.violations)}
    manager.close()


def test_knife_and_fork_end_on_the_placemat(taught):
    mat = taught["poses"]["placemat"]
    for name in ("knife", "fork"):
        pose = taught["poses"][name]
        assert abs(pose[0] - mat[0]) < 0.20 and abs(pose[1] - mat[1]) < 0.20, (name, pose)
        assert pose[2] > mat[2], name  # resting on top of it, not beside it
    assert taught["violations"] == []


def test_the_kept_demonstration_is_in_the_knowledge_base(taught):
    entries = taught["kb"].demonstration_entries(taught["task"])
    assert len(entries) == 1 and entries[0][0] is None
    record = entries[0][1]
    assert record["format"] == "teachbot-demonstration/1"
    cues = [e for e in record["events"] if e["kind"] == "cue"]
    assert [c["text"] for c in cues] == ["first step", "next step", "next step", "next step"]
    assert [round(c["t"], 1) for c in cues] == [0.3, 6.4, 12.2, 18.3]
    grips = record["samples"]["gripper"]
    changes = sum(1 for a, b in zip(grips, grips[1:]) if a != b)
    assert changes == 4  # two grasps and two releases
    assert {o["name"] for o in record["objects"]} >= {"knife", "fork", "placemat"}


def test_learning_followed_the_demonstration(taught):
    said = " ".join(taught["said"])
    assert "I have learned the task" in said
    saved = taught["kb"].load_record(taught["task"], "learning_result")
    assert saved["success"] is True
    assert [a["primitive"] for a in saved["assignment"]] == [
        "pick up knife", "place knife onto placemat", "pick up fork", "place fork onto placemat"]


def test_stop_halts_the_arm(taught):
    manager = taught["manager"]
    assert manager.handle_text("stop").utterances == ["Stopped."]
    assert manager.robot.sim.arm.status().stopped


def test_following_an_external_tracker_over_udp():
    import json
    import socket

    from teachbot.robot_side import RobotSide

    robot = RobotSide("lay_out_table_demo", beads=0)
    host, port = robot.enable_udp(0)
    assert host == "127.0.0.1"
    verdict = robot.follow()
    assert not verdict and "no hand pose has arrived" in verdict.reason
    start = robot.sim.arm.pose()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sender.sendto(b"not json", (host, port))
        sender.sendto(json.dumps({"pose": list(start), "grip": 0}).encode(), (host, port))
        assert robot.follow()
        moved = (start[0], start[1], start[2] - 0.05, *start[3:])
        for _ in range(100):  # 2 s of simulated time, the tracker sending at the control rate
            sender.sendto(json.dumps({"pose": list(moved), "grip": 0}).encode(), (host, port))
            robot.sim.workcell.step_period()
    finally:
        sender.close()
    assert abs(robot.sim.arm.pose()[2] - moved[2]) < 0.005
    assert robot._udp.malformed == 1
    robot.close()


def test_knowledge_exports_the_kept_demonstration(taught, tmp_path):
    import json
    import subprocess
    import sys

    db = taught["kb"].path
    out = tmp_path / "demo.json"
    run = subprocess.run([sys.executable, "-m", "teachbot.cli", "knowledge", "demonstration", "lay", "out", "table",
                          "-o", str(out), "--db", str(db)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    record = json.loads(out.read_text())
    assert record["format"] == "teachbot-demonstration/1" and len(record["samples"]["t"]) > 500
