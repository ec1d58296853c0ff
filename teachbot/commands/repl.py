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


def _jog_keys(robot, lock):
    """Alt+key jogs the arm while following the keyboard, so cues can still be typed."""
    from prompt_toolkit.filters import Condition
    from prompt_toolkit.key_binding import KeyBindings

    from teachbot.hardware.sources import KEY_BINDINGS

    bindings = KeyBindings()
    jogging = Condition(lambda: robot.jogging)
    for key in KEY_BINDINGS:
        def press(event, key=key):
            with lock:
                robot.jog(key)

        bindings.add("escape", key, filter=jogging)(press)
    return bindings


def _jog_help() -> str:
    from teachbot.hardware.sources import KEY_BINDINGS

    return "jog with Alt+: " + ", ".join(f"{k} {what}" for k, (what, _, _) in KEY_BINDINGS.items())


def _toolbar(manager):
    status = manager.status()
    robot = manager.robot
    if robot is not None and robot.jogging:
        pose = robot.sim.arm.pose()
        return (f"following the keyboard | gripper at x {pose[0]:.3f} y {pose[1]:.3f} z {pose[2]:.3f} m | "
                + _jog_help())
    parts = [f"stage: {status['stage']}"]
    if status["focus"]:
        parts.append(f"focus: {status['focus']}")
    if status["node"]:
        parts.append(status["node"])
    return "  |  ".join(parts) + "  |  'what can I say' for help, Ctrl-D to leave"


def _start_listening(manager, speaker, output, lock, console) -> None:
    """--voice: the microphone runs beside the keyboard; each caught utterance is one turn."""

    def current():
        return manager.grammar, manager.current, manager.speech_names()

    def loop():
        try:
            for intent in manager.voice.listen(current, speaker=speaker):
                with lock:
                    reply = manager.handle_heard(intent)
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
    if args.udp is not None:
        try:
            host, port = robot.enable_udp(args.udp)
        except BaseException:
            kb.close()
            raise
        console.print(f"[dim]Following hand poses from UDP {host}:{port} when you say 'follow me'.[/dim]")
    manager = build_manager(kb, {"confirm": args.confirm, "scheme": args.scheme}, robot=robot,
                            vosk_model=args.vosk_model)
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
    where = args.db or default_db_path()
    if not kb.saves:
        where = f"a copy of {where}, not saved"
    console.print(f"[dim]teachbot — knowledge base {where}. "
                  "Type what you would say to the robot, e.g. 'hi robot'.[/dim]")
    if log_file is not None:
        log.info("session started on %s", where)
    interactive = sys.stdin.isatty() and sys.stdout.isatty()
    lock = threading.Lock()  # one turn at a time, typed or spoken, and one simulation step
    robot.run_in_real_time(lock, on_failure=lambda line: console.print(f"[yellow]{line}[/yellow]"))
    polling = _start_polling(manager, output, lock, recorder, console)
    if args.voice:
        _start_listening(manager, speaker, output, lock, console)
    if interactive:
        from prompt_toolkit import PromptSession
        from prompt_toolkit.history import FileHistory

        history = Path(default_db_path()).parent / "history.txt"
        history.parent.mkdir(parents=True, exist_ok=True)
        prompt = PromptSession(history=FileHistory(str(history)), completer=_completer(manager),
                               bottom_toolbar=lambda: _toolbar(manager), complete_while_typing=False,
                               key_bindings=_jog_keys(robot, lock), refresh_interval=0.5)
    try:
        while True:
            try:
                if interactive:
                    from prompt_toolkit.patch_stdout import patch_stdout

                    with patch_stdout():  # the robot may speak while the teacher types
                        text = prompt.prompt("you> ")
                else:
                    line = sys.stdin.readline()
                    if not line:
                        break
                    text = line.rstrip("\n")
            except EOFError:  # Ctrl-D: leave, saying what is kept and how to go on
                console.print("Bye. " + ("Everything you confirmed is saved; to go on, start teachbot again and say "
                                         "'I would like to teach you a task'." if kb.saves else
                                         "As agreed, nothing of this session was saved."))
                break
            except KeyboardInterrupt:
                text = "stop"  # Ctrl-C stops the robot, it does not kill the teaching
            if not text.strip():
                continue
            with lock:
                reply = manager.handle_text(text)
            if recorder:
                recorder.teacher(text)
                recorder.robot(reply.utterances)
            output.reply(reply)
            if reply.quit:
                break
    finally:
        polling.set()
        with lock:
            manager.close()
        if record_file:
            record_file.close()
    return 0
