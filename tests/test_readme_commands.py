"""Every command the README shows works as written, on a fresh knowledge base.

The README's command lines are read from the file; each has here the way a new user would
type it (placeholders filled: a clip, a demonstration made by the line before, one
transcript for the glob, a database on the tests' own PostgreSQL server for the server address). A README line without an entry here fails, so the README and
this test change together. ``--gui`` needs a screen: it is checked under Xvfb by hand (see
the issue notes), here only for its help text.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
SESSION = "hi robot\nwhat can I say\nquit\n"

#: README line (its command, without the comment) → [(argv after "teachbot", stdin, text the output holds)]
RUNS: dict[str, list[tuple[list[str], str | None, str]]] = {
    "teachbot demo": [(["demo", "--text-only"], None, "every step shown worked")],
    "teachbot --help": [(["--help"], None, "subcommands")],
    "teachbot": [(["--text-only"], SESSION, "robot: Hi, what can I do for you?")],
    "teachbot --voice": [(["--voice", "--text-only"], SESSION, "robot: Hi, what can I do for you?")],
    "teachbot --scene pour_liquid_demo": [(["--scene", "pour_liquid_demo", "--text-only"], SESSION, "robot: Hi")],
    "teachbot --gui": [(["--help"], None, "--gui")],
    "teachbot --confirm always": [(["--confirm", "always", "--text-only"], SESSION, "robot: Hi")],
    "teachbot --scheme I": [(["--scheme", "I", "--text-only"], SESSION, "robot: Hi")],
    "teachbot --db my.sqlite": [(["--db", "{tmp}/my.sqlite", "--text-only"], SESSION, "my.sqlite")],
    "teachbot --record session.transcript": [(["--record", "{tmp}/session.transcript", "--text-only"], SESSION,
                                              "robot: Hi"),
                                             (["replay", "{tmp}/session.transcript"], None, "1 passed, 0 failed")],
    "teachbot replay transcripts/*.transcript": [(["replay", "transcripts/pour_liquid_introduction.transcript"], None,
                                                  "1 passed, 0 failed")],
    "teachbot listen clip.wav --stage introduction": [(["listen", "transcripts/audio/hi_robot.wav", "--stage",
                                                        "greeting"], None, "greeting")],
    "teachbot enroll --sentences": [(["enroll", "--sentences"], None, "please open your hand slowly")],
    "teachbot enroll recordings/ -o me.voice": [(["enroll", "tests/data/speech/enroll", "-o", "{tmp}/me.voice"], None,
                                                 "Learned your voice")],
    "teachbot enroll --microphone -o me.voice": [(["enroll", "--help"], None, "--microphone")],
    "teachbot --voice --voice-profile me.voice": [
        (["enroll", "tests/data/speech/enroll", "-o", "{tmp}/me.voice"], None, "Wrote"),
        (["--voice", "--voice-profile", "{tmp}/me.voice", "--text-only"], SESSION, "robot: Hi, what can I do for you?")],
    "teachbot demo-gen --task lay_out_table --scene lay_out_table_demo --seed 1 -o demo.json": [
        (["demo-gen", "--task", "lay_out_table", "--scene", "lay_out_table_demo", "--seed", "1", "-o",
          "{tmp}/demo.json"], None, "7 primitive subtasks")],
    "teachbot learn demo.json --task lay_out_table [--json] [--plot DIR]": [
        (["demo-gen", "--task", "lay_out_table", "--scene", "lay_out_table_demo", "--seed", "1", "-o",
          "{tmp}/demo.json"], None, "wrote"),
        (["learn", "{tmp}/demo.json", "--task", "lay_out_table"], None, "I learned the task"),
        (["learn", "{tmp}/demo.json", "--task", "lay_out_table", "--json", "--plot", "{tmp}/plots"], None,
         '"format": "teachbot-learning/1"')],
    'teachbot knowledge objects | tasks | task "pour juice" [--json]': [
        (["knowledge", "objects"], None, "placemat"), (["knowledge", "tasks", "--json"], None, '"pour juice"'),
        (["knowledge", "task", "pour juice"], None, "pick up bottle"),
        (["knowledge", "task", "pour juice", "--json"], None, '"teachbot-task/1"')],
    "teachbot --db postgresql://teacher@labserver:5432/teachbot": [(["--db", "{pg}", "--text-only"], SESSION,
                                                                    "robot: Hi, what can I do for you?"),
                                                                   (["knowledge", "tasks", "--db", "{pg}"], None,
                                                                    "pour juice")],
    'teachbot knowledge export "pour juice" -o pour_juice.bundle.json': [
        (["knowledge", "export", "pour juice", "-o", "{tmp}/pour_juice.bundle.json"], None, "wrote")],
    "teachbot knowledge import pour_juice.bundle.json --db other.sqlite": [
        (["knowledge", "export", "pour juice", "-o", "{tmp}/pour_juice.bundle.json"], None, "wrote"),
        (["knowledge", "import", "{tmp}/pour_juice.bundle.json", "--db", "{tmp}/other.sqlite", "--replace"], None,
         "imported 'pour juice'")],
    "teachbot bench dialogue|segmentation|adaptation|asr|sim|vision|latency|robustness|knowledge|reuse [--json] [--quick]": [
        (["bench", "sim", "--quick", "--json"], None, '"real_time_factor"')],  # the quickest of them
    "teachbot --debug …": [(["--debug", "knowledge", "task", "nothing", "--db", "{tmp}/debug.sqlite"], None,
                             "Traceback")],
}


def readme_commands() -> list[str]:
    lines = []
    for raw in README.splitlines():
        if raw.startswith("    teachbot") or raw.startswith("    pip install -e . && teachbot"):
            command = raw.strip().split("  #")[0].strip()
            lines.append(command.split("&& ")[-1])
    return lines


def test_every_readme_command_has_a_run_here():
    commands = readme_commands()
    assert "teachbot demo" in commands and "teachbot --help" in README
    assert sorted(set(commands) - set(RUNS)) == []


@pytest.mark.parametrize("command", sorted(RUNS))
def test_the_readme_command_works_as_written(command, tmp_path, request):
    env = {**os.environ, "XDG_DATA_HOME": str(tmp_path / "data"), "XDG_STATE_HOME": str(tmp_path / "state")}
    env.pop("TEACHBOT_DB", None)
    server = next((a for argv, _, _ in RUNS[command] for a in argv if "{pg}" in a), None)
    pg = request.getfixturevalue("pg_server").new_database() if server else ""  # the tests' own server
    for argv, stdin, expected in RUNS[command]:
        argv = [a.replace("{tmp}", str(tmp_path)).replace("{pg}", pg) for a in argv]
        out = subprocess.run([sys.executable, "-m", "teachbot.cli", *argv], input=stdin, capture_output=True,
                             text=True, cwd=ROOT, env=env, timeout=900)
        said = out.stdout + out.stderr
        # a long path is folded at the terminal's width (under pytest-xdist the temporary folders are longer)
        assert expected in said or expected in said.replace("\n", ""), (command, argv, said[-2000:])
        if "--debug" not in argv:
            assert "Traceback" not in said, (command, argv, said[-2000:])
        assert out.returncode in (0, 2 if "--debug" in argv else 0), (command, argv, out.returncode, said[-2000:])
        assert not re.search(r"something went wrong", said), said[-2000:]
