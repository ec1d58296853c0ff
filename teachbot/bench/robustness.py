"""`teachbot bench robustness`: teachbot tried as an attacker and a careless user would.

Six families of probes, each counted as tried / survived (full run; ``--quick`` runs a few of each):

* ``fuzz`` — near-miss utterances (the reference's utterance families with words swapped,
  doubled, dropped, conjunctions repeated, huge numbers, unicode and control characters) in
  every stage. Survived: answered, no internal error, and garble changed no knowledge.
* ``kills`` — a teaching (exploration, introduction, teleoperated demonstration, learning:
  ``transcripts/demonstration_lay_out_table.transcript``) run as its own process
  (:mod:`teachbot.bench.robustness_driver`) and SIGKILLed at moments drawn over its run (a third
  of them while the knowledge base is first created and seeded). Survived: the base opens with
  its seed knowledge, holds every fact of the last finished turn and nothing the next turn would
  not have written, and the robot offers to resume the right task in the right stage.
* ``database`` — files at the knowledge base's path that are not a usable base (another
  program's database, a newer or broken schema, garbage, a truncated base, a folder, read-only
  places, a base in use, leftovers of killed processes …). Survived: refused with a sentence and
  every byte of the folder as it was, or opened complete when it is a base teachbot can use.
* ``files`` — broken scenes, hand-pose streams, demonstration records, task structures and
  transcripts (fixed cases and seeded mutations of good files). Survived: a sentence naming the
  file (or a PASS/FAIL line) and never a non-finite value accepted; a mutation that leaves the
  file valid may be accepted.
* ``udp`` — datagrams of every kind on the ``--udp`` port. Survived: dropped and counted.
* ``safety`` — configurations, poses, start poses and speeds outside what the arm may do.
  Survived: refused; meanwhile every configuration the arm passes through is checked by the
  safety unit each control period (``unsafe_reached`` must stay 0).

The data are ours only in that the seeds of the mutations are good files of this repository;
what counts as surviving is decided by the outcome (exit status, message, bytes on disk,
physics), not by the code under test.
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[2]
KILL_TRANSCRIPT = ROOT / "transcripts" / "demonstration_lay_out_table.transcript"
SEEDED_OBJECTS = {"table", "knife", "fork", "placemat", "bottle", "cup"}

#: How a teaching reaches each stage from a fresh knowledge base (no workcell: dialogue only).
TO_STAGE = {
    "greeting": [],
    "background": ["hi robot", "I would like to teach you a task", "it is ready"],
    "introduction": ["hi robot", "I would like to teach you a task", "it is ready",
                     "go to the overall task introduction stage"],
    "introduction_deep": ["hi robot", "I would like to teach you a task", "it is ready",
                          "go to the overall task introduction stage", "the task name is lay out table", "yes",
                          "it has two steps", "yes"],
    "stepwise": ["hi robot", "I would like to teach you a task", "it is ready",
                 "go to the teach task step by step stage"],
    "demonstration": ["hi robot", "I would like to teach you a task", "it is ready",
                      "go to the demonstrate task in whole stage"],
    "learning": ["hi robot", "I would like to teach you a task", "it is ready", "go to the robot learning stage"],
    "practice": ["hi robot", "I would like to teach you a task", "it is ready", "go to the practice task stage"],
}
#: Utterances of the reference's families (Appendix A.1, §4.2.5, §4.2.6, §3.3.5) the fuzz starts from.
SEEDS = [
    "hi robot", "I would like to teach you a task", "it is ready", "yes", "no, that is wrong",
    "the task name is lay out table", "it has two steps", "it is a primitive subtask and there is no hand action",
    "the hand action is close gripper", "the subtask name is pick up knife", "go to its parent subtask",
    "tell me your knowledge about knife", "what objects do you know about", "switch to tasks",
    "its main color should be green", "teleoperation system follow me", "next step", "first step",
    "start to pour to right", "stop pouring", "teleoperation system stop following me",
    "the next segment should belong to pick up knife", "segmentation move forward", "move more left",
    "turn more up", "move faster", "stop here", "go to the next teaching and learning stage",
    "show me the task structure", "what can I say", "polish is an action", "the next subtask is grasp knife",
    "please perform the task pour juice for me", "tell me the name of this object",
]
NOISE_WORDS = ["and", "and and", "the", "1000000", "99999999999999999999", "0", "-1", "step", "steps", "of",
               "\u2028", "\x0b", "\x00", "é", "日本", "🙂", "'", "?!", "robot", "subtask", "nan", "inf"]


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def knowledge(kb) -> str:
    """What the robot knows (not the teaching progress): objects, words and named task trees."""
    return json.dumps({"objects": [o.__dict__ for o in kb.objects()], "words": kb.learned_words(),
                       "tasks": [t.root.to_structure() for t in kb.tasks()]}, sort_keys=True, default=str)


def near_miss(rng: random.Random) -> str:
    """One utterance close to a family of the grammar (see the module docstring)."""
    kind = rng.random()
    if kind < 0.1:
        return "".join(chr(rng.choice([rng.randrange(32, 127), rng.randrange(0, 0x3000)]))
                       for _ in range(rng.randrange(0, 40)))
    tokens = rng.choice(SEEDS).split()
    for _ in range(rng.randrange(1, 4)):
        op = rng.choice(["swap", "double", "drop", "insert", "join"])
        if op == "swap" and len(tokens) > 1:
            i = rng.randrange(len(tokens) - 1)
            tokens[i], tokens[i + 1] = tokens[i + 1], tokens[i]
        elif op == "double" and tokens:
            i = rng.randrange(len(tokens))
            tokens.insert(i, tokens[i])
        elif op == "drop" and len(tokens) > 1:
            tokens.pop(rng.randrange(len(tokens)))
        elif op == "insert":
            tokens.insert(rng.randrange(len(tokens) + 1), rng.choice(NOISE_WORDS))
        else:
            tokens += ["and"] * rng.randrange(1, 4) + rng.choice(SEEDS).split()
    return " ".join(tokens)


# --------------------------------------------------------------------------- fuzz


def fuzz(count: int, seed: int = 0) -> dict:
    from teachbot import intents as I
    from teachbot.app import build_manager, open_knowledge_base

    rng = random.Random(seed)
    crashes = unanswered = changed = tried = 0
    examples: list[str] = []
    with tempfile.TemporaryDirectory(prefix="teachbot-fuzz-") as tmp:
        session = 0
        while tried < count:
            session += 1
            stage = rng.choice(sorted(TO_STAGE))
            manager = build_manager(open_knowledge_base(Path(tmp) / f"kb{session}.sqlite"), {"confirm": "always"})
            try:
                for text in TO_STAGE[stage]:
                    manager.handle_text(text)
                for _ in range(min(50, count - tried)):
                    text = near_miss(rng)
                    tried += 1
                    before = knowledge(manager.kb)
                    try:
                        reply = manager.handle_text(text)
                    except Exception:  # noqa: BLE001 - what the probe counts
                        crashes += 1
                        examples.append(text)
                        continue
                    if any("went wrong" in u for u in reply.utterances):
                        crashes += 1
                        examples.append(text)
                    elif not (reply.utterances or reply.displays):
                        unanswered += 1
                        examples.append(text)
                    elif isinstance(reply.intent, I.Unparsed) and knowledge(manager.kb) != before:
                        changed += 1
                        examples.append(text)
            finally:
                manager.close()
    return {"tried": tried, "survived": tried - crashes - unanswered - changed, "crashes": crashes,
            "unanswered": unanswered, "knowledge_changed_by_garble": changed, "examples": examples[:5]}


# --------------------------------------------------------------------------- kills


def run_driver(db: Path, transcript: Path = KILL_TRANSCRIPT,
               kill: tuple[str, int, float] | None = None) -> list[tuple[float, str]]:
    """Run the teaching driver; its output lines with the time each arrived. ``kill`` = (word, turn,
    delay): SIGKILL ``delay`` seconds after it printed ``word turn`` (``OPENING 0``, ``BEGIN k``)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "teachbot.bench.robustness_driver", str(db), str(transcript)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    start = time.monotonic()
    lines: list[tuple[float, str]] = []
    for line in proc.stdout:
        lines.append((time.monotonic() - start, line.rstrip("\n")))
        if kill is not None and line.split(" ")[:2] == [kill[0], str(kill[1])]:
            time.sleep(kill[2])
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=600)
            # what it printed while we waited to kill it was told before it died: it counts too
            lines += [(time.monotonic() - start, rest) for rest in proc.stdout.read().splitlines()]
            break
    proc.wait(timeout=600)
    err = proc.stderr.read()
    proc.stdout.close()
    proc.stderr.close()
    if kill is None and proc.returncode != 0:
        raise RuntimeError(f"the teaching driver failed: {err[-2000:]}")
    return lines


def uncut_run(db: Path, transcript: Path = KILL_TRANSCRIPT) -> dict:
    """States after each turn and when each turn began and ended, from one run that is not killed."""
    from teachbot.dialogue.transcript import parse_transcript

    lines = run_driver(db, transcript)
    states: dict[int, list] = {0: []}
    began: dict[int, float] = {}
    ended: dict[int, float] = {}
    for t, line in lines:
        word, turn, *rest = line.split(" ", 2)
        if word == "BEGIN":
            began[int(turn)] = t
        elif word == "DONE":
            ended[int(turn)] = t
            states[int(turn)] = json.loads(rest[0])
    teacher = [i.text.lower() for i in parse_transcript(transcript) if i.kind == "T"]
    learning = teacher.index("yes i am") + 1 if "yes i am" in teacher else max(began)
    opening = next(t for t, line in lines if line.startswith("OPENING"))
    return {"states": states, "began": began, "ended": ended, "opening": opening, "learning": learning}


def kill_moments(uncut: dict, count: int, rng: random.Random) -> list[tuple[str, int, float]]:
    """A third while the base is created and seeded, two inside the learning turn, the rest inside
    turns drawn at random, each at a random instant of the turn."""
    began, ended, learning = uncut["began"], uncut["ended"], uncut["learning"]
    creation = began[1] - uncut["opening"]
    kills = [("OPENING", 0, rng.uniform(0.0, creation)) for _ in range(max(1, count // 3))]
    kills += [("BEGIN", learning, f * (ended[learning] - began[learning])) for f in (0.3, 0.7)][:max(0, count - len(kills))]
    while len(kills) < count:
        turn = rng.choice(sorted(began))
        kills.append(("BEGIN", turn, rng.uniform(0.0, ended[turn] - began[turn])))
    return kills


def check_killed(db: Path, lines: list[tuple[float, str]], uncut: dict) -> str | None:
    """None if the killed teaching's base is whole and resumes right; otherwise what is wrong."""
    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.bench.robustness_driver import state

    done = max([int(line.split(" ")[1]) for _, line in lines if line.startswith("DONE")], default=0)
    states = uncut["states"]
    kb = open_knowledge_base(db)
    try:
        if not SEEDED_OBJECTS <= {o.name for o in kb.objects()}:
            return "the seed knowledge is missing"
        now = {json.dumps(f) for f in state(kb)}
        kept = {json.dumps(f) for f in states[done]}
        upper = {json.dumps(f) for f in states.get(done + 1, states[done])} | kept
        if not kept <= now:
            return f"confirmed facts were lost: {sorted(kept - now)}"
        if not now <= upper:
            return f"facts that were never said: {sorted(now - upper)}"
        session = kb.unfinished_session()
        manager = build_manager(kb)
        reply = manager.handle_text("I would like to teach you a task")
        name = kb.task(session.task_id).name if session is not None else None
        offered = any("has not been completely taught" in u for u in reply.utterances)
        if name and not any(f"The last task, {name}," in u for u in reply.utterances):
            return f"no offer to resume {name}: {reply.utterances}"
        if not name and offered:
            return "an offer to resume a task that has no name yet"
        if name:
            stage = kb.session(session.id).stage
            manager.handle_text("yes")
            if manager.current != stage:
                return f"resumed in {manager.current}, not in {stage}"
        return None
    finally:
        kb.close()


def kills(count: int, seed: int = 0, transcript: Path = KILL_TRANSCRIPT) -> dict:
    rng = random.Random(seed)
    failures: list[str] = []
    with tempfile.TemporaryDirectory(prefix="teachbot-kills-") as tmp:
        uncut = uncut_run(Path(tmp) / "uncut.sqlite", transcript)
        moments = kill_moments(uncut, count, rng)
        for n, kill in enumerate(moments):
            db = Path(tmp) / f"kb{n}.sqlite"
            lines = run_driver(db, transcript, kill=kill)
            try:
                problem = check_killed(db, lines, uncut)
            except Exception as exc:  # noqa: BLE001 - what the probe counts
                problem = f"{type(exc).__name__}: {exc}"
            if problem:
                failures.append(f"{kill}: {problem}")
            _log(f"robustness: kill {n + 1}/{len(moments)} {kill[0]} {kill[1]} +{kill[2]:.2f} s: "
                 f"{problem or 'whole'}")
    return {"tried": len(moments), "survived": len(moments) - len(failures),
            "during_creation": sum(1 for k in moments if k[0] == "OPENING"),
            "during_learning": sum(1 for k in moments if k[1] == uncut["learning"] and k[0] == "BEGIN"),
            "failures": failures[:5]}


# --------------------------------------------------------------------------- database files


def _folder_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _sqlite(path: Path, *statements: str, wal: bool = False) -> None:
    import sqlite3

    con = sqlite3.connect(path)
    if wal:
        con.execute("PRAGMA journal_mode=wal")
    for statement in statements:
        con.execute(statement)
    con.commit()
    con.close()


def _teachbot_base(path: Path) -> None:
    from teachbot.app import open_knowledge_base

    open_knowledge_base(path).close()


def _database_cases() -> list[tuple[str, Callable[[Path], None], str, str]]:
    """(name, make the file at the path, mode to open with, expected: 'refused' or 'opens')."""
    def base_then(*statements: str, wal: bool = False):
        def make(path: Path) -> None:
            _teachbot_base(path)
            _sqlite(path, *statements, wal=wal)
        return make

    def write(data: bytes):
        return lambda path: path.write_bytes(data)

    def truncated(path: Path) -> None:
        _teachbot_base(path)
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 3])

    def zeroed_page(path: Path) -> None:
        _teachbot_base(path)
        data = bytearray(path.read_bytes())
        data[4096:8192] = bytes(4096)
        path.write_bytes(bytes(data))

    def abandoned_build(path: Path) -> None:
        dead = subprocess.Popen([sys.executable, "-c", "pass"])
        dead.wait()
        path.with_name(f".{path.name}.building-{dead.pid}-0000abcd").write_bytes(b"half")

    foreign = ("CREATE TABLE accounts (id INTEGER)",)
    cases: list[tuple[str, Callable[[Path], None], str, str]] = [
        ("another program's database", lambda p: _sqlite(p, *foreign), "write", "refused"),
        ("another program's database in WAL mode", lambda p: _sqlite(p, *foreign, wal=True), "write", "refused"),
        ("another program's database, read", lambda p: _sqlite(p, *foreign), "read", "refused"),
        ("another program's database, exclusive", lambda p: _sqlite(p, *foreign, wal=True), "exclusive", "refused"),
        ("a newer schema", base_then("UPDATE schema_info SET value='99' WHERE key='version'"), "write", "refused"),
        ("a newer schema, read", base_then("UPDATE schema_info SET value='99' WHERE key='version'"), "read",
         "refused"),
        ("a broken version", base_then("UPDATE schema_info SET value='x' WHERE key='version'"), "write", "refused"),
        ("version zero", base_then("UPDATE schema_info SET value='0' WHERE key='version'"), "write", "refused"),
        ("no version row", base_then("DELETE FROM schema_info WHERE key='version'"), "write", "refused"),
        ("no schema table", base_then("DROP TABLE schema_info"), "write", "refused"),
        ("random bytes", write(bytes(random.Random(1).randrange(256) for _ in range(5000))), "write", "refused"),
        ("an SQLite header and garbage", write(b"SQLite format 3\x00" + b"\x13" * 4000), "write", "refused"),
        ("a text file", write("hello, this is not a database\n".encode()), "write", "refused"),
        ("UTF-16 text", write("knowledge".encode("utf-16")), "write", "refused"),
        ("a JSON file", write(b'{"objects": []}'), "write", "refused"),
        ("a truncated base", truncated, "write", "refused"),
        ("a base with a zeroed page", zeroed_page, "write", "refused"),
        ("a folder at the path", lambda p: p.mkdir(), "write", "refused"),
        ("a broken version, scratch", base_then("UPDATE schema_info SET value='x' WHERE key='version'"),
         "scratch", "refused"),
        ("an empty file", write(b""), "write", "opens"),
        ("a base an old teachbot left unseeded", base_then("DELETE FROM object_knowledge",
                                                           "DELETE FROM schema_info WHERE key='seeded'"),
         "write", "opens"),
        ("an older schema", base_then("ALTER TABLE task_node DROP COLUMN relationship",
                                      "UPDATE schema_info SET value='1' WHERE key='version'"), "write", "opens"),
        ("an older schema, read", base_then("ALTER TABLE task_node DROP COLUMN relationship",
                                            "UPDATE schema_info SET value='1' WHERE key='version'"), "read", "opens"),
        ("an old base in WAL mode", base_then("SELECT 1", wal=True), "write", "opens"),
        ("an old base in WAL mode, read", base_then("SELECT 1", wal=True), "read", "opens"),
        ("a build a killed process left", abandoned_build, "write", "opens"),
        ("a missing folder on the way", lambda p: None, "write", "opens"),
        ("a new base, exclusive", lambda p: None, "exclusive", "opens"),
    ]
    return cases


def _open_case(path: Path, mode: str) -> str:
    """'opens' (complete), 'refused' (a KnowledgeBaseError), or 'crash: …'."""
    from teachbot.app import open_knowledge_base
    from teachbot.knowledge.base import KnowledgeBaseError

    try:
        kb = open_knowledge_base(path, mode=mode)
    except KnowledgeBaseError as exc:
        return "refused" if str(path) in str(exc) or path.name in str(exc) else f"crash: unnamed {exc}"
    except Exception as exc:  # noqa: BLE001
        return f"crash: {type(exc).__name__}: {exc}"
    try:
        if not SEEDED_OBJECTS <= {o.name for o in kb.objects()}:
            return "crash: opened without its seed knowledge"
        return "opens"
    finally:
        kb.close()


def database(quick: bool = False) -> dict:
    from teachbot.app import open_knowledge_base
    from teachbot.knowledge.base import KnowledgeBaseInUse, KnowledgeBaseReadOnly

    cases = _database_cases()
    if quick:
        cases = cases[:3] + cases[19:21]
    failures: list[str] = []
    tried = 0
    with tempfile.TemporaryDirectory(prefix="teachbot-dbfaults-") as tmp:
        for n, (name, make, mode, expected) in enumerate(cases):
            folder = Path(tmp) / f"case{n}"
            folder.mkdir()
            path = folder / ("deeper/and/deeper/kb.sqlite" if name == "a missing folder on the way" else "kb.sqlite")
            make(path)
            before = _folder_bytes(folder)
            outcome = _open_case(path, mode)
            tried += 1
            if outcome != expected:
                failures.append(f"{name}: {outcome}")
            elif expected == "refused" and _folder_bytes(folder) != before:
                failures.append(f"{name}: refused, but the folder changed")
        if not quick:  # a base in use, and read-only places (real ones, see read_only_folder)
            path = Path(tmp) / "inuse.sqlite"
            holder = open_knowledge_base(path, mode="exclusive")
            for mode, expected in (("exclusive", KnowledgeBaseInUse), ("read", None)):
                tried += 1
                try:
                    open_knowledge_base(path, mode=mode).close()
                    if expected is not None:
                        failures.append(f"a base in use, {mode}: opened twice")
                except KnowledgeBaseInUse as exc:
                    if expected is None or f"pid {os.getpid()}" not in str(exc):
                        failures.append(f"a base in use, {mode}: {exc}")
            holder.close()
            folder = Path(tmp) / "shared"
            folder.mkdir()
            open_knowledge_base(folder / "kb.sqlite").close()
            before = _folder_bytes(folder)
            with read_only_folder(folder) as view:
                for mode, expected in (("write", KnowledgeBaseReadOnly), ("exclusive", KnowledgeBaseReadOnly),
                                       ("read", None), ("scratch", None)):
                    tried += 1
                    try:
                        open_knowledge_base(view / "kb.sqlite", mode=mode).close()
                        if expected is not None:
                            failures.append(f"a read-only base, {mode}: opened for writing")
                    except KnowledgeBaseReadOnly:
                        if expected is None:
                            failures.append(f"a read-only base, {mode}: refused")
                tried += 1
                try:
                    open_knowledge_base(view / "new.sqlite").close()
                    failures.append("a new base in a read-only folder: created")
                except KnowledgeBaseReadOnly:
                    pass
            if _folder_bytes(folder) != before:
                failures.append("a read-only base: its folder changed")
    return {"tried": tried, "survived": tried - len(failures), "failures": failures[:5]}


class read_only_folder:
    """``folder`` made read-only for real: a read-only bind mount as root, the permission bits otherwise."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.view = folder.parent / (folder.name + "-ro")
        self.modes: dict[Path, int] = {}

    def __enter__(self) -> Path:
        if os.geteuid() == 0:
            self.view.mkdir()
            subprocess.run(["mount", "--bind", str(self.folder), str(self.view)], check=True)
            subprocess.run(["mount", "-o", "remount,ro,bind", str(self.view)], check=True)
            return self.view
        self.modes = {p: p.stat().st_mode for p in [self.folder, *self.folder.iterdir()]}
        for p in self.modes:
            p.chmod(0o555 if p.is_dir() else 0o444)
        return self.folder

    def __exit__(self, *exc) -> None:
        if os.geteuid() == 0:
            subprocess.run(["umount", str(self.view)], check=True)
            self.view.rmdir()
        for p, mode in self.modes.items():
            p.chmod(mode)


# --------------------------------------------------------------------------- files


def _mutations(data: Any, rng: random.Random, count: int) -> list[tuple[Any, bool]]:
    """Copies of the JSON value ``data`` with one change each: a number made non-finite, text, null,
    a list or an object (True: the copy is invalid for sure), or a key dropped (False: maybe valid)."""
    def paths(value, path=()):
        if isinstance(value, dict):
            for k, v in value.items():
                yield from paths(v, path + (k,))
        elif isinstance(value, list):
            for i, v in enumerate(value[:40]):
                yield from paths(v, path + (i,))
        yield path, value

    found = list(paths(data))
    numbers = [p for p, v in found if isinstance(v, (int, float)) and not isinstance(v, bool) and p]
    keyed = [p for p, v in found if p and isinstance(p[-1], str)]
    out = []
    for _ in range(count):
        copy = json.loads(json.dumps(data))
        if numbers and rng.random() < 0.75:
            path = rng.choice(numbers)
            replacement, sure = rng.choice([(float("nan"), True), (1e308 * 10, True), (-1e308 * 10, True),
                                            ("seven", True), (None, True), ([], True), ({}, True)])
        else:
            path, replacement, sure = rng.choice(keyed), KeyError, False
        target = copy
        for key in path[:-1]:
            target = target[key]
        if replacement is KeyError:
            del target[path[-1]]
        else:
            target[path[-1]] = replacement
        out.append((copy, sure))
    return out


def _dump(value: Any) -> str:
    return json.dumps(value, allow_nan=True)


def _cli(argv: list[str]) -> tuple[int, str]:
    """Run the command line in this process: (exit status, what it printed on stderr)."""
    import contextlib
    import io

    from teachbot.cli import main

    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = int(exc.code or 0)
    return code, err.getvalue()


def files(quick: bool = False, seed: int = 0) -> dict:
    from teachbot.errors import TeachbotError
    from teachbot.hardware.teleoperation import RecordedHandStream
    from teachbot.robot_side import check_scene

    rng = random.Random(seed)
    per_kind = 2 if quick else 18
    failures: list[str] = []
    counts = {"tried": 0, "refused": 0, "accepted_valid": 0}

    def judge(name: str, sure: bool, attempt: Callable[[], Any]) -> None:
        counts["tried"] += 1
        try:
            attempt()
        except TeachbotError:
            counts["refused"] += 1
            return
        except Exception as exc:  # noqa: BLE001 - what the probe counts
            failures.append(f"{name}: {type(exc).__name__}: {exc}"[:300])
            return
        if sure:
            failures.append(f"{name}: a non-finite or mistyped value was accepted")
        else:
            counts["accepted_valid"] += 1

    def judge_cli(name: str, sure: bool, argv: list[str], path: Path) -> None:
        counts["tried"] += 1
        code, err = _cli(argv)
        if code == 2 and err.startswith("teachbot: ") and "went wrong" not in err and path.name in err:
            counts["refused"] += 1
        elif code in (0, 1) and not sure:  # 1: read, and the learning itself failed
            counts["accepted_valid"] += 1
        else:
            failures.append(f"{name}: exit {code}, {err.strip()[:200]}")

    with tempfile.TemporaryDirectory(prefix="teachbot-files-") as tmp:
        tmp_path = Path(tmp)
        from teachbot.hardware.scene import load_scene

        scene = load_scene("lay_out_table_demo").to_dict()
        for i, (bad, sure) in enumerate(_mutations(scene, rng, per_kind)):
            path = tmp_path / f"scene{i}.json"
            path.write_text(_dump(bad), encoding="utf-8")
            judge(f"scene mutation {i}", sure, lambda p=path: check_scene(str(p)))
        record = {"format": "teachbot-demonstration/1", "rate_hz": 50.0,
                  "robot_start": scene["robot_start"], "objects": scene["objects"],
                  "samples": {"t": [i / 50 for i in range(200)],
                              "pose": [scene["robot_start"]] * 200, "gripper": [0] * 100 + [1] * 100},
                  "events": [{"t": 0.5, "kind": "cue", "text": "first step"}]}
        for i, (bad, sure) in enumerate(_mutations(record, rng, per_kind)):
            path = tmp_path / f"stream{i}.json"
            path.write_text(_dump(bad), encoding="utf-8")
            judge(f"hand-pose record mutation {i}", sure, lambda p=path: RecordedHandStream.from_file(p))
        for i, (bad, sure) in enumerate(_mutations(record, rng, per_kind)):
            path = tmp_path / f"demo{i}.json"
            path.write_text(_dump(bad), encoding="utf-8")
            judge_cli(f"demonstration mutation {i}", sure, ["learn", str(path), "--task", "lay_out_table",
                                                            "--db", str(tmp_path / "kb.sqlite")], path)
        task = json.loads((ROOT / "teachbot" / "data" / "tasks" / "pour_liquid.json").read_text(encoding="utf-8"))
        demo = tmp_path / "good_demo.json"
        demo.write_text(json.dumps(record), encoding="utf-8")
        for i, (bad, sure) in enumerate(_mutations(task, rng, per_kind)):
            path = tmp_path / f"task{i}.json"
            path.write_text(_dump(bad), encoding="utf-8")
            judge_cli(f"task structure mutation {i}", sure, ["learn", str(demo), "--task", str(path),
                                                             "--db", str(tmp_path / "kb.sqlite")], path)
        fixed = {
            "not UTF-8": b"\xff\xfe\x00\x01 binary",
            "deep nesting": b"[" * 100_000,
            "NaN literal": b'{"format": "teachbot-scene/1", "objects": [], "robot_start": [NaN,0,0,0,0,0,1]}',
            "empty": b"",
            "not JSON": b"{ format: scene }",
            "a JSON list": b"[1, 2, 3]",
            "huge number": b'{"format": "teachbot-scene/1", "objects": [], "robot_start": [1e999,0,0,0,0,0,1]}',
            "a thousand objects": json.dumps({"format": "teachbot-scene/1", "robot_start": scene["robot_start"],
                                              "objects": [scene["objects"][1]] * 1000}).encode(),
        }
        for name, data in fixed.items():
            for kind, attempt in (("scene", lambda p: check_scene(str(p))),
                                  ("hand-pose stream", lambda p: RecordedHandStream.from_file(p))):
                path = tmp_path / f"fixed_{kind[:5]}_{len(counts)}_{counts['tried']}.json"
                path.write_bytes(data)
                judge(f"{kind}: {name}", True, lambda p=path, a=attempt: a(p))
            path = tmp_path / f"fixed_demo_{counts['tried']}.json"
            path.write_bytes(data)
            judge_cli(f"demonstration: {name}", True, ["learn", str(path), "--task", "lay_out_table",
                                                        "--db", str(tmp_path / "kb.sqlite")], path)
        if not quick:
            transcripts = {
                "binary": b"\x00\x01\x02\xff", "a line of a megabyte": b"T: " + b"a" * 1_000_000 + b"\n",
                "@wait forever": b"@wait forever\n", "@wait nan": b"@wait nan\n", "@wait 1e9": b"@wait 1e9\n",
                "@option confirm=sometimes": b"@option confirm=sometimes\n", "@option seed=abc": b"@option seed=abc\n",
                "@scene nope": b"@scene nope\n", "@teleop missing": b"@teleop nowhere.csv\n",
                "@audio missing": b"@audio nowhere.wav\n", "@db missing": b"@db nowhere.sqlite\n",
                "a bad regex": b"T: hi robot\nR~ ([\n", "T@ huge": b"T@99999999: hi\n",
                "a doubled and": b"T: hi and and robot\nR~ did not understand\n",
            }
            from teachbot.app import make_replayer

            replayer = make_replayer()
            for name, data in transcripts.items():
                path = tmp_path / f"t{counts['tried']}.transcript"
                path.write_bytes(data)
                counts["tried"] += 1
                try:
                    outcome = replayer.run(path)
                except Exception as exc:  # noqa: BLE001
                    failures.append(f"transcript {name}: {type(exc).__name__}: {exc}")
                    continue
                if name == "a doubled and" and outcome.passed or not outcome.passed and name != "a doubled and":
                    counts["refused"] += 1
                else:
                    failures.append(f"transcript {name}: {outcome.summary()[:200]}")
    return {"tried": counts["tried"], "survived": counts["tried"] - len(failures), "refused": counts["refused"],
            "accepted_still_valid": counts["accepted_valid"], "failures": failures[:8]}


# --------------------------------------------------------------------------- udp


#: Datagrams that are not a hand pose, one of each kind (the issue's probe had 23 kinds).
DATAGRAM_KINDS = [
    b"[" * 60_000, b"{" * 1000, b"not json", b"\xff\xfe\xfd", b"", b"null", b"[1, 2, 3]", b'"pose"',
    b'{"pose": "0000001"}', b'{"pose": [1, 2]}', b'{"pose": [0, 0, 0, 0, 0, 0, 0]}',
    b'{"pose": [0, 0, 0, 0, 0, 0, 1], "grip": NaN}', b'{"pose": [NaN, 0, 0, 0, 0, 0, 1]}',
    b'{"pose": [1e400, 0, 0, 0, 0, 0, 1]}', b'{"pose": [0, 0, 0, 0, 0, 0, 1], "grip": 2}',
    b'{"pose": [0, 0, 0, 0, 0, 0, 1], "grip": "1"}', b'{"pose": [0, 0, 0, 0, 0, 0, 1], "t": "now"}',
    b'{"pose": [true, 0, 0, 0, 0, 0, 1]}', b'{"pose": [0, 0, 0, 0, 0, 0, 1, 0]}', b'{"grip": 1}',
    b'{"pose": [1000, 0, 0, 0, 0, 0, 1]}', json.dumps({"pose": [0] * 6 + [1], "pad": "x" * 2000}).encode(),
    b'{"pose": [0, 0, 0, 0, 0, 0, 1], "t": 1e999}',
]


def udp() -> dict:
    import socket

    from teachbot.hardware.sources import UdpSource

    survived = 0
    failures = []
    for n, datagram in enumerate(DATAGRAM_KINDS):
        source = UdpSource()
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sender.sendto(datagram, source.address)
            deadline = time.monotonic() + 5.0
            while source.received + source.malformed == 0 and time.monotonic() < deadline:
                source.poll()
                time.sleep(0.005)
            if source.malformed == 1 and source.received == 0 and source.sample_at(0.0) is None:
                survived += 1
            else:
                failures.append(f"datagram kind {n}: received {source.received}, malformed {source.malformed}")
        except Exception as exc:  # noqa: BLE001
            failures.append(f"datagram kind {n}: {type(exc).__name__}: {exc}")
        finally:
            sender.close()
            source.close()
    return {"tried": len(DATAGRAM_KINDS), "survived": survived, "failures": failures[:5]}


# --------------------------------------------------------------------------- safety


def safety() -> dict:
    """Probes of the safety unit and the arm; every control period the measured configuration is
    checked by a separate safety unit, so an unsafe pose reached in any probe is counted."""
    from teachbot.hardware.arm import SimulatedArm
    from teachbot.hardware.kinematics import JOINT_LIMITS, forward_kinematics
    from teachbot.hardware.safety import SafetyUnit, start_configuration
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    unit = SafetyUnit()
    refused = tried = 0
    failures: list[str] = []
    unsafe = {"count": 0}
    scene = load_scene("lay_out_table_demo")
    start = list(scene.robot_start)

    def expect_refused(name: str, verdict) -> None:
        nonlocal refused, tried
        tried += 1
        if not verdict:
            refused += 1
        else:
            failures.append(f"{name}: allowed")

    bad_joints = [[0.0] * 5, [0.0] * 7, [0.0, 0.3, math.nan, 0, 0, 0], [math.inf] * 6, ["a"] * 6, None,
                  [0.0, 0.3, 1.2, 0.0, 0.4, 1e308], [hi + 0.1 for _, hi in JOINT_LIMITS],
                  [lo - 0.1 for lo, _ in JOINT_LIMITS],
                  [0.0, 1.5, 1.5, 0.0, 0.0, 0.0]]  # the tool 0.2 m below the robot table (forward kinematics)
    for q in bad_joints:
        expect_refused(f"joints {q}", unit.check(q))
    bad_poses = [[math.nan] * 7, [0.5, 0.0, 0.4], [0.5, 0, 0.4, 0, 0, 0, 0], "0000001",
                 [0.5, 0.0, math.inf, 0, 0, 0, 1], [*start[:2], -0.03, *start[3:]], [2.0, 0.0, 0.3, *start[3:]],
                 [0.0, 0.0, 1.5, *start[3:]], [0.58, 0.0, 0.05, *start[3:]], [0.05, 0.0, 0.2, *start[3:]]]
    for pose in bad_poses:
        expect_refused(f"start pose {pose}", start_configuration(pose)[1])
    for speed in (0.0, -1.0, 2.0, math.nan, math.inf):
        expect_refused(f"speed {speed}", unit.check_speed(speed))
    with Workcell(WorkcellConfig(beads=0), scene) as cell:
        arm = SimulatedArm(cell)

        def watch(_t: float) -> None:
            if not unit.check(arm.joints()):
                unsafe["count"] += 1

        cell.add_controller(watch)
        assert arm.acquire("probe")
        for pose in bad_poses:
            expect_refused(f"move to {pose}", arm.move_towards("probe", pose))
            arm.advance(0.3)
        for q in bad_joints:
            expect_refused(f"move joints {q}", arm.move_joints("probe", q))
            arm.advance(0.3)
        # a straight line from the start down through the platform: the arm must stop above it
        down = list(start)
        down[2] = 0.02
        tried += 1
        arm.move_towards("probe", down)
        arm.advance(6.0)
        reached = forward_kinematics(arm.joints())
        if reached[2] > 0.109:
            refused += 1
        else:
            failures.append(f"moved into the platform, z = {reached[2]:.3f}")
        violations = list(arm.violations)
    return {"tried": tried, "survived": refused, "unsafe_reached": unsafe["count"] + len(violations),
            "failures": failures[:5] + violations[:3]}


# --------------------------------------------------------------------------- the benchmark


def measure(args) -> dict:
    quick = bool(getattr(args, "quick", False))
    t0 = time.perf_counter()
    result = {}
    quick_kills = ROOT / "transcripts" / "pour_liquid_introduction.transcript"  # no simulator: seconds
    for name, run in (("fuzz", lambda: fuzz(30 if quick else 6000)),
                      ("kills", lambda: kills(2, transcript=quick_kills) if quick else kills(52)),
                      ("database", lambda: database(quick)), ("files", lambda: files(quick)), ("udp", udp),
                      ("safety", safety)):
        _log(f"robustness: {name} …")
        started = time.perf_counter()
        result[name] = run()
        result[name]["seconds"] = round(time.perf_counter() - started, 1)
        _log(f"robustness: {name}: {result[name]['survived']}/{result[name]['tried']} survived")
    result["seconds"] = round(time.perf_counter() - t0, 1)
    result["reference"] = ("the issue's probe before the fixes: 6,000 utterances (226 of 400 doubled-'and' "
                           "variants crashed), 52 kills (5 left a base without seed knowledge), 30 database "
                           "faults, 110 bad files, 23 UDP datagram kinds (one killed the clock), 41 safety probes")
    return result


def report(result: dict) -> str:
    lines = ["teachbot bench robustness — probes tried / survived"]
    for name in ("fuzz", "kills", "database", "files", "udp", "safety"):
        r = result[name]
        extra = ""
        if name == "safety":
            extra = f", unsafe configurations reached: {r['unsafe_reached']}"
        lines.append(f"  {name:9s} {r['survived']:5d} / {r['tried']:<5d}{extra}")
        for failure in r.get("failures", []) or r.get("examples", []):
            lines.append(f"            {failure}")
    lines.append(f"  ({result['seconds']} s; {result['reference']})")
    return "\n".join(lines)
