"""The interactive session in a real pseudo-terminal of 80 columns, read as a person sees it.

``teachbot`` runs in a pty (pexpect); everything it writes goes through a terminal emulator (pyte),
and the tests look at the emulated screen: what the robot says by itself during practice is
printed above the prompt in colour, never as escape codes shown as text; the prompt, the
toolbar and the progress line stay visible while the robot explores and practises; keyboard
teleoperation has a readout and a legend that fit, F1 prints every key, an unbound Alt key
types nothing, and "it is ready" while following is asked about.
"""

import os
import re
import shutil
import sys
import time
from pathlib import Path

import pexpect
import pyte
import pytest

from teachbot.app import build_manager, open_knowledge_base
from teachbot.dialogue.transcript import play_teacher_side

ROOT = Path(__file__).resolve().parents[1]
COLUMNS, ROWS = 80, 24
#: escape sequences shown as text: prompt-toolkit's escaped ESC ("?[1;32m"), caret notation, a bare ESC
GARBLED = re.compile(r"\?\[[0-9;]*[A-Za-z]|\^\[|\x1b")


def _taught(db: Path, transcript: Path, stage: str) -> Path:
    manager = build_manager(open_knowledge_base(db), {"scene": "lay_out_table_demo"})
    play_teacher_side(manager, transcript)
    if stage == "practice":
        while manager.current == "learning":  # confirm the proposed relationship
            manager.handle_text("yes")
    reached = manager.current
    manager.close()
    assert reached == stage
    return db


@pytest.fixture(scope="module")
def demonstrated_db(tmp_path_factory):
    """Lay out Table demonstrated by teleoperation, learned, a relationship still to confirm: the next
    session resumes in the learning stage and learns again."""
    return _taught(tmp_path_factory.mktemp("repl") / "demonstrated.sqlite",
                   ROOT / "transcripts" / "demonstration_lay_out_table.transcript", "learning")


@pytest.fixture(scope="module")
def learned_db(demonstrated_db, tmp_path_factory):
    """Lay out Table learned: the next session resumes in practice."""
    db = tmp_path_factory.mktemp("repl-learned") / "learned.sqlite"
    shutil.copy(demonstrated_db, db)
    manager = build_manager(open_knowledge_base(db), {"scene": "lay_out_table_demo"})
    for text in ("hi robot", "i would like to teach you a task", "yes"):
        manager.handle_text(text)
    while manager.current == "learning":  # confirm the proposed relationship
        manager.handle_text("yes")
    reached = manager.current
    manager.close()
    assert reached == "practice"
    return db


@pytest.fixture(scope="module")
def demonstration_db(tmp_path_factory):
    """Lay out Table's structure taught: the next session resumes in the demonstration stage."""
    folder = tmp_path_factory.mktemp("repl-demo")
    lines = (ROOT / "transcripts" / "perform_during_teaching.transcript").read_text(encoding="utf-8").splitlines()
    end = next(i for i, line in enumerate(lines) if "say 'it is ready'" in line)
    script = folder / "to_demonstration.transcript"
    script.write_text("\n".join(lines[:end + 1]) + "\n", encoding="utf-8")
    return _taught(folder / "kb.sqlite", script, "demonstration")


class Terminal:
    """``teachbot`` in a pty, its output fed to an emulated 80×24 screen."""

    def __init__(self, db: Path, home: Path) -> None:
        env = dict(os.environ, HOME=str(home), XDG_DATA_HOME=str(home / "data"), TERM="xterm", COLUMNS="80",
                   LINES="24", PYTHONPATH=str(ROOT))
        env.pop("NO_COLOR", None)
        self.screen = pyte.Screen(COLUMNS, ROWS)
        self.stream = pyte.Stream(self.screen)
        self.raw = ""
        self.watched: dict[str, str | None] = {}  # pattern -> the first screen that showed it
        self.child = pexpect.spawn(sys.executable, ["-m", "teachbot.cli", "--db", str(db), "--text-only"],
                                   cwd=str(ROOT), env=env, dimensions=(ROWS, COLUMNS), encoding="utf-8",
                                   codec_errors="replace")

    def pump(self, seconds: float = 0.2) -> None:
        end = time.monotonic() + seconds
        while True:
            try:
                data = self.child.read_nonblocking(65536, timeout=max(0.0, min(0.1, end - time.monotonic())))
            except pexpect.TIMEOUT:
                data = ""
            except pexpect.EOF:
                return
            if data:
                self.raw += data
                self.stream.feed(data)
                for pattern, shown in self.watched.items():
                    if shown is None and re.search(pattern, self.text):
                        self.watched[pattern] = self.text
                for _ in range(data.count("\x1b[6n")):  # a cursor position request: answered, as a terminal does
                    self.child.send(f"\x1b[{self.screen.cursor.y + 1};{self.screen.cursor.x + 1}R")
            if time.monotonic() >= end:
                return

    @property
    def text(self) -> str:
        return "\n".join(line.rstrip() for line in self.screen.display)

    def wait_for(self, pattern: str, timeout: float = 60.0) -> str:
        """Pump until the screen matches ``pattern`` (a regular expression); the screen then."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.pump(0.1)
            if re.search(pattern, self.text):
                return self.text
        raise AssertionError(f"the screen never showed /{pattern}/:\n{self.text}")

    def say(self, text: str, then: str | None = None, timeout: float = 60.0) -> str:
        self.child.send(text + "\r")
        return self.wait_for(then or re.escape(text), timeout)

    def close(self) -> None:
        if self.child.isalive():
            self.child.sendcontrol("d")
            try:
                self.child.expect(pexpect.EOF, timeout=30)
            except pexpect.TIMEOUT:
                self.child.terminate(force=True)


@pytest.fixture
def terminal(tmp_path):
    opened = []

    def start(db: Path) -> Terminal:
        copy = tmp_path / "kb.sqlite"
        shutil.copy(db, copy)
        term = Terminal(copy, tmp_path)
        opened.append(term)
        term.wait_for(r"(?m)^you>", timeout=120)
        return term

    yield start
    for term in opened:
        term.close()


def _resume(term: Terminal, then: str | None = r"say 'it is\s+ready'") -> None:
    term.say("hi robot", r"what can I do for you")
    term.say("i would like to teach you a task", r"Do you want to continue")
    if then is not None:
        term.say("yes", then)


def _prompt_is_last(screen: str, after: str) -> None:
    """The prompt is on the screen below the line containing ``after``."""
    lines = screen.splitlines()
    said = max(i for i, line in enumerate(lines) if after in line)
    assert any(line.startswith("you>") for line in lines[said + 1:]), screen


def test_what_the_robot_says_by_itself_in_practice_is_clean_and_the_prompt_stays(terminal, learned_db):
    term = terminal(learned_db)
    _resume(term)
    term.say("it is ready", r"practising|exploring|working on")  # the progress line, while the prompt waits
    assert re.search(r"(?m)^you>", term.text), term.text
    term.wait_for(r"Now: pick up knife", timeout=240)
    # the second announcement comes from the running task, while the teacher could be typing
    term.wait_for(r"Now: place knife onto placemat", timeout=240)
    screen = term.wait_for(r"▶ practising: place knife onto placemat · .* · \d+% of the task path", timeout=5)
    assert not GARBLED.search(screen), screen
    assert "?[" not in term.raw  # prompt-toolkit never had to escape an ESC it was given
    _prompt_is_last(screen, "Now: place knife onto placemat")
    # "robot:" is drawn bold green, not stripped of its colour
    row = next(y for y, line in enumerate(term.screen.display) if "Now: place knife" in line)
    cell = term.screen.buffer[row][0]
    assert term.screen.display[row].startswith("robot:") and cell.fg == "green" and cell.bold
    assert all(len(line) <= COLUMNS for line in screen.splitlines())


def test_the_prompt_and_a_progress_line_stay_while_the_robot_explores(terminal, demonstration_db):
    term = terminal(demonstration_db)
    _resume(term)
    progress = r"▶ exploring the workcell · \d+ s · view \d of \d+"
    term.watched[progress] = None  # every screen drawn is looked at, however briefly it stood
    term.child.send("it is ready\r")
    screen = term.wait_for(r"Exploration is finished(.|\n)*\nyou>", timeout=240)
    seen = term.watched[progress]
    assert seen is not None, "no progress line was drawn while the robot explored"
    assert re.search(r"(?m)^you>\s*$", seen), seen  # the prompt is there while the arm moves
    assert not GARBLED.search(screen), screen
    _prompt_is_last(screen, "Exploration is finished")


def test_learning_in_the_terminal_ends_with_a_clean_table_and_the_prompt(terminal, demonstrated_db):
    """(Learning takes a second or two here, too short to be sure the progress line is drawn on every
    machine; its wording is tested in test_terminal_view.)"""
    term = terminal(demonstrated_db)
    _resume(term, then=None)
    term.child.send("yes\r")  # resumes in the learning stage, which learns from the demonstration again
    term.wait_for(r"can be done in any order", timeout=240)
    # the table of segments is printed after the sentences: drawn whole, with its box characters
    screen = term.wait_for(r"┃ primitive subtask(.|\n)*│ pick up knife(.|\n)*└─+(.|\n)*stage: robot learning",
                           timeout=10)
    assert not GARBLED.search(screen), screen
    _prompt_is_last(screen, "└─")


def test_keyboard_teleoperation_at_80_columns(terminal, demonstration_db):
    term = terminal(demonstration_db)
    _resume(term)
    term.say("it is ready", r"Exploration is finished", timeout=240)
    screen = term.say("teleoperation system follow me", r"world frame: x [-\d.]+ y")
    legend = next(line for line in screen.splitlines() if line.startswith("Alt+ "))
    assert "w/s" in legend and "x steps" in legend and not legend.endswith("…")
    assert re.search(r"jogs in the tool frame · gripper open · coarse 10 mm/5° · F1 all keys", screen), screen
    x0 = float(re.search(r"world frame: x ([-\d.]+)", screen).group(1))

    term.child.send("\x1bg")  # Alt+g: close the gripper
    term.wait_for(r"gripper closed")
    term.child.send("\x1bx")  # Alt+x: fine steps
    term.wait_for(r"fine 2 mm/1°")
    term.child.send("\x1bx")
    term.wait_for(r"coarse 10 mm/5°")
    for _ in range(3):
        term.child.send("\x1bw")  # Alt+w: forward along the tool's x, which points out and down
        term.pump(0.3)
    end = time.monotonic() + 30  # three 10 mm steps along the tool's x, 50° below the horizontal: +19 mm in x
    while time.monotonic() < end:
        term.pump(0.2)
        screen = term.text
        shown = re.search(r"world frame: x ([-\d.]+)", screen)  # absent for a moment while it is redrawn
        x1 = float(shown.group(1)) if shown else x0
        if x1 > x0 + 0.015:
            break
    assert x1 > x0 + 0.015, screen
    assert re.search(r"pitch 5\d° yaw", screen), screen  # the orientation is read out

    term.child.send("\x1bp")  # Alt+p is bound to nothing: it must not type a "p"
    screen = term.say("first step", r"robot: Yes\.")
    assert "pfirst step" not in screen and "not understand" not in screen.lower()

    term.child.send("\x1bOP")  # F1: the whole key map, above the prompt
    screen = term.wait_for(r"Alt\+c\s+turn right(.|\n)*Other Alt keys do nothing(.|\n)*\nyou>")
    assert "Alt+x  fine/coarse steps" in screen and "Alt+g  open/close the gripper" in screen
    assert all(len(line) <= COLUMNS for line in screen.splitlines())

    screen = term.say("it is ready", r"Shall I stop following")
    term.say("no", r"I go on following you")
    screen = term.wait_for(r"I go on following you(.|\n)*world frame: x", timeout=5)  # still following the keys
    assert not GARBLED.search(screen), screen
