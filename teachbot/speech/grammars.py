"""The recognizers' stage grammars, generated from the typed Lark grammar and the current vocabulary.

Pipeline: the Lark grammar (``teachbot.grammar.Grammar``: ``teachbot.lark`` with the vocabulary's word lists)
→ the families a stage takes (``Grammar.stage_families``, set from the stages' ``accepts``) → JSGF by
``jsgf.lark_to_jsgf`` from the compiled rules. The only change to the typed language is in the free-text
slot (the Lark rule ``free``, any words typed): in speech it is what can be said there with the current
vocabulary (``slot_rules``): a task or subtask name in §3.2.2's syntax where new names are taught, an object
word, a colour word, or a name the knowledge base knows. So every sentence the typed grammar accepts in a
stage with those slot values is in that stage's speech grammar, and every sentence of the speech grammar is
one the typed grammar accepts (``tests/test_speech_grammar.py`` samples both ways).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Iterable, Sequence

from teachbot.speech.jsgf import JsgfGrammar, JsgfOptions, lark_to_jsgf

if TYPE_CHECKING:  # pragma: no cover
    from teachbot.grammar import Grammar

STOP_GRAMMAR = "stop"
"""Name of the stop-only grammar loaded beside the stage's (heard while the robot speaks)."""
SAFETY_FAMILIES = ("i_stop",)
FREE_RULE = "free"

OPEN_NAME_STAGES = ("background", "introduction", None)
"""Stages where the teacher names new tasks and subtasks; the others only use names already known."""

SPEECH_DROP_WORDS = frozenset({"tele"})
"""Words whose alternatives are left out of speech: "tele operation" sounds exactly like "teleoperation" (the
sentence is still sayable; it is heard in its one-word spelling, which parses to the same intent)."""


def _alternatives(phrases: Iterable[str]) -> str:
    return " | ".join(sorted({" ".join(p.split()) for p in phrases if p.strip()})) or "<VOID>"


def slot_rules(vocabulary, *, open_names: bool) -> dict[str, str]:
    """JSGF rules for what a free-text slot may be in speech, from the vocabulary.

    ``sp_name`` is §3.2.2's name syntax, ACTION [DIR_PREP] [MODIFIER] OBJECT [from [MODIFIER] OBJECT]
    [DIR_PREP [MODIFIER] OBJECT], written as a chain so that the recognizer's search graph stays small (the
    Lark rule ``task_name``, expanded, makes decoding many times slower than real time); the word modifiers of
    the vocabulary are in it, number words are not (a count is said with the steps, not in a name).
    """
    objects = _alternatives(vocabulary.phrases("object"))
    rules = {"sp_object": objects, "sp_color": _alternatives(vocabulary.phrases("color"))}
    if open_names:
        modifiers = [m for m in vocabulary.phrases("modifier") if m not in vocabulary.numbers]
        rules.update({
            "sp_action": _alternatives(vocabulary.phrases("action")),
            "sp_dir_prep": _alternatives(vocabulary.phrases("dir_prep")),
            "sp_modifier": _alternatives(modifiers),
            "sp_name": "<sp_action> [<sp_dir_prep>] [<sp_modifier>] <sp_object> [from [<sp_modifier>] <sp_object>] "
                       "[<sp_dir_prep> [<sp_modifier>] <sp_object>]",
        })
    return rules


SLOTS: dict[str, tuple[str, ...]] = {
    "new_name": ("<sp_name>", "<sp_object>", "names"),
    "known_name": ("names",),
    "thing": ("<sp_object>", "names"),
    "value": ("<sp_color>", "<sp_object>"),
    "word": ("<sp_object>", "<sp_color>"),
}
"""What a free-text slot may be in speech, by kind: ``<sp_…>`` rules of ``slot_rules`` and ``names``, the
known task, subtask and object names. ``new_name`` is for naming sentences where names are taught
(``OPEN_NAME_STAGES``; elsewhere a naming sentence takes ``thing``)."""

SLOT_OF_RULE: dict[str, str] = {
    "i_name_is": "new_name",
    "i_perform": "known_name", "i_next_subtask": "known_name", "i_assign_segment": "known_name",
    "i_you_do": "known_name", "i_insert_step": "known_name", "i_delete_step": "known_name",
    "count_subject": "known_name",
    "subject": "thing", "object_list": "thing",
    "i_set_attribute": "value",
    "word_subject": "word",
}
"""The kind of free text each Lark rule that has a ``free`` slot takes: what is performed, taught next or
assigned is a task or subtask the robot knows (letting a bare object or colour in there made "turn more down"
heard as "perform silver now", and "grasp knife" as "drink"); what is asked about or involved is a thing; a
colour or place is a value. A rule not named here takes ``thing``."""

NAMING_RULES = tuple(rule for rule, kind in SLOT_OF_RULE.items() if kind == "new_name")


def slot_kind(rule: str, open_names: bool) -> str:
    kind = SLOT_OF_RULE.get(rule, "thing")
    return "thing" if kind == "new_name" and not open_names else kind


def utterance_families(grammar: "Grammar") -> list[str]:
    """Every top-level family of the grammar (the alternatives of its ``utterance`` rule)."""
    out: list[str] = []
    for rule in grammar.lark.rules:
        if rule.origin.name == "utterance":
            for sym in rule.expansion:
                if not sym.is_term and sym.name.startswith("i_") and sym.name not in out:
                    out.append(sym.name)
    return out


def families_for(grammar: "Grammar", stage: str | None) -> list[str]:
    """The families (rule names ``i_…``) the typed grammar takes in ``stage``: ``Grammar.families_for``, which
    reads ``Grammar.stage_families`` (the dialogue sets it from the stages; ``stages.machine.accepted_families``
    gives the same without a dialogue). ``stage=None`` or a stage it does not know: every family."""
    known = utterance_families(grammar)
    if stage is None or stage not in getattr(grammar, "stage_families", {}):
        return known
    return [f for f in grammar.families_for(stage) if f in known]


def speech_options(**changes) -> JsgfOptions:
    """teachbot's speech options: ``JsgfOptions`` with ``SPEECH_DROP_WORDS`` dropped."""
    return replace(JsgfOptions(drop_words=SPEECH_DROP_WORDS), **changes)


@dataclass(frozen=True)
class SpeechGrammars:
    """Builds JSGF for the stages from one Lark ``Grammar``; ``names`` are the known task, subtask and object
    names (one or more words each)."""

    grammar: "Grammar"
    names: tuple[str, ...] = ()
    options: JsgfOptions = field(default_factory=lambda: speech_options())

    def _options(self, open_names: bool = True) -> JsgfOptions:
        rules = {r.origin.name for r in self.grammar.lark.rules}
        dictation = dict(self.options.dictation)
        extra = dict(self.options.extra_rules)
        contexts = dict(self.options.contexts)
        if FREE_RULE in rules and FREE_RULE not in dictation:
            extra = {**slot_rules(self.grammar.vocabulary, open_names=open_names), **extra}
            known = [n for n in self.names if n.strip()]

            def values(kind: str) -> list[str]:
                return [v for part in SLOTS[kind] for v in (known if part == "names" else [part])]

            parents = {r.origin.name for r in self.grammar.lark.rules if any(s.name == FREE_RULE for s in r.expansion)}
            contexts[FREE_RULE] = {p: f"{FREE_RULE}_{slot_kind(p, open_names)}" for p in parents}
            dictation[FREE_RULE] = values("thing")
            for kind in SLOTS:
                dictation[f"{FREE_RULE}_{kind}"] = values(kind)
        return replace(self.options, dictation=dictation, extra_rules=extra, contexts=contexts)

    def families(self, stage: str | None) -> list[str]:
        return families_for(self.grammar, stage)

    def for_stage(self, stage: str | None) -> JsgfGrammar:
        return lark_to_jsgf(self.grammar.lark, self.families(stage), options=self._options(stage in OPEN_NAME_STAGES),
                            name=f"teachbot_{stage or 'all'}")

    def for_families(self, families: Sequence[str], *, open_names: bool = True) -> JsgfGrammar:
        return lark_to_jsgf(self.grammar.lark, families, options=self._options(open_names), name="teachbot_custom")

    def stop_only(self) -> JsgfGrammar:
        return lark_to_jsgf(self.grammar.lark, list(SAFETY_FAMILIES), options=replace(self._options(False), always=()),
                            name="teachbot_stop")

    def with_names(self, names: Iterable[str]) -> "SpeechGrammars":
        merged = tuple(dict.fromkeys([*self.names, *(" ".join(n.lower().split()) for n in names)]))
        return replace(self, names=merged)
