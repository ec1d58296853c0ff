"""Transcripts (brief, "Transcript"): replay them as tests, record live sessions as them."""

from __future__ import annotations

import re
import shutil
import tempfile
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, TextIO

from teachbot.dialogue.expectations import parse_expectation
from teachbot.errors import TeachbotError, describe
from teachbot.stages.base import Options

_LINE = re.compile(r"^(?P<kind>T|R|R~|R!)(?:@(?P<time>[0-9]+(?:\.[0-9]*)?))?(?P<sep>:|\s)\s?(?P<text>.*)$")


@dataclass(frozen=True)
class Item:
    line: int
    kind: str  # T, R, R~, R!, or a directive such as @scene
    text: str
    time: float | None = None


class TranscriptError(TeachbotError):
    def __init__(self, message: str, line: int = 0) -> None:
        super().__init__(message)
        self.line = line  # the line that cannot be read (0: the file as a whole)


MAX_LINE_CHARS = 10_000  # far beyond any utterance (the grammar reads 40 words) or directive


def parse_transcript(path: Path) -> list[Item]:
    items: list[Item] = []
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise TranscriptError(f"{path} is not a UTF-8 text file.") from None
    for number, raw in enumerate(lines, start=1):
        if len(raw) > MAX_LINE_CHARS:
            raise TranscriptError(f"{path}:{number}: a line may have at most {MAX_LINE_CHARS} characters; "
                                  f"this one has {len(raw)}", number)
        line = raw.rstrip()
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if stripped.startswith("@"):
            name, _, arg = stripped.partition(" ")
            items.append(Item(number, name, arg.strip()))
            continue
        m = _LINE.match(stripped)
        if m is None or (m.group("kind") == "T" and m.group("sep") != ":") or \
                (m.group("kind") == "R" and m.group("sep") != ":"):
            raise TranscriptError(f"{path}:{number}: cannot read this line: {stripped!r}", number)
        if m.group("time") is not None and m.group("kind") != "T":
            raise TranscriptError(f"{path}:{number}: only teacher lines can carry a time", number)
        items.append(Item(number, m.group("kind"), m.group("text").strip(),
                          float(m.group("time")) if m.group("time") else None))
    return items


def play_teacher_side(manager, path: Path) -> list[str]:
    """The teacher's turns of a transcript (T, T@, @teleop, @wait) on ``manager``, checking nothing.

    For benchmarks and tests that need a session taught up to some point; returns what the robot said."""
    path = Path(path)
    said: list[str] = []
    for item in parse_transcript(path):
        if item.kind == "T":
            if item.time is not None:
                manager.advance_teleop_to(item.time)
            said.extend(manager.handle_text(item.text).utterances)
        elif item.kind == "@teleop":
            said.extend(manager.teleop(path.parent / item.text))
        elif item.kind == "@wait":
            said.extend(manager.wait(item.text))
    return said


def fold(text: str) -> str:
    """Case, spacing and final punctuation folded, as R: lines are compared."""
    return re.sub(r"\s+", " ", text).strip().rstrip(".!?").strip().lower()


@dataclass
class Outcome:
    name: str
    passed: bool
    line: int | None = None
    expected: str = ""
    got: list[str] = field(default_factory=list)

    def summary(self) -> str:
        if self.passed:
            return f"PASS {self.name}"
        said = " | ".join(self.got) if self.got else "(nothing)"
        return f"FAIL {self.name}:{self.line} expected {self.expected} got {said}"


class _Mismatch(Exception):
    def __init__(self, item: Item, expected: str, got: list[str]) -> None:
        self.item, self.expected, self.got = item, expected, got


ManagerFactory = Callable[[Path, dict[str, str]], object]  # (db path, options) -> DialogueManager-like


MAX_WAIT_S = 3600.0  # the longest simulated wait (``@wait``, ``T@``) a transcript may ask for
WAIT_UNTIL = ("teleop", "idle", "task")


def wait_argument(text: str) -> str:
    """``@wait``'s argument checked: ``teleop``, ``idle``, ``task`` or a number of seconds from 0 to
    :data:`MAX_WAIT_S`; ValueError otherwise."""
    text = text.strip()
    if text in WAIT_UNTIL:
        return text
    try:
        seconds = float(text)
    except ValueError:
        raise ValueError(f"@wait takes teleop, idle, task or a number of seconds, not {text!r}") from None
    if not 0.0 <= seconds <= MAX_WAIT_S:  # also refuses nan and inf
        raise ValueError(f"@wait takes from 0 to {MAX_WAIT_S:g} seconds, not {text}")
    return text


class Replayer:
    """Replays one transcript file against a fresh dialogue (headless, as fast as it can)."""

    def __init__(self, make_manager: ManagerFactory, make_db: Callable[[Path], None],
                 observer: Callable[[str, object], None] | None = None,
                 check_scene: Callable[[str], None] | None = None) -> None:
        self.make_manager = make_manager
        self.make_db = make_db  # creates a fresh seeded knowledge base at the given path
        #: sees "T" lines, replies, and ("said", lines) the robot says by itself during an @wait, for narration
        self.observer = observer or (lambda kind, payload: None)
        #: raises (with a sentence) for a scene that cannot be laid out, before the replay relies on it
        self.check_scene = check_scene or (lambda scene: None)

    def run(self, path: Path) -> Outcome:
        path = Path(path)
        name = path.stem
        try:
            items = parse_transcript(path)
        except (OSError, TranscriptError) as exc:
            return Outcome(name, False, getattr(exc, "line", 0), "a readable transcript", [describe(exc)])
        self._current = None
        with tempfile.TemporaryDirectory(prefix="teachbot-replay-") as tmp:
            try:
                self._replay(items, path, Path(tmp))
            except _Mismatch as m:
                return Outcome(name, False, m.item.line, m.expected, m.got)
            except Exception as exc:  # a replay always ends in a PASS or FAIL line
                line = self._current.line if self._current is not None else 0
                return Outcome(name, False, line, "the replay to go on", [describe(exc)])
        return Outcome(name, True)

    _current: Item | None = None  # the item being replayed, for a failure's line number

    def _replay(self, items: list[Item], path: Path, tmp: Path) -> None:
        db_path = tmp / "knowledge.sqlite"
        options: dict[str, str] = {}
        manager = None
        said: list[str] = []  # robot utterances since the latest T
        cursor = 0  # index in `said` that the last R line matched
        forbidden: list[Item] = []

        def ensure_manager():
            nonlocal manager
            if manager is None:
                if not db_path.exists():
                    self.make_db(db_path)
                manager = self.make_manager(db_path, dict(options))
            return manager

        def check_forbidden():
            for item in forbidden:
                rx = _regex(item)
                hit = next((u for u in said if rx.search(u)), None)
                if hit is not None:
                    raise _Mismatch(item, f"nothing matching /{item.text}/", [hit])
            forbidden.clear()

        try:
            for item in items:
                self._current = item
                if item.kind == "T":
                    check_forbidden()
                    if item.time is not None and not 0.0 <= item.time <= MAX_WAIT_S:
                        raise _Mismatch(item, f"a time from 0 to {MAX_WAIT_S:g} seconds", [f"{item.time:g}"])
                    if item.time is not None:
                        ensure_manager().advance_teleop_to(item.time)
                    self.observer("T", item.text)
                    reply = ensure_manager().handle_text(item.text)
                    self.observer("reply", reply)
                    said, cursor = list(reply.utterances), 0
                elif item.kind in ("R", "R~"):
                    match = None
                    if item.kind == "R":
                        want = fold(item.text)
                        match = next((i for i in range(cursor, len(said)) if fold(said[i]) == want), None)
                    else:
                        rx = _regex(item)
                        match = next((i for i in range(cursor, len(said)) if rx.search(said[i])), None)
                    if match is None:
                        shown = item.text if item.kind == "R" else f"/{item.text}/"
                        raise _Mismatch(item, repr(shown) if item.kind == "R" else shown, said[cursor:])
                    cursor = match
                elif item.kind == "R!":
                    forbidden.append(item)
                elif item.kind == "@db":
                    if manager is not None:
                        raise _Mismatch(item, "@db before the first teacher line", [])
                    if item.text and item.text != "fresh":
                        source = (path.parent / item.text).resolve()
                        if not source.is_file():
                            raise _Mismatch(item, f"a knowledge base file at {item.text}", ["no such file"])
                        shutil.copy(source, db_path)
                elif item.kind == "@option":
                    key, sep, value = item.text.partition("=")
                    if not sep:
                        raise _Mismatch(item, "@option key=value", [item.text])
                    try:
                        _check_option(key.strip(), value.strip())
                    except ValueError as exc:
                        raise _Mismatch(item, "a valid option", [str(exc)]) from None
                    options[key.strip()] = value.strip()
                    if manager is not None:
                        try:
                            manager.set_option(key.strip(), value.strip())
                        except ValueError as exc:
                            raise _Mismatch(item, "a valid option", [str(exc)]) from None
                elif item.kind == "@restart":
                    check_forbidden()
                    if manager is not None:
                        manager.close()
                    manager = None  # as if killed: all in-memory state is gone, the knowledge base stays
                    said, cursor = [], 0
                elif item.kind == "@scene":
                    scene = item.text
                    if scene and (path.parent / scene).is_file():
                        scene = str(path.parent / scene)  # paths are relative to the transcript's folder
                    try:
                        self.check_scene(scene)
                    except Exception as exc:
                        raise _Mismatch(item, "a scene that can be laid out", [describe(exc)]) from None
                    options["scene"] = scene
                    if manager is not None:
                        try:
                            manager.set_option("scene", scene)
                        except Exception as exc:
                            raise _Mismatch(item, "a scene that can be laid out", [describe(exc)]) from None
                elif item.kind == "@wait":
                    try:
                        what = wait_argument(item.text)
                    except ValueError as exc:
                        raise _Mismatch(item, "a valid @wait", [str(exc)]) from None
                    waited = getattr(ensure_manager(), "wait", None)
                    if waited is not None:
                        lines = waited(what)
                        said.extend(lines)
                        if lines:
                            self.observer("said", lines)  # what the robot said by itself meanwhile
                elif item.kind == "@audio":
                    check_forbidden()
                    try:
                        said, cursor = list(ensure_manager().audio(path.parent / item.text)), 0
                    except Exception as exc:
                        raise _Mismatch(item, "a recognizable WAV clip", [describe(exc)]) from None
                    self.observer("T", f"(clip {item.text})")
                elif item.kind == "@expect":
                    try:
                        expectation = parse_expectation(item.text)
                    except TeachbotError as exc:
                        raise _Mismatch(item, "a valid @expect", [str(exc)]) from None
                    passed, measured = ensure_manager().expect(expectation)
                    if not passed:
                        raise _Mismatch(item, f"@expect {item.text}", [measured])
                elif item.kind == "@teleop":
                    if not (path.parent / item.text).is_file():
                        raise _Mismatch(item, f"a hand-pose file at {item.text}", ["no such file"])
                    feed = getattr(ensure_manager(), item.kind[1:], None)
                    if feed is None:
                        raise _Mismatch(item, f"{item.kind} support", ["not available yet in this build"])
                    try:
                        said.extend(feed(path.parent / item.text))
                    except Exception as exc:
                        raise _Mismatch(item, f"a usable {item.kind} file", [describe(exc)]) from None
                else:
                    raise _Mismatch(item, "a known directive (@scene @teleop @wait @audio @db @restart @option "
                                          "@expect)",
                                    [item.kind])
            check_forbidden()
        finally:  # the simulator and the knowledge base are let go, however the replay ends
            if manager is not None:
                manager.close()


def _check_option(key: str, value: str) -> None:
    Options().set(key, value)  # a scratch copy: only the check matters here


def _regex(item: Item) -> re.Pattern:
    try:
        return re.compile(item.text)
    except re.error as exc:
        raise _Mismatch(item, "a valid regular expression", [str(exc)]) from None


def one_line(text: str) -> str:
    """``text`` with line and paragraph separators and control characters turned into spaces, so a
    recorded line stays one line when it is read back (``str.splitlines`` splits on several of them)."""
    return "".join(" " if unicodedata.category(c)[0] in "CZ" and c != " " else c for c in str(text))


class TranscriptRecorder:
    """Writes a live session in transcript form, so it can be replayed as a test."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.stream.write("# recorded by teachbot --record\n")

    def directive(self, name: str, arg: str = "") -> None:
        self.stream.write(f"@{name} {one_line(arg)}".rstrip() + "\n")

    def teacher(self, text: str, at: float | None = None) -> None:
        stamp = f"@{at:g}" if at is not None else ""
        self.stream.write(f"T{stamp}: {one_line(text)}\n")

    def comment(self, utterances: list[str]) -> None:
        """Robot lines said by itself between turns: kept for the reader, not checked on replay."""
        for u in utterances:
            self.stream.write(f"# robot: {one_line(u)}\n")
        self.stream.flush()

    def robot(self, utterances: list[str]) -> None:
        for u in utterances:
            self.stream.write(f"R: {one_line(u)}\n")
        self.stream.flush()
