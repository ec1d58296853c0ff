"""`teachbot`: the interactive teaching session (typed input, printed and spoken replies)."""

from __future__ import annotations

import logging
import sys
import threading
from pathlib import Path

from teachbot.errors import TeachbotError, describe

log = logging.getLogger("teachbot.repl")


class _Output:
    """Prints every robot line; speaking comes through the speaker when one is available."""

    def __init__(self, console, speaker=None) -> None:
        self.console, self.speaker = console, speaker

    def reply(self, reply) -> None:
        for line in reply.utterances:
            self.console.print(f"[bold green]robot:[/bold green] {line}", highlight=False)
            if self.speaker is not None:
                self.speaker.speak(line)
        for renderable in reply.displays:
            self.console.print(renderable)


def _completer(manager):
    from prompt_toolkit.completion import Completer, Completion

    class StageCompleter(Completer):
        """Completes the utterances most useful in the current stage, then vocabulary words."""

        def get_completions(self, document, complete_event):
            text = document.text_before_cursor.lower()
            for example in manager.stage.examples_for(manager.ctx):
                if example.lower().startswith(text) and example.lower() != text:
                    yield Completion(example, start_position=-len(document.text_before_cursor))
            word = document.get_word_before_cursor().lower()
            if word:
                for w in sorted(manager.grammar.known_words):
                    if w.startswith(word) and w != word:
                        yield Completion(w, start_position=-len(word))

    return StageCompleter()


def _jog_keys(robot, lock, show):
    """Alt+key jogs the arm while following the keyboard, so cues can still be typed; F1 prints every
    key; an Alt key that means nothing is swallowed (it would otherwise type its letter)."""
    from prompt_toolkit.filters import Condition
    from prompt_toolkit.key_binding import KeyBindings
    from prompt_toolkit.keys import Keys

    from teachbot.commands.terminal_view import key_map
    from teachbot.hardware.sources import KEY_BINDINGS

    bindings = KeyBindings()
    jogging = Condition(lambda: robot.jogging)
    for key in KEY_BINDINGS:
        def press(event, key=key):
            if lock.acquire(timeout=0.2):  # the robot is busy (exploring): the key press is dropped
                try:
                    robot.jog(key)
                finally:
                    lock.release()

        bindings.add("escape", key, filter=jogging)(press)

    @bindings.add("escape", Keys.Any)
    def ignore(event):
        """Alt with a key nobody bound (or a jog key when not following): nothing happens."""

    @bindings.add("f1")
    def keys(event):
        show("\n".join(filter(None, (key_map(KEY_BINDINGS), robot.gamepad_note))))

    return bindings


class _Toolbar:
    """The lines under the prompt: the stage, a progress line while the robot works, and the
    teleoperation readout while following the keyboard. What needs the session's lock is read only
    when the lock is free within a moment; otherwise the last lines are shown again."""

    def __init__(self, manager, lock, turns) -> None:
        self.manager, self.lock, self.turns = manager, lock, turns
        self._status = {"stage": "", "focus": "", "node": ""}
        self._jog: list[str] = []
        self._last = ""
        self._failed = False

    def __call__(self) -> str:
        """Drawn by prompt-toolkit every half second: a failure here is logged, never raised into the prompt."""
        try:
            self._last = self._lines()
            self._failed = False
        except Exception:
            if not self._failed:  # once per run of failures, not twice a second
                log.exception("the toolbar could not be drawn")
            self._failed = True
        return self._last

    def _lines(self) -> str:
        import shutil
        import time

        from teachbot.commands import terminal_view as view

        width = max(20, shutil.get_terminal_size((80, 24)).columns - 1)
        robot = self.manager.robot
        jogging = robot is not None and robot.jogging
        if self.lock.acquire(timeout=0.05):
            try:
                self._status = self.manager.status()
                if jogging:
                    jog = robot.jog_source
                    arm = robot.sim.arm
                    self._jog = view.jog_lines(arm.pose(), arm.gripper.name.lower(), jog.fine, jog.step,
                                               jog.angle_step, width)
            finally:
                self.lock.release()
        lines = []
        exploration = run = None
        checking = False
        if robot is not None and robot.started:
            exploration, run, checking = robot.exploration_progress(), robot.run_progress(), robot.checking_path()
        progress = view.progress_line(self.turns.busy, time.monotonic(), self.manager.current, exploration, run,
                                      width, checking=checking)
        if progress:
            lines.append(progress)
        if jogging and self._jog:
            lines.extend(self._jog)
        else:
            lines.append(view.stage_line(self._status, width))
        return "\n".join(lines)


def _start_listening(manager, speaker, output, lock, console) -> None:
    """--voice: the microphone runs beside the keyboard; each caught utterance is one turn."""

    def current():
        return manager.grammar, manager.current, manager.speech_names(), manager.expecting()

    def loop():
        try:
            for intent, hearing in manager.voice.listen_heard(current, speaker=speaker):
                with lock:
                    reply = manager.handle_heard(intent, hearing)
                output.reply(reply)
        except Exception as exc:  # no microphone, no PortAudio: say so once, typing goes on
            log.exception("listening stopped")
            console.print(f"[yellow]Listening stopped: {describe(exc)}[/yellow]")

    threading.Thread(target=loop, name="teachbot-microphone", daemon=True).start()


def _start_polling(manager, output, lock, recorder, console) -> threading.Event:
    """What the robot says by itself (naming subtasks as it practises, the end of a run) is printed and spoken
    as it happens; a recorded transcript keeps it as comments, since its timing cannot be replayed exactly."""
    stop = threading.Event()

    def loop():
        failures = 0
        while not stop.wait(0.1):
            try:
                with lock:
                    if stop.is_set():  # the session closed while this waited for the lock
                        return
                    reply = manager.poll()
                if reply.utterances or reply.displays:
                    output.reply(reply)
                    if recorder:
                        recorder.comment(reply.utterances)
                failures = 0
            except Exception as exc:  # never a silent death: stop the robot, say so, keep listening
                failures += 1
                log.exception("the robot's events could not be handled")
                if failures == 1:
                    _stop_robot(manager, lock)
                    console.print(f"[yellow]I stopped the robot: {describe(exc)}[/yellow]")
                if failures >= 50:
                    console.print("[yellow]I cannot report what the robot does any more; please leave "
                                  "(Ctrl-D) and start teachbot again. Everything you confirmed is saved.[/yellow]")
                    return

    threading.Thread(target=loop, name="teachbot-robot-events", daemon=True).start()
    return stop


def _stop_robot(manager, lock) -> None:
    try:
        with lock:
            if manager.robot is not None:
                manager.robot.stop()
    except Exception:
        log.exception("the robot could not be stopped")


def _open_for_teaching(args, console):
    """The knowledge base for this session, one teacher at a time; a read-only one is offered as a copy
    that is not saved (or the session ends)."""
    from teachbot.app import open_knowledge_base
    from teachbot.knowledge.base import KnowledgeBaseReadOnly

    try:
        return open_knowledge_base(args.db, mode="exclusive")
    except KnowledgeBaseReadOnly as exc:
        console.print(f"[yellow]{str(exc)[:1].upper() + str(exc)[1:]}[/yellow]")
        console.print("I can teach on a copy of it, but nothing you teach in this session will be saved.")
        answer = _ask("Go on without saving? (yes/no) ")
        if answer not in ("y", "yes"):
            console.print("Then I stop here; nothing was changed. Use --db to choose another file.")
            return None
        return open_knowledge_base(args.db, mode="scratch")


def _ask(question: str) -> str:
    try:
        return input(question).strip().lower()
    except EOFError:
        return ""


def run(args) -> int:
    from rich.console import Console

    from teachbot import diagnostics
    from teachbot.app import build_manager, default_db_path
    from teachbot.dialogue.transcript import TranscriptRecorder

    from teachbot.hardware.audio import make_speaker
    from teachbot.robot_side import RobotSide

    if args.gui:  # the window's C threads print at any time; keep that out of the conversation
        from teachbot.hardware.quiet import divert_c_output

        divert_c_output()
    console = Console()
    log_file = diagnostics.configure(debug=args.debug, log_file=diagnostics.default_log_file())
    kb = _open_for_teaching(args, console)
    if kb is None:
        return 1
    try:
        robot = RobotSide(args.scene, gui=args.gui)
    except BaseException:
        kb.close()
        raise
    robot.enable_jogging()
    from teachbot.hardware.gamepad import open_gamepad

    pad, robot.gamepad_note = open_gamepad()  # absent: said in the key map (F1), not at every start
    if pad is not None:
        robot.enable_gamepad(pad)
        console.print(f"[dim]{robot.gamepad_note}[/dim]")
    if args.udp is not None:
        try:
            host, port = robot.enable_udp(args.udp)
        except BaseException:
            kb.close()
            raise
        console.print(f"[dim]Following hand poses from UDP {host}:{port} when you say 'follow me'.[/dim]")
    manager = build_manager(kb, {"confirm": args.confirm, "scheme": args.scheme}, robot=robot,
                            vosk_model=args.vosk_model, voice_profile=args.voice_profile)
    speaker, note = make_speaker(text_only=args.text_only)
    if note and not args.text_only:
        console.print(f"[dim]{note}[/dim]")
    output = _Output(console, speaker)
    recorder = None
    record_file = None
    if args.record:
        try:
            record_file = open(args.record, "w", encoding="utf-8")
        except OSError as exc:
            raise TeachbotError(f"cannot write the transcript {args.record}: {exc.strerror}.") from None
        recorder = TranscriptRecorder(record_file)
        recorder.directive("scene", args.scene)
        if args.confirm != "adaptive":
            recorder.directive("option", f"confirm={args.confirm}")
        if args.scheme != "II":
            recorder.directive("option", f"scheme={args.scheme}")
    from teachbot.knowledge.postgres import safe_url

    where = safe_url(str(args.db)) if args.db else default_db_path()  # a server's password is not shown
    if not kb.saves:
        where = f"a copy of {where}, not saved"
    console.print(f"[dim]teachbot — knowledge base {where}. "
                  "Type what you would say to the robot, e.g. 'hi robot'.[/dim]")
    if log_file is not None:
        log.info("session started on %s", where)
    interactive = sys.stdin.isatty() and sys.stdout.isatty()
    lock = threading.Lock()  # one turn at a time, typed or spoken, and one simulation step
    if interactive:  # the workcell starts now, not while the prompt is drawn (its C code's output is silenced)
        try:
            with console.status("Starting the simulated workcell…"):
                robot.sim
        except Exception as exc:  # said once; the workcell is tried again when a turn needs it
            log.exception("the workcell could not start")
            console.print(f"[yellow]The simulated workcell could not start: {describe(exc)}[/yellow]")
    robot.run_in_real_time(lock, on_failure=lambda line: console.print(f"[yellow]{line}[/yellow]"))
    polling = _start_polling(manager, output, lock, recorder, console)
    if args.voice:
        _start_listening(manager, speaker, output, lock, console)
    try:
        if interactive:
            _interactive(manager, lock, output, recorder, console, kb)
        else:
            while line := sys.stdin.readline():
                text = line.rstrip("\n")
                if text.strip() and _turn(manager, lock, output, recorder, text).quit:
                    break
    finally:
        polling.set()
        with lock:
            manager.close()
        if record_file:
            record_file.close()
    return 0


def _turn(manager, lock, output, recorder, text: str):
    with lock:
        reply = manager.handle_text(text)
    if recorder:
        recorder.teacher(text)
        recorder.robot(reply.utterances)
    output.reply(reply)
    return reply


class _Turns:
    """The teacher's turns, taken one at a time in order by a worker thread, so that the prompt, its
    toolbar and the progress line stay on the screen while the robot explores, learns or practises.
    ``busy`` is the turn being worked on (read by the toolbar without a lock)."""

    def __init__(self, manager, lock, output, recorder, console, on_quit) -> None:
        import queue

        from teachbot.commands.terminal_view import Busy

        self._busy_type = Busy
        self.manager, self.lock, self.output, self.recorder, self.console = manager, lock, output, recorder, console
        self.on_quit = on_quit
        self.busy = None
        self.quit = False
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._pending = 0
        self._idle = threading.Condition()
        self._thread = threading.Thread(target=self._loop, name="teachbot-turns", daemon=True)
        self._thread.start()

    def submit(self, text: str) -> None:
        with self._idle:
            self._pending += 1
        self._queue.put(text)

    def wait_idle(self, timeout: float | None = None) -> bool:
        """True when every submitted turn has been answered (within ``timeout`` seconds)."""
        with self._idle:
            return self._idle.wait_for(lambda: self._pending == 0, timeout)

    def close(self) -> None:
        self._queue.put(None)

    def _loop(self) -> None:
        import time

        while True:
            text = self._queue.get()
            if text is None:
                return
            self.busy = self._busy_type(text, time.monotonic())
            try:
                if not self.quit and _turn(self.manager, self.lock, self.output, self.recorder, text).quit:
                    self.quit = True
                    self.on_quit()
            except Exception as exc:  # never a silent death: say so, and take the next turn
                log.exception("a turn could not be answered")
                self.console.print(f"[yellow]Something went wrong: {describe(exc)}[/yellow]")
            finally:
                self.busy = None
                with self._idle:
                    self._pending -= 1
                    self._idle.notify_all()


def _interactive(manager, lock, output, recorder, console, kb) -> None:
    """The prompt: typed turns go to a worker; what the robot says at any time is printed above the
    prompt with its colours (the console writes through :class:`AbovePrompt`, raw, so Rich's escape
    sequences pass; ``patch_stdout`` keeps anything else printed from landing inside the prompt)."""
    from prompt_toolkit import PromptSession
    from prompt_toolkit.history import FileHistory
    from prompt_toolkit.patch_stdout import patch_stdout

    from teachbot.app import default_db_path
    from teachbot.commands.above_prompt import AbovePrompt

    def leave() -> None:  # a turn ended the session ("goodbye") while the prompt waits for typing
        app = session.app
        if app.is_running and app.loop is not None:
            app.loop.call_soon_threadsafe(lambda: app.exit(result="") if not app.future.done() else None)

    turns = _Turns(manager, lock, output, recorder, console, leave)
    history = Path(default_db_path()).parent / "history.txt"
    history.parent.mkdir(parents=True, exist_ok=True)
    session = PromptSession(history=FileHistory(str(history)), completer=_completer(manager),
                            bottom_toolbar=_Toolbar(manager, lock, turns), complete_while_typing=False,
                            key_bindings=_jog_keys(manager.robot, lock, lambda text: console.print(text,
                                                                                                   highlight=False)),
                            refresh_interval=0.5)
    above = AbovePrompt(lambda: session.app)
    console.file = above  # the robot may speak while the teacher types
    try:
        with patch_stdout(raw=True):
            while not turns.quit:
                try:
                    text = session.prompt("you> ", pre_run=above.prompt_starts)
                except EOFError:  # Ctrl-D: leave, saying what is kept and how to go on
                    if turns.busy is not None:
                        console.print("[dim]Waiting for the robot to finish what it is doing…[/dim]")
                    turns.wait_idle()
                    console.print("Bye. " + ("Everything you confirmed is saved; to go on, start teachbot again "
                                             "and say 'I would like to teach you a task'." if kb.saves else
                                             "As agreed, nothing of this session was saved."))
                    return
                except KeyboardInterrupt:
                    text = "stop"  # Ctrl-C stops the robot, it does not kill the teaching
                if turns.quit:
                    return
                if not text.strip():
                    continue
                busy = turns.busy
                if busy is not None:
                    console.print(f"[dim]I am still working on '{busy.text}'; I will answer '{text}' next.[/dim]",
                                  highlight=False)
                turns.submit(text)
                turns.wait_idle(timeout=0.3)  # a quick answer is printed before the next prompt
    finally:
        turns.wait_idle(timeout=5.0)
        turns.close()
        console.file = None  # sys.stdout again, for what is said after the session
