"""Every bundled transcript replays green; a wrong expectation is reported with its line."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from teachbot.app import make_replayer
from teachbot.dialogue.transcript import TranscriptError, fold, parse_transcript

ROOT = Path(__file__).resolve().parents[1]
TRANSCRIPTS = sorted((ROOT / "transcripts").glob("*.transcript"))


def test_there_are_transcripts_for_every_required_session():
    names = {p.stem for p in TRANSCRIPTS}
    assert {"demo_lay_out_table", "fig6_1_lay_out_table", "pour_liquid_introduction", "corrections",
            "stage_navigation", "unknown_word", "resume_after_restart", "bad_input", "demonstration_lay_out_table",
            "stepwise", "voice"} <= names


@pytest.mark.parametrize("path", TRANSCRIPTS, ids=[p.stem for p in TRANSCRIPTS])
def test_transcript_replays(path):
    outcome = make_replayer().run(path)
    assert outcome.passed, outcome.summary()


def test_a_wrong_expectation_fails_at_its_line(tmp_path):
    bad = tmp_path / "bad.transcript"
    bad.write_text("T: hi robot\nR: Hi, what can I do for you?\nT: hi robot\nR: Goodbye forever.\n")
    outcome = make_replayer().run(bad)
    assert not outcome.passed and outcome.line == 4
    assert "Goodbye forever" in outcome.summary() and "what can I do for you" in outcome.summary()


def test_forbidden_lines_fail_when_said(tmp_path):
    bad = tmp_path / "forbidden.transcript"
    bad.write_text("T: hi robot\nR! (?i)what can i do\nT: hi robot\n")
    outcome = make_replayer().run(bad)
    assert not outcome.passed and outcome.line == 2


def test_one_utterance_may_satisfy_several_lines(tmp_path):
    ok = tmp_path / "ok.transcript"
    ok.write_text("T: hi robot\nT: i would like to teach you a task\nT: it is ready\nT: yes\n"
                  "T: what objects do you know about\nR~ knife\nR~ fork\nR~ placemat\n")
    assert make_replayer().run(ok).passed


def test_unreadable_lines_are_reported(tmp_path):
    bad = tmp_path / "garbled.transcript"
    bad.write_text("T: hi robot\nRobot says hello\n")
    with pytest.raises(TranscriptError, match=":2:"):
        parse_transcript(bad)
    assert not make_replayer().run(bad).passed


def test_fold_ignores_case_spacing_and_final_punctuation():
    assert fold("The  task name is Lay out table. ") == fold("the task name is lay out table")
    assert fold("Is this right?") == "is this right"


def test_replay_command_prints_the_closing_line_and_exit_code(tmp_path):
    bad = tmp_path / "bad.transcript"
    bad.write_text("T: hi robot\nR: nothing like this\n")
    out = subprocess.run([sys.executable, "-m", "teachbot.cli", "replay", str(ROOT / "transcripts" / "bad_input.transcript"), str(bad)],
                         capture_output=True, text=True, cwd=ROOT)
    lines = out.stdout.strip().splitlines()
    assert lines[-1] == "1 passed, 1 failed" and out.returncode == 1
    assert lines[1].startswith("FAIL bad:2 expected")


def test_recorded_session_replays(tmp_path):
    record = tmp_path / "session.transcript"
    db = tmp_path / "kb.sqlite"
    talk = "hi robot\ni would like to teach you a task\nit is ready\nno\nthe task name is pour liquid\n"
    out = subprocess.run([sys.executable, "-m", "teachbot.cli", "--db", str(db), "--record", str(record)],
                         input=talk, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    text = record.read_text()
    assert "T: the task name is pour liquid" in text and "R: The task name is pour liquid. Is this right?" in text
    assert make_replayer().run(record).passed


def test_knowledge_task_json_has_the_brief_shape(tmp_path):
    out = subprocess.run([sys.executable, "-m", "teachbot.cli", "knowledge", "task", "pour", "juice", "--json",
                          "--db", str(tmp_path / "kb.sqlite")], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    tree = json.loads(out.stdout)
    assert tree["format"] == "teachbot-task/1" and tree["learned"] is False  # a seeded structure, no motion
    assert tree["relationship"] == "sequential"
    move = tree["children"][1]
    assert move["slots"] == {"action": "move", "dir_prep": "to", "modifier": None, "object": "bottle",
                             "source": None, "target": "cup"}
    assert move["hand_actions"] == []


def test_knowledge_of_a_missing_task_is_a_friendly_error(tmp_path):
    out = subprocess.run([sys.executable, "-m", "teachbot.cli", "knowledge", "task", "nothing", "--db",
                          str(tmp_path / "kb.sqlite")], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and "no task called 'nothing'" in out.stderr and "Traceback" not in out.stderr
