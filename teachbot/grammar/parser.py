"""``Grammar``: the Lark grammar built from the vocabulary, ``parse(text, stage) -> Intent``.

The same grammar object parses typed input, recognized speech and transcripts.
Task and subtask names (§3.2.2) are parsed by the same grammar from the
``task_name`` start symbol into :class:`NameSlots`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from typing import Callable, Iterable

from lark import Lark, Token, Tree
from lark.exceptions import LarkError

from teachbot import intents as I
from teachbot.grammar.normalize import normalize
from teachbot.grammar.vocabulary import Vocabulary

_VOCAB_RULES = {"action_w": "action", "object_w": "object", "dir_prep_w": "dir_prep",
                "modifier_w": "modifier", "color_w": "color"}
_LITERAL = re.compile(r'"([a-z0-9 ]+)"')
MAX_WORDS = 40  # longer input is not an utterance of any family; refuse before parsing


@dataclass(frozen=True)
class NameSlots:
    """The parts of a task or subtask name (§3.2.2); None where absent."""

    action: str | None = None
    dir_prep: str | None = None
    modifier: str | None = None
    object: str | None = None
    source: str | None = None
    target: str | None = None

    def as_dict(self) -> dict[str, str | None]:
        return {"action": self.action, "dir_prep": self.dir_prep, "modifier": self.modifier,
                "object": self.object, "source": self.source, "target": self.target}


def _alternation(phrases: Iterable[str]) -> str:
    alts = sorted({" ".join(f'"{w}"' for w in phrase.split()) for phrase in phrases if phrase.strip()})
    return " | ".join(alts) if alts else '"zzznoword"'


def _words(tree: Tree | Token) -> str:
    if isinstance(tree, Token):
        return str(tree)
    return " ".join(_words(child) for child in tree.children)


def _find(tree: Tree, *names: str) -> Tree | None:
    for sub in tree.iter_subtrees_topdown():
        if sub.data in names:
            return sub
    return None


def _replace_phrase(words: list[str], old: list[str], new: list[str]) -> str | None:
    """``words`` with the first whole-word occurrence of ``old`` replaced by ``new``; None without one."""
    for i in range(len(words) - len(old) + 1):
        if words[i:i + len(old)] == old:
            return " ".join([*words[:i], *new, *words[i + len(old):]])
    return None


def _direct(tree: Tree, *names: str) -> list[Tree]:
    return [c for c in tree.children if isinstance(c, Tree) and c.data in names]


class Grammar:
    """The utterance and name grammar for one vocabulary."""

    def __init__(self, vocabulary: Vocabulary | None = None) -> None:
        self.vocabulary = vocabulary or Vocabulary.load()
        base = resources.files("teachbot.grammar").joinpath("teachbot.lark").read_text(encoding="utf-8")
        generated = [f"{rule}: {_alternation(self.vocabulary.phrases(cat))}" for rule, cat in _VOCAB_RULES.items()]
        generated.append(f"number_w: {_alternation(self.vocabulary.numbers)} | DIGITS")
        literal_words = set()
        for match in _LITERAL.finditer(base):
            literal_words.update(match.group(1).split())
        self.known_words = frozenset(literal_words | self.vocabulary.all_words())
        generated.append("anyword: WORD")
        # Word boundaries by look-around: the dynamic lexer matches literals by prefix.
        generated.append("WORD: /(?<![a-z0-9])[a-z0-9]+(?![a-z0-9])/\n"
                         "DIGITS: /(?<![a-z0-9])[0-9]+(?![a-z0-9])/")
        self.text = base + "\n// generated from the vocabulary\n" + "\n".join(generated) + "\n"
        self.lark = Lark(self.text, start=list(FAMILY_ORDER) + ["utterance", "task_name"], parser="earley",
                         lexer="dynamic", ambiguity="resolve", keep_all_tokens=True)
        self._first_words = _first_words(self.lark)
        # Families each stage accepts (filled in by whoever knows the stages: the dialogue); for speech grammars.
        self.stage_families: dict[str, frozenset[str]] = {}
        self._name_slots: dict[str, NameSlots | None] = {}  # parse_name's answers (the vocabulary is fixed)

    def families_for(self, stage: str) -> list[str]:
        """Rule names (``i_<family>``) of the speech grammar for ``stage``: what it accepts, "stop" always.

        An unknown stage gets every family.
        """
        accepted = self.stage_families.get(stage)
        if accepted is None:
            return list(FAMILY_ORDER)
        return [rule for rule in FAMILY_ORDER if rule[2:] in accepted or rule == "i_stop"]

    # ------------------------------------------------------------------ names
    def parse_name(self, name: str) -> NameSlots | None:
        """Slots of a task/subtask name, or None when it does not follow §3.2.2's syntax."""
        text = normalize(name)
        if text not in self._name_slots:
            self._name_slots[text] = self._parse_name(text)
        return self._name_slots[text]

    def _parse_name(self, text: str) -> NameSlots | None:
        if not text or len(text.split()) > MAX_WORDS:
            return None
        try:
            tree = self.lark.parse(text, start="task_name")
        except LarkError:
            return None
        get = lambda n: (_words(t) if (t := _find(tree, n)) is not None else None)  # noqa: E731
        mods = [_words(t) for t in tree.children if isinstance(t, Tree) and t.data == "name_modifier"]
        target = _find(tree, "name_target")
        source = _find(tree, "name_source")
        dir_prep = None
        if target is not None:
            dir_prep = _words(_find(target, "name_dir_prep"))
        elif tree.data == "name_format2":
            dir_prep = _words(_direct(tree, "name_dir_prep")[0])
        return NameSlots(
            action=get("name_action"),
            dir_prep=dir_prep,
            modifier=" ".join(mods) or None,
            object=_words(_direct(tree, "name_object")[0]),
            source=_words(_find(source, "object_w")) if source is not None else None,
            target=_words(_find(target, "object_w")) if target is not None else None,
        )

    def unknown_words(self, text: str) -> tuple[str, ...]:
        """Words of ``text`` that no vocabulary list and no grammar phrase contains."""
        seen = []
        for word in normalize(text).split():
            if word not in self.known_words and not word.isdigit() and word not in seen:
                seen.append(word)
        return tuple(seen)

    def nearest_word(self, word: str, max_edits: int = 2) -> str | None:
        """The known word nearest ``word`` within ``max_edits`` single-letter edits (insert, delete,
        replace, swap of neighbours), for "did you mean …?"; None when none is that near or when
        two are equally near. Short words need to be nearer (one edit up to four letters)."""
        limit = 1 if len(word) <= 4 else max_edits
        best: list[str] = []
        best_d = limit + 1
        for known in self.known_words:
            if abs(len(known) - len(word)) > limit or not known.isalpha():
                continue
            d = edit_distance(word, known, limit)
            if d < best_d:
                best, best_d = [known], d
            elif d == best_d:
                best.append(known)
        return best[0] if len(best) == 1 and best_d <= limit else None

    def name_advice(self, name: str) -> "NameAdvice":
        """Why ``name`` breaks §3.2.2's syntax, which word, and the nearest name that follows it."""
        words = normalize(name).split()
        actions = self.vocabulary.phrases("action")
        objects = self.vocabulary.phrases("object")
        text = " ".join(words)
        lead = next((k for k in (3, 2, 1) if " ".join(words[:k]) in actions), 0)
        if not words:
            return NameAdvice(None, "empty", None)
        if not lead:
            problem, word, rests = "no_action", words[0], [words[1:], words]
        elif not any(f" {o} " in f" {text} " for o in objects):
            problem, word, rests = "no_object", None, []
        else:
            problem, word, rests = "order", None, []
        moved = [" ".join([*words[i:j], *words[:i], *words[j:]]) for i in range(1, len(words))
                 for j in range(i + 1, min(len(words), i + 3) + 1) if " ".join(words[i:j]) in actions]
        candidates = moved + sorted({" ".join([a, *rest]) for a in actions for rest in rests if rest},
                                    key=lambda c: (edit_distance(text, c, len(text)), len(c)))
        suggestion = next((c for c in candidates[:25] if self.parse_name(c) is not None), None)
        return NameAdvice(word, problem, suggestion)

    def meant_name(self, name: str, said: str) -> str | None:
        """The name the teacher meant when, after giving ``name``, they say "I meant ``said``".

        ``said`` is a whole name (it follows §3.2.2's syntax) or a phrase of the vocabulary that
        replaces the part of ``name`` of its kind: an action the action, a preposition the
        preposition, a modifier the modifier, an object the object (the target when the object is
        already that phrase); a word outside the vocabulary replaces the first such word of
        ``name``. None when no replacement gives a name that follows the syntax.
        """
        said, words = normalize(said), normalize(name).split()
        if not said or not words:
            return None
        if len(said.split()) > 1 and self.parse_name(said) is not None:
            return said
        slots = self.parse_name(name)
        kinds = self.vocabulary.category_of(said)
        parts: list[str | None] = []
        if slots is not None:
            for kind in kinds:
                if kind == "object":
                    parts += [slots.object, slots.target] if said != slots.object else [slots.target]
                elif kind in ("action", "dir_prep", "modifier"):
                    parts.append(getattr(slots, kind))
        if slots is not None and said in (slots.action, slots.object, slots.target, slots.dir_prep, slots.modifier):
            return " ".join(words)  # already so: nothing to replace
        parts += [w for w in self.name_problem_words(name)]  # "I meant spoon" after "pick up spoom"
        for part in filter(None, parts):
            pieces = part.split()  # "down" of "down to" before the whole "down to"
            same_kind = [w for w in pieces if len(pieces) > 1 and part != slots.action
                         and set(self.vocabulary.category_of(w)) & set(kinds)] if slots is not None else []
            for old in [*same_kind, part]:
                candidate = _replace_phrase(words, old.split(), said.split())
                if candidate is not None and self.parse_name(candidate) is not None:
                    return candidate
        return None

    def name_problem_words(self, name: str) -> tuple[str, ...]:
        """Words of a name that are not in the name vocabulary (action, object, preposition, modifier)."""
        name_words = set()
        for cat in ("action", "object", "dir_prep", "modifier"):
            for phrase in self.vocabulary.phrases(cat):
                name_words.update(phrase.split())
        name_words.update(self.vocabulary.numbers)
        name_words.add("from")
        out = []
        for word in normalize(name).split():
            if word not in name_words and not word.isdigit() and word not in out:
                out.append(word)
        return tuple(out)

    # ------------------------------------------------------------- utterances
    def parse(self, text: str, stage: str | None = None) -> I.Intent:
        """The teacher's intent; never raises. ``stage`` is accepted for context (unused by the grammar)."""
        try:
            norm = normalize(text)
        except Exception:  # pragma: no cover - normalize is total, this is belt and braces
            return I.Unparsed(text=str(text)[:200])
        if not norm:
            return I.Unparsed(text="")
        if len(norm.split()) > MAX_WORDS:
            return I.Unparsed(text=norm, unknown_words=self.unknown_words(norm))
        for rule in FAMILY_ORDER:
            if rule == "i_compound":
                compound = self._compound(norm)
                if compound is not None:
                    return compound
                continue
            intent = self._parse_family(norm, rule)
            if intent is not None:
                return intent
        return I.Unparsed(text=norm, unknown_words=self.unknown_words(norm))

    def _parse_family(self, norm: str, rule: str) -> I.Intent | None:
        words = norm.split()
        if not words:
            return None
        first = words[0]
        starts = self._first_words[rule]
        if first not in starts and "*" not in starts and not (first.isdigit() and "#" in starts):
            return None
        try:
            return _build(self.lark.parse(norm, start=rule), norm, self.vocabulary)
        except (LarkError, RecursionError, ValueError, IndexError, KeyError):
            return None

    def _compound(self, norm: str) -> I.Intent | None:
        """Several answers joined by "and" (the ``i_compound`` rule), parsed piece by piece.

        Every way of cutting at the "and"s is tried, most pieces first; each piece must be a
        name, steps or hand-action answer. Same result as the rule, at a fraction of the cost.
        """
        words = []
        for w in norm.split():  # a repeated "and" (a stutter) joins two answers once
            if not (w == "and" and words and words[-1] == "and"):
                words.append(w)
        cuts = [i for i, w in enumerate(words) if w == "and" and 0 < i < len(words) - 1]
        if not cuts or len(cuts) > 4:
            return None
        memo: dict[tuple[int, int], I.Intent | None] = {}

        def piece(a: int, b: int) -> I.Intent | None:
            if (a, b) not in memo:
                text = " ".join(words[a:b])
                memo[(a, b)] = next((p for rule in _ANSWER_RULES if (p := self._parse_family(text, rule))), None)
            return memo[(a, b)]

        for used in sorted(_subsets(cuts), key=len, reverse=True):
            bounds = [-1, *used, len(words)]
            parts = [piece(s + 1, e) for s, e in zip(bounds, bounds[1:])]
            if all(parts):
                merged = _merge_hand_actions(parts)
                if len(merged) > 1:
                    return I.Compound(text=norm, parts=tuple(merged))
                return None  # one answer after all: the family itself will parse it
        return None


def _first_words(parser: Lark) -> dict[str, frozenset[str]]:
    """FIRST sets of every rule as words; "*" stands for any word (free text), "#" for digits."""
    term_words: dict[str, str] = {}
    for term in parser.terminals:
        if term.name == "WORD":
            term_words[term.name] = "*"
        elif term.name == "DIGITS":
            term_words[term.name] = "#"
        elif type(term.pattern).__name__ == "PatternStr":
            term_words[term.name] = term.pattern.value
    first: dict[str, set[str]] = {}
    nullable: set[str] = set()
    changed = True
    while changed:
        changed = False
        for rule in parser.rules:
            origin = rule.origin.name
            acc = first.setdefault(origin, set())
            before = len(acc)
            all_nullable = True
            for sym in rule.expansion:
                if sym.is_term:
                    word = term_words.get(sym.name)
                    if word is not None:
                        acc.add(word)
                    all_nullable = False
                    break
                acc.update(first.get(sym.name, ()))
                if sym.name not in nullable:
                    all_nullable = False
                    break
            if all_nullable and origin not in nullable:
                nullable.add(origin)
                changed = True
            if len(acc) != before:
                changed = True
    return {name: frozenset(words) for name, words in first.items()}


# ---------------------------------------------------------------------- tree → intent
def _free(tree: Tree | None) -> str:
    if tree is None:
        return ""
    sub = _find(tree, "free")
    return _words(sub) if sub is not None else ""


_SUBJECTS = ("subj_it", "subj_object", "subj_this", "subj_task", "subj_subtask", "subj_named")


def _subject(tree: Tree | None) -> I.Subject:
    if tree is None:
        return I.Subject()
    sub = _find(tree, *_SUBJECTS)
    if sub is None:
        return I.Subject()
    kinds = {"subj_it": "it", "subj_object": "object", "subj_this": "this", "subj_task": "task",
             "subj_subtask": "subtask"}
    if sub.data in kinds:
        return I.Subject(kind=kinds[sub.data])
    return I.Subject(name=_strip_article(_free(sub)))


def _strip_article(name: str) -> str:
    words = name.split()
    while words and words[0] in ("the", "a", "an"):
        words = words[1:]
    return " ".join(words)


def _number(tree: Tree, vocab: Vocabulary) -> int:
    word = _words(_find(tree, "number_w"))
    return int(word) if word.isdigit() else vocab.numbers[word]


_POSSESSIVE = {"poss_it": "it", "poss_object": "object", "poss_this": "this", "poss_task": "task",
               "poss_subtask": "subtask",
               "poss_current": None}
_ATTRIBUTES = {"a_name": "name", "a_color": "color", "a_roles": "roles", "a_places": "places",
               "a_docking_pose": "docking_pose", "a_grasping_pose": "grasping_pose", "a_goal": "goal",
               "a_actions": "actions", "a_objects": "objects", "a_hand_actions": "hand_actions",
               "a_steps": "steps"}
_DIRECTIONS = {"d_forward": "forward", "d_backward": "backward", "d_left": "left", "d_right": "right",
               "d_up": "up", "d_down": "down"}
_STAGES = {"st_background": "background", "st_introduction": "introduction", "st_stepwise": "stepwise",
           "st_demonstration": "demonstration", "st_learning": "learning", "st_practice": "practice",
           "st_greeting": "greeting"}
_ORDINALS = {"first": 1, "second": 2, "third": 3, "fourth": 4, "fifth": 5, "sixth": 6, "seventh": 7,
             "eighth": 8, "ninth": 9, "tenth": 10, "last": -1}


def _alias(tree: Tree, table: dict[str, str]) -> str | None:
    sub = _find(tree, *table)
    return table[sub.data] if sub is not None else None


def _attribute_subject(tree: Tree) -> I.Subject:
    """Subject of an attribute question: an explicit "of X", else the possessive ("its", "the task")."""
    if _find(tree, *_SUBJECTS) is not None:
        return _subject(tree)
    poss = _find(tree, *_POSSESSIVE)
    kind = _POSSESSIVE[poss.data] if poss is not None else None
    return I.Subject(kind=kind)


def _hand_actions(tree: Tree) -> tuple[str, ...]:
    acts = []
    for sub in tree.iter_subtrees_topdown():
        if sub.data in ("hand_open", "hand_close"):
            act = "open" if sub.data == "hand_open" else "close"
            acts.append(act)
    return tuple(acts)


def _build_name_is(t: Tree, norm: str, vocab: Vocabulary) -> I.Intent:
    kind = None
    ordinal = None
    if t.data == "name_is_kind":
        k = _find(t, "kind_task", "kind_subtask", "kind_object")
        kind = {"kind_task": "task", "kind_subtask": "subtask", "kind_object": "object"}.get(k.data) if k else None
    if t.data == "name_is_ordinal":
        ordinal = _ORDINALS.get(_words(_find(t, "ordinal")))
        kind = "subtask"
    return I.NameIs(text=norm, name=_strip_article(_free(t)) if kind == "object" else _free(t), kind=kind,
                    ordinal=ordinal)


def _build_steps(t: Tree, norm: str, vocab: Vocabulary) -> I.Intent:
    count = 0
    if _find(t, "number_w") is not None:
        count = _number(t, vocab)
    return I.StepsAre(text=norm, count=count)


def _build_hand(t: Tree, norm: str, vocab: Vocabulary) -> I.Intent:
    if t.data == "no_hand_action":
        return I.HandActionsAre(text=norm, actions=())
    return I.HandActionsAre(text=norm, actions=_hand_actions(t))


_ANSWER_RULES = ("i_steps", "i_hand_actions", "i_name_is")


def _subsets(items: list[int]) -> list[tuple[int, ...]]:
    from itertools import combinations

    return [c for r in range(1, len(items) + 1) for c in combinations(items, r)]


def _merge_hand_actions(parts: list[I.Intent]) -> list[I.Intent]:
    """"close hand and open hand" is one answer with two hand actions, not two answers."""
    out: list[I.Intent] = []
    for intent in parts:
        if out and isinstance(intent, I.HandActionsAre) and isinstance(out[-1], I.HandActionsAre):
            last = out.pop()
            intent = I.HandActionsAre(text=last.text + " and " + intent.text, actions=last.actions + intent.actions)
        out.append(intent)
    return out


def _build_compound(t: Tree, norm: str, vocab: Vocabulary) -> I.Intent:
    parts = _merge_hand_actions([_build(p.children[0], _words(p.children[0]), vocab)
                                 for p in _direct(t, "answer_part")])
    if len(parts) == 1:
        return parts[0]
    return I.Compound(text=norm, parts=tuple(parts))


def _build_perform(t: Tree, norm: str, vocab: Vocabulary) -> I.Intent:
    words = [str(c) for c in t.children if isinstance(c, Token)]
    name = _free(t)
    kind = "subtask" if "subtask" in words else "task" if "task" in words else None
    for lead, said in (("the subtask ", "subtask"), ("subtask ", "subtask"), ("the task ", "task"), ("task ", "task")):
        if name.startswith(lead) and len(name) > len(lead):
            name, kind = name[len(lead):], said
            break
    return I.PerformTask(text=norm, name=name, kind=kind)


def _build_teach_word(t: Tree, norm: str, vocab: Vocabulary) -> I.Intent:
    cat = _find(t, "wc_object", "wc_action", "wc_dir_prep", "wc_modifier", "wc_color")
    category = cat.data[3:]
    named = _find(t, "ws_named")
    word = _free(named) if named is not None else None
    return I.TeachWord(text=norm, word=word, category=category)


_BUILDERS: dict[str, Callable[[Tree, str, Vocabulary], I.Intent]] = {
    "i_stop": lambda t, n, v: I.Stop(text=n),
    "i_greeting": lambda t, n, v: I.Greeting(text=n),
    "i_teach": lambda t, n, v: I.TeachTask(text=n),
    "i_perform": _build_perform,
    "i_yes": lambda t, n, v: I.Yes(text=n),
    "i_no": lambda t, n, v: I.No(text=n, redo=_find(t, "no_wrong") is not None),
    "i_ready": lambda t, n, v: I.Ready(text=n),
    "i_follow": lambda t, n, v: I.FollowMe(text=n),
    "i_stop_following": lambda t, n, v: I.StopFollowing(text=n),
    "i_pour": lambda t, n, v: I.StartPour(text=n, direction="left" if _find(t, "left") is not None else "right"),
    "i_stop_pouring": lambda t, n, v: I.StopPour(text=n),
    "i_go_stage": lambda t, n, v: I.GoToStage(
        text=n, target=("next" if _find(t, "rel_next") is not None else "previous")
        if _find(t, "stage_relative") is not None else _alias(t, _STAGES)),
    "i_focus": lambda t, n, v: I.SwitchFocus(text=n, focus="objects" if _find(t, "focus_objects") else "tasks"),
    "i_help": lambda t, n, v: I.Help(text=n),
    "i_show_structure": lambda t, n, v: I.ShowStructure(text=n),
    "i_quit": lambda t, n, v: I.Quit(text=n),
    "i_list_objects": lambda t, n, v: I.ListObjects(text=n),
    "i_list_tasks": lambda t, n, v: I.ListTasks(text=n),
    "i_ask_about": lambda t, n, v: I.AskAbout(text=n, subject=_subject(t)),
    "i_ask_attribute": lambda t, n, v: I.AskAttribute(
        text=n, attribute="steps" if _find(t, "count_question") is not None else (_alias(t, _ATTRIBUTES) or "name"),
        subject=_attribute_subject(t)),
    "where_find": lambda t, n, v: I.AskAttribute(text=n, attribute="places", subject=_subject(t)),
    "ask_color_of": lambda t, n, v: I.AskAttribute(text=n, attribute="color", subject=_subject(t)),
    "ask_this_name": lambda t, n, v: I.AskAttribute(text=n, attribute="name", subject=I.Subject(kind="this")),
    "i_set_attribute": lambda t, n, v: I.SetAttribute(
        text=n, attribute=_alias(t, _ATTRIBUTES) or "color", value=_free(t),
        subject=I.Subject(kind=_POSSESSIVE[_find(t, *_POSSESSIVE).data])),
    "name_is_kind": _build_name_is,
    "name_is_plain": _build_name_is,
    "name_is_ordinal": _build_name_is,
    "i_steps": _build_steps,
    "i_hand_actions": _build_hand,
    "no_hand_action": _build_hand,
    "i_involved_objects": lambda t, n, v: I.InvolvedObjectsAre(
        text=n, objects=tuple(_strip_article(_words(f)) for f in _find(t, "object_list").children
                              if isinstance(f, Tree) and f.data == "free")),
    "i_compound": _build_compound,
    "i_tree_nav": lambda t, n, v: I.TreeNavigate(text=n, where=_alias(t, {
        "nav_previous": "previous", "nav_next": "next", "nav_child": "child", "nav_parent": "parent",
        "nav_first": "first"})),
    "tree_nav_parent": lambda t, n, v: I.TreeNavigate(text=n, where="parent"),
    "i_next_subtask": lambda t, n, v: I.NextSubtaskIs(text=n, name=_free(t)),
    "i_cue": lambda t, n, v: I.SegmentationCue(text=n, cue=n),
    "i_you_do": lambda t, n, v: I.RobotDoes(text=n, name=_free(t)),
    "i_insert_step": lambda t, n, v: I.InsertStep(text=n, anchor=_free(t),
                                                  where="before" if _find(t, "ins_before") is not None else "after"),
    "i_delete_step": lambda t, n, v: I.DeleteStep(text=n, name=_free(t)),
    "i_pause": lambda t, n, v: I.PauseHere(text=n),
    "i_segmentation_move": lambda t, n, v: I.SegmentationMove(
        text=n, direction="forward" if _find(t, "seg_forward") is not None else "backward"),
    "i_assign_segment": lambda t, n, v: I.AssignSegment(
        text=n, which="next" if _find(t, "seg_next") is not None else "last", primitive=_free(t)),
    "assign_shown": lambda t, n, v: I.AssignSegment(text=n, which="shown", primitive=_free(t)),
    "i_feedback": lambda t, n, v: I.Feedback(text=n, motion="move", direction=_alias(t, _DIRECTIONS)),
    "turn_feedback": lambda t, n, v: I.Feedback(text=n, motion="turn", direction=_alias(t, _DIRECTIONS)),
    "roll_feedback": lambda t, n, v: I.Feedback(text=n, motion="roll", direction=_alias(t, _DIRECTIONS)),
    "i_speed": lambda t, n, v: I.SpeedChange(text=n, faster=_find(t, "faster") is not None),
    "i_teach_word": _build_teach_word,
    "i_meant": lambda t, n, v: I.Meant(text=n, said=_free(t)),
}


def _build(tree: Tree, norm: str, vocab: Vocabulary) -> I.Intent:
    builder = _BUILDERS.get(tree.data)
    if builder is None:
        raise ValueError(f"no builder for {tree.data}")
    return builder(tree, norm, vocab)


FAMILY_ORDER: tuple[str, ...] = (
    # Tried in this order; the first family that parses the whole utterance wins.
    "i_stop_following", "i_stop_pouring", "i_pause", "i_stop", "i_ready", "i_cue", "i_compound", "i_follow",
    "i_pour", "i_go_stage", "i_tree_nav", "i_next_subtask", "i_you_do", "i_insert_step", "i_delete_step", "i_segmentation_move", "i_assign_segment",
    "i_feedback", "i_speed", "i_yes", "i_no", "i_focus", "i_help", "i_show_structure", "i_quit",
    "i_list_objects", "i_list_tasks", "i_steps", "i_hand_actions", "i_teach_word", "i_meant", "i_ask_attribute",
    "i_set_attribute", "i_name_is", "i_involved_objects", "i_greeting", "i_teach", "i_perform", "i_ask_about")

FAMILY_RULES: dict[str, str] = {cls.family: "i_" + cls.family for cls in (
    I.Stop, I.Greeting, I.TeachTask, I.PerformTask, I.Yes, I.No, I.Ready, I.FollowMe, I.StopFollowing, I.StartPour,
    I.StopPour, I.GoToStage, I.SwitchFocus, I.Help, I.ShowStructure, I.Quit, I.ListObjects, I.ListTasks, I.AskAbout,
    I.AskAttribute, I.SetAttribute, I.NameIs, I.StepsAre, I.HandActionsAre, I.InvolvedObjectsAre, I.Compound,
    I.TreeNavigate, I.NextSubtaskIs, I.SegmentationCue, I.PauseHere, I.SegmentationMove, I.AssignSegment,
    I.Feedback, I.SpeedChange, I.TeachWord, I.Meant, I.RobotDoes, I.InsertStep, I.DeleteStep)}
"""Intent family → the Lark rule (``i_<family>``) that produces it, for speech-grammar generation."""


@dataclass(frozen=True)
class NameAdvice:
    """What is wrong with a name: ``problem`` is "no_action" (``word`` does not begin it as an
    action), "no_object", "order" or "empty"; ``suggestion`` the nearest name that would do."""

    word: str | None
    problem: str
    suggestion: str | None


def edit_distance(a: str, b: str, limit: int = 2) -> int:
    """Optimal string alignment distance of ``a`` and ``b`` (a swap of neighbours counts once),
    or ``limit + 1`` as soon as it must exceed ``limit``."""
    previous2: list[int] | None = None
    previous = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        row = [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            row[j] = min(previous[j] + 1, row[j - 1] + 1, previous[j - 1] + (ca != cb))
            if previous2 is not None and i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                row[j] = min(row[j], previous2[j - 2] + 1)
        if min(row) > limit:
            return limit + 1
        previous2, previous = previous, row
    return previous[-1]
