"""`teachbot bench dialogue`'s ``misheard`` block: the task introduction when speech recognition makes mistakes.

The scripted teacher's answers pass through a recognition channel before the dialogue sees them:

- the confusion channel (``ConfusionChannel``) samples what the recognizer made of each sentence from the
  confusions measured once on the speech benchmark's held-out voices (``teachbot/data/speech_confusions.json``,
  made by ``python -m teachbot.bench.confusions``): with probability ``error_rate`` an utterance is misheard,
  and then what it became (a rejection, another name, another count, "yes" for "no" …) and the score the
  recognizer gave it are drawn from that sentence's measured errors (with errors of sentences of the same kind
  when the sentence itself was misheard fewer than twice); otherwise it is heard right, with a score drawn from
  that sentence's measured correct recognitions (with those of its kind when it has fewer than two). The scores are what the confidence-aware policy sees.
- the real channel (``bench.misheard_real``) synthesizes each answer and recognizes it.

Both policies of one seed meet the same draws (``KeyedDraws``: common random numbers): the ``k``-th utterance of
a sentence is misheard, and as what, alike for both, and so is whether the teacher misses a given wrong answer,
read back or asked; a higher error rate mishears every utterance a lower one does. The block reports each row's
per-seed difference (adaptive minus always) with its confidence interval (``paired``).

The careful teacher (``CarefulTeacher``) answers from the true task tree. It checks every read-back and every
"is this right?" against what it meant, and says "no, that is wrong" (then answers again) when they differ; it
misses a given fraction of the wrong ones (``miss_rate``) and then goes on as if all were well. When its own
"no" was misheard and the wrong answer stayed, it says it again while the robot can still take it back. Where a
missed error leaves the robot asking about a subtask that does not exist, it answers with a plain primitive so
that the dialogue ends. It knows which node the robot asks about from the dialogue's cursor (as a teacher
watching the tree display would).

Per run: the teacher's responses in the introduction (every utterance, including the ones the robot did not
catch), whether the stored tree is exactly the true one, and the wrong answers stored (fields of the stored tree
that differ from the true tree, none of them caught).
"""

from __future__ import annotations

import random
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from teachbot.bench.confusions import CORRECTION, hand_answer, name_answer, steps_answer

MEASURED = """
``python -m teachbot.bench.misheard_report --seeds 50 --task T --rows 10_0,10_10,20_10,5_10[,10_10p]`` (2026-12-23
21:15-21:32 UTC, commit f57b83d: the margin bars of ``dialogue.confirmation``, common random numbers; load ~10 on 2
shared cores), reported seeds 1000-1049; the 10 % rows again on seeds 1050-1149 (``--first-seed 1050 --seeds
100``). Confusion channel: the file re-measured on the merged recognizer (thresholds by SNR, the yes/no evidence;
216 held-out clips of the teacher's 27 sentences, 8 held-out voices: 147 rejected, 17 heard with another meaning,
52 right), scaled to 5/10/20 % utterance errors: about one mishearing in ten is now a wrong meaning, the rest are
rejections the teacher simply says again. Teacher time at 6 s a turn. "x typed": responses over the policy's typed
count (always 48 / 16, adaptive 26 / 10, the strict reading of "clean"). Brackets: 95 % intervals (responses:
Student's t; right: Clopper-Pearson). Paired: adaptive minus always on the same seeds and draws.

 Lay out Table (50 seeds)  always                          adaptive (margin bars)
 errors miss   resp  x typed  right  stored    resp [95 %]          x typed  right [95 %]      stored   paired resp
   5 %  10 %   50.5   1.05    98 %     1       29.7 [29.2, 30.1]     1.14     98 %               1      -20.9
  10 %   0 %   53.1   1.11   100 %     0       31.5 [30.7, 32.2]     1.21    100 % [92.9, 100]   0      -21.6
  10 %  10 %   53.0   1.10    96 %     2       31.3 [30.6, 32.0]     1.20     96 %               2      -21.7
  20 %  10 %   60.0   1.25    94 %     3       36.4 [35.0, 37.9]     1.40     94 %               3      -23.6
  10 %  10 %p  53.1   1.11   100 %     0       31.3 [30.6, 32.0]     1.20     96 %               2      -21.8
  seeds 1050-1149, 10 %, 0 %: always 53.5; adaptive 31.9 [31.3, 32.5] = 1.23 x typed, 100 % right [96.4, 100]
  seeds 1050-1149, 10 %, 10 %: always 2 stored errors, adaptive 2 (the same seeds); 98 % right each

 Pour Liquid (50 seeds)
   5 %  10 %   16.8   1.05    98 %     1       10.5 [10.2, 10.8]     1.05     98 %               1       -6.3
  10 %   0 %   17.9   1.12   100 %     0       11.5 [10.9, 12.1]     1.15    100 % [92.9, 100]   0       -6.4
  10 %  10 %   17.8   1.11    98 %     1       11.4 [10.8, 12.0]     1.14     98 %               1       -6.4
  20 %  10 %   19.7   1.23    98 %     1       12.9 [11.9, 13.8]     1.29     98 %               1       -6.8
  10 %  10 %p  17.9   1.12   100 %     0       11.5                  1.15    100 %               0       -6.4
  seeds 1050-1149, 10 %, 0 %: always 17.9; adaptive 11.6 [11.2, 12.0] = 1.16 x typed, 100 % right [96.4, 100]
  seeds 1050-1149, 10 %, 10 %: always 1 stored error, adaptive 1 (the same seed); 99 % right each

Stored errors, adaptive minus always: 0 on every seed of every row with the block's teacher (the same wrong
answers, on the same seeds, missed by both: the interval is the single point 0; 150 seeds at 10 %). With 1-3
stored errors per 50 seeds the comparison has little power; what it shows is that the adaptive policy's
read-backs catch what the always policy's questions catch. Not so with the "p" teacher, who misses only
read-backs said in passing and answers every "is this right?" with care: on Lay out Table adaptive stores 2
errors in 50 seeds against always's 0 (+0.04 per run [-0.016, +0.096]; Pour Liquid 0 and 0), because adaptive
reads back without asking the answers the recognizer was sure of and got wrong (not a target row).
Targets at 10 % errors: >= 99 % right with no misses: 100 % on 150 seeds of each task (150 runs without a
failure only bound the share above 97.6 % at 95 % confidence); <= 1.3 x typed: met (Lay out Table 1.21 and
1.23, intervals' upper ends 1.24 and 1.25; Pour Liquid 1.15 and 1.16, upper ends 1.21 and 1.20); stored errors
with 10 % missed no more than always: met (equal on every seed); never worse at 5 and 20 %: met (equal).
"""
TURN_S = 6.0
"""A typical exchange: the teacher's answer (about 2 s as synthesized), the endpointer's wait and recognition
(about 0.5 s, ``bench asr``), and the robot's spoken read-back or question (about 3 s at 170 wpm). An assumed
figure, stated so the teacher time can be recomputed with another."""
MAX_TURNS = 400
OPENING = ("hi robot", "i would like to teach you a task", "it is ready", "no")
FALLBACK_NAME = "approach table"  # a subtask the true tree does not have (only after a missed error)
YES = "yes it is"
PARENT = "go to its parent subtask"


def sentence_kind(sentence: str) -> str:
    if " name is " in sentence:
        return "name"
    if sentence.startswith("it has"):
        return "steps"
    if sentence.startswith("it is a primitive"):
        return "primitive"
    if sentence.startswith("yes"):
        return "yes"
    if sentence.startswith("no"):
        return "no"
    if sentence.startswith("go to"):
        return "navigation"
    return "hand"


# ---------------------------------------------------------------------------------------------- channel
@dataclass(frozen=True)
class Heard:
    """What the dialogue receives for one utterance: the accepted words (``None``: not caught), the score and its
    margin over the threshold the recognizer applied (``Hearing``)."""

    text: str | None
    score: float | None
    misheard: bool
    margin: float | None = None


class ConfusionModel:
    """The measured recognitions of the teacher's sentences, split into right (same intent) and wrong."""

    def __init__(self, rows: list[dict], meaning: Callable[[str | None], str]) -> None:
        self.meaning = meaning
        self.right_scores: dict[str, list[tuple[float, float | None]]] = {}  # (score, margin)
        self.errors: dict[str, list[tuple[str | None, float | None, float | None]]] = {}  # (heard, score, margin)
        self.kind_errors: dict[str, list[tuple[str, str | None, float | None, float | None]]] = {}
        self.rows = len(rows)
        for r in rows:
            said, heard = r["said"], r["heard"]
            if heard is not None and meaning(heard) == meaning(said):
                if r.get("score") is not None:
                    self.right_scores.setdefault(said, []).append((r["score"], r.get("margin")))
            else:
                self.errors.setdefault(said, []).append((heard, r.get("score"), r.get("margin")))
                self.kind_errors.setdefault(sentence_kind(said), []).append((said, heard, r.get("score"),
                                                                             r.get("margin")))
        self.all_right_scores = [s for v in self.right_scores.values() for s in v]
        self.kind_right: dict[str, list[tuple[float, float | None]]] = {}
        for said, v in self.right_scores.items():
            self.kind_right.setdefault(sentence_kind(said), []).extend(v)

    def measured_error_rate(self) -> float:
        return sum(len(v) for v in self.errors.values()) / self.rows if self.rows else 0.0

    def summary(self) -> dict:
        errors = [e for v in self.errors.values() for e in v]
        return {"clips": self.rows, "misheard": len(errors),
                "rejected": sum(1 for e in errors if e[0] is None),
                "misrecognized": sum(1 for e in errors if e[0] is not None),
                "measured_utterance_error_rate": self.measured_error_rate(),
                "per_kind": {k: len(v) for k, v in sorted(self.kind_errors.items())}}

    def right_for(self, sentence: str) -> list[tuple[float, float | None]]:
        """The (score, margin) of the sentence's right recognitions; with fewer than two of them, those of every
        sentence of its kind as well (as ``wrong_for`` borrows errors): one measurement alone would give every
        utterance of the sentence the same score."""
        own = self.right_scores.get(sentence, [])
        if len(own) >= 2:
            return own
        return own + [s for s in self.kind_right.get(sentence_kind(sentence), []) if s not in own] or \
            self.all_right_scores

    def wrong_for(self, sentence: str) -> list[tuple[str | None, float | None, float | None]]:
        own = self.errors.get(sentence, [])
        if len(own) >= 2:
            return own
        target = self.meaning(sentence)
        borrowed = [(h, s, m) for said, h, s, m in self.kind_errors.get(sentence_kind(sentence), [])
                    if h is None or self.meaning(h) != target]
        return own + borrowed


class KeyedDraws:
    """Common random numbers: one uniform draw per named event, the same whoever asks and in whatever order.

    The channel asks for the ``k``-th utterance of a sentence, the teacher for the ``k``-th time it checks one
    wrong answer, so both policies of one seed meet the same mishearings of the same utterances and the same
    misses of the same wrong answers, and a higher error rate mishears every utterance a lower one mishears (the
    draw is compared with the rate). Their responses and stored errors differ by what the policy does, not by
    luck."""

    def __init__(self, key: str) -> None:
        self.key = key
        self.seen: dict = {}

    def draw(self, event) -> random.Random:
        k = self.seen.get(event, 0)
        self.seen[event] = k + 1
        return random.Random(f"{self.key}|{event!r}|{k}")


class ConfusionChannel:
    """Utterances misheard at ``error_rate``, as the held-out measurements say they are misheard; ``key`` names
    the draws (``KeyedDraws``): the same key gives the same fate to the same utterance."""

    def __init__(self, model: ConfusionModel, error_rate: float, key: str) -> None:
        self.model = model
        self.error_rate = error_rate
        self.draws = KeyedDraws(key)

    def hear(self, sentence: str) -> Heard:
        rng = self.draws.draw(sentence)
        if rng.random() >= self.error_rate:
            scores = self.model.right_for(sentence)
            score, margin = rng.choice(scores) if scores else (None, None)
            return Heard(sentence, score, False, margin)
        pool = self.model.wrong_for(sentence)
        if not pool:
            return Heard(None, None, True)
        heard, score, margin = rng.choice(pool)
        return Heard(heard, score, True, margin)


# ---------------------------------------------------------------------------------------------- the tree
Path_ = tuple[int, ...]


def truth_fields(structure: dict) -> dict[tuple[Path_, str], object]:
    """(path of positions, field) -> value for every answer of the true tree."""
    out: dict[tuple[Path_, str], object] = {}

    def walk(node, path):
        out[(path, "name")] = node["name"]
        kids = node.get("children", [])
        out[(path, "steps")] = len(kids)
        if not kids:
            out[(path, "hand")] = tuple(node.get("hand_actions", []))
        for i, k in enumerate(kids):
            walk(k, path + (i,))

    walk(structure, ())
    return out


def truth_nodes(structure: dict) -> dict[Path_, dict]:
    out: dict[Path_, dict] = {}

    def walk(node, path):
        out[path] = node
        for i, k in enumerate(node.get("children", [])):
            walk(k, path + (i,))

    walk(structure, ())
    return out


def robot_fields(root) -> tuple[dict[tuple[Path_, str], object], dict[int, Path_]]:
    """The answers the robot holds, by (path, field), and each node id's path."""
    out: dict[tuple[Path_, str], object] = {}
    paths: dict[int, Path_] = {}

    def walk(node, path):
        paths[node.id] = path
        if node.name is not None:
            out[(path, "name")] = node.name
        if node.child_count is not None:
            out[(path, "steps")] = node.child_count
        if node.child_count == 0 and node.hand_actions is not None:
            out[(path, "hand")] = tuple(node.hand_actions)
        for i, k in enumerate(sorted(node.children, key=lambda c: c.position)):
            walk(k, path + (i,))

    walk(root, ())
    return out, paths


def stored_errors(robot: dict, truth: dict) -> int:
    """Answers the robot stored for the true tree's nodes that differ from it (a wrong step count is one, whatever
    subtasks it added or dropped; what was answered about added subtasks is not counted again)."""
    nodes = {path for path, _ in truth}
    return sum(1 for (path, f), value in robot.items() if path in nodes and truth.get((path, f), _MISSING) != value)


_MISSING = object()


@dataclass
class RobotView:
    """What the teacher can tell from the robot after a turn."""

    fields: dict
    changed: set
    asking: tuple[Path_, str] | None
    review: Path_ | None
    pending: list | None
    proposed: bool
    undoable: bool


# ---------------------------------------------------------------------------------------------- teacher
@dataclass
class TeacherStats:
    noticed: int = 0
    missed: int = 0
    corrections: int = 0


class CarefulTeacher:
    """Answers from the true tree, checks the robot's read-backs and questions, misses ``miss_rate`` of wrong ones."""

    def __init__(self, structure: dict, miss_rate: float, draws, *, misses_questions: bool = True) -> None:
        """``draws``: ``KeyedDraws`` (or anything whose ``draw(event)`` has a ``random()``): whether the teacher
        notices a wrong answer is one draw per wrong answer and per time it is checked, so a wrong answer read
        back in passing and the same wrong answer asked about are missed alike. ``misses_questions``: the misses
        apply to "… is this right?" as well as to read-backs said in passing (the block's rows); ``False``: a
        direct question is always answered with care (the ``_passing`` rows)."""
        self.misses_questions = misses_questions
        self.truth = truth_fields(structure)
        self.nodes = truth_nodes(structure)
        self.miss_rate = miss_rate
        self.draws = draws
        self.ignored: set = set()  # (path, field, value) the teacher did not notice
        self.fixing: set = set()  # wrong (path, field) it is taking back
        self.attempts = 0
        self.last: str | None = None
        self.wrong_questions: set = set()  # parents whose wrong step count the teacher has noticed (or missed)
        self.view_fields: dict = {}
        self.stats = TeacherStats()

    def _wrong(self, key, value) -> bool:
        """An answer about a true node that differs from the truth (about an added subtask, the teacher's own
        stand-in answers are never wrong to it: it has already said what it thinks of that subtask)."""
        return key[0] in self.nodes and self.truth.get(key, _MISSING) != value

    def _notices(self, event, asked: bool = False) -> bool:
        noticed = self.draws.draw(event).random() >= self.miss_rate or (asked and not self.misses_questions)
        if noticed:
            self.stats.noticed += 1
        else:
            self.stats.missed += 1
        return noticed

    def _say(self, sentence: str) -> str:
        self.last = sentence
        if sentence == CORRECTION:
            self.stats.corrections += 1
        return sentence

    def next(self, view: RobotView) -> str:
        self.view_fields = view.fields
        fresh = {k for k in view.changed if self._wrong(k, view.fields[k])
                 and (k, view.fields[k]) not in self.ignored}
        still = {k for k in self.fixing if k in view.fields and self._wrong(k, view.fields[k])}
        if not still:
            self.fixing, self.attempts = set(), 0
        if fresh:
            if self._notices(_event(fresh, view.fields)):
                self.fixing, self.attempts = self.fixing | fresh, 1
                return self._say(CORRECTION)
            self.ignored.update((k, view.fields[k]) for k in fresh)
        elif still and view.undoable and self.attempts < 3:
            self.attempts += 1
            return self._say(CORRECTION)
        elif still:
            self.ignored.update((k, view.fields[k]) for k in still)
            self.fixing, self.attempts = set(), 0
        if view.review is not None:  # the robot reads a node back after "go to its parent subtask"
            wrong = [k for k, v in view.fields.items() if k[0] == view.review and self._wrong(k, v)]
            return self._say(CORRECTION if wrong else YES)
        if view.pending is None and view.asking is not None and view.asking[0] not in self.nodes \
                and view.asking[0][:-1] not in self.wrong_questions:
            # a wrong question: the robot asks about a subtask the task does not have (a step count was wrong)
            self.wrong_questions.add(view.asking[0][:-1])
            if self._notices(("question", view.asking[0][:-1])):
                return self._say(PARENT)
        if view.pending is not None and view.asking is not None:
            path = view.asking[0]
            wrong = [(f, v) for f, v in view.pending if self._wrong((path, f), _value(f, v))]
            if view.proposed:
                return self._say("yes" if not wrong else self._answer(path, "hand"))
            if wrong and not all(((path, f), _value(f, v)) in self.ignored for f, v in wrong):
                if self._notices(_event({(path, f) for f, _ in wrong}, {(path, f): _value(f, v) for f, v in wrong}),
                                 asked=True):
                    return self._say(CORRECTION)
                self.ignored.update(((path, f), _value(f, v)) for f, v in wrong)
            return self._say(YES)
        if view.asking is None:
            return self._say(YES)
        return self._say(self._answer(*view.asking))

    def _answer(self, path: Path_, f: str) -> str:
        node = self.nodes.get(path)
        if node is None:  # a subtask that exists only because an error was missed
            if f == "name":
                return name_answer({"name": FALLBACK_NAME}, False)
            if f == "steps":
                return steps_answer({"name": FALLBACK_NAME, "hand_actions": []})
            return hand_answer([])
        if f == "name":
            stored = self.view_fields.get((path, "steps"))
            if "children" in node and stored is not None and stored != len(node["children"]):
                return f"{name_answer(node, path == ())} and {steps_answer(node)}"  # the count put right as well
            return name_answer(node, path == ())
        if f == "steps":
            return steps_answer(node)
        return hand_answer(node.get("hand_actions", []) if "children" not in node else [])


def _event(keys, values) -> tuple:
    """The wrong answers a check is about, the same whether they were read back or asked about."""
    return ("check",) + tuple(sorted((k, repr(values[k])) for k in keys))


def _value(f: str, v):
    return tuple(v) if f == "hand" else v


# ---------------------------------------------------------------------------------------------- runs
@dataclass
class Environment:
    """What every run shares: one grammar, a seeded knowledge-base file to copy, parsed sentences."""

    grammar: object
    template: Path
    tmp: Path
    parsed: dict = field(default_factory=dict)
    runs: int = 0

    @classmethod
    def build(cls) -> "Environment":
        from teachbot.app import open_knowledge_base
        from teachbot.grammar import Grammar

        shm = Path("/dev/shm")  # in memory where there is one: a run commits every answer, and disks sync
        tmp = Path(tempfile.mkdtemp(prefix="teachbot-bench-misheard-", dir=shm if shm.is_dir() else None))
        template = tmp / "template.db"
        open_knowledge_base(template).close()
        return cls(Grammar(), template, tmp)

    def close(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)

    def intent(self, text: str | None):
        if text is None:
            return None
        if text not in self.parsed:
            self.parsed[text] = self.grammar.parse(text, "introduction")
        return self.parsed[text]

    def manager(self, policy):
        """``policy``: the dialogue's ``confirm`` option, or a callable making a ``ConfirmationPolicy`` (a variant
        being tuned)."""
        from teachbot.dialogue.manager import DialogueManager
        from teachbot.knowledge.base import KnowledgeBase

        self.runs += 1
        path = self.tmp / f"run{self.runs}.db"
        shutil.copyfile(self.template, path)
        manager = DialogueManager(KnowledgeBase(path), grammar=self.grammar)
        if callable(policy):
            manager.set_option("confirm", "adaptive")
            manager.ctx.confirmation = policy()
        else:
            manager.set_option("confirm", policy)
        return manager, path


def _view(manager, before: dict) -> tuple[RobotView, dict]:
    ctx = manager.ctx
    root = ctx.kb.task(ctx.task_id).root
    fields, paths = robot_fields(root)
    state = ctx.memory.introduction
    asking = None
    if state is not None and state.asking is not None and state.asking[0] in paths:
        asking = (paths[state.asking[0]], state.asking[1])
    changed = {k for k, v in fields.items() if before.get(k, _MISSING) != v}
    review = paths.get(state.review) if state is not None and state.review is not None else None
    return RobotView(fields=fields, changed=changed, asking=asking, review=review,
                     pending=list(state.pending) if state is not None and state.pending is not None else None,
                     proposed=bool(state is not None and state.proposed),
                     undoable=bool(state is not None and state.undo)), fields


def run_once(env: Environment, structure: dict, policy: str, hear: Callable[[str], Heard],
             teacher: CarefulTeacher, max_turns: int | None = None) -> dict:
    """One introduction through the channel ``hear``; the counts of one run (``max_turns``: give up after so many
    teacher turns, default ``MAX_TURNS``; such a run counts as unfinished and not right)."""
    max_turns = MAX_TURNS if max_turns is None else max_turns
    from teachbot.intents import Hearing

    manager, path = env.manager(policy)
    try:
        for line in OPENING:
            manager.handle_text(line)
        before: dict = {}
        turns = misheard = 0
        while manager.current == "introduction" and turns < max_turns:
            view, before = _view(manager, before)
            heard = hear(teacher.next(view))
            misheard += heard.misheard
            turns += 1
            manager.handle_heard(env.intent(heard.text), Hearing(spoken=True, score=heard.score, margin=heard.margin))
        finished = manager.current != "introduction"
        task = manager.kb.tasks(named_only=False)[-1] if manager.ctx.task_id is None else \
            manager.kb.task(manager.ctx.task_id)
        fields, _ = robot_fields(task.root)
        truth = truth_fields(structure)
        errors = stored_errors(fields, truth)
        exact = finished and errors == 0 and set(fields) == set(truth)
        return {"responses": turns, "exact": exact, "stored_errors": errors, "finished": finished,
                "misheard": misheard, "noticed": teacher.stats.noticed, "missed": teacher.stats.missed,
                "corrections": teacher.stats.corrections}
    finally:
        manager.kb.close()
        path.unlink(missing_ok=True)


def summarize(runs: list[dict], clean_typed: int, clean_spoken: float | None = None) -> dict:
    """``clean_typed``: the policy's responses with typed answers (the brief's ``dialogue`` figure);
    ``clean_spoken``: its mean responses through the channel at 0 % errors (confidence scores drawn from right
    recognitions, so low-confidence answers are asked even there)."""
    n = len(runs)
    responses = sum(r["responses"] for r in runs) / n
    return {
        "runs": n,
        "responses": responses,
        "responses_max": max(r["responses"] for r in runs),
        "responses_over_clean": responses / clean_typed if clean_typed else None,
        "responses_over_clean_spoken": responses / clean_spoken if clean_spoken else None,
        "trees_exactly_right": sum(r["exact"] for r in runs) / n,
        "trees_exactly_right_ci95": share_interval(sum(r["exact"] for r in runs), n),
        "responses_ci95": _mean_interval([r["responses"] for r in runs]),
        "stored_errors": sum(r["stored_errors"] for r in runs),
        "stored_errors_per_run": sum(r["stored_errors"] for r in runs) / n,
        "runs_with_stored_errors": sum(1 for r in runs if r["stored_errors"]),
        "unfinished": sum(1 for r in runs if not r["finished"]),
        "misheard_per_run": sum(r["misheard"] for r in runs) / n,
        "corrections_per_run": sum(r["corrections"] for r in runs) / n,
        "missed_per_run": sum(r["missed"] for r in runs) / n,
        "teacher_minutes": responses * TURN_S / 60.0,
    }


def _mean_interval(values: list[float]) -> list[float]:
    return paired([0.0] * len(values), values)["ci95"]


# ---------------------------------------------------------------------------------------------- the block
ERROR_RATES = (0.05, 0.10, 0.20)
MISS_RATES = (0.0, 0.10)
POLICIES = ("always", "adaptive")


def confusion_model(env: Environment, data: dict | None = None) -> ConfusionModel:
    from teachbot.bench.confusions import load
    from teachbot.speech.understanding import describe_intent

    data = data if data is not None else load()
    cache: dict = {}

    def meaning(text):
        if text not in cache:
            cache[text] = "none" if text is None else describe_intent(env.intent(text))
        return cache[text]

    return ConfusionModel(data["held_out"], meaning)


REPORTED_FIRST_SEED = 1000
"""The reported runs use seeds 1000 on; every policy parameter was chosen on seeds under 1000 (``TUNING``)."""


def paired(a: list[float], b: list[float]) -> dict:
    """The mean of ``b - a`` over paired runs (the same seed, so the same mishearings), its 95 % confidence
    interval (Student's t over the per-seed differences; it is one point when every difference is 0) and how many
    seeds had ``b`` higher and lower."""
    from scipy import stats

    d = [y - x for x, y in zip(a, b)]
    n = len(d)
    mean = sum(d) / n
    counts = {"runs": n, "higher": sum(1 for x in d if x > 0), "lower": sum(1 for x in d if x < 0)}
    if n < 2:
        return {"mean": mean, "ci95": [mean, mean], **counts}
    sd = (sum((x - mean) ** 2 for x in d) / (n - 1)) ** 0.5
    half = float(stats.t.ppf(0.975, n - 1)) * sd / n ** 0.5
    return {"mean": mean, "ci95": [mean - half, mean + half], **counts}


def share_interval(hits: int, n: int) -> list[float]:
    """Clopper-Pearson 95 % interval of a share (trees exactly right)."""
    from scipy import stats

    low = 0.0 if hits == 0 else float(stats.beta.ppf(0.025, hits, n - hits + 1))
    high = 1.0 if hits == n else float(stats.beta.ppf(0.975, hits + 1, n - hits))
    return [low, high]


def block_rows(error_rates=ERROR_RATES, miss_rates=MISS_RATES, clean: bool = True) -> list[tuple[float, float, bool]]:
    rows = [(0.0, 0.0, True)] if clean else []
    rows += [(r, m, True) for r in error_rates for m in miss_rates]
    rows += [(r, m, False) for r in error_rates for m in miss_rates if r == 0.10 and m > 0]
    return rows


def row_key(rate: float, miss: float, questions: bool) -> str:
    return "clean" if not rate else f"errors_{round(rate * 100)}_miss_{round(miss * 100)}" + \
        ("" if questions else "_passing")


def measure_block(structures: dict[str, dict], clean_typed: dict[str, dict], *, seeds: int,
                  error_rates=ERROR_RATES, miss_rates=MISS_RATES, first_seed: int = REPORTED_FIRST_SEED,
                  clean: bool = True, policies: dict[str, str] | None = None, progress=None,
                  data: dict | None = None, rows: list[tuple[float, float, bool]] | None = None) -> dict:
    """Per task, policy, error rate and miss rate: ``seeds`` runs (seeds ``first_seed`` on) through the confusion
    channel; ``clean``: also the runs at 0 % errors. Both policies run on every seed with the same draws
    (``KeyedDraws``), and ``paired`` gives adaptive minus always per seed with its confidence interval.
    ``policies``: name -> the dialogue's ``confirm`` option (default both of ``POLICIES``); ``rows``: the
    (error rate, miss rate, misses questions too) rows to run instead of those ``block_rows`` makes."""
    from teachbot.bench.confusions import load

    data = data if data is not None else load()
    policies = policies or {p: p for p in POLICIES}
    env = Environment.build()
    try:
        model = confusion_model(env, data)
        out: dict = {"channel": "confusion", "seeds": seeds, "first_seed": first_seed, "turn_seconds": TURN_S,
                     "confusions": {**model.summary(), "provenance": data["provenance"]}, "tasks": {},
                     "paired": {}}
        for task, structure in structures.items():
            per_task: dict = {name: {} for name in policies}
            out["paired"][task] = {}
            for rate, miss, questions in rows if rows is not None else block_rows(error_rates, miss_rates, clean):
                key = row_key(rate, miss, questions)
                runs: dict = {name: [] for name in policies}
                for seed in range(first_seed, first_seed + seeds):
                    for name, confirm in policies.items():
                        channel = ConfusionChannel(model, rate, f"channel-{task}-{seed}")
                        teacher = CarefulTeacher(structure, miss, KeyedDraws(f"teacher-{task}-{seed}"),
                                                 misses_questions=questions)
                        runs[name].append(run_once(env, structure, confirm, channel.hear, teacher))
                for name in policies:
                    spoken = per_task[name]["clean"]["responses"] if "clean" in per_task[name] else None
                    per_task[name][key] = summarize(runs[name], clean_typed[task][name], spoken)
                    if progress:
                        c = per_task[name][key]
                        progress(f"misheard {task} {name} {key}: {c['responses']:.1f} responses, "
                                 f"{100 * c['trees_exactly_right']:.0f} % right, {c['stored_errors']} stored errors")
                if "always" in runs and len(runs) > 1:
                    others = [n for n in policies if n != "always"]
                    out["paired"][task][key] = {n: {
                        "stored_errors": paired([r["stored_errors"] for r in runs["always"]],
                                                [r["stored_errors"] for r in runs[n]]),
                        "responses": paired([r["responses"] for r in runs["always"]],
                                            [r["responses"] for r in runs[n]])} for n in others}
            out["tasks"][task] = per_task
        return out
    finally:
        env.close()


def report_block(block: dict) -> str:
    conf = block["confusions"]
    lines = [f"Misheard teacher ({block['channel']} channel, {block['seeds']} seeded runs per row; confusions measured "
             f"on held-out voices: {conf['clips']} clips, {conf['misheard']} misheard, of them {conf['rejected']} "
             f"rejected; teacher time = responses x {block['turn_seconds']:.0f} s):",
             f"  {'task':14}{'policy':10}{'errors':>7}{'miss':>6}{'responses':>11}{'x typed':>8}{'x 0 %':>7}{'right':>8}"
             f"{'stored errors':>15}{'minutes':>9}"]
    for task, per in block["tasks"].items():
        for policy, cells in per.items():
            for key, c in cells.items():
                if key == "clean":
                    err, miss = "0 %", "-"
                else:
                    parts = key.split("_")
                    err, miss = f"{parts[1]} %", f"{parts[3]} %" + ("p" if len(parts) > 4 else "")
                ratio = "-" if c["responses_over_clean"] is None else f"{c['responses_over_clean']:.2f}"
                spoken = "-" if c.get("responses_over_clean_spoken") is None else \
                    f"{c['responses_over_clean_spoken']:.2f}"
                lines.append(f"  {task:14}{policy:10}{err:>7}{miss:>6}{c['responses']:>11.1f}{ratio:>8}{spoken:>7}"
                             f"{100 * c['trees_exactly_right']:>7.0f}%{c['stored_errors']:>8} in {c['runs_with_stored_errors']:>2}"
                             f"{c['teacher_minutes']:>9.1f}")
    for task, per in block.get("paired", {}).items():
        for key, by in per.items():
            for name, d in by.items():
                e, r = d["stored_errors"], d["responses"]
                lines.append(f"  {task:14}{name} - always, {key} (paired, same draws, {e['runs']} seeds): stored errors "
                             f"{e['mean']:+.3f} per run [95 % CI {e['ci95'][0]:+.3f}, {e['ci95'][1]:+.3f}], responses "
                             f"{r['mean']:+.1f} [{r['ci95'][0]:+.1f}, {r['ci95'][1]:+.1f}]")
    lines.append("  miss 'p': the teacher misses only read-backs said in passing, never a direct 'is this right?'")
    lines.append("  targets: at 10 % errors and a teacher who misses none, adaptive >= 99 % right and <= 1.3 x its "
                 "clean (typed) responses; at 10 % with 10 % missed, adaptive stores no more errors than always")
    return "\n".join(lines)

