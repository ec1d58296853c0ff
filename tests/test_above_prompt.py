"""What the robot prints while the teacher's prompt comes and goes lands above the prompt, whole.

A real prompt-toolkit prompt reads from a pipe and draws into a buffer that a terminal emulator
(pyte) replays; the robot's lines are written from other threads, as the turn worker does.
"""

import io
import threading
import time

import pyte
from prompt_toolkit import PromptSession
from prompt_toolkit.data_structures import Size
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output.vt100 import Vt100_Output

from teachbot.commands.above_prompt import AbovePrompt


class _Terminal(io.StringIO):
    """The terminal's byte stream; a write containing ``hold_on`` waits until ``released`` is set."""

    def __init__(self, hold_on: str | None = None) -> None:
        super().__init__()
        self.hold_on, self.released, self.holding = hold_on, threading.Event(), threading.Event()
        self._lock = threading.Lock()

    def write(self, data: str) -> int:
        if self.hold_on is not None and self.hold_on in data:
            self.holding.set()
            self.released.wait(10)
        with self._lock:
            return super().write(data)

    def screen(self) -> list[str]:
        screen = pyte.Screen(80, 24)
        screen.set_mode(pyte.modes.LNM)  # a newline returns the carriage too, as a tty's onlcr does
        pyte.Stream(screen).feed(self.getvalue())
        return [line.rstrip() for line in screen.display if line.strip()]


def _prompting(session, above, answer):
    """The prompt in a thread of its own, as the REPL's main thread runs it; its answer in ``answer``."""
    def run():
        answer.append(session.prompt("you> ", pre_run=above.prompt_starts, handle_sigint=False))
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def _wait(condition, seconds=10.0):
    end = time.monotonic() + seconds
    while not condition() and time.monotonic() < end:
        time.sleep(0.01)
    return condition()


def test_without_a_prompt_the_text_goes_straight_out():
    terminal = _Terminal()
    with create_pipe_input() as pipe:
        session = PromptSession(input=pipe, output=Vt100_Output(terminal, lambda: Size(24, 80)))
        above = AbovePrompt(lambda: session.app)
        above.write("robot: Hello.\n")
    assert terminal.screen() == ["robot: Hello."]


def test_a_line_said_while_the_prompt_waits_is_drawn_above_it():
    terminal = _Terminal()
    with create_pipe_input() as pipe:
        session = PromptSession(input=pipe, output=Vt100_Output(terminal, lambda: Size(24, 80)))
        above = AbovePrompt(lambda: session.app)
        answer: list[str] = []
        thread = _prompting(session, above, answer)
        assert _wait(lambda: session.app.is_running and "you>" in terminal.getvalue())
        pipe.send_text("hel")
        said = threading.Thread(target=above.write, args=("robot: Now: pick up knife.\n",))
        said.start()
        said.join()
        assert _wait(lambda: "Now: pick up knife" in "\n".join(terminal.screen()))
        pipe.send_text("lo\r")
        thread.join(10)
    assert answer == ["hello"]
    assert terminal.screen() == ["robot: Now: pick up knife.", "you> hello"]


def test_a_prompt_starting_during_a_write_waits_for_it_and_draws_below():
    """The race the REPL met: the worker decided "no prompt" and was writing when the prompt
    started; the prompt used to be drawn first and the line written after "you> "."""
    terminal = _Terminal(hold_on="put the objects")
    with create_pipe_input() as pipe:
        session = PromptSession(input=pipe, output=Vt100_Output(terminal, lambda: Size(24, 80)))
        above = AbovePrompt(lambda: session.app)
        line = "robot: Please put the objects involved in the task in place, then say 'it is ready'.\n"
        writer = threading.Thread(target=above.write, args=(line,), daemon=True)
        writer.start()
        assert terminal.holding.wait(10)  # the write is under way, no prompt on the screen
        answer: list[str] = []
        thread = _prompting(session, above, answer)
        assert _wait(lambda: session.app.is_running)
        time.sleep(0.3)  # time enough for the prompt to draw itself, were it not waiting
        assert "you>" not in terminal.getvalue()
        terminal.released.set()
        writer.join(10)
        assert _wait(lambda: "you>" in terminal.getvalue())
        pipe.send_text("it is ready\r")
        thread.join(10)
    assert answer == ["it is ready"]
    screen = terminal.screen()
    assert screen[-1] == "you> it is ready", screen
    assert "".join(screen[:-1]) == line.strip(), screen  # whole, wrapped only at the 80th column
    assert screen[0].startswith("robot: Please"), screen
