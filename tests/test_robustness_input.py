"""Validation at the door: scenes, hand-pose datagrams, transcript directives, unsafe poses, threads.

Every bad input gets a message naming the file (or the option) and what is allowed, the arm
is never commanded outside the safety unit's checks, and nothing ends a replay without its
PASS or FAIL line.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from teachbot.app import make_replayer
from teachbot.bench.robustness import DATAGRAM_KINDS
from teachbot.cli import main
from teachbot.dialogue.transcript import TranscriptRecorder, parse_transcript
from teachbot.errors import FormatError, TeachbotError
from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.kinematics import JOINT_LIMITS
from teachbot.hardware.safety import SafetyUnit, start_configuration
from teachbot.hardware.scene import load_scene
from teachbot.hardware.sources import MAX_DATAGRAM_BYTES, UdpSource
from teachbot.hardware.workcell import Workcell, WorkcellConfig
from teachbot.robot_side import RobotSide, check_scene

GOOD_POSE = [0.6, 0.1, 0.109, 0.0, 0.0, 0.0, 1.0]
START = list(load_scene("lay_out_table_demo").robot_start)


def _scene(objects, robot_start=None) -> dict:
    return {"format": "teachbot-scene/1", "objects": objects, "robot_start": robot_start or START}


def _knife(pose=None, model="knife", name="knife") -> dict:
    return {"name": name, "model": model, "pose": pose or GOOD_POSE}


BAD_SCENES = {
    "far away": (_scene([_knife([1000.0, 1000.0, 0.109, 0, 0, 0, 1])]), "objects[0].pose", "from the robot"),
    "below the table": (_scene([_knife([0.6, 0.1, -5.0, 0, 0, 0, 1])]), "objects[0].pose", "z = -5"),
    "x = 1e308": (_scene([_knife([1e308, 0.1, 0.109, 0, 0, 0, 1])]), "objects[0].pose", "from the robot"),
    "unknown model": (_scene([_knife(model="teapot")]), "objects[0].model", "does not know"),
    "a thousand objects": (_scene([_knife(name=None)] * 1000), "objects", "at most 40"),
    "pose as text": (_scene([_knife("0000001")]), "objects[0].pose", "7 numbers"),
    "zero quaternion": (_scene([_knife([0.6, 0.1, 0.109, 0, 0, 0, 0])]), "objects[0].pose", "zero quaternion"),
    "a name twice": (_scene([_knife(), _knife()]), "objects[1].name", "names two objects"),
    "no robot start": ({"format": "teachbot-scene/1", "objects": []}, "robot_start", "missing"),
    "wrong format": ({"format": "teachbot-scene/9", "objects": [], "robot_start": START}, "format", "must be"),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENES))
def test_a_bad_scene_file_is_refused_naming_the_key(tmp_path, case):
    data, key, problem = BAD_SCENES[case]
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(FormatError) as caught:
        check_scene(str(path))
    assert str(path) in str(caught.value) and f"'{key}'" in str(caught.value) and problem in str(caught.value)


@pytest.mark.parametrize("content, problem", [
    (b"\xff\xfe\x00 not text", "not UTF-8 text"),
    (b"[" * 100_000, "nested too deeply"),
    (b'{"format": "teachbot-scene/1", "objects": [], "robot_start": [NaN, 0, 0, 0, 0, 0, 1]}', "NaN"),
    (b"{ this is not json", "not valid JSON"),
])
def test_a_file_that_is_not_json_says_so(tmp_path, content, problem):
    path = tmp_path / "scene.json"
    path.write_bytes(content)
    with pytest.raises(TeachbotError, match=problem):
        check_scene(str(path))


def test_a_start_pose_inside_the_table_never_reaches_the_arm(tmp_path):
    inside = list(START)
    inside[2] = -0.03
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(_scene([_knife()], inside)), encoding="utf-8")
    with pytest.raises(TeachbotError, match="'robot_start' is not a safe start pose"):
        check_scene(str(path))
    with pytest.raises(TeachbotError, match="robot_start"):
        RobotSide(str(path))
    with pytest.raises(TeachbotError, match="not safe for the arm"), Workcell(WorkcellConfig(beads=0)) as cell:
        cell.load(load_scene(str(path)))  # the workcell itself refuses it too


@pytest.mark.parametrize("joints", [[0.0] * 5, [0.0] * 7, [0.0, 0.3, math.nan, 0, 0, 0], [math.inf] * 6,
                                    ["a"] * 6, None, [0.0, 0.3, 1.2, 0.0, 0.4, 1e308]])
def test_the_safety_unit_refuses_what_is_not_a_configuration(joints):
    verdict = SafetyUnit().check(joints)
    assert not verdict and verdict.reason


@pytest.mark.parametrize("pose", [[math.nan] * 7, [0.5, 0.0, 0.4], [0.5, 0, 0.4, 0, 0, 0, 0], "0000001",
                                  [0.5, 0.0, math.inf, 0, 0, 0, 1]])
def test_start_poses_and_motions_that_are_not_poses_are_refused(pose):
    joints, verdict = start_configuration(pose)
    assert joints is None and not verdict
    with Workcell(WorkcellConfig(beads=0), load_scene("lay_out_table_demo")) as cell:
        arm = SimulatedArm(cell)
        assert arm.acquire("test")
        before = arm.joints()
        verdict = arm.move_towards("test", pose)
        assert not verdict and verdict.reason
        arm.advance(0.2)
        assert np.allclose(arm.joints(), before, atol=1e-3)
        assert arm.violations == []


def test_every_configuration_the_safety_unit_passes_is_within_the_joint_limits():
    rng = np.random.default_rng(3)
    unit = SafetyUnit()
    lo, hi = np.array(JOINT_LIMITS).T
    for _ in range(300):
        q = rng.uniform(lo - 0.5, hi + 0.5)
        if unit.check(q):
            assert ((q >= lo) & (q <= hi)).all()


def test_udp_datagrams_that_are_not_hand_poses_are_dropped_and_counted():
    source = UdpSource()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        good = {"pose": [0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 1.0], "grip": 1}
        for datagram in DATAGRAM_KINDS:
            sender.sendto(datagram, source.address)
        sender.sendto(json.dumps(good).encode(), source.address)
        time.sleep(0.05)
        sample = source.sample_at(1.0)
        while source.received + source.malformed < len(DATAGRAM_KINDS) + 1:
            time.sleep(0.01)
            sample = source.sample_at(1.0) or sample
        assert source.malformed == len(DATAGRAM_KINDS) and source.received == 1
        assert sample.pose == tuple(good["pose"]) and sample.grip == 1
        assert len(DATAGRAM_KINDS[0]) > MAX_DATAGRAM_BYTES
    finally:
        sender.close()
        source.close()


def test_a_bad_datagram_while_following_is_counted_and_the_demonstration_goes_on():
    side = RobotSide("lay_out_table_demo", beads=0)
    try:
        host, port = side.enable_udp(0)
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sender.sendto(json.dumps({"pose": [0, 0, 0, 0, 0, 0, 1], "grip": 0}).encode(), (host, port))
        time.sleep(0.05)
        assert side.follow()
        for _ in range(3):
            sender.sendto(b"[" * 60_000, (host, port))
        sender.sendto(json.dumps({"pose": [0.02, 0, 0, 0, 0, 0, 1], "grip": 0}).encode(), (host, port))
        side.wait("2.0")
        assert side.following()
        recorded = side.teleoperation.recording()["samples"]["t"]
        assert recorded[-1] >= 1.9  # the whole two seconds were recorded
        assert side.dropped_hand_poses() == 3
        sender.close()
    finally:
        side.close()


def test_a_failing_control_period_stops_the_robot_and_says_so_once():
    side = RobotSide("lay_out_table_demo", beads=0)
    told: list[str] = []
    try:
        side.sim.workcell.add_controller(lambda t: 1 / 0)  # a fault inside the simulation clock
        side.run_in_real_time(threading.Lock(), on_failure=told.append)
        deadline = time.monotonic() + 60
        while len(told) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(told) == 2, told
        assert "I stopped the robot" in told[0] and "ZeroDivisionError" in told[0]
        assert "keeps failing" in told[1]
        assert side.sim.arm.status().stopped
    finally:
        side.close()


def test_closing_the_robot_while_a_turn_holds_the_clock_lock_ends_the_clock_cleanly(monkeypatch):
    """The REPL closes the robot holding the turn lock; the clock, waiting for that lock, must end without
    an exception of its own (it used to find the simulation gone and die with a traceback)."""
    raised: list[type] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: raised.append(args.exc_type))
    side = RobotSide("lay_out_table_demo", beads=0)
    side.sim  # the workcell starts before the clock, as in the REPL
    lock = threading.Lock()
    side.run_in_real_time(lock)
    clocks = [t for t in threading.enumerate() if t.name == "teachbot-sim-clock"]
    assert clocks
    with lock:
        time.sleep(0.3)  # several control periods: the clock now waits for the lock
        side.close()
    for clock in clocks:
        clock.join(timeout=10)
        assert not clock.is_alive()
    assert raised == []


def _replay(tmp_path: Path, text: str):
    path = tmp_path / "case.transcript"
    path.write_text(text, encoding="utf-8")
    return make_replayer().run(path)


@pytest.mark.parametrize("directive, expected", [
    ("@option confirm=sometimes", "confirm must be always or adaptive"),
    ("@option seed=abc", "seed must be a whole number"),
    ("@option colour=blue", "there is no option"),
    ("@wait nan", "from 0 to 3600"), ("@wait inf", "from 0 to 3600"), ("@wait forever", "@wait takes"),
    ("@wait 1e9", "from 0 to 3600"), ("@scene nope", "there is no scene called 'nope'"),
    ("T@99999: next step", "a time from 0 to 3600"), ("T@1e9: next step", "cannot read this line"),
    ("@nonsense", "a known directive"), ("@teleop nowhere.csv", "a hand-pose file at nowhere.csv"),
    ("T: " + "a" * 20_000, "at most 10000 characters"),
])
def test_a_bad_directive_fails_the_replay_at_its_line(tmp_path, directive, expected):
    outcome = _replay(tmp_path, f"T: hi robot\n{directive}\nT: hi robot\n")
    assert not outcome.passed and outcome.line == 2
    assert expected in outcome.summary(), outcome.summary()


def test_a_doubled_and_in_a_transcript_gives_its_verdict(tmp_path):
    outcome = _replay(tmp_path, "T: hi and and robot\nR~ (?i)did not understand\n")
    assert outcome.passed, outcome.summary()


def test_replay_of_bad_directives_prints_a_line_for_every_file(tmp_path, capsys):
    bad = tmp_path / "bad.transcript"
    bad.write_text("@wait forever\n", encoding="utf-8")
    good = tmp_path / "good.transcript"
    good.write_text("T: hi robot\nR~ (?i)what can i do\n", encoding="utf-8")
    assert main(["replay", str(bad), str(good)]) == 1
    out = capsys.readouterr().out
    assert "FAIL bad:1" in out and "PASS good" in out and "1 passed, 1 failed" in out


@pytest.mark.parametrize("odd", ["\u2028", "\u2029", "\x0b", "\x0c", "\x85", "\x1c", "\r", "\x00"])
def test_recorded_teacher_lines_stay_one_line(tmp_path, odd):
    path = tmp_path / "rec.transcript"
    with open(path, "w", encoding="utf-8") as stream:
        recorder = TranscriptRecorder(stream)
        recorder.teacher(f"hi{odd}robot")
        recorder.robot([f"Hi{odd}there."])
    items = parse_transcript(path)
    assert [i.kind for i in items] == ["T", "R"]
    assert items[0].text == "hi robot"


@pytest.mark.parametrize("port, problem", [("70000", "port number from 1024 to 65535"),
                                           ("80", "ports below 1024")])
def test_a_udp_port_out_of_range_gets_a_clear_message(tmp_path, capsys, port, problem):
    assert main(["--db", str(tmp_path / "kb.sqlite"), "--udp", port, "--text-only"]) == 2
    err = capsys.readouterr().err
    assert problem in err and "went wrong" not in err


def test_a_busy_udp_port_gets_a_clear_message(tmp_path, capsys):
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    try:
        port = busy.getsockname()[1]
        assert main(["--db", str(tmp_path / "kb.sqlite"), "--udp", str(port), "--text-only"]) == 2
        err = capsys.readouterr().err
        assert f"UDP port {port} is already in use" in err
    finally:
        busy.close()


HEADER = "t,x,y,z,qx,qy,qz,qw,grip\n"
BAD_STREAMS = {
    "time goes back": (HEADER + "0,0,0,0,0,0,0,1,0\n1,0,0,0,0,0,0,1,0\n0.5,0,0,0,0,0,0,1,0\n", "times must increase"),
    "nan time": (HEADER + "nan,0,0,0,0,0,0,1,0\n", "finite number of seconds"),
    "grip nan": (HEADER + "0,0,0,0,0,0,0,1,nan\n", r"must be 0 \(open\) or 1 \(closed\)"),
    "grip half": (HEADER + "0,0,0,0,0,0,0,1,0.5\n", r"must be 0 \(open\) or 1 \(closed\)"),
    "inf position": (HEADER + "0,inf,0,0,0,0,0,1,0\n", "7 finite numbers"),
    "zero quaternion": (HEADER + "0,0,0,0,0,0,0,0,0\n", "zero quaternion"),
    "too fast": (HEADER + "".join(f"{i * 1e-6},0,0,0,0,0,0,1,0\n" for i in range(20)), "samples a second"),
    "column missing": ("t,x,y,z,qx,qy,qz,grip\n0,0,0,0,0,0,0,1\n", "'qw' is missing"),
    "words": (HEADER + "0,a,b,c,0,0,0,1,0\n", "nine numbers"),
    "record pose as text": (json.dumps({"format": "teachbot-demonstration/1", "samples": {
        "t": [0.0], "pose": ["0000001"], "gripper": [0]}}), "a pose of 7 numbers"),
    "record huge time": ('{"format": "teachbot-demonstration/1", "samples": {"t": [0, 1e400], '
                         '"pose": [[0,0,0,0,0,0,1],[0,0,0,0,0,0,1]], "gripper": [0, 0]}}', "finite number"),
    "record NaN": ('{"format": "teachbot-demonstration/1", "samples": {"t": [NaN], '
                   '"pose": [[0,0,0,0,0,0,1]], "gripper": [0]}}', "NaN"),
}


@pytest.mark.parametrize("case", sorted(BAD_STREAMS))
def test_a_bad_hand_pose_file_is_refused_naming_what_is_wrong(tmp_path, case):
    from teachbot.hardware.teleoperation import RecordedHandStream

    text, problem = BAD_STREAMS[case]
    path = tmp_path / ("stream.json" if text.startswith("{") else "stream.csv")
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TeachbotError, match=problem) as caught:
        RecordedHandStream.from_file(path)
    assert str(path) in str(caught.value)


def test_a_hand_pose_file_that_is_not_text_says_so(tmp_path):
    from teachbot.hardware.teleoperation import RecordedHandStream

    path = tmp_path / "stream.csv"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    with pytest.raises(TeachbotError, match="not UTF-8 text"):
        RecordedHandStream.from_file(path)
